"""A resumed sweep cannot drift: it runs in the chunk it was started with.

A sweep started with --chunk BATCH is killed by the test hook after its first chunk (SIGTERM:
it stops after the chunk in flight); resuming it with another --chunk is refused (exit status
2, one line, the file untouched) because the remaining rollouts would round differently;
resuming it without --chunk runs the stored chunk and gives, bit for bit, the numbers of a
straight run in chunks of BATCH. Everything runs in process on the session's compiled
evaluator (one batch size: BATCH), so this costs no compile of its own.
"""

import hashlib
import textwrap

import h5py
import numpy as np
import pytest

from conftest import BATCH, DURATION, SETTLE

SPEC = textwrap.dedent(f"""
    name = "resume-shape"
    robot = "minitaur"
    gait = "ellipse"
    duration = {DURATION}
    settle = {SETTLE}
    seed = 5

    [fixed]
    ellipse.symmetry = "antisymmetric"
    ellipse.a = 0.3
    ellipse.b = 0.2

    [[axes]]
    param = "ellipse.period"
    values = [0.3, 0.45]

    [[axes]]
    param = "ellipse.lag"
    linspace = ["0.5pi", "1.5pi", 8]
""")
N = 16
NAMES = ("cot", "cot_mech", "distance", "speed", "energy_elec", "height", "tilt_max", "fell",
         "failed")


def sha(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def metrics(path):
    with h5py.File(path, "r") as f:
        return {m: f[m][()] for m in NAMES}, f["done"][()].astype(bool)


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("resume-shape") / "resume.toml"
    p.write_text(SPEC)
    return p


@pytest.fixture(scope="module")
def straight(spec_file, evaluator):
    """The sweep run straight through in chunks of BATCH."""
    from gaitjax.registry import REGISTRY
    from gaitjax.runner import run_sweep
    from gaitjax.sweep.spec import load_spec

    out = spec_file.parent / "straight.h5"
    rep = run_sweep(load_spec(spec_file, REGISTRY), str(out), chunk=BATCH, progress=False)
    assert rep.complete and rep.chunk == BATCH
    return out


def test_a_killed_sweep_resumes_only_in_its_own_chunk(spec_file, straight, tmp_path, capsys,
                                                      monkeypatch):
    from gaitjax.cli import EXIT_INTERRUPTED, main

    out = tmp_path / "killed.h5"
    monkeypatch.setenv("GAITJAX_TEST_KILL", "TERM@written:1")  # after the first chunk
    assert main(["sweep", str(spec_file), "-o", str(out), "--chunk", str(BATCH), "-q"]) == \
        EXIT_INTERRUPTED
    monkeypatch.delenv("GAITJAX_TEST_KILL")
    assert metrics(out)[1].sum() == BATCH
    capsys.readouterr()

    # another chunk: refused before anything is computed or written
    before = sha(out)
    assert main(["sweep", str(spec_file), "-o", str(out), "--chunk", str(BATCH // 2), "-q"]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("gaitjax: error: "), err
    assert (f"was started in chunks of {BATCH} per device on 1 device(s)" in err[0]
            and "last bits" in err[0] and "--rechunk" in err[0]), err[0]
    assert sha(out) == before

    # no --chunk: the stored one, and the numbers of the straight run, to the bit
    assert main(["sweep", str(spec_file), "-o", str(out), "-q"]) == 0
    err = capsys.readouterr().err
    assert f"computed {N - BATCH} rollouts in 1 chunk(s) of {BATCH}" in err and "stored" in err
    assert "last bits" not in err  # no note: the same shape
    a, done_a = metrics(out)
    b, done_b = metrics(straight)
    assert done_a.all() and done_b.all()
    for m in NAMES:
        np.testing.assert_array_equal(a[m], b[m], err_msg=m)
    assert (b["failed"] == 0).any()  # some gaits walk: the float comparisons mean something
