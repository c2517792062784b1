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
