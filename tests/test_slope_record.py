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


def test_a_turned_slope_tilts_gravity_toward_its_uphill_Y1(sr):
    """(Y1) through the robot's own model parameters (climb applied, then traverse): the gravity
    of the MJX model has the slope's angle and its uphill lies at psi0."""
    from mujoco import mjx

    from gaitjax.params import nest
    from gaitjax.robots import get_robot
    from gaitjax.rollout import apply_model_params

    robot = get_robot("rhex")
    base = mjx.put_model(robot.mj_model)
    for theta, psi0 in ((15.0, 10.0), (15.0, -25.0), (20.0, 0.0)):
        a, b = sr.slope_rotated(math.radians(theta), math.radians(psi0))
        flat = {mp.spec.name: mp.spec.choices[mp.spec.default] if mp.spec.choices else mp.spec.default
                for mp in robot.model_params}
        flat.update({"terrain.climb": a, "terrain.traverse": b})
        mx = apply_model_params(robot, base, nest(flat))
        g = np.asarray(mx.opt.gravity, np.float64)
        assert math.degrees(math.acos(-g[2] / np.linalg.norm(g))) == pytest.approx(theta, abs=1e-4)
        assert math.degrees(math.atan2(-g[1], -g[0])) == pytest.approx(psi0, abs=1e-4)


def test_the_offset_rule_tells_an_unstable_climb_from_a_bias(sr):
    # a heading error that grows on its own side: unstable
    rows = {-10.0: [-30.0, -25.0, -40.0, -5.0], 0.0: [3.0, -2.0, 8.0, -6.0], 10.0: [35.0, 22.0, 50.0, 21.0]}
    assert sr.offset_verdict(rows, 4).startswith("unstable")
    # every rollout ends left of uphill whatever its start: a bias to the left
    rows = {-10.0: [12.0, 8.0, 20.0, -3.0], 0.0: [15.0, 9.0, 30.0, 4.0], 10.0: [40.0, 35.0, 28.0, 50.0]}
    assert sr.offset_verdict(rows, 4) == "bias: the gait turns left (7 of 8 at +-offsets, 4 of 4 at 0)"
    # a start that does not grow by more than 10 deg beyond itself is not growth
    rows = {-10.0: [-15.0, -18.0, -12.0, -19.0], 10.0: [15.0, 18.0, 12.0, 19.0]}
    assert sr.offset_verdict(rows, 4) == "mixed"
    assert sr.offset_verdict({5.0: [1.0], 10.0: [2.0]}, 1) == "needs offsets of both signs"


def test_yaw_moment_of_an_uphill_push_behind_the_com_turns_the_error_further_Y2(sr):
    # heading 10 deg left of uphill (+x); a rear foot 0.2 m behind the COM along the heading
    # pushed uphill by 10 N and across the slope by 3 N: M = r x f about z, by hand
    h = math.radians(10.0)
    r = np.array([-0.2 * math.cos(h), -0.2 * math.sin(h), -0.1])
    com = np.array([1.0, 2.0, 0.3])
    f = np.array([10.0, 3.0, 40.0])
    m = sr.yaw_moment_parts((com + r)[None], f[None], com, 0.0, ["rear"])
    assert m[("rear", "up")] == pytest.approx(r[0] * 0.0 - r[1] * 10.0)  # = 0.2 sin(10 deg) 10 > 0: further left
    assert m[("rear", "up")] > 0
    assert m[("rear", "across")] == pytest.approx(r[0] * 3.0)
    # the same push on a front foot ahead of the COM turns the robot back toward uphill
    m = sr.yaw_moment_parts((com - r)[None], f[None], com, 0.0, ["front"])
    assert m[("front", "up")] < 0
    # the split is exact: the parts sum to the whole tangential moment, for any uphill direction
    rng = np.random.default_rng(0)
    pos, frc = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    parts = sr.yaw_moment_parts(pos, frc, np.zeros(3), 0.7, ["front", "rear", "rear", "middle", "front"])
    whole = float(np.sum(pos[:, 0] * frc[:, 1] - pos[:, 1] * frc[:, 0]))
    assert sum(parts.values()) == pytest.approx(whole)
    # where the uphill reaction acts: behind the COM by 0.2 m
    m1, m0 = sr.uphill_reaction_sums((com + r)[None], f[None], com, 0.0, h)
    assert m1 / m0 == pytest.approx(-0.2)


def test_the_moment_rule_names_a_weathervane_only_when_the_rear_turns_it(sr):
    def row(front, middle, rear, up_share=0.8):
        r = {}
        for g, v in (("front", front), ("middle", middle), ("rear", rear), ("chassis", 0.0)):
            r[(g, "up")], r[(g, "across")] = up_share * v, (1 - up_share) * v
        r["total"] = front + middle + rear
        return r

    rows = [row(-0.1, -0.1, 0.3)] * 16
    assert sr.moment_verdict(rows).startswith("weathervane")
    # the front pair turns it: not a weathervane, and the front named
    rows = [row(0.4, -0.1, 0.1)] * 16
    v = sr.moment_verdict(rows)
    assert v.startswith("not a weathervane") and "the front pair" in v
    # a total that is not positive voids the probe
    rows = [row(-0.3, -0.1, 0.2)] * 16
    assert sr.moment_verdict(rows).startswith("void")


def test_roll_moment_of_a_push_up_under_the_left_side_rolls_it_left_side_up_Y3(sr):
    # heading 30 deg; a left foot 0.1 m to the left of the COM and 0.08 m below it, pushed up by
    # 20 N and sideways (to the right) by 5 N; moments about h through the COM, by hand
    psi = math.radians(30.0)
    h = np.array([math.cos(psi), math.sin(psi), 0.0])
    lat = np.array([-h[1], h[0], 0.0])
    com = np.array([0.5, -0.2, 0.1])
    r = 0.1 * lat + np.array([0.0, 0.0, -0.08]) + 0.05 * h  # the forward offset has no roll arm
    f = np.array([0.0, 0.0, 20.0]) - 5.0 * lat + 7.0 * h  # and neither has the forward force
    m = sr.roll_moment_parts((com + r)[None], f[None], com, psi, ["left"])
    assert m[("left", "normal")] == pytest.approx(0.1 * 20.0)  # left side up: positive
    assert m[("left", "lateral")] == pytest.approx(-0.08 * 5.0)  # a push to the right below the COM: right side up
    # the parts add up to the whole moment about h, for any forces
    rng = np.random.default_rng(1)
    pos, frc = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    parts = sr.roll_moment_parts(pos, frc, np.zeros(3), psi, ["left", "right", "left", "chassis"])
    assert sum(parts.values()) == pytest.approx(float(np.sum(np.cross(pos, frc) @ h)))


def test_the_roll_rule_names_landing_lateral_or_neither(sr):
    def row(normal, lateral):
        r = {(g, p): 0.0 for g in sr.SIDES for p in ("normal", "lateral")}
        r[("left", "normal")], r[("right", "lateral")] = normal, lateral
        r["total"] = normal + lateral
        return r

    assert sr.roll_verdict([row(1.0, 0.2)] * 9 + [row(0.1, 0.5)]).startswith("landing")
    assert sr.roll_verdict([row(-0.2, 1.0)] * 10).startswith("lateral")
    assert sr.roll_verdict([row(1.0, 0.2)] * 5 + [row(0.1, 0.5)] * 5).startswith("neither")
    assert sr.roll_verdict([row(-1.0, 0.2)] * 10).startswith("void")


def test_bodies_are_grouped_by_pair_and_side(sr):
    assert [sr.pair_of(b) for b in ("FL_leg", "MR_bend", "RR_arc", "chassis")] == ["front", "middle", "rear", "chassis"]
    assert [sr.side_of(b) for b in ("FL_leg", "ML_arc", "RR_bend", "chassis")] == ["left", "left", "right", "chassis"]
