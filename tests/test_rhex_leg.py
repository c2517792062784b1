"""RHex's rolling half-circle legs and its motors' heating (gaitjax/robots/rhex.py, models/rhex.xml).

The leg tests step the C engine on the host with the rolling pairs switched by the robot's own
``Hexapod.on_arc`` (what ``Hexapod.act`` does every tick in a rollout), so they need no compile;
the heating tests share one compiled MJX recorder (rhex + clock, 1 s, batch 2)."""

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gaitjax.metrics import G
from gaitjax.robots import get_robot
from gaitjax.robots.base import winding_temperature_step
from gaitjax.robots.rhex import ARC_RADIUS, ROLL_OFF, THERMAL, TREAD
from gaitjax.rollout import param_set, rollout_keys

KP, KD = 15.0, 0.35  # the robot's default hip PD gains


@pytest.fixture(scope="module")
def rhex():
    return get_robot("rhex")


def _ids(m, rhex, leg):
    j = lambda n: m.joint(f"{leg}_{n}")  # noqa: E731
    return {"hip": m.jnt_qposadr[j("hip").id], "bend": m.jnt_qposadr[j("bend").id],
            "spring": m.jnt_qposadr[j("spring").id], "roll": m.geom(f"{leg}_roll").id,
            "toe": m.geom(f"{leg}_toe").id, "roll_pair": m.pair(f"{leg}_roll_floor").id,
            "arc": m.body(f"{leg}_arc").id}


def _step(rhex, m, d, target):
    """One C-engine step: hips PD-held at ``target`` (rad), the rolling pairs switched as in a rollout."""
    margin = np.where(np.asarray(rhex.on_arc(d)), 0.0, ROLL_OFF)
    m.pair_margin[rhex.roll_ids[1]] = margin
    aq, av = rhex.act_qpos, rhex.act_qvel
    d.ctrl[:] = np.clip(-KP * (d.qpos[aq] - target) - KD * d.qvel[av], -4.65, 4.65)
    mujoco.mj_step(m, d)


@pytest.fixture(scope="module")
def standing(rhex):
    m = mujoco.MjModel.from_xml_path(str(rhex.path))  # a copy: the test changes pair margins
    d = mujoco.MjData(m)
    d.qpos[:] = rhex.stand_qpos()
    for _ in range(1000):  # 2 s, hips held straight down
        _step(rhex, m, d, 0.0)
    return m, d


# ---- the leg's geometry ---------------------------------------------------------------------------
def test_each_leg_is_a_half_circle_from_hip_to_toe(rhex):
    m = rhex.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = rhex.stand_qpos()
    mujoco.mj_kinematics(m, d)
    assert m.npair == 2 * 6 + 1 and all(m.geom_contype == 0)  # explicit pairs: roll, toe, chassis
    for leg in rhex.legs:
        ids = _ids(m, rhex, leg)
        hip = d.xpos[m.body(f"{leg}_leg").id]
        centre = d.geom_xpos[ids["roll"]]
        assert np.allclose(centre - hip, [0, 0, -ARC_RADIUS], atol=1e-9)
        assert m.geom_size[ids["roll"], 0] == pytest.approx(ARC_RADIUS + TREAD)
        assert np.allclose(d.geom_xpos[ids["toe"]] - hip, [0, 0, -2 * ARC_RADIUS], atol=1e-9)
        # the visual arc: capsules whose ends lie on the circle, on its forward half
        arc = [g for g in range(m.ngeom) if m.geom_bodyid[g] == ids["arc"] and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
        assert len(arc) >= 4
        for g in arc:
            half = m.geom_size[g, 1] * d.geom_xmat[g].reshape(3, 3)[:, 2]
            for end in (d.geom_xpos[g] + half, d.geom_xpos[g] - half):
                assert np.linalg.norm(end - centre) == pytest.approx(ARC_RADIUS, abs=1e-4)
                assert end[0] - centre[0] >= -1e-6
        assert m.jnt_type[m.joint(f"{leg}_bend").id] == mujoco.mjtJoint.mjJNT_HINGE
        assert m.jnt_type[m.joint(f"{leg}_spring").id] == mujoco.mjtJoint.mjJNT_SLIDE


def test_the_arc_rolls_only_where_it_exists(rhex):
    """on_arc: the circle's lowest point is on the forward half (toe behind the hip)."""
    m = rhex.mj_model
    d = mujoco.MjData(m)
    for a, expect in ((0.3, True), (-0.3, False), (2.0, True), (-2.0, False)):
        d.qpos[:] = rhex.stand_qpos()
        d.qpos[rhex.act_qpos] = a
        mujoco.mj_kinematics(m, d)
        assert np.all(np.asarray(rhex.on_arc(d)) == expect), a


# ---- standing and compliance ------------------------------------------------------------------------
def test_stands_with_hips_155_mm_above_the_ground(rhex, standing):
    m, d = standing
    assert d.qpos[2] == pytest.approx(0.155, abs=0.0015)
    assert np.abs(d.qvel).max() < 1e-3


def test_radial_springs_deflect_by_the_load_over_the_stiffness(rhex, standing):
    m, d = standing
    arcs = sum(m.body_mass[_ids(m, rhex, leg)["arc"]] for leg in rhex.legs)
    load = (np.sum(m.body_mass) - arcs) * G / 6  # what each spring carries: all but the arcs below it
    for leg in rhex.legs:
        ids = _ids(m, rhex, leg)
        k = m.jnt_stiffness[m.joint(f"{leg}_spring").id]
        assert -d.qpos[ids["spring"]] == pytest.approx(load / k, rel=0.05)


def test_bend_deflects_under_a_push_by_the_torque_over_the_stiffness(rhex, standing):
    """A 12 N forward push on the chassis: each leg's ground contact takes 2 N backward, so its bend
    hinge turns by about 2 N x (hip height) / k_bend, where a rigid leg would not turn at all."""
    m0, d0 = standing
    m, d = m0, mujoco.MjData(m0)
    d.qpos[:], d.qvel[:] = d0.qpos, d0.qvel
    cid = m.body("chassis").id
    push = 12.0
    bend0 = np.array([d.qpos[_ids(m, rhex, leg)["bend"]] for leg in rhex.legs])
    bends = []
    for k in range(1000):
        d.xfrc_applied[cid, 0] = push
        _step(rhex, m, d, 0.0)
        if k >= 750:
            bends.append([d.qpos[_ids(m, rhex, leg)["bend"]] for leg in rhex.legs])
    # static legs (the soft contacts let the feet creep forward a little: about 2 mm/s here)
    assert np.ptp(np.array(bends), axis=0).max() < 1e-4
    h = d.qpos[2]
    for i, leg in enumerate(rhex.legs):
        ids = _ids(m, rhex, leg)
        k = m.jnt_stiffness[m.joint(f"{leg}_bend").id]
        turned = d.qpos[ids["bend"]] - bend0[i]
        # the push carries the hip forward of the contact: the leg's chord turns toe-backward (+)
        assert turned == pytest.approx(push / 6 * h / k, rel=0.2), leg


def test_leg_compliance_is_sweepable_and_reaches_the_physics(rhex):
    """``leg.*`` set the six legs' slide / bend stiffness and damping (and the hips' damping) and
    nothing else; the values
    they write are the ones the engine integrates: at half the radial stiffness (written by the
    parameter into the MJX model, read back into the C engine's) the standing springs sag twice as
    far, by the load over the new stiffness."""
    from mujoco import mjx

    m = mujoco.MjModel.from_xml_path(str(rhex.path))
    mps = {p.spec.name: p for p in rhex.model_params}
    mx = mjx.put_model(m)
    spring = [m.joint(f"{leg}_spring").id for leg in rhex.legs]
    bend = [m.joint(f"{leg}_bend").id for leg in rhex.legs]
    hip = [m.joint(f"{leg}_hip").id for leg in rhex.legs]
    for name, joints, field in (("leg.radial_k", spring, "stiffness"), ("leg.bend_k", bend, "stiffness"),
                                ("leg.radial_c", spring, "damping"), ("leg.bend_c", bend, "damping"),
                                ("leg.hip_c", hip, "damping")):
        assert mps[name].spec.default_number == pytest.approx(
            m.jnt_stiffness[joints[0]] if field == "stiffness" else m.dof_damping[m.jnt_dofadr[joints[0]]])
        out = mps[name].apply(mx, 123.0)
        new = np.asarray(out.jnt_stiffness if field == "stiffness" else out.dof_damping)
        old = np.asarray(m.jnt_stiffness if field == "stiffness" else m.dof_damping)
        idx = joints if field == "stiffness" else [m.jnt_dofadr[j] for j in joints]
        assert np.all(new[idx] == 123.0), name
        rest = np.ones(len(old), bool)
        rest[idx] = False
        assert np.array_equal(new[rest], old[rest].astype(new.dtype)), name  # no other joint touched
    k0 = m.jnt_stiffness[spring[0]]
    m.jnt_stiffness[:] = np.asarray(mps["leg.radial_k"].apply(mx, k0 / 2).jnt_stiffness)
    d = mujoco.MjData(m)
    d.qpos[:] = rhex.stand_qpos()
    for _ in range(1000):
        _step(rhex, m, d, 0.0)
    arcs = sum(m.body_mass[_ids(m, rhex, leg)["arc"]] for leg in rhex.legs)
    load = (np.sum(m.body_mass) - arcs) * G / 6
    for leg in rhex.legs:
        assert -d.qpos[_ids(m, rhex, leg)["spring"]] == pytest.approx(load / (k0 / 2), rel=0.05), leg


# ---- rolling --------------------------------------------------------------------------------------------
def test_contact_point_rolls_along_the_arc_as_the_hips_turn(rhex, standing):
    """All hips turn 0 -> 0.4 rad (toes backward) in stance: each leg rolls like an eccentric wheel.
    The contact moves along the arc by the leg's turn and along the ground by R_o times it, and the
    hips drop by r (1 - cos a), where a rigid toe (a point foot) would stay put on the ground and
    in the leg and drop the hips by 2 r (1 - cos a)."""
    m0, d0 = standing
    m, d = m0, mujoco.MjData(m0)
    d.qpos[:], d.qvel[:] = d0.qpos, d0.qvel
    leg = "ML"
    ids = _ids(m, rhex, leg)

    def contact():
        for i in range(d.ncon):
            c = d.contact[i]
            if ids["roll"] in (c.geom1, c.geom2) or ids["toe"] in (c.geom1, c.geom2):
                p = c.pos.copy()
                p[2] = 0.0  # on the floor
                rot = d.xmat[ids["arc"]].reshape(3, 3)
                local = rot.T @ (p - d.geom_xpos[ids["roll"]])  # from the circle's centre, leg frame
                return p, local
        raise AssertionError("no leg contact")

    def leg_angle():
        return d.qpos[ids["hip"]] + d.qpos[ids["bend"]]

    _step(rhex, m, d, 0.0)
    p0, l0 = contact()
    a0, z0 = leg_angle(), d.qpos[2]
    n = 1000
    for k in range(n):  # 2 s, slowly
        _step(rhex, m, d, 0.4 * (k + 1) / n)
    for _ in range(250):
        _step(rhex, m, d, 0.4)
    p1, l1 = contact()
    turn = leg_angle() - a0
    assert turn == pytest.approx(0.4, abs=0.05)
    r_o = ARC_RADIUS + TREAD
    # along the arc: the contact's direction from the centre turned by the leg's turn (leg frame)
    ang = lambda v: math.atan2(v[0], -v[2])  # noqa: E731  0 = straight down the chord, + forward
    assert ang(l1) - ang(l0) == pytest.approx(turn, rel=0.1)
    assert np.linalg.norm(l1[[0, 2]]) == pytest.approx(r_o, abs=1.5e-3)  # on the arc's surface
    # along the ground: rolling without slip
    assert p1[0] - p0[0] == pytest.approx(r_o * turn, rel=0.15)
    # the hips drop like an eccentric wheel's axle, not like a stilt's top
    drop = z0 - d.qpos[2]
    assert drop == pytest.approx(ARC_RADIUS * (1 - math.cos(turn)), abs=1.5e-3)
    assert drop < 0.6 * 2 * ARC_RADIUS * (1 - math.cos(turn))


# ---- the winding's heating --------------------------------------------------------------------------------
def test_thermal_step_matches_the_closed_form_step_response():
    r_th, c_th, t_amb, res, cur, dt = 19.5, 7.0, 25.0, 2.5, 3.0, 0.002
    n = 40000  # 80 s, half a time constant

    def tick(T, _):
        T = winding_temperature_step(T, cur, res, r_th, c_th, t_amb, dt)
        return T, T

    _, temps = jax.jit(lambda: jax.lax.scan(tick, jnp.float32(t_amb), None, length=n))()
    temps = np.asarray(temps)[3999::4000]  # every 8 s
    t = dt * np.arange(4000, n + 1, 4000)
    closed = t_amb + cur**2 * res * r_th * (1 - np.exp(-t / (r_th * c_th)))
    assert np.allclose(temps, closed, rtol=2e-4)
    # steady state and cooling back to ambient
    assert float(winding_temperature_step(25.0, cur, res, r_th, c_th, t_amb, 1e5)) == pytest.approx(
        t_amb + cur**2 * res * r_th)
    assert float(winding_temperature_step(100.0, 0.0, res, r_th, c_th, t_amb, r_th * c_th)) == pytest.approx(
        t_amb + 75.0 * math.exp(-1.0), rel=1e-5)


def test_thermal_constants_are_sweepable_parameters(rhex):
    from gaitjax.gaits import get_gait

    ps = param_set(rhex, get_gait("clock", rhex))
    for k, (v, unit, *_rest) in THERMAL.items():
        assert ps[f"thermal.{k}"].default_number == pytest.approx(v) and ps[f"thermal.{k}"].unit == unit


HOT_C = 0.03  # J/K: a winding this light overheats within the first second of walking


@pytest.fixture(scope="module")
def recorded(rhex):
    from gaitjax.registry import get_evaluator

    ev = get_evaluator("rhex", "clock", 1.0, 0.2)
    flat = {"clock.omega": np.array([1.5, 1.5], np.float32), "thermal.c_th": np.array([THERMAL["c_th"][0], HOT_C], np.float32)}
    out, traj = ev.record(flat, rollout_keys(0, range(2)))
    return ev, out, traj


def _temps_from_torques(torque, dt, c_th):
    """The windings' temperatures recomputed from the recorded torques: forward Euler on (H1) with
    ten substeps a tick, float64, independent of the rollout's exact update."""
    r_th, t_amb, t_max = THERMAL["r_th"][0], THERMAL["t_amb"][0], THERMAL["t_max"][0]
    res, k_t = 2.5, 0.776
    T = np.full(torque.shape[1], t_amb)
    out = np.empty(torque.shape)
    for i, tau in enumerate(torque.astype(np.float64)):
        p = (tau / k_t) ** 2 * res
        for _ in range(10):
            T = T + dt / 10 / c_th * (p - (T - t_amb) / r_th)
        out[i] = T
    return out, t_max


def test_rollout_temperatures_follow_the_applied_torques(recorded):
    ev, out, traj = recorded
    for row, c_th in ((0, THERMAL["c_th"][0]), (1, HOT_C)):
        temps, _ = _temps_from_torques(np.asarray(traj["torque"][row]), ev.dt, c_th)
        assert out["motor_temp_max"][row] == pytest.approx(temps[-1].max(), abs=0.02 + 2e-3 * (temps[-1].max() - 25))
    assert out["motor_temp_max"][0] > THERMAL["t_amb"][0]  # walking warms the windings


def test_a_hot_run_flags_overheating_where_and_when_it_happens(recorded):
    ev, out, traj = recorded
    temps, t_max = _temps_from_torques(np.asarray(traj["torque"][1]), ev.dt, HOT_C)
    first = int(np.argmax(temps.max(axis=1) >= t_max))
    assert temps.max(axis=1)[first] >= t_max and first > 0
    assert out["overheated"][1] == 1
    assert out["overheat_time"][1] == pytest.approx(ev.time[first], abs=2 * ev.dt)
    x = np.asarray(traj["qpos"][1][:, 0])
    x0 = float(ev.qpos0[0])
    assert out["overheat_distance"][1] == pytest.approx(x[first] - x0, abs=2e-3)
    assert out["overheat_distance"][1] < x[-1] - x0 - 0.02  # it overheated before the end
    # the cool run never reaches the limit: its distance is the whole run's, flagged as such
    assert out["overheated"][0] == 0 and out["overheat_time"][0] == pytest.approx(ev.duration)
    assert out["overheat_distance"][0] == pytest.approx(float(traj["qpos"][0][-1, 0]) - x0, abs=1e-4)


def test_the_energy_books_of_a_walk_close_and_each_part_is_the_physics_own(recorded):
    """benchmarks/rhex_energy_budget.py --dissipation on the recorded walk: every tick replayed in
    the C engine, the motors' work less every loss less the change of mechanical energy leaves a
    small residual, and the parts match what the trajectory gives by hand."""
    from conftest import benchmark_module

    ev, out, traj = recorded
    with benchmark_module("rhex_energy_budget") as eb:
        row = {"clock.omega": np.array([1.5], np.float32), "thermal.c_th": np.array([THERMAL["c_th"][0]], np.float32)}
        W = eb.dissipation(ev, row, traj["qpos"][0], traj["qvel"][0], traj["ctrl"][0])
    n0, dt = ev.n_settle, ev.dt
    v = np.asarray(traj["qvel"][0][n0:], np.float64)
    hips = np.asarray(ev.robot.act_qvel)
    # the motors' work on the displacement each tick produced, from the recorded torques
    want = float(np.sum(np.asarray(traj["torque"][0][n0:], np.float64) * v[:, hips]) * dt)
    assert W["motors"] == pytest.approx(want, rel=1e-3) and W["motors"] > 0.5
    # the hips' dampers as the model sets them, from the recorded speeds
    b = float(ev.robot.mj_model.dof_damping[hips[0]])
    assert W["damp_actuated"] == pytest.approx(b * float(np.sum(v[:, hips] ** 2)) * dt, rel=1e-6)
    assert W["damp_slide"] > 0 and W["damp_hinge"] > 0 and W["slip"] > 0
    # the books close: what the named parts do not account for is a few per cent of the work
    assert abs(W["residual"]) < 0.1 * W["motors"], W


def test_drive_viscous_loss_dissipates_the_no_load_loss():
    """(D1): at the output's no-load speed the coefficient dissipates exactly the motor's no-load
    loss power k_t I_0 omega_m (the gear turns torque and speed, not power); by hand for the hips:
    33 x 0.0234 x 0.0369 N m over 9560 rpm / 33 = 30.34 rad/s is 9.39e-4 N m s/rad."""
    from gaitjax.robots.rhex import HIP_C_DRIVE, drive_viscous_loss

    for kt, i0, n0, N in ((0.0234, 0.0369, 9560.0, 33.0), (0.05, 0.1, 3000.0, 5.0)):
        c = drive_viscous_loss(kt, i0, n0, N)
        omega_m = 2 * math.pi * n0 / 60
        omega_out = omega_m / N
        assert c * omega_out ** 2 == pytest.approx(kt * i0 * omega_m, rel=1e-12)
        # the loss torque at the output is the motor's times the ratio
        assert c * omega_out == pytest.approx(N * kt * i0, rel=1e-12)
    assert HIP_C_DRIVE == pytest.approx(33 * 0.0234 * 0.0369 / (9560 * 2 * math.pi / 60 / 33), rel=1e-12)
    assert 9.38e-4 < HIP_C_DRIVE < 9.40e-4
    # a ratio's square: doubling the gear (same motor) quadruples the output's coefficient
    assert drive_viscous_loss(kt, i0, n0, 2 * N) == pytest.approx(4 * drive_viscous_loss(kt, i0, n0, N))
