"""RHex: the model, the Klavins clock gait, the seed's costs and the terrains.

One compiled MJX evaluator (rhex + clock, 3 s, batch 8) serves every physics test here."""

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gaitjax import phase
from gaitjax.errors import UserError
from gaitjax.gaits import get_gait
from gaitjax.gaits.base import Obs
from gaitjax.gaits.clock import GROUPINGS, buehler_clock, check_params, psi
from gaitjax.metrics import G, acc_init, finalize
from gaitjax.robots import get_robot
from gaitjax.rollout import param_set, rollout_keys

DURATION, SETTLE, BATCH = 3.0, 1.0, 8
WALK = {"clock.omega": 1.5}
ROWS = [
    {"clock.omega": 0.0},  # 0 stand: the clock is stopped
    WALK,  # 1 the hand-made tripod walk (Buehler clock), feedforward and centralised
    dict(WALK, **{"clock.a2": -0.6}),  # 2 tangled PLH: virtual leg 1 moves backward
    dict(WALK, **{"clock.omega": float("nan")}),  # 3 a NaN reaches the physics
    dict(WALK, **{"terrain.kind": 1.0}),  # 4 grass
    dict(WALK, **{"rhex.payload": 1.2}),  # 5 RHex 1.5's mass
    dict(WALK, **{"terrain.traverse": math.radians(15)}),  # 6 across a 15 degree slope
    dict(WALK, **{"clock.k_ff": 2.0, "clock.k_cd": 0.5}),  # 7 feedback, less centralised
]


@pytest.fixture(scope="module")
def rhex():
    return get_robot("rhex")


@pytest.fixture(scope="module")
def evaluator():
    from gaitjax.registry import get_evaluator

    return get_evaluator("rhex", "clock", DURATION, SETTLE)


@pytest.fixture(scope="module")
def results(evaluator, rhex):
    defaults = param_set(rhex, get_gait("clock", rhex)).defaults()
    names = sorted({k for r in ROWS for k in r})
    flat = {n: np.array([r.get(n, defaults[n]) for r in ROWS], np.float32) for n in names}
    return evaluator.evaluate(flat, rollout_keys(0, range(BATCH)))


# ---- the model ------------------------------------------------------------------------------------
def test_model_dimensions_masses_and_joints(rhex):
    m = rhex.mj_model
    assert np.allclose(2 * m.geom("chassis").size, [0.48, 0.22, 0.125])
    assert np.isclose(rhex.total_mass, 7.0)
    v15 = get_robot("rhex-v1.5")
    assert param_set(v15, get_gait("clock", v15))["rhex.payload"].default_number == pytest.approx(1.2)
    hips = [m.joint(j) for j in rhex.actuator_joints]
    assert len(hips) == 6 and not any(m.jnt_limited[j.id] for j in hips)  # full rotation
    springs = [m.joint(f"{leg}_spring") for leg in rhex.legs]
    assert all(m.jnt_type[s.id] == mujoco.mjtJoint.mjJNT_SLIDE for s in springs)
    assert np.allclose(m.jnt_stiffness[[s.id for s in springs]], 2500.0)
    bends = [m.joint(f"{leg}_bend") for leg in rhex.legs]  # the legs' tangential compliance
    assert all(m.jnt_type[b.id] == mujoco.mjtJoint.mjJNT_HINGE for b in bends)
    assert np.allclose(m.jnt_stiffness[[b.id for b in bends]], 64.0)
    # explicit contact pairs only: each leg's rolling arc and toe, and the chassis
    assert m.npair == 2 * 6 + 1 and all(m.geom_contype == 0)
    assert {m.pair(i).name for i in range(m.npair)} == (
        {f"{leg}_{g}_floor" for leg in rhex.legs for g in ("roll", "toe")} | {"chassis_floor"})


def test_model_stands_with_hips_155_mm_above_the_ground(rhex):
    m = rhex.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = rhex.stand_qpos()
    kp, kd = rhex.servo_defaults["kp"], rhex.servo_defaults["kd"]
    for _ in range(1000):  # 2 s, hips held straight down by the PD servo (a rolling leg needs it)
        d.ctrl[:] = -kp * d.qpos[rhex.act_qpos] - kd * d.qvel[rhex.act_qvel]
        mujoco.mj_step(m, d)
    assert d.qpos[2] == pytest.approx(0.155, abs=0.003)
    assert np.abs(d.qvel).max() < 1e-3
    # the springs carry a sixth each of the weight above them (all but the legs' arcs)
    arcs = sum(m.body_mass[m.body(f"{leg}_arc").id] for leg in rhex.legs)
    comp = [-d.qpos[m.jnt_qposadr[m.joint(f"{leg}_spring").id]] for leg in rhex.legs]
    assert np.allclose(np.array(comp) * 2500.0, (7.0 - arcs) * G / 6, rtol=0.05)


def test_motor_torque_speed_line(rhex):
    mot = rhex.motor
    lo, hi = mot.torque_bounds(np.array([0.0, mot.no_load_speed, -mot.no_load_speed]))
    assert hi[0] == pytest.approx(0.776 * 24 / 2.5) and hi[1] == pytest.approx(0.0, abs=1e-9)
    assert lo[2] == pytest.approx(0.0, abs=1e-9) and lo[0] == pytest.approx(-hi[0])


# ---- the clock, without physics ---------------------------------------------------------------------
def _run_clock(gait, p, thetas, dt=0.002):
    p = {k: jnp.float32(v) for k, v in p.items()}
    st = gait.init(p, jax.random.PRNGKey(0))

    def tick(st, x):
        i, q = x
        obs = Obs(i * dt, q, jnp.zeros(6), jnp.zeros(3), jnp.array([1.0, 0, 0, 0]), jnp.zeros(3),
                  jnp.zeros(3))
        st, tgt = gait.step(p, st, obs, dt)
        return st, (st.s, tgt.q)

    n = thetas.shape[0]
    return jax.lax.scan(tick, st, (jnp.arange(n, dtype=jnp.float32), thetas))[1]


def _params(gait, **kw):
    p = {s.leaf: s.default_number for s in gait.params}
    p.update(kw)
    return p


@pytest.fixture(scope="module")
def clock_gait(rhex):
    return get_gait("clock", rhex)


def test_kff_zero_converges_to_the_template_and_ignores_the_legs(clock_gait):
    n = 1500  # 3 s
    p = _params(clock_gait, omega=1.5, dphase0=0.3, k_ff=0.0, k_cd=0.5)
    rng = np.random.default_rng(0)
    still = jnp.zeros((n, 6))
    kicked = jnp.asarray(rng.normal(0.0, 1.5, (n, 6)), jnp.float32)  # legs perturbed at random
    s_a, _ = _run_clock(clock_gait, p, still)
    s_b, _ = _run_clock(clock_gait, p, kicked)
    gap = np.abs(np.asarray(phase.cdiff(s_a[:, 1], s_a[:, 0])))
    assert gap[0] > 0.25 and gap[-1] < 1e-3  # converged onto s1 = s2 (mod 1)
    assert np.array_equal(np.asarray(s_a), np.asarray(s_b))  # theta never enters
    # it runs along the template at omega, 1.5 Hz for 3 s (4.5 turns), from the mean phase 0.15
    assert float(phase.cdiff(s_a[-1, 0], 4.5 + 0.15)) == pytest.approx(0.0, abs=0.02)
    # without coordination (k_cd = 0) the offset stays; with feedback the legs pull the clock
    s_c, _ = _run_clock(clock_gait, dict(p, k_cd=0.0), still)
    assert float(np.abs(phase.cdiff(s_c[-1, 1], s_c[-1, 0]))) == pytest.approx(0.3, abs=1e-3)
    s_d, _ = _run_clock(clock_gait, dict(p, k_ff=2.0), kicked)
    assert np.abs(np.asarray(phase.cdiff(s_d, s_b))).max() > 0.05


def test_feedforward_gait_passes_through_the_plh_vertices(clock_gait):
    """On the template, phi(t) = h(omega A t): at u_i / omega the legs are at (a_i, b_i)."""
    omega, dt = 1.0, 0.002
    p = _params(clock_gait, omega=omega, ramp=0.0, k_ff=0.0)
    n = int(round(1.0 / (omega * dt)))
    _, q = _run_clock(clock_gait, p, jnp.zeros((n, 6)))
    q = np.asarray(q)
    u, a, b = buehler_clock()
    legs = get_robot("rhex").legs
    i1, i2 = legs.index(GROUPINGS["tripod"][0][0]), legs.index(GROUPINGS["tripod"][1][0])
    for ui, ai, bi in zip(u, a, b):
        k = int(round(ui / (omega * dt))) - 1  # step k ends at time (k + 1) dt
        if k < 0:
            continue
        got = q[k, [i1, i2]] / (2 * np.pi)
        assert np.abs(np.asarray(phase.cdiff(got, np.array([ai, bi]) / (2 * np.pi)))).max() < 3e-3


def test_psi_is_largest_on_the_template():
    A = (1, 1)
    on = float(psi(jnp.array([0.3, 0.3]), A))
    off = float(psi(jnp.array([0.3, 0.6]), A))
    assert on == pytest.approx(1.0) and off < on


def test_invalid_plh_parameters_are_refused_on_the_host(clock_gait):
    check_params(clock_gait, {})
    with pytest.raises(UserError, match=r"invalid clock PLH \(tripod\): simplex \d+ .*tangled"):
        check_params(clock_gait, {"clock.a2": -0.6})


# ---- costs by hand ------------------------------------------------------------------------------------
def test_costs_eqs_5_to_8_by_hand():
    acc = acc_init(jnp.zeros(3))._replace(e_elec=jnp.float32(60.0), e_over=jnp.float32(4.0),
                                          pos_last=jnp.array([2.0, 0.3, 0.15]))
    out = finalize(acc, heading=jnp.array([1.0, 0.0]), window_time=4.0, n_window=10, duration=5.0,
                   mass=7.0, p_electronics=15.0, uphill=jnp.array([0.0, 1.0]))
    e_tot = 60.0 + 15.0 * 4.0
    assert float(out["energy_total"]) == pytest.approx(e_tot)
    assert float(out["f_e"]) == pytest.approx((e_tot / 4.0) / (7.0 * G * 0.5), rel=1e-5)  # eq. (5)
    assert float(out["f_s"]) == pytest.approx((e_tot / 4.0) / (7.0 * G * 0.5**3), rel=1e-5)  # eq. (6)
    assert float(out["f_h"]) == pytest.approx(4.0)  # eq. (7); d = 2 m, the trial distance
    assert float(out["f_t"]) == pytest.approx(0.3)  # eq. (8)
    half = finalize(acc._replace(pos_last=jnp.array([1.0, 0.3, 0.15])), heading=jnp.array([1.0, 0.0]),
                    window_time=4.0, n_window=10, duration=5.0, mass=7.0, uphill=jnp.array([0.0, 1.0]))
    assert float(half["f_h"]) == pytest.approx(8.0) and float(half["f_t"]) == pytest.approx(0.6)
    failed = finalize(acc._replace(fell=jnp.array(True)), heading=jnp.array([1.0, 0.0]), window_time=4.0,
                      n_window=10, duration=5.0, mass=7.0, p_electronics=15.0)
    assert all(float(failed[k]) == np.inf for k in ("f_e", "f_s", "f_h", "f_t"))


# ---- physics (one compiled batch) ---------------------------------------------------------------------
def test_standing_clock_stays_put(results):
    assert results["failed"][0] == 0
    assert abs(results["distance"][0]) < 0.02
    assert 0.13 < results["height"][0] < 0.17 and results["tilt_max"][0] < 0.1


def test_tripod_walks_forward(results):
    assert results["failed"][1] == 0
    assert results["distance"][1] > 0.4  # metres over the 2 s window
    assert results["tilt_max"][1] < 0.6
    assert np.isfinite(results["f_e"][1]) and 1.0 < results["f_e"][1] < 10.0
    assert results["energy_elec"][1] > results["energy_elec"][0]


def test_f_e_is_eq_5_with_total_power_and_the_overridden_mass(results):
    tw = DURATION - SETTLE
    for i, mass in ((1, 7.0), (5, 8.2)):
        e_total = results["energy_elec"][i] + 15.0 * tw
        assert results["energy_total"][i] == pytest.approx(e_total, rel=1e-5)
        expect = (e_total / tw) / (mass * G * results["speed"][i])
        assert results["f_e"][i] == pytest.approx(expect, rel=1e-4)
        assert results["f_s"][i] == pytest.approx(expect / results["speed"][i] ** 2, rel=1e-4)
    # level ground: f_t is the sideways drift, scaled to a 2 m trial
    assert results["f_t"][1] == pytest.approx(results["lateral"][1] * 2.0 / results["distance"][1], rel=1e-4)


def test_failed_gaits_have_infinite_costs_and_never_nan(results):
    assert results["invalid"][2] == 1 and results["failed"][2] == 1
    assert results["diverged"][3] == 1 and results["failed"][3] == 1
    for i in (2, 3):
        for k in ("f_e", "f_s", "f_h", "f_t", "cot"):
            assert results[k][i] == np.inf, (i, k)
    for name, v in results.items():
        assert not np.isnan(v).any(), name
    for i in (1, 4, 5, 7):  # neighbours in the batch are unaffected
        assert results["failed"][i] == 0 and np.isfinite(results["f_e"][i])


def test_grass_and_slope_and_feedback_rows_walk(results):
    assert results["distance"][4] > 0.15  # grass: soft, bumpy, lower friction
    assert results["distance"][7] > 0.3
    assert results["failed"][6] == 0 and np.isfinite(results["f_t"][6])


def test_terrain_properties_are_set_one_at_a_time_over_the_kind(rhex):
    """terrain.friction / timeconst / dampratio replace what terrain.kind set on the floor
    pairs, negative keeps the kind's; terrain.roughness sets the bumps' RMS (G1), 0 flattens."""
    from mujoco import mjx

    from gaitjax.terrain import PRESETS, Ground, property_value

    mx0 = mjx.put_model(rhex.mj_model)
    mps = {mp.spec.name: mp for mp in rhex.model_params}
    assert list(mps).index("terrain.kind") < list(mps).index("terrain.friction")
    floor = np.nonzero(np.asarray(mx0.pair_friction[:, 0]) > 0)[0]

    def apply(**kw):
        mx = mx0
        for name, mp in mps.items():
            if name.startswith("terrain."):
                mx = mp.apply(mx, jnp.asarray(kw.get(name.split(".")[1], mp.spec.default), jnp.float32))
        return mx

    g = PRESETS["grass"]
    grass = apply(kind=1.0)
    mx = apply(kind=1.0, friction=0.9)
    ids = np.asarray(rhex.ground.foot_pairs)
    np.testing.assert_allclose(np.asarray(mx.pair_friction[ids, :2]), 0.9, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(grass.pair_friction[ids, :2]), g.friction, rtol=1e-6)
    # the softness the kind set is kept where only friction changed, and replaced one column at a time
    np.testing.assert_allclose(np.asarray(mx.pair_solref[ids]), np.asarray(grass.pair_solref[ids]))
    mx = apply(kind=1.0, timeconst=0.005)
    np.testing.assert_allclose(np.asarray(mx.pair_solref[ids, 0]), 0.005, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(mx.pair_solref[ids, 1]), g.dampratio, rtol=1e-6)
    assert len(floor) >= len(ids)
    # roughness: the bumps' height under a foot scales with it; 0 is flat, negative is grass's
    waves = Ground([], []).init(4)
    xy = jnp.array([[0.3, -0.1]])
    z_grass = Ground.height(waves, xy, property_value("roughness", 1.0, -1.0))
    z_half = Ground.height(waves, xy, property_value("roughness", 1.0, 0.5 * g.roughness))
    assert float(jnp.abs(z_grass[0])) > 0
    np.testing.assert_allclose(np.asarray(z_half), 0.5 * np.asarray(z_grass), rtol=1e-5)
    assert float(Ground.height(waves, xy, property_value("roughness", 1.0, 0.0))[0]) == 0.0
