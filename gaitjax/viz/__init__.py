"""Looking at one gait: a recorded rollout, its footfall diagram, its phase portrait on the
torus (clock gaits) and a rendered video.

    gaitjax diagram SPEC --at period=0.33,lag=0.9pi -o footfalls.png
    gaitjax diagram SPEC --at k_ff=2,k_cd=0.5 --torus -o portrait.png   # clock gaits
    gaitjax render SPEC --at period=0.33,lag=0.9pi -o gait.mp4     # or gait.gif

One module an idea: :mod:`~gaitjax.viz.recording` (the point named by ``--at`` and its recorded
rollout), :mod:`~gaitjax.viz.diagram` (footfall diagrams), :mod:`~gaitjax.viz.torus` (phase
portraits of clock gaits on the torus), :mod:`~gaitjax.viz.video` (offscreen rendering).
"""

from gaitjax.viz.diagram import diagram_figure, footfall_summary, gait_period, stance, touchdowns
from gaitjax.viz.recording import (CONTACT_MARGIN, SAME_GAIT_NOTE, Recording, grid_cell, parse_at,
                                   point_params, record)
from gaitjax.viz.torus import (CLOCK_GAITS, TWO_PI, ClockTrace, circular_mean, clock_trace, last_cycles,
                               phase_differences, require_clock_gait, split_at_wraps, torus_figure,
                               torus_window, unwrap)
from gaitjax.viz.video import render_frames, write_video

__all__ = ["CLOCK_GAITS", "CONTACT_MARGIN", "SAME_GAIT_NOTE", "TWO_PI", "grid_cell", "ClockTrace", "Recording", "circular_mean", "clock_trace",
           "diagram_figure", "footfall_summary", "gait_period", "last_cycles", "parse_at", "phase_differences",
           "point_params", "record", "render_frames", "require_clock_gait", "split_at_wraps", "stance",
           "torus_figure", "torus_window", "touchdowns", "unwrap", "write_video"]
