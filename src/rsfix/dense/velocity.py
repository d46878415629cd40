"""The dense scaler: per-pixel velocity from the flows to a frame's neighbours.

A scene point seen at pixel p0 (row r0) in one frame and at p1 (row r1) in the
frame ``dt`` later, moving with a locally constant image velocity v, satisfies
``p1 - p0 = v (dt + (r1 - r0) tau)``; with the flow u(p1) = p1 - p0 measured at
p1, ``v(p1) = u / (dt + u_y tau)`` (:func:`rsfix.rs.scaler.exact_velocity`).
With the forward-backward check (``best``), a pixel whose error exceeds the
tolerance gets the smooth velocity of its reliable surroundings (normalised
Gaussian convolution), and where nothing around is reliable, the global
velocity.  With two neighbours the reliable velocities are averaged.
Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..errors import InputError
from ..image.luma import luma_u8
from ..rs.scaler import exact_velocity
from .flow import dense_flow, dense_flow_both, forward_backward_error, matching_error
from .settings import DenseSettings, dense_settings
from .working import WorkingGrid, working_level, working_luma, working_settings

__all__ = ["NeighbourFlow", "VelocityField", "velocity_from_flow", "flow_velocities", "measure_flows",
           "velocity_from_flows", "velocity_field", "resample_velocity", "finite_vectors"]


#: Side of the box (working pixels) over which a flow's matching error is taken (``DenseSettings.mismatch_ratio``).
MISMATCH_WINDOW = 5


@dataclass(frozen=True)
class NeighbourFlow:
    """The flow from a frame to a neighbour ``dt_s`` away (negative: earlier), and the flow back.

    ``back`` is None without the forward-backward check.  Video measures each pair's flows once,
    for both frames (:meth:`reversed`).  ``full_shape``: the frame's (H, W) when the flows were measured
    on a working grid (:mod:`rsfix.dense.working`; None: on the frame's own), reduced with ``working_filter``.
    ``error`` / ``back_error``: each flow's matching error (:func:`~rsfix.dense.flow.matching_error`), where
    measured.
    """

    flow: np.ndarray
    back: np.ndarray | None
    dt_s: float
    full_shape: tuple[int, int] | None = None
    working_filter: str = "gaussian"
    error: np.ndarray | None = None
    back_error: np.ndarray | None = None

    def reversed(self, dt_s: float) -> "NeighbourFlow":
        """The same pair seen from the neighbour: its flow is this one's ``back``."""
        return replace(self, flow=self.back, back=self.flow, dt_s=dt_s, error=self.back_error,
                       back_error=self.error)

    @property
    def grid(self) -> WorkingGrid:
        """The frame's full grid and the one the flows were measured on."""
        work = self.flow.shape[:2]
        return WorkingGrid.between(work if self.full_shape is None else self.full_shape, work, self.working_filter)


@dataclass(frozen=True)
class VelocityField:
    """A frame's constant-velocity field (:func:`velocity_from_flows`).

    Attributes
    ----------
    velocity : ndarray of shape (H, W, 2), float32
        px/s; filled where no flow was reliable.
    reliable : ndarray of shape (H, W), bool
        Pixels whose velocity was measured rather than filled.
    usable : tuple of ndarray (H, W), bool
        Per flow: the pixels that passed its check and have a finite velocity.
    constants : tuple of ndarray (H, W, 2)
        Per flow: its own constant velocity (:func:`velocity_from_flow`).
    global_filled : float
        The share of pixels filled with the global velocity (no reliable pixel near them); the rest of the
        unreliable ones got the smooth velocity of their reliable surroundings.
    """

    velocity: np.ndarray
    reliable: np.ndarray
    usable: tuple[np.ndarray, ...]
    constants: tuple[np.ndarray, ...]
    global_filled: float = 0.0

    @property
    def unreliable_share(self) -> float:
        """The share of pixels whose flow failed the checks (filled, not measured)."""
        return float(1.0 - np.mean(self.reliable))


def velocity_from_flow(flow: np.ndarray, dt_s: float, row_time_s: float, *, later: bool) -> np.ndarray:
    """Per-pixel velocity (px/s) from the flow to a neighbour ``dt_s`` earlier (``later=False``) or later.

    NaN where no constant velocity explains the flow (:func:`rsfix.rs.scaler.exact_velocity`).
    """
    return exact_velocity(flow if later else -flow, dt_s, row_time_s).astype(np.float32, copy=False)


def flow_velocities(flows, row_time_s: float) -> list[np.ndarray]:
    """Each :class:`NeighbourFlow`'s constant velocity (:func:`velocity_from_flow`), in order."""
    return [velocity_from_flow(n.flow, abs(n.dt_s), row_time_s, later=n.dt_s > 0) for n in flows]


def measure_flows(frame: np.ndarray, neighbours, quality="balanced") -> list[NeighbourFlow]:
    """The :class:`NeighbourFlow` of each ``(image, dt_s)`` neighbour of ``frame``, on the working grid."""
    s = dense_settings(quality)
    h, w = frame.shape[:2]
    k = working_level((h, w), s.working_width, s.min_working_width)
    fs = working_settings(s, k).flow
    la = working_luma(luma_u8(frame), k, s.working_filter)
    flows, neighbours = [], list(neighbours)
    for img, dt in neighbours:
        if img.shape[:2] != (h, w):
            raise InputError(f"neighbour frame {img.shape[1]}x{img.shape[0]} differs from the frame {w}x{h}")
        lb = working_luma(luma_u8(img), k, s.working_filter)
        f, b = dense_flow_both(la, lb, fs) if s.check_consistency else (dense_flow(la, lb, fs), None)
        e = None if s.mismatch_ratio is None or len(neighbours) < 2 else matching_error(la, lb, f, MISMATCH_WINDOW)
        flows.append(NeighbourFlow(f, b, dt, (h, w) if k else None, s.working_filter, e))
    return flows


def _usable(n: NeighbourFlow, v: np.ndarray, s: DenseSettings) -> tuple[np.ndarray, bool]:
    """A flow's usable-pixel weight (checked and finite) and whether it was checked."""
    h, w = n.flow.shape[:2]
    checked = s.check_consistency and n.back is not None
    if checked:
        err = forward_backward_error(n.flow, n.back)
        ok = (err <= s.fb_tolerance_px + s.fb_tolerance_rel * np.hypot(n.flow[..., 0], n.flow[..., 1]))
        ok = ok.astype(np.float32)
    else:
        ok = np.ones((h, w), np.float32)
    return ok, checked


def _matched(flows, s: DenseSettings) -> list[np.ndarray] | None:
    """Per flow, the pixels where its matching error is not far above the best flow's (float 0/1), or None when
    every flow is kept everywhere (one flow, errors not measured, or none far above)."""
    if s.mismatch_ratio is None or len(flows) < 2 or any(n.error is None for n in flows):
        return None
    best = np.minimum.reduce([n.error for n in flows])
    limit = best * np.float32(s.mismatch_ratio) + np.float32(s.mismatch_levels)
    keep = [(n.error <= limit).astype(np.float32) for n in flows]
    return None if all(k.all() for k in keep) else keep


def _fill(v: np.ndarray, reliable: np.ndarray, sigma: float, global_velocity) -> tuple[np.ndarray, float]:
    """``v`` with its unreliable pixels replaced by the smooth velocity of their reliable surroundings, and the
    share of pixels that had none near them (given the global velocity)."""
    if reliable.any():
        g = np.median(v[reliable], axis=0) if global_velocity is None else np.asarray(global_velocity, np.float32)
        wr = reliable.astype(np.float32)
        num = cv2.GaussianBlur(v * wr[..., None], (0, 0), sigma)
        den = cv2.GaussianBlur(wr, (0, 0), sigma)[..., None]
        fill = np.where(den > 1e-3, num / np.maximum(den, 1e-3), g)
        far = float(np.mean(den[..., 0] <= 1e-3))
    else:
        fill = np.broadcast_to(np.asarray(global_velocity if global_velocity is not None else (0.0, 0.0),
                                          np.float32), v.shape)
        far = 1.0
    return np.where(reliable[..., None], v, fill).astype(np.float32), far


def finite_vectors(v: np.ndarray) -> np.ndarray:
    """Where both components of a (..., 2) field are finite: ``np.isfinite(v).all(axis=-1)``, 30 times faster (numpy
    reduces a last axis of 2 slowly: 2.5 ms against 0.08 ms at 480 x 270)."""
    return np.isfinite(v[..., 0]) & np.isfinite(v[..., 1])


def velocity_from_flows(flows, row_time_s: float, *, quality="balanced", global_velocity=None) -> VelocityField:
    """The frame's :class:`VelocityField` from its measured :class:`NeighbourFlow` s.

    ``global_velocity`` (vx, vy) is used where no pixel nearby is reliable (default: the median of
    the reliable field).
    """
    s = dense_settings(quality)
    constants = flow_velocities(flows, row_time_s)
    h, w = flows[0].flow.shape[:2]
    matched = _matched(flows, s)
    unchecked = not (s.check_consistency and any(n.back is not None for n in flows))
    if unchecked and matched is None and all(np.isfinite(v).all() for v in constants):
        # unchecked flows that a velocity explains everywhere: their mean (one flow: the field itself)
        every = np.ones((h, w), bool)
        v = constants[0] if len(flows) == 1 else sum(constants[1:], constants[0]) / np.float32(len(flows))
        return VelocityField(v, every, (every,) * len(flows), tuple(constants))
    usable = []
    acc = np.zeros((h, w, 2), np.float32)
    weight = np.zeros((h, w), np.float32)
    for k, (n, v) in enumerate(zip(flows, constants)):
        ok, checked = _usable(n, v, s)
        masked = checked or matched is not None  # ok may be 0 somewhere
        if matched is not None:
            ok *= matched[k]
        finite = finite_vectors(v)  # a flow no velocity explains is not evidence
        if finite.all() and not masked:
            acc += v
        else:
            ok *= finite
            acc += np.where(ok[..., None] > 0, v, 0)
        weight += ok
        usable.append(ok > 0)
    reliable = weight > 0
    v = acc / np.maximum(weight, 1)[..., None]
    far = 0.0
    if not reliable.all():
        v, far = _fill(v, reliable, s.fill_sigma_px, global_velocity)
    return VelocityField(v, reliable, tuple(usable), tuple(constants), far)


def velocity_field(frame: np.ndarray, neighbours, row_time_s: float, *, quality="balanced",
                   global_velocity=None) -> VelocityField:
    """:func:`velocity_from_flows` of the flows from ``frame`` to its ``(image, dt_s)`` neighbours.

    ``dt_s < 0`` for an earlier frame, ``> 0`` for a later one.  On the working grid, in its px/s
    (:func:`resample_velocity` expresses it on another).
    """
    s = dense_settings(quality)
    flows = measure_flows(frame, neighbours, s)
    grid = flows[0].grid
    return velocity_from_flows(flows, grid.row_time(row_time_s), quality=working_settings(s, grid.level),
                               global_velocity=grid.velocity(global_velocity))


def resample_velocity(velocity: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A velocity field measured on one grid, expressed on a ``size = (width, height)`` grid (capture mode)."""
    h, w = velocity.shape[:2]
    W, H = size
    out = cv2.resize(velocity, (W, H), interpolation=cv2.INTER_LINEAR)
    return (out * np.array([W / w, H / h], np.float32)).astype(np.float32)
