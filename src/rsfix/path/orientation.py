"""The camera's orientation over time from a synchronised gyroscope: the camera path's second source.

The gyro's rates, less its bias and turned into the camera's axes (:class:`rsfix.gyro.sync.GyroSync`:
camera = axes @ (imu - bias)), are integrated on the video clock (gyro time + offset) into unit quaternions
``q(t)`` with ``dR/dt = R [w]_x`` (``docs/conventions.md``): ``R(t)`` maps the camera's axes at t to those
of the first sample.  Between samples the orientation is interpolated (normalised linear interpolation of the
quaternions: below 1e-6 rad from the slerp at a few milliseconds a sample).  Only relative orientations are
used: the correction maps each row through ``R(t_row)^T R(t_anchor)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError

__all__ = ["CameraOrientation", "quat_to_matrix", "gravity_up", "GYRO_SMOOTH_MAX_S"]

#: The longest Gaussian (seconds, standard deviation) the orientation is smoothed with for stabilisation.
GYRO_SMOOTH_MAX_S = 5.0


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (..., 4) as (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)


def _quat_exp(v: np.ndarray) -> np.ndarray:
    """The unit quaternion of the rotation vector ``v`` (..., 3), rad."""
    th = np.linalg.norm(v, axis=-1, keepdims=True)
    half = th / 2
    k = np.where(th > 1e-12, np.sin(half) / np.maximum(th, 1e-300), 0.5)
    return np.concatenate([np.cos(half), v * k], -1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) as (w, x, y, z)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


@dataclass(frozen=True)
class CameraOrientation:
    """The camera's orientation at times ``t_s`` (video clock, increasing) as unit quaternions ``quat`` (N, 4),
    ``(w, x, y, z)``; ``source`` names where it came from (for messages)."""

    t_s: np.ndarray
    quat: np.ndarray
    source: str = "gyro"
    up: np.ndarray | None = None  # the world's up (unit, in the first sample's axes), from the accelerometer

    @classmethod
    def from_rates(cls, t_s, rate_rad_s, source: str = "gyro") -> "CameraOrientation":
        """Integrated from body rates (rad/s, camera axes) at times ``t_s`` (video clock): the mean rate of each
        interval turns the camera over it (trapezoidal)."""
        t = np.asarray(t_s, np.float64)
        w = np.asarray(rate_rad_s, np.float64)
        if t.ndim != 1 or len(t) < 2 or w.shape != (len(t), 3) or not np.all(np.diff(t) > 0):
            raise InputError(f"{source}: the orientation needs at least two samples at increasing times")
        steps = _quat_exp(0.5 * (w[1:] + w[:-1]) * np.diff(t)[:, None])
        q = np.empty((len(t), 4))
        q[0] = (1.0, 0.0, 0.0, 0.0)
        for i, s in enumerate(steps):  # a running product (a few thousand samples a clip)
            q[i + 1] = _quat_mul(q[i], s)
            q[i + 1] /= np.linalg.norm(q[i + 1])
        return cls(t, q, source)

    @classmethod
    def from_gyro(cls, log, sync) -> "CameraOrientation":
        """From a :class:`~rsfix.gyro.read.GyroLog` and its :class:`~rsfix.gyro.sync.GyroSync` (synced)."""
        if not sync.synced:
            raise InputError(f"{log.source}: the gyro is not synchronised ({sync.reason}): it cannot place the rows")
        rates = (np.asarray(log.rate_rad_s, np.float64) - sync.bias_used) @ \
            np.asarray(sync.axes, np.float64).T
        t = np.asarray(log.t_s, np.float64) + float(sync.offset_s)
        keep = np.concatenate([[True], np.diff(t) > 0])  # repeated sample times (jitter) once
        out = cls.from_rates(t[keep], rates[keep], log.source)
        if log.accel_m_s2 is None:
            return out
        accel = np.asarray(log.accel_m_s2, np.float64)[keep] @ np.asarray(sync.axes, np.float64).T
        return replace(out, up=gravity_up(out, accel))

    def retimed(self, from_s, to_s) -> "CameraOrientation":
        """The same orientation on another clock: instants ``from_s`` (increasing) of this one are ``to_s`` of the
        other (piecewise linear between them, continued with the end intervals' rates beyond), e.g. a folder's
        frames stated by ``--frame-times`` on the log's clock and corrected at ``index / fps``."""
        a, b = np.asarray(from_s, np.float64), np.asarray(to_s, np.float64)
        if len(a) < 2 or len(a) != len(b) or not (np.all(np.diff(a) > 0) and np.all(np.diff(b) > 0)):
            raise InputError("retiming an orientation needs two or more matching instants, increasing on both clocks")
        t = np.interp(self.t_s, a, b)
        lo, hi = self.t_s < a[0], self.t_s > a[-1]
        t[lo] = b[0] + (self.t_s[lo] - a[0]) * (b[1] - b[0]) / (a[1] - a[0])
        t[hi] = b[-1] + (self.t_s[hi] - a[-1]) * (b[-1] - b[-2]) / (a[-1] - a[-2])
        return CameraOrientation(t, self.quat, self.source, self.up)

    @property
    def span_s(self) -> tuple[float, float]:
        """The first and last instant the orientation is known (video clock)."""
        return float(self.t_s[0]), float(self.t_s[-1])

    def covers(self, start_s: float, end_s: float) -> bool:
        """The orientation is known from ``start_s`` to ``end_s``."""
        return bool(self.t_s[0] <= start_s and end_s <= self.t_s[-1])

    def quaternions(self, t_s) -> np.ndarray:
        """The orientation (N, 4) at times ``t_s`` (clamped to :attr:`span_s`)."""
        t = np.ravel(np.asarray(t_s, np.float64))
        u = np.interp(t, self.t_s, np.arange(len(self.t_s), dtype=np.float64))
        i = np.minimum(np.floor(u).astype(int), len(self.t_s) - 2)
        w = (u - i)[:, None]
        a, b = self.quat[i], self.quat[i + 1]
        b = np.where(np.sum(a * b, -1, keepdims=True) < 0, -b, b)
        q = (1 - w) * a + w * b
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    def rotations(self, t_s) -> np.ndarray:
        """``R(t)`` (N, 3, 3) at times ``t_s`` (module docstring)."""
        return quat_to_matrix(self.quaternions(t_s))

    def turns(self, t_s) -> np.ndarray:
        """The turn (rad, camera axes, small-angle: the axial vector of ``R_i^T R_{i+1}``) from each of the instants
        ``t_s`` to the next: shape (N - 1, 3)."""
        r = self.rotations(t_s)
        m = np.einsum("nji,njk->nik", r[:-1], r[1:])
        return np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], -1) / 2

    def rate_at(self, t_s: float, half_s: float = 0.005) -> np.ndarray:
        """The body rate (rad/s, camera axes) about ``t_s``: the turn over +- ``half_s``."""
        return self.turns([t_s - half_s, t_s + half_s])[0] / (2 * half_s)

    def smoothed(self, sigma_s: float) -> "CameraOrientation":
        """The orientation smoothed by a Gaussian of ``sigma_s`` seconds (standard deviation) on a uniform grid of
        the samples' median step, quaternion components filtered and normalised; the ends held by reflecting the
        turn through them (as :mod:`rsfix.stabilize.smooth` extends a path), so a steady pan stays steady."""
        sigma = float(min(max(sigma_s, 1e-6), GYRO_SMOOTH_MAX_S))
        step = float(np.median(np.diff(self.t_s)))
        grid = np.arange(self.t_s[0], self.t_s[-1] + step / 2, step)
        q = self.quaternions(grid)
        q = np.where(np.sum(q * q[0], -1, keepdims=True) < 0, -q, q)
        r = int(np.ceil(3 * sigma / step))
        k = np.exp(-0.5 * (np.arange(-r, r + 1) * step / sigma) ** 2)
        k /= k.sum()
        padded = np.concatenate([_reflect(q[::-1], r)[::-1], q, _reflect(q, r)]) if r else q
        out = np.stack([np.convolve(padded[:, c], k, mode="valid") for c in range(4)], -1)
        return CameraOrientation(grid, out / np.linalg.norm(out, axis=-1, keepdims=True), self.source + ", smoothed",
                                 self.up)

    def levelled(self) -> "CameraOrientation":
        """The orientation turned about each instant's optical axis so that the world's :attr:`up` points straight
        up the picture (the horizon level: ``--horizon-lock``); the camera's pan and tilt are kept."""
        if self.up is None:
            raise InputError(f"{self.source}: the horizon lock needs the accelerometer's gravity, and this log has "
                             "no accelerometer")
        r = self.rotations(self.t_s)
        u = np.einsum("nji,j->ni", r, self.up)  # up in each instant's camera axes (x right, y down)
        phi = np.arctan2(u[:, 0], -u[:, 1])  # how far up leans to the right of the picture's up
        turn = _quat_exp(np.column_stack([np.zeros_like(phi), np.zeros_like(phi), phi]))  # about z
        q = _quat_mul(self.quat, turn)
        return CameraOrientation(self.t_s, q, self.source + ", level", self.up)


def gravity_up(orientation: CameraOrientation, accel_m_s2: np.ndarray) -> np.ndarray | None:
    """The world's up in the orientation's reference axes: the accelerometer's specific force (camera axes, at the
    orientation's samples; at rest it points up) turned into the reference and averaged (the camera's own
    accelerations average out over a clip); None where it is too weak to say (under 0.5 g on average)."""
    world = np.einsum("nij,nj->ni", orientation.rotations(orientation.t_s), np.asarray(accel_m_s2, np.float64))
    mean = np.nanmean(world, axis=0)
    n = float(np.linalg.norm(mean))
    return None if not np.isfinite(n) or n < 4.9 else mean / n


def _quat_log(q: np.ndarray) -> np.ndarray:
    """The rotation vectors (..., 3) of unit quaternions (..., 4) (the short way round)."""
    q = np.where(q[..., :1] < 0, -q, q)
    n = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2 * np.arctan2(n, q[..., :1])
    return q[..., 1:] * np.where(n > 1e-12, angle / np.maximum(n, 1e-300), 2.0)


def _reflect(q: np.ndarray, r: int) -> np.ndarray:
    """``r`` samples after the last of ``q``: the last ``2 r / 3`` (two sigmas) reflected through the line fitted
    to them, in rotation vectors about the last sample (a trend goes on; the shake at the end is not kept)."""
    end = q[-1]
    m = max(2, min(len(q), int(round(2 * r / 3)) + 1))
    conj = end * np.array([1.0, -1.0, -1.0, -1.0])
    v = _quat_log(_quat_mul(conj[None, :], q[-m:]))  # about the end, (m, 3)
    s = np.arange(-(m - 1), 1, dtype=np.float64)
    slope, at_end = np.polyfit(s, v, 1)
    k = np.arange(1, r + 1)
    inside = (k <= m - 1)[:, None]
    back = np.where(inside, v[np.clip(m - 1 - k, 0, m - 1)], at_end - slope * k[:, None])  # past the window: the line
    pad = 2 * at_end - back
    return _quat_mul(end[None, :], _quat_exp(pad))
