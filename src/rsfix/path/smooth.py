"""Stabilisation: the camera's path per frame, smoothed, and the shift that moves each frame onto it.

The path is the content's position at each frame's anchor instant, ``P_k`` (px, ``docs/conventions.md``):
``P_0 = 0`` and ``P_{k+1} = P_k + d_k`` with ``d_k`` the measured displacement from frame k to k+1
(the velocity times the frame interval where a pair was not measured).  ``S`` is ``P`` smoothed by
a Gaussian of ``strength_s`` seconds (standard deviation) within each shot, with the ends extended
by point reflection through the line fitted to the first (last) ``2 strength_s`` seconds: a steady
pan stays steady up to the first and last frame instead of bending, and the shake is removed there
too (reflecting through the end point itself would keep the end frames' shake offsets and tilt the
pan between them).  A stabilised frame k shows the corrected image shifted by
``c_k = P_k - S_k``: output pixel x samples the corrected image at ``x + c_k``, so content at
``P_k`` lands at ``S_k``.  The roll is smoothed alike: the angle ``A_k`` integrated from the frames'
roll rates (:mod:`rsfix.rs.rotation`), smoothed to ``B_k``, and each frame turned about its centre by
``A_k - B_k`` (:func:`rsfix.rs.framing.turn_matrix`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


__all__ = ["StabilisedPath", "camera_positions", "smooth_positions", "stabilise", "MIN_ROLL_SHARE"]

#: The roll is stabilised when at least this share of the frames showed one.
MIN_ROLL_SHARE = 0.25


@dataclass(frozen=True)
class StabilisedPath:
    """Per frame: the measured path ``camera_px`` (K, 2), the smoothed one ``smoothed_px`` and the shift
    ``shift_px = camera_px - smoothed_px`` each frame is moved by (module docstring); where the frames'
    motions had a roll, the content's roll angle ``camera_rad`` (K,) integrated from their roll rates, its
    smoothed ``smoothed_rad`` and the turn ``turn_rad`` each frame is turned by (None without a roll)."""

    camera_px: np.ndarray
    smoothed_px: np.ndarray
    camera_rad: np.ndarray | None = None
    smoothed_rad: np.ndarray | None = None

    @property
    def shift_px(self) -> np.ndarray:
        return self.camera_px - self.smoothed_px

    @property
    def turn_rad(self) -> np.ndarray | None:
        return None if self.camera_rad is None else self.camera_rad - self.smoothed_rad


def camera_positions(displacements, velocities, times_s) -> np.ndarray:
    """``P_k`` (K, 2) from each frame's displacement to the next (None: ``velocity * interval``; a third element,
    the roll, is not used here)."""
    t = np.asarray(times_s, np.float64)
    p = np.zeros((len(t), 2))
    for k in range(len(t) - 1):
        d = displacements[k]
        step = np.asarray(d[:2], np.float64) if d is not None else \
            np.asarray(velocities[k], np.float64) * (t[k + 1] - t[k])
        p[k + 1] = p[k] + step
    return p


def _end_pad(p: np.ndarray, r: int, m: int) -> np.ndarray:
    """``r`` values before ``p[0]``: the points after it reflected through the line fitted to the first ``m``
    (beyond the data: the line itself), so a trend goes on and the shake at the end is not kept."""
    k = np.arange(min(m, len(p)))
    line = [np.polyfit(k, p[k, c], 1) if len(k) > 1 else np.array([0.0, p[0, c]]) for c in range(p.shape[1])]
    j = np.arange(1, r + 1)
    at = lambda x: np.stack([np.polyval(c, x) for c in line], axis=1)  # noqa: E731
    beyond = np.where((j < len(p))[:, None], p[np.minimum(j, len(p) - 1)], at(j))
    return (2 * at(np.zeros(1)) - beyond)[::-1]


def _gaussian(p: np.ndarray, sigma_frames: float) -> np.ndarray:
    if len(p) < 2 or sigma_frames <= 0:
        return p.copy()
    r = int(np.ceil(3 * sigma_frames))
    m = max(2, int(round(2 * sigma_frames)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    padded = np.vstack([_end_pad(p, r, m), p, _end_pad(p[::-1], r, m)[::-1]])
    return np.stack([np.convolve(padded[:, c], k, mode="valid") for c in range(p.shape[1])], axis=1)


def smooth_positions(positions_px: np.ndarray, fps: float, strength_s: float, shot_starts=()) -> np.ndarray:
    """``positions_px`` (K, 2) smoothed by a Gaussian of ``strength_s`` s within each shot (``shot_starts``:
    the frames that start a new one)."""
    p = np.asarray(positions_px, np.float64)
    cuts = sorted({0, len(p), *[int(i) for i in shot_starts if 0 < int(i) < len(p)]})
    return np.vstack([_gaussian(p[a:b], strength_s * fps) for a, b in zip(cuts, cuts[1:])] or [p])


def stabilise(motions, fps: float, strength_s: float, steps=None) -> StabilisedPath:
    """The measured and smoothed path of frames with :class:`~rsfix.video.temporal.FrameMotion` s ``motions``;
    ``steps``: each frame's displacement to the next at the anchor instants, if known better than the
    motions' own, with the roll angle between them (:func:`rsfix.video.jello.measure_path`)."""
    steps = [m.displacement_px for m in motions] if steps is None else steps
    t = [m.time_s for m in motions]
    p = camera_positions(steps, [m.velocity_px_s for m in motions], t)
    cuts = [m.index for m in motions if m.shot_start]
    s = smooth_positions(p, fps, strength_s, cuts)
    # the roll angle at the anchor instants: the steps' own (the pairs'), else each frame's rate over the interval
    rates = np.array([m.roll_rad_s for m in motions])
    turns = np.array([d[2] if d is not None and len(d) > 2 else r * dt
                      for d, r, dt in zip(steps, rates, np.append(np.diff(t), 0.0))])
    if np.count_nonzero(turns) < MIN_ROLL_SHARE * len(turns):
        return StabilisedPath(p, s)  # a roll seen on a few pairs only is not the camera's to smooth
    angle = np.concatenate([[0.0], np.cumsum(turns[:-1])])[:, None]
    return StabilisedPath(p, s, angle[:, 0], smooth_positions(angle, fps, strength_s, cuts)[:, 0])
