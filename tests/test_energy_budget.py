"""The RHex energy budget (``benchmarks/rhex_energy_budget.py``) on torques and speeds worked by
hand: work split by sign, copper loss, the clip of a non-regenerating motor, and f_e as the
metrics compute it (RHex eq. (5))."""

import math

import numpy as np
import pytest

from conftest import benchmark_module
from gaitjax.metrics import G
from gaitjax.metrics import rhex as mrhex


@pytest.fixture(scope="module")
def eb():
    with benchmark_module("rhex_energy_budget") as mod:
        yield mod


def test_energy_parts_split_work_by_sign_and_clip_only_the_negative_power(eb):
    k_t, r, dt = 0.776, 2.5, 0.002
    # two motors, two ticks: motor 0 drives (1 N m at 2 rad/s), motor 1 brakes hard (-0.2 N m at
    # 20 rad/s: -4 W mechanical, 0.166 W copper, so -3.83 W electrical, clipped to 0)
    torque = np.array([[1.0, -0.2], [1.0, -0.2]])
    omega = np.array([[2.0, 20.0], [2.0, 20.0]])
    e = eb.energy_parts(torque, omega, k_t, r, dt)
    cu0, cu1 = r * (1.0 / k_t) ** 2, r * (0.2 / k_t) ** 2
    assert e["positive"] == pytest.approx(2 * 2.0 * dt)
    assert e["negative"] == pytest.approx(2 * -4.0 * dt)
    assert e["copper"] == pytest.approx(2 * (cu0 + cu1) * dt)
    assert e["unclipped"] == pytest.approx(2 * (2.0 + cu0 - 4.0 + cu1) * dt)
    assert e["clipped"] == pytest.approx(2 * (2.0 + cu0) * dt)  # the braking motor's power lost, not returned
    assert e["clipped"] - e["unclipped"] == pytest.approx(-2 * (-4.0 + cu1) * dt)


def test_f_e_is_the_metrics_specific_resistance(eb):
    e_motors, p_el, t, mass, d = 80.0, 15.0, 4.0, 7.0, 1.6
    want = float(mrhex.specific_resistance(e_motors + p_el * t, mass, d, True))
    assert eb.f_e(e_motors, p_el, t, mass, d) == pytest.approx(want, rel=1e-6)
    assert eb.f_e(e_motors, p_el, t, mass, d) == pytest.approx((80 + 60) / (7 * G * 1.6))
    assert math.isinf(eb.f_e(e_motors, p_el, t, mass, 0.0)) and math.isinf(eb.f_e(e_motors, p_el, t, mass, -0.1))


def test_contact_work_splits_a_pyramid_into_normal_and_tangential_power_exactly(eb):
    # one condim-3 contact on a 5-dof system: normal row J_n, tangent rows J_t1, J_t2, friction
    # mu = (0.9, 0.7); forces chosen in the contact frame (f_n = 10, f_t = (3, -2)) and put on
    # the pyramid's four edges J_n +- mu_k J_tk as the solver's rows are
    rng = np.random.default_rng(3)
    Jn, Jt = rng.normal(size=5), rng.normal(size=(2, 5))
    mu = np.array([0.9, 0.7])
    fn, ft = 10.0, np.array([3.0, -2.0])
    # edge forces: sum = f_n, mu_k (f+ - f-) = f_tk; split the normal evenly over the two pairs
    edges = []
    for k in range(2):
        d = ft[k] / mu[k]
        edges += [fn / 4 + d / 2, fn / 4 - d / 2]
    f = np.array([0.0] + edges)  # one row of another constraint before the contact
    J = np.vstack([rng.normal(size=5)] + [Jn + s * mu[k] * Jt[k] for k in range(2) for s in (1, -1)])
    v = rng.normal(size=5)
    pn, pt = eb.contact_work(f, J, 1, 3, v)
    assert pn == pytest.approx(fn * (Jn @ v))
    assert pt == pytest.approx(float(ft @ (Jt @ v)))
    assert pn + pt == pytest.approx(float(f[1:] @ (J[1:] @ v)))  # the rows' own power
    # a frictionless contact (condim 1) is one normal row
    pn1, pt1 = eb.contact_work(np.array([4.0]), Jn[None], 0, 1, v)
    assert pn1 == pytest.approx(4.0 * (Jn @ v)) and pt1 == 0.0
