"""Every row at its own instant, along a camera orientation (the gyro's): the per-pixel map of a turning camera.

Output pixel p shows the ray ``d = K^-1 p`` (through the lens's undistortion where there is one) of the camera at
the output's orientation ``R_out`` (the anchor instant's, or a smoothed path's for stabilisation).  Row ``y'`` of
the input was read at ``t_0 + y' tau`` with orientation ``R(t_0 + y' tau)``, and saw that ray at
``K R(t)^T R_out d``; the row that reads it is found as a fixed point (a few steps: each moves it by the image
motion over the change of read time, ``|v_y| tau`` times the last).  This is the exact correction of a camera
that only turns, as :class:`rsfix.sim.rotating.RotatingCamera` renders it; the rotation field of
:mod:`rsfix.rs.rotation` is its first-order form for one rate per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lens import Lens
from .rotation import grid_maps

__all__ = ["Optics", "OrientedRows", "oriented_rows", "ROW_MARGIN"]

#: Rows beyond the frame (as a share of its height) whose read instants are tabled: a fixed point may pass them.
ROW_MARGIN = 0.5
#: Projections per pixel: two fixed-point steps, Aitken's extrapolation, and the rest plain steps (at 1080p with
#: 40 deg/s shake through an 82-degree lens, three are within 0.01 px of the converged map; plain steps alone: 0.4
#: px after two, 0.035 after three).
STEPS = 3
#: The map is computed every this many output pixels and interpolated (0.015 px from every pixel's at 1080p).
GRID_STEP_PX = 16


@dataclass(frozen=True)
class Optics:
    """The lens a frame is seen through: the pinhole's ``focal_px`` (the lens's fx with a ``lens``) about
    ``centre`` (the principal point); a fisheye ``lens`` undistorts pixels to its pinhole before they turn and
    distorts them after (unless ``rectilinear``: a pinhole's output)."""

    focal_px: float
    centre: tuple[float, float]
    lens: Lens | None = None
    rectilinear: bool = False


@dataclass(frozen=True)
class OrientedRows:
    """The map of one frame (module docstring).

    Attributes
    ----------
    table : ndarray (M, 3, 3)
        ``R(t_0 + r tau)^T R_out`` at rows ``first_row + k`` (k = 0 .. M-1): the turn from the output's view to
        each row's.
    first_row : float
    optics : Optics
    """

    table: np.ndarray
    first_row: float
    optics: Optics

    def _turn_at(self, row: np.ndarray) -> np.ndarray:
        """The table's turn at (fractional) rows, linearly interpolated: (..., 3, 3)."""
        u = np.clip(np.nan_to_num(row - self.first_row, nan=0.0), 0, len(self.table) - 1.000001)
        i = np.floor(u).astype(int)
        w = (u - i)[..., None, None]
        return (1 - w) * self.table[i] + w * self.table[i + 1]

    def source_points(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The input pixel each output pixel ``(x, y)`` is sampled from."""
        o = self.optics
        (cx, cy), f = o.centre, o.focal_px
        xu, yu = (x, y) if o.lens is None or o.rectilinear else o.lens.undistort(x, y)
        ray = np.stack([(xu - cx) / f, (yu - cy) / f, np.ones_like(xu, dtype=np.float64)], -1)
        def read_at(row):
            c = np.einsum("...ij,...j->...i", self._turn_at(row), ray)
            z = np.where(c[..., 2] > 1e-6, c[..., 2], np.nan)
            qx, qy = cx + f * c[..., 0] / z, cy + f * c[..., 1] / z
            return (qx, qy) if o.lens is None else o.lens.distort(qx, qy)

        r0 = np.asarray(y, np.float64)
        r1 = read_at(r0)[1]
        r2 = read_at(r1)[1]
        bend = r2 - 2 * r1 + r0  # Aitken's step: the fixed point of a steady contraction from three of its points
        safe = np.abs(bend) > 1e-9
        row = np.where(safe, r0 - (r1 - r0) ** 2 / np.where(safe, bend, 1.0), r2)
        for _ in range(STEPS - 3):
            row = read_at(row)[1]
        return read_at(row)

    def plane_maps(self, shape: tuple[int, int], subsampling=(1, 1), framing=None) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`rsfix.rs.rotation.RotationMotion.plane_maps`."""
        return grid_maps(self.source_points, shape, subsampling, framing, GRID_STEP_PX)


def oriented_rows(orientation, frame_time_s: float, row_time_s: float, rows: int, output,
                  optics: Optics) -> OrientedRows:
    """The map of the frame first read at ``frame_time_s`` (video clock) with ``rows`` rows read ``row_time_s``
    apart, along ``orientation`` (:class:`rsfix.path.orientation.CameraOrientation`); ``output``: the output's
    orientation (3 x 3, e.g. ``orientation.rotations([anchor instant])[0]``), or a path of them (a
    ``CameraOrientation``) whose own orientation at each row's instant is taken: each row is then turned to that
    path, not to one view (:mod:`rsfix.video.fused` derotates to the gyro's smooth path)."""
    margin = int(np.ceil(ROW_MARGIN * rows))
    r = np.arange(-margin, rows + margin, dtype=np.float64)
    t = frame_time_s + r * row_time_s
    turns = orientation.rotations(t)
    if hasattr(output, "rotations"):
        table = np.einsum("nji,njk->nik", turns, output.rotations(t))  # R(t)^T S(t), row by row
    else:
        table = np.einsum("nji,jk->nik", turns, np.asarray(output, np.float64))  # R(t)^T R_out
    return OrientedRows(table, float(-margin), optics)
