"""Frames as they travel through the still, video and dense paths, behind one small interface (:class:`Frame`).

:class:`YuvFrame`: planar YUV(A) from PyAV at its own bit depth and chroma layout (the luma plane
feeds motion detection directly, no colour conversion); :class:`RgbFrame`: an image array (a still, an
image-sequence frame, a pushed array).  Both warp all
their planes with one map (chroma at its own positions).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from ..image.dtype import rescaled, to_rgb8
from ..image.luma import luma_u8
from ..image.sampling import (
    fill_mapped,
    fill_points,
    mix_images,
    remap_image,
    warp_affine,
    warp_strips,
)
from ..options import Interpolation

__all__ = ["Frame", "YuvFrame", "RgbFrame", "plane_array", "rgb_to_yuv420", "blend_planes"]


class Frame(Protocol):
    """What the still, video and dense paths need of a frame (:class:`YuvFrame`, :class:`RgbFrame`): its luma and
    size, and every plane warped, sampled, mixed and filled together (the chroma at its own positions)."""

    time_s: float
    pts: int | None

    @property
    def luma(self) -> np.ndarray: ...

    @property
    def size(self) -> tuple[int, int]: ...

    def map_planes(self, fn) -> "Frame": ...

    def warp(self, affine: np.ndarray, *, interp: str, border: str) -> "Frame": ...

    def warp_map(self, map_x: np.ndarray, map_y: np.ndarray, *, interp: str, border: str) -> "Frame": ...

    def warp_rows(self, rows, framing, *, interp: str, border: str) -> "Frame": ...

    def mix(self, fraction: np.ndarray, other) -> "Frame": ...

    def blend(self, fractions, others) -> "Frame": ...

    def fill(self, other, map_at, index: np.ndarray, fraction: np.ndarray, *, interp: str,
             border: str) -> "Frame": ...


def plane_array(plane, dtype=np.uint8) -> np.ndarray:
    """A (height, width) view of a PyAV plane (line padding stripped); uint16 for high bit depths."""
    itemsize = np.dtype(dtype).itemsize
    return np.frombuffer(plane, dtype).reshape(plane.height, plane.line_size // itemsize)[:, :plane.width]


#: Rows :func:`blend_planes` mixes at a time: its float temporaries stay in the CPU's cache.
BLEND_ROWS = 64


def blend_planes(plane: np.ndarray, others, fractions) -> np.ndarray:
    """``plane`` mixed toward each of ``others`` in turn, ``x + f (other - x)`` with its fraction ``f`` (of the
    planes' leading shape), as chained :func:`rsfix.image.sampling.mix_images` are, but in float32 throughout and
    rounded once (integers; within 1 level of the chain, which rounds after each mix), strip by strip."""
    out = np.empty_like(plane)
    info = np.iinfo(plane.dtype) if np.issubdtype(plane.dtype, np.integer) else None
    for r0 in range(0, plane.shape[0], BLEND_ROWS):
        r = slice(r0, r0 + BLEND_ROWS)
        x = plane[r].astype(np.float32)
        for other, f in zip(others, fractions):
            d = other[r].astype(np.float32)
            d -= x
            d *= f[r] if f.ndim == plane.ndim else f[r][..., None]
            x += d
        if info is not None:
            np.rint(x, out=x)
            np.clip(x, info.min, info.max, out=x)
        out[r] = x
    return out


@dataclass(frozen=True)
class YuvFrame:
    """Planar YUV frame as decoded: Y, U and V (and alpha ``a``) at their own sizes (4:2:0, 4:2:2 or
    4:4:4: the chroma planes' subsampling is read from their shapes); uint8, or uint16 holding
    ``bit_depth`` bits; ``full_range`` for full-range (JPEG) levels; ``pix_fmt`` the FFmpeg name of
    the layout it came in (the writer keeps it where the encoder takes it)."""

    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    time_s: float
    pts: int | None = None
    keepalive: object = None
    bit_depth: int = 8
    a: np.ndarray | None = None
    full_range: bool = False
    pix_fmt: str = "yuv420p"

    @property
    def rgb(self) -> bool:
        """Planar RGB (``gbrp``...): the planes ``y``, ``u``, ``v`` hold G, B and R."""
        return self.pix_fmt.startswith("gbr")

    @property
    def luma(self) -> np.ndarray:
        """The Y plane on the 8-bit scale (motion is measured on it; planar RGB: its BT.601 luma)."""
        if self.bit_depth == 8 and not self.rgb:
            return self.y
        cached = self.__dict__.get("_luma8")
        if cached is None:
            if self.rgb:
                k = 1.0 / (1 << (self.bit_depth - 8))
                g, b, r = (p.astype(np.float32) * k for p in (self.y, self.u, self.v))
                cached = np.clip(0.299 * r + 0.587 * g + 0.114 * b + 0.5, 0, 255).astype(np.uint8)
            else:  # one pass: the shifted values fit in 8 bits
                cached = np.empty(self.y.shape, np.uint8)
                np.right_shift(self.y, self.bit_depth - 8, out=cached, casting="unsafe")
            self.__dict__["_luma8"] = cached
        return cached

    @property
    def subsampling(self) -> tuple[int, int]:
        """Chroma subsampling (horizontal, vertical): (2, 2) for 4:2:0, (2, 1) 4:2:2, (1, 1) 4:4:4."""
        (h, w), (hc, wc) = self.y.shape, self.u.shape
        return max(1, round(w / wc)), max(1, round(h / hc))

    def _new(self, y, u, v, a=None, keepalive=None) -> "YuvFrame":
        return YuvFrame(y, u, v, self.time_s, self.pts, keepalive, self.bit_depth, a, self.full_range, self.pix_fmt)

    @property
    def _black(self) -> tuple[float, float]:
        """Y and U/V of black at this bit depth and range."""
        k = 1 << (self.bit_depth - 8)
        if self.rgb:
            return 0.0, 0.0
        return (0.0 if self.full_range else 16.0 * k), 128.0 * k

    @property
    def size(self) -> tuple[int, int]:
        return self.y.shape[1], self.y.shape[0]

    def map_planes(self, fn) -> "YuvFrame":
        return self._new(fn(self.y), fn(self.u), fn(self.v), None if self.a is None else fn(self.a), self.keepalive)

    def _chroma_matrix(self) -> np.ndarray:
        """Chroma pixel (xc, yc) sits at luma (sx xc + (sx - 1) / 2, sy yc + (sy - 1) / 2)."""
        sx, sy = self.subsampling
        return np.array([[sx, 0.0, (sx - 1) / 2], [0.0, sy, (sy - 1) / 2], [0.0, 0.0, 1.0]])

    def _chroma_interp(self, interp: str) -> str:
        """The kernel of subsampled chroma: bilinear where luma's is a clamped one (cubic-clamped, cubic-phase,
        lanczos): half-size chroma holds no detail the eye resolves that the kernel would keep, and the clamped kernels
        cost 4-5 times bilinear's (``docs/sharpness.md``); full-size chroma (4:4:4) takes luma's."""
        if self.subsampling == (1, 1) or not Interpolation(str(interp)).is_clamped:
            return interp
        return Interpolation.LINEAR.value

    def warp(self, affine: np.ndarray, *, interp: str, border: str) -> "YuvFrame":
        """Warp luma (and alpha) with ``affine`` and chroma with the same map in chroma coordinates."""
        black_y, black_c = self._black
        y = warp_affine(self.y, affine, interp=interp, border=border, border_value=black_y)
        s = self._chroma_matrix()
        ac = (np.linalg.inv(s) @ np.vstack([affine, [0.0, 0.0, 1.0]]) @ s)[:2]  # A_c = S^-1 A S
        ci = self._chroma_interp(interp)
        u = warp_affine(self.u, ac, interp=ci, border=border, border_value=black_c)
        v = warp_affine(self.v, ac, interp=ci, border=border, border_value=black_c)
        a = None if self.a is None else warp_affine(self.a, affine, interp=interp, border=border, border_value=0.0)
        return self._new(y, u, v, a)

    def warp_map(self, map_x: np.ndarray, map_y: np.ndarray, *, interp: str, border: str) -> "YuvFrame":
        """Sample every plane at the luma-grid source map (chroma at its own positions)."""
        black_y, black_c = self._black
        y = remap_image(self.y, map_x, map_y, interp=interp, border=border, border_value=black_y)
        a = None if self.a is None else remap_image(self.a, map_x, map_y, interp=interp, border=border)
        (sx, sy), (hc, wc) = self.subsampling, self.u.shape
        if (sx, sy) == (1, 1):
            cx, cy = map_x, map_y
        else:  # resize samples the map at the chroma pixels' luma positions (then in place)
            cx, cy = (cv2.resize(m, (wc, hc), interpolation=cv2.INTER_LINEAR) for m in (map_x, map_y))
            cx -= (sx - 1) / 2
            cx /= sx
            cy -= (sy - 1) / 2
            cy /= sy
        ci = self._chroma_interp(interp)
        u = remap_image(self.u, cx, cy, interp=ci, border=border, border_value=black_c)
        v = remap_image(self.v, cx, cy, interp=ci, border=border, border_value=black_c)
        return self._new(y, u, v, a)

    def warp_rows(self, rows, framing, *, interp: str, border: str) -> "YuvFrame":
        """Sample every plane along a :class:`rsfix.rs.model.RowMap` under ``framing`` (3 x 3 zoom and shift),
        each plane's map built at its own size (or a rotation's ``plane_maps``)."""
        black_y, black_c = self._black
        kw = dict(interp=interp, border=border)
        luma = [(self.y, black_y)] + ([] if self.a is None else [(self.a, 0.0)])
        y, *a = _rows_warp(luma, rows, (1, 1), framing, **kw)  # one map for the planes of a grid
        u, v = _rows_warp([(self.u, black_c), (self.v, black_c)], rows, self.subsampling, framing,
                          interp=self._chroma_interp(interp), border=border)
        return self._new(y, u, v, a[0] if a else None)

    def mix(self, fraction: np.ndarray, other: "YuvFrame") -> "YuvFrame":
        """``self + fraction (other - self)`` per plane; ``fraction`` on the luma grid (averaged for chroma)."""
        hc, wc = self.u.shape
        fc = fraction if (hc, wc) == fraction.shape else \
            cv2.resize(fraction.astype(np.float32, copy=False), (wc, hc), interpolation=cv2.INTER_AREA)
        a = None if self.a is None or other.a is None else mix_images(self.a, other.a, fraction)
        return self._new(mix_images(self.y, other.y, fraction), mix_images(self.u, other.u, fc),
                         mix_images(self.v, other.v, fc), a)

    def blend(self, fractions, others) -> "YuvFrame":
        """:meth:`mix` with each of ``others`` in turn (its fraction on the luma grid), each plane in one pass
        (:func:`blend_planes`)."""
        hc, wc = self.u.shape
        fcs = [f if (hc, wc) == f.shape else
               cv2.resize(f.astype(np.float32, copy=False), (wc, hc), interpolation=cv2.INTER_AREA) for f in fractions]
        alpha = self.a is not None and all(o.a is not None for o in others)
        a = blend_planes(self.a, [o.a for o in others], fractions) if alpha else None
        return self._new(blend_planes(self.y, [o.y for o in others], fractions),
                         blend_planes(self.u, [o.u for o in others], fcs),
                         blend_planes(self.v, [o.v for o in others], fcs), a)

    def fill(self, other: "YuvFrame", map_at, index: np.ndarray, fraction: np.ndarray, *, interp: str,
             border: str) -> "YuvFrame":
        """``self.mix(f, other.warp_map(map_x, map_y))`` for a fraction ``f`` that is ``fraction`` at the flat luma
        indices ``index`` and 0 elsewhere, sampling and mixing those pixels (and their chroma) alone; ``map_at(x,
        y)`` gives the map at output pixels (luma coordinates; between pixels, its bilinear value)."""
        black_y, black_c = self._black
        (h, w), (hc, wc), (sx, sy) = self.y.shape, self.u.shape, self.subsampling
        r, c = np.divmod(index, w)
        px, py = map_at(c, r)
        kw = dict(interp=interp, border=border)
        y = fill_points(self.y, other.y, (px, py), index, fraction, border_value=black_y, **kw)
        a = None if self.a is None or other.a is None else fill_points(self.a, other.a, (px, py), index, fraction, **kw)
        if (sx, sy) == (1, 1):
            cidx, fc, cx, cy = index, fraction, px, py
        else:
            cidx, fc = self._chroma_fraction(r, c, index, fraction)
            rc, cc = np.divmod(cidx, wc)
            # a chroma pixel's position in luma pixels, as resize samples it (warp_map)
            mx, my = map_at((cc + 0.5) * (w / wc) - 0.5, (rc + 0.5) * (h / hc) - 0.5)
            cx, cy = (mx - (sx - 1) / 2) / sx, (my - (sy - 1) / 2) / sy
        kw["interp"] = self._chroma_interp(interp)
        u = fill_points(self.u, other.u, (cx, cy), cidx, fc, border_value=black_c, **kw)
        v = fill_points(self.v, other.v, (cx, cy), cidx, fc, border_value=black_c, **kw)
        return self._new(y, u, v, a)

    def _chroma_fraction(self, r, c, index, fraction):
        """The chroma pixels a luma fraction at ``index`` (rows ``r``, columns ``c``) touches and their fraction:
        the luma's averaged over the chroma pixel, as :meth:`mix` makes it."""
        (sx, sy), (hc, wc), (h, w) = self.subsampling, self.u.shape, self.y.shape
        if (hc * sy, wc * sx) != (h, w):  # an odd edge: the full arrays, as mix does
            full = np.zeros((h, w), np.float32)
            full.ravel()[index] = fraction
            fcs = cv2.resize(full, (wc, hc), interpolation=cv2.INTER_AREA).ravel()
            cidx = np.flatnonzero(fcs)
            return cidx, fcs[cidx]
        cidx, inverse = np.unique((r // sy) * wc + c // sx, return_inverse=True)
        sums = np.bincount(inverse.ravel(), weights=fraction, minlength=len(cidx))
        return cidx, (sums / (sx * sy)).astype(np.float32)

    def to_rgb(self) -> np.ndarray:
        """8-bit RGB (BT.601), for pictures and tests."""
        if self.rgb:
            down = self.bit_depth - 8
            return np.dstack([(p >> down).astype(np.uint8) for p in (self.v, self.y, self.u)])
        if self.bit_depth != 8:
            down = self.bit_depth - 8
            return YuvFrame(self.luma, (self.u >> down).astype(np.uint8), (self.v >> down).astype(np.uint8),
                            self.time_s, full_range=self.full_range).to_rgb()
        h, w = self.y.shape
        u = cv2.resize(self.u, (w, h), interpolation=cv2.INTER_LINEAR)
        v = cv2.resize(self.v, (w, h), interpolation=cv2.INTER_LINEAR)
        return _yuv_to_rgb(self.y, u, v, self.full_range)


def _rows_warp(planes, rows, subsampling, framing, *, interp: str, border: str) -> list[np.ndarray]:
    """Planes of one size (``(plane, border_value)`` pairs) sampled along ``rows``, their map made once: band by
    band where it is an affine per band (a :class:`~rsfix.rs.model.RowMap` without a turn: no full-size map),
    else through ``rows.plane_maps``."""
    shape = planes[0][0].shape[:2]
    strips = rows.plane_strips(shape, subsampling, framing) if hasattr(rows, "plane_strips") else None
    if strips is not None:
        return [warp_strips(p, strips, interp=interp, border=border, border_value=b) for p, b in planes]
    maps = rows.plane_maps(shape, subsampling, framing)
    return [remap_image(p, *maps, interp=interp, border=border, border_value=b) for p, b in planes]


def _yuv_to_rgb(y, u, v, full_range: bool = False) -> np.ndarray:
    """BT.601 YUV (limited or full range) to RGB (for pictures and tests)."""
    ky, kc = (1.0, 1.0) if full_range else (255 / 219, 255 / 224)
    yf = (y.astype(np.float32) - (0 if full_range else 16)) * ky
    uf = (u.astype(np.float32) - 128) * kc
    vf = (v.astype(np.float32) - 128) * kc
    r = yf + 1.402 * vf
    g = yf - 0.344136 * uf - 0.714136 * vf
    b = yf + 1.772 * uf
    return np.clip(np.dstack([r, g, b]) + 0.5, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class RgbFrame:
    """An image array as a frame: a still, an image-sequence frame (any dtype and channels
    :func:`rsfix.image.io.read_image` gives)."""

    image: np.ndarray
    time_s: float
    pts: int | None = None
    name: str = ""

    @property
    def luma(self) -> np.ndarray:
        """The 8-bit BT.601 luma, made once (``__dict__``: the dataclass is frozen)."""
        cached = self.__dict__.get("_luma8")
        if cached is None:
            cached = self.__dict__["_luma8"] = luma_u8(self.image)
        return cached

    @property
    def size(self) -> tuple[int, int]:
        return self.image.shape[1], self.image.shape[0]

    def map_planes(self, fn) -> "RgbFrame":
        return RgbFrame(fn(self.image), self.time_s, self.pts, self.name)

    def warp(self, affine: np.ndarray, *, interp: str, border: str) -> "RgbFrame":
        return RgbFrame(warp_affine(self.image, affine, interp=interp, border=border), self.time_s, self.pts, self.name)

    def warp_map(self, map_x: np.ndarray, map_y: np.ndarray, *, interp: str, border: str) -> "RgbFrame":
        return RgbFrame(remap_image(self.image, map_x, map_y, interp=interp, border=border), self.time_s, self.pts,
                        self.name)

    def warp_rows(self, rows, framing, *, interp: str, border: str) -> "RgbFrame":
        """Sample along a :class:`rsfix.rs.model.RowMap` under ``framing`` (3 x 3 zoom and shift)."""
        (image,) = _rows_warp([(self.image, 0.0)], rows, (1, 1), framing, interp=interp, border=border)
        return RgbFrame(image, self.time_s, self.pts, self.name)

    def mix(self, fraction: np.ndarray, other: "RgbFrame") -> "RgbFrame":
        """``self + fraction (other - self)`` per pixel."""
        return RgbFrame(mix_images(self.image, other.image, fraction), self.time_s, self.pts, self.name)

    def blend(self, fractions, others) -> "RgbFrame":
        """:meth:`mix` with each of ``others`` in turn, in one pass (:func:`blend_planes`)."""
        return RgbFrame(blend_planes(self.image, [o.image for o in others], fractions), self.time_s, self.pts,
                        self.name)

    def fill(self, other: "RgbFrame", map_at, index: np.ndarray, fraction: np.ndarray, *, interp: str,
             border: str) -> "RgbFrame":
        """As :meth:`YuvFrame.fill`."""
        return RgbFrame(fill_mapped(self.image, other.image, map_at, index, fraction, interp=interp, border=border),
                        self.time_s, self.pts, self.name)


def rgb_to_planar16(frame: RgbFrame) -> YuvFrame:
    """A 16-bit or float image frame as planar 16-bit RGB (``gbrp16le``, with alpha ``gbrap16le``; floats 0-1): the
    writer converts it to the encoder's format with FFmpeg, keeping what bits the encoder takes."""
    img = rescaled(frame.image, np.uint16)
    if img.ndim == 2:
        r = g = b = img
        a = None
    else:
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        a = img[..., 3] if img.shape[2] == 4 else None
    planes = [np.ascontiguousarray(p) for p in (g, b, r)]
    return YuvFrame(*planes, frame.time_s, None, bit_depth=16, a=None if a is None else np.ascontiguousarray(a),
                    full_range=True, pix_fmt="gbrp16le" if a is None else "gbrap16le")


def rgb_to_yuv420(frame: RgbFrame) -> YuvFrame:
    img = to_rgb8(frame.image)
    h, w = img.shape[:2]
    img = np.pad(img, ((0, h & 1), (0, w & 1), (0, 0)), mode="edge")
    H, W = img.shape[:2]
    flat = cv2.cvtColor(img, cv2.COLOR_RGB2YUV_I420).ravel()
    y = flat[:H * W].reshape(H, W)
    u = flat[H * W:H * W + H * W // 4].reshape(H // 2, W // 2)
    v = flat[H * W + H * W // 4:].reshape(H // 2, W // 2)
    return YuvFrame(y[:h, :w], u, v, frame.time_s, None)
