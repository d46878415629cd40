"""Phase-compensated sharpening: the detail a cubic kernel takes, given back by each output pixel's sampling phase.

A sample at a whole pixel keeps the input's detail; one half-way between pixels through bicubic keeps about 0.7
of its Laplacian energy per axis, so a warp whose sub-pixel phase changes with each frame's motion makes a clip
breathe (``docs/sharpness.md``).  After the warp, each pixel gets ``g(fx) d_x + g(fy) d_y``, with ``d_x`` the
fourth difference ``(w[x - 2] - 4 w[x - 1] + 6 w - 4 w[x + 1] + w[x + 2]) / 4`` (and ``d_y`` down the columns) of
the warped plane ``w``, ``f`` the fraction of a pixel its source point lies at and ``g(f) = GAIN (4 f (1 -
f))^2``: 0 on a pixel, :data:`GAIN` half-way.  The fourth difference's response, ``4 sin^4(omega / 2)``, is
small where the kernel loses little (smooth content: ``omega^4``) and largest near the Nyquist frequency, where the
cubic loses most; a second difference (an unsharp mask) over-sharpens the middle frequencies (lower PSNR against
truths rendered without interpolation, ``docs/sharpness.md``).  The result is clamped to the 3 x 3 range of ``w``
around the pixel, so it adds no halo.

Convention: phases are those of the inverse map (output pixel -> input point, :mod:`rsfix.image.sampling`).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["GAIN", "SHARPEN_ROWS", "phase_gain", "affine_gains", "map_gains", "sharpen_phase", "sharpen_mapped"]

#: The gain half-way between pixels: the largest whose PSNR against a half-pixel truth stays above the clamped
#: cubic's at every shift (``tests/image/test_phase.py``'s truths; 0.25 falls under it on the diagonal).  Against 0.1:
#: the shared pairs' softest kept 0.79 -> 0.89 of the truth's detail (global), the phone clip's softest frame 0.85 ->
#: 0.94, for 0.02-0.13 dB (``docs/sharpness.md``).
GAIN = 0.2

_BOX3 = np.ones((3, 3), np.uint8)
_CV_UINT = {np.dtype(np.uint8): cv2.CV_8U, np.dtype(np.uint16): cv2.CV_16U}
_DX = np.array([[1.0, -4.0, 6.0, -4.0, 1.0]], np.float32) / 4


def phase_gain(coord: np.ndarray) -> np.ndarray:
    """``GAIN (4 f (1 - f))^2`` of the fraction ``f`` of ``coord`` (float32, the shape of ``coord``)."""
    c = np.asarray(coord)
    f = c - np.floor(c)  # in the coordinates' own precision, then float32
    f = f.astype(np.float32, copy=False)
    q = 1.0 - f
    q *= f
    q *= q
    q *= np.float32(16.0 * GAIN)
    return q


def affine_gains(affine: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The x and y gains of an affine's output pixels (``size`` (width, height)): of shape (H, 1) where the
    phase is the same along each row (``M[0, 0]`` a whole number, ``M[1, 0] == 0``: the translation model's
    affines), else (H, W)."""
    m = np.asarray(affine, np.float64)
    w, h = size
    y = np.arange(h, dtype=np.float64)[:, None]
    x = np.arange(w, dtype=np.float32)[None, :]

    def coords(k: int, along_rows: bool) -> np.ndarray:
        rows = m[k, 1] * y + m[k, 2]  # float64, then float32 across the row (1e-4 px at 2000)
        return rows if along_rows else np.float32(m[k, 0]) * x + rows.astype(np.float32)

    return phase_gain(coords(0, m[0, 0] == np.round(m[0, 0]))), phase_gain(coords(1, m[1, 0] == 0))


def map_gains(map_x: np.ndarray, map_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The x and y gains of a per-pixel inverse map."""
    return phase_gain(map_x), phase_gain(map_y)


#: Rows :func:`sharpen_phase` sharpens at a time: its float temporaries stay in the CPU's cache (the same output).
SHARPEN_ROWS = 64


def sharpen_phase(plane: np.ndarray, gain_x, gain_y) -> np.ndarray:
    """``plane`` (a warped 2-D plane) plus ``gain_x d_x + gain_y d_y``, clamped to its 3 x 3 range and rounded to
    its dtype; strip by strip (:data:`SHARPEN_ROWS`, each with the rows its filters reach: the same output as
    the whole plane at once).

    Parameters
    ----------
    plane : ndarray of shape (H, W)
    gain_x, gain_y : ndarray of shape (H, 1) or (H, W), or a function of a row slice
        :func:`affine_gains` or :func:`map_gains`; a function (``rows -> gains of those rows``) makes them a strip
        at a time (:func:`sharpen_mapped`).

    Returns
    -------
    ndarray
        Same shape and dtype as ``plane``; where both gains are 0, ``plane`` itself (given as arrays).

    Examples
    --------
    >>> import numpy as np
    >>> p = np.arange(16, dtype=np.uint8).reshape(4, 4) * 10
    >>> bool((sharpen_phase(p, np.zeros((4, 1), np.float32), np.zeros((4, 1), np.float32)) == p).all())
    True
    """
    lazy = callable(gain_x)
    if not lazy and not (gain_x.any() or gain_y.any()):
        return plane
    h = plane.shape[0]
    out = np.empty_like(plane)
    for r0 in range(0, h, SHARPEN_ROWS):
        r1 = min(r0 + SHARPEN_ROWS, h)
        r = slice(r0, r1)
        gx, gy = (gain_x(r), gain_y(r)) if lazy else (gain_x[r], gain_y[r])
        out[r] = _sharpen_rows(plane, r0, r1, gx, gy)
    return out


def sharpen_mapped(plane: np.ndarray, map_x: np.ndarray, map_y: np.ndarray) -> np.ndarray:
    """:func:`sharpen_phase` of a plane sampled at a per-pixel map, its :func:`map_gains` made a strip at a time."""
    return sharpen_phase(plane, lambda r: phase_gain(map_x[r]), lambda r: phase_gain(map_y[r]))


#: Rows beyond a strip its filters read: the fourth difference's 2 (the 3 x 3 range reads 1).
_REACH = 2


def _sharpen_rows(plane: np.ndarray, r0: int, r1: int, gain_x: np.ndarray, gain_y: np.ndarray) -> np.ndarray:
    """Rows ``r0:r1`` of the sharpened ``plane``: filtered over the strip and :data:`_REACH` rows either side
    (where the plane has them: at its edges the filters' replicated border is the plane's own; gains of 0 give the
    plane's rows back, which lie in their own 3 x 3 range)."""
    a, b = max(0, r0 - _REACH), min(plane.shape[0], r1 + _REACH)
    part, inner = plane[a:b], slice(r0 - a, r1 - a)
    work = np.float64 if plane.dtype == np.float64 else np.float32
    wf = part.astype(work)
    dx = cv2.filter2D(wf[inner], -1, _DX, borderType=cv2.BORDER_REPLICATE)
    dy = cv2.filter2D(wf, -1, _DX.T, borderType=cv2.BORDER_REPLICATE)[inner]
    dx *= gain_x
    dy *= gain_y
    dx += dy
    dx += wf[inner]
    lo = cv2.erode(part, _BOX3, borderType=cv2.BORDER_REPLICATE)[inner]
    hi = cv2.dilate(part, _BOX3, borderType=cv2.BORDER_REPLICATE)[inner]
    if plane.dtype in _CV_UINT:  # rounded and saturated by OpenCV, then clamped in the plane's dtype (1 ms less)
        out = cv2.add(dx, 0.0, dtype=_CV_UINT[plane.dtype])
        cv2.max(out, lo, dst=out)
        return cv2.min(out, hi, dst=out)
    if np.issubdtype(plane.dtype, np.integer):
        np.rint(dx, out=dx)
    np.maximum(dx, lo.astype(work), out=dx)
    np.minimum(dx, hi.astype(work), out=dx)
    return dx.astype(plane.dtype)
