"""The HDF5 results store (gaitjax.store.sweep): layout, resume, refusal, crash safety."""

import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings, strategies as st

from gaitjax.errors import UserError
from gaitjax.params import MetricSpec, ParamSet, ParamSpec
from gaitjax.sweep.spec import parse_spec
from gaitjax.store.sweep import open_store, range_slabs, read_results

REPO = Path(__file__).resolve().parents[1]

PARAMS = ParamSet((
    ParamSpec("ellipse.symmetry", "symmetric", doc="left/right leg pairing",
              choices={"symmetric": 0.0, "antisymmetric": 1.0}),
    ParamSpec("ellipse.period", 0.5, unit="s", lo=0.05, hi=10.0, doc="gait period"),
    ParamSpec("ellipse.lag", 0.0, unit="rad", lo=0.0, hi=2 * math.pi, doc="phase lag",
              display=(math.pi, "pi rad")),
    ParamSpec("servo.kp", 5.0, unit="N m/rad", lo=0.0, doc="proportional gain"),
))


class FakeRegistry:
    def robots(self):
        return ["minitaur"]

    def gaits(self):
        return ["ellipse"]

    def param_set(self, robot, gait):
        return PARAMS


REG = FakeRegistry()

TEXT = """\
name = "store-test"
robot = "minitaur"
gait = "ellipse"
duration = 2.0
settle = 0.5
seed = 7

[fixed]
servo.kp = 6.0

[[axes]]
param = "ellipse.symmetry"
values = ["symmetric", "antisymmetric"]

[[axes]]
param = "ellipse.period"
linspace = [0.25, 1.0, 4]

[[axes]]
param = "ellipse.lag"
linspace = [0, "2pi", 5]
endpoint = false
"""

METRICS = (
    MetricSpec("cot", "1", "electrical cost of transport"),
    MetricSpec("speed", "m/s", "mean forward speed", lower_is_better=False),
    MetricSpec("failed", "1", "the robot fell", kind="flag"),
)
VERSIONS = {"gaitjax": "0.1.0", "jax": "0.10.2"}
SHAPE = (2, 4, 5)


def spec(text=TEXT):
    return parse_spec(text, REG, path="sweeps/store-test.toml")


def results(idx):
    idx = np.asarray(idx)
    return {"cot": idx * 0.5 + 1.0, "speed": -idx.astype(float),
            "failed": (idx % 3 == 0)}


def test_create_write_resume_and_read_with_xarray(tmp_path):
    path = tmp_path / "run.h5"
    s = spec()
    with open_store(path, s, METRICS, VERSIONS) as st_:
        assert not st_.resumed and st_.n_done == 0 and not st_.complete
        np.testing.assert_array_equal(st_.missing(), np.arange(40))
        st_.write(np.arange(0, 12), results(np.arange(0, 12)))      # crosses rows and blocks
        st_.write(np.arange(12, 23), results(np.arange(12, 23)))
        assert st_.n_done == 23

    with open_store(path, s, METRICS, {"gaitjax": "0.2.0"}) as st_:
        assert st_.resumed and st_.n_done == 23 and not st_.complete
        np.testing.assert_array_equal(st_.missing(), np.arange(23, 40))
        assert st_.versions == VERSIONS  # as recorded at creation

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        dims = ("ellipse.symmetry", "ellipse.period", "ellipse.lag")
        for name in ("cot", "speed", "failed", "done"):
            assert ds[name].dims == dims
        assert dict(ds.sizes) == dict(zip(dims, SHAPE))
        assert ds["ellipse.symmetry"].values.tolist() == ["symmetric", "antisymmetric"]
        assert ds["ellipse.symmetry"].attrs["choice_values"].tolist() == [0.0, 1.0]
        np.testing.assert_allclose(ds["ellipse.period"].values, [0.25, 0.5, 0.75, 1.0])
        np.testing.assert_allclose(ds["ellipse.lag"].values, np.arange(5) * 2 * math.pi / 5)
        assert ds["ellipse.period"].attrs["units"] == "s"
        assert ds["ellipse.period"].attrs["long_name"] == "gait period"
        assert "display_scale" not in ds["ellipse.period"].attrs
        assert ds["ellipse.lag"].attrs["units"] == "rad"
        assert ds["ellipse.lag"].attrs["display_scale"] == pytest.approx(math.pi)
        assert ds["ellipse.lag"].attrs["display_units"] == "pi rad"

        flat = np.arange(40)
        cot = ds["cot"].values.reshape(-1)
        assert ds["cot"].dtype == np.float32 and ds["failed"].dtype == np.int8
        np.testing.assert_allclose(cot[:23], flat[:23] * 0.5 + 1.0)
        assert np.isnan(cot[23:]).all()
        failed = ds["failed"].values.reshape(-1)
        np.testing.assert_array_equal(failed[:23], (flat[:23] % 3 == 0))
        assert (failed[23:] == -1).all()
        np.testing.assert_array_equal(ds["done"].values.reshape(-1), flat < 23)
        assert ds["cot"].attrs["units"] == "1"
        assert ds["cot"].attrs["description"] == "electrical cost of transport"
        assert ds["cot"].attrs["lower_is_better"] == 1
        assert ds["speed"].attrs["lower_is_better"] == 0 and ds["speed"].attrs["units"] == "m/s"
        # The value at a labelled point is the one written for its flat index.
        v = ds["cot"].sel({"ellipse.symmetry": "symmetric", "ellipse.period": 0.75}).values
        np.testing.assert_allclose(v, (10 + np.arange(5)) * 0.5 + 1.0)

        a = ds.attrs
        assert a["spec_hash"] == s.content_hash() and a["spec_text"] == TEXT
        assert (a["name"], a["robot"], a["gait"]) == ("store-test", "minitaur", "ellipse")
        assert (a["seed"], a["duration"], a["settle"], a["complete"]) == (7, 2.0, 0.5, 0)
        assert a["versions"] == '{"gaitjax": "0.1.0", "jax": "0.10.2"}'
        assert a["created"].endswith("+00:00")
        hist = a["history"].splitlines()
        assert len(hist) == 2 and "created" in hist[0]
        assert "resumed with other versions" in hist[1] and "23/40" in hist[1]

    axes, data, attrs = read_results(path)
    assert list(axes) == ["ellipse.symmetry", "ellipse.period", "ellipse.lag"]
    assert axes["ellipse.symmetry"].tolist() == ["symmetric", "antisymmetric"]
    assert set(data) == {"cot", "speed", "failed", "done"}
    assert data["done"].dtype == bool and data["done"].sum() == 23
    assert attrs["spec_content"] == s.content() and attrs["complete"] is False
    assert attrs["variables"]["ellipse.lag"]["display_units"] == "pi rad"


def test_non_contiguous_writes_land_at_their_flat_index(tmp_path):
    s = spec()
    rng = np.random.default_rng(0)
    idx = rng.permutation(40)[:17]
    with open_store(tmp_path / "r.h5", s, METRICS, VERSIONS) as st_:
        st_.write(idx, results(idx))
        np.testing.assert_array_equal(st_.missing(), np.setdiff1d(np.arange(40), idx))
        st_.write(np.array([idx[0]]), {"cot": [99.0], "speed": [0.0], "failed": [False]})
    _, data, _ = read_results(tmp_path / "r.h5")
    want = np.full(40, np.nan, np.float32)
    want[idx] = idx * 0.5 + 1.0
    want[idx[0]] = 99.0
    np.testing.assert_array_equal(data["cot"].reshape(-1), want)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 5), min_size=1, max_size=4).flatmap(
    lambda shape: st.tuples(st.just(tuple(shape)),
                            st.integers(0, math.prod(shape)), st.integers(0, math.prod(shape)))))
def test_range_slabs_cover_exactly_the_range_in_order(case):
    shape, a, b = case
    start, stop = min(a, b), max(a, b)
    grid = np.zeros(shape, dtype=np.int64)
    counter = start
    slabs = range_slabs(start, stop, shape)
    assert len(slabs) <= max(2 * len(shape) - 1, 0) or start == stop
    for index, shp in slabs:
        assert grid[index].shape == shp
        n = math.prod(shp)
        grid[index] = np.arange(counter, counter + n).reshape(shp) + 1
        counter += n
    assert counter == stop
    expect = np.zeros(math.prod(shape), dtype=np.int64)
    expect[start:stop] = np.arange(start, stop) + 1
    np.testing.assert_array_equal(grid.reshape(-1), expect)


def test_finish_marks_complete(tmp_path):
    path = tmp_path / "c.h5"
    s = spec()
    with open_store(path, s, METRICS, VERSIONS) as st_:
        st_.write(np.arange(39), results(np.arange(39)))
        with pytest.raises(ValueError, match="1 rollouts not done"):
            st_.finish()
        st_.write(np.array([39]), results([39]))
        st_.finish()
        assert st_.complete
    with open_store(path, s, METRICS, VERSIONS) as st_:
        assert st_.resumed and st_.complete and st_.missing().size == 0
    _, _, attrs = read_results(path)
    assert attrs["complete"] is True
    assert attrs["history"].splitlines()[-1].endswith("complete")


def test_write_rejects_bad_input(tmp_path):
    with open_store(tmp_path / "w.h5", spec(), METRICS, VERSIONS) as st_:
        with pytest.raises(ValueError, match="exactly the metrics"):
            st_.write(np.arange(2), {"cot": np.zeros(2)})
        with pytest.raises(ValueError, match="repeated"):
            st_.write(np.array([1, 1]), results([1, 1]))
        with pytest.raises(ValueError, match=r"\[0, 40\)"):
            st_.write(np.array([40]), results([40]))
        with pytest.raises(ValueError, match="0/1"):
            st_.write(np.array([1]), {"cot": [1.0], "speed": [1.0], "failed": [0.5]})
        with pytest.raises(ValueError, match="shape"):
            st_.write(np.array([1, 2]), {"cot": [1.0], "speed": [1.0, 2], "failed": [0, 1]})
        assert st_.n_done == 0


def test_sweep_without_axes_is_scalar(tmp_path):
    s = spec('robot = "minitaur"\ngait = "ellipse"\n')
    path = tmp_path / "one.h5"
    with open_store(path, s, METRICS, VERSIONS) as st_:
        np.testing.assert_array_equal(st_.missing(), [0])
        st_.write(np.array([0]), {"cot": [2.5], "speed": [0.3], "failed": [0]})
        assert st_.missing().size == 0
        st_.finish()
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds["cot"].dims == () and float(ds["cot"]) == 2.5 and int(ds["done"]) == 1


def test_changed_spec_is_refused_naming_keys(tmp_path):
    path = tmp_path / "run.h5"
    with open_store(path, spec(), METRICS, VERSIONS) as st_:
        st_.write(np.arange(5), results(np.arange(5)))
    changed = spec(TEXT.replace("duration = 2.0", "duration = 3.0")
                   .replace("[0.25, 1.0, 4]", "[0.25, 1.0, 6]"))
    before = path.read_bytes()
    with pytest.raises(UserError) as e:
        open_store(path, changed, METRICS, VERSIONS)
    msg = str(e.value)
    assert msg.startswith(f"{path}: holds results of a different spec")
    assert "differs in: axes.ellipse.period, duration" in msg and "\n" not in msg
    assert path.read_bytes() == before
    # A different name/description is the same sweep: resumed, not refused.
    with open_store(path, spec(TEXT.replace("store-test", "renamed")), METRICS, VERSIONS) as st_:
        assert st_.resumed and st_.n_done == 5
    with open_store(path, changed, METRICS, VERSIONS, overwrite=True) as st_:
        assert not st_.resumed and st_.n_done == 0 and st_.shape == (2, 6, 5)
    assert read_results(path)[2]["spec_hash"] == changed.content_hash()


def test_overwrite_restarts_even_the_same_spec(tmp_path):
    path = tmp_path / "run.h5"
    with open_store(path, spec(), METRICS, VERSIONS) as st_:
        st_.write(np.arange(5), results(np.arange(5)))
    with open_store(path, spec(), METRICS, VERSIONS, overwrite=True) as st_:
        assert not st_.resumed and st_.n_done == 0


def test_other_metrics_are_refused(tmp_path):
    path = tmp_path / "run.h5"
    open_store(path, spec(), METRICS, VERSIONS).close()
    with pytest.raises(UserError, match=r"holds metrics cot, speed, failed but this evaluation "
                                        r"computes cot, failed"):
        open_store(path, spec(), (METRICS[0], METRICS[2]), VERSIONS)


def _truncated_copy(tmp_path) -> Path:
    good = tmp_path / "good.h5"
    with open_store(good, spec(), METRICS, VERSIONS) as st_:
        st_.write(np.arange(10), results(np.arange(10)))
    bad = tmp_path / "truncated.h5"
    bad.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    return bad


@pytest.mark.parametrize("make, expected", [
    (lambda p: p.write_bytes(os.urandom(4096)), "not a readable HDF5 file"),
    (lambda p: p.write_bytes(b""), "not a readable HDF5 file"),
    (lambda p: h5py.File(p, "w").close(), "not a gaitjax results file (missing attribute"),
    (lambda p: p.write_text("robot = 'minitaur'\n"), "not a readable HDF5 file"),
])
def test_unreadable_file_is_refused_and_left_untouched(tmp_path, make, expected):
    path = tmp_path / "x.h5"
    make(path)
    before = path.read_bytes()
    with pytest.raises(UserError) as e:
        open_store(path, spec(), METRICS, VERSIONS)
    assert str(e.value).startswith(f"{path}: ") and expected in str(e.value)
    assert "\n" not in str(e.value)
    assert path.read_bytes() == before
    with pytest.raises(UserError, match=f"^{path}: "):
        read_results(path)
    with open_store(path, spec(), METRICS, VERSIONS, overwrite=True) as st_:
        assert st_.n_done == 0
    assert read_results(path)[2]["spec_hash"] == spec().content_hash()


def test_truncated_file_is_refused(tmp_path):
    bad = _truncated_copy(tmp_path)
    before = bad.read_bytes()
    for call in (lambda: open_store(bad, spec(), METRICS, VERSIONS), lambda: read_results(bad)):
        with pytest.raises(UserError, match=f"^{bad}: not a readable HDF5 file .*truncated"):
            call()
    assert bad.read_bytes() == before


def test_missing_dataset_is_refused(tmp_path):
    path = tmp_path / "x.h5"
    open_store(path, spec(), METRICS, VERSIONS).close()
    with h5py.File(path, "r+") as f:
        del f["speed"]
    with pytest.raises(UserError, match=f"^{path}: not a gaitjax results file .*'speed'"):
        open_store(path, spec(), METRICS, VERSIONS)


def test_bad_directories_are_refused_before_anything_is_written(tmp_path):
    missing = tmp_path / "no" / "such" / "dir" / "r.h5"
    with pytest.raises(UserError, match=f"^{missing}: directory .* does not exist"):
        open_store(missing, spec(), METRICS, VERSIONS)
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match=f"^{tmp_path}/file/r.h5: directory .* is not a directory"):
        open_store(tmp_path / "file" / "r.h5", spec(), METRICS, VERSIONS)
    with pytest.raises(UserError, match="is a directory, not a results file"):
        open_store(tmp_path, spec(), METRICS, VERSIONS)
    assert [p.name for p in tmp_path.iterdir()] == ["file"]  # nothing was created


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root can write into read-only directories")
def test_read_only_directory_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(UserError, match=f"^{ro}/r.h5: cannot create results file"):
            open_store(ro / "r.h5", spec(), METRICS, VERSIONS)
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_unwritable_directory_is_refused():
    # /proc/self refuses new files even for root.
    with pytest.raises(UserError, match="^/proc/self/r.h5: cannot create results file"):
        open_store("/proc/self/r.h5", spec(), METRICS, VERSIONS)


CHILD = textwrap.dedent("""
    import os, signal, sys, time
    import numpy as np
    sys.path[:0] = [{repo!r}, {tests!r}]
    from test_store import METRICS, VERSIONS, results, spec
    from gaitjax.store.sweep import open_store
    st = open_store({path!r}, spec(), METRICS, VERSIONS)
    st.write(np.arange(0, 9), results(np.arange(0, 9)))
    st.write(np.arange(9, 17), results(np.arange(9, 17)))
    print("written", flush=True)
    if {hold}:
        time.sleep(60)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def _child(path, hold):
    code = CHILD.format(repo=str(REPO), tests=str(REPO / "tests"), path=str(path), hold=hold)
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)


def test_killed_writer_leaves_a_readable_resumable_file(tmp_path):
    path = tmp_path / "killed.h5"
    with _child(path, hold=False) as p:
        assert p.stdout.readline().strip() == "written"
        assert p.wait(timeout=60) == -signal.SIGKILL
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert int(ds["done"].sum()) == 17
        np.testing.assert_allclose(ds["cot"].values.reshape(-1)[:17], np.arange(17) * 0.5 + 1)
    with open_store(path, spec(), METRICS, VERSIONS) as st_:
        assert st_.resumed
        np.testing.assert_array_equal(st_.missing(), np.arange(17, 40))


def test_file_in_use_is_refused_but_readable_as_snapshot(tmp_path):
    path = tmp_path / "busy.h5"
    with _child(path, hold=True) as p:
        try:
            assert p.stdout.readline().strip() == "written"
            for overwrite in (False, True):
                with pytest.raises(UserError, match=f"^{path}: in use by another process"):
                    open_store(path, spec(), METRICS, VERSIONS, overwrite=overwrite)
            _, data, _ = read_results(path)
            assert data["done"].sum() == 17
        finally:
            p.kill()
