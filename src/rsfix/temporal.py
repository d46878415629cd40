"""Motion over time: per-frame velocity from the frame's neighbours in a video.

Each pair of consecutive frames (k, k+1) gives one displacement (measured by
:func:`rsfix.motion.estimate_motion`), turned into a velocity by the exact
scaler with that pair's own frame interval (so variable frame rate is exact).
Frame i is between pairs i-1 and i (its previous and next neighbour):

* smoothed (default): the median of the valid velocities of the ``window``
  pairs nearest to frame i (pairs i-2 .. i+1 for window 4; the window shifts
  inwards at the first and last frames so it stays full).  A median of four
  with one bad value is the mean of the two middle good ones, so one bad
  estimate does not move the result;
* unsmoothed: the mean of the valid velocities of pairs i-1 and i.

A frame with no valid pair in its window gets zero velocity and
``valid=False`` (it is left uncorrected).  Convention: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .motion import estimate_motion

__all__ = ["FrameMotion", "MotionTracker"]


@dataclass(frozen=True)
class FrameMotion:
    """Motion assigned to one frame.

    Attributes
    ----------
    index : int
    time_s : float
    displacement_px : (dx, dy) or None
        Measured displacement from this frame to the next (None: unreliable or last frame).
    velocity_px_s : (vx, vy)
        Velocity used to correct the frame.
    valid : bool
    pairs_used : int
        Valid pair velocities that went into ``velocity_px_s``.
    """

    index: int
    time_s: float
    displacement_px: tuple[float, float] | None
    velocity_px_s: tuple[float, float]
    valid: bool
    pairs_used: int

    def to_json(self) -> dict:
        d = self.displacement_px
        return {"frame": self.index, "time_s": self.time_s, "dx_px": None if d is None else d[0],
                "dy_px": None if d is None else d[1], "vx_px_s": self.velocity_px_s[0],
                "vy_px_s": self.velocity_px_s[1], "valid": self.valid, "pairs_used": self.pairs_used}


class MotionTracker:
    """Feed frames in order; get each frame's :class:`FrameMotion` once its neighbours are known.

    Parameters
    ----------
    row_time_s : float
        tau of the (scan-oriented) frames.
    smooth : bool
        Median over ``window`` pairs (default) or the mean of the two adjacent pairs.
    window : int
    motion_options : dict
        Passed to :func:`rsfix.motion.estimate_motion`.
    """

    def __init__(self, row_time_s: float, *, smooth: bool = True, window: int = 4, motion_options: dict | None = None):
        self.tau = float(row_time_s)
        self.smooth = smooth
        self.window = max(1, int(window)) if smooth else 2
        self.motion_options = dict(motion_options or {})
        self.times: list[float] = []
        self.pair_v: list[np.ndarray] = []      # per pair: velocity or NaN
        self.pair_d: list[tuple | None] = []
        self._prev = None
        self._next_out = 0

    def _pair(self, a: np.ndarray, b: np.ndarray, dt: float) -> None:
        est = estimate_motion(a, b, **self.motion_options)
        if est.global_px is None or dt <= 0:
            self.pair_v.append(np.array([np.nan, np.nan]))
            self.pair_d.append(None)
            return
        dx, dy = (float(v) for v in est.global_px)
        denom = 1.0 + dy * self.tau / dt
        if denom <= 0:
            self.pair_v.append(np.array([np.nan, np.nan]))
        else:
            self.pair_v.append(np.array([dx, dy]) / dt / denom)
        self.pair_d.append((dx, dy))

    def push(self, time_s: float, luma: np.ndarray) -> list[FrameMotion]:
        """Add the next frame; return the frames whose motion became final."""
        if self._prev is not None:
            self._pair(self._prev, luma, time_s - self.times[-1])
        self.times.append(float(time_s))
        self._prev = luma
        return self._ready(final=False)

    def finish(self) -> list[FrameMotion]:
        """The remaining frames, at the end of the stream."""
        self._prev = None
        return self._ready(final=True)

    def _window(self, i: int, n_pairs: int) -> tuple[int, int]:
        if not self.smooth:
            return max(0, i - 1), min(n_pairs, i + 1)
        w = min(self.window, n_pairs)
        lo = i - self.window // 2
        lo = min(max(lo, 0), max(n_pairs - w, 0))
        return lo, lo + w

    def _ready(self, final: bool) -> list[FrameMotion]:
        out = []
        n_frames = len(self.times)
        n_pairs = len(self.pair_v)
        while self._next_out < n_frames:
            i = self._next_out
            if not final:
                # pairs this frame's window needs, assuming more frames will come
                lo = max(0, i - self.window // 2) if self.smooth else max(0, i - 1)
                hi = lo + self.window if self.smooth else i + 1
                if hi > n_pairs:
                    break
            else:
                lo, hi = self._window(i, n_pairs)
            vs = np.array(self.pair_v[lo:hi]).reshape(-1, 2)
            ok = np.isfinite(vs).all(axis=1) if len(vs) else np.zeros(0, bool)
            if ok.any():
                v = np.median(vs[ok], axis=0) if self.smooth else vs[ok].mean(axis=0)
                vel, valid = (float(v[0]), float(v[1])), True
            else:
                vel, valid = (0.0, 0.0), False
            d = self.pair_d[i] if i < n_pairs else None
            out.append(FrameMotion(i, self.times[i], d, vel, valid, int(ok.sum())))
            self._next_out += 1
        return out
