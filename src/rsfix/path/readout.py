"""The readout time measured from footage: the row time at which one smooth path explains every band.

Between frames k and k+1 each band of rows moved by the path's increment over one frame period
starting at that band's read instant (:mod:`rsfix.path.bands`); for a candidate readout fraction
R the instants are ``t_k + r R / (F H)``, and :func:`rsfix.path.fit.fit_path` gives the residual of
the smoothest path through them.  The minimum over R is the readout.  It is observable only when
the motion changes within frames (shake, vibration): then the residual rises clearly on both
sides of the minimum; with steady motion it is flat and the answer is "not observable".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bands import measure_bands
from .fit import fit_bands

__all__ = ["ReadoutEstimate", "estimate_readout", "band_data", "readout_from_bands", "FRACTIONS"]

#: Candidate readout fractions.
FRACTIONS = np.round(np.arange(0.05, 1.0001, 0.01), 4)
#: Frames per stretch of path fitted at once.
CHUNK_FRAMES = 40


@dataclass(frozen=True)
class ReadoutEstimate:
    """What :func:`estimate_readout` found (``readout_fraction``: readout time / frame period)."""

    observable: bool
    readout_fraction: float | None
    uncertainty_fraction: float | None
    frames_used: int
    reason: str
    residuals_px: tuple[float, ...] = ()

    def to_json(self, fps: float | None = None, scan: str = "top-to-bottom") -> dict:
        ms = None if self.readout_fraction is None or not fps else self.readout_fraction / fps * 1e3
        return {"observable": self.observable, "readout_fraction": self.readout_fraction, "readout_ms": ms,
                "uncertainty_fraction": self.uncertainty_fraction, "scan": scan, "frames_used": self.frames_used,
                "reason": self.reason}


def band_data(frames) -> tuple[np.ndarray, int, int]:
    """From ``(time_s, image)`` pairs in order: ``(row, start, end, dx, dy)`` of every valid band of every
    pair (rows of the image as given), the frames read and their height.  Streams: two frames in memory."""
    out, prev, n, h = [], None, 0, 0
    for t, img in frames:
        n += 1
        h = img.shape[0]
        if prev is not None:
            bm = measure_bands(prev[1], img)
            if bm is not None:
                out += [(r, prev[0], t, d[0], d[1]) for r, d, ok in zip(bm.rows, bm.displacements, bm.valid) if ok]
        prev = (t, img)
    return np.array(out, np.float64).reshape(-1, 5), n, h


def estimate_readout(frames, fps: float, times_s=None, *, min_contrast: float = 0.3) -> ReadoutEstimate:
    """The readout fraction of scan-oriented ``frames`` (a sequence of images) at ``fps``.

    ``times_s``: each frame's start (default ``i / fps``).  Observable when the residual at the
    best fraction is below ``1 - min_contrast`` times the median over the range and the residual
    at its far end(s).
    """
    times = np.arange(len(frames)) / fps if times_s is None else np.asarray(times_s, np.float64)
    return readout_from_bands(*band_data(zip(times, frames)), fps, min_contrast=min_contrast)


def readout_from_bands(data: np.ndarray, n: int, h: int, fps: float, *, min_contrast: float = 0.3) -> ReadoutEstimate:
    """:func:`estimate_readout` from :func:`band_data`'s result."""
    if n < 4:
        return ReadoutEstimate(False, None, None, n, "too few frames: at least 4 are needed")
    if len(data) < 4 * 8:
        return ReadoutEstimate(False, None, None, n, "too few frames with motion that could be measured")
    t1 = data[:, 1]
    # the path is fitted in stretches of CHUNK_FRAMES frames (the cost grows with the cube of a stretch)
    chunk = np.floor((t1 - t1.min()) * fps / CHUNK_FRAMES).astype(int)
    parts = [np.flatnonzero(chunk == c) for c in np.unique(chunk)]
    parts = [i for i in parts if len(i) >= 8]

    def residual(r: float) -> float:
        tau = r / (fps * h)
        sq = [fit_bands(data[i], tau, fps).residual_px ** 2 * len(i) for i in parts]
        return float(np.sqrt(np.sum(sq) / sum(len(i) for i in parts)))

    # every 0.05, then every 0.01 around the best (the residual is smooth in the fraction)
    res = np.full(len(FRACTIONS), np.nan)
    coarse = np.arange(0, len(FRACTIONS), 5)
    res[coarse] = [residual(FRACTIONS[i]) for i in coarse]
    c = int(coarse[np.nanargmin(res[coarse])])
    for i in range(max(0, c - 5), min(len(FRACTIONS), c + 6)):
        if np.isnan(res[i]):
            res[i] = residual(FRACTIONS[i])
    res = np.where(np.isnan(res), np.interp(FRACTIONS, FRACTIONS[~np.isnan(res)], res[~np.isnan(res)]), res)
    k = int(np.argmin(res))
    best = res[k]
    # the ends of the range, except the one the best is at (a readout of the whole frame period is common)
    ends = [res[i] for i in (0, len(res) - 1) if abs(i - k) > 2]
    contrast = 1.0 - best / max(np.median(res), 1e-12)
    if not (contrast >= min_contrast and all(best < (1 - min_contrast) * e for e in ends)) or k == 0:
        return ReadoutEstimate(False, None, None, n, "the motion does not change within frames enough to show the "
                               "readout (steady motion looks the same for every readout time); give the readout "
                               "time or use --camera", tuple(res))
    # uncertainty: the fractions whose residual is within 10 % of the best
    near = FRACTIONS[res <= best * 1.1]
    unc = float(max(near.max() - FRACTIONS[k], FRACTIONS[k] - near.min(), 0.01))
    return ReadoutEstimate(True, float(FRACTIONS[k]), unc, n, "", tuple(res))
