"""Writing a gyroscope log: a CSV with a header (``t,gx,gy,gz``: what :func:`rsfix.gyro.read.read_csv_log` takes)
or Gyroflow's ``.gcsv`` (``docs.gyroflow.xyz``, technical details, GCSV format, version 1.3; read back through
telemetry-parser), written atomically.

A ``.gcsv`` states its IMU's orientation: the string that turns the IMU's axes into telemetry-parser's normalised
ones (up, left, back of the camera), each output axis named by the input axis it is, lower case negated
(``yXz`` is ``(-y, x, -z)``).  Its clock starts at its first sample (telemetry-parser puts that at 0).
"""

from __future__ import annotations

import os
from enum import Enum
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..image.outputs import atomic_path
from .read import CAMERA_FROM_NORMALISED, GyroLog

__all__ = ["LogFormat", "write_gyro_log", "gcsv_orientation"]


class LogFormat(str, Enum):
    """The gyro log formats rsfix writes, by the file's extension."""

    CSV = ".csv"  #: ``t,gx,gy,gz`` in s and rad/s, the IMU's axes
    GCSV = ".gcsv"  #: Gyroflow's IMU log, with the IMU's orientation stated

    @classmethod
    def of(cls, path: str | os.PathLike) -> LogFormat:
        """The format ``path``'s extension names."""
        suffix = Path(path).suffix.lower()
        for f in cls:
            if f.value == suffix:
                return f
        raise InputError(f"{path}: a gyro log is written as .csv (t,gx,gy,gz) or Gyroflow's .gcsv: give a file name "
                         "with one of those extensions", param="gyro_log")


def gcsv_orientation(axes: np.ndarray) -> str:
    """The ``.gcsv`` orientation string of an IMU whose axes are ``axes`` (camera = axes @ imu, a signed
    permutation): normalised = C^T axes imu, C the normalised-to-camera rotation."""
    n = CAMERA_FROM_NORMALISED.T @ np.asarray(axes, np.float64)
    out = ""
    for i in range(3):
        j = int(np.argmax(np.abs(n[i])))
        if abs(abs(n[i, j]) - 1) > 1e-9 or np.count_nonzero(np.round(n[i], 9)) != 1:
            raise InputError(f"the IMU's axes {np.asarray(axes).tolist()} are not a signed permutation: a .gcsv "
                             "orientation names each axis as one of the IMU's", param="imu_axes")
        out += "xyz"[j].upper() if n[i, j] > 0 else "xyz"[j]
    return out


def _gcsv_text(log: GyroLog, axes: np.ndarray, readout_ms: float | None) -> str:
    head = ["GYROFLOW IMU LOG", "version,1.3", "id,rsfix_simulated_imu", f"orientation,{gcsv_orientation(axes)}",
            "vendor,rsfix", "note,simulated by rsfix simulate: the exact body rates of the camera"]
    if readout_ms is not None:
        head += [f"frame_readout_time,{readout_ms:.6g}", "frame_readout_direction,0"]
    head += ["tscale,0.000001", "gscale,1", "t,gx,gy,gz"]
    t_us = np.round((log.t_s - log.t_s[0]) * 1e6).astype(np.int64)  # its clock starts at its first sample
    rows = [f"{t},{w[0]:.9g},{w[1]:.9g},{w[2]:.9g}" for t, w in zip(t_us, log.rate_rad_s)]
    return "\n".join(head + rows) + "\n"


def _csv_text(log: GyroLog) -> str:
    rows = [f"{t:.9f},{w[0]:.9g},{w[1]:.9g},{w[2]:.9g}" for t, w in zip(log.t_s, log.rate_rad_s)]
    return "\n".join(["t,gx,gy,gz"] + rows) + "\n"


def write_gyro_log(path: str | os.PathLike, log: GyroLog, *, axes=None, readout_ms: float | None = None,
                   replace: bool = False) -> LogFormat:
    """Write ``log`` to ``path`` as its extension says (:class:`LogFormat`); ``axes``: the IMU's (camera = axes @
    imu, identity where None), stated in a ``.gcsv``; ``readout_ms``: the frame's readout, stated in a ``.gcsv``.
    A ``.gcsv``'s times start at 0 (its first sample), a CSV's are the log's own."""
    fmt = LogFormat.of(path)
    axes = np.eye(3) if axes is None else np.asarray(axes, np.float64)
    text = _gcsv_text(log, axes, readout_ms) if fmt is LogFormat.GCSV else _csv_text(log)
    with atomic_path(Path(path), replace=replace) as tmp:
        tmp.write_text(text)
    return fmt
