"""Exact rolling-shutter simulator.

Row r of frame i is read at ``t = t_i + r * tau`` (``t_i = i / F`` for a
constant frame rate); at time t the content is displaced by ``p(t)`` from
where it is at t = 0.  Output pixel (x, r) of the frame therefore shows the
source at ``(x + ox - p_x(t), r + oy - p_y(t))``, where (ox, oy) places the
output window in the source (centred by default).  Sampling is sub-pixel
(cubic by default).  ``tau = 0`` gives a global-shutter frame.

A :class:`MotionPath` gives ``p(t)``: constant velocity, or a velocity given
per frame interval (piecewise constant, so positions are continuous).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .errors import InputError
from .ptransform import BORDERS, INTERPOLATIONS
from .timing import SensorTiming

__all__ = ["MotionPath", "render_frame", "simulate_rolling_shutter", "render_global_shutter"]


@dataclass(frozen=True)
class MotionPath:
    """Content displacement ``p(t)`` in pixels as a function of time in seconds.

    Parameters
    ----------
    velocities_px_s : ndarray of shape (K, 2)
        Velocity during each frame interval ``[k / fps, (k + 1) / fps)``;
        the last one holds after the end (and the first before t = 0).
    fps : float
    """

    velocities_px_s: np.ndarray
    fps: float

    @classmethod
    def constant(cls, velocity_px_s, fps: float = 1.0) -> "MotionPath":
        return cls(np.asarray(velocity_px_s, dtype=np.float64).reshape(1, 2), float(fps))

    def position(self, t_s: np.ndarray) -> np.ndarray:
        """``p(t)`` for an array of times: shape ``t.shape + (2,)``."""
        t = np.asarray(t_s, dtype=np.float64)
        v = np.asarray(self.velocities_px_s, dtype=np.float64).reshape(-1, 2)
        dt = 1.0 / self.fps
        # positions at the interval starts 0, dt, 2 dt, ...
        starts = np.vstack([np.zeros((1, 2)), np.cumsum(v * dt, axis=0)])
        k = np.clip(np.floor(t / dt).astype(np.int64), 0, len(v) - 1)
        return starts[k] + v[k] * (t - k * dt)[..., None]


def _offset(source_shape, size, offset):
    hs, ws = source_shape[:2]
    w, h = size
    if offset is None:
        return ((ws - w) / 2.0, (hs - h) / 2.0)
    return (float(offset[0]), float(offset[1]))


def render_frame(source: np.ndarray, path: MotionPath, *, frame_time_s: float, row_time_s: float,
                 size: tuple[int, int] | None = None, offset: tuple[float, float] | None = None,
                 interp: str = "cubic", border: str = "reflect") -> np.ndarray:
    """Render one frame whose row r is read at ``frame_time_s + r * row_time_s``.

    Parameters
    ----------
    source : ndarray of shape (Hs, Ws) or (Hs, Ws, C)
        Still image of the scene.
    path : MotionPath
    frame_time_s, row_time_s : float
        Start of the frame and tau (0 for a global-shutter frame).
    size : (width, height), optional
        Output size (default: the source's).
    offset : (ox, oy), optional
        Position of the output window in the source at p = 0 (default: centred).
    interp, border : str
        Sampling, as in :func:`rsfix.ptransform.warp_affine` (plus border
        "reflect" default, so content entering the frame is defined).
    """
    source = np.asarray(source)
    if source.ndim not in (2, 3):
        raise InputError(f"source of shape {source.shape} is not an image")
    size = (source.shape[1], source.shape[0]) if size is None else (int(size[0]), int(size[1]))
    w, h = size
    ox, oy = _offset(source.shape, size, offset)
    t_rows = frame_time_s + np.arange(h) * row_time_s
    p = path.position(t_rows)  # (h, 2)
    xs = np.arange(w, dtype=np.float64)
    map_x = (xs[None, :] + ox - p[:, 0:1]).astype(np.float32)
    map_y = np.broadcast_to((np.arange(h) + oy - p[:, 1])[:, None], (h, w)).astype(np.float32)
    work = source if source.dtype in (np.uint8, np.uint16, np.float32) else source.astype(np.float32)
    out = cv2.remap(work, map_x, map_y, INTERPOLATIONS[interp], borderMode=BORDERS[border])
    return out.astype(source.dtype, copy=False)


def simulate_rolling_shutter(source: np.ndarray, velocity_px_s, timing: SensorTiming, *, frames: int = 2,
                             offset: tuple[float, float] | None = None, interp: str = "cubic") -> list[np.ndarray]:
    """Rolling-shutter frames 0..frames-1 of ``source`` moving at a constant velocity.

    The output size is ``timing.cols x timing.rows``; frame i starts at
    ``i / timing.fps``.
    """
    if timing.fps is None:
        raise InputError("the simulator needs the frame rate: give fps in the timing")
    path = MotionPath.constant(velocity_px_s, timing.fps)
    return [render_frame(source, path, frame_time_s=i / timing.fps, row_time_s=timing.row_time_s,
                         size=(timing.cols, timing.rows), offset=offset, interp=interp)
            for i in range(frames)]


def render_global_shutter(source: np.ndarray, velocity_px_s, t_s: float, size: tuple[int, int], *,
                          offset: tuple[float, float] | None = None, interp: str = "cubic") -> np.ndarray:
    """The global-shutter image at time ``t_s`` (ground truth for a correction)."""
    return render_frame(source, MotionPath.constant(velocity_px_s), frame_time_s=t_s, row_time_s=0.0,
                        size=size, offset=offset, interp=interp)
