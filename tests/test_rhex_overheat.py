"""Table II's distance before overheating (gaitjax/studies/rhex_overheat.py, (I4)): the median's
order-statistic interval against the binomial by hand, the exclusion and censoring rules on
constructed replicates, and one tiny end-to-end run through ``gaitjax study rhex --only
overheating`` with windings light enough to overheat within a second."""

import math

import numpy as np
import pytest

from gaitjax.studies import rhex_overheat as ro


def test_median_interval_is_the_binomial_order_statistic():
    # n = 16: P(B <= 3) = (1 + 16 + 120 + 560) / 2^16, P(B <= 4) = that + 1820 / 2^16 > 0.025
    l, cov = ro.median_interval(16, 0.95)
    assert l == 4 and cov == pytest.approx(1 - 2 * 697 / 65536)
    # n = 6: [x_(1), x_(6)] covers 1 - 2 / 64; [x_(2), x_(5)] only 1 - 2 * 7 / 64
    assert ro.median_interval(6, 0.95) == (1, pytest.approx(1 - 2 / 64))
    # n = 4 and 5: no interval reaches 95 %; the range, with its coverage
    assert ro.median_interval(4, 0.95) == (1, pytest.approx(0.875))
    assert ro.median_interval(5, 0.95) == (1, pytest.approx(1 - 2 / 32))
    assert ro.median_interval(16, 0.5)[0] > 4  # a lower level, a narrower interval
    with pytest.raises(ValueError):
        ro.median_interval(0)


def test_excluded_and_censored_replicates():
    # five replicates: #3 never overheated (censored at 3 m); #4 fell at 10 s before it overheated at
    # 20 s (excluded); #1 fell at 30 s after it overheated at 12 s (kept: it overheated while up)
    dist = [1.0, 2.0, 3.0, 4.0, 5.0]
    hot = [1, 1, 0, 1, 1]
    t_hot = [10.0, 12.0, 410.0, 20.0, 15.0]
    failed = [0, 1, 0, 1, 0]
    t_up = [410.0, 30.0, 410.0, 10.0, 410.0]
    s = ro.distance_summary(dist, hot, t_hot, failed, t_up)
    assert (s["n"], s["excluded"], s["overheated"], s["censored"], s["used"]) == (5, 1, 3, 1, 4)
    # the four kept, sorted: 1, 2, 3 (censored), 5; median (2 + 3) / 2, a lower bound
    assert s["distance"] == pytest.approx(2.5) and s["distance_censored"]
    assert (s["lo"], s["hi"]) == (1.0, 5.0) and not s["lo_censored"] and not s["hi_censored"]
    assert s["coverage"] == pytest.approx(0.875)
    # every replicate failed first: nothing to report
    none = ro.distance_summary(dist, [0] * 5, [410.0] * 5, [1] * 5, [5.0] * 5)
    assert none["used"] == 0 and math.isnan(none["distance"]) and none["excluded"] == 5
    # none overheated: every value censored, the median "at least"
    cold = ro.distance_summary(dist, [0] * 5, [410.0] * 5, [0] * 5, [410.0] * 5)
    assert cold["distance"] == 3.0 and cold["distance_censored"] and cold["hi_censored"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The CPU spec shortened to 1.5 s, 3 replicates, windings of 0.05 J/K (they overheat within
    about a second of climbing), run through the command for the hand-made gait and a stiffer one."""
    from gaitjax.shipped import resolve_spec
    from gaitjax.studies.rhex import main

    d = tmp_path_factory.mktemp("overheat")
    text = open(resolve_spec("rhex_overheat_climb_cpu")).read()
    text = (text.replace("duration = 410.0", "duration = 1.5").replace("settle = 2.0", "settle = 0.3")
            .replace("n = 4", "n = 3").replace("[fixed]\n", "[fixed]\nthermal.c_th = 0.05\n", 1))
    spec = d / "tiny_overheat.toml"
    spec.write_text(text)
    out = d / "rhex.h5"
    rc = main(["--only", "overheating", "--overheat-spec", str(spec), "--fh-after", "servo.kp=30", "-o", str(out)])
    return rc, d, out


def test_tiny_overheating_end_to_end(tiny, capsys):
    rc, d, out = tiny
    assert rc == 0
    from gaitjax.store.sweep_read import read_results

    import h5py

    for gait in ("before", "after"):
        _, data, _ = read_results(str(d / f"rhex.overheat_{gait}.h5"))
        hot = data["overheated"][0] == 1
        assert hot.any()  # light windings overheat within the run
        with h5py.File(out, "r") as f:
            g = f[f"overheating/{gait}"]
            assert list(g["n"][()]) == [3]
            up = data["failed"][0] == 0
            assert (hot & up).sum() <= g["overheated"][0] <= hot.sum()
            kept = (data["failed"][0] == 0) | (hot & (data["overheat_time"][0] <= data["time_upright"][0]))
            want = np.median(np.asarray(data["overheat_distance"][0], np.float64)[kept])
            assert g["distance"][0] == pytest.approx(want)
            assert g.attrs["seed_value_m"] == ro.SEED[gait]
    with h5py.File(out, "r") as f:
        assert "servo.kp" in f["overheating/after"].attrs["gait_params"]


def test_overheat_spec_needs_its_part(tmp_path, capsys):
    from gaitjax.studies.rhex import main

    rc = main(["--only", "slopes", "--overheat-spec", "x.toml", "-o", str(tmp_path / "r.h5")])
    err = capsys.readouterr().err
    assert rc == 2 and "--overheat-spec applies to the overheating part" in err and "Traceback" not in err
