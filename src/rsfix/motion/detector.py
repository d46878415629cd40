"""Motion detection pipeline: luma -> template windows -> Lucas-Kanade -> PMVselect.

Convention (``docs/conventions.md``): content at (x, y) in ``prev`` is at
(x + dx, y + dy) in ``curr``; x to the right, y down, in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image.luma import luma_255, luma_u8
from ..options import MotionOptions
from .exhaustive import exhaustive_search
from .lk import track_windows
from .pmvselect import pmv_select
from .windows import layout_windows

__all__ = ["MotionEstimate", "estimate_motion"]


@dataclass(frozen=True)
class MotionEstimate:
    """Result of :func:`estimate_motion`.

    Attributes
    ----------
    global_px : ndarray of shape (2,) or None
        Global displacement ``(dx, dy)`` in pixels per frame; ``None`` when no
        window gave a reliable vector (see ``reason``).
    local_px : ndarray of shape (K, 2)
        One vector per window.
    valid : ndarray of shape (K,), bool
    windows : ndarray of shape (K, 4), int
        ``(x, y, w, h)`` of each template window in ``prev``.
    method : str
    reason : str
        Why ``global_px`` is ``None`` (empty otherwise).
    """

    global_px: np.ndarray | None
    local_px: np.ndarray
    valid: np.ndarray
    windows: np.ndarray
    method: str
    reason: str = ""

    def to_json(self) -> dict:
        """The ``rsfix motion --json`` document."""
        return {
            "global": None if self.global_px is None else [float(v) for v in self.global_px],
            "local": [[float(a), float(b)] for a, b in self.local_px],
            "valid": [bool(v) for v in self.valid],
            "windows": [[int(v) for v in w] for w in self.windows],
            "method": self.method,
        }


def estimate_motion(prev: np.ndarray, curr: np.ndarray, options: MotionOptions = MotionOptions(), *,
                    initial: tuple[float, float] | None = None) -> MotionEstimate:
    """Global and local motion between two consecutive frames.

    Parameters
    ----------
    prev, curr : ndarray of shape (H, W) or (H, W, C)
        Two frames of the same size: gray, RGB or RGBA; uint8, uint16 or
        float in [0, 1].
    options : MotionOptions
        ``method="lk"``: the paper's detector (template windows, Lucas-Kanade,
        PMVselect), sub-pixel; ``"exhaustive"``: full integer SSD search of a
        centred template (the accuracy baseline); window grid and sizes.
    initial : (dx, dy), optional
        Expected displacement (``"lk"`` only): the search is centred there.

    Returns
    -------
    MotionEstimate

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> import cv2
    >>> a = cv2.GaussianBlur(rng.random((240, 320)).astype(np.float32), (0, 0), 2)
    >>> b = np.roll(a, (2, 3), axis=(0, 1))  # content moves 3 px right, 2 px down
    >>> estimate_motion(a, b).global_px.round(2).tolist()
    [3.0, 2.0]
    """
    prev = np.asarray(prev)
    curr = np.asarray(curr)
    if prev.shape != curr.shape:
        raise InputError(
            f"frames have different shapes {prev.shape} and {curr.shape}: both must be the same size and type"
        )
    method, template = options.method, options.template
    if prev.ndim not in (2, 3):
        raise InputError(f"frames of shape {prev.shape} are not images")
    height, width = prev.shape[:2]
    if method == "exhaustive":
        p = luma_255(prev)
        c = luma_255(curr)
        d, rect = exhaustive_search(p, c, template=template)
        tmpl = p[rect[1]:rect[1] + rect[3], rect[0]:rect[0] + rect[2]]
        ok = bool(tmpl.std() > 1e-3)
        return MotionEstimate(d if ok else None, d.reshape(1, 2), np.array([ok]),
                              np.array([rect]), method, "" if ok else "the template is flat (no texture)")
    layout = layout_windows(width, height, grid=options.grid, template=template, search=options.search)
    # Work on the bounding box of the search windows, widened by the initial
    # guess: luma and pyramids then cost only what the windows can see.
    x0, y0, x1, y1 = layout.bounds
    if initial is not None:
        gx, gy = float(initial[0]), float(initial[1])
        x0, x1 = min(x0, x0 + int(np.floor(gx))), max(x1, x1 + int(np.ceil(gx)))
        y0, y1 = min(y0, y0 + int(np.floor(gy))), max(y1, y1 + int(np.ceil(gy)))
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(width, x1), min(height, y1)
    p = luma_u8(prev[y0:y1, x0:x1])
    c = luma_u8(curr[y0:y1, x0:x1])
    tracks = track_windows(p, c, layout.shifted(-x0, -y0), initial=initial, options=options.lk)
    g, _ = pmv_select(tracks.displacements, tracks.valid)
    reason = ""
    if g is None:
        if np.all(tracks.texture < options.lk.min_texture):
            reason = "every template window is flat (no texture to track)"
        else:
            reason = "no template window was tracked consistently"
    return MotionEstimate(g, tracks.displacements, tracks.valid, layout.templates, method, reason)
