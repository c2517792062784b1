"""RiSE: the climbing model, the wall, grip and traction, and the climbing rollout.

One compiled MJX evaluator (rise + offsets, 2 s, batch 8, the profile variant) serves every
physics test here; the static checks use the C engine."""

import math

import mujoco
import numpy as np
import pytest

from gaitjax.gaits import get_gait
from gaitjax.registry import REGISTRY
from gaitjax.robots import get_robot
from gaitjax.robots.rise import GRIP_GAP, wall_gravity
from gaitjax.rollout import param_set, rollout_keys

DURATION, SETTLE, BATCH = 2.0, 0.5, 8
GOOD = {"rise.load_limit": 25.0, "rise.grip": 15.0}
FEEDBACK = {"offsets.r": 0.05, "offsets.k_c": 1.0}
ROWS = [
    dict(GOOD),  # 0 feedforward pentapod on the 75 degree wall
    dict(GOOD, **FEEDBACK),  # 1 feedback behaviour, same wall
    {"rise.grip": 0.0, "rise.load_limit": 0.0},  # 2 no grip at all: slides off
    dict(GOOD, **{"rise.wall": 0.0}),  # 3 a level floor
    dict(GOOD, **{"rise.friction": 0.2}),  # 4 a slippery wall
    {"rise.grip": 15.0, "rise.load_limit": 4.0},  # 5 feet tear out at 4 N
    dict(GOOD, **{"offsets.freq": float("nan")}),  # 6 a NaN reaches the physics
    dict(GOOD, **{"rise.wall": math.pi / 2}),  # 7 the vertical wall
]


@pytest.fixture(scope="module")
def rise():
    return get_robot("rise")


@pytest.fixture(scope="module")
def evaluator():
    from gaitjax.registry import get_evaluator

    return get_evaluator("rise", "offsets", DURATION, SETTLE)


@pytest.fixture(scope="module")
def results(evaluator, rise):
    defaults = param_set(rise, get_gait("offsets", rise)).defaults()
    names = sorted({k for r in ROWS for k in r})
    flat = {n: np.array([r.get(n, defaults[n]) for r in ROWS], np.float32) for n in names}
    return evaluator.evaluate_extras(flat, rollout_keys(0, range(BATCH)))


# ---- the model (C engine) ------------------------------------------------------------------------
def test_model_size_mass_joints(rise):
    m = rise.mj_model
    assert np.isclose(2 * m.geom("body").size[0], 0.41)
    assert np.isclose(rise.total_mass, 2.8)
    assert m.nu == 12 and len(rise.legs) == 6
    for leg in rise.legs:  # the crank moves the foot along the wall, the wing lifts it off
        assert abs(m.jnt_axis[m.joint(f"{leg}_crank").id][2]) == 1.0
        assert abs(m.jnt_axis[m.joint(f"{leg}_wing").id][0]) == 1.0
    assert rise.sensor_adr.shape == (6, 3)


def test_wall_angle_is_gravity(rise):
    g75 = np.asarray(wall_gravity(math.radians(75.0)))
    assert np.isclose(np.linalg.norm(g75), 9.81)
    assert np.allclose(np.asarray(wall_gravity(math.pi / 2)), [-9.81, 0.0, 0.0], atol=1e-6)
    assert g75[0] < 0 and g75[2] < 0  # down the wall, and into it (the wall leans back)


def _hang(rise, angle, grip, steps=400):
    """Hold the standing pose on the wall in the C engine, every foot gripping; returns the
    tractions (6,) from the rollout's own formula and the body's slide (m)."""
    from gaitjax.robots.rise import traction_of

    m = mujoco.MjModel.from_xml_path(str(rise.path))
    m.opt.gravity[:] = np.asarray(wall_gravity(angle))
    d = mujoco.MjData(m)
    d.qpos[:] = rise.stand_qpos()
    aq, av, wing = rise.act_qpos, rise.act_qvel, rise.wing_act
    tgt = np.zeros(12)
    tgt[wing] = -0.05
    for _ in range(steps):
        mujoco.mj_forward(m, d)
        touching = d.site_xpos[rise.foot_site_ids, 2] - rise.foot_radius < GRIP_GAP
        d.xfrc_applied[:] = 0.0
        d.xfrc_applied[rise.foot_body_ids, 2] = -grip * touching
        d.ctrl[:] = np.clip(8.0 * (tgt - d.qpos[aq]) - 0.2 * d.qvel[av], -2.5, 2.5)
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    return np.asarray(traction_of(rise, d)), float(d.qpos[0])


def test_traction_sensors_carry_the_weight(rise):
    """Standing on the 75 degree wall, the six tractions add up to the weight's component down
    the wall (less the feet's own, below the sensors), each positive."""
    a = math.radians(75.0)
    tr, x = _hang(rise, a, grip=15.0)
    feet = 6 * 0.03
    assert np.sum(tr) == pytest.approx((2.8 - feet) * 9.81 * math.sin(a), rel=0.03)
    assert np.all(tr > 0.5)
    assert abs(x) < 0.01  # and the grip holds it
    _, x_free = _hang(rise, a, grip=0.0)
    assert x_free < -0.05  # without grip it slides down


# ---- the climbing rollout (MJX) ------------------------------------------------------------------
def test_feedforward_and_feedback_climb_75(results):
    out, ex = results
    for i in (0, 1):
        assert out["fell"][i] == 0 and out["failed"][i] == 0
        assert out["distance"][i] > 0.04, out["distance"][i]  # up the wall over 1.5 s
    assert ex["n_tears"][0] == 0
    ff0 = np.array([2, 4, 0, 5, 1, 3]) / 6.0
    assert np.allclose(ex["rho"][0], ff0, atol=1e-5)  # feedforward: offsets constant
    assert np.max(np.abs(ex["rho"][1] - ff0)) > 0.005  # feedback: the gait moved


def test_without_grip_or_friction_it_falls(results):
    out, ex = results
    for i in (2, 4, 5):
        assert out["fell"][i] == 1 and out["failed"][i] == 1, i
        assert np.isinf(out["cot"][i])
    assert ex["n_tears"][5] > 0  # overloaded spines let go


def test_level_floor_walks(results):
    out, _ = results
    assert out["fell"][3] == 0 and out["distance"][3] > 0.04


def test_nan_is_a_divergence_not_a_crash(results):
    out, _ = results
    assert out["diverged"][6] == 1 and out["failed"][6] == 1
    for k, v in out.items():
        if k not in ("cot", "cot_mech", "f_e", "f_s", "f_h", "f_t"):
            assert np.all(np.isfinite(v)), k


def test_force_profiles_by_phase(results, evaluator):
    """The on-line histograms: one count per window tick and leg; stance carries the load, flight
    carries nothing; the pooled quartiles bracket the median."""
    from gaitjax.metrics.rise import N_PHASE, profile_stats

    out, ex = results
    n_win = evaluator.n_steps - evaluator.n_settle
    assert np.allclose(ex["n"][0].sum(axis=1), n_win)  # every tick of every leg, once
    assert np.allclose(ex["hist"][0].sum(axis=-1), ex["n"][0])
    st = profile_stats(ex, [0, 1])
    assert st["mean"].shape == (6, N_PHASE)
    stance = st["mean"][:, :7]
    flight = st["mean"][:, 8]  # leg phase 0.8-0.9: every leg in flight
    assert np.nanmean(stance) > 2.0
    assert np.all(np.abs(flight[np.isfinite(flight)]) < 1.0)
    ok = np.isfinite(st["q1"])
    assert np.all(st["q1"][ok] <= st["median"][ok] + 1e-9) and np.all(st["median"][ok] <= st["q3"][ok] + 1e-9)
    assert np.all(st["lower"][ok] <= st["q1"][ok] + 1e-9) and np.all(st["q3"][ok] <= st["upper"][ok] + 1e-9)
    # pooled over every rollout, the fallen and the diverged (NaN forces) included, no NaN
    every = profile_stats(ex)
    assert np.all(np.isfinite(every["mean"][every["count"] > 0]))
    assert np.all(np.isfinite(ex["sum"])) and np.all(np.isfinite(ex["sumsq"]))
    # the exact mean from the sums agrees with the histogram's within a bin
    edges = -15.0 + 0.25 * np.arange(201)
    c = 0.5 * (edges[:-1] + edges[1:])
    h = ex["hist"][0].astype(float)
    m_hist = (h * c).sum(-1) / np.maximum(h.sum(-1), 1)
    m_exact = ex["sum"][0] / np.maximum(ex["n"][0], 1)
    inside = (ex["lo"][0] > -15) & (ex["hi"][0] < 35) & (ex["n"][0] > 0)
    assert np.allclose(m_hist[inside], m_exact[inside], atol=0.13)


# ---- specs ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", ["sweeps/rise_wall_rate.toml", "sweeps/rise_wall_rate_cpu.toml"])
def test_sweep_specs_validate(path):
    from pathlib import Path

    from gaitjax.sweep.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / path, REGISTRY)
    assert spec.robot == "rise" and spec.gait == "offsets"
    assert {a.param for a in spec.axes} >= {"rise.wall", "offsets.r"}
