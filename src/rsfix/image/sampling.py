"""Sampling: an image read at a per-pixel or affine inverse map, and per-pixel mixing.

The paper's PTransform samples every output pixel (x, y) of the corrected image from the input
at ``A @ (x, y, 1)`` (``A`` from :mod:`rsfix.rs.model`); :func:`remap_image` does the same for a
per-pixel map.  ``interp`` is one of :data:`rsfix.options.INTERPOLATIONS` (nearest is the
paper's), ``border`` one of :data:`rsfix.options.BORDERS`.  Output keeps the input's dtype,
channels and alpha.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from ..options import BORDERS, INTERPOLATIONS, check_choice

__all__ = ["pixel_grid", "outside", "warp_affine", "warp_strips", "remap_image", "mix_images", "fill_points",
           "fill_mapped", "sample_points"]

_CV_INTERP = dict(zip(INTERPOLATIONS, (cv2.INTER_NEAREST, cv2.INTER_LINEAR, cv2.INTER_CUBIC)))
_CV_BORDER = dict(zip(BORDERS, (cv2.BORDER_CONSTANT, cv2.BORDER_REPLICATE, cv2.BORDER_REFLECT_101)))
_CV_DTYPES = (np.uint8, np.uint16, np.int16, np.float32, np.float64)
_REMAP_DTYPES = (np.uint8, np.uint16, np.float32)


def pixel_grid(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` float32 arrays of shape (height, width): every pixel's own coordinates (an identity map)."""
    return np.meshgrid(np.arange(width, dtype=np.float32), np.arange(height, dtype=np.float32))


def outside(map_x: np.ndarray, map_y: np.ndarray, shape: tuple[int, int] | None = None) -> np.ndarray:
    """Pixels of a map whose source lies outside the frame it samples: of the map's own size, or ``shape``
    ``(H, W)`` (a map of some points, :func:`sample_points`)."""
    h, w = map_x.shape if shape is None else shape
    return (map_x < -0.5) | (map_x > w - 0.5) | (map_y < -0.5) | (map_y > h - 0.5)


def _cv_flags(interp: str, border: str) -> tuple[int, int]:
    return (_CV_INTERP[check_choice(interp, INTERPOLATIONS, "interpolation")],
            _CV_BORDER[check_choice(border, BORDERS, "border")])


def warp_affine(image: np.ndarray, affine: np.ndarray, *, interp: str = "linear", border: str = "replicate",
                border_value: float = 0.0, size: tuple[int, int] | None = None) -> np.ndarray:
    """Sample ``image`` at ``affine @ (x, y, 1)`` for every output pixel.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C)
    affine : ndarray of shape (2, 3)
        Output pixel -> input pixel.
    interp : {"nearest", "linear", "cubic"}
    border : {"constant", "replicate", "reflect"}
        What to sample outside the input.  With ``"constant"`` the value is
        ``border_value`` (and alpha, if any, becomes transparent).
    size : (width, height), optional
        Output size; default the input's.

    Returns
    -------
    ndarray
        Same dtype and channels as ``image``.
    """
    image = np.asarray(image)
    flags, mode = _cv_flags(interp, border)
    flags |= cv2.WARP_INVERSE_MAP
    affine = np.asarray(affine, dtype=np.float64)
    if affine.shape != (2, 3) or not np.isfinite(affine).all():
        raise InputError(f"affine must be a finite 2x3 matrix, got shape {affine.shape}")
    if image.ndim not in (2, 3):
        raise InputError(f"image of shape {image.shape} is not an (H, W) or (H, W, C) array")
    h, w = image.shape[:2]
    size = (w, h) if size is None else size
    work = image if image.dtype in _CV_DTYPES else image.astype(np.float64)
    chans = 1 if work.ndim == 2 else work.shape[2]
    value = (border_value,) * min(chans, 4)
    if chans <= 4:
        out = cv2.warpAffine(work, affine, size, flags=flags, borderMode=mode, borderValue=value)
        if work.ndim == 3 and out.ndim == 2:
            out = out[:, :, None]
    else:
        out = np.stack([cv2.warpAffine(np.ascontiguousarray(work[:, :, c]), affine, size, flags=flags,
                                       borderMode=mode, borderValue=(border_value,))
                        for c in range(chans)], axis=2)
    return out.astype(image.dtype, copy=False)


def warp_strips(image: np.ndarray, strips, *, interp: str = "linear", border: str = "replicate",
                border_value: float = 0.0) -> np.ndarray:
    """``image`` sampled band by band: ``strips`` of ``(y0, y1, M)`` (output rows y0..y1-1, ``M`` 2 x 3 taking a
    band's pixel ``(x, y - y0)`` to the input) covering the output, which has ``image``'s size, dtype and
    channels (:meth:`rsfix.rs.model.RowMap.plane_strips`)."""
    image = np.asarray(image)
    flags, mode = _cv_flags(interp, border)
    flags |= cv2.WARP_INVERSE_MAP
    work = image if image.dtype in _CV_DTYPES else image.astype(np.float64)
    planes = [work] if work.ndim == 2 or work.shape[2] <= 4 else \
        [np.ascontiguousarray(work[:, :, c]) for c in range(work.shape[2])]
    w = image.shape[1]
    outs = []
    for plane in planes:
        out = np.empty_like(plane)
        value = (border_value,) * (1 if plane.ndim == 2 else min(plane.shape[2], 4))
        for y0, y1, m in strips:
            cv2.warpAffine(plane, m, (w, y1 - y0), dst=out[y0:y1], flags=flags, borderMode=mode, borderValue=value)
        outs.append(out)
    out = outs[0] if len(outs) == 1 else np.stack(outs, axis=2)
    return out.astype(image.dtype, copy=False)


def remap_image(image: np.ndarray, map_x: np.ndarray, map_y: np.ndarray, *, interp: str = "linear",
                border: str = "replicate", border_value: float = 0.0) -> np.ndarray:
    """Sample ``image`` at ``(map_x[y, x], map_y[y, x])`` for every output pixel (a per-pixel inverse map).

    Same shape and dtype as ``image``; ``interp``, ``border`` and ``border_value`` as for :func:`warp_affine`.
    """
    img = np.asarray(image)
    flags, mode = _cv_flags(interp, border)
    work = img if img.dtype in _REMAP_DTYPES else img.astype(np.float32)
    out = cv2.remap(work, map_x, map_y, flags, borderMode=mode, borderValue=border_value)
    if img.ndim == 3 and out.ndim == 2:
        out = out[:, :, None]
    return out.astype(img.dtype, copy=False)


#: Points per row of the maps :func:`sample_points` hands to ``cv2.remap`` (which takes maps below 32767 wide).
_POINTS_PER_ROW = 4096


def _packed(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points as maps ``cv2.remap`` takes: rows of :data:`_POINTS_PER_ROW`, the padding far outside."""
    n = len(x)
    rows = max(1, -(-n // _POINTS_PER_ROW))
    mx = np.full(rows * _POINTS_PER_ROW, -1e4, np.float32)
    my = mx.copy()
    mx[:n], my[:n] = x, y
    return mx.reshape(rows, -1), my.reshape(rows, -1)


def sample_points(image: np.ndarray, x: np.ndarray, y: np.ndarray, *, interp: str = "linear",
                  border: str = "replicate", border_value: float = 0.0) -> np.ndarray:
    """``image`` (2-D, or 3-D with channels) sampled at the points ``(x, y)`` (1-D): ``(N,)`` or ``(N, C)``, the
    values :func:`remap_image` gives at a pixel whose map holds that point."""
    flags, mode = _cv_flags(interp, border)
    work = image if image.dtype in _REMAP_DTYPES else image.astype(np.float32)
    vals = cv2.remap(work, *_packed(x, y), flags, borderMode=mode, borderValue=border_value)
    return vals.reshape(-1, *image.shape[2:])[:len(x)].astype(image.dtype, copy=False)


def fill_points(image: np.ndarray, source: np.ndarray, points: tuple[np.ndarray, np.ndarray], index: np.ndarray,
                fraction: np.ndarray, *, interp: str = "linear", border: str = "replicate",
                border_value: float = 0.0) -> np.ndarray:
    """A copy of ``image`` with the pixels at the flat indices ``index`` mixed by ``fraction`` toward ``source``
    sampled at ``points``, ``(map_x, map_y)`` (1-D, one value per index): what :func:`mix_images` of a full
    :func:`remap_image` gives at those pixels, at the cost of the pixels alone."""
    out = image.copy()
    if len(index) == 0:
        return out
    vals = sample_points(source, *points, interp=interp, border=border, border_value=border_value)
    chans = image.shape[2:]
    flat = out.reshape(-1, *chans)
    flat[index] = mix_images(flat[index], vals, np.asarray(fraction, np.float32))
    return out


def fill_mapped(image: np.ndarray, source: np.ndarray, map_at, index: np.ndarray, fraction: np.ndarray, *,
                interp: str = "linear", border: str = "replicate", border_value: float = 0.0) -> np.ndarray:
    """:func:`fill_points` with the map given as ``map_at(x, y)``, read at the pixels of ``index`` (flat indices of
    ``image``'s grid)."""
    r, c = np.divmod(index, image.shape[1])
    return fill_points(image, source, map_at(c, r), index, fraction, interp=interp, border=border,
                       border_value=border_value)


def mix_images(a: np.ndarray, b: np.ndarray, fraction: np.ndarray) -> np.ndarray:
    """``a + fraction (b - a)`` per pixel, in ``a``'s dtype (integers rounded and clipped).

    ``fraction`` has ``a``'s leading (pixel) shape, values in [0, 1]; where it is 0 the result is exactly ``a``.
    """
    use = fraction > 0
    n = int(np.count_nonzero(use))
    if n == 0:
        return a.copy()
    if n < use.size // 4:  # a few pixels (content that left the frame): mix only those
        out = a.copy()
        out[use] = mix_images(a[use], b[use], fraction[use])
        return out
    frac = fraction if a.ndim == fraction.ndim else fraction[..., None]
    af = a.astype(np.float32)
    out = b.astype(np.float32)  # then in place: two full-size float arrays, not seven (150 MB at 4K)
    out -= af
    out *= frac
    out += af
    if np.issubdtype(a.dtype, np.integer):
        info = np.iinfo(a.dtype)
        np.rint(out, out=out)
        np.clip(out, info.min, info.max, out=out)
    return out.astype(a.dtype)
