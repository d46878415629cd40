"""Exact rolling-shutter simulator.

Row r of frame i is read at ``t = t_i + r * tau`` (``t_i = i / F`` for a
constant frame rate); at time t the content is displaced by ``p(t)`` from
where it is at t = 0.  Output pixel (x, r) of the frame therefore shows the
source at ``(x + ox - p_x(t), r + oy - p_y(t))``, where (ox, oy) places the
output window in the source (centred by default).  Sampling is sub-pixel
(cubic by default).  ``tau = 0`` gives a global-shutter frame.

A :class:`MotionPath` gives ``p(t)``, piecewise linear: constant velocity, a
velocity per frame interval, or any knots (positions stay continuous).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image.sampling import remap_image
from ..timing import SensorTiming

__all__ = ["MotionPath", "render_frame", "simulate_rolling_shutter", "render_global_shutter", "render_clip",
           "exact_correction"]


@dataclass(frozen=True)
class MotionPath:
    """Content displacement ``p(t)`` in pixels, piecewise linear in time (seconds).

    Parameters
    ----------
    times_s : ndarray of shape (K,)
        Increasing knot times.
    positions_px : ndarray of shape (K, 2)
        Displacement ``(px, py)`` at each knot.  Between knots ``p`` is linear
        (constant velocity); before the first and after the last knot it
        continues with the first and last segment's velocity.
    """

    times_s: np.ndarray
    positions_px: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=np.float64).ravel()
        p = np.asarray(self.positions_px, dtype=np.float64).reshape(-1, 2)
        if len(t) < 2 or len(t) != len(p) or np.any(np.diff(t) <= 0) or not np.isfinite(p).all():
            raise InputError("a motion path needs at least two knots with increasing times and finite positions")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "positions_px", p)

    @classmethod
    def constant(cls, velocity_px_s) -> "MotionPath":
        """``p(t) = v t``."""
        v = np.asarray(velocity_px_s, dtype=np.float64).reshape(2)
        return cls(np.array([0.0, 1.0]), np.vstack([np.zeros(2), v]))

    @classmethod
    def shake(cls, freqs_hz, amps_px, frames: int, fps: float, *, pan_px_s=(0.0, 0.0),
              seed: int = 0) -> "MotionPath":
        """A pan plus shake: a sine of each frequency and amplitude (px) on both axes, random phases.

        Sampled at ``40 frames`` instants from 0.2 s before frame 0 to 0.3 s after frame ``frames`` (about
        1 / (40 fps) apart for long clips, coarser for a few frames; the renderer and the truth share the samples)
        and linear between them: hand-held shake is a few tones of 1-6 Hz, vibration one of 5-15 Hz (jello).
        """
        rng = np.random.default_rng(seed)
        t = np.linspace(-0.2, frames / fps + 0.3, 40 * frames)
        pos = np.outer(t, np.asarray(pan_px_s, np.float64))
        for f, a in zip(freqs_hz, amps_px):
            pos += a * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 2 * np.pi, 2))
        return cls(t, pos)

    @classmethod
    def per_frame(cls, velocities_px_s, fps: float) -> "MotionPath":
        """Velocity ``velocities_px_s[k]`` during ``[k / fps, (k + 1) / fps)``, ``p(0) = 0``."""
        v = np.asarray(velocities_px_s, dtype=np.float64).reshape(-1, 2)
        t = np.arange(len(v) + 1) / float(fps)
        return cls(t, np.vstack([np.zeros((1, 2)), np.cumsum(v / float(fps), axis=0)]))

    def position(self, t_s) -> np.ndarray:
        """``p(t)`` for an array of times: shape ``t.shape + (2,)``."""
        t = np.asarray(t_s, dtype=np.float64)
        k = np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, len(self.times_s) - 2)
        t0, t1 = self.times_s[k], self.times_s[k + 1]
        w = ((t - t0) / (t1 - t0))[..., None]
        return self.positions_px[k] * (1 - w) + self.positions_px[k + 1] * w

    def source_maps(self, t_rows: np.ndarray, width: int, offset: tuple[float, float]):
        """Where output pixel (x, r) samples the source, row r seen at ``t_rows[r]``: ``(map_x, map_y)``."""
        p = self.position(t_rows)  # (h, 2)
        xs = np.arange(width, dtype=np.float64)
        map_x = (xs[None, :] + offset[0] - p[:, 0:1]).astype(np.float32)
        map_y = np.broadcast_to((np.arange(len(t_rows)) + offset[1] - p[:, 1])[:, None],
                                (len(t_rows), width)).astype(np.float32)
        return map_x, map_y

    def correction_maps(self, frame_time_s: float, timing: SensorTiming, anchor_row: float):
        """The exact correction's source map of a frame starting at ``frame_time_s`` (:func:`exact_correction`)."""
        from ..rs.model import row_source_map

        pa = self.position(np.array([frame_time_s + anchor_row * timing.row_time_s]))[0]

        def moved(y):
            q = self.position(frame_time_s + np.asarray(y) * timing.row_time_s)
            return q[:, 0] - pa[0], q[:, 1] - pa[1]

        return row_source_map(moved, timing.rows, timing.cols)

    def velocity(self, t_s) -> np.ndarray:
        """``dp/dt`` (px/s) at times ``t_s`` (the segment's velocity)."""
        t = np.asarray(t_s, dtype=np.float64)
        k = np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, len(self.times_s) - 2)
        return (self.positions_px[k + 1] - self.positions_px[k]) / (self.times_s[k + 1] - self.times_s[k])[..., None]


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
    path : MotionPath or RotatingCamera
        The content's motion, or the camera's rotation (:class:`rsfix.sim.rotating.RotatingCamera`).
    frame_time_s, row_time_s : float
        Start of the frame and tau (0 for a global-shutter frame).
    size : (width, height), optional
        Output size (default: the source's).
    offset : (ox, oy), optional
        Position of the output window in the source at p = 0 (default: centred).
    interp, border : str
        Sampling, as in :func:`rsfix.image.sampling.warp_affine` (plus border
        "reflect" default, so content entering the frame is defined).
    """
    source = np.asarray(source)
    if source.ndim not in (2, 3):
        raise InputError(f"source of shape {source.shape} is not an image")
    size = (source.shape[1], source.shape[0]) if size is None else (int(size[0]), int(size[1]))
    w, h = size
    ox, oy = _offset(source.shape, size, offset)
    t_rows = frame_time_s + np.arange(h) * row_time_s
    map_x, map_y = path.source_maps(t_rows, w, (ox, oy))
    return remap_image(source, map_x, map_y, interp=interp, border=border)


def simulate_rolling_shutter(source: np.ndarray, velocity_px_s, timing: SensorTiming, *, frames: int = 2,
                             offset: tuple[float, float] | None = None, interp: str = "cubic") -> list[np.ndarray]:
    """Rolling-shutter frames 0..frames-1 of ``source`` moving at a constant velocity.

    The output size is ``timing.cols x timing.rows``; frame i starts at
    ``i / timing.fps``.
    """
    if timing.fps is None:
        raise InputError("the simulator needs the frame rate: give {fps} in the timing", param="fps")
    path = MotionPath.constant(velocity_px_s)
    return [render_frame(source, path, frame_time_s=i / timing.fps, row_time_s=timing.row_time_s,
                         size=(timing.cols, timing.rows), offset=offset, interp=interp)
            for i in range(frames)]


def render_global_shutter(source: np.ndarray, velocity_px_s, t_s: float, size: tuple[int, int], *,
                          offset: tuple[float, float] | None = None, interp: str = "cubic") -> np.ndarray:
    """The global-shutter image at time ``t_s`` (ground truth for a correction)."""
    return render_frame(source, MotionPath.constant(velocity_px_s), frame_time_s=t_s, row_time_s=0.0,
                        size=size, offset=offset, interp=interp)


def exact_correction(frame: np.ndarray, path: MotionPath, frame_time_s: float, timing: SensorTiming, *,
                     anchor_row: float | None = None) -> np.ndarray:
    """``frame`` corrected with the true ``path``: every row moved by the path between its read instant and
    the anchor's (the best any correction can do; benchmarks compare against it)."""
    a = (timing.rows - 1) / 2.0 if anchor_row is None else float(anchor_row)
    return remap_image(frame, *path.correction_maps(frame_time_s, timing, a))


def render_clip(source: np.ndarray, path: MotionPath, timing: SensorTiming, frames: int, *,
                anchor_row: float | None = None, offset: tuple[float, float] | None = None, interp: str = "cubic"):
    """Yield ``(rolling_shutter, global_shutter)`` for frames 0..frames-1.

    Frame i starts at ``i / timing.fps``; its global-shutter truth shows the
    scene at the instant row ``anchor_row`` (default: the middle row) is read.
    """
    if timing.fps is None:
        raise InputError("the simulator needs the frame rate: give {fps} in the timing", param="fps")
    a = (timing.rows - 1) / 2.0 if anchor_row is None else float(anchor_row)
    size = (timing.cols, timing.rows)
    for i in range(frames):
        t0 = i / timing.fps
        rs = render_frame(source, path, frame_time_s=t0, row_time_s=timing.row_time_s, size=size, offset=offset,
                          interp=interp)
        gs = render_frame(source, path, frame_time_s=t0 + a * timing.row_time_s, row_time_s=0.0, size=size,
                          offset=offset, interp=interp)
        yield rs, gs
