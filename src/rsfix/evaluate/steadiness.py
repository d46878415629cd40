"""No-reference measures of a clip's motion: how well its bands of rows agree, and how much shake is left.

Both need no truth, so they judge real video as well as simulations:

- *band spread*: each pair of frames' bands of rows (:func:`rsfix.path.bands.measure_bands`) moved alike in a
  clip without rolling shutter, up to a straight line in the row (a roll moves the rows above and below the
  centre oppositely); motion that changes while the rows are read (jello, wobble) bends it.  The spread is the
  RMS of the bands' displacements about the line fitted to them (px), per pair.  A steady pan's skew is the
  same in both frames of a pair and does not show: the measure is of wobble left.
- *shake above a frequency*: the clip's path (the bands' median displacement, added up over the pairs) less its
  part below ``hz`` (:func:`rsfix.stabilize.smooth.shake_above`), RMS in px: what stabilisation should remove.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..image.luma import luma_u8
from ..path.bands import measure_bands, reduce_for_bands
from ..stabilize.smooth import shake_above

__all__ = ["ClipMotion", "clip_motion", "shake_above"]


@dataclass(frozen=True)
class ClipMotion:
    """Per pair of consecutive frames: the bands' median displacement (K-1, 2) px and their spread (K-1,) px
    (NaN where the pair could not be measured)."""

    displacement_px: np.ndarray
    spread_px: np.ndarray

    @property
    def median_spread_px(self) -> float:
        return float(np.nanmedian(self.spread_px)) if np.isfinite(self.spread_px).any() else float("nan")


def clip_motion(frames) -> ClipMotion:
    """:class:`ClipMotion` of ``frames`` (arrays, any channels)."""
    reduced = [reduce_for_bands(luma_u8(f)) for f in frames]
    d = np.full((max(len(reduced) - 1, 0), 2), np.nan)
    spread = np.full(len(d), np.nan)
    for k in range(len(d)):
        b = measure_bands(None, None, reduced=(reduced[k], reduced[k + 1]))
        if b is None or int(b.valid.sum()) < 4:
            continue
        v, r = b.displacements[b.valid], b.rows[b.valid]
        d[k] = np.median(v, axis=0)
        a = np.column_stack([np.ones_like(r), r - r.mean()])
        res = v - a @ np.linalg.lstsq(a, v, rcond=None)[0]
        spread[k] = float(np.sqrt(np.mean(np.sum(res ** 2, axis=1)) * len(r) / max(len(r) - 2, 1)))
    return ClipMotion(d, spread)
