"""A camera turning at a constant rate: exact rolling-shutter frames of a rotation (pinhole or fisheye lens).

The scene is the source image as the camera sees it at t = 0 (the output window placed in it by the
offset, the lens's principal point at the window's centre).  At time t the camera's orientation is
``R(t) = exp(t [w]_x)`` (``w`` in rad/s about the camera's x right, y down, z forward axes;
``docs/conventions.md``), so output pixel p, read at t, shows the ray ``R(t) K^-1 p`` of the t = 0
view, i.e. source pixel ``K R(t) K^-1 p`` (with a fisheye lens, its projection in place of K).  The
content then moves at :func:`rsfix.rs.rotation.rotation_flow` with ``r = (-f w_y, f w_x, w_z)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..lens import Lens
from ..timing import SensorTiming

__all__ = ["RotatingCamera"]


@dataclass(frozen=True)
class RotatingCamera:
    """A camera turning at ``rate_deg_s`` (deg/s about x, y, z) with focal length ``focal_px``.

    ``fisheye``: the OpenCV fisheye coefficients ``(k1, k2, k3, k4)`` of the lens (equidistant model,
    ``r = f theta_d``, ``theta_d = theta (1 + k1 theta^2 + ...)``); None is a pinhole.  ``shake``: tones
    ``(freq_hz, (ax, ay, az) deg, phase_rad)`` added to the rotation vector ``w t`` (hand-held shake,
    vibration), so the orientation is ``exp([w t + sum a sin(2 pi f t + phase)]_x)``.  ``drift_px_s``: the
    scene sliding across the t = 0 view at ``(vx, vy)`` px/s (a camera moving past a plane parallel to the
    sensor: what a gyro does not see), so row r read at t shows source pixel ``K R(t) K^-1 p + drift t``.
    """

    rate_deg_s: tuple[float, float, float]
    focal_px: float
    fisheye: tuple[float, float, float, float] | None = None
    shake: tuple = ()
    drift_px_s: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        r = tuple(float(v) for v in self.rate_deg_s)
        if len(r) != 3 or not np.isfinite(r).all():
            raise InputError(f"rotation rate {self.rate_deg_s!r}: give three finite rates WX,WY,WZ in deg/s")
        if not (np.isfinite(self.focal_px) and self.focal_px > 0):
            raise InputError(f"focal length {self.focal_px!r} px must be positive")
        object.__setattr__(self, "rate_deg_s", r)

    @property
    def rate_rad_s(self) -> np.ndarray:
        return np.radians(np.asarray(self.rate_deg_s))

    @property
    def flow_rotation(self) -> tuple[float, float, float]:
        """``(r_x, r_y, r_r)`` of :func:`rsfix.rs.rotation.rotation_flow`: centre velocity (px/s) and roll."""
        wx, wy, wz = self.rate_rad_s
        return (-self.focal_px * wy, self.focal_px * wx, wz)

    def _rotations(self, t) -> np.ndarray:
        """``R(t)`` for an array of times: shape ``(N, 3, 3)`` (Rodrigues' formula, vectorised)."""
        t = np.ravel(np.asarray(t, np.float64))
        vec = np.outer(t, self.rate_rad_s)
        for freq, amp, phase in self.shake:
            vec += np.outer(np.sin(2 * np.pi * float(freq) * t + float(phase)), np.radians(np.asarray(amp, float)))
        th = np.linalg.norm(vec, axis=1)
        k = vec / np.maximum(th, 1e-300)[:, None]
        kx, ky, kz = k[:, 0], k[:, 1], k[:, 2]
        zero = np.zeros_like(kx)
        km = np.stack([np.stack([zero, -kz, ky], -1), np.stack([kz, zero, -kx], -1),
                       np.stack([-ky, kx, zero], -1)], -2)
        th = th[:, None, None]
        return np.eye(3) + np.sin(th) * km + (1 - np.cos(th)) * (km @ km)

    @property
    def _lens(self) -> Lens:
        """The fisheye lens about the principal point (pixels measured from it)."""
        return Lens(self.focal_px, self.focal_px, 0.0, 0.0, self.fisheye, 1, 1)

    def _rays(self, x, y):
        """Unit-depth rays (X, Y, 1) of pixels measured from the principal point."""
        if self.fisheye is not None:
            x, y = self._lens.undistort(x, y)  # the pinhole's pixels of the same rays
        return x / self.focal_px, y / self.focal_px

    def _project(self, ray: np.ndarray):
        """Pixel (from the principal point) of rays (..., 3); NaN behind the camera."""
        z = np.where(ray[..., 2] > 1e-6, ray[..., 2], np.nan)
        x, y = self.focal_px * ray[..., 0] / z, self.focal_px * ray[..., 1] / z
        return (x, y) if self.fisheye is None else self._lens.distort(x, y)

    def _turn(self, x, y, rot: np.ndarray):
        """Pixels (x, y) from the centre, per row, through the rotations ``rot`` (one per row)."""
        a, b = self._rays(x, y)
        ray = np.stack([a, b, np.ones_like(a)], axis=-1)
        return self._project(np.einsum("rij,rwj->rwi", rot, ray))

    def source_maps(self, t_rows: np.ndarray, width: int, offset: tuple[float, float]):
        """Where output pixel (x, r) samples the source, row r seen at ``t_rows[r]`` (module docstring)."""
        h = len(t_rows)
        c = ((width - 1) / 2.0, (h - 1) / 2.0)
        x, y = np.meshgrid(np.arange(width) - c[0], np.arange(h) - c[1])
        sx, sy = self._turn(x, y, self._rotations(t_rows))
        t = np.asarray(t_rows, np.float64)[:, None]
        sx, sy = sx + self.drift_px_s[0] * t, sy + self.drift_px_s[1] * t
        return ((sx + c[0] + offset[0]).astype(np.float32), (sy + c[1] + offset[1]).astype(np.float32))

    def correction_maps(self, frame_time_s: float, timing: SensorTiming, anchor_row: float, iterations: int = 12):
        """The exact correction's source map: each pixel of the view at the anchor instant found in the row that
        reads it (a fixed point per pixel)."""
        h, w = timing.rows, timing.cols
        c = ((w - 1) / 2.0, (h - 1) / 2.0)
        x, y = np.meshgrid(np.arange(w) - c[0], np.arange(h) - c[1])
        t_a = frame_time_s + anchor_row * timing.row_time_s
        ra = self._rotations([t_a])[0]
        a, b = self._rays(x, y)
        world = np.stack([a, b, np.ones_like(a)], axis=-1) @ ra.T
        sa = self._project(world) if any(self.drift_px_s) else None  # the anchor view's source pixel, less its drift
        row = y + c[1]
        for _ in range(iterations):
            r = np.clip(np.nan_to_num(row, nan=c[1]), -h, 2 * h)
            t = frame_time_s + r * timing.row_time_s
            if sa is not None:  # the ray to the scene point where it was when that row was read
                ra_, rb_ = self._rays(sa[0] + self.drift_px_s[0] * (t_a - t), sa[1] + self.drift_px_s[1] * (t_a - t))
                world = np.stack([ra_, rb_, np.ones_like(ra_)], axis=-1)
            rots = self._rotations(t.ravel()).reshape(h, w, 3, 3)
            qx, qy = self._project(np.einsum("hwji,hwj->hwi", rots, world))  # R(t)^T applied
            row = qy + c[1]
        return (qx + c[0]).astype(np.float32), (qy + c[1]).astype(np.float32)
