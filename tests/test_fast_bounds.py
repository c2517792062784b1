"""The fast-bounds reader (``benchmarks/minitaur_fast_bounds.py``) on synthetic replicated files
whose falls are set by hand: stable cells counted fast and slow, one model per value of an axis
before period x lag, and the rule's verdict against the first model. No physics here."""

import numpy as np
import pytest

from conftest import benchmark_module
from gaitjax.params import MetricSpec
from gaitjax.registry import REGISTRY
from gaitjax.store.sweep import open_store
from gaitjax.sweep.spec import parse_spec

METRICS = (MetricSpec("cot", "1", "cost of transport", cost=True),
           MetricSpec("failed", "1", "fell", kind="flag"))

SPEC = """
name = "fb"
robot = "minitaur"
gait = "ellipse"
duration = 10.0
settle = 2.0
[fixed]
ellipse.symmetry = "symmetric"
[[axes]]
param = "servo.kd"
values = [0.6, 1.2]
[[axes]]
param = "ellipse.period"
values = [0.3, 0.4, 0.6, 0.8]
[[axes]]
param = "ellipse.lag"
values = [0.0, "0.5pi", "pi"]
[replicates]
n = 4
"""


@pytest.fixture(scope="module")
def fb():
    with benchmark_module("minitaur_fast_bounds") as mod:
        yield mod


@pytest.fixture(scope="module")
def kd_file(tmp_path_factory):
    """kd 0.6: every fast cell (periods 0.3, 0.4) falls in 3 of 4 replicates (unstable), the slow
    cells stand. kd 1.2: the fast cells at lag 0 and pi stand (4 of 6 stable), one slow cell falls
    in all 4 replicates."""
    path = tmp_path_factory.mktemp("fb") / "fb.h5"
    spec = parse_spec(SPEC, REGISTRY, path="fb.toml")
    failed = np.zeros(spec.run_shape, bool)  # (kd, period, lag, replicate)
    failed[0, :2, :, :3] = True
    failed[1, :2, 1, :3] = True
    failed[1, 3, 2, :] = True
    cot = np.where(failed, np.inf, 10.0).astype(np.float32)
    with open_store(path, spec, METRICS, {"test": "1"}) as st:
        st.write(np.arange(spec.n_runs), {"cot": cot.reshape(-1), "failed": failed.reshape(-1)})
        st.finish()
    return path


def test_each_value_of_a_leading_axis_is_counted_as_its_own_model(fb, kd_file):
    rows = fb.summarize(str(kd_file), 0.5)
    assert [label for label, _ in rows] == ["fb [kd=0.6]", "fb [kd=1.2]"]
    (_, a), (_, b) = rows
    assert a["fast"] == {"cells": 6, "stable": 0, "alive": 6, "rollouts": 24}
    assert a["slow"] == {"cells": 6, "stable": 6, "alive": 24, "rollouts": 24}
    assert b["fast"] == {"cells": 6, "stable": 4, "alive": 18, "rollouts": 24}
    assert b["slow"] == {"cells": 6, "stable": 5, "alive": 20, "rollouts": 24}


def test_the_rule_is_read_against_the_first_model(fb, kd_file, capsys):
    assert fb.main([str(kd_file)]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| fb")]
    assert lines[0].startswith("| fb [kd=0.6] | 0 / 6 | 100 % |") and lines[0].endswith("| yes |")
    assert lines[1].startswith("| fb [kd=1.2] | 4 / 6 | 33 % |") and lines[1].endswith("| no |")


def test_a_file_without_period_and_lag_last_is_refused_in_one_line(fb, tmp_path, capsys):
    assert fb.main([str(tmp_path / "missing.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("minitaur_fast_bounds: error: ")
