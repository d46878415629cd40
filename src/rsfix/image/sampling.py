"""Sampling: an image read at a per-pixel or affine inverse map, and per-pixel mixing.

The paper's PTransform samples every output pixel (x, y) of the corrected image from the input
at ``A @ (x, y, 1)`` (``A`` from :mod:`rsfix.rs.model`); :func:`remap_image` does the same for a
per-pixel map.  ``interp`` is one of :data:`rsfix.options.INTERPOLATIONS` (nearest is the
paper's), ``border`` one of :data:`rsfix.options.BORDERS`.  Output keeps the input's dtype,
channels and alpha.

A clamped kernel (``cubic-clamped``, ``lanczos``: :attr:`rsfix.options.Interpolation.is_clamped`) limits each
sample to the least and greatest of the 2 x 2 input pixels around its point (those bilinear interpolation mixes,
the border's value among them outside the frame): the kernel's detail without its overshoot (the halo beside an
edge).  The 2 x 2 ranges are an erosion and a dilation of the input, read at each point's floor; measurements:
``docs/sharpness.md``.

Speed, the same output (``tests/image/test_sampling.py``): OpenCV's cubic kernel is scalar code that costs about
3 ns of set-up per output pixel and 4 ns per channel, so an affine that keeps the rows' scale and takes each output
row from one source row (``M[0, 0] == 1``, ``M[1, 0] == 0``: the translation model, the path's bands) warps a plane as
:data:`PACK` blocks of columns side by side in the channels of one image (:class:`_Packed`: the same points, moved
by whole blocks; OpenCV's rounding of the moved offset changes a level at a few pixels), 11 ms against 16 per 1080p
plane.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from ..options import BORDERS, Interpolation, check_choice
from .phase import affine_gains, map_gains, sharpen_mapped, sharpen_phase

__all__ = ["pixel_grid", "outside", "warp_affine", "warp_strips", "remap_image", "mix_images", "fill_points",
           "fill_mapped", "sample_points"]

#: Interpolation -> OpenCV's kernel (clamped where :attr:`rsfix.options.Interpolation.is_clamped`).
_CV_INTERP = {Interpolation.NEAREST: cv2.INTER_NEAREST, Interpolation.LINEAR: cv2.INTER_LINEAR,
              Interpolation.CUBIC: cv2.INTER_CUBIC, Interpolation.CUBIC_CLAMPED: cv2.INTER_CUBIC,
              Interpolation.CUBIC_PHASE: cv2.INTER_CUBIC,
              Interpolation.LANCZOS: cv2.INTER_LANCZOS4}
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
    out = map_x < -0.5  # or-ed in place: one temporary, not four (the dense views test every map in strips)
    out |= map_x > w - 0.5
    out |= map_y < -0.5
    out |= map_y > h - 0.5
    return out


def _cv_flags(interp: str, border: str) -> tuple[int, int]:
    return _kernel(interp)[0], _CV_BORDER[check_choice(border, BORDERS, "border")]


def _kernel(interp: str) -> tuple[int, bool]:
    """OpenCV's kernel for ``interp`` and whether its result is clamped."""
    word = check_choice(interp, Interpolation, "interpolation")
    return _CV_INTERP[word], word.is_clamped


_BOX = np.ones((2, 2), np.uint8)


def _sharpened(interp: str) -> bool:
    """Whether ``interp``'s warps are sharpened by each pixel's phase (:mod:`rsfix.image.phase`)."""
    return check_choice(interp, Interpolation, "interpolation").is_phase_sharpened


def _sharpen(out: np.ndarray, gains: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """:func:`rsfix.image.phase.sharpen_phase` of every channel of ``out`` (2-D or 3-D)."""
    if out.ndim == 2:
        return sharpen_phase(out, *gains)
    return np.stack([sharpen_phase(np.ascontiguousarray(out[:, :, c]), *gains) for c in range(out.shape[2])],
                    axis=2)


def _strip_gains(strips, w: int) -> tuple[np.ndarray, np.ndarray]:
    """The phase gains of a band-by-band warp's output (:func:`rsfix.image.phase.affine_gains` per band)."""
    parts = [affine_gains(m, (w, y1 - y0)) for y0, y1, m in sorted(strips, key=lambda s: s[0])]
    full = any(g.shape[1] > 1 for gx, gy in parts for g in (gx, gy))
    fit = (lambda g: np.broadcast_to(g, (g.shape[0], w))) if full else (lambda g: g)
    return tuple(np.concatenate([fit(p[k]) for p in parts]) for k in (0, 1))


def _ranges(work: np.ndarray, mode: int, border_value: float) -> tuple[np.ndarray, np.ndarray]:
    """The min and max of every 2 x 2 neighbourhood of ``work`` padded by one pixel (its border): entry
    ``[j, i]`` covers the input's rows ``j - 1, j`` and columns ``i - 1, i``."""
    chans = 1 if work.ndim == 2 else work.shape[2]
    pad = cv2.copyMakeBorder(work, 1, 1, 1, 1, mode, value=(border_value,) * min(chans, 4))
    if work.ndim == 3 and pad.ndim == 2:
        pad = pad[:, :, None]
    lo = cv2.erode(pad, _BOX, anchor=(0, 0), borderType=cv2.BORDER_REPLICATE)
    hi = cv2.dilate(pad, _BOX, anchor=(0, 0), borderType=cv2.BORDER_REPLICATE)
    return lo, hi


def _beyond(mode: int, border_value: float) -> dict:
    """How the ranges are read beyond the padded input: the border's value (constant), else its edge."""
    if mode == cv2.BORDER_CONSTANT:
        return dict(borderMode=cv2.BORDER_CONSTANT, borderValue=(border_value,) * 4)
    return dict(borderMode=cv2.BORDER_REPLICATE)


def _kernel_border(mode: int) -> int:
    """The border a clamped kernel's taps read: the edge extended where the border is a constant (a point inside
    the input never takes the border's value through the taps past the edge: its 2 x 2 range, read with the
    constant beyond the padded input, still makes a point outside the border's value)."""
    return cv2.BORDER_REPLICATE if mode == cv2.BORDER_CONSTANT else mode


def _packed_for(plane: np.ndarray, ranges, affines: list, width: int, mode: int):
    """What :func:`_warp_plane` clamps with: the plane packed for its kernel with its ``ranges`` (:class:`_Packed`)
    where the affines allow it, else the ``ranges`` (None: no clamp)."""
    if ranges is None or not _Packed.fits(plane, affines, width):
        return ranges
    return _Packed(plane, ranges, affines, width, _kernel_border(mode))


def _clamp(out: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``out`` clamped to [lo, hi] in place (the shapes of ``out``)."""
    lo, hi = lo.reshape(out.shape), hi.reshape(out.shape)
    np.maximum(out, lo, out=out)
    np.minimum(out, hi, out=out)
    return out


def warp_affine(image: np.ndarray, affine: np.ndarray, *, interp: str = "linear", border: str = "replicate",
                border_value: float = 0.0, size: tuple[int, int] | None = None) -> np.ndarray:
    """Sample ``image`` at ``affine @ (x, y, 1)`` for every output pixel.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C)
    affine : ndarray of shape (2, 3)
        Output pixel -> input pixel.
    interp : {"nearest", "linear", "cubic", "cubic-clamped", "lanczos"}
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
    planes = [work] if chans <= 4 else [np.ascontiguousarray(work[:, :, c]) for c in range(chans)]
    clamped = _kernel(interp)[1]
    outs = [_warp_plane(p, affine, size, flags, mode, value[:1] if chans > 4 else value,
                        _packed_for(p, _ranges(p, mode, border_value) if clamped else None, [(affine, size[1])],
                                    size[0], mode)) for p in planes]
    out = outs[0] if chans <= 4 else np.stack(outs, axis=2)
    if work.ndim == 3 and out.ndim == 2:
        out = out[:, :, None]
    if _sharpened(interp):
        out = _sharpen(out, affine_gains(affine, size))
    return out.astype(image.dtype, copy=False)


def _warp_plane(plane, affine, size, flags, mode, value, ranges=None, dst=None):
    """``cv2.warpAffine`` of one plane (up to 4 channels), clamped to each point's 2 x 2 neighbourhood's range
    when ``ranges`` (:func:`_ranges` of the plane: the neighbourhood's min and max, read at the point's floor; or a
    :class:`_Packed` of the plane, which holds them and warps the kernel packed)."""
    if ranges is None:
        return cv2.warpAffine(plane, affine, size, dst=dst, flags=flags, borderMode=mode, borderValue=value)
    if isinstance(ranges, _Packed):
        out, ranges = ranges.warp(affine, size, flags, dst), ranges.ranges
    else:
        out = cv2.warpAffine(plane, affine, size, dst=dst, flags=flags, borderMode=_kernel_border(mode),
                             borderValue=value)
    shifted = affine + np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.5]])
    nearest = cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    lo, hi = (cv2.warpAffine(r, shifted, size, flags=nearest, **_beyond(mode, value[0])) for r in ranges)
    return _clamp(out, lo, hi)


#: Column blocks a plane's clamped kernel warps side by side (:class:`_Packed`): OpenCV's cubic costs about 3 ns
#: a pixel and 4 ns a channel, so 4 channels take 0.7 of the time 4 pixels do.
PACK = 4
#: Narrower outputs are warped as they are.
_PACK_MIN_WIDTH = 64


class _Packed:
    """A plane (2-D) whose output columns ``k q .. (k + 1) q - 1`` are channel ``k`` of one ``PACK``-channel image,
    for affines ``M`` with ``M[0, 0] == 1`` and ``M[1, 0] == 0`` (:meth:`fits`): output pixel ``(x + k q, y)`` is
    sampled at ``M (x, y) + (k q, 0)``, in channel ``k`` at ``M (x, y)``, the same fixed-point point (OpenCV adds
    ``round(1024 x)`` per column), so every tap and weight is the unpacked kernel's; the columns beyond the plane
    hold its border, as the kernel reads it.

    Parameters
    ----------
    plane : ndarray of shape (H, W)
    ranges : (lo, hi)
        :func:`_ranges` of the plane, kept for the clamp.
    affines : list of ndarray of shape (2, 3)
        Every affine it will warp with (the bands' of :func:`warp_strips`), with their output heights.
    width : int
        The output's width.
    mode : int
        The kernel's border (:func:`_kernel_border`).
    """

    def __init__(self, plane: np.ndarray, ranges, affines: list, width: int, mode: int) -> None:
        self.ranges = ranges  # read unpacked: a nearest read moved by whole pixels moved whole rows' reads
        self.q = -(-width // PACK)
        self.width = width
        shifts = [m[0, 2] + m[0, 1] * np.array([0.0, h - 1.0]) for m, h in affines]
        self.lo = int(np.floor(min(s.min() for s in shifts))) - 2  # the cubic's taps reach 1 left, 2 right
        hi = int(np.ceil(max(s.max() for s in shifts))) + self.q + 2
        w = plane.shape[1]
        left, right = max(0, -self.lo), max(0, (PACK - 1) * self.q + hi - w)
        padded = cv2.copyMakeBorder(plane, 0, 0, left, right, mode) if left or right else plane
        x0 = left + self.lo
        self.image = cv2.merge([padded[:, x0 + k * self.q: x0 + k * self.q + hi - self.lo] for k in range(PACK)])
        self.mode = mode

    @staticmethod
    def fits(plane: np.ndarray, affines: list, width: int) -> bool:
        """Whether the plane warps packed: 2-D, wide enough, every affine keeping the rows' scale and one source row
        per output row, and the columns it reads not much wider than a block (no point far outside)."""
        if plane.ndim != 2 or width < _PACK_MIN_WIDTH * PACK:
            return False
        if any(m[0, 0] != 1.0 or m[1, 0] != 0.0 for m, _ in affines):
            return False
        spread = [abs(m[0, 1]) * (h - 1) for m, h in affines]
        shifts = [m[0, 2] for m, _ in affines]
        return max(shifts) - min(shifts) + max(spread) < width / PACK and max(map(abs, shifts)) < width

    def warp(self, affine: np.ndarray, size: tuple[int, int], flags: int, dst=None) -> np.ndarray:
        """The plane's kernel (``flags``) at ``affine`` for an output of ``size`` (width, height), into ``dst``."""
        m = np.array(affine, np.float64)
        m[0, 2] -= self.lo
        out = cv2.warpAffine(self.image, m, (self.q, size[1]), flags=flags, borderMode=self.mode)
        if dst is None:
            dst = np.empty((size[1], self.width), self.image.dtype)
        for k, block in enumerate(cv2.split(out)):  # contiguous blocks: a third of the time of strided copies
            cols = min(self.q, self.width - k * self.q)
            if cols > 0:
                dst[:, k * self.q: k * self.q + cols] = block[:, :cols]
        return dst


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
    clamped = _kernel(interp)[1]
    for plane in planes:
        out = np.empty_like(plane)
        value = (border_value,) * (1 if plane.ndim == 2 else min(plane.shape[2], 4))
        ranges = _packed_for(plane, _ranges(plane, mode, border_value) if clamped else None,
                             [(np.asarray(m, np.float64), y1 - y0) for y0, y1, m in strips], w, mode)
        for y0, y1, m in strips:
            band = _warp_plane(plane, np.asarray(m, np.float64), (w, y1 - y0), flags, mode, value, ranges,
                               dst=out[y0:y1])
            if not np.shares_memory(band, out):  # OpenCV wrote a new array instead of into the band
                out[y0:y1] = band.reshape(out[y0:y1].shape)
        outs.append(out)
    out = outs[0] if len(outs) == 1 else np.stack(outs, axis=2)
    if _sharpened(interp):
        out = _sharpen(out, _strip_gains(strips, w))
    return out.astype(image.dtype, copy=False)


def remap_image(image: np.ndarray, map_x: np.ndarray, map_y: np.ndarray, *, interp: str = "linear",
                border: str = "replicate", border_value: float = 0.0) -> np.ndarray:
    """Sample ``image`` at ``(map_x[y, x], map_y[y, x])`` for every output pixel (a per-pixel inverse map).

    Same shape and dtype as ``image``; ``interp``, ``border`` and ``border_value`` as for :func:`warp_affine`.
    """
    img = np.asarray(image)
    flags, mode = _cv_flags(interp, border)
    work = img if img.dtype in _REMAP_DTYPES else img.astype(np.float32)
    out = _remap(work, map_x, map_y, flags, mode, border_value, _kernel(interp)[1])
    if img.ndim == 3 and out.ndim == 2:
        out = out[:, :, None]
    if _sharpened(interp):  # a plane's gains made a strip at a time
        out = sharpen_mapped(out, map_x, map_y) if out.ndim == 2 else _sharpen(out, map_gains(map_x, map_y))
    return out.astype(img.dtype, copy=False)


def _remap(work, map_x, map_y, flags, mode, border_value, clamped: bool):
    """``cv2.remap``, clamped as :func:`_warp_plane` is."""
    if not clamped:
        return cv2.remap(work, map_x, map_y, flags, borderMode=mode, borderValue=border_value)
    # OpenCV's fixed-point map: the integer part (each point's floor at 1/32 px, as the kernel reads it) and the
    # fraction's table index; converted once, it serves the kernel and the two reads of the ranges
    whole, frac = cv2.convertMaps(map_x, map_y, cv2.CV_16SC2)
    out = cv2.remap(work, whole, frac, flags, borderMode=_kernel_border(mode), borderValue=border_value)
    whole += np.int16(1)  # the ranges are of the input padded by one pixel
    ranges = _ranges(work, mode, border_value)
    if _pairs(work, mode, border_value):  # both ranges read in one pass: 8-bit pairs as 16-bit values
        lo, hi = cv2.split(_read_pairs(ranges, whole, mode, border_value))
    else:
        lo, hi = (cv2.remap(r, whole, None, cv2.INTER_NEAREST, **_beyond(mode, border_value)) for r in ranges)
    return _clamp(out, lo, hi)


def _pairs(work: np.ndarray, mode: int, border_value: float) -> bool:
    """Whether :func:`_remap` reads a plane's two ranges as one 16-bit plane: an 8-bit 2-D plane (and a border
    value that is a whole 8-bit level)."""
    return work.ndim == 2 and work.dtype == np.uint8 and (
        mode != cv2.BORDER_CONSTANT or (float(border_value).is_integer() and 0 <= border_value <= 255))


def _read_pairs(ranges, whole: np.ndarray, mode: int, border_value: float) -> np.ndarray:
    """The 8-bit ranges (lo, hi) read at the fixed-point points ``whole`` with one nearest remap of their pairs
    packed as 16-bit values (4 ms less a 1080p plane than two reads): (H, W, 2) uint8, lo then hi."""
    pairs = cv2.merge(list(ranges))
    packed = pairs.view(np.uint16).reshape(pairs.shape[:2])  # lo + 256 hi on a little-endian machine, hi + 256 lo
    v = int(border_value)  # on a big-endian one: either way the bytes come back in their order
    beyond = dict(borderMode=cv2.BORDER_CONSTANT, borderValue=(v * 257,) * 4) if mode == cv2.BORDER_CONSTANT else \
        dict(borderMode=cv2.BORDER_REPLICATE)
    read = cv2.remap(packed, whole, None, cv2.INTER_NEAREST, **beyond)
    return read.view(np.uint8).reshape(read.shape + (2,))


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
    vals = _remap(work, *_packed(x, y), flags, mode, border_value, _kernel(interp)[1])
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
