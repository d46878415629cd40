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
outside tests and their blending stay at full resolution.  Conventions: ``docs/conventions.md``.

Two reductions (``DenseSettings.working_filter``): ``"gaussian"`` halves with ``cv2.pyrDown`` (working pixel
``p_w`` centred on full pixel ``s p_w``, ``s = 2**level``); ``"area"`` averages each ``s x s`` block (the frame's
edge replicated up to a whole number of blocks; ``p_w`` centred on ``s p_w + (s - 1) / 2``): sharper, which
DIS's medium preset measures better (``docs/dense-speed.md`` §7).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import cv2
import numpy as np

from ..errors import InputError
from ..image.pyramid import Pyramid
from ..image.sampling import sample_points
from ..options import check_choice
from .settings import WORKING_FILTERS, DenseSettings

__all__ = ["MIN_WORKING_ROWS", "WORKING_FILTERS", "working_level", "working_settings", "WorkingGrid",
           "working_luma"]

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


def working_luma(luma: np.ndarray | Pyramid, level: int, working_filter: str = "gaussian") -> np.ndarray:
    """A frame's 8-bit luma (or its :class:`Pyramid`) halved ``level`` times, contiguous (``working_filter``:
    :data:`WORKING_FILTERS`)."""
    pyr = luma if isinstance(luma, Pyramid) else Pyramid(luma)
    if working_filter == "gaussian" or level == 0:
        return np.ascontiguousarray(pyr.level(level))
    base, s = pyr.base, 2 ** level
    (h, w) = WorkingGrid(base.shape[:2], level).work
    pad_y, pad_x = h * s - base.shape[0], w * s - base.shape[1]
    if pad_y or pad_x:
        base = cv2.copyMakeBorder(base, 0, pad_y, 0, pad_x, cv2.BORDER_REPLICATE)
    return np.ascontiguousarray(cv2.resize(base, (w, h), interpolation=cv2.INTER_AREA))


@dataclass(frozen=True)
class WorkingGrid:
    """A frame's full grid ``full = (H, W)`` and the working grid its flow was measured on, ``level`` halvings
    down with ``working_filter``: working pixel ``p_w`` is centred on full pixel ``s p_w + offset``,
    ``s = 2 ** level`` (:attr:`offset`)."""

    full: tuple[int, int]
    level: int = 0
    working_filter: str = "gaussian"

    def __post_init__(self) -> None:
        check_choice(self.working_filter, WORKING_FILTERS, "working filter")

    @classmethod
    def between(cls, full: tuple[int, ...], work: tuple[int, ...],
                working_filter: str = "gaussian") -> "WorkingGrid":
        """The grid whose halvings lead from ``full`` to ``work``."""
        k, hw, work = 0, (int(full[0]), int(full[1])), (int(work[0]), int(work[1]))
        while hw != work:
            if hw[0] < work[0] or hw[1] < work[1]:
                raise InputError(f"flow measured on a {work[1]}x{work[0]} grid is no halving of the "
                                 f"{full[1]}x{full[0]} frame: measure it with measure_flows")
            k, hw = k + 1, _halved(hw)
        return cls((int(full[0]), int(full[1])), k, working_filter)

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

    @property
    def offset(self) -> float:
        """Where working pixel 0 is centred on the full grid: 0 (``gaussian``), ``(s - 1) / 2`` (``area``)."""
        return 0.0 if self.working_filter == "gaussian" else (self.scale - 1) / 2

    def row_time(self, row_time_s: float) -> float:
        """The time between two working rows."""
        return float(row_time_s) * self.scale

    def row(self, full_row: float) -> float:
        """A full-grid row in working rows."""
        return (float(full_row) - self.offset) / self.scale

    def velocity(self, v) -> np.ndarray | None:
        """A velocity in full px/s in working px/s (None stays None)."""
        return None if v is None else np.asarray(v, np.float32) / np.float32(self.scale)

    def full_velocity(self, v: np.ndarray) -> np.ndarray:
        """A working-grid velocity (..., 2) in full px/s."""
        return v * np.float32(self.scale)

    def upsample(self, map_x: np.ndarray, map_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A working-grid source map as the full grid's: its displacement interpolated (bilinear), in full pixels.

        The source of full pixel ``q`` is ``q + s d((q - offset) / s)``, ``d`` the working map minus its own pixel;
        beyond the outer working pixels ``d`` is held.
        """
        if not self.level:
            return map_x, map_y
        (h, w), (H, W), s, o = self.work, self.full, np.float32(self.scale), self.offset
        to_full = np.array([[1 / s, 0, -o / s], [0, 1 / s, -o / s]], np.float64)  # full pixel -> working pixel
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
        (h, w), s, o = self.work, np.float32(self.scale), np.float32(self.offset)
        xs, ys = (x - o) / s, (y - o) / s
        dx = sample_points((map_x - np.arange(w, dtype=np.float32)) * s, xs, ys, border="replicate")
        dy = sample_points((map_y - np.arange(h, dtype=np.float32)[:, None]) * s, xs, ys, border="replicate")
        return x + dx, y + dy
