"""The offsets gait generator without physics: Fig. 2's force profile, eqs. (6)-(15), and gait
regulation from random starts to the 120 pentapedal gaits (Figs. 5 and 6)."""

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitjax.gaits import get_gait
from gaitjax.gaits.offsets import (GATES, average_force, balance_deadband, balance_proportional, coordination,
                                   desired_force, desired_forces, force_in_contact, leg_function, leg_order,
                                   offset_params, offsets_field, pentapod_error, regulation,
                                   simulate_regulation)
from gaitjax.robots import get_robot
from gaitjax.protocol import Obs

DUTY, ATT, DET = 0.72, 0.06, 0.06
N_STARTS = 2048


def defaults():
    return {s.leaf: np.float32(s.default_number) for s in offset_params()}


# ---- Fig. 2 and eqs. (6)-(8) ---------------------------------------------------------------------
def test_desired_force_profile_fig2():
    d = lambda u: float(desired_force(jnp.float32(u), DUTY, ATT, DET))  # noqa: E731
    assert d(0.0) == 1.0 and d(0.5) == 1.0 and d(0.7199) == 1.0  # full load through stance
    assert d(DUTY + DET / 2) == pytest.approx(0.5, abs=1e-5)  # halfway through detachment
    assert d(0.8) == 0.0 and d(0.9) == 0.0  # flight
    assert d(1.0 - ATT / 2) == pytest.approx(0.5, abs=1e-5)  # halfway through attachment
    assert d(-ATT / 4) == pytest.approx(0.75, abs=1e-5)  # any lift of the phase
    assert d(3.25) == 1.0


def test_average_counts_partial_feet_eq7():
    # the seed's example: three feet in stance and one halfway attached average over 3.5 feet
    d = jnp.array([1.0, 1.0, 1.0, 0.5, 0.0, 0.0])
    f_m = jnp.array([6.0, 8.0, 4.0, 3.5, 9.0, -2.0])  # the flight feet's readings are spurious
    f = force_in_contact(f_m, d)  # eq. (6)
    assert np.allclose(f, [6.0, 8.0, 4.0, 3.5, 0.0, 0.0])
    assert float(average_force(f, d)) == pytest.approx(21.5 / 3.5)
    assert np.allclose(desired_forces(f, d), d * 21.5 / 3.5)  # eq. (8)


def test_deadband_and_proportional_laws_eqs9_11():
    f_d = jnp.full(5, 10.0)
    f = jnp.array([10.0, 12.4, 12.6, 7.6, 7.4])
    b = balance_deadband(f, f_d, 1.25, 0.75, 0.2)
    assert np.allclose(b, [0.0, 0.0, 0.2, 0.0, -0.2])  # slow the overloaded foot, speed the idle one
    assert np.allclose(balance_proportional(f, f_d, 0.01), 0.01 * (f - f_d))
    # a foot in flight (f = f_d = 0) is inside the deadband
    assert float(balance_deadband(jnp.zeros(()), jnp.zeros(()), 1.25, 0.75, 0.2)) == 0.0


# ---- eqs. (12)-(15) ------------------------------------------------------------------------------
def test_pentapods_are_zeros_of_the_network():
    for perm in itertools.islice(itertools.permutations(range(6)), 0, 720, 37):
        rho = jnp.array(perm, jnp.float32) / 6.0 + 0.1234
        assert np.max(np.abs(coordination(rho))) < 1e-5
    # and away from a pentapod it is not zero, and it repels two nearby legs
    rho = jnp.array([0.0, 0.02, 0.3, 0.5, 0.6, 0.8])
    c = np.asarray(coordination(rho))
    assert np.max(np.abs(c)) > 0.1
    assert c[1] - c[0] > 0  # leg 2 (just ahead) is pushed forward relative to leg 1
    assert abs(float(np.sum(c))) < 1e-5  # antisymmetric: the mean offset is conserved


def test_regulation_gated_to_flight_eq15():
    rho = jnp.array([0.0, 0.02, 0.3, 0.5, 0.6, 0.8])
    d = jnp.array([1.0, 0.0, 0.5, 1.0, 1.0, 0.25])
    b = np.asarray(regulation(rho, d, 2.0, GATES["flight"]))
    c = np.asarray(coordination(rho))
    assert np.allclose(b, 2.0 * (1.0 - np.asarray(d)) * c, atol=1e-6)
    assert b[0] == 0.0 and b[3] == 0.0  # no regulation in stance
    assert np.allclose(regulation(rho, d, 2.0, GATES["always"]), 2.0 * c, atol=1e-6)  # eq. (14)


@pytest.fixture(scope="module")
def starts():
    return jax.random.uniform(jax.random.PRNGKey(6), (N_STARTS, 6))


@pytest.mark.parametrize("gate,duration", [(0.0, 20.0), (1.0, 60.0)], ids=["eq14", "eq15-flight"])
def test_random_offsets_reach_every_pentapod(starts, gate, duration):
    """Figs. 5 and 6: from random offsets the network settles in a pentapod; over many starts
    every one of the (6 - 1)! = 120 leg orders is reached, each about equally often."""
    sim = jax.jit(jax.vmap(lambda r: simulate_regulation(r, k_c=1.0, duration=duration, dt=0.01, gate=gate)))
    rho = np.asarray(sim(starts))
    err = np.asarray(pentapod_error(jnp.asarray(rho)))
    assert np.all(err < 1e-3), np.max(err)
    orders = [leg_order(r) for r in rho]
    counts = np.array(list({o: orders.count(o) for o in set(orders)}.values()))
    assert len(counts) == math.factorial(5) == 120
    assert counts.min() >= 0.25 * N_STARTS / 120  # none rare: the orders are equally likely
    # the repulsion never lets a leg leapfrog another: each start keeps its own leg order
    assert all(leg_order(a) == leg_order(b) for a, b in zip(np.asarray(starts)[:200], rho[:200]))


def test_ungated_converges_faster_than_gated(starts):
    """Fig. 6: coordinating only in flight takes several strides; eq. (14) alone is quicker."""
    s = starts[:256]
    f14 = jax.vmap(lambda r: simulate_regulation(r, k_c=1.0, duration=3.0, gate=0.0))
    f15 = jax.vmap(lambda r: simulate_regulation(r, k_c=1.0, duration=3.0, gate=1.0))
    e14 = np.median(np.asarray(pentapod_error(f14(s))))
    e15 = np.median(np.asarray(pentapod_error(f15(s))))
    assert e14 < 0.5 * e15


# ---- the generator -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def gait():
    return get_gait("offsets", get_robot("rise"))


def _obs(t, traction):
    z = jnp.zeros(12)
    return Obs(jnp.float32(t), z, z, jnp.zeros(3), jnp.array([1.0, 0, 0, 0]), jnp.zeros(3), jnp.zeros(3),
               {"traction": jnp.asarray(traction, jnp.float32), "gripping": jnp.ones(6)})


def test_feedforward_offsets_stay_put(gait):
    p = defaults()
    st = gait.init(p, jax.random.PRNGKey(0))
    step = jax.jit(gait.step)
    rng = np.random.default_rng(0)
    for i in range(200):
        st, tgt = step(p, st, _obs(i * 0.002, rng.uniform(0, 20, 6)), 0.002)
    assert np.allclose(st.rho, np.array([2, 4, 0, 5, 1, 3]) / 6.0, atol=1e-5)
    assert float(st.phi) == pytest.approx(200 * 0.002 * p["freq"], rel=1e-4)
    assert tgt.q.shape == (12,) and np.all(np.isfinite(tgt.q))


def test_overloaded_leg_is_delayed_underloaded_sped_up(gait):
    """Eq. (11) through eq. (5): with every other foot carrying 5 N, a stance foot carrying 12 N
    gets rho' = +r, one carrying 1 N gets -r."""
    p = defaults()
    p["r"] = np.float32(0.1)
    rho = jnp.asarray(np.array([2, 4, 0, 5, 1, 3]) / 6.0, jnp.float32)
    phi = jnp.float32(0.9)  # legs 2, 4, 5, 6 and 1 ... in stance; leg with rho = 5/6 in its attachment
    d = np.asarray(desired_force(phi - rho, p["duty"], p["attach"], p["detach"]))
    full = np.flatnonzero(d == 1.0)
    tr = np.where(d > 0, 5.0 * d, 0.0)
    tr[full[0]], tr[full[1]] = 12.0, 1.0
    rho_dot, b_f = offsets_field(p, rho, phi, jnp.asarray(tr, jnp.float32))
    assert float(b_f[full[0]]) == pytest.approx(0.1)
    assert float(b_f[full[1]]) == pytest.approx(-0.1)
    others = np.setdiff1d(np.flatnonzero(d > 0), full[:2])
    assert np.all(np.asarray(b_f)[others] == 0.0)  # within the deadband (a = 5.3 N)


def test_leg_function_stance_stroke_and_velocity(gait):
    p = defaults()
    psi = jnp.linspace(0.0, p["duty"], 9)
    crank, wing = leg_function(p, psi)
    x = np.sin(np.asarray(crank))  # foot position along the wall, in reach units
    assert np.allclose(np.diff(x), np.diff(x)[0], atol=1e-5) and np.diff(x)[0] < 0  # steady downstroke
    assert np.allclose(wing, -p["press"])  # pressed onto the wall through stance
    _, w_flight = leg_function(p, jnp.float32(0.86))
    assert float(w_flight) == pytest.approx(p["lift"])  # lifted in flight
    # velocity targets are the exact derivative along psi' = phi' - rho'
    st = gait.init(p, jax.random.PRNGKey(0))
    st1, tgt = gait.step(p, st, _obs(1.0, np.zeros(6)), 1e-3)
    _, tgt2 = gait.step(p, st1, _obs(1.0, np.zeros(6)), 1e-3)
    fd = (np.asarray(tgt2.q) - np.asarray(tgt.q)) / 1e-3
    assert np.allclose(tgt.qd, fd, atol=0.05)


def test_changed_values_do_not_recompile(gait):
    p = defaults()
    st = gait.init(p, jax.random.PRNGKey(0))
    f = jax.jit(gait.step)
    f(p, st, _obs(0.1, np.zeros(6)), 0.002)
    n = f._cache_size()
    q = dict(p, r=np.float32(0.3), k_c=np.float32(2.0), law=np.float32(1.0), duty=np.float32(0.7))
    f(q, st, _obs(0.1, np.ones(6)), 0.002)
    assert f._cache_size() == n
