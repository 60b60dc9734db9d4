"""Offscreen rendering of the MuJoCo plant: top-down frames and MP4/GIF video files.

``MujocoPlant(robot, obj, Ts, render=True)`` records a frame per control step (or at ``fps``)
into ``plant.frames`` through :class:`Recorder`; :func:`write_video` writes them::

    with MujocoPlant(robot, obj, Ts, render=True) as plant:
        meas = plant.reset()
        for _ in range(n):
            meas = plant.step(policy.step(meas).command)
        write_video(plant.frames, "push.mp4", fps=1 / Ts)

Headless machines render through EGL (``MUJOCO_GL=egl``, Mesa's software llvmpipe when there is no
GPU: nothing to install); this module sets ``MUJOCO_GL=egl`` when it is unset, before MuJoCo is
imported. Shadows, reflections, skybox and haze are switched off: 640×480 frames then take about
12–14 ms instead of 60–80 ms (DESIGN.md §3).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["Recorder", "write_video"]


class Recorder:
    """Renders top-down frames ``(H, W, 3)`` uint8 of a model.

    Parameters
    ----------
    model:
        The compiled model (the renderer is bound to it).
    width, height:
        Frame size [pixels]; at most the model's offscreen buffer (scene.xml: 1920×1080).
    camera:
        ``"track"``: a top-down free camera centred on the midpoint of the ``track`` bodies, its
        zoom fixed at the first frame so that their spread plus ``margin`` fits the view (and at
        least ``min_span`` metres). Any other value names a camera of the model, e.g.
        ``"overview"`` (fixed, top-down, wide).
    track:
        Bodies whose midpoint the ``"track"`` camera follows.
    """

    def __init__(self, model: mujoco.MjModel, *, width: int = 640, height: int = 480,
                 camera: str = "track", track: Sequence[str] = ("base", "package"),
                 margin: float = 1.2, min_span: float = 2.0) -> None:
        self._model = model
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        self._closed = False
        flags = self._renderer.scene.flags
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_HAZE):
            flags[flag] = 0
        self._option = mujoco.MjvOption()
        self._camera: mujoco.MjvCamera | str
        if camera == "track":
            self._bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in track]
            if min(self._bodies) < 0:
                raise ValueError(f"unknown body in track={tuple(track)!r}")
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.elevation = -90.0
            cam.azimuth = 90.0  # image up = world +y, image right = world +x
            self._camera = cam
        else:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
                raise ValueError(f"the model has no camera named {camera!r}")
            self._bodies = []
            self._camera = camera
        self._margin, self._min_span = margin, min_span
        self._distance: float | None = None
        self._aspect = width / height

    def reset_view(self) -> None:
        """Let the next frame choose the tracking camera's zoom afresh (new episode)."""
        self._distance = None

    @property
    def renderer(self) -> mujoco.Renderer:
        """The underlying :class:`mujoco.Renderer`."""
        return self._renderer

    def capture(self, data: mujoco.MjData) -> NDArray[np.uint8]:
        """Render the current state; returns a new ``(H, W, 3)`` uint8 array."""
        cam = self._camera
        if isinstance(cam, mujoco.MjvCamera):
            pts = data.xpos[self._bodies]
            cam.lookat[:] = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
            cam.lookat[2] = 0.0
            if self._distance is None:
                spread = pts[:, :2].max(axis=0) - pts[:, :2].min(axis=0)
                # The visible height at distance d is 2 d tan(fovy/2); the width is aspect times it.
                need = max(self._min_span, spread[1] + self._margin,
                           (spread[0] + self._margin) / self._aspect)
                fovy = np.radians(self._model.vis.global_.fovy)
                self._distance = need / (2.0 * np.tan(fovy / 2.0))
            cam.distance = self._distance
        self._renderer.update_scene(data, camera=cam, scene_option=self._option)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the GL context (safe to call twice)."""
        if not self._closed:
            self._renderer.close()
            self._closed = True


def write_video(frames: Sequence[NDArray[np.uint8]], path: str | Path, fps: float) -> Path:
    """Write ``frames`` as an H.264 MP4 at ``fps`` (imageio-ffmpeg's bundled ffmpeg).

    Falls back to an animated GIF beside ``path`` (suffix ``.gif``) when no MP4 encoder works.
    Returns the path actually written.
    """
    import imageio.v2 as iio

    if not frames:
        raise ValueError("no frames to write")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() != ".gif":
        try:
            with iio.get_writer(out, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=2) as writer:
                for frame in frames:
                    writer.append_data(np.asarray(frame, dtype=np.uint8))  # type: ignore[attr-defined]
            return out
        except Exception:  # no ffmpeg binary or encoder: fall back to GIF
            out.unlink(missing_ok=True)
            out = out.with_suffix(".gif")
    import imageio.v3 as iio3

    # Pillow's GIF writer takes the frame duration in milliseconds.
    iio3.imwrite(out, np.stack([np.asarray(f, dtype=np.uint8) for f in frames]),
                 extension=".gif", duration=1000.0 / fps, loop=0)
    return out
