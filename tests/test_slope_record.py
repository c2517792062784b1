"""The slope recorder's climb analyses (``benchmarks/rhex_slope_record.py``) on frames built by
hand: the heading of a yawed body, and how a climb that turns back is classed."""

import math

import numpy as np
import pytest

from conftest import benchmark_module


@pytest.fixture(scope="module")
def sr():
    with benchmark_module("rhex_slope_record") as mod:
        yield mod


def _frames(xs, yaws):
    """qpos frames (n, 7) of a free body at x = xs, yawed by yaws (rad), level."""
    q = np.zeros((len(xs), 7))
    q[:, 0] = xs
    q[:, 3] = np.cos(np.asarray(yaws) / 2)
    q[:, 6] = np.sin(np.asarray(yaws) / 2)
    return q


def test_heading_is_the_yaw(sr):
    for yaw in (0.0, 0.5, -2.0, 3.0):
        assert sr.heading(_frames([0.0], [yaw])[0, 3:7]) == pytest.approx(yaw)


def test_turnback_classes_a_climb_by_its_heading_on_the_way_down(sr):
    t = np.arange(6) * 10.0
    xs = [0.0, 1.0, 2.0, 1.0, -0.5, -3.0]  # up to 2 m at 20 s, back below the start at 40 s
    turn = sr.turnback(_frames(xs, [0.0, 0.0, 0.1, 1.5, 3.0, 3.1]), t)
    assert turn["peak"] == pytest.approx(2.0) and turn["t_peak"] == 20.0 and turn["t_back"] == 40.0
    assert turn["head_peak"] == pytest.approx(math.degrees(0.1)) and turn["head_back"] == pytest.approx(math.degrees(3.0))
    assert turn["end"] == pytest.approx(-3.0) and sr.turnback_mode(turn) == "turn"
    slide = sr.turnback(_frames(xs, [0.0, 0.0, 0.0, 0.2, -0.3, 0.0]), t)
    assert sr.turnback_mode(slide) == "slide back" and slide["head_back"] == pytest.approx(math.degrees(0.3))
    side = sr.turnback(_frames(xs, [0.0, 0.0, 0.0, 1.0, 1.4, 1.6]), t)
    assert sr.turnback_mode(side) == "sideways"
    up = sr.turnback(_frames([0.0, 1.0, 2.0, 1.5, 1.0, 0.5], [0.0] * 6), t)
    assert up["t_back"] is None and sr.turnback_mode(up) == "stays up"
