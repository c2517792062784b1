"""The gaitjax command end to end: a 3 x 3 sweep, its HDF5 file, plots, resume, user errors."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import BATCH, DURATION, SETTLE, assert_every_group_opens

SPEC_3X3 = textwrap.dedent(f"""
    name = "cli-3x3"
    robot = "minitaur"
    gait = "ellipse"
    duration = {DURATION}
    settle = {SETTLE}
    seed = 7

    [fixed]
    ellipse.symmetry = "antisymmetric"
    ellipse.a = 0.3
    ellipse.b = 0.2

    [[axes]]
    param = "ellipse.period"
    linspace = [0.3, 0.5, 3]

    [[axes]]
    param = "ellipse.lag"
    values = ["0.5pi", "pi", "1.5pi"]
""")


def gaitjax(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "gaitjax.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, evaluator):
    from gaitjax.cli import main

    d = tmp_path_factory.mktemp("cli")
    spec = write(d, "s.toml", SPEC_3X3)
    out, png = str(d / "s.h5"), str(d / "s.png")
    rc = main(["sweep", spec, "-o", out, "--chunk", str(BATCH), "--plot", png, "-q"])
    return {"rc": rc, "spec": spec, "out": out, "png": png, "dir": d}


def test_sweep_writes_hdf5_that_xarray_opens_with_the_right_shape_and_units(swept):
    import xarray as xr

    assert swept["rc"] == 0
    with xr.open_dataset(swept["out"], engine="h5netcdf") as ds:
        assert ds["cot"].dims == ("ellipse.period", "ellipse.lag")
        assert ds["cot"].shape == (3, 3)
        assert ds["ellipse.period"].attrs["units"] == "s"
        assert ds["ellipse.lag"].attrs["units"] == "rad"
        np.testing.assert_allclose(ds["ellipse.lag"].values, [0.5 * np.pi, np.pi, 1.5 * np.pi])
        assert ds["distance"].attrs["units"] == "m"
        assert int(ds.attrs["seed"]) == 7
        assert "mujoco" in str(ds.attrs["versions"])
        cot = ds["cot"].values
        failed = ds["failed"].values
        assert not np.isnan(cot).any()
        assert set(np.unique(failed)) <= {0, 1}
        assert np.all(np.isinf(cot[failed == 1]))
        # the trot (lag pi) at 0.3 s moves forward
        assert ds["distance"].sel({"ellipse.period": 0.3, "ellipse.lag": np.pi}, method="nearest") > 0.3
    # a CF file that plain xarray opens (no engine given), every unit a UDUNITS-2 unit
    assert_every_group_opens(swept["out"])
    with xr.open_dataset(swept["out"]) as ds:
        assert ds.attrs["Conventions"] == "CF-1.10" and ds.attrs["title"].startswith("gaitjax sweep cli-3x3")
        assert ds.attrs["source"].startswith("gaitjax ") and "MuJoCo MJX" in ds.attrs["source"]


def test_sweep_matches_direct_evaluation(swept, evaluator):
    """The CLI's grid ordering and keys agree with evaluating the same points directly."""
    import h5py

    from gaitjax.rollout import rollout_keys

    periods, lags = np.linspace(0.3, 0.5, 3), np.array([0.5, 1.0, 1.5]) * np.pi
    P, L = np.meshgrid(periods, lags, indexing="ij")
    n = P.size
    pad = np.r_[np.arange(n), np.full(2 * BATCH - n, n - 1)][:BATCH]
    flat = {"ellipse.period": P.ravel()[pad], "ellipse.lag": L.ravel()[pad],
            "ellipse.symmetry": np.ones(BATCH), "ellipse.a": np.full(BATCH, 0.3),
            "ellipse.b": np.full(BATCH, 0.2)}
    direct = evaluator.evaluate(flat, rollout_keys(7, pad))
    with h5py.File(swept["out"], "r") as f:
        stored = f["distance"][()].ravel()
    np.testing.assert_allclose(stored[:BATCH], direct["distance"], rtol=1e-5, atol=1e-6)


def test_plot_png_written(swept):
    import matplotlib.image as mpimg

    img = mpimg.imread(swept["png"])
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # not a blank canvas


def test_rerun_of_a_complete_sweep_computes_nothing(swept, capsys):
    from gaitjax.cli import main

    rc = main(["sweep", swept["spec"], "-o", swept["out"], "--chunk", str(BATCH), "-q"])
    assert rc == 0
    assert "already complete" in capsys.readouterr().err


def test_interrupted_sweep_resumes_to_the_same_numbers(swept, evaluator):
    import h5py

    from gaitjax.registry import REGISTRY
    from gaitjax.runner import run_sweep
    from gaitjax.sweep.spec import load_spec

    spec = load_spec(swept["spec"], REGISTRY)
    out = str(swept["dir"] / "resumed.h5")

    def stop_after_first(done, total):
        raise KeyboardInterrupt

    rep = run_sweep(spec, out, chunk=BATCH, progress=False, on_chunk=stop_after_first)
    assert rep.interrupted and rep.computed == BATCH
    rep = run_sweep(spec, out, chunk=BATCH, progress=False)
    assert rep.done_before == BATCH and rep.computed == spec.size - BATCH and rep.complete
    with h5py.File(out, "r") as a, h5py.File(swept["out"], "r") as b:
        for name in ("cot", "distance", "energy_elec", "failed"):
            np.testing.assert_array_equal(a[name][()], b[name][()], err_msg=name)


def test_info_describes_the_file(swept):
    r = gaitjax("info", swept["out"])
    assert r.returncode == 0, r.stderr
    assert "axis ellipse.period: 3 values" in r.stdout
    assert "9/9 done" in r.stdout


@pytest.mark.parametrize("body, needle", [
    ('robot = "minitaur"\ngait = "ellipse"\n[fixed]\nellipse.perod = 0.3\n',
     "unknown parameter 'ellipse.perod'"),
    ('robot = "minitaur"\ngait = "ellipse"\n[[axes]]\nparam = "ellipse.period"\nlinspace = [-1, 1, 3]\n',
     "below its lower bound"),
    ('robot = "minitaur"\ngait = "ellipse"\n[[axes]]\nparam = "ellipse.period"\nlinspace = [0.3, 1, 0]\n',
     "ellipse.period"),
    ('robot = "hexapod"\ngait = "ellipse"\n', "unknown robot 'hexapod'"),
    ('robot = "minitaur"\ngait = "ellipse"\nduration = 1x\n', "invalid TOML"),
])
def test_user_mistakes_exit_2_with_one_line(tmp_path, body, needle):
    spec = write(tmp_path, "bad.toml", body)
    r = gaitjax("sweep", spec, "-o", str(tmp_path / "x.h5"))
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if line.strip() and "warp" not in line]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("gaitjax: error:") and needle in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "x.h5").exists()


def test_unknown_parameter_lists_the_valid_names(tmp_path):
    spec = write(tmp_path, "bad.toml", 'robot = "minitaur"\ngait = "ellipse"\n[fixed]\nservo.kq = 1\n')
    r = gaitjax("check", spec)
    assert r.returncode == 2
    assert "servo.kp" in r.stderr and "ellipse.period" in r.stderr


@pytest.mark.parametrize("args", [("sweep", "no/such/spec.toml"), ("plot", "no_such.h5"),
                                  ("info", "no_such.h5"), ("sweep",), ("frobnicate",)])
def test_missing_files_and_bad_usage_exit_2(tmp_path, args):
    r = gaitjax(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "gaitjax: error:" in r.stderr


def test_unwritable_output_is_refused_before_any_compute(tmp_path, swept):
    r = gaitjax("sweep", swept["spec"], "-o", str(tmp_path / "no" / "such" / "dir" / "x.h5"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr


def test_regions_prints_a_table_of_the_low_cost_regions(swept):
    r = gaitjax("regions", swept["out"], "--factor", "100")
    assert r.returncode == 0, r.stderr
    head, rule, *rows = r.stdout.splitlines()
    assert head.split() == ["panel", "cot", "at", "cells", "gait"] and set(rule.replace(" ", "")) == {"-"}
    assert rows and all(line.startswith("all ") and "ellipse.period=" in line for line in rows)


def test_params_lists_every_parameter():
    r = gaitjax("params", "minitaur", "ellipse")
    assert r.returncode == 0
    for name in ("ellipse.period", "ellipse.lag", "ellipse.symmetry", "servo.kp", "ground.friction"):
        assert name in r.stdout


def test_seed_override_is_an_independent_repeat(swept, tmp_path):
    """--seed gives the same grid other rollout noise, is recorded, and a file of the spec's own
    seed is not resumed with another."""
    import h5py

    from gaitjax.cli import main

    out = str(tmp_path / "seed8.h5")
    assert main(["sweep", swept["spec"], "-o", out, "--chunk", str(BATCH), "--seed", "8", "-q"]) == 0
    with h5py.File(swept["out"], "r") as f7, h5py.File(out, "r") as f8:
        assert int(f7.attrs["seed"]) == 7 and int(f8.attrs["seed"]) == 8
        a, b = f7["distance"][()], f8["distance"][()]
        assert a.shape == b.shape and not np.array_equal(a, b)  # other initial velocities
    r = gaitjax("sweep", swept["spec"], "-o", out, "-q")  # the spec's seed 7 on the seed-8 file
    assert r.returncode == 2 and "Traceback" not in r.stderr and "seed" in r.stderr
    r = gaitjax("sweep", swept["spec"], "-o", str(tmp_path / "x.h5"), "--seed", "-1")
    assert r.returncode == 2 and "--seed" in r.stderr and "Traceback" not in r.stderr


def test_study_command_runs_the_studies_with_one_line_errors(capsys):
    """gaitjax study NAME hands its options to the study; mistakes are one line, status 2."""
    from gaitjax.cli import main

    assert main(["study", "biped", "-o", "biped.h5", "--trials", "0"]) == 2
    assert main(["study", "rise", "--trials", "0", "-o", "/nonexistent/x.h5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("gaitjax: error: ") for e in err)
    with pytest.raises(SystemExit) as e:
        main(["study", "nope"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid choice: 'nope'" in err[0]
    with pytest.raises(SystemExit) as e:
        main(["study", "rise", "--bogus"])
    assert e.value.code == 2 and "gaitjax study rise --help" in capsys.readouterr().err
