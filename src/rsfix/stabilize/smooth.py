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
``A_k - B_k`` (:func:`rsfix.stabilize.framing.turn_matrix`).

``method="l1"`` smooths both instead by the L1-optimal path within the crop (:mod:`rsfix.stabilize.l1`): the roll
first, within its share of each frame's room (:class:`rsfix.stabilize.framing.CropRoom`), then x and y within what
the turn leaves, so the crop hides every frame's borders.  Each shot is extended at both ends by ``L1_PAD_S``
seconds, reflected through a line as for the Gaussian: the programme's first-difference term would otherwise
slow a pan towards the free ends of the shot (a 300-frame pan at 100 px/s: the step's std 0.26 px without the
extension, 0.04 with it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..options import STABILIZE_PATHS, check_choice
from .framing import CropRoom
from .l1 import l1_path

__all__ = ["StabilisedPath", "shake_above", "camera_positions", "smooth_positions", "l1_positions", "stabilise", "MIN_ROLL_SHARE",
           "L1_PAD_S"]

#: The roll is stabilised when at least this share of the frames showed one.
MIN_ROLL_SHARE = 0.25
#: The L1 path's extension of each shot at both ends, seconds.
L1_PAD_S = 2.0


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
    strength_s: float | None = None  # the Gaussian's, where it was lowered to keep the crop (else as asked)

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


def l1_positions(positions, margins, fps: float, shot_starts=()) -> np.ndarray:
    """``positions`` (K, C) smoothed per column by the L1-optimal path within ``margins`` (K, C) of them
    (:func:`rsfix.stabilize.l1.l1_path`), within each shot, each shot extended by ``L1_PAD_S`` at both ends (the
    extension's margins: the end frame's)."""
    p = np.asarray(positions, np.float64)
    room = np.broadcast_to(np.asarray(margins, np.float64), p.shape)
    cuts = sorted({0, len(p), *[int(i) for i in shot_starts if 0 < int(i) < len(p)]})
    r, m = int(round(L1_PAD_S * fps)), max(2, int(round(fps)))
    out = p.copy()
    for a, b in zip(cuts, cuts[1:]):
        if b - a < 2:
            continue
        q = np.vstack([_end_pad(p[a:b], r, m), p[a:b], _end_pad(p[a:b][::-1], r, m)[::-1]])
        mq = np.vstack([np.repeat(room[a:a + 1], r, axis=0), room[a:b], np.repeat(room[b - 1:b], r, axis=0)])
        for c in range(p.shape[1]):
            out[a:b, c] = l1_path(q[:, c], mq[:, c]).path[r:r + b - a]
    return np.clip(out, p - room, p + room)


def stabilise(motions, fps: float, strength_s: float, steps=None, *, method: str = "gaussian",
              room: CropRoom | None = None) -> StabilisedPath:
    """The measured and smoothed path of frames with :class:`~rsfix.video.temporal.FrameMotion` s ``motions``;
    ``steps``: each frame's displacement to the next at the anchor instants, if known better than the
    motions' own, with the roll angle between them (:func:`rsfix.video.jello.measure_path`); ``method``: one
    of :data:`~rsfix.options.STABILIZE_PATHS` (``"l1"`` needs the crop's ``room``, and ignores
    ``strength_s``)."""
    check_choice(method, STABILIZE_PATHS, "stabilize path")
    if method == "l1" and room is None:
        raise ValueError("the L1 path needs the crop's room")
    steps = [m.displacement_px for m in motions] if steps is None else steps
    t = [m.time_s for m in motions]
    p = camera_positions(steps, [m.velocity_px_s for m in motions], t)
    cuts = [m.index for m in motions if m.shot_start]
    # the roll angle at the anchor instants: the steps' own (the pairs'), else each frame's rate over the interval
    rates = np.array([m.roll_rad_s for m in motions])
    turns = np.array([d[2] if d is not None and len(d) > 2 else r * dt
                      for d, r, dt in zip(steps, rates, np.append(np.diff(t), 0.0))])
    angle = None  # a roll seen on a few pairs only is not the camera's to smooth
    if np.count_nonzero(turns) >= MIN_ROLL_SHARE * len(turns):
        angle = np.concatenate([[0.0], np.cumsum(turns[:-1])])[:, None]
    if method == "gaussian":
        s = smooth_positions(p, fps, strength_s, cuts)
        if angle is None:
            return StabilisedPath(p, s)
        return StabilisedPath(p, s, angle[:, 0], smooth_positions(angle, fps, strength_s, cuts)[:, 0])
    if angle is None:
        return StabilisedPath(p, l1_positions(p, room.shift_margin_px(), fps, cuts))
    b = l1_positions(angle, room.roll_margin_rad()[:, None], fps, cuts)
    return StabilisedPath(p, l1_positions(p, room.shift_margin_px((angle - b)[:, 0]), fps, cuts), angle[:, 0], b[:, 0])


def shake_above(displacement_px, fps: float, hz: float = 2.0) -> float:
    """RMS (px) of the part above ``hz`` of the path whose steps are ``displacement_px`` (K, 2): a Fourier high-pass
    of the path less its line, mirrored so that its ends do not jump; missing steps count as the median step."""
    d = np.asarray(displacement_px, np.float64)
    if len(d) < 4:
        return float("nan")
    d = np.where(np.isfinite(d), d, np.nanmedian(d, axis=0))
    p = np.vstack([np.zeros((1, 2)), np.cumsum(d, axis=0)])
    n = len(p)
    t = np.arange(n)
    line = [np.polyfit(t, p[:, i], 1) for i in range(2)]
    trend = np.column_stack([np.polyval(c, t) for c in line])
    q = p - trend  # no jump where the FFT wraps: the line is removed, the rest reflected
    q = np.vstack([q, q[::-1]])
    spec = np.fft.rfft(q, axis=0)
    freqs = np.fft.rfftfreq(len(q), 1.0 / fps)
    spec[freqs < hz] = 0.0
    high = np.fft.irfft(spec, len(q), axis=0)[:n]
    return float(np.sqrt(np.mean(np.sum(high ** 2, axis=1))))
