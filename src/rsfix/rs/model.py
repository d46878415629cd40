"""Rolling-shutter distortion model: velocity and row timing -> affine map.

Convention (``docs/conventions.md``): row r of a frame is read at
``t = r * tau`` after the frame starts; the corrected image shows the scene
at the *anchor* instant, when row ``a`` is read.  Content moves at a
constant image velocity ``v = (v_x, v_y)`` in pixels per second.

A point at global-shutter position (x, y) at the anchor instant is read at
the row y' where it is when that row is read:
``y' = y + v_y * tau * (y' - a)``, so

    y' - a = (y - a) / (1 - v_y tau),     x' = x + v_x tau (y' - a).

Both are affine in (x, y): with ``s = 1 / (1 - v_y tau)`` and
``k = v_x tau s``

    [x']   [1  k  -k a     ] [x]
    [y'] = [0  s  a (1 - s)] [y]
                             [1]

which maps a pixel of the corrected image to the distorted (input) pixel it
is sampled from (PTransform's inverse map).

Relation to the paper's Eq. (10).  The paper anchors at the top row (a = 0)
and writes the map with ``a22 = (N + d_y,max) / N`` and a shear term, where
over the N rows of the effective area the content moves
``d_x,max = v_x N tau`` and ``d_y,max = v_y N tau``.  Its Eq. (10) prints the
shear as ``cot(theta)``, but its own Fig. 3 draws the distorted area as a
parallelogram N + d_y,max tall whose side leans by d_x,max, i.e.
``tan(theta) = d_x,max / (N + d_y,max)``; we use that (``cot`` would be the
reciprocal, a shear of hundreds for small motion).  Both entries are first
order in ``v tau``: the exact ``s = 1 / (1 - v_y tau)`` is
``1 + v_y tau + (v_y tau)^2 + ...`` while the paper's is ``1 + v_y tau``, and
the exact shear is ``v_x tau / (1 - v_y tau)`` where the paper's is
``v_x tau / (1 + v_y tau)``.  :meth:`RollingShutterModel.paper_affine` gives
the paper's matrix for reproducing it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..options import ANCHORS
from ..timing import SensorTiming

__all__ = ["anchor_row", "RollingShutterModel", "accelerating_source_map", "row_source_map", "RowMap", "row_map",
           "accelerating_row_map"]


def anchor_row(timing: SensorTiming, anchor: str | float = "middle") -> float:
    """Row whose read-out instant the corrected image shows.

    ``"middle"``: row ``(H - 1) / 2`` (default; halves the largest
    displacement); ``"top"``: row 0 (the paper's choice); a number: that row.
    """
    if isinstance(anchor, str):
        if anchor == "middle":
            return (timing.rows - 1) / 2.0
        if anchor == "top":
            return 0.0
        raise InputError(f"unknown anchor {anchor!r}: use one of {', '.join(ANCHORS)} or a row number")
    try:
        a = float(anchor)
    except (TypeError, ValueError):
        a = float("nan")
    if not 0.0 <= a <= timing.rows - 1:
        raise InputError(f"anchor {anchor!r}: use one of {', '.join(ANCHORS)} or a row number in 0..{timing.rows - 1}")
    return a


@dataclass(frozen=True)
class RollingShutterModel:
    """Affine rolling-shutter model of one frame.

    Parameters
    ----------
    vx_px_s, vy_px_s : float
        Image velocity of the content, pixels per second.
    row_time_s : float
        tau, seconds per row.
    anchor_row : float
        Row a whose read-out instant is shown.
    """

    vx_px_s: float
    vy_px_s: float
    row_time_s: float
    anchor_row: float

    def __post_init__(self) -> None:
        if self.vy_px_s * self.row_time_s >= 1.0:
            raise InputError(
                f"v_y = {self.vy_px_s:g} px/s moves content at least one row per row time "
                f"({self.row_time_s:g} s): no rolling-shutter image can show it"
            )

    @property
    def scale_y(self) -> float:
        """``s = 1 / (1 - v_y tau)``."""
        return 1.0 / (1.0 - self.vy_px_s * self.row_time_s)

    @property
    def shear(self) -> float:
        """``k = v_x tau s``: horizontal shift per corrected row."""
        return self.vx_px_s * self.row_time_s * self.scale_y

    def affine(self) -> np.ndarray:
        """The exact 2 x 3 map from corrected pixel (x, y, 1) to input pixel (x', y')."""
        s, k, a = self.scale_y, self.shear, self.anchor_row
        return np.array([[1.0, k, -k * a], [0.0, s, a * (1.0 - s)]])

    def paper_affine(self, rows: int) -> np.ndarray:
        """The paper's first-order matrix (Eq. 10, top anchor) for an N-row area."""
        n = float(rows)
        dx_max = self.vx_px_s * n * self.row_time_s
        dy_max = self.vy_px_s * n * self.row_time_s
        tan_theta = dx_max / (n + dy_max)
        return np.array([[1.0, tan_theta, 0.0], [0.0, (n + dy_max) / n, 0.0]])

    def distort_points(self, xy: np.ndarray) -> np.ndarray:
        """Where points at global-shutter positions ``xy`` (N, 2) appear in the distorted frame."""
        xy = np.asarray(xy, dtype=np.float64)
        m = self.affine()
        return xy @ m[:, :2].T + m[:, 2]


def _accelerating_moved(velocity_px_s, acceleration_px_s2, timing: SensorTiming, anchor_row: float,
                        velocity_row: float):
    tau = float(timing.row_time_s)
    (vx, vy), (ax, ay) = (tuple(float(c) for c in velocity_px_s), tuple(float(c) for c in acceleration_px_s2))
    a = float(anchor_row)
    tv = (a - float(velocity_row)) * tau

    def moved(y):
        t = (y - a) * tau
        return tuple(v * t + 0.5 * acc * ((t + tv) ** 2 - tv ** 2) for v, acc in ((vx, ax), (vy, ay)))

    return moved


def accelerating_row_map(velocity_px_s, acceleration_px_s2, timing: SensorTiming, anchor_row: float, *,
                         velocity_row: float) -> "RowMap":
    """:func:`accelerating_source_map` as a :class:`RowMap` (no full-size maps until a plane is sampled)."""
    return row_map(_accelerating_moved(velocity_px_s, acceleration_px_s2, timing, anchor_row, velocity_row),
                   timing.rows)


def accelerating_source_map(velocity_px_s, acceleration_px_s2, timing: SensorTiming, anchor_row: float, *,
                            velocity_row: float, iterations: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Source map of the global model when the velocity changes linearly in time (video).

    The content moves with ``v(t) = v + acc (t - t_v)``, ``t_v`` the instant row ``velocity_row`` is
    read (where the velocity was measured).  Between the anchor's instant and row r's, it moves by
    ``D(r) = v T + acc ((T + T_v)^2 - T_v^2) / 2`` with ``T = (r - a) tau`` and
    ``T_v = (a - velocity_row) tau``.  The corrected pixel (x, y) is read at the row y' solving
    ``y' = y + D_y(y')`` (fixed-point iteration; it contracts by ``|v_y(t)| tau < 1``) and at
    ``x' = x + D_x(y')``: one source row and one horizontal shift per output row.  With
    ``acc = 0`` this is :meth:`RollingShutterModel.affine` exactly.

    Returns
    -------
    (map_x, map_y) : ndarray of shape (H, W), float32
        For :func:`rsfix.image.sampling.remap_image`.
    """
    moved = _accelerating_moved(velocity_px_s, acceleration_px_s2, timing, anchor_row, velocity_row)
    return row_source_map(moved, timing.rows, timing.cols, iterations=iterations)


def row_source_map(moved, rows: int, cols: int, *, iterations: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Source map of a motion that shifts whole rows: ``moved(y) -> (D_x, D_y)`` (arrays over rows y) is how
    far the content moved between the anchor's instant and the instant row y is read.

    The corrected pixel (x, y) is read at the row y' solving ``y' = y + D_y(y')`` (fixed-point
    iteration; it contracts while the content moves less than a row per row read) and at
    ``x' = x + D_x(y')``: one source row and one horizontal shift per output row.
    """
    return row_map(moved, rows, iterations=iterations).plane_maps((rows, cols))


@dataclass(frozen=True)
class RowMap:
    """A source map that shifts whole rows, by row: output row y samples source row ``source_row[y]`` at
    ``x + shift_x[y]`` (:func:`row_source_map` without the full-size arrays).  :meth:`plane_maps` builds
    the map of any plane (chroma at its own size) under a zoom and shift, straight from the rows."""

    source_row: np.ndarray
    shift_x: np.ndarray

    def _at(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Source row and shift at fractional corrected ``rows``; outside the frame's rows the rows continue at
        the edge's rate (the border then decides) and the shift stays the edge's."""
        n = len(self.source_row)
        return _rows_at(self.source_row, rows), np.interp(rows, np.arange(n), self.shift_x)

    def source_points(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The input pixel each corrected pixel ``(x, y)`` is sampled from."""
        src, dx = self._at(y)
        return x + dx, src

    def plane_maps(self, shape: tuple[int, int], subsampling=(1, 1), framing=None) -> tuple[np.ndarray, np.ndarray]:
        """``(map_x, map_y)`` float32 for a plane of ``shape`` (rows, cols) with ``subsampling`` (sx, sy) of the
        luma grid; ``framing`` (3 x 3: output pixel -> corrected image, a zoom and a shift, or with a turn)
        applied first."""
        h, w = shape
        sx, sy = subsampling
        f = np.eye(3) if framing is None else np.asarray(framing, np.float64)
        if f[0, 1] != 0.0 or f[1, 0] != 0.0:  # a stabilising turn: not rows any more
            from .rotation import grid_maps

            return grid_maps(self.source_points, shape, subsampling, f)
        s, cx, cy = f[0, 0], f[0, 2], f[1, 2]
        # the plane's row yc sits at luma row sy yc + (sy - 1) / 2; the corrected image's row there:
        rows = s * (sy * np.arange(h) + (sy - 1) / 2) + cy
        src, dx = self._at(rows)
        map_y = np.empty((h, w), np.float32)
        map_y[:] = ((src - (sy - 1) / 2) / sy).astype(np.float32)[:, None]
        # x: luma x = s (sx xc + (sx - 1) / 2) + cx + dx, in the plane's pixels
        xs = np.arange(w, dtype=np.float32) * np.float32(s)
        offset = ((s * (sx - 1) / 2 + cx + dx - (sx - 1) / 2) / sx).astype(np.float32)
        return xs[None, :] + offset[:, None], map_y

    def plane_strips(self, shape: tuple[int, int], subsampling=(1, 1), framing=None, *, tolerance_px: float = 0.01,
                     max_rows: int = 32) -> list[tuple[int, int, np.ndarray]] | None:
        """The map of :meth:`plane_maps` as bands of rows ``(y0, y1, M)``, each an affine ``M`` (2 x 3: a band's
        output pixel ``(x, y - y0)`` -> its source in the plane) within ``tolerance_px`` of the rows' own map
        (bands of up to ``max_rows``, halved where the rows bend more; a single row is exact).  One
        ``warpAffine`` a band needs no full-size map (:func:`rsfix.image.sampling.warp_strips`).  None with a
        stabilising turn."""
        h, w = shape
        sx, sy = subsampling
        f = np.eye(3) if framing is None else np.asarray(framing, np.float64)
        if f[0, 1] != 0.0 or f[1, 0] != 0.0:
            return None
        s, cx, cy = f[0, 0], f[0, 2], f[1, 2]
        src, dx = self._at(s * (sy * np.arange(h) + (sy - 1) / 2) + cy)
        src = (src - (sy - 1) / 2) / sy
        off = (s * (sx - 1) / 2 + cx + dx - (sx - 1) / 2) / sx
        out: list[tuple[int, int, np.ndarray]] = []

        def band(y0: int, y1: int) -> None:
            n = y1 - y0
            ks, kx = ((src[y1 - 1] - src[y0]) / (n - 1), (off[y1 - 1] - off[y0]) / (n - 1)) if n > 1 else (0.0, 0.0)
            t = np.arange(n)
            bent = max(np.abs(src[y0:y1] - src[y0] - ks * t).max(), np.abs(off[y0:y1] - off[y0] - kx * t).max())
            if n > 1 and bent > tolerance_px:
                band(y0, y0 + n // 2)
                band(y0 + n // 2, y1)
            else:
                out.append((y0, y1, np.array([[s, kx, off[y0]], [0.0, ks, src[y0]]])))

        for y0 in range(0, h, max_rows):
            band(y0, min(h, y0 + max_rows))
        return out


def _rows_at(values: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``values`` (one per row) at fractional ``rows``, continued linearly past the ends."""
    n = len(values)
    out = np.interp(rows, np.arange(n), values)
    lo, hi = rows < 0, rows > n - 1
    out = np.where(lo, values[0] + rows * (values[1] - values[0]), out)
    return np.where(hi, values[-1] + (rows - n + 1) * (values[-1] - values[-2]), out)


def row_map(moved, rows: int, *, iterations: int = 40) -> RowMap:
    """:class:`RowMap` of a motion that shifts whole rows (the fixed point of :func:`row_source_map`)."""
    q = np.arange(rows, dtype=np.float64)
    y = q.copy()
    for _ in range(iterations):
        y = q + moved(y)[1]
    return RowMap(y, np.asarray(moved(y)[0], np.float64))
