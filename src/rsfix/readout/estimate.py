"""The readout time measured from footage: the row time at which one smooth path explains every band.

Between frames k and k+1 each band of rows moved by the path's increment over one frame period
starting at that band's read instant (:mod:`rsfix.path.bands`); for a candidate readout fraction
R the instants are ``t_k + r R / (F H)``, and :func:`rsfix.path.fit.fit_path` gives the residual of
the smoothest path through them.  The minimum over R is the readout.  It is observable only when
the motion changes within frames (shake, vibration): then the residual rises clearly on both
sides of the minimum; with steady motion it is flat and the answer is "not observable".
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image.check import check_image, check_same
from ..image.luma import luma_u8
from ..path.bands import measure_bands
from ..path.fit import READOUT_KNOTS_PER_FRAME, READOUT_SMOOTHNESS, ROLL_ARM, ROLL_GAIN, fit_bands

__all__ = ["ReadoutEstimate", "estimate_readout", "band_data", "readout_from_bands", "FRACTIONS"]

#: Candidate readout fractions.
FRACTIONS = np.round(np.arange(0.05, 1.0001, 0.01), 4)
#: Frames per stretch of path fitted at once.
CHUNK_FRAMES = 40
#: A turning camera's candidate horizontal fields of view (degrees; besides none, the narrow-angle limit).
FOCAL_FOVS_DEG = (30.0, 45.0, 60.0, 70.0, 80.0, 90.0, 105.0, 120.0)
#: A pinhole's growth is fitted only where it leaves at most this share of the residual without it: a fixed growth
#: is no nested freedom, yet fitted a little better on a quarter of fresh translating clips (by up to 8 %) and took
#: their readout up by 0.03-0.12 (``docs/path-and-readout.md``); a turning camera's leaves 0.70-0.76.
FOCAL_GAIN = 0.9
#: Stretches of :data:`CHUNK_FRAMES` frames the focal length is chosen on.
FOCAL_PARTS = 2


@dataclass(frozen=True)
class ReadoutEstimate:
    """What :func:`estimate_readout` found (``readout_fraction``: readout time / frame period)."""

    observable: bool
    readout_fraction: float | None
    uncertainty_fraction: float | None
    frames_used: int
    reason: str
    residuals_px: tuple[float, ...] = ()
    #: the bands' model the residuals are of: "translation", or "rotation (...)" with the roll and/or the
    #: pinhole's growth (and its field of view)
    model: str = "translation"

    def to_json(self, fps: float | None = None, scan: str = "top-to-bottom") -> dict:
        ms = None if self.readout_fraction is None or not fps else self.readout_fraction / fps * 1e3
        return {"observable": self.observable, "readout_fraction": self.readout_fraction, "readout_ms": ms,
                "uncertainty_fraction": self.uncertainty_fraction, "scan": scan, "frames_used": self.frames_used,
                "reason": self.reason, "model": self.model}


#: Points per band for the readout (the jello path uses 12): the halves' roll of a turning camera needs them
#: through compression (``docs/log/design-notes.md`` 3.2).
READOUT_POINTS = 24


def band_data(frames) -> tuple[np.ndarray, int, tuple[int, int]]:
    """From ``(time_s, image)`` pairs in order: ``(row, start, end, dx, dy, roll, lever_y)`` of every valid band of
    every pair (rows of the image as given; the halves' roll and the row below the centre, as
    :func:`rsfix.path.fit.fit_bands` takes them), the frames read and their shape ``(H, W)``.  Streams: two
    frames in memory."""
    out, prev, n, shape = [], None, 0, (0, 0)
    for t, img in frames:
        n += 1
        shape = img.shape[:2]
        if prev is not None:
            bm = measure_bands(prev[1], img, points=READOUT_POINTS)
            if bm is not None:
                out += [(r, prev[0], t, d[0], d[1], th, r - (shape[0] - 1) / 2.0)
                        for r, d, ok, th in zip(bm.rows, bm.displacements, bm.valid, bm.roll) if ok]
        prev = (t, img)
    return np.array(out, np.float64).reshape(-1, 7), n, shape


def estimate_readout(frames, fps: float, times_s=None, *, min_contrast: float = 0.3,
                     focal_px: float | None = None) -> ReadoutEstimate:
    """The readout fraction of scan-oriented ``frames`` (a sequence of images) at ``fps``.

    ``times_s``: each frame's start (default ``i / fps``).  Observable when the residual at the
    best fraction is below ``1 - min_contrast`` times the median over the range and the residual
    at its far end(s).  ``focal_px``: the lens's focal length in pixels of the frames' width, if known (the turning
    camera's model then chooses between it and no off-centre growth, instead of among :data:`FOCAL_FOVS_DEG`).
    """
    if focal_px is not None and (not isinstance(focal_px, numbers.Real) or not math.isfinite(focal_px)
                                 or focal_px <= 0):
        raise InputError(f"focal_px {focal_px!r}: give the focal length in pixels, a positive number, or None")
    if isinstance(fps, bool) or not isinstance(fps, numbers.Real) or not math.isfinite(fps) or fps <= 0:
        raise InputError(f"fps {fps!r}: give the frame rate, a positive number of frames per second")
    frames = list(frames)
    lumas = [luma_u8(check_image(f, f"frames[{i}]")) for i, f in enumerate(frames)]
    for i in range(1, len(lumas)):
        check_same(lumas[0], lumas[i], ("frames[0]", f"frames[{i}]"))
    times = np.arange(len(frames)) / fps if times_s is None else np.asarray(times_s, np.float64)
    if times.shape != (len(frames),) or not np.isfinite(times).all() or (np.diff(times) <= 0).any():
        raise InputError(f"times_s: give one finite start time per frame ({len(frames)}), increasing")
    return readout_from_bands(*band_data(zip(times, lumas)), fps, min_contrast=min_contrast, focal_px=focal_px)


def _curve(residual) -> np.ndarray:
    """``residual(fraction)`` over :data:`FRACTIONS`: every 0.05, then every 0.01 around the best (the residual
    is smooth in the fraction), the rest interpolated."""
    res = np.full(len(FRACTIONS), np.nan)
    coarse = np.arange(0, len(FRACTIONS), 5)
    res[coarse] = [residual(FRACTIONS[i]) for i in coarse]
    c = int(coarse[np.nanargmin(res[coarse])])
    for i in range(max(0, c - 5), min(len(FRACTIONS), c + 6)):
        if np.isnan(res[i]):
            res[i] = residual(FRACTIONS[i])
    return np.where(np.isnan(res), np.interp(FRACTIONS, FRACTIONS[~np.isnan(res)], res[~np.isnan(res)]), res)


def _turning_model(residual, data: np.ndarray, width: int, focal_px: float | None = None):
    """The turning camera's model for :func:`readout_from_bands`, ``(arm_px, focal_px)``: the pinhole's growth with
    the focal length (of :data:`FOCAL_FOVS_DEG`, or none) whose best residual over the fractions 0.2-0.95 is
    smallest on the clip's first stretches (a lens's; :data:`FOCAL_PARTS`), the bands' halves' roll where
    it leaves at most :data:`rsfix.path.fit.ROLL_GAIN` of that, and the growth dropped where it leaves more than
    :data:`FOCAL_GAIN` of the same model's residual without it."""
    grid = (0.2, 0.45, 0.7, 0.95)
    focals = [None] + ([focal_px] if focal_px is not None else  # a lens given: it, or no growth at all
                       [width / 2.0 / np.tan(np.radians(v) / 2) for v in FOCAL_FOVS_DEG])
    best = [min(residual(r, (None, f), FOCAL_PARTS) for r in grid) for f in focals]
    focal = focals[int(np.argmin(best))]
    arm = ROLL_ARM * width
    rolled = min(residual(r, (arm, focal), FOCAL_PARTS) for r in grid) if np.isfinite(data[:, 5]).any() else np.inf
    turns = rolled < ROLL_GAIN * min(best)
    if focal is not None:  # the pinhole's growth only where it explains clearly more than none (FOCAL_GAIN)
        without = min(residual(r, (arm, None), FOCAL_PARTS) for r in grid) if turns else best[0]
        focal = focal if (rolled if turns else min(best)) < FOCAL_GAIN * without else None
    return (arm if turns else None), focal


def readout_from_bands(data: np.ndarray, n: int, shape: tuple[int, int], fps: float, *,
                       min_contrast: float = 0.3, focal_px: float | None = None) -> ReadoutEstimate:
    """:func:`estimate_readout` from :func:`band_data`'s result (``shape``: the frames' ``(H, W)``).

    The path is the translation's; where the bands have the roll columns and a turning camera (the roll and
    a pinhole's growth, :func:`_turning_model`) leaves at most :data:`rsfix.path.fit.ROLL_GAIN` of its
    smallest residual, the turning camera's (``docs/log/design-notes.md`` 3.2)."""
    h, w = shape
    if n < 4:
        return ReadoutEstimate(False, None, None, n, "too few frames: at least 4 are needed")
    if len(data) < 4 * 8:
        return ReadoutEstimate(False, None, None, n, "too few frames with motion that could be measured")
    t1 = data[:, 1]
    # the path is fitted in stretches of CHUNK_FRAMES frames (the cost grows with the cube of a stretch)
    chunk = np.floor((t1 - t1.min()) * fps / CHUNK_FRAMES).astype(int)
    parts = [np.flatnonzero(chunk == c) for c in np.unique(chunk)]
    parts = [i for i in parts if len(i) >= 8]

    def residual(r: float, model=None, stretches: int | None = None, fine: bool = False) -> float:
        tau = r / (fps * h)
        arm, focal = (None, None) if model is None else model
        use = parts[:stretches]
        path = {"knots_per_frame": READOUT_KNOTS_PER_FRAME, "smoothness": READOUT_SMOOTHNESS} if fine else {}
        sq = [fit_bands(data[i], tau, fps, arm_px=arm, focal_px=focal, **path).residual_px ** 2 * len(i) for i in use]
        return float(np.sqrt(np.sum(sq) / sum(len(i) for i in use)))

    # the model is chosen with the jello path's fit, the readout read off the finer one (READOUT_KNOTS_PER_FRAME)
    turning = (None, None) if data.shape[1] < 7 else _turning_model(residual, data, w, focal_px)
    res = _curve(lambda r: residual(r, turning, fine=True))
    parts_of = ([] if turning[0] is None else ["roll"]) + ([] if turning[1] is None else [
        f"pinhole {np.degrees(2 * np.arctan(w / 2 / turning[1])):.0f} degrees"
        + (", given" if focal_px is not None and turning[1] == focal_px else "")])
    model = f"rotation ({', '.join(parts_of)})" if parts_of else "translation"
    k = int(np.argmin(res))
    best = res[k]
    # the ends of the range must rise above the best, except the one the best is at, and the upper one where the
    # valley runs into it unbroken: a readout is at most the frame period, so a valley cut there is bounded by it
    # (a readout of the whole frame period is common; a valley of 0.95-1.0 was "not observable")
    rise = best / (1 - min_contrast)
    into_top = bool((res[k:] < rise).all())
    ends = [res[i] for i in (0, len(res) - 1) if abs(i - k) > 2 and not (i == len(res) - 1 and into_top)]
    contrast = 1.0 - best / max(np.median(res), 1e-12)
    if not (contrast >= min_contrast and all(best < (1 - min_contrast) * e for e in ends)) or k == 0:
        return ReadoutEstimate(False, None, None, n, "the motion does not change within frames enough to show the "
                               "readout (steady motion looks the same for every readout time)", tuple(res), model)
    # uncertainty: the fractions whose residual is within 10 % of the best
    near = FRACTIONS[res <= best * 1.1]
    unc = float(max(near.max() - FRACTIONS[k], FRACTIONS[k] - near.min(), 0.01))
    return ReadoutEstimate(True, float(FRACTIONS[k]), unc, n, "", tuple(res), model)
