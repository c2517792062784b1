"""The elliptical foot-path generator and the gait-timing names, checked by hand."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitjax.analysis import connected_regions
from gaitjax.gaits import get_gait
from gaitjax.gaits.base import Obs
from gaitjax.gaits.ellipse import foot_on_ellipse, gait_name, phase_offsets
from gaitjax.metrics import finalize, acc_init, motor_power
from gaitjax.robots import get_robot
from gaitjax.robots.base import MotorModel
from gaitjax.robots.minitaur import foot_fk


def test_phase_offsets_eq_E2():
    off = np.asarray(phase_offsets(jnp.float32(math.pi), jnp.float32(1.0)))  # trot
    wrap = lambda a: np.mod(a, 2 * np.pi)  # noqa: E731
    fl, fr, hl, hr = wrap(off)
    assert np.isclose(fl, hr) and np.isclose(fr, hl) and np.isclose(abs(fl - fr), np.pi)
    fl, fr, hl, hr = wrap(np.asarray(phase_offsets(jnp.float32(0.0), jnp.float32(0.0))))  # pronk
    assert np.allclose([fl, fr, hl, hr], 0.0)


def test_stance_is_the_bottom_of_the_ellipse_and_moves_backward():
    a, b, depth = 0.06, 0.04, 0.2
    x, z = foot_on_ellipse(jnp.float32(math.pi / 2), a, b, depth, 0.0)
    assert np.isclose(float(z), -depth - b) and abs(float(x)) < 1e-7
    dx = jax.grad(lambda th: foot_on_ellipse(th, a, b, depth, 0.0)[0])(jnp.float32(math.pi / 2))
    assert float(dx) < 0  # foot moves backward in stance: the body goes forward
    # tilt rotates the path about its centre
    x, z = foot_on_ellipse(jnp.float32(0.0), a, b, depth, math.pi / 2)
    assert np.isclose(float(x), 0.0, atol=1e-7) and np.isclose(float(z), -depth + a)


def test_gait_targets_put_the_feet_on_the_ellipse_with_exact_velocities():
    robot = get_robot("minitaur")
    g = get_gait("ellipse", robot)
    p = {s.leaf: jnp.float32(s.default_number) for s in g.params}
    p.update(period=jnp.float32(0.4), ramp=jnp.float32(0.0))
    obs = lambda t: Obs(jnp.float32(t), *[jnp.zeros(n) for n in (8, 8, 3, 4, 3, 3)])  # noqa: E731
    _, tgt = g.step(p, (), obs(0.13), 0.002)
    fx, fz = foot_fk(tgt.q[0::2], tgt.q[1::2])
    a, b = p["a"] * robot.leg_length, p["b"] * robot.leg_length
    # every foot lies on the ellipse ((x/a)^2 + ((z+depth)/b)^2 = 1)
    np.testing.assert_allclose((fx / a) ** 2 + ((fz + p["depth"]) / b) ** 2, 1.0, atol=1e-4)
    h = 1e-3
    _, t1 = g.step(p, (), obs(0.13 + h), 0.002)
    _, t0 = g.step(p, (), obs(0.13 - h), 0.002)
    np.testing.assert_allclose(tgt.qd, (t1.q - t0.q) / (2 * h), rtol=2e-2, atol=2e-2)


@pytest.mark.parametrize("sym, lag, name", [
    (0, 0.0, "pronk"), (0, math.pi, "bound"), (0, 0.5 * math.pi, "half-bound"),
    (1, math.pi, "trot"), (1, 0.9 * math.pi, "trot"), (1, 0.0, "pace"), (1, 1.9 * math.pi, "pace"),
    (1, 0.5 * math.pi, "walk (diagonal sequence)"), (1, 1.5 * math.pi, "walk (lateral sequence)")])
def test_gait_names(sym, lag, name):
    assert gait_name(sym, lag) == name


def test_motor_power_by_hand():
    m = MotorModel(k_t=0.1, resistance=0.2, torque_limit=3.0, regen=False)
    tau, w = jnp.array([1.0, -1.0]), jnp.array([2.0, 2.0])
    elec, mech = motor_power(tau, w, m)
    # motor 1: 2 W mechanical + 0.2*(10 A)^2 = 22 W; motor 2: -2 + 20 = 18 W
    assert np.isclose(float(elec), 40.0) and np.isclose(float(mech), 2.0)
    elec_regen, _ = motor_power(jnp.array([0.1]), jnp.array([-50.0]),
                                MotorModel(0.1, 0.2, 3.0, regen=True))
    assert float(elec_regen) == 0.0  # net generating: clipped at zero


def test_cot_eq_1_by_hand_and_failures_are_infinite():
    acc = acc_init(jnp.zeros(3))._replace(e_elec=jnp.float32(100.0), pos_last=jnp.array([2.0, 0.0, 0.2]))
    kw = dict(heading=jnp.array([1.0, 0.0]), window_time=4.0, n_window=10, duration=5.0, mass=5.0)
    out = finalize(acc, **kw)
    assert np.isclose(float(out["cot"]), 100.0 / (5.0 * 9.81 * 2.0))
    assert np.isclose(float(out["speed"]), 0.5)
    assert float(finalize(acc._replace(fell=jnp.array(True)), **kw)["cot"]) == np.inf
    backward = acc._replace(pos_last=jnp.array([-1.0, 0.0, 0.2]))
    assert float(finalize(backward, **kw)["cot"]) == np.inf


def test_connected_regions_wrap_along_the_phase_axis():
    m = np.zeros((4, 6), bool)
    m[1, 0] = m[1, 5] = True  # neighbours across the seam
    m[3, 2] = True
    assert len(connected_regions(m, wrap_y=True)) == 2
    assert len(connected_regions(m, wrap_y=False)) == 3



def test_biped_selector_takes_plain_floats():
    """Fig. 6's selector called from analysis code with Python floats gives what arrays give."""
    import jax.numpy as jnp

    from gaitjax.gaits.modules import FALL, MLIP, STATIC
    from gaitjax.gaits.selector import select, sbg_params

    p = {s.leaf: float(s.default_number) for s in sbg_params()}
    cases = {(-0.017, -0.015): MLIP, (-0.032, -0.015): STATIC, (-0.045, 0.0): FALL}
    for (z, H), expect in cases.items():
        assert int(select(z, H, p)) == expect
        assert int(select(jnp.float32(z), jnp.float32(H), p)) == expect
