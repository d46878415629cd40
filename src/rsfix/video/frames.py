"""Frames as they travel through the video pipeline, behind one small interface (:class:`Frame`).

:class:`YuvFrame`: 8-bit planar YUV 4:2:0 from PyAV (the luma plane feeds motion detection
directly, no colour conversion); :class:`RgbFrame`: an image-sequence frame.  Both warp all
their planes with one map (chroma at its own positions).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from ..image.dtype import to_rgb8
from ..image.luma import luma_u8
from ..image.sampling import mix_images, remap_image, warp_affine

__all__ = ["Frame", "YuvFrame", "RgbFrame", "plane_array", "rgb_to_yuv420"]


class Frame(Protocol):
    """What the pipeline needs of a frame."""

    time_s: float
    pts: int | None

    @property
    def luma(self) -> np.ndarray: ...

    def map_planes(self, fn) -> "Frame": ...

    def warp(self, affine: np.ndarray, *, interp: str, border: str) -> "Frame": ...

    def warp_map(self, map_x: np.ndarray, map_y: np.ndarray, *, interp: str, border: str) -> "Frame": ...

    def mix(self, fraction: np.ndarray, other) -> "Frame": ...


def plane_array(plane, dtype=np.uint8) -> np.ndarray:
    """A (height, width) view of a PyAV plane (line padding stripped); uint16 for high bit depths."""
    itemsize = np.dtype(dtype).itemsize
    return np.frombuffer(plane, dtype).reshape(plane.height, plane.line_size // itemsize)[:, :plane.width]


@dataclass
class YuvFrame:
    """Planar YUV 4:2:0 frame: full-size Y, half-size U and V (rounded up); uint8, or uint16 holding
    ``bit_depth`` bits (10-bit video)."""

    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    time_s: float
    pts: int | None = None
    keepalive: object = None
    bit_depth: int = 8

    @property
    def luma(self) -> np.ndarray:
        """The Y plane on the 8-bit scale (motion is measured on it)."""
        if self.bit_depth == 8:
            return self.y
        cached = self.__dict__.get("_luma8")
        if cached is None:
            cached = (self.y >> (self.bit_depth - 8)).astype(np.uint8)
            self.__dict__["_luma8"] = cached
        return cached

    def _new(self, y, u, v) -> "YuvFrame":
        return YuvFrame(y, u, v, self.time_s, self.pts, self.keepalive, self.bit_depth)

    @property
    def _black(self) -> tuple[float, float]:
        """Y and U/V of black (limited range) at this bit depth."""
        k = 1 << (self.bit_depth - 8)
        return 16.0 * k, 128.0 * k

    @property
    def size(self) -> tuple[int, int]:
        return self.y.shape[1], self.y.shape[0]

    def map_planes(self, fn) -> "YuvFrame":
        return self._new(fn(self.y), fn(self.u), fn(self.v))

    def warp(self, affine: np.ndarray, *, interp: str, border: str) -> "YuvFrame":
        """Warp luma with ``affine`` and chroma with the same map in chroma coordinates."""
        black_y, black_c = self._black
        y = warp_affine(self.y, affine, interp=interp, border=border, border_value=black_y)
        # chroma pixel (xc, yc) sits at luma (2 xc + 0.5, 2 yc + 0.5): A_c = S^-1 A S
        s = np.array([[2.0, 0.0, 0.5], [0.0, 2.0, 0.5], [0.0, 0.0, 1.0]])
        s_inv = np.linalg.inv(s)
        a3 = np.vstack([affine, [0.0, 0.0, 1.0]])
        ac = (s_inv @ a3 @ s)[:2]
        u = warp_affine(self.u, ac, interp=interp, border=border, border_value=black_c)
        v = warp_affine(self.v, ac, interp=interp, border=border, border_value=black_c)
        return YuvFrame(y, u, v, self.time_s, self.pts, None, self.bit_depth)

    def warp_map(self, map_x: np.ndarray, map_y: np.ndarray, *, interp: str, border: str) -> "YuvFrame":
        """Sample every plane at the luma-grid source map (chroma at its own positions)."""
        y = remap_image(self.y, map_x, map_y, interp=interp, border=border)
        hc, wc = self.u.shape
        # chroma pixel (xc, yc) sits at luma (2 xc + 0.5, 2 yc + 0.5): resize samples the map there
        cx = (cv2.resize(map_x, (wc, hc), interpolation=cv2.INTER_LINEAR) - 0.5) / 2
        cy = (cv2.resize(map_y, (wc, hc), interpolation=cv2.INTER_LINEAR) - 0.5) / 2
        u = remap_image(self.u, cx, cy, interp=interp, border=border)
        v = remap_image(self.v, cx, cy, interp=interp, border=border)
        return self._new(y, u, v)

    def mix(self, fraction: np.ndarray, other: "YuvFrame") -> "YuvFrame":
        """``self + fraction (other - self)`` per plane; ``fraction`` on the luma grid (averaged for chroma)."""
        hc, wc = self.u.shape
        fc = cv2.resize(fraction.astype(np.float32), (wc, hc), interpolation=cv2.INTER_AREA)
        return self._new(mix_images(self.y, other.y, fraction), mix_images(self.u, other.u, fc),
                         mix_images(self.v, other.v, fc))

    def to_rgb(self) -> np.ndarray:
        """8-bit RGB (BT.601), for pictures and tests."""
        if self.bit_depth != 8:
            down = self.bit_depth - 8
            return YuvFrame(self.luma, (self.u >> down).astype(np.uint8), (self.v >> down).astype(np.uint8),
                            self.time_s).to_rgb()
        h, w = self.y.shape
        u = cv2.resize(self.u, (w, h), interpolation=cv2.INTER_LINEAR)
        v = cv2.resize(self.v, (w, h), interpolation=cv2.INTER_LINEAR)
        return _yuv_to_rgb(self.y, u, v)


def _yuv_to_rgb(y, u, v) -> np.ndarray:
    """BT.601 limited-range YUV to RGB (for pictures and tests)."""
    yf = (y.astype(np.float32) - 16) * (255 / 219)
    uf = (u.astype(np.float32) - 128) * (255 / 224)
    vf = (v.astype(np.float32) - 128) * (255 / 224)
    r = yf + 1.402 * vf
    g = yf - 0.344136 * uf - 0.714136 * vf
    b = yf + 1.772 * uf
    return np.clip(np.dstack([r, g, b]) + 0.5, 0, 255).astype(np.uint8)


@dataclass
class RgbFrame:
    """An image-sequence frame (any dtype and channels :func:`rsfix.image.io.read_image` gives)."""

    image: np.ndarray
    time_s: float
    pts: int | None = None
    name: str = ""

    @property
    def luma(self) -> np.ndarray:
        return luma_u8(self.image)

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

    def mix(self, fraction: np.ndarray, other: "RgbFrame") -> "RgbFrame":
        """``self + fraction (other - self)`` per pixel."""
        return RgbFrame(mix_images(self.image, other.image, fraction), self.time_s, self.pts, self.name)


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
