"""The dense model's working resolution: flow, velocity and trajectories on a reduced copy, maps at full size.

The velocity field of rolling-shutter motion is smooth over most of a frame, and DIS measures it on a
coarse grid anyway (its presets stop at a quarter or half of the input's resolution and upsample the
result).  So flow is measured on the frame's luma halved ``k`` times (the widest
:class:`~rsfix.image.pyramid.Pyramid` level at most ``DenseSettings.working_width`` wide), with DIS's
finest scale lowered by ``k`` so that its own grid stays where it was; the velocity field, the
forward-backward check and fill and the trajectories follow on that grid, in its own units
(:func:`working_settings`: px and px/s of the working grid, the row time of a working row).  The
source maps are solved there too, and only their *displacements* (map minus pixel: as smooth as
the velocity) are upsampled to the full grid (:meth:`WorkingGrid.upsample`); sampling, the views'
outside tests and their blending stay at full resolution.  Conventions: ``docs/conventions.md``
(a working pixel ``p_w`` is centred on full pixel ``2**level p_w``, as ``cv2.pyrDown`` places it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import cv2
import numpy as np

from ..errors import InputError
from ..image.pyramid import Pyramid
from ..image.sampling import sample_points
from .settings import DenseSettings

__all__ = ["MIN_WORKING_ROWS", "working_level", "working_settings", "WorkingGrid", "working_luma"]

#: A frame is not reduced below this many rows (nor below the working width).
MIN_WORKING_ROWS = 64


def _halved(shape: tuple[int, ...]) -> tuple[int, int]:
    return (shape[0] + 1) // 2, (shape[1] + 1) // 2  # cv2.pyrDown's size


def working_level(shape: tuple[int, ...], width: int | None, min_width: int | None = None) -> int:
    """How many halvings (``cv2.pyrDown`` sizes) bring a frame of ``shape`` to at most ``width`` wide; a frame
    that needs none is still halved once where its half is at least ``min_width`` wide.

    None: 0 (full resolution); never below :data:`MIN_WORKING_ROWS` rows.
    """
    k, hw = 0, tuple(shape[:2])
    while width is not None and hw[1] > width and _halved(hw)[0] >= MIN_WORKING_ROWS:
        k, hw = k + 1, _halved(hw)
    if k == 0 and width is not None and min_width is not None and _halved(hw)[1] >= min_width \
            and _halved(hw)[0] >= MIN_WORKING_ROWS:
        k = 1
    return k


@lru_cache(maxsize=None)
def _preset_finest_scale(preset: int) -> int:
    return int(cv2.DISOpticalFlow_create(preset).getFinestScale())


def working_settings(s: DenseSettings, level: int) -> DenseSettings:
    """``s`` for the frame halved ``level`` times: lengths in working pixels, DIS's finest grid kept.

    The forward-backward tolerance, the fill's sigma and the fusion window are stated in full-resolution
    pixels; DIS's finest scale drops by ``level`` (not below 0), so its grid is the full-resolution one's
    as long as the preset stopped that many halvings short of the input.
    """
    if level == 0:
        return s
    k = 2.0 ** level
    finest = s.flow.finest_scale if s.flow.finest_scale is not None else _preset_finest_scale(s.flow.preset)
    window = max(3, int(round(s.flow.fusion_window_px / k)) | 1)
    flow = replace(s.flow, finest_scale=max(0, finest - level), fusion_window_px=window)
    return replace(s, flow=flow, fb_tolerance_px=s.fb_tolerance_px / k, fill_sigma_px=max(1.0, s.fill_sigma_px / k))


def working_luma(luma: np.ndarray | Pyramid, level: int) -> np.ndarray:
    """A frame's 8-bit luma (or its :class:`Pyramid`) halved ``level`` times, contiguous."""
    pyr = luma if isinstance(luma, Pyramid) else Pyramid(luma)
    return np.ascontiguousarray(pyr.level(level))


@dataclass(frozen=True)
class WorkingGrid:
    """A frame's full grid ``full = (H, W)`` and the working grid its flow was measured on, ``level`` halvings
    down.  As in ``cv2.pyrDown``, working pixel ``p_w`` is centred on full pixel ``s p_w``, ``s = 2 ** level``."""

    full: tuple[int, int]
    level: int = 0

    @classmethod
    def between(cls, full: tuple[int, ...], work: tuple[int, ...]) -> "WorkingGrid":
        """The grid whose halvings lead from ``full`` to ``work``."""
        k, hw, work = 0, (int(full[0]), int(full[1])), (int(work[0]), int(work[1]))
        while hw != work:
            if hw[0] < work[0] or hw[1] < work[1]:
                raise InputError(f"flow measured on a {work[1]}x{work[0]} grid is no halving of the "
                                 f"{full[1]}x{full[0]} frame: measure it with measure_flows")
            k, hw = k + 1, _halved(hw)
        return cls((int(full[0]), int(full[1])), k)

    @property
    def work(self) -> tuple[int, int]:
        hw = self.full
        for _ in range(self.level):
            hw = _halved(hw)
        return hw

    @property
    def scale(self) -> float:
        """Full pixels per working pixel."""
        return float(2 ** self.level)

    def row_time(self, row_time_s: float) -> float:
        """The time between two working rows."""
        return float(row_time_s) * self.scale

    def row(self, full_row: float) -> float:
        """A full-grid row in working rows."""
        return float(full_row) / self.scale

    def velocity(self, v) -> np.ndarray | None:
        """A velocity in full px/s in working px/s (None stays None)."""
        return None if v is None else np.asarray(v, np.float32) / np.float32(self.scale)

    def full_velocity(self, v: np.ndarray) -> np.ndarray:
        """A working-grid velocity (..., 2) in full px/s."""
        return v * np.float32(self.scale)

    def upsample(self, map_x: np.ndarray, map_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A working-grid source map as the full grid's: its displacement interpolated (bilinear), in full pixels.

        The source of full pixel ``q`` is ``q + s d(q / s)``, ``d`` the working map minus its own pixel; beyond
        the outer working pixels ``d`` is held.
        """
        if not self.level:
            return map_x, map_y
        (h, w), (H, W), s = self.work, self.full, np.float32(self.scale)
        to_full = np.array([[1 / s, 0, 0], [0, 1 / s, 0]], np.float64)  # full pixel -> working pixel
        out = []
        # each coordinate on its own: contiguous arrays all the way (interpolated, then the pixel added in place)
        for m, own in ((map_x, np.arange(w, dtype=np.float32)), (map_y, np.arange(h, dtype=np.float32)[:, None])):
            d = cv2.warpAffine((m - own) * s, to_full, (W, H), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_REPLICATE)
            out.append(d)
        out[0] += np.arange(W, dtype=np.float32)
        out[1] += np.arange(H, dtype=np.float32)[:, None]
        return out[0], out[1]

    def upsample_points(self, map_x: np.ndarray, map_y: np.ndarray, x: np.ndarray,
                        y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`upsample`'s map at full-grid points ``(x, y)`` (1-D; between pixels: its bilinear value), at the
        cost of the points alone."""
        x, y = np.asarray(x, np.float32), np.asarray(y, np.float32)
        if not self.level:
            return (sample_points(map_x, x, y, border="replicate"), sample_points(map_y, x, y, border="replicate"))
        (h, w), s = self.work, np.float32(self.scale)
        xs, ys = x / s, y / s
        dx = sample_points((map_x - np.arange(w, dtype=np.float32)) * s, xs, ys, border="replicate")
        dy = sample_points((map_y - np.arange(h, dtype=np.float32)[:, None]) * s, xs, ys, border="replicate")
        return x + dx, y + dy
