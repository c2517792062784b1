"""The broad-place script (``benchmarks/minitaur_broad_place.py``): the five maps' specs differ
from the shipped broad spec only in the values switched, and the rule names a cause only where
both ends sit where the 64 x 64 maps did and the switch moves the minimum far enough."""

import math

import pytest

from conftest import benchmark_module
from gaitjax.registry import REGISTRY
from gaitjax.sweep.spec import load_spec


@pytest.fixture(scope="module")
def bp():
    with benchmark_module("minitaur_broad_place") as mod:
        yield mod


def test_the_specs_switch_one_value_each(bp, tmp_path):
    names = [n for n, _ in bp.variants()]
    assert names == ["five", "ten", "kd", "ki", "tilt"]
    import contextlib
    import io
    import sys

    argv = sys.argv
    sys.argv = ["x", "--out", str(tmp_path), "--size", "8", "--replicates", "2"]
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            assert bp.main() == 0
    finally:
        sys.argv = argv
    keys = ("servo.kd", "servo.ki", "ellipse.tilt")
    got = {n: load_spec(str(tmp_path / f"{n}.toml"), REGISTRY) for n in names}
    five = {k: got["five"].fixed[k] for k in keys}
    assert five == pytest.approx({"servo.kd": 0.6, "servo.ki": 0.0, "ellipse.tilt": 0.3})
    assert {k: got["ten"].fixed[k] for k in keys} == pytest.approx({"servo.kd": 1.2, "servo.ki": 20.0, "ellipse.tilt": -0.3})
    for n, p in bp.SWITCH.items():
        diff = {k for k in keys if got[n].fixed[k] != five[k]}
        assert diff == {p}
        # everything else as in five: kp, tau, depth, the horizon, the grid's size
        assert {k: v for k, v in got[n].fixed.items() if k not in keys} == \
            {k: v for k, v in got["five"].fixed.items() if k not in keys}
        assert got[n].duration == got["five"].duration == 10.0
        assert got[n].size == got["five"].size == 2 * 8 * 8  # cells (the replicates apart)


def _table(sym, anti):
    return {"panels": {"symmetric": {"min": {"period": sym}}, "antisymmetric": {"min": {"period": anti}}}}


def test_the_rule_names_a_cause_only_past_its_move_and_with_both_ends_in_place(bp):
    step = 0.113
    tables = {"five": _table(0.5, 0.5), "ten": _table(0.613, 0.839),
              "kd": _table(0.5, 0.726), "ki": _table(0.5, 0.5), "tilt": _table(0.613, 0.5)}
    v = bp.verdict(tables, step)
    assert v["symmetric"]["check"] and v["antisymmetric"]["check"]
    assert v["symmetric"]["causes"] == ["tilt"]
    assert v["antisymmetric"]["causes"] == ["kd"]
    assert v["antisymmetric"]["moves"]["kd"] == pytest.approx(0.226)
    # an end out of place makes the panel inconclusive: no cause named
    tables["ten"] = _table(1.2, 0.839)
    v = bp.verdict(tables, step)
    assert not v["symmetric"]["check"] and v["symmetric"]["causes"] == []
    assert v["antisymmetric"]["check"] and v["antisymmetric"]["causes"] == ["kd"]
    # a missing map is no cause
    del tables["kd"]
    assert bp.verdict(tables, step)["antisymmetric"]["causes"] == []
    assert math.isclose(bp.period_step('[[axes]]\nparam = "ellipse.period"\nlinspace = [0.5, 4.0, 32]\n'), 3.5 / 31)
