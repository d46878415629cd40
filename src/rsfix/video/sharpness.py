"""Sharpness kept, measured on a clip as it is corrected (no truth needed): the output frame's detail as a share
of its input's, on every :data:`EVERY`-th frame.

The measure is :func:`rsfix.evaluate.quality.sharpness_kept`'s (the mean squared 3x3 Laplacian of the 8-bit luma
over the frame without a 1/16 margin), here in float32 for speed (about 2 ms a 1080p frame, taken in the decoder's
thread for the input): 1 is as sharp as the input, below 1 softer (interpolation, blending, a zoom).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["SharpnessSample", "EVERY"]

#: One frame in this many is measured.
EVERY = 5


def _energy(luma: np.ndarray) -> float:
    h, w = luma.shape
    mh, mw = int(round(h / 16)), int(round(w / 16))
    lap = cv2.Laplacian(np.asarray(luma), cv2.CV_32F, ksize=1)[mh:h - mh, mw:w - mw]
    # the mean square in one pass, summed in double (np.mean of lap * lap took two more full-size arrays: 7 ms)
    return cv2.norm(lap, cv2.NORM_L2SQR) / max(lap.size, 1)


class SharpnessSample:
    """:meth:`tap` the decoded frames (in order), and call :meth:`written` with each corrected one;
    :attr:`kept` holds the shares measured."""

    def __init__(self, every: int = EVERY) -> None:
        self.every = int(every)
        self._inputs: dict[int, float] = {}
        self.kept: list[float] = []

    def tap(self, frames):
        for k, f in enumerate(frames):
            if k % self.every == 0:
                self._inputs[k] = _energy(f.luma)
            yield f

    def written(self, index: int, frame) -> None:
        e = self._inputs.pop(index, None)
        if e is not None and e > 1e-6:
            self.kept.append(_energy(frame.luma) / e)

    def summary(self) -> dict | None:
        """``{"mean", "min", "max", "frames", "every"}`` of the shares (None before any): a sample, every
        ``every``-th frame, so the softest frame of a clip may fall between."""
        if not self.kept:
            return None
        k = np.asarray(self.kept)
        return {"mean": round(float(k.mean()), 4), "min": round(float(k.min()), 4), "max": round(float(k.max()), 4),
                "frames": len(k), "every": self.every}
