"""Videos are rendered by MuJoCo's offscreen renderer from the recorded joint positions, with a
camera that tracks the robot's base. It needs an OpenGL context without a display: EGL (a GPU
driver, or Debian's ``libegl1`` + ``libegl-mesa0`` on a CPU) or OSMesa (``libosmesa6``),
chosen by ``MUJOCO_GL`` (``import gaitjax`` picks EGL, else OSMesa, where none is set). GIFs
are written with Pillow; MP4 needs the ``video`` extra (imageio and imageio-ffmpeg).
"""

from __future__ import annotations

import os
import sys

import numpy as np

from gaitjax.errors import UserError
from gaitjax.viz.recording import Recording


def render_frames(rec: Recording, fps: float = 30.0, width: int = 640, height: int = 480,
                  distance: float = 1.4, azimuth: float = 135.0, elevation: float = -20.0,
                  progress: bool = False):
    """RGB frames (N, height, width, 3) uint8 of ``rec``, every 1 / fps s, tracking camera
    (``progress``: a progress bar over the frames on stderr)."""
    import mujoco

    m = rec.robot.mj_model
    d = mujoco.MjData(m)
    try:
        r = mujoco.Renderer(m, height, width)
    except Exception as e:  # noqa: BLE001 - no OpenGL context: say which backend failed
        raise UserError(f"cannot open an offscreen OpenGL context with MUJOCO_GL="
                        f"{os.environ.get('MUJOCO_GL')} ({' '.join(str(e).split())[:120]}); "
                        "install EGL (libegl1, libegl-mesa0) or OSMesa (libosmesa6)") from None
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, rec.robot.base_body)
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    every = max(1, int(round(1.0 / (fps * rec.dt))))
    frames = []
    from tqdm import tqdm

    ticks = range(0, len(rec.qpos), every)
    try:
        for k in tqdm(ticks, desc="gaitjax: rendering", unit="frame", file=sys.stderr,
                      disable=not progress, leave=False):
            d.qpos[:] = rec.qpos[k]
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam)
            frames.append(r.render().copy())
    finally:
        r.close()
    return np.stack(frames), 1.0 / (every * rec.dt)


def write_video(frames: np.ndarray, fps: float, out: str) -> str:
    """Write frames as a GIF (Pillow) or MP4 (imageio-ffmpeg), by the file's suffix."""
    ext = os.path.splitext(out)[1].lower()
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise UserError(f"{out}: directory {parent} does not exist")
    if ext == ".gif":
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames]
        try:
            imgs[0].save(out, save_all=True, append_images=imgs[1:], loop=0,
                         duration=int(round(1000 / fps)))
        except OSError as e:
            raise UserError(f"{out}: cannot write ({e.strerror or e})") from None
        return out
    if ext in (".mp4", ".mov", ".mkv", ".webm"):
        try:
            import imageio.v2 as imageio
        except ImportError:
            raise UserError(f"{out}: writing {ext} needs imageio and imageio-ffmpeg "
                            "(pip install 'gaitjax[video]'); or write a .gif") from None
        try:
            imageio.mimwrite(out, list(frames), fps=fps, macro_block_size=8)
        except Exception as e:  # noqa: BLE001 - ffmpeg missing or failing
            raise UserError(f"{out}: cannot write video ({' '.join(str(e).split())[:160]})") from None
        return out
    raise UserError(f"{out}: unknown video format {ext or '(none)'} (use .mp4 or .gif)")
