"""Framing of the output: the sensor's scan direction and a zoom that hides undefined borders.

Frames are turned so that their readout lines are rows read top to bottom
(``docs/conventions.md``), corrected, and turned back.  A zoom ``z`` about the
centre maps an output pixel q to ``c + (q - c) / z`` of the corrected image;
:func:`auto_zoom` finds the smallest that keeps every output pixel sampled from
inside the input, for every frame's affine map.
"""

from __future__ import annotations

from typing import Callable

import cv2
import numpy as np

from ..image.sampling import pixel_grid
from ..options import SCANS, check_choice

__all__ = ["to_scan", "from_scan", "zoom_matrix", "zoom_grid", "zoom_maps", "auto_zoom", "shift_matrix", "turn_matrix",
           "Framing"]


def to_scan(scan: str) -> Callable[[np.ndarray], np.ndarray]:
    """The function that turns a stored frame so that its readout lines are rows read top to bottom."""
    check_choice(scan, SCANS, "scan direction")
    return {"top-to-bottom": lambda a: a,
            "bottom-to-top": lambda a: np.ascontiguousarray(a[::-1]),
            "left-to-right": lambda a: np.ascontiguousarray(np.swapaxes(a, 0, 1)),
            "right-to-left": lambda a: np.ascontiguousarray(np.swapaxes(a[:, ::-1], 0, 1))}[scan]


def from_scan(scan: str) -> Callable[[np.ndarray], np.ndarray]:
    """The inverse of :func:`to_scan`."""
    check_choice(scan, SCANS, "scan direction")
    return {"top-to-bottom": lambda a: a,
            "bottom-to-top": lambda a: np.ascontiguousarray(a[::-1]),
            "left-to-right": lambda a: np.ascontiguousarray(np.swapaxes(a, 0, 1)),
            "right-to-left": lambda a: np.ascontiguousarray(np.swapaxes(a, 0, 1)[:, ::-1])}[scan]


def zoom_grid(zoom: float, width: int, height: int):
    """``(x, y)`` float32 grids: where each output pixel lies in the corrected image (for remapping maps)."""
    m = zoom_matrix(zoom, width, height)
    gx, gy = pixel_grid(height, width)
    return (m[0, 0] * gx + m[0, 2]).astype(np.float32), (m[1, 1] * gy + m[1, 2]).astype(np.float32)


def shift_matrix(shift_px) -> np.ndarray:
    """3 x 3 map from an output pixel x to the corrected image's ``x + shift`` (stabilisation)."""
    return np.array([[1.0, 0.0, float(shift_px[0])], [0.0, 1.0, float(shift_px[1])], [0.0, 0.0, 1.0]])


def turn_matrix(angle_rad: float, width: int, height: int) -> np.ndarray:
    """3 x 3 map from an output pixel p to the corrected image's ``c + R (p - c)`` about the centre c, with
    ``R = [[cos, sin], [-sin, cos]]`` of ``angle_rad`` (the content's roll, ``docs/conventions.md``)."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    co, si = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[co, si, cx - co * cx - si * cy], [-si, co, cy + si * cx - co * cy], [0.0, 0.0, 1.0]])


class Framing:
    """Where each output pixel of frame k lies in its corrected image: a fixed zoom about the centre, then
    the frame's stabilising turn about the centre (``turns_rad`` (K,), or None) and shift (``shifts_px``
    (K, 2), or None)."""

    def __init__(self, zoom: float, width: int, height: int, shifts_px=None, turns_rad=None) -> None:
        self.zoom, self.width, self.height = float(zoom), int(width), int(height)
        self.shifts = None if shifts_px is None else np.asarray(shifts_px, np.float64)
        self.turns = None if turns_rad is None else np.asarray(turns_rad, np.float64)
        self._zoomed = zoom_grid(zoom, width, height) if zoom != 1.0 else None

    def shift(self, index: int) -> np.ndarray:
        if self.shifts is None or index >= len(self.shifts):
            return np.zeros(2)
        return self.shifts[index]

    def turn(self, index: int) -> float:
        if self.turns is None or index >= len(self.turns):
            return 0.0
        return float(self.turns[index])

    def motion_matrix(self, index: int) -> np.ndarray:
        """The stabilising motion alone (no zoom): output pixel -> corrected image."""
        m = shift_matrix(self.shift(index))
        a = self.turn(index)
        return m if a == 0.0 else m @ turn_matrix(a, self.width, self.height)

    def matrix(self, index: int) -> np.ndarray:
        """For an affine warp: output pixel -> corrected image."""
        return self.motion_matrix(index) @ zoom_matrix(self.zoom, self.width, self.height)

    def grid(self, index: int):
        """For remapping per-pixel maps (:func:`zoom_maps`); None where nothing moves."""
        c = self.shift(index)
        if self.turn(index) != 0.0:
            m = self.matrix(index)
            gx, gy = pixel_grid(self.height, self.width)
            return ((m[0, 0] * gx + m[0, 1] * gy + m[0, 2]).astype(np.float32),
                    (m[1, 0] * gx + m[1, 1] * gy + m[1, 2]).astype(np.float32))
        if not c.any():
            return self._zoomed
        if self._zoomed is None:
            gx, gy = pixel_grid(self.height, self.width)
            return (gx + np.float32(c[0])).astype(np.float32), (gy + np.float32(c[1])).astype(np.float32)
        return self._zoomed[0] + np.float32(c[0]), self._zoomed[1] + np.float32(c[1])


def zoom_maps(maps, grid):
    """Source maps ``[(map_x, map_y), ...]`` sampled at a :func:`zoom_grid` (None: unchanged)."""
    if grid is None:
        return list(maps)
    return [tuple(cv2.remap(m, *grid, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for m in pair)
            for pair in maps]


def zoom_matrix(zoom: float, width: int, height: int) -> np.ndarray:
    """3 x 3 map from an output pixel to the corrected image, zooming by ``zoom`` about the centre."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    s = 1.0 / zoom
    return np.array([[s, 0.0, cx * (1 - s)], [0.0, s, cy * (1 - s)], [0.0, 0.0, 1.0]])


def _inside(affine, zoom: float, width: int, height: int) -> bool:
    """``affine`` (2 x 3 or 3 x 3), or a function ``(x, y) -> (x', y')`` of output pixels, samples only inside
    the input at ``zoom`` (checked at the corners, and for a function along the edges too)."""
    if callable(affine):
        n = 9
        xs, ys = np.linspace(0, width - 1, n), np.linspace(0, height - 1, n)
        edge = np.concatenate([np.column_stack([xs, np.zeros(n)]), np.column_stack([xs, np.full(n, height - 1.0)]),
                               np.column_stack([np.zeros(n), ys]), np.column_stack([np.full(n, width - 1.0), ys])])
        z = zoom_matrix(zoom, width, height)
        p = np.column_stack(affine(z[0, 0] * edge[:, 0] + z[0, 2], z[1, 1] * edge[:, 1] + z[1, 2]))
    else:
        m = affine @ zoom_matrix(zoom, width, height)
        corners = np.array([[0, 0, 1], [width - 1, 0, 1], [0, height - 1, 1], [width - 1, height - 1, 1]], float)
        p = corners @ m.T
    eps = 1e-6
    return bool((p[:, 0] >= -eps).all() and (p[:, 0] <= width - 1 + eps).all()
                and (p[:, 1] >= -eps).all() and (p[:, 1] <= height - 1 + eps).all())


def auto_zoom(affines, width: int, height: int, *, max_zoom: float = 4.0) -> float:
    """Smallest zoom >= 1 for which every frame's corrected output samples only inside the input (``affines``:
    per frame, the map from a corrected pixel to the input's, as a matrix or a function, :func:`_inside`)."""
    z = 1.0
    for a in affines:
        if _inside(a, z, width, height):
            continue
        lo, hi = z, max_zoom
        if not _inside(a, hi, width, height):
            return max_zoom
        for _ in range(40):
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if _inside(a, mid, width, height) else (mid, hi)
        z = hi
    return z
