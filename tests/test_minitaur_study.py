"""The Minitaur study driver (gaitjax.studies.minitaur) on synthetic results files: the calibration's
objectives rank candidates as MINITAUR.md says, the chosen values land in a spec's [fixed], and
the seed table reads stability bands and minima off a replicated map. No physics here."""

import math

import numpy as np
import pytest

from gaitjax.errors import UserError
from gaitjax.params import MetricSpec
from gaitjax.registry import REGISTRY
from gaitjax.store.sweep import open_store
from gaitjax.studies import minitaur as S
from gaitjax.sweep.spec import parse_spec

METRICS = (MetricSpec("cot", "1", "cost of transport", cost=True),
           MetricSpec("speed", "m/s", "forward speed", lower_is_better=False),
           MetricSpec("failed", "1", "fell", kind="flag"))

CAL = """
name = "cal"
robot = "minitaur"
gait = "ellipse"
duration = 4.0
settle = 1.5
[[axes]]
param = "servo.kp"
values = [10.0, 20.0, 40.0]
[[axes]]
param = "ellipse.depth"
values = [0.16, 0.2]
[[axes]]
param = "ellipse.symmetry"
values = ["symmetric", "antisymmetric"]
[[axes]]
param = "ellipse.period"
values = [0.4, 0.8]
[[axes]]
param = "ellipse.lag"
linspace = [0, "2pi", 4]
endpoint = false
"""


def write(path, text, failed, speed, cot=None):
    spec = parse_spec(text, REGISTRY, path="x.toml")
    shape = spec.run_shape
    failed = np.broadcast_to(failed, shape)
    speed = np.broadcast_to(speed, shape).astype(np.float32)
    cot = np.where(failed, np.inf, 1.0).astype(np.float32) if cot is None else np.broadcast_to(cot, shape)
    with open_store(path, spec, METRICS, {"test": "1"}) as st:
        st.write(np.arange(spec.n_runs), {"cot": np.asarray(cot, np.float32).reshape(-1),
                                          "speed": speed.reshape(-1), "failed": failed.reshape(-1)})
        st.finish()
    return spec


@pytest.fixture(scope="module")
def cal_file(tmp_path_factory):
    """16 calibration rollouts per candidate. By hand:
    - kp 20, depth 0.16: 12 survive, all at 0.3 m/s          -> S_A = S_B = 12/16
    - kp 40, depth 0.20: all 16 survive, at 0.02 m/s (stuck)  -> S_A = 0, S_B = 1
    - kp 10, depth 0.16: 12 survive at 0.1 m/s                 -> S_A = 12/16, slower: loses the tie
    - kp 10, depth 0.20: 11 survive at 1.0 m/s                 -> S_A = 11/16 (a tie: within 1/16),
      and the fastest of the ties: objective A's choice
    - the rest: everything falls."""
    path = tmp_path_factory.mktemp("cal") / "cal.h5"
    shape = (3, 2, 2, 2, 4)
    failed = np.ones(shape, bool)
    speed = np.zeros(shape)
    flat = np.arange(16).reshape(2, 2, 4)
    failed[1, 0] = flat >= 12
    speed[1, 0] = 0.3
    failed[2, 1] = False
    speed[2, 1] = 0.02
    failed[0, 0] = flat >= 12
    speed[0, 0] = 0.1
    failed[0, 1] = flat >= 11
    speed[0, 1] = 1.0
    write(path, CAL, failed, speed)
    return path


def test_wilson_interval_by_hand():
    lo, hi = S.wilson(0, 10)
    assert lo == 0 and np.isclose(hi, 1.959964**2 / (10 + 1.959964**2))
    lo, hi = S.wilson(5, 10)
    assert np.isclose(lo + hi, 1.0) and lo < 0.5 < hi


def test_objective_a_ranks_survive_and_progress_with_speed_breaking_ties(cal_file):
    ranked = S.calibration_scores(cal_file, "A")
    assert ranked[0].values == {"servo.kp": 10.0, "ellipse.depth": 0.2}  # 11/16, the fastest tie
    assert np.isclose(ranked[0].score, 11 / 16) and ranked[0].n == 16
    assert [c.values["servo.kp"] for c in ranked[1:3]] == [20.0, 10.0]  # ties by speed: 0.3 > 0.1
    stuck = next(c for c in ranked if c.values == {"servo.kp": 40.0, "ellipse.depth": 0.2})
    assert stuck.score == 0 and stuck.survival == 1.0
    assert ranked[0].lo < ranked[0].score < ranked[0].hi
    # per symmetry: the first 8 of the 16 are symmetric, all survive for kp 20, depth 0.16
    k = next(c for c in ranked if c.values == {"servo.kp": 20.0, "ellipse.depth": 0.16})
    assert k.by_symmetry["symmetric"] == (1.0, 1.0) and k.by_symmetry["antisymmetric"] == (0.5, 0.5)


def test_objective_b_is_survival_alone(cal_file):
    ranked = S.calibration_scores(cal_file, "B")
    assert ranked[0].values == {"servo.kp": 40.0, "ellipse.depth": 0.2} and ranked[0].score == 1.0


def test_chosen_values_land_in_the_specs_fixed_table(cal_file, tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text('name = "s"\nrobot = "minitaur"\ngait = "ellipse"\n[fixed]\nellipse.a = 0.5\n'
                     'servo.kp = 99.0\n\n[[axes]]\nparam = "ellipse.period"\nvalues = [0.3, 0.5]\n')
    out = tmp_path / "cal_study.toml"
    assert S.main(["calibrate", str(cal_file), "--apply", str(study), "-o", str(out)]) == 0
    spec = parse_spec(out.read_text(), REGISTRY, path=str(out))
    assert spec.fixed["servo.kp"] == 10.0 and spec.fixed["ellipse.depth"] == 0.2
    assert spec.fixed["ellipse.a"] == 0.5 and list(spec.axis_names) == ["ellipse.period"]
    assert "chosen: servo.kp = 10, ellipse.depth = 0.2" in capsys.readouterr().out
    # --only keeps the others as they were
    out2 = tmp_path / "only.toml"
    assert S.main(["calibrate", str(cal_file), "--only", "ellipse.depth", "--apply", str(study),
                   "-o", str(out2)]) == 0
    assert parse_spec(out2.read_text(), REGISTRY, path=str(out2)).fixed["servo.kp"] == 99.0


def test_a_choice_on_its_grids_edge_is_reported(cal_file, capsys):
    """kp (10, 20, 40) is chosen at 10, its smallest value: reported. depth has two values only,
    so each is an edge and neither is worth a line; an interior kp gives no line."""
    assert S.main(["calibrate", str(cal_file)]) == 0
    edges = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("on the grid's edge")]
    assert edges == ["on the grid's edge: servo.kp = 10, the smallest of 10, 20, 40; the optimum may lie beyond it"]
    cands = S.calibration_scores(cal_file, "A")
    assert S.grid_edges(cands, {"servo.kp": 20.0, "ellipse.depth": 0.2}) == []
    assert S.grid_edges(cands, {"servo.kp": 40.0})[0].startswith("on the grid's edge: servo.kp = 40, the largest")


def test_a_calibrated_value_cannot_be_fixed_over_an_axis():
    text = 'name = "s"\n[[axes]]\nparam = "servo.kp"\nvalues = [1.0, 2.0]\n'
    with pytest.raises(UserError, match="servo.kp over an axis"):
        S.apply_values(text, {"servo.kp": 3.0}, "x")


@pytest.mark.parametrize("args, message", [
    (["calibrate", "missing.h5"], "missing.h5"),
    (["calibrate", "CAL", "--objective", "C"], "invalid choice"),
    (["calibrate", "CAL", "--apply", "a.toml"], "needs its -o"),
    (["calibrate", "CAL", "--only", "servo.kd", "--apply", "a.toml", "-o", "b.toml"], "not a candidate axis"),
    (["table", "--refined", "CAL"], "single-draw"),
])
def test_mistakes_are_one_line_errors_with_exit_2(cal_file, args, message, capsys):
    args = [str(cal_file) if a == "CAL" else a for a in args]
    try:
        rc = S.main(args)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1


REFINED = """
name = "ref"
robot = "minitaur"
gait = "ellipse"
[[axes]]
param = "ellipse.symmetry"
values = ["symmetric", "antisymmetric"]
[[axes]]
param = "ellipse.period"
values = [0.25, 0.33, 0.45, 0.58, 0.8]
[[axes]]
param = "ellipse.lag"
linspace = [0, "2pi", 20]
endpoint = false
[replicates]
n = 4
"""


def refined_arrays(seed_like: bool):
    """A replicated map shaped like the seed's findings (``seed_like``) or like the old model's
    (symmetric best below 0.5 s, antisymmetric stable at a pace)."""
    per = np.array([0.25, 0.33, 0.45, 0.58, 0.8])[None, :, None, None]
    lag = (np.arange(20) * 2 * math.pi / 20)[None, None, :, None]
    sym = np.array([0, 1])[:, None, None, None]
    shape = (2, 5, 20, 4)
    if seed_like:
        stable_sym = (per >= 0.5) & (lag > 0.5 * math.pi) & (lag < 1.5 * math.pi)
        stable_anti = (lag >= 0.5 * math.pi) & (lag <= 1.05 * math.pi)
        cot = np.where(sym == 0, 34.0 + 10 * (per - 0.58) ** 2 + np.abs(lag - 1.1 * math.pi),
                       11.0 + 50 * np.abs(per - 0.33) + np.abs(lag - 0.9 * math.pi))
    else:
        stable_sym = per < 0.5
        stable_anti = lag < 0.3 * math.pi
        cot = np.where(sym == 0, 20.0 + per, 25.0 + per)
    stable = np.where(sym == 0, stable_sym, stable_anti)
    failed = np.broadcast_to(~stable, shape).copy()
    cot = np.broadcast_to(cot + 0.1 * np.arange(4), shape)
    return failed, np.where(failed, 0.0, 0.5), np.where(failed, np.inf, cot)


@pytest.mark.parametrize("seed_like", [True, False])
def test_seed_table_reads_bands_and_minima_off_the_map(tmp_path, seed_like):
    path = tmp_path / "refined.h5"
    failed, speed, cot = refined_arrays(seed_like)
    write(path, REFINED, failed, speed, cot)
    t = S.seed_table(str(path))
    sym, anti = t["panels"]["symmetric"], t["panels"]["antisymmetric"]
    if seed_like:
        assert sym["unstable_below_0.5s"] == 1.0
        assert sym["min"]["period"] == 0.58 and sym["min"]["gait"] == "bound"
        assert np.isclose(sym["min"]["lag"], 1.1 * math.pi)
        assert anti["min"]["period"] == 0.33 and anti["min"]["gait"] == "trot"
        assert anti["out_of_band_unstable"] == 1.0 and anti["stable_outside_band_tol"] == 0
        assert all(sym["checks"].values()) and all(anti["checks"].values())
    else:
        assert sym["unstable_below_0.5s"] == 0.0
        assert not any(sym["checks"].values())
        assert anti["min"]["gait"] in ("pace", "pronk") or anti["min"]["lag"] < 0.3 * math.pi
        assert not any(anti["checks"].values())
    # the minimum's interval holds the replicate mean (mean of cot + 0.1 k, k = 0..3)
    assert sym["min"]["lo"] <= sym["min"]["value"] <= sym["min"]["hi"]
    text = S.format_table(t)
    assert "34.6 at 0.58 s, 1.10 pi, a bound" in text
    assert ("[ ]" not in text) if seed_like else ("[x]" not in text)
