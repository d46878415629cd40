"""The gyroscope log a simulated camera would write: the exact body rates of a
:class:`~rsfix.sim.rotating.RotatingCamera`, in the IMU's own axes, on the IMU's clock, with its bias, noise
and sample-time jitter (the truth every synchronisation test is judged against).

Conventions (``docs/conventions.md``): the camera's orientation ``R(t)`` maps its axes (x right, y down,
z forward) to the view at t = 0; its body rate is ``w`` with ``[w]_x = R^T dR/dt``.  The IMU's axes are
``axes`` (a proper rotation, camera = axes @ imu); its clock reads ``t_video - offset_s`` at video time
``t_video`` (so ``offset_s`` is video time minus gyro time for one instant, as ``gyro.offset_ms`` reports).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gyro.read import GyroAxes, GyroLog

__all__ = ["ImuSetup", "body_rates", "simulated_log"]


@dataclass(frozen=True)
class ImuSetup:
    """How a simulated IMU records: its axes (camera = axes @ imu), clock offset (video minus gyro time, s),
    rate (Hz), white noise (rad/s rms), constant bias (rad/s, in its own axes), sample-time jitter (s rms)."""

    axes: tuple = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    offset_s: float = 0.0
    rate_hz: float = 400.0
    noise_rad_s: float = 0.0
    bias_rad_s: tuple = (0.0, 0.0, 0.0)
    jitter_s: float = 0.0


def body_rates(camera, t_s: np.ndarray, step_s: float = 1e-5) -> np.ndarray:
    """The camera's body rate (rad/s, its own axes) at times ``t_s`` (video clock): ``vee(R^T dR/dt)`` by
    central differences."""
    t = np.asarray(t_s, np.float64)
    r = camera._rotations(t)
    dr = (camera._rotations(t + step_s) - camera._rotations(t - step_s)) / (2 * step_s)
    m = np.einsum("nji,njk->nik", r, dr)
    return np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], -1) / 2


def simulated_log(camera, start_s: float, end_s: float, imu: ImuSetup = ImuSetup(), seed: int = 0) -> GyroLog:
    """The log the IMU writes from video time ``start_s`` to ``end_s`` (times on its own clock)."""
    rng = np.random.default_rng(seed)
    n = int(np.floor((end_s - start_s) * imu.rate_hz)) + 1
    t_gyro = (start_s - imu.offset_s) + np.arange(n) / imu.rate_hz
    if imu.jitter_s:  # the first sample is the clock's start: on time
        t_gyro = t_gyro + np.concatenate([[0.0], rng.normal(0.0, imu.jitter_s, n)[1:]])
    t_gyro = np.sort(t_gyro)
    w_cam = body_rates(camera, t_gyro + imu.offset_s)
    axes = np.asarray(imu.axes, np.float64)
    w_imu = w_cam @ axes + np.asarray(imu.bias_rad_s, np.float64)  # imu = axes^T camera
    if imu.noise_rad_s:
        w_imu = w_imu + rng.normal(0.0, imu.noise_rad_s, w_imu.shape)
    return GyroLog(t_gyro, w_imu, None, GyroAxes.IMU, "simulated IMU")
