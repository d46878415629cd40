"""Scaler: displacement per frame between two rolling-shutter frames -> velocity.

Both frames are distorted alike, so content moving at a constant velocity
``v`` (pixels per second, ``docs/conventions.md``) is displaced between them
by exactly ``D = v / (F * (1 - v_y * tau))``.  Inverting,

    v_y = D_y F / (1 + D_y F tau),   v_x = D_x F / (1 + D_y F tau).

The paper uses ``v = D F`` (``exact=False``), which is off by the factor
``1 + D_y F tau``: 3 % for 10 px/frame at 480 rows with full-frame readout.

Velocity limits (paper Eq. 13-18) apply when the timing has an effective
area with margin: the corrected area must sample only sensor pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, TimingError
from ..timing import SensorTiming

__all__ = ["Velocity", "exact_velocity", "displacement_to_velocity", "velocity_to_displacement", "velocity_limits",
           "clamp_velocity"]


@dataclass(frozen=True)
class Velocity:
    """Image velocity of the content across the sensor, in pixels per second."""

    vx_px_s: float
    vy_px_s: float
    clamped: bool = False

    def as_array(self) -> np.ndarray:
        return np.array([self.vx_px_s, self.vy_px_s])


def _fps(timing: SensorTiming) -> float:
    if timing.fps is None:
        raise TimingError("the frame rate is needed to turn displacement into velocity: give {fps}", param="fps")
    return timing.fps


def exact_velocity(displacement_px, dt_s: float, row_time_s: float) -> np.ndarray:
    """``v = u / (dt + u_y tau)`` for displacements ``u`` of any shape (..., 2); NaN where impossible.

    The one implementation of the exact scaler: :func:`displacement_to_velocity`
    (one global displacement), :class:`rsfix.video.temporal.MotionTracker` (each
    pair's own interval) and :func:`rsfix.dense.velocity.velocity_from_flow` (per
    pixel) call it; :func:`rsfix.rs.rotation.window_rotation` writes it out with a
    lens's undistorted displacement over the sensor's interval (same guard).  ``u``
    is the displacement of the content from a frame to the one ``dt_s > 0`` later.
    Where ``dt + u_y tau <= 0`` no motion at a constant velocity explains ``u`` (the
    content would outrun the readout): NaN, and each caller decides (raise, drop the
    pair, or distrust the pixel).

    Parameters
    ----------
    displacement_px : array_like of shape (..., 2)
    dt_s, row_time_s : float

    Returns
    -------
    ndarray of shape (..., 2)
        Floating dtype of the input (float64 for integers and lists).

    Examples
    --------
    >>> exact_velocity([12.0, 6.0], 1 / 30, 1 / (30 * 480)).round(3).tolist()
    [355.556, 177.778]
    """
    u = np.asarray(displacement_px)
    if not np.issubdtype(u.dtype, np.floating):
        u = u.astype(np.float64)
    denom = dt_s + u[..., 1:2] * u.dtype.type(row_time_s)
    ok = denom > 0
    if ok.all():
        return (u / denom).astype(u.dtype, copy=False)
    return np.where(ok, u / np.where(ok, denom, 1), np.nan).astype(u.dtype)


def displacement_to_velocity(displacement_px, timing: SensorTiming, *, exact: bool = True) -> Velocity:
    """Velocity (px/s) from the displacement (px/frame) between two consecutive frames.

    Parameters
    ----------
    displacement_px : (dx, dy)
    timing : SensorTiming
        Timing of the frames the displacement was measured on (``fps`` required).
    exact : bool
        ``True``: the exact relation above.  ``False``: the paper's ``v = D F``.
    """
    dx, dy = (float(v) for v in displacement_px)
    f = _fps(timing)
    if not exact:
        return Velocity(dx * f, dy * f)
    vx, vy = exact_velocity((dx, dy), 1.0 / f, timing.row_time_s)
    if not np.isfinite(vx):
        raise InputError(
            f"displacement dy = {dy:g} px/frame is impossible for this timing (content would move "
            "faster than the readout): check the readout time"
        )
    return Velocity(float(vx), float(vy))


def velocity_to_displacement(velocity_px_s, timing: SensorTiming) -> np.ndarray:
    """Exact displacement per frame between two rolling-shutter frames (inverse of the above)."""
    vx, vy = (float(v) for v in velocity_px_s)
    f = _fps(timing)
    denom = f * (1.0 - vy * timing.row_time_s)
    if denom <= 0:
        raise InputError(f"v_y = {vy:g} px/s is at least one row per row time: no image can be formed")
    return np.array([vx / denom, vy / denom])


def velocity_limits(timing: SensorTiming, anchor_row: float, vy_px_s: float = 0.0) -> tuple[float, float, float, float]:
    """Limits ``(vx_min, vx_max, vy_min, vy_max)`` that keep the corrected area inside the sensor.

    With the exact model (:mod:`rsfix.rs.model`) the corrected effective area's
    corner (x, y) is sampled from ``y' = a + (y - a) s`` and
    ``x' = x + k (y - a)``, ``s = 1 / (1 - v_y tau)``, ``k = v_x tau s``.
    Requiring ``0 <= x', y'`` and ``x' <= W - 1``, ``y' <= H - 1`` for the
    four corners bounds ``s`` above (so ``v_y``) and ``k`` to an interval (so
    ``v_x``, for the given ``vy_px_s``).  Without an effective area every
    limit is infinite.
    """
    area = timing.area
    if area is None:
        return (-np.inf, np.inf, -np.inf, np.inf)
    tau, a = timing.row_time_s, float(anchor_row)
    H, W = timing.rows, timing.cols
    top, bottom = area.y1, area.y1 + area.height - 1
    left, right = area.x1, area.x1 + area.width - 1
    s_max = np.inf
    if bottom > a:
        s_max = min(s_max, (H - 1 - a) / (bottom - a))
    if top < a:
        s_max = min(s_max, a / (a - top))
    vy_max = (1.0 - 1.0 / s_max) / tau if np.isfinite(s_max) else 1.0 / tau
    vy_min = -np.inf  # s -> 0 shrinks the area towards the anchor row: always inside
    s = 1.0 / (1.0 - min(vy_px_s, vy_max) * tau)
    k_lo, k_hi = -np.inf, np.inf
    for y in (top, bottom):
        dy = y - a
        if dy == 0:
            continue
        for x in (left, right):
            lo, hi = (-x) / dy, (W - 1 - x) / dy
            if dy < 0:
                lo, hi = hi, lo
            k_lo, k_hi = max(k_lo, lo), min(k_hi, hi)
    return (k_lo / (tau * s), k_hi / (tau * s), vy_min, vy_max)


def clamp_velocity(velocity: Velocity, timing: SensorTiming, anchor_row: float) -> Velocity:
    """Clamp to :func:`velocity_limits` (v_y first, then v_x given v_y); report whether it clamped."""
    vx, vy = velocity.vx_px_s, velocity.vy_px_s
    _, _, vy_min, vy_max = velocity_limits(timing, anchor_row, vy)
    vyc = float(np.clip(vy, vy_min, vy_max))
    vx_min, vx_max, _, _ = velocity_limits(timing, anchor_row, vyc)
    vxc = float(np.clip(vx, vx_min, vx_max))
    return Velocity(vxc, vyc, velocity.clamped or vxc != vx or vyc != vy)
