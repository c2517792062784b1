"""What every command checks before it computes anything: inputs, outputs, formats, extras,
metric names and the size of the work.

A command spends minutes compiling and hours (on a GPU study) evaluating; a mistake found after
that wastes all of it. So each command of :mod:`gaitjax.cli` validates every option, output
path and input file first, through these functions, and only then compiles. Each raises a
:class:`~gaitjax.errors.UserError` (one line, exit status 2).

Outputs (:func:`output_file`): never a spec (a path ending in ``.toml``, or the spec file itself
under another name: the same file by inode), never one of the command's input files, not a
directory, in a directory that exists and is writable, and of the format the command writes
(``.png`` for plots, ``.gif`` or ``.mp4`` for videos, the latter with the ``video`` extra).

Size (:func:`sweep_size`, :func:`optimize_size`): the rollouts to compute, the file to create
and an estimated time from a measured rollout rate (:mod:`gaitjax.rates`). Above
:data:`MAX_ROLLOUTS` rollouts or a file of :data:`MAX_FILE_BYTES`, a sweep or optimisation
runs only with ``--yes`` (:meth:`Size.require_yes`), and ``gaitjax check`` warns.
"""

from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass, field

from gaitjax.errors import UserError

#: a sweep or optimisation computing more rollouts than this needs ``--yes``: 10^7 rollouts is
#: hours on one H100 (about 1200 rollouts/s of 5 s for the Minitaur) and days on a CPU
MAX_ROLLOUTS = 10 ** 7
#: ... and so does one whose results file would be larger than this (2 GiB)
MAX_FILE_BYTES = 2 * 1024 ** 3

#: plot formats: what the heat maps, diagrams and comparisons are written as
PLOT_SUFFIXES = (".png",)
#: video formats of ``gaitjax render`` (:func:`gaitjax.viz.video.write_video`)
VIDEO_SUFFIXES = (".gif", ".mp4", ".mov", ".mkv", ".webm")
#: results files (HDF5 / netCDF-4)
RESULTS_SUFFIXES = (".h5", ".hdf5", ".nc")


# ----------------------------------------------------------------------------------------------
# Files


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def input_file(path, what: str = "file") -> str:
    """An existing, non-empty regular file (not a directory)."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise UserError(f"{path}: is a directory, not a {what}")
    if not os.path.exists(path):
        raise UserError(f"{path}: no such file")
    if not os.path.isfile(path):
        raise UserError(f"{path}: not a regular file")
    try:
        empty = os.path.getsize(path) == 0
    except OSError as e:
        raise UserError(f"{path}: cannot read ({e.strerror or e})") from None
    if empty:
        raise UserError(f"{path}: is empty, not a {what}")
    if not os.access(path, os.R_OK):
        raise UserError(f"{path}: not readable")
    return path


#: what a results file is never called: the formats of pictures, videos and text
NOT_RESULTS_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".gif", ".mp4", ".txt",
                        ".csv", ".json", ".py", ".ipynb")


def output_file(path, what: str, *, suffixes: tuple[str, ...] | None = None,
                inputs=(), spec=None, option: str = "-o", others=(),
                forbid: tuple[str, ...] = ()) -> str:
    """``path`` as an output the command may write (see module doc): the same string back.

    Args:
      path: the output.
      what: what is written there ("heat map", "results file", ...), for messages.
      suffixes: the accepted endings (lower case), None for any but ``.toml``.
      inputs: the command's input files: none may be the output.
      spec: the command's spec, or its file's path (an input too).
      option: the option that named it, for messages.
      others: the command's other outputs (``(option, path)`` pairs): none may be this one.
      forbid: endings refused (a results file named ``.png``).
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    spec_path = spec if isinstance(spec, (str, os.PathLike)) else getattr(spec, "path", None)
    spec_path = os.fspath(spec_path) if spec_path is not None else None
    for inp in [spec_path, *inputs]:
        if inp and os.path.exists(path) and _same_file(path, inp):
            if spec_path and inp == spec_path:
                raise UserError(f"{path}: {option} names the spec file itself; a spec is never "
                                f"overwritten: choose another {what}")
            raise UserError(f"{path}: {option} names the input file {inp}; choose another {what}")
    for other_option, other in others:
        if other and (os.path.abspath(other) == os.path.abspath(path)
                      or (os.path.exists(other) and os.path.exists(path)
                          and _same_file(other, path))):
            raise UserError(f"{path}: {option} and {other_option} name the same file; give "
                            f"each its own")
    if ext == ".toml":
        raise UserError(f"{path}: {option} ends in .toml: a spec is never overwritten; choose "
                        f"another {what}" + (f" (ending in {suffixes[0]})" if suffixes else ""))
    if suffixes is not None and ext not in suffixes:
        raise UserError(f"{path}: {option}: a {what} is written as {' or '.join(suffixes)}, "
                        f"not {ext or 'a file without a suffix'}")
    if ext in forbid:
        raise UserError(f"{path}: {option}: a {what} is an HDF5 file (.h5), not {ext}")
    if os.path.isdir(path):
        raise UserError(f"{path}: {option} names a directory; give a file name")
    if os.path.lexists(path) and not os.path.isfile(path):
        raise UserError(f"{path}: {option} names something that is not a regular file")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what_dir = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise UserError(f"{path}: directory {parent} {what_dir}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"{path}: directory {parent} is not writable")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise UserError(f"{path}: exists and is not writable")
    return path


def results_output(path, **kw) -> str:
    """An output results file (HDF5): not a picture, video or text name, nor a spec."""
    return output_file(path, "results file", forbid=NOT_RESULTS_SUFFIXES, **kw)


def plot_file(path, what: str = "plot", **kw) -> str:
    """An output PNG (:func:`output_file` with :data:`PLOT_SUFFIXES`)."""
    return output_file(path, what, suffixes=PLOT_SUFFIXES, **kw)


def video_file(path, **kw) -> str:
    """An output video: ``.gif`` (Pillow), or ``.mp4`` and the other ffmpeg containers with the
    ``video`` extra (imageio and imageio-ffmpeg) installed."""
    path = output_file(path, "video", suffixes=VIDEO_SUFFIXES, **kw)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".gif":
        if importlib.util.find_spec("PIL") is None:
            raise UserError(f"{path}: writing .gif needs Pillow (pip install pillow)")
        return path
    missing = []
    for mod in ("imageio", "imageio_ffmpeg"):
        try:
            __import__(mod)
        except Exception:  # noqa: BLE001 - missing or broken: either way no video
            missing.append(mod.replace("_", "-"))
    if missing:
        raise UserError(f"{path}: writing {ext} needs {' and '.join(missing)} (pip install "
                        "'gaitjax[video]'); or write a .gif")
    return path


def offscreen_gl() -> None:
    """Open (and close) an offscreen OpenGL context, as ``gaitjax render`` will after its
    rollout: a machine without EGL or OSMesa is told before the compile."""
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_string("<mujoco/>")
        r = mujoco.Renderer(m, 16, 16)
    except Exception as e:  # noqa: BLE001 - no OpenGL context: say which backend failed
        raise UserError(f"cannot open an offscreen OpenGL context with MUJOCO_GL="
                        f"{os.environ.get('MUJOCO_GL')} ({' '.join(str(e).split())[:120]}); "
                        "install EGL (libegl1, libegl-mesa0) or OSMesa (libosmesa6)") from None
    r.close()


# ----------------------------------------------------------------------------------------------
# Results files given to a command

#: what to run instead, per command, when it is given an optimisation file
_OPT_ADVICE = {
    "regions": "regions reads a sweep's grid; for an optimisation 'gaitjax info OPT.h5' lists "
               "each point's best and 'gaitjax plot OPT.h5 [--heatmap GRID.h5]' draws its samples",
    "compare": "compare reads two replicated sweep files; 'gaitjax info OPT.h5' lists an "
               "optimisation's bests (with their re-evaluated intervals)",
    "--heatmap": "--heatmap takes a sweep over the free parameters (gaitjax sweep)",
}


def results_kind(path) -> str | None:
    """``"sweep"``, ``"optimize"``, ``"refine"``, ``"study"`` (any other HDF5 file), or None
    for a file that is not readable HDF5 (:func:`gaitjax.store.kind_of`)."""
    from gaitjax.store import kind_of

    return kind_of(os.fspath(path))


def sweep_file(path, command: str, *, metric: str | None = None, replicated: bool = False,
               min_axes: int = 0, stat: str | None = None, axes: bool = False):
    """A sweep's results file for ``command``: readable, a sweep file (an optimisation file is
    named as one, with what to run instead), holding ``metric``, with replicates if
    ``replicated``, with at least ``min_axes`` numeric axes (``axes``: at least one axis, of
    any kind). Returns its header."""
    from gaitjax.store.sweep_read import header, open_read

    path = input_file(path, "results file")
    kind = results_kind(path)
    if kind == "optimize" and command in _OPT_ADVICE:
        raise UserError(f"{path}: is an optimisation file (written by gaitjax optimize), not a "
                        f"sweep's grid: {_OPT_ADVICE[command]}")
    with open_read(path, snapshot=True) as f:
        head = header(f, path)
        numeric = [a for a in head.axis_names if not _is_choice(f[a])]
    if metric is not None and metric not in head.metric_names:
        raise UserError(f"{path}: unknown metric {metric!r} (valid: "
                        f"{', '.join(head.metric_names)})")
    if replicated and not head.replicates:
        raise UserError(f"{path}: holds one draw per cell; {command} needs replicates (add "
                        "[replicates] n = ... to the spec and sweep again)")
    if stat in ("std", "ci") and not head.replicates:
        raise UserError(f"{path}: --stat {stat} needs replicates; this file holds one draw per "
                        "cell (add [replicates] n = ... to the spec)")
    if (min_axes or axes) and not head.axis_names:
        raise UserError(f"{path}: the sweep has no axes, so {command} has no grid to read "
                        f"('gaitjax info {path}' shows its one cell)")
    if len(numeric) < min_axes:
        have = {0: "none", 1: f"one ({numeric[0]})"}.get(len(numeric), str(len(numeric)))
        raise UserError(f"{path}: {command} needs {min_axes} numeric axes and the sweep has "
                        f"{have}; draw it with 'gaitjax plot {path}'")
    return head


def _is_choice(d) -> bool:
    import h5py

    return h5py.check_string_dtype(d.dtype) is not None


def optimization_file(path, what: str = "optimisation file") -> str:
    """A readable optimisation results file (``gaitjax optimize``)."""
    path = input_file(path, what)
    kind = results_kind(path)
    if kind is None:
        from gaitjax.store.sweep_read import open_read

        open_read(path, snapshot=True).close()  # says why it cannot be read
        raise UserError(f"{path}: not a readable HDF5 file")
    if kind != "optimize":
        what_is = {"sweep": "a sweep's results file (gaitjax sweep)",
                   "refine": "a refinement file (gaitjax refine)"}.get(kind, "not a gaitjax file")
        raise UserError(f"{path}: is {what_is}, not an {what} (written by gaitjax optimize)")
    return path


def heatmap_file(path, *, metric: str, free: tuple[str, ...] | list[str]) -> None:
    """``--heatmap GRID.h5``: a sweep file holding ``metric`` whose axes include the free
    parameters the samples are drawn over (the first two)."""
    head = sweep_file(path, "--heatmap", metric=metric)
    want = list(free)[:2]
    missing = [n for n in want if n not in head.axis_names]
    if missing:
        raise UserError(f"{path}: --heatmap: its axes ({', '.join(head.axis_names) or 'none'}) "
                        f"do not include the free parameter(s) {', '.join(missing)}")


def metric_name(metric: str, robot: str, option: str = "--metric") -> str:
    """A metric the robot's rollout produces (:func:`gaitjax.registry.metrics_for`)."""
    from gaitjax.registry import metrics_for

    names = [m.name for m in metrics_for(robot)]
    if metric not in names:
        raise UserError(f"{option}: unknown metric {metric!r} for robot {robot} (valid: "
                        f"{', '.join(names)})")
    return metric


# ----------------------------------------------------------------------------------------------
# Size of the work


@dataclass
class Size:
    """The work a sweep or optimisation would do.

    Attributes:
      rollouts: rollouts in all (cells x replicates; evaluations of an optimisation).
      left: rollouts still to compute (fewer when a file is resumed).
      file_bytes: the results file's size.
      new_file: whether the file is created by this run (a resume writes into its own).
      describe: the size in words (``grid 8 x 8 = 64 rollouts``).
      duration: s per rollout.
      rates: measured rates to estimate the time with (:mod:`gaitjax.rates`).
      devices: the devices of this run, when known (None: the estimate of every stored one).
    """

    rollouts: int
    left: int
    file_bytes: int
    new_file: bool
    describe: str
    duration: float
    robot: str
    rates: list = field(default_factory=list)
    devices: str | None = None
    upper_bound: bool = False  #: an optimisation's count is its budget: at most

    def over_limit(self) -> list[str]:
        """Why the work needs ``--yes`` (empty when it does not)."""
        from gaitjax.sweep.memory import fmt_bytes

        why = []
        if self.new_file and self.rollouts > MAX_ROLLOUTS:
            why.append(f"more than {MAX_ROLLOUTS:,} rollouts")
        if self.new_file and self.file_bytes > MAX_FILE_BYTES:
            why.append(f"a results file above {fmt_bytes(MAX_FILE_BYTES)}")
        return why

    def time_text(self) -> str:
        """The estimated time in words, or why it is unknown."""
        from gaitjax.rates import fmt_duration

        at = "at most " if self.upper_bound else ""
        if not self.rates:
            where = f" on {self.devices}" if self.devices else ""
            return (f"unknown (no rollout rate measured yet for {self.robot}{where}; each sweep "
                    "stores its rate)")
        parts = []
        for r in self.rates:
            parts.append(f"{at}{fmt_duration(r.seconds(self.left, self.duration))} on "
                         f"{r.devices} (at {r.rollouts_per_s * r.duration / self.duration:.3g} "
                         f"rollouts/s, measured {r.measured[:10]} in chunks of {r.chunk}) plus "
                         f"the compile (last {fmt_duration(r.compile_s)})")
        return "; ".join(parts)

    def lines(self) -> list[str]:
        """``size: ...``, ``file: ...``, ``estimated time: ...`` (no prefix)."""
        from gaitjax.sweep.memory import fmt_bytes

        left = f", {self.left} left to compute" if self.left != self.rollouts else ""
        file = (f"about {fmt_bytes(self.file_bytes)}" if self.new_file
                else "exists (resumed in place)")
        return [f"size: {self.describe} of {self.duration:g} s{left}",
                f"file: {file}",
                f"estimated time: {self.time_text()}"]

    def require_yes(self, spec_name: str, yes: bool) -> None:
        """Refuse (one line) work above the limits unless ``--yes``."""
        from gaitjax.sweep.memory import fmt_bytes

        why = self.over_limit()
        if why and not yes:
            raise UserError(f"{spec_name}: {self.describe} and a results file of about "
                            f"{fmt_bytes(self.file_bytes)}: {' or '.join(why)} run only with "
                            "--yes; nothing was created (check the spec with 'gaitjax check "
                            "SPEC', or pass --yes to run it)")

    def warning(self) -> str | None:
        why = self.over_limit()
        return (f"warning: {' and '.join(why)}: gaitjax sweep and optimize run this only with "
                "--yes") if why else None


def sweep_size(spec, out: str | None = None, *, devices: str | None = None,
               overwrite: bool = False) -> Size:
    """The :class:`Size` of sweeping ``spec`` into ``out`` (a file of the same spec there is
    resumed: only its missing rollouts count, and no file is created)."""
    from gaitjax import rates
    from gaitjax.registry import metrics_for
    from gaitjax.store.sweep import estimated_size, peek
    from gaitjax.sweep.spec import holds_results_of

    total = spec.n_runs
    left, new = total, True
    if out is not None and not overwrite:
        p = peek(out)
        if p is not None and holds_results_of(p["spec_hash"], p.get("content"), spec) and p["total"] == total:
            left, new = total - p["done"], False
    found = ([r for r in [rates.lookup(spec.robot, devices)] if r is not None] if devices
             else rates.for_robot(spec.robot)[:3])
    return Size(rollouts=total, left=left, file_bytes=estimated_size(spec, metrics_for(spec.robot)),
                new_file=new, describe=spec.describe_size(), duration=spec.duration,
                robot=spec.robot, rates=found, devices=devices)


def optimize_size(spec, n_points: int, cap: int, *, devices: str | None = None,
                  new_file: bool = True) -> Size:
    """The :class:`Size` of an optimisation: at most ``max_evals`` evaluations (each of
    ``n`` replicates) at each of ``n_points`` outer points, an archive of ``cap`` rows each."""
    from gaitjax import rates
    from gaitjax.store.optimization import estimated_size

    o = spec.optimize
    total = n_points * o.max_evals * spec.n_replicates
    reps = f" x {spec.n_replicates} replicates" if spec.replicated else ""
    describe = (f"{n_points} optimisation(s) x at most {o.max_evals} evaluations{reps} = "
                f"{total} rollouts")
    found = ([r for r in [rates.lookup(spec.robot, devices)] if r is not None] if devices
             else rates.for_robot(spec.robot)[:3])
    return Size(rollouts=total, left=total, file_bytes=estimated_size(spec, n_points, cap),
                new_file=new_file, describe=describe, duration=spec.duration, robot=spec.robot,
                rates=found, devices=devices, upper_bound=True)


__all__ = ["MAX_FILE_BYTES", "MAX_ROLLOUTS", "PLOT_SUFFIXES", "RESULTS_SUFFIXES", "Size",
           "VIDEO_SUFFIXES", "heatmap_file", "input_file", "metric_name", "offscreen_gl",
           "optimization_file", "optimize_size", "output_file", "plot_file", "results_output", "results_kind",
           "sweep_file", "sweep_size", "video_file"]
