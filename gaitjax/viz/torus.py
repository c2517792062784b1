"""Torus portraits of clock gaits (the RHex seed's Figs. 2 and 3; ``clock``, ``clock-climb``, ``clock-traverse``):
the clock s in C = T^2 (the PLH's input) and the virtual leg angles theta in G = T^2 (its output,
measured: each virtual leg's circular mean of its legs' angles), over the last ``cycles`` clock
periods, each on a square of side 2 pi with opposite edges identified. The clock state is part
of every recorded frame (the rollout records the gait's state), which :func:`clock_trace`
reads. A path
is lifted to the covering space (:func:`unwrap`) and cut where it leaves the square
(:func:`split_at_wraps`), so that no line is drawn across it. An axis along which the gait does
not wind around (the traversal gait's uphill virtual leg), and every leg-angle axis, is shown
with its seam where the gait has no PLH vertex, away from the stances (:func:`torus_window`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError
from gaitjax.viz.recording import Recording
from gaitjax.viz.diagram import gait_period


TWO_PI = 2.0 * math.pi

#: the clock gaits and their virtual-leg groupings (:data:`gaitjax.gaits.clock.GROUPINGS`)
CLOCK_GAITS = {"clock": "tripod", "clock-climb": "hill-climbing",
               "clock-traverse": "hill-traversal"}


def require_clock_gait(gait: str | None) -> str:
    """The leg grouping of a clock gait; a :class:`UserError` for any other gait."""
    if gait not in CLOCK_GAITS:
        raise UserError(f"gait {gait!r} is not a clock gait: a torus portrait needs one of "
                        f"{', '.join(CLOCK_GAITS)}")
    return CLOCK_GAITS[gait]


def _periods(period, k: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(period, dtype=float), (k,)).copy()


def unwrap(x, period=TWO_PI) -> np.ndarray:
    """Lift samples (N, k) of a path on the torus to a continuous path in the covering space R^k:
    every step is taken as the shortest one, in [-period/2, period/2) per axis (so consecutive
    samples must lie less than half a period apart). ``period`` is a scalar or one per axis;
    ``inf`` marks an axis that is not periodic (time)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        return unwrap(x[:, None], period)[:, 0]
    if len(x) < 2:
        return x.copy()
    per = _periods(period, x.shape[1])
    d = np.diff(x, axis=0)
    fin = np.isfinite(per)
    d[:, fin] -= per[fin] * np.floor(d[:, fin] / per[fin] + 0.5)
    return np.concatenate([x[:1], x[:1] + np.cumsum(d, axis=0)])


def split_at_wraps(path, period=TWO_PI, lower=0.0) -> list[np.ndarray]:
    """Cut a continuous (lifted) path (N, k) into pieces that each lie in the window
    ``[lower, lower + period)^k``: where the path leaves the window through one edge it is cut at
    the edge, and continues from the opposite edge (both ends interpolated onto the edges, a
    corner crossing cut once), so that drawing each piece as a line never crosses the window.
    ``period`` and ``lower`` are scalars or one per axis; ``inf`` marks an axis that is not
    periodic. Pieces of a single point are dropped (unless the path is one point)."""
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or len(p) == 0:
        raise ValueError(f"split_at_wraps: expected a path of shape (N, k), got {p.shape}")
    k = p.shape[1]
    per = _periods(period, k)
    lo = _periods(lower, k)
    fin = np.isfinite(per)
    per0 = np.where(fin, per, 0.0)

    def cell(x):  # which copy of the window holds x, per axis (0 along a non-periodic axis)
        c = np.zeros(k)
        c[fin] = np.floor((x[fin] - lo[fin]) / per[fin])
        return c

    def local(x, c):
        return x - c * per0

    def add(seg, y):
        if not seg or not np.allclose(seg[-1], y, rtol=0.0, atol=1e-12):
            seg.append(y)

    pieces: list[list[np.ndarray]] = []
    c = cell(p[0])
    cur = [local(p[0], c)]
    for a, b in zip(p[:-1], p[1:]):
        ca, cb = cell(a), cell(b)
        events: list[tuple[float, int, int]] = []  # (t in [0, 1], axis, +1 up / -1 down)
        for i in np.flatnonzero(fin & (ca != cb)):
            if cb[i] > ca[i]:  # up through the edges of cells ca+1 .. cb
                for m in range(int(ca[i]) + 1, int(cb[i]) + 1):
                    events.append(((lo[i] + m * per[i] - a[i]) / (b[i] - a[i]), int(i), 1))
            else:  # down through the lower edges of cells ca .. cb+1
                for m in range(int(ca[i]), int(cb[i]), -1):
                    events.append(((lo[i] + m * per[i] - a[i]) / (b[i] - a[i]), int(i), -1))
        events.sort()
        j = 0
        while j < len(events):  # crossings at (nearly) the same t cross together: a corner
            t = events[j][0]
            x = a + t * (b - a)
            add(cur, local(x, c))
            while j < len(events) and events[j][0] - t < 1e-12:
                c[events[j][1]] += events[j][2]
                j += 1
            pieces.append(cur)
            cur = [local(x, c)]
        add(cur, local(b, c))
        c = cb
    pieces.append(cur)
    out = [np.array(s) for s in pieces if len(s) >= 2]
    return out or [np.array(pieces[0][:1])]


def circular_mean(a, period=TWO_PI) -> float:
    """The circular mean of angles ``a``, in [0, period)."""
    w = TWO_PI / period * np.asarray(a, dtype=float)
    m = math.atan2(float(np.mean(np.sin(w))), float(np.mean(np.cos(w))))
    return (m * period / TWO_PI) % period


def torus_window(points, rotation=None, period=TWO_PI) -> np.ndarray:
    """The lower corner (k,) of the square ``[lower, lower + period)^k`` a portrait shows.

    Along an axis where ``rotation`` (if given) is non-zero the window starts at 0 (the clock's
    origin, PLH vertex 0). Along every other axis its edge, the seam, goes where it is farthest
    from ``points`` (on the circle), among the quarter periods; ties go to 0, then -period/2. For
    the leg angles with ``points`` the PLH's gait vertices, this puts the seam in the legs' fast
    recirculation and the stances (around 0, straight down) in the middle of the square.
    """
    x = np.asarray(points, dtype=float)
    low = np.zeros(x.shape[1])
    q = period / 4
    candidates = (0.0, -2 * q, -q, q)
    for i in range(x.shape[1]):
        if rotation is not None and rotation[i] != 0:
            continue
        dist = [float(np.min(np.abs((x[:, i] - c + period / 2) % period - period / 2)))
                for c in candidates]
        low[i] = candidates[int(np.argmax(np.round(dist, 9)))]
    return low


@dataclass
class ClockTrace:
    """A clock gait's rollout on the torus: angles in rad, paths lifted (continuous)."""

    grouping: str
    groups: tuple  #: leg names of virtual legs 1 and 2
    A: tuple  #: rotation vector of the model gait (clock space)
    B: tuple  #: rotation vector of the generated gait (leg angles)
    t: np.ndarray  #: (T,) s
    s: np.ndarray  #: (T, 2) the clock after each tick, the PLH's input, RHex eq. (2)
    s_legs: np.ndarray  #: (T, 2) h^-1(theta): the legs' phase in clock space, RHex eq. (4)
    theta: np.ndarray  #: (T, 2) the measured virtual leg angles, the PLH's output side
    phi: np.ndarray  #: (T, 2) h(s): the commanded virtual leg angles, RHex eq. (3)
    model: np.ndarray  #: (M, 2) the model gait (template cycle s = u A), one cycle
    model_vertices: np.ndarray  #: (n, 2) the PLH's domain vertices on it, u_i A
    gait: np.ndarray  #: (M, 2) the generated gait, the polygon through (a_i, b_i)
    gait_vertices: np.ndarray  #: (n, 2) (a_i, b_i)
    domain_edges: np.ndarray  #: (E, 2, 2) edges of the PLH's triangulation in C
    codomain_edges: np.ndarray  #: (E, 2, 2) and their images in G


def clock_trace(rec: Recording) -> ClockTrace:
    """The clock s, the legs' angles theta and the PLH of a recorded clock-gait rollout.

    s is the clock state the rollout recorded in each frame (``rec.gait_state.s``, turns).
    """
    from gaitjax import phase, plh
    from gaitjax.gaits.clock import GROUPINGS, ROTATION, gait_plh

    grouping = require_clock_gait(rec.gait)
    if rec.gait_state is None or not hasattr(rec.gait_state, "s"):
        raise UserError("the recording holds no clock state (record it with gaitjax.viz.record)")
    from gaitjax.gaits import get_gait

    gait = get_gait(rec.gait, rec.robot)
    leaf = {sp.leaf: float(rec.params.get(sp.name, sp.default_number)) for sp in gait.params}
    aq = np.asarray(rec.robot.act_qpos)
    q_legs = rec.qpos[:, aq]
    s = np.asarray(rec.gait_state.s, np.float64)

    legs = list(rec.robot.legs)
    groups = GROUPINGS[grouping]
    turns = q_legs / TWO_PI
    theta = np.stack([np.asarray(phase.cmean(turns[:, [legs.index(x) for x in g]], axis=1))
                      for g in groups], axis=-1)  # footnote 5: each virtual leg's average angle
    A = ROTATION[grouping]
    n = sum(1 for k in leaf if k[0] == "a" and k[1:].isdigit())
    sub = 5
    h = gait_plh({k: np.float64(v) for k, v in leaf.items()}, n_vertices=n, A=A, B=A, sub=sub)
    h = h._replace(P=np.asarray(h.P, np.float64), Q=np.asarray(h.Q, np.float64))
    ng = n * sub
    s_legs = np.asarray(plh.apply_inverse(h, phase.wrap(theta)), np.float64)
    phi = np.asarray(plh.apply(h, phase.wrap(s)), np.float64)

    def edges(V):
        return np.concatenate([V[:, [0, 1]], V[:, [1, 2]], V[:, [2, 0]]])

    gait_poly = np.concatenate([h.Q[:ng], h.Q[:1] + np.asarray(A, float)])
    return ClockTrace(
        grouping=grouping, groups=groups, A=tuple(A), B=tuple(A), t=np.asarray(rec.t),
        s=TWO_PI * unwrap(s, 1.0), s_legs=TWO_PI * unwrap(s_legs, 1.0),
        theta=TWO_PI * unwrap(theta, 1.0), phi=TWO_PI * unwrap(phi, 1.0),
        model=TWO_PI * np.array([[0.0, 0.0], A], dtype=float),
        model_vertices=TWO_PI * h.P[:ng:sub], gait=TWO_PI * gait_poly,
        gait_vertices=TWO_PI * h.Q[:ng:sub],
        domain_edges=TWO_PI * edges(np.asarray(plh.simplices(h), np.float64)),
        codomain_edges=TWO_PI * edges(np.asarray(plh.simplices(h, codomain=True), np.float64)))


def last_cycles(rec: Recording, cycles: float = 2.0) -> np.ndarray:
    """(T,) bool: the frames of the last ``cycles`` gait periods of ``rec`` (whole cycles, so
    that averages over them are not biased by a part-cycle)."""
    span = min(cycles * gait_period(rec), rec.t[-1] - rec.t[0])
    return rec.t >= rec.t[-1] - span


def phase_differences(tr: ClockTrace, sel=None) -> tuple[float, float]:
    """The virtual legs' phase difference over the frames ``sel`` (default all): the circular
    means of theta_2 - theta_1 and of s_2 - s_1 (rad, in (-pi, pi]). For a tripod walk the first
    is near pi (the tripods half a cycle apart) and, on the template cycle, the second 0."""
    sel = slice(None) if sel is None else sel
    signed = lambda v: v - TWO_PI if v > math.pi + 1e-9 else v  # noqa: E731
    return (signed(circular_mean(tr.theta[sel, 1] - tr.theta[sel, 0])),
            signed(circular_mean(tr.s[sel, 1] - tr.s[sel, 0])))


def _pi_label(v: float) -> str:
    q = int(round(2 * v / math.pi))  # quarter turns
    if q == 0:
        return "0"
    num = {1: "π/2", 2: "π", 3: "3π/2", 4: "2π"}.get(abs(q), f"{abs(q) / 2:g}π")
    return ("-" if q < 0 else "") + num


def _draw_wrapped(ax, path, lower, period=TWO_PI, label=None, **kw):
    """Draw a lifted path cut at the window's edges; returns the pieces drawn."""
    pieces = split_at_wraps(path, period, lower)
    for j, seg in enumerate(pieces):
        ax.plot(seg[:, 0], seg[:, 1], label=label if j == 0 else None, **kw)
    return pieces


def _square(ax, lower, xlabel, ylabel):
    for i, (setlim, setticks, setlab) in enumerate(((ax.set_xlim, ax.set_xticks, ax.set_xlabel),
                                                    (ax.set_ylim, ax.set_yticks, ax.set_ylabel))):
        lo = float(lower[i])
        setlim(lo, lo + TWO_PI)
        ticks = lo + np.arange(5) * math.pi / 2
        setticks(ticks, [_pi_label(v) for v in ticks])
        setlab(xlabel if i == 0 else ylabel)
    ax.set_aspect("equal")


def torus_figure(rec: Recording, cycles: float = 2.0, title: str | None = None,
                 trace: ClockTrace | None = None):
    """The phase portrait (a matplotlib Figure) of the last ``cycles`` cycles of a clock gait:
    the clock space C with the model gait and the clock s (left), the gait space G with the
    generated gait and the leg angles theta (middle, both like the RHex seed's Fig. 3), and the
    virtual leg angles over time (right, like its Fig. 2)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tr = trace if trace is not None else clock_trace(rec)
    period = gait_period(rec)
    span = min(cycles * period, rec.t[-1] - rec.t[0])
    sel = last_cycles(rec, cycles)
    low_c = torus_window(tr.model_vertices, tr.A)
    low_g = torus_window(tr.gait_vertices)
    g1, g2 = (" ".join(g) for g in tr.groups)
    fig = Figure(figsize=(15, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_c, ax_g, ax_t = fig.subplots(1, 3, width_ratios=[1, 1, 1.35])
    grey = dict(color="#d9d9d9", lw=0.6, zorder=0)
    for ax, lo, E, gait, verts, line, dashed, labels in (
            (ax_c, low_c, tr.domain_edges, tr.model, tr.model_vertices, tr.s, tr.s_legs,
             ("model gait (template cycle s = uA)", "PLH vertices u_i A", "s: the clock",
              "h⁻¹(θ): the legs in clock space")),
            (ax_g, low_g, tr.codomain_edges, tr.gait, tr.gait_vertices, tr.theta, tr.phi,
             ("generated gait h(model gait)", "PLH vertices (a_i, b_i)", "θ: measured",
              "φ = h(s): commanded"))):
        for e in E:
            _draw_wrapped(ax, e, lo, **grey)
        _draw_wrapped(ax, gait, lo, color="0.45", lw=4, alpha=0.5, label=labels[0], zorder=1)
        v = lo + np.mod(verts - lo, TWO_PI)
        ax.plot(v[:, 0], v[:, 1], "o", color="0.3", ms=5, label=labels[1], zorder=2)
        _draw_wrapped(ax, line[sel], lo, color="C0", lw=1.6, label=labels[2], zorder=3)
        _draw_wrapped(ax, dashed[sel], lo, color="C3", lw=1.1, ls="--", label=labels[3], zorder=4)
        ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                  frameon=False)
    _square(ax_c, low_c, "s₁ (clock of virtual leg 1)", "s₂ (clock of virtual leg 2)")
    _square(ax_g, low_g, f"θ₁: virtual leg 1 ({g1})", f"θ₂: virtual leg 2 ({g2})")
    ax_c.set_title("clock space C (PLH input)", fontsize=10)
    ax_g.set_title("gait space G: leg angles (PLH output)", fontsize=10)

    # the leg angles over time (Fig. 2), each in its own window of the square
    t = tr.t[sel]
    for i, (name, col) in enumerate(((f"θ₁ ({g1})", "C0"), (f"θ₂ ({g2})", "C2"))):
        lo = (0.0, low_g[i])
        per = (np.inf, TWO_PI)
        _draw_wrapped(ax_t, np.c_[t, tr.theta[sel, i]], lo, per, color=col, lw=1.6, label=name)
        _draw_wrapped(ax_t, np.c_[t, tr.phi[sel, i]], lo, per, color=col, lw=1.0, ls="--",
                      label=f"φ{'₁₂'[i]} commanded")
    y0, y1 = float(low_g.min()), float(low_g.max()) + TWO_PI
    ax_t.set_ylim(y0, y1)
    ticks = np.arange(y0, y1 + 1e-9, math.pi / 2)
    ax_t.set_yticks(ticks, [_pi_label(v) for v in ticks])
    ax_t.set_xlim(t[0], t[-1])
    for kk in range(int(math.ceil(span / period)) + 1):
        x = t[-1] - kk * period
        if x >= t[0]:
            ax_t.axvline(x, color="#bbbbbb", lw=0.8, zorder=0)
    ax_t.set_xlabel("time [s]  (grey lines: one clock period apart)")
    ax_t.set_ylabel("virtual leg angle (0 = straight down)")
    if tr.A[0] == tr.A[1]:  # both virtual legs recirculate alike: a phase difference exists
        d_th, d_s = phase_differences(tr, sel)
        ax_t.set_title(f"leg angles: mean θ₂ − θ₁ = {d_th / math.pi:+.2f}π, "
                       f"s₂ − s₁ = {d_s / math.pi:+.2f}π", fontsize=10)
    else:
        ax_t.set_title(f"leg angles: rotation vector {tr.A}, virtual leg 2 does not "
                       "recirculate", fontsize=10)
    ax_t.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                frameon=False)
    m = rec.metrics
    p = rec.params
    gains = ", ".join(f"{k} {float(p[f'clock.{k}']):.3g}" for k in ("k_ff", "k_cd", "omega")
                      if f"clock.{k}" in p)
    fig.suptitle(title or (f"{rec.gait} ({tr.grouping} virtual legs), {gains}: last {cycles:g} "
                           f"cycles of {period:.3g} s; speed {float(m.get('speed', np.nan)):.2f} "
                           f"m/s, CoT {float(m.get('cot', np.nan)):.3g}"
                           + (", FELL" if int(m.get('fell', 0)) else "")), fontsize=11)
    return fig


# ---------------------------------------------------------------------------------------------
# video
