"""The dense model's maps: where each corrected pixel is sampled in the frame and in its neighbours.

At the anchor instant (row a being read) a point seen at p1 (row r1) was at
``p1 - v(p1) (r1 - a) tau``, so the corrected image C satisfies ``C(p1 + s(p1)) = I(p1)``
with ``s(p) = -v(p) (y - a) tau``.  Realised as an inverse map: for every output pixel q the
source p1 solves ``p1 = q - s(p1)``; a few fixed-point iterations from ``p1 = q`` converge
(they contract by ``tau (y - a) |grad v|``), then the image is sampled once.  With a constant
flow this is the global model's affine map exactly (the tests check it).

A neighbour ``dt`` away sees the same scene point where its own flow (its constant velocity,
continued beyond the frame's edges) takes p1 (:func:`neighbour_maps`); placing both neighbours
with their mean velocity instead misplaces the views when the motion changes between the pairs.
Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..image.sampling import pixel_grid, sample_points
from ..options import Trajectory, check_choice
from ..stabilize.framing import zoom_maps
from .choice import MotionFit, fit_one_motion, seen_by_all, uniform_field
from .settings import dense_settings
from .trajectories import accelerating_velocity, both_sides, rigid_change
from .velocity import VelocityField, velocity_from_flows
from .working import WorkingGrid, working_luma, working_settings

__all__ = ["dense_source_map", "neighbour_velocities", "neighbour_maps", "DenseMaps", "LazyMap", "dense_maps"]


def dense_source_map(velocity: np.ndarray, row_time_s: float, anchor_row: float, *,
                     iterations: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """``(map_x, map_y)``: for each corrected pixel q, the input pixel p1 solving ``p1 = q - s(p1)``."""
    h, w = velocity.shape[:2]
    gx, gy = pixel_grid(h, w)
    vel = np.ascontiguousarray(velocity, dtype=np.float32)
    tau, a = np.float32(row_time_s), np.float32(anchor_row)
    px, py = gx, gy
    for i in range(iterations):
        # s(p) = -v(p) (p_y - a) tau: the velocity is sampled at p (the border replicated), the row factor is
        # exact, so beyond the frame's edge rows the map continues the model instead of freezing; the first
        # step starts at the pixels themselves, where the sample is the field as it is
        v = vel if i == 0 else cv2.remap(vel, px, py, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        k = (py - a) * tau
        px, py = gx + v[..., 0] * k, gy + v[..., 1] * k
    return (px, py) if iterations else (gx.copy(), gy.copy())


def neighbour_velocities(constants, velocity: np.ndarray) -> list[np.ndarray]:
    """Each neighbour's own constant velocity, ``velocity`` where that is not finite."""
    return [np.where(np.isfinite(vk), vk, velocity).astype(np.float32, copy=False) for vk in constants]


def neighbour_maps(velocity, map_x: np.ndarray, map_y: np.ndarray, dts,
                   row_time_s: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each neighbour ``dt`` in ``dts``, where each corrected pixel's scene point appears in it.

    ``velocity`` is a constant-velocity field on the input grid, or one per neighbour
    (:func:`neighbour_velocities`), and ``(map_x, map_y)`` the corrected image's source map
    (:func:`dense_source_map`).  The point is at the source p1 (row y1) in the frame, and at the
    time of its row in the neighbour it has moved on with the velocity at p1:
    ``y_n = (y1 + v_y (dt - y1 tau)) / (1 - v_y tau)``, ``x_n = x1 + v_x (dt + (y_n - y1) tau)``,
    which is the flow the velocity came from, continued beyond the frame's edges.  This holds
    whatever trajectory the own map used.
    """
    h, w = map_x.shape
    fields = velocity if isinstance(velocity, (list, tuple)) else [velocity] * len(dts)
    tau = float(row_time_s)
    sx, sy = np.clip(map_x, 0, w - 1), np.clip(map_y, 0, h - 1)
    out = []
    for field, dt in zip(fields, dts):
        v = cv2.remap(field, sx, sy, cv2.INTER_LINEAR)
        vx, vy = v[..., 0], v[..., 1]
        yn = (map_y + vy * (dt - map_y * tau)) / (1.0 - vy * tau)
        xn = map_x + vx * (dt + (yn - map_y) * tau)
        out.append((xn.astype(np.float32, copy=False), yn.astype(np.float32, copy=False)))
    return out


@dataclass(frozen=True)
class DenseMaps:
    """One frame's dense correction before any sampling (:func:`dense_maps`).

    Attributes
    ----------
    field : VelocityField
        The constant-velocity field and its reliable pixels, on ``grid``'s working grid (its px/s).
    work : tuple of (map_x, map_y)
        The corrected image's source map in the frame (:func:`dense_source_map`), then, for each
        neighbour in the flows' order, where the corrected pixels' scene points appear in it: on the
        working grid, in its pixels.
    grid : WorkingGrid
        The frame's full grid and the working grid of the flows and ``field``.
    trajectory : Trajectory
        The trajectory the own map took: ``constant``, ``accelerating`` or ``rigid`` (``auto`` and
        ``rigid+accelerating`` resolved for this frame's neighbours).
    fit : MotionFit or None
        Where asked (``--model auto``), how well one velocity fits the measured field
        (:func:`rsfix.dense.choice.fit_one_motion`); where it does, ``field`` is that one motion's.
    unreliable_share, global_filled : float
        Of the measured field: the share of pixels whose flow failed the checks, and of those filled with the
        global velocity (:class:`~rsfix.dense.velocity.VelocityField`).
    """

    field: VelocityField
    work: tuple[tuple[np.ndarray, np.ndarray], ...]
    grid: WorkingGrid
    trajectory: Trajectory = Trajectory.CONSTANT
    fit: MotionFit | None = None
    unreliable_share: float = 0.0
    global_filled: float = 0.0

    @property
    def one_motion(self) -> bool:
        """The frame is corrected with one velocity (:attr:`fit` says one motion fits it)."""
        return self.fit is not None and self.fit.one

    def lazy(self, at=None) -> list:
        """The own map and each neighbour's as :class:`LazyMap` s, sampled at the :func:`rsfix.stabilize.framing.zoom_grid`
        ``at`` if given: :func:`rsfix.dense.views.combine_views` then holds one full-size map at a time (three at
        4K were 200 MB), or reads a map at the pixels it needs."""
        return [LazyMap(self.grid, m, at) for m in self.work]


@dataclass(frozen=True)
class LazyMap:
    """A working-grid source map ``work`` brought to the full grid (sampled at a zoom grid ``at``, if given):
    made at full size when called, or read at some output pixels (:meth:`at`)."""

    grid: WorkingGrid
    work: tuple[np.ndarray, np.ndarray]
    zoom: tuple[np.ndarray, np.ndarray] | None = None

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        return zoom_maps([self.grid.upsample(*self.work)], self.zoom)[0]

    def at(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The map at output pixels ``(x, y)`` (1-D, full-grid coordinates; between pixels, bilinear)."""
        if self.zoom is not None:
            x, y = (sample_points(g, x, y, border="replicate") for g in self.zoom)
        return self.grid.upsample_points(*self.work, x, y)


def _own_velocity(flows, vf: VelocityField, row_time_s: float, anchor_row: float, trajectory: Trajectory,
                  luma, focal_px) -> np.ndarray:
    if trajectory == "rigid":
        if luma is None:
            raise ValueError(f"trajectory {trajectory!r} needs the frame's luma")
        return rigid_change(flows, vf.velocity, vf.reliable, row_time_s, anchor_row, luma, focal_px,
                            constants=vf.constants)
    if trajectory == "accelerating":
        return accelerating_velocity(flows, vf.velocity, row_time_s, anchor_row, constants=vf.constants,
                                     usable=vf.usable)
    return vf.velocity


def dense_maps(flows, row_time_s: float, anchor_row: float, *, quality="balanced",
               trajectory: Trajectory | str = Trajectory.CONSTANT,
               luma: np.ndarray | None = None, focal_px: float | None = None, global_velocity=None) -> DenseMaps:
    """From a frame's measured :class:`~rsfix.dense.velocity.NeighbourFlow` s to the maps that correct it.

    The velocity field, the own view's source map (its effective velocity from
    :mod:`rsfix.dense.trajectories`; ``rigid`` needs the frame's 8-bit ``luma``, full size or working) and
    each neighbour's map, placed with that neighbour's own velocity.  All of it is solved on the flows'
    working grid, in its units, and the maps are upsampled to the full one (:mod:`rsfix.dense.working`).
    ``row_time_s``, ``anchor_row``, ``focal_px`` and ``global_velocity`` are the full grid's.  Stills and
    video both go through here.  With the settings' ``one_motion`` (``--model auto``), a frame that one velocity fits
    (:func:`rsfix.dense.choice.fit_one_motion`) is corrected with that velocity (the ``rigid`` trajectories then
    as ``constant``).
    """
    trajectory = check_choice(trajectory, Trajectory, "trajectory")
    grid = flows[0].grid
    s = working_settings(dense_settings(quality), grid.level)
    tau, a = grid.row_time(row_time_s), grid.row(anchor_row)
    g = grid.velocity(global_velocity)
    vf = velocity_from_flows(flows, tau, quality=s, global_velocity=g)
    used = trajectory.for_dense_frame(both_sides([n.dt_s for n in flows]))
    if luma is not None and used.is_rigid and luma.shape[:2] != grid.work:
        luma = working_luma(luma, grid.level, grid.working_filter)
    focal = None if focal_px is None else focal_px / grid.scale
    fit = fit_one_motion(vf, tau, a, grid.scale, seen=seen_by_all(flows)) if s.one_motion else None
    measured = (vf.unreliable_share, vf.global_filled)
    if fit is not None and fit.one:
        vf = uniform_field(vf, g if len(flows) == 1 else None)
        used = Trajectory.CONSTANT if used is Trajectory.RIGID else used
    v_own = _own_velocity(flows, vf, tau, a, used, luma, focal)
    mx, my = dense_source_map(v_own, tau, a, iterations=s.fixed_point_iterations)
    maps = neighbour_maps(neighbour_velocities(vf.constants, vf.velocity), mx, my, [n.dt_s for n in flows], tau)
    return DenseMaps(vf, ((mx, my), *maps), grid, used, fit, *measured)
