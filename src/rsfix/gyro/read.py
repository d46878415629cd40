"""Reading a gyroscope log: the camera's own (embedded in the file) or a separate one.

- Embedded gyros (GoPro, Sony, DJI, Insta360, ...) and Gyroflow's ``.gcsv`` logs are read by Gyroflow's
  ``telemetry-parser`` (the optional extra ``gyro``: ``pip install 'rsfix[gyro]'``).  Its normalised axes are
  the camera's (up, left, back); rsfix turns them into the camera axes of ``docs/conventions.md`` (x right,
  y down, z forward): ``w = (-g_y, -g_x, -g_z)``, checked on a GoPro MAX file against its own orientation
  quaternions (0.03 degrees rms) and against optical flow (correlation 0.95-0.98 per axis).
- A CSV log whose header names its columns: ``t`` (seconds), ``gx, gy, gz`` (rad/s), in any order, and
  optionally ``ax, ay, az`` (m/s^2), as phone logging apps write.  Its axes are the phone's IMU's, not yet the
  camera's (``GyroLog.axes`` says so): synchronisation finds the mapping.

Times are the log's own clock; where the log starts relative to the video is found by synchronisation.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["GyroAxes", "GyroLog", "read_gyro", "embedded_gyro", "read_csv_log", "read_frame_times", "frame_rate_of_times",
           "CAMERA_FROM_NORMALISED", "TIME_UNITS"]

#: telemetry-parser's normalised axes (up, left, back) to the camera axes (x right, y down, z forward).
CAMERA_FROM_NORMALISED = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: The CSV columns a log must have, and those it may have.
CSV_GYRO, CSV_ACCEL = ("t", "gx", "gy", "gz"), ("ax", "ay", "az")
#: The units a frame-times file may be in (its numbers times the factor are seconds), tried in this order.
TIME_UNITS = (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9))
#: Header names of a frame-times file's time column.
_TIME_NAMES = ("t", "time", "time_s", "timestamp", "timestamp_s", "t_s", "ts")


class GyroAxes(str, Enum):
    """The axes a log's rates are in."""

    CAMERA = "camera"  #: the camera's (docs/conventions.md), as the parser states them for the file
    IMU = "imu"  #: the logging device's own, unknown relative to the camera (synchronisation finds them)


@dataclass(frozen=True)
class GyroLog:
    """Angular rate samples (and the accelerometer's, where there is one) with their times.

    Attributes
    ----------
    t_s : ndarray of shape (N,)
        Sample times in seconds of the log's clock, increasing.
    rate_rad_s : ndarray of shape (N, 3)
        Angular rate in rad/s about the axes ``axes`` says, right-handed.
    accel_m_s2 : ndarray of shape (N, 3) or None
        Specific force in m/s^2, same axes (at rest it points up: about (0, -9.8, 0) for a level camera).
    axes : GyroAxes
    source : str
        Where it came from, for messages (``"embedded (GoPro Max)"``, ``"log.csv"``).
    """

    t_s: np.ndarray
    rate_rad_s: np.ndarray
    accel_m_s2: np.ndarray | None
    axes: GyroAxes
    source: str

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, np.float64).ravel()
        w = np.asarray(self.rate_rad_s, np.float64).reshape(-1, 3)
        if len(t) < 2 or len(t) != len(w):
            raise InputError(f"{self.source}: a gyro log needs at least two samples, each a time and three rates")
        if not (np.isfinite(t).all() and np.isfinite(w).all()):
            raise InputError(f"{self.source}: the gyro log holds values that are not numbers (NaN or inf)")
        if (np.diff(t) <= 0).any():
            raise InputError(f"{self.source}: the gyro log's times must increase (sample {int(np.argmin(np.diff(t)))}"
                             " does not come after the one before it)")
        a = None if self.accel_m_s2 is None else np.asarray(self.accel_m_s2, np.float64).reshape(-1, 3)
        if a is not None and len(a) != len(t):
            raise InputError(f"{self.source}: the accelerometer has {len(a)} samples for {len(t)} gyro samples")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "rate_rad_s", w)
        object.__setattr__(self, "accel_m_s2", a)
        object.__setattr__(self, "axes", GyroAxes(self.axes))

    @property
    def rate_hz(self) -> float:
        """Mean sample rate."""
        return float((len(self.t_s) - 1) / (self.t_s[-1] - self.t_s[0]))

    @property
    def samples(self) -> int:
        return len(self.t_s)


def _parser():
    try:
        import telemetry_parser
    except ImportError:
        raise InputError("reading a camera's gyroscope needs Gyroflow's telemetry-parser (wheels for CPython "
                         "3.10-3.12): pip install 'rsfix[gyro]' (or pip install telemetry-parser)",
                         param="gyro") from None
    return telemetry_parser


def _from_parser(path: str, what: str) -> GyroLog | None:
    """The gyro telemetry-parser finds in ``path``, or None where the file holds no telemetry."""
    tp = _parser()
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        raise InputError(f"{path.encode('utf-8', 'surrogateescape').decode('utf-8', 'replace')}: telemetry-parser "
                         "reads only file names that are UTF-8: rename the file to read its gyro", param="gyro") from None
    try:
        parser = tp.Parser(path)  # a str: it refuses a Path
        imu = [s for s in parser.normalized_imu() if s.get("gyro") is not None]
    except OSError:  # "Unsupported file format": no telemetry it knows
        return None
    except BaseException as e:  # its Rust panics derive from BaseException
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        raise InputError(f"{path}: telemetry-parser could not read the {what} ({type(e).__name__}: {e})") from None
    if not imu:
        return None
    t = np.array([s["timestamp_ms"] for s in imu], np.float64) / 1e3
    w = np.radians(np.array([s["gyro"] for s in imu], np.float64)) @ CAMERA_FROM_NORMALISED.T
    acc = None
    if all(s.get("accl") is not None for s in imu):
        acc = np.array([s["accl"] for s in imu], np.float64) @ CAMERA_FROM_NORMALISED.T
    camera, model = parser.camera or "", parser.model or ""
    name = (model if camera and model.startswith(camera) else f"{camera} {model}".strip()) or "telemetry"
    return GyroLog(t, w, acc, GyroAxes.CAMERA, f"{what} ({name})")


def embedded_gyro(video: str | os.PathLike) -> GyroLog | None:
    """The gyroscope a camera embedded in its file, or None where it embedded none (or telemetry-parser is not
    installed: nothing to read it with, which :func:`read_gyro` says when asked for a log)."""
    try:
        _parser()
    except InputError:
        return None
    return _from_parser(os.fsdecode(video), "embedded gyro")


def read_csv_log(path: str | os.PathLike) -> GyroLog:
    """A CSV log whose header names ``t, gx, gy, gz`` (s, rad/s; any order, any case) and optionally
    ``ax, ay, az`` (m/s^2)."""
    p = Path(path)
    with open(p, newline="", encoding="utf-8", errors="replace") as f:
        rows = list(csv.reader(line for line in f if line.strip() and not line.lstrip().startswith("#")))
    if not rows:
        raise InputError(f"{p}: the gyro log is empty")
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in CSV_GYRO if c not in header]
    if missing:
        raise InputError(f"{p}: a CSV gyro log needs a header naming its columns t, gx, gy, gz (seconds, rad/s; "
                         f"any order; ax, ay, az optional): {', '.join(missing)} missing from {rows[0]!r}. A log "
                         "without a header (wx, wy, wz, t a line): add the line 'gx,gy,gz,t' on top", param="gyro")
    try:
        data = np.array([[float(r[header.index(c)]) for c in CSV_GYRO + CSV_ACCEL if c in header] for r in rows[1:]])
    except (ValueError, IndexError):
        raise InputError(f"{p}: a row of the gyro log is not numbers in every column of its header") from None
    if data.ndim != 2 or len(data) < 2:
        raise InputError(f"{p}: the gyro log holds fewer than two samples")
    has_accel = all(c in header for c in CSV_ACCEL)
    return GyroLog(data[:, 0], data[:, 1:4], data[:, 4:7] if has_accel else None, GyroAxes.IMU, p.name)


def read_gyro(path: str | os.PathLike) -> GyroLog:
    """A gyro log from ``path``: a CSV with a header (:func:`read_csv_log`), or a Gyroflow ``.gcsv`` log or a
    camera file, through telemetry-parser."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such gyro log", param="gyro")
    if p.suffix.lower() in (".csv", ".txt"):
        return read_csv_log(p)
    log = _from_parser(os.fsdecode(p), "gyro log")
    if log is None:
        raise InputError(f"{p}: telemetry-parser finds no gyroscope in it: give a Gyroflow .gcsv log, a camera file "
                         "with an embedded gyro, or a CSV with a header (t, gx, gy, gz)", param="gyro")
    return log


def _time_column(rows: list[list[str]], p: Path) -> np.ndarray:
    """The time column of a frame-times file's rows: the only one, the one its header names, or the second of
    (index, time)."""
    header = None
    if rows and not _is_number(rows[0][0]):
        header, rows = [h.strip().lower() for h in rows[0]], rows[1:]
    try:
        data = np.array([[float(v) for v in r] for r in rows], np.float64)
    except ValueError:
        raise InputError(f"{p}: a line of the frame times is not numbers", param="frame_times") from None
    if data.ndim != 2 or len(data) < 2:
        raise InputError(f"{p}: the frame times need one line per frame, two frames at the least", param="frame_times")
    if data.shape[1] == 1:
        return data[:, 0]
    named = [i for i, h in enumerate(header or ()) if h in _TIME_NAMES]
    if named:
        return data[:, named[0]]
    if data.shape[1] == 2 and np.array_equal(data[:, 0], data[0, 0] + np.arange(len(data))):
        return data[:, 1]  # an index column, then the time
    raise InputError(f"{p}: the frame times have {data.shape[1]} columns: give one time a line, or an index and the "
                     f"time, or a header naming the time column ({', '.join(_TIME_NAMES)})", param="frame_times")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _raw_frame_times(path: str | os.PathLike) -> np.ndarray:
    """The time column of a frame-times file, in its own unit (:func:`read_frame_times`)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such frame-times file", param="frame_times")
    with open(p, encoding="utf-8", errors="replace") as f:
        lines = [ln.strip() for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    rows = [[v for v in ln.replace(",", " ").replace(";", " ").split()] for ln in lines]
    t = _time_column(rows, p)
    if not np.isfinite(t).all() or (np.diff(t) <= 0).any():
        raise InputError(f"{p}: the frame times must be numbers that increase, one frame a line", param="frame_times")
    return t


def frame_rate_of_times(path: str | os.PathLike) -> float | None:
    """The frame rate a frame-times file states (one over the median interval), in the unit (s, ms, us or ns) that
    makes it 1 to 1000 frames a second; None where none does or there are fewer than two times."""
    t = _raw_frame_times(path)
    if len(t) < 2:
        return None
    step = float(np.median(np.diff(t)))
    for _, scale in TIME_UNITS:
        if 1.0 <= 1.0 / (step * scale) <= 1000.0:
            return 1.0 / (step * scale)
    return None


def read_frame_times(path: str | os.PathLike, log: GyroLog) -> np.ndarray:
    """When each frame's first row was read, in seconds of ``log``'s clock, from a file of one time a line (an
    index column before it, or a header naming it, is taken too; commas, spaces or tabs between columns).  The
    unit (s, ms, us or ns) is the first that puts half the frames or more within the log's span (1 s either side).
    """
    p = Path(path)
    t = _raw_frame_times(p)
    lo, hi = log.t_s[0] - 1.0, log.t_s[-1] + 1.0
    for _, scale in TIME_UNITS:
        if np.mean((t * scale >= lo) & (t * scale <= hi)) >= 0.5:
            return t * scale
    raise InputError(f"{p}: the frame times ({t[0]:.6g}-{t[-1]:.6g}) fall within the gyro log's clock "
                     f"({log.t_s[0]:.6g}-{log.t_s[-1]:.6g} s) in none of s, ms, us or ns: they must be times on the "
                     "log's own clock", param="frame_times")
