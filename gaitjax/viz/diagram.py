"""Footfall diagrams of a recorded rollout.

Footfalls: a foot is in stance while its centre is within ``foot_radius + 2 mm`` of the ground
(the contact threshold of :class:`gaitjax.robots.base.Robot`). The diagram shows the last
``cycles`` gait cycles of the rollout, one row per leg, stance in black, like Hildebrand's
gait diagrams, with each leg's duty factor and the phase of its touchdown relative to the first
leg.
"""

from __future__ import annotations

import math

import numpy as np

from gaitjax.errors import UserError
from gaitjax.viz.recording import CONTACT_MARGIN, Recording


def stance(feet: np.ndarray, foot_radius: float, ground_z: float = 0.0) -> np.ndarray:
    """(T, n_legs) bool: which feet touch the ground at each frame."""
    return feet[..., 2] - ground_z < foot_radius + CONTACT_MARGIN


def touchdowns(st: np.ndarray) -> list[np.ndarray]:
    """Frame indices where each leg goes from flight to stance."""
    return [np.flatnonzero(~st[:-1, j] & st[1:, j]) + 1 for j in range(st.shape[1])]


def footfall_summary(t: np.ndarray, st: np.ndarray, period: float) -> dict:
    """Duty factor of each leg and the mean phase (in cycles, in [0, 1)) of its touchdowns
    relative to the first leg's, over the frames given."""
    duty = st.mean(axis=0)
    td = touchdowns(st)
    ref = td[0]
    phase = np.full(st.shape[1], np.nan)
    if len(ref) and period > 0:
        for j, tj in enumerate(td):
            if len(tj):
                d = []
                for k in tj:  # offset of each touchdown behind the previous reference touchdown
                    prev = ref[ref <= k]
                    if len(prev):
                        d.append(((t[k] - t[prev[-1]]) / period) % 1.0)
                if d:  # circular mean
                    a = 2 * np.pi * np.asarray(d)
                    phase[j] = (math.atan2(np.sin(a).mean(), np.cos(a).mean()) / (2 * np.pi)) % 1.0
    return {"duty": duty, "phase": phase}


def gait_period(rec: Recording) -> float:
    for k in ("ellipse.period", "clock.period", "offsets.period"):
        if k in rec.params:
            return float(rec.params[k])
    for k in ("clock.omega",):
        if k in rec.params and rec.params[k] > 0:
            return 1.0 / float(rec.params[k])
    return 1.0


def diagram_figure(rec: Recording, cycles: float = 2.0, title: str | None = None):
    """The footfall diagram (a matplotlib Figure) of the last ``cycles`` cycles of ``rec``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if rec.feet is None:
        raise UserError(f"robot {rec.robot.name!r} declares no foot sites: no footfall diagram")
    period = gait_period(rec)
    span = min(cycles * period, rec.t[-1] - rec.t[0])
    sel = rec.t >= rec.t[-1] - span
    t = rec.t[sel]
    st = stance(rec.feet[sel], rec.robot.foot_radius)
    summ = footfall_summary(t, st, period)
    legs = list(rec.robot.legs)
    fig = Figure(figsize=(8, 0.5 + 0.45 * len(legs) + 0.9), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for j, leg in enumerate(legs):
        y = len(legs) - 1 - j
        on = st[:, j]
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            t1 = t[b - 1] + (t[1] - t[0] if len(t) > 1 else 0)
            ax.broken_barh([(t[a], t1 - t[a])], (y - 0.35, 0.7), facecolors="black")
        ph = summ["phase"][j]
        ax.text(1.005, (y + 0.5) / len(legs), f"duty {summ['duty'][j]:.2f}"
                + (f", phase {ph:.2f}" if np.isfinite(ph) else ""), transform=ax.transAxes,
                va="center", fontsize=8)
    for k in range(int(math.ceil(span / period)) + 1):  # cycle boundaries
        x = t[-1] - k * period
        if x >= t[0]:
            ax.axvline(x, color="#bbbbbb", lw=0.8, zorder=0)
    ax.set_yticks(range(len(legs)), legs[::-1])
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(-0.6, len(legs) - 0.4)
    ax.set_xlabel("time [s]  (grey lines: one gait period apart)")
    m = rec.metrics
    ax.set_title(title or (f"footfalls, last {cycles:g} cycles of {period:.3g} s: "
                           f"speed {float(m.get('speed', np.nan)):.2f} m/s, CoT "
                           f"{float(m.get('cot', np.nan)):.3g}"
                           + (", FELL" if int(m.get('fell', 0)) else "")), fontsize=10)
    return fig


# ---------------------------------------------------------------------------------------------
# phase portraits on the torus (clock gaits)
