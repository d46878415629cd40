"""Sensor timing: the per-row readout time tau.

See ``docs/conventions.md`` for the time origin and units.  The readout time
of a frame is ``rows * tau``: the time from the start of row 0 to the start of
row ``rows`` (one past the last), so that a sensor with no blanking has a
readout time equal to the frame period (readout fraction 1.0).  This matches
the paper's Eq. (1), ``tau = (1 - b*F) / (H*F)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .errors import TimingError

__all__ = ["EffectiveArea", "SensorTiming", "TimingSpec"]


def _positive(name: str, value: float, hint: str = "") -> float:
    """``value`` as a float, refused unless finite and above 0 (``hint``: the range to use, said with it)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise TimingError(f"{name} must be a number, got {value!r}{hint}") from None
    if not math.isfinite(value) or value <= 0:
        raise TimingError(f"{name} must be a positive finite number, got {value!r}{hint}")
    return value


def _count(name: str, value: int) -> int:
    if int(value) != value or value < 1:
        raise TimingError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class EffectiveArea:
    """The M x N area at (x1, y1) of the sensor that is kept (the rest is margin).

    Parameters
    ----------
    x1, y1 : int
        Top-left pixel of the area, in sensor pixels.
    width, height : int
        M and N, in pixels.
    """

    x1: int
    y1: int
    width: int
    height: int

    def check_inside(self, cols: int, rows: int) -> None:
        """Raise :class:`TimingError` unless the area lies inside a cols x rows sensor."""
        if self.x1 < 0 or self.y1 < 0 or self.width < 1 or self.height < 1:
            raise TimingError(f"effective area {self} must have x1, y1 >= 0 and a positive size")
        if self.x1 + self.width > cols or self.y1 + self.height > rows:
            raise TimingError(
                f"effective area {self.width}x{self.height} at ({self.x1}, {self.y1}) "
                f"does not fit inside the {cols}x{rows} sensor"
            )


@dataclass(frozen=True)
class SensorTiming:
    """Rolling-shutter timing of one sensor mode.

    Parameters
    ----------
    rows, cols : int
        H and W: rows (including any margin rows) and columns of the read-out frame.
    row_time_s : float
        tau, the time between the starts of two consecutive rows, in seconds.
    fps : float or None
        Frame rate F in frames per second, when known (needed by the scaler).
    area : EffectiveArea or None
        Kept area inside the sensor; ``None`` means the whole frame (no margin,
        so no velocity limits apply).

    Notes
    -----
    Build one with the ``from_*`` constructors, which accept the ways cameras
    and editing tools state timing, and refuse impossible values.
    """

    rows: int
    cols: int
    row_time_s: float
    fps: float | None = None
    area: EffectiveArea | None = None

    def __post_init__(self) -> None:
        _count("rows", self.rows)
        _count("cols", self.cols)
        _positive("row time", self.row_time_s)
        if self.fps is not None:
            _positive("frame rate (fps)", self.fps)
            if self.readout_s > 1.0 / self.fps * (1 + 1e-9):
                raise TimingError(
                    f"readout time {self.readout_s * 1e3:.4g} ms is longer than the frame period "
                    f"{1e3 / self.fps:.4g} ms at {self.fps:g} fps: check the readout time and fps"
                )
        if self.area is not None:
            self.area.check_inside(self.cols, self.rows)

    @property
    def readout_s(self) -> float:
        """Readout time of the whole frame, ``rows * tau``, in seconds."""
        return self.rows * self.row_time_s

    @property
    def readout_fraction(self) -> float | None:
        """Readout time as a fraction of the frame period, when fps is known."""
        return None if self.fps is None else self.readout_s * self.fps

    # -- constructors -----------------------------------------------------
    @classmethod
    def from_readout_ms(cls, rows: int, cols: int, readout_ms: float, *, fps: float | None = None,
                        area: EffectiveArea | None = None) -> "SensorTiming":
        """Timing from the readout time of the frame (``rows * tau``) in milliseconds."""
        readout_ms = _positive("readout time (ms)", readout_ms)
        return cls(rows, cols, readout_ms / 1e3 / _count("rows", rows), fps, area)

    @classmethod
    def from_readout_fraction(cls, rows: int, cols: int, fraction: float, fps: float, *,
                              area: EffectiveArea | None = None) -> "SensorTiming":
        """Timing from readout time / frame period (After Effects' "rolling shutter rate",
        Deshaker's "amount"), in (0, 1]."""
        fraction = _positive("readout fraction", fraction, " (use a value in (0, 1]: the share of the frame period "
                                                           "the rows take to read)")
        fps = _positive("frame rate (fps)", fps)
        if fraction > 1.0:
            raise TimingError(
                f"readout fraction {fraction:g} is above 1: the readout cannot last longer "
                "than the frame period (use a value in (0, 1])"
            )
        return cls(rows, cols, fraction / (fps * _count("rows", rows)), fps, area)

    @classmethod
    def from_blank(cls, rows: int, cols: int, fps: float, blank_s: float, *,
                   area: EffectiveArea | None = None) -> "SensorTiming":
        """The paper's Eq. (1): ``tau = (1 - b*F) / (H*F)`` with blank time b in seconds."""
        fps = _positive("frame rate (fps)", fps)
        try:
            blank_s = float(blank_s)
        except (TypeError, ValueError):
            raise TimingError(f"blank time must be a number, got {blank_s!r}") from None
        if not math.isfinite(blank_s) or blank_s < 0:
            raise TimingError(f"blank time must be a finite number >= 0, got {blank_s!r}")
        if blank_s * fps >= 1.0:
            raise TimingError(
                f"blank time {blank_s * 1e3:.4g} ms times frame rate {fps:g} is {blank_s * fps:.4g} "
                ">= 1: the blank would fill the whole frame period; the blank must be shorter "
                f"than {1e3 / fps:.4g} ms"
            )
        rows = _count("rows", rows)
        return cls(rows, cols, (1.0 - blank_s * fps) / (rows * fps), fps, area)

    @classmethod
    def from_pixel_clock(cls, rows: int, cols: int, pixel_clock_hz: float, *,
                         fps: float | None = None, line_length: int | None = None,
                         area: EffectiveArea | None = None) -> "SensorTiming":
        """Row time from the pixel clock: ``tau = W / f`` (W = ``line_length`` or ``cols``)."""
        f = _positive("pixel clock (Hz)", pixel_clock_hz)
        w = _count("line length", line_length if line_length is not None else cols)
        return cls(rows, cols, w / f, fps, area)

    def rescaled(self, rows: int, cols: int) -> "SensorTiming":
        """The same readout time spread over another number of rows (a preview or capture mode), no area."""
        if (rows, cols) == (self.rows, self.cols):
            return replace(self, area=None)
        return SensorTiming(rows, cols, self.readout_s / rows, self.fps, None)


@dataclass(frozen=True)
class TimingSpec:
    """The timing as a user states it, before the frame's size (and, for video, its rate) is known.

    Give exactly one of ``readout_ms``, ``readout_fraction`` (of the frame period), ``blank_ms`` (the
    paper's Eq. 1) or ``pixel_clock_hz``.  ``fps`` is the frame rate if the user gives it (a video file
    says its own; see :meth:`resolve`); ``area`` the effective area (velocity limits).
    """

    readout_ms: float | None = None
    readout_fraction: float | None = None
    blank_ms: float | None = None
    pixel_clock_hz: float | None = None
    fps: float | None = None
    area: EffectiveArea | None = None

    def __post_init__(self) -> None:
        given = [v is not None for v in (self.readout_ms, self.readout_fraction, self.blank_ms, self.pixel_clock_hz)]
        if sum(given) != 1:
            raise TimingError("give exactly one of readout_ms, readout_fraction, blank_ms and pixel_clock_hz")

    def resolve(self, rows: int, cols: int, fps: float | None = None) -> SensorTiming:
        """The :class:`SensorTiming` of a rows x cols frame; ``fps`` is used when the spec has none."""
        f = self.fps if self.fps is not None else fps
        a = self.area
        if self.readout_ms is not None:
            return SensorTiming.from_readout_ms(rows, cols, self.readout_ms, fps=f, area=a)
        if self.readout_fraction is not None:
            if f is None:
                raise TimingError("{readout_fraction} needs the frame rate ({fps}): it is a fraction of the frame "
                                  "period", param="fps")
            return SensorTiming.from_readout_fraction(rows, cols, self.readout_fraction, f, area=a)
        if self.blank_ms is not None:
            if f is None:
                raise TimingError("{blank_ms} needs the frame rate ({fps}): row time = (1 - b F) / (H F)", param="fps")
            return SensorTiming.from_blank(rows, cols, f, self.blank_ms / 1e3, area=a)
        return SensorTiming.from_pixel_clock(rows, cols, self.pixel_clock_hz, fps=f, area=a)
