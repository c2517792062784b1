"""Phase portraits of the clock gaits on the torus: the wrap-around arithmetic by hand, and one
compiled RHex recorder (rhex + clock, 2 s, batch 1) shared by the physics tests here."""

import math
import re
from pathlib import Path

import jax
import numpy as np
import pytest

from gaitjax.errors import UserError
from gaitjax.viz import (Recording, circular_mean, clock_trace, last_cycles, phase_differences,
                         split_at_wraps, torus_figure, torus_window, unwrap)

ROOT = Path(__file__).resolve().parents[1]
DURATION, SETTLE = 2.0, 0.5
FEEDFORWARD = {"clock.omega": 1.5}  # the hand-made tripod walk: k_ff = 0, k_cd = 2
FEEDBACK = {"clock.omega": 1.5, "clock.k_ff": 6.0, "clock.k_cd": 0.5}
PI = math.pi


def pieces(path, period=1.0, lower=0.0):
    return [p.round(12).tolist() for p in split_at_wraps(np.array(path, float), period, lower)]


# ---- the arithmetic, by hand ------------------------------------------------------------------
def test_a_path_inside_the_square_is_one_piece():
    assert pieces([(0.1, 0.2), (0.3, 0.4), (0.5, 0.45)]) == [[[0.1, 0.2], [0.3, 0.4], [0.5, 0.45]]]
    assert pieces([(2.3, -0.9), (2.4, -0.8)]) == [[[0.3, 0.1], [0.4, 0.2]]]  # another lift


@pytest.mark.parametrize("path, expected", [
    # out through the right edge, in through the left, both ends on the edge
    ([(0.8, 0.5), (1.2, 0.5)], [[[0.8, 0.5], [1.0, 0.5]], [[0.0, 0.5], [0.2, 0.5]]]),
    # out through the left edge, in through the right
    ([(0.1, 0.5), (-0.1, 0.5)], [[[0.1, 0.5], [0.0, 0.5]], [[1.0, 0.5], [0.9, 0.5]]]),
    # through the corner: one cut, not two
    ([(0.9, 0.9), (1.1, 1.1)], [[[0.9, 0.9], [1.0, 1.0]], [[0.0, 0.0], [0.1, 0.1]]]),
    # one step crossing x (at t = 1/2) and then y (at t = 3/4): three pieces
    ([(0.9, 0.7), (1.1, 1.1)], [[[0.9, 0.7], [1.0, 0.9]], [[0.0, 0.9], [0.05, 1.0]],
                                [[0.05, 0.0], [0.1, 0.1]]]),
    # a step landing exactly on the edge continues from the opposite one
    ([(0.9, 0.5), (1.0, 0.5), (1.1, 0.5)], [[[0.9, 0.5], [1.0, 0.5]], [[0.0, 0.5], [0.1, 0.5]]]),
])
def test_split_at_wraps_hand_cases(path, expected):
    assert pieces(path) == expected


def test_split_with_a_time_axis_and_a_shifted_window():
    # (time, angle): time is not periodic
    assert pieces([(0.0, 0.9), (1.0, 1.1)], period=(np.inf, 1.0)) == [
        [[0.0, 0.9], [0.5, 1.0]], [[0.5, 0.0], [1.0, 0.1]]]
    # the window [-1/2, 1/2): the seam at 1/2
    assert pieces([(0.4, 0.0), (0.6, 0.0)], lower=-0.5) == [
        [[0.4, 0.0], [0.5, 0.0]], [[-0.5, 0.0], [-0.4, 0.0]]]
    # in radians, the default period
    two = split_at_wraps(np.array([[6.0, 1.0], [6.5, 1.0]]))
    assert len(two) == 2 and two[0][-1, 0] == pytest.approx(2 * PI) and two[1][0, 0] == 0.0


def test_unwrapped_winding_path_splits_into_pieces_joined_across_the_seam():
    rng = np.random.default_rng(0)
    lifted = np.cumsum(rng.uniform(-0.05, 0.15, (400, 2)), axis=0)  # winds several times
    wrapped = lifted % 1.0
    back = unwrap(wrapped, 1.0)
    assert np.allclose(back - back[0], lifted - lifted[0])
    ps = split_at_wraps(back, 1.0)
    crossings = int(np.sum(np.abs(np.diff(np.floor(back), axis=0))))
    assert len(ps) >= 2 and len(ps) <= crossings + 1
    for p in ps:
        assert p.min() >= -1e-12 and p.max() <= 1 + 1e-12  # inside the square
        assert np.abs(np.diff(p, axis=0)).max() < 0.2  # no line across it
    for a, b in zip(ps[:-1], ps[1:]):  # each cut leaves through one edge, enters the opposite
        d = a[-1] - b[0]
        assert np.allclose(d - np.round(d), 0.0, atol=1e-9) and np.abs(np.round(d)).sum() >= 1


def test_unwrap_takes_the_short_way_round():
    assert unwrap([0.9, 0.95, 0.02, 0.07], 1.0) == pytest.approx([0.9, 0.95, 1.02, 1.07])
    assert unwrap([0.1, 0.02, 0.95], 1.0) == pytest.approx([0.1, 0.02, -0.05])
    assert unwrap([6.2, 0.1], 2 * PI) == pytest.approx([6.2, 2 * PI + 0.1])


def test_circular_mean_across_the_seam():
    m = circular_mean([0.1, 2 * PI - 0.1])
    assert min(m, 2 * PI - m) < 1e-9
    assert circular_mean([PI - 0.2, PI + 0.2, -PI]) == pytest.approx(PI)


def test_window_puts_the_seam_away_from_the_stances():
    from gaitjax.gaits.clock import buehler_clock

    u, a, b = buehler_clock()
    # leg angles: stances around 0 (straight down), the seam at pi in the recirculation
    assert torus_window(np.c_[a, b]).tolist() == [-PI, -PI]
    # the clock of a winding template starts at 0; a non-winding axis is centred on the gait
    assert torus_window(2 * PI * np.c_[u, u], (1, 1)).tolist() == [0.0, 0.0]
    assert torus_window(2 * PI * np.c_[u, 0 * u], (1, 0)).tolist() == [0.0, -PI]


def test_not_a_clock_gait_is_refused_in_one_line(capsys):
    from gaitjax.cli import main

    rec = Recording(robot=None, params={}, t=np.zeros(3), qpos=np.zeros((3, 7)), feet=None,
                    metrics={}, dt=0.002, gait="ellipse")
    with pytest.raises(UserError, match="not a clock gait"):
        clock_trace(rec)
    rc = main(["diagram", str(ROOT / "sweeps" / "minitaur_cpu.toml"), "--torus"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert err[0].startswith("gaitjax: error: gait 'ellipse' is not a clock gait")


# ---- recorded RHex walks ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def evaluator():
    from gaitjax.registry import get_evaluator

    return get_evaluator("rhex", "clock", DURATION, SETTLE)


def _record(ev, params):
    from gaitjax.rollout import rollout_keys

    defaults = ev.param_set.defaults()
    vals = {**defaults, **params}
    flat = {k: np.array([v], np.float32) for k, v in vals.items()}
    metrics, traj = ev.record(flat, rollout_keys(0, [0]))
    return Recording(robot=ev.robot, params=vals, t=ev.time, qpos=traj["qpos"][0],
                     feet=traj["feet"][0], metrics={k: v[0] for k, v in metrics.items()},
                     dt=ev.dt, gait="clock", q_des=traj["q_des"][0],
                     gait_state=jax.tree.map(lambda v: v[0], traj["gait_state"]))


@pytest.fixture(scope="module")
def walks(evaluator):
    recs = {name: _record(evaluator, p) for name, p in
            (("feedforward", FEEDFORWARD), ("feedback", FEEDBACK))}
    return {name: (rec, clock_trace(rec)) for name, rec in recs.items()}


def _late(rec):
    sel = last_cycles(rec, 2.0)  # two whole cycles, after the start-up blend (0.5 s)
    assert rec.t[sel][0] > rec.params["clock.ramp"]
    return sel


def test_recorded_clock_reproduces_the_recorded_targets(walks):
    """The clock state recorded in each frame, through the PLH, gives the joint targets the
    gait commanded (after the start-up blend, each leg's target is its virtual leg's phi)."""
    for rec, tr in walks.values():
        assert tr.s.shape == tr.theta.shape == (len(rec.t), 2)
        late = _late(rec)
        legs = list(rec.robot.legs)
        for g, group in enumerate(tr.groups):
            idx = [legs.index(x) for x in group]
            err = (rec.q_des[late][:, idx] - tr.phi[late, g][:, None] + PI) % (2 * PI) - PI
            assert np.abs(err).max() < 1e-3  # rad, over every late tick and leg


def test_tripod_portrait_has_the_tripods_half_a_cycle_apart(walks):
    rec, tr = walks["feedforward"]
    late = _late(rec)
    d_theta, d_s = phase_differences(tr, late)
    assert abs(abs(d_theta) - PI) < 0.1 * PI and abs(d_s) < 1e-4
    by_hand = circular_mean(tr.theta[late, 1] - tr.theta[late, 0])
    assert abs(by_hand - PI) < 0.1 * PI
    # feedforward from the template cycle: the two clocks stay together on the diagonal
    assert np.abs(tr.s[:, 1] - tr.s[:, 0]).max() < 1e-4
    # both clocks wind forward at omega; the legs follow the commanded angles
    omega = rec.params["clock.omega"]
    assert (tr.s[-1] - tr.s[0]) / (2 * PI) == pytest.approx([omega * DURATION] * 2, rel=0.02)
    err = np.abs((tr.theta - tr.phi + PI)[late] % (2 * PI) - PI)
    assert np.median(err) < 0.2


def test_feedback_pulls_the_clock_toward_the_legs(walks):
    def circ(x):
        return (x + PI) % (2 * PI) - PI

    def lag(rec, tr):  # how far the clock is from the legs' phase in clock space, eq. (4)
        return np.abs(circ(tr.s - tr.s_legs)[_late(rec)]).max()

    assert lag(*walks["feedback"]) < 0.8 * lag(*walks["feedforward"])
    # the clocks leave the template, following the legs' phase difference
    rec, fb = walks["feedback"]
    late = _late(rec)
    ds = (fb.s[:, 1] - fb.s[:, 0])[late]
    dl = circ(fb.s_legs[:, 1] - fb.s_legs[:, 0])[late]
    assert np.ptp(ds) > 0.05 and np.corrcoef(ds, dl)[0, 1] > 0.8


def test_portrait_draws_no_line_across_the_square(walks):
    rec, tr = walks["feedforward"]
    fig = torus_figure(rec, trace=tr)
    ax_c, ax_g, ax_t = fig.axes[:3]
    for ax in (ax_c, ax_g):
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert x1 - x0 == pytest.approx(2 * PI) and y1 - y0 == pytest.approx(2 * PI)
        n_traj = 0
        for line in ax.get_lines():
            xy = line.get_xydata()
            assert xy[:, 0].min() >= x0 - 1e-6 and xy[:, 0].max() <= x1 + 1e-6
            assert xy[:, 1].min() >= y0 - 1e-6 and xy[:, 1].max() <= y1 + 1e-6
            if line.get_color() in ("C0", "C3"):  # s, theta, ...: small steps, none across
                n_traj += 1
                assert np.abs(np.diff(xy, axis=0)).max() < 0.5
        assert n_traj >= 6  # the walk winds: its two paths are cut into several pieces
    assert ax_g.get_xlim()[0] == pytest.approx(-PI)  # leg angles centred on straight down
    shown = float(re.search(r"θ₁ = ([-+][0-9.]+)π", ax_t.get_title()).group(1))
    assert abs(abs(shown) - 1.0) < 0.15  # the title gives the tripods' phase difference, ~pi


def test_diagram_torus_command_writes_the_portrait(walks, tmp_path, capsys):
    from gaitjax.cli import main

    spec = tmp_path / "walk.toml"
    spec.write_text(f'name = "walk"\nrobot = "rhex"\ngait = "clock"\nduration = {DURATION}\n'
                    f'settle = {SETTLE}\n[fixed]\nclock.omega = 1.5\n')
    png = tmp_path / "portrait.png"
    assert main(["diagram", str(spec), "--at", "k_ff=0", "--torus", "-o", str(png)]) == 0
    assert capsys.readouterr().out.strip() == str(png)
    from PIL import Image

    im = np.asarray(Image.open(png).convert("L"))
    assert im.shape[1] > 2 * im.shape[0] and im.std() > 10  # three panels, not blank
