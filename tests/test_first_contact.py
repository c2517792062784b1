"""What a new user meets first: the shipped examples by name, gaitjax examples, --version,
python -m gaitjax, a quiet MJX import, a closed output pipe, one-line mistakes, gaitjax.run and
choice labels in Python, the progress lines of diagram and render.

Only two things here compile MJX: one tiny sweep through ``gaitjax.run`` and one recorded
rollout for ``gaitjax diagram`` (the render test reuses its compiled recorder)."""

import importlib.util
import os
import subprocess
import sys
import textwrap
import tomllib
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = sorted((ROOT / "sweeps").glob("*.toml"))
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

TINY = textwrap.dedent("""
    name = "first-contact-tiny"
    description = "two symmetries x two periods, a second each"
    robot = "minitaur"
    gait = "ellipse"
    duration = 1.0
    settle = 0.2
    seed = 3

    [fixed]
    ellipse.lag = "pi"

    [[axes]]
    param = "ellipse.symmetry"
    values = ["symmetric", "antisymmetric"]

    [[axes]]
    param = "ellipse.period"
    values = [0.3, 0.4]
""")


def cli(*args, cwd=None, **kw):
    """``python -m gaitjax ARGS`` (the package's __main__) in ``cwd``."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "gaitjax", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=180, env=env, **kw)


def one_error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("gaitjax: error: "), stderr
    assert "Traceback" not in stderr
    return lines[0]


# ----------------------------------------------------------------------------------------------
# The examples: shipped, listed, addressable by name, copied


def test_examples_lists_every_shipped_spec_with_its_description(capsys):
    from gaitjax.cli import main

    assert main(["examples"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == [p.stem for p in SWEEPS]
    cpu = next(line for line in out if line.startswith("minitaur_cpu "))
    desc = tomllib.loads((ROOT / "sweeps" / "minitaur_cpu.toml").read_text())["description"]
    assert cpu.endswith(desc)


def test_examples_name_prints_the_spec_and_lists_the_notebooks(capsys):
    from gaitjax.cli import main

    assert main(["examples", "minitaur_cpu"]) == 0
    assert capsys.readouterr().out == (ROOT / "sweeps" / "minitaur_cpu.toml").read_text()
    assert main(["examples", "notebooks"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == [p.stem for p in NOTEBOOKS]
    assert "Getting started" in next(line for line in out if line.startswith("getting_started"))


def test_a_spec_name_resolves_to_the_shipped_example_and_a_real_file_wins(tmp_path, monkeypatch):
    from gaitjax.shipped import resolve_spec

    monkeypatch.chdir(tmp_path)
    cpu = ROOT / "sweeps" / "minitaur_cpu.toml"
    for name in ("minitaur_cpu", "minitaur_cpu.toml", "minitaur-cpu", "sweeps/minitaur_cpu.toml"):
        assert Path(resolve_spec(name)).resolve() == cpu, name
    assert resolve_spec("no/such/spec.toml") == "no/such/spec.toml"  # the loader says not found
    (tmp_path / "minitaur_cpu.toml").write_text("# my own\n")  # a copy, edited: it wins
    assert resolve_spec("minitaur_cpu") == "minitaur_cpu.toml"
    assert resolve_spec("minitaur_cpu.toml") == "minitaur_cpu.toml"
    (tmp_path / "minitaur_cpu").write_text("# a file without suffix\n")
    assert resolve_spec("minitaur_cpu") == "minitaur_cpu"


def test_check_runs_an_example_by_name_outside_the_tree(tmp_path):
    r = cli("check", "minitaur_cpu", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "ok: minitaur / ellipse, grid 2 x 8 x 8 = 128 rollouts" in r.stdout
    assert "warp" not in r.stdout + r.stderr  # MJX's import is quiet


@pytest.mark.parametrize("cmd", ["sweep", "check", "optimize", "refine", "diagram", "render"])
def test_an_unknown_name_is_one_line_with_the_close_ones_and_status_2(cmd, capsys, tmp_path,
                                                                      monkeypatch):
    from gaitjax.cli import main

    monkeypatch.chdir(tmp_path)
    assert main([cmd, "minitaur_cp"]) == 2
    err = one_error_line(capsys.readouterr().err)
    assert "minitaur_cp:" in err and "minitaur_cpu" in err and "gaitjax examples" in err
    assert not list(tmp_path.iterdir())


def test_examples_copy_never_overwrites(tmp_path, capsys):
    from gaitjax.cli import main

    assert main(["examples", "minitaur_cpu", "--copy", "-o", str(tmp_path / "new" / "dir")]) == 0
    copied = tmp_path / "new" / "dir" / "minitaur_cpu.toml"
    assert copied.read_text() == (ROOT / "sweeps" / "minitaur_cpu.toml").read_text()
    capsys.readouterr()
    copied.write_text("# edited\n")
    assert main(["examples", "minitaur_cpu", "-o", str(copied.parent)]) == 2
    err = one_error_line(capsys.readouterr().err)
    assert str(copied) in err and "already exists" in err
    assert copied.read_text() == "# edited\n"
    # all: every spec or none (one of them exists already)
    assert main(["examples", "all", "-o", str(copied.parent)]) == 2
    assert "already exists" in one_error_line(capsys.readouterr().err)
    assert [p.name for p in copied.parent.iterdir()] == ["minitaur_cpu.toml"]
    assert main(["examples", "all", "--copy", "-o", str(tmp_path / "all")]) == 0
    assert sorted(p.name for p in (tmp_path / "all").iterdir()) == [p.name for p in SWEEPS]
    assert main(["examples", "notebooks", "--copy", "-o", str(tmp_path / "nb")]) == 0
    assert sorted(p.name for p in (tmp_path / "nb").iterdir()) == [p.name for p in NOTEBOOKS]
    capsys.readouterr()
    assert main(["examples", "nope", "--copy", "-o", str(tmp_path / "x")]) == 2
    assert "no example 'nope'" in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "x").exists()


def test_a_copied_example_still_finds_its_shipped_robot_description(tmp_path, capsys):
    """example_quad3.toml names its robot by a path relative to sweeps/ (../models/...): a copy
    elsewhere loads the shipped description file."""
    from gaitjax.cli import main
    from gaitjax.registry import REGISTRY
    from gaitjax.sweep.spec import load_spec

    assert main(["examples", "example_quad3", "-o", str(tmp_path)]) == 0
    spec = load_spec(tmp_path / "example_quad3.toml", REGISTRY)
    assert Path(spec.robot) == (ROOT / "models" / "examples" / "quad3.toml").resolve()
    # a path that is neither there nor shipped is still reported as not found
    (tmp_path / "bad.toml").write_text('robot = "../models/examples/nope.toml"\ngait = "ellipse"\n')
    capsys.readouterr()
    assert main(["check", str(tmp_path / "bad.toml")]) == 2
    assert "robot description '../models/examples/nope.toml' not found" in capsys.readouterr().err


def test_the_wheel_ships_the_examples_notebooks_and_licence():
    """pyproject's package-dir and package-data carry sweeps/ and notebooks/ into the package
    (gaitjax.examples, gaitjax.examples.notebooks), and the licence is an SPDX expression."""
    pp = tomllib.loads((ROOT / "pyproject.toml").read_text())
    st = pp["tool"]["setuptools"]
    assert st["package-dir"]["gaitjax.examples"] == "sweeps"
    assert st["package-dir"]["gaitjax.examples.notebooks"] == "notebooks"
    assert {"gaitjax.examples", "gaitjax.examples.notebooks"} <= set(st["packages"])
    assert st["package-data"]["gaitjax.examples"] == ["*.toml"]
    assert st["package-data"]["gaitjax.examples.notebooks"] == ["*.ipynb"]
    assert pp["project"]["license"] == "Apache-2.0"
    assert pp["project"]["license-files"] == ["LICENSE"]
    assert any(r.replace(" ", "").startswith("setuptools>=77") for r in pp["build-system"]["requires"])
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "END OF TERMS AND CONDITIONS" in text


def test_installed_layout_finds_the_examples_beside_the_models(tmp_path, monkeypatch):
    """In a wheel the specs are gaitjax/examples/*.toml next to gaitjax/models: the shipped
    example_quad3.toml's relative robot path resolves there too."""
    import gaitjax.shipped as shipped

    pkg = tmp_path / "gaitjax"
    (pkg / "examples" / "notebooks").mkdir(parents=True)
    (pkg / "models" / "examples").mkdir(parents=True)
    for p in SWEEPS:
        (pkg / "examples" / p.name).write_text(p.read_text())
    (pkg / "examples" / "notebooks" / "a.ipynb").write_text("{}")
    (pkg / "models" / "examples" / "quad3.toml").write_text("")
    monkeypatch.setattr(shipped, "_PACKAGE", pkg)
    monkeypatch.setattr(shipped, "_TREE", tmp_path)  # no pyproject.toml: not a source tree
    assert shipped.examples_dir() == pkg / "examples"
    assert [p.name for p in shipped.example_notebooks()] == ["a.ipynb"]
    assert shipped.example_spec("minitaur_cpu") == pkg / "examples" / "minitaur_cpu.toml"
    quad3 = pkg / "examples" / "example_quad3.toml"
    rel = tomllib.loads(quad3.read_text())["robot"]
    assert (quad3.parent / rel).resolve() == (pkg / "models" / "examples" / "quad3.toml").resolve()
    assert shipped.shipped_model("elsewhere/models/examples/quad3.toml") == pkg / "models" / "examples" / "quad3.toml"
    assert shipped.shipped_model("models/../../x.toml") is None


# ----------------------------------------------------------------------------------------------
# --version, python -m gaitjax, quiet imports, pipes, one-line mistakes


def test_version_comes_from_the_package_metadata():
    import gaitjax

    assert gaitjax.__version__ == metadata.version("gaitjax")
    assert '__version__ = "' not in (ROOT / "gaitjax" / "__init__.py").read_text()
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"gaitjax {metadata.version('gaitjax')}"


def test_import_gaitjax_stays_light():
    code = "import sys, gaitjax; gaitjax.run; print(sorted(m for m in ('jax', 'mujoco', 'xarray') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       cwd=ROOT)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


@pytest.mark.skipif(importlib.util.find_spec("warp") is not None, reason="warp installed: no lines")
def test_mjx_warp_lines_are_dropped():
    code = "import gaitjax\nfrom mujoco import mjx\nimport mujoco.mjx.warp\nprint('ok')"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=ROOT)
    assert r.returncode == 0 and r.stdout == "ok\n" and "warp" not in r.stderr, r.stdout + r.stderr
    # without gaitjax first, MJX prints them (so the test above tests something)
    r = subprocess.run([sys.executable, "-c", "from mujoco import mjx"], capture_output=True,
                       text=True, timeout=120, cwd=ROOT)
    assert "Failed to import warp" in r.stdout + r.stderr


def test_a_closed_output_pipe_ends_quietly():
    """gaitjax params | head -1: the reader is gone; no traceback, status 141 (as SIGPIPE)."""
    read, write = os.pipe()
    os.close(read)  # the reader has gone before the first write: deterministic EPIPE
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        r = subprocess.run([sys.executable, "-m", "gaitjax", "params"], stdout=write,
                           stderr=subprocess.PIPE, text=True, timeout=120, env=env)
    finally:
        os.close(write)
    assert r.returncode == 141 and r.stderr == "", r.stderr


def test_params_names_an_unknown_robot_and_the_known_ones(capsys):
    from gaitjax.cli import main

    assert main(["params", "spot"]) == 2
    err = one_error_line(capsys.readouterr().err)
    assert "unknown robot 'spot'" in err and "minitaur" in err and "rhex" in err
    assert main(["params", "minitaur", "ellipse"]) == 0
    assert "ellipse.symmetry" in capsys.readouterr().out


# ----------------------------------------------------------------------------------------------
# From Python: gaitjax.run, choice labels


def test_choice_labels_fill_like_their_numbers():
    from gaitjax.registry import REGISTRY

    ps = REGISTRY.param_set("minitaur", "ellipse")
    sym = ps["ellipse.symmetry"]
    anti, same = sym.to_number("antisymmetric"), sym.to_number("symmetric")
    f = ps.fill({"ellipse.symmetry": "antisymmetric"})
    assert f["ellipse.symmetry"].shape == () and f["ellipse.symmetry"] == anti
    f = ps.fill({"ellipse.symmetry": np.array(["symmetric", "antisymmetric"]),
                 "ellipse.period": [0.3, 0.4]})
    np.testing.assert_array_equal(f["ellipse.symmetry"], np.float32([same, anti]))
    f = ps.fill({"ellipse.symmetry": ["symmetric", anti]})  # labels and numbers mixed
    np.testing.assert_array_equal(f["ellipse.symmetry"], np.float32([same, anti]))
    with pytest.raises(ValueError, match="unknown choice 'sideways'"):
        ps.fill({"ellipse.symmetry": ["sideways"]})


def test_evaluator_takes_choice_labels():
    """Evaluator.evaluate's parameters (full_params, no compile needed) accept labels."""
    from gaitjax.registry import get_evaluator

    ev = get_evaluator("minitaur", "ellipse", 0.5, 0.1)
    by_label = ev.full_params({"ellipse.symmetry": ["symmetric", "antisymmetric"]}, 2)
    sym = ev.param_set["ellipse.symmetry"]
    by_number = ev.full_params({"ellipse.symmetry": [sym.to_number("symmetric"),
                                                     sym.to_number("antisymmetric")]}, 2)
    np.testing.assert_array_equal(by_label["ellipse"]["symmetry"], by_number["ellipse"]["symmetry"])


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """gaitjax.run of a tiny spec given by name, from its folder, to the default output."""
    import gaitjax

    d = tmp_path_factory.mktemp("api")
    (d / "tiny.toml").write_text(TINY)
    cwd = os.getcwd()
    os.chdir(d)
    try:
        ds = gaitjax.run("tiny", chunk=4, progress=False)
    finally:
        os.chdir(cwd)
    return d, ds


def test_run_returns_the_results_as_a_dataset(ran):
    d, ds = ran
    assert ds["cot"].dims == ("ellipse.symmetry", "ellipse.period")
    assert list(ds["ellipse.symmetry"].values) == ["symmetric", "antisymmetric"]
    np.testing.assert_allclose(ds["ellipse.period"].values, [0.3, 0.4])
    assert ds["ellipse.period"].attrs["units"] == "s"
    assert int(ds["done"].sum()) == 4
    assert not np.isnan(ds["cot"].values).any()


def test_run_writes_the_default_output_and_closes_it(ran):
    import h5py

    d, ds = ran
    out = d / "first-contact-tiny.h5"  # <spec name>.h5, as gaitjax sweep writes
    assert out.is_file()
    with h5py.File(out, "r+") as f:  # not held open by the returned Dataset
        assert f.attrs["name"] == "first-contact-tiny"


def test_run_of_a_complete_file_reads_it_again(ran):
    import gaitjax

    d, ds = ran
    again = gaitjax.run(d / "tiny.toml", out=d / "first-contact-tiny.h5", progress=False)
    np.testing.assert_array_equal(again["cot"].values, ds["cot"].values)


def test_run_refuses_mistakes_in_one_line():
    import gaitjax
    from gaitjax.errors import UserError

    with pytest.raises(UserError, match="did you mean minitaur_cpu"):
        gaitjax.run("minitaur_cp")
    with pytest.raises(UserError, match="gaitjax optimize"):
        gaitjax.run("minitaur_refined_cmaes")


# ----------------------------------------------------------------------------------------------
# Progress lines of diagram and render


def test_stage_line_ticks_while_a_silent_step_runs(capsys):
    import time

    from gaitjax.cli import _stage

    with _stage("gaitjax: a step", True):
        time.sleep(1.2)
    assert "gaitjax: a step: 00:01" in capsys.readouterr().err
    with _stage("gaitjax: a step", False):
        pass
    assert capsys.readouterr().err == ""


@pytest.fixture(scope="module")
def tiny_spec(tmp_path_factory):
    d = tmp_path_factory.mktemp("diagram")
    (d / "tiny.toml").write_text(TINY)
    return d / "tiny.toml"


def test_diagram_shows_its_progress_unless_quiet(tiny_spec, capsys):
    from gaitjax.cli import main

    png = tiny_spec.with_suffix(".png")
    at = "symmetry=antisymmetric,period=0.3"
    assert main(["diagram", str(tiny_spec), "--at", at, "-o", str(png)]) == 0
    err = capsys.readouterr().err
    assert "gaitjax: recording 1 s of first-contact-tiny (compile and run)" in err and png.is_file()
    png.unlink()
    assert main(["diagram", str(tiny_spec), "--at", at, "-o", str(png), "-q"]) == 0
    assert "recording" not in capsys.readouterr().err and png.is_file()


def test_render_shows_its_progress_unless_quiet(tiny_spec, capsys):
    """The recording line and the frames' bar (the recorder compiled by the diagram test)."""
    from gaitjax.cli import main

    gif = tiny_spec.with_suffix(".gif")
    args = ["render", str(tiny_spec), "--at", "symmetry=antisymmetric,period=0.3", "-o", str(gif),
            "--fps", "10", "--width", "32", "--height", "32"]
    rc = main(args)
    err = capsys.readouterr().err
    if rc == 2 and "OpenGL" in err:
        pytest.skip(f"no offscreen OpenGL here: {err.strip()}")
    assert rc == 0 and gif.is_file(), err
    assert "gaitjax: recording 1 s of" in err and "gaitjax: rendering" in err
    assert "frames at 10 fps" in err
    gif.unlink()
    assert main([*args, "-q"]) == 0 and gif.is_file()
    err = capsys.readouterr().err
    assert "recording" not in err and "rendering" not in err and "frames at 10 fps" in err
