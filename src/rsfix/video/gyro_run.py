"""The global model along the gyroscope: each frame's rows at their own instants, one warp per frame.

The camera's orientation (:class:`rsfix.path.orientation.CameraOrientation`, from a synchronised gyro) states
its turn at every row's read instant, whatever the picture shows; each frame is corrected by the per-pixel map
of :mod:`rsfix.rs.oriented` to the orientation at its anchor instant, or, with stabilisation, to the smoothed
orientation there (the rolling-shutter correction and the stabilisation in one interpolation).  No motion is
searched in the frames.  A frame whose rows are read outside the gyro's span is left as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..lens import Lens
from ..options import CorrectedBy
from ..rs.correct import FrameCorrection, frame_lens
from ..rs.oriented import Optics, oriented_rows
from ..timing import SensorTiming
from .plan import focal_px
from .temporal import FrameMotion

__all__ = ["GyroPlan", "GyroRun", "gyro_plan", "gyro_fixes"]


@dataclass(frozen=True)
class GyroPlan:
    """How frames are corrected along the gyro: the camera's ``orientation``, the output's (``output``: the same,
    or smoothed for stabilisation), the pinhole's ``focal_px`` (the lens's fx with a ``lens``)."""

    orientation: object  # CameraOrientation
    output: object       # CameraOrientation
    focal_px: float
    lens: Lens | None = None
    rectilinear: bool = False
    strength_s: float | None = None  # the smoothing of ``output`` (None: not smoothed)

    def covers(self, time_s: float, t: SensorTiming) -> bool:
        """The gyro knows every row of the frame first read at ``time_s``."""
        return self.orientation.covers(time_s - 0.5 * t.readout_s, time_s + 1.5 * t.readout_s)

    def correction(self, time_s: float, t: SensorTiming, anchor_row: float) -> FrameCorrection | None:
        """The correction of the frame first read at ``time_s`` (None: outside the gyro's span)."""
        if not self.covers(time_s, t):
            return None
        out = self.output.rotations([time_s + anchor_row * t.row_time_s])[0]
        return FrameCorrection(None, oriented_rows(self.orientation, time_s, t.row_time_s, t.rows, out,
                                                   self.optics(t)))

    def optics(self, t: SensorTiming) -> Optics:
        """The lens the frames are seen through."""
        centre = ((t.cols - 1) / 2.0, (t.rows - 1) / 2.0) if self.lens is None else (self.lens.cx, self.lens.cy)
        return Optics(self.focal_px, centre, self.lens, self.rectilinear)

    def derotation(self, smooth_s: float):
        """The path :mod:`rsfix.video.fused` turns the rows to: the output's when it is smoothed (stabilising),
        else the output smoothed by ``smooth_s``."""
        return self.output if self.strength_s is not None else self.output.smoothed(smooth_s)

    def motion(self, index: int, time_s: float, t: SensorTiming, anchor_row: float, used: bool) -> FrameMotion:
        """The frame's :class:`FrameMotion`: the image velocity at the centre and the roll rate the gyro states at
        its anchor instant (``rsfix.rs.rotation.rotation_flow``: ``(-f w_y, f w_x)``, ``w_z``)."""
        w = self.orientation.rate_at(time_s + anchor_row * t.row_time_s)
        v = (float(-self.focal_px * w[1]), float(self.focal_px * w[0]))
        return FrameMotion(index, time_s, None, v if used else (0.0, 0.0), used, 0, roll_rad_s=float(w[2]) if used
                           else 0.0, focal_px=self.focal_px,
                           corrected_by=CorrectedBy.GYRO if used else CorrectedBy.UNCORRECTED)


class GyroRun:
    """Frames in, corrected frames out, one at a time (no frame waits for another): ``write(frame, motion)``."""

    def __init__(self, write, gyro: GyroPlan, timing: SensorTiming, anchor_row: float, framing, warp) -> None:
        self.write, self.gyro, self.timing, self.anchor = write, gyro, timing, anchor_row
        self.framing, self.warp = framing, warp
        self.index = 0

    def push(self, f) -> None:
        k, self.index = self.index, self.index + 1
        fix = self.gyro.correction(f.time_s, self.timing, self.anchor)
        m = self.gyro.motion(k, f.time_s, self.timing, self.anchor, fix is not None)
        self.write(f if fix is None else fix.apply(f, self.framing.matrix(k), self.warp), m)

    def finish(self) -> None:
        pass


def gyro_fixes(gyro: GyroPlan, t: SensorTiming, anchor_row: float, times_s) -> list:
    """Each frame's ``source_points`` (the identity where the gyro does not cover it): what the zoom needs."""
    out = []
    for time_s in np.asarray(times_s, np.float64):
        fix = gyro.correction(float(time_s), t, anchor_row)
        out.append(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) if fix is None else fix.source_points)
    return out


def gyro_plan(orientation, settings, t: SensorTiming, strength_s: float | None = None) -> GyroPlan:
    """The :class:`GyroPlan` of ``orientation`` with the settings' lens (``lens``, else ``hfov_deg``), stabilisation
    (``stabilize``, or ``strength_s`` where given: the orientation smoothed by a Gaussian of that many seconds) and
    ``horizon_lock``."""
    lens = frame_lens(settings, t)
    focal = lens.fx if lens is not None else focal_px(settings, t)
    if focal is None:
        raise InputError("the correction along the gyro maps each row through the lens: give its field of view "
                         "{hfov_deg} (or a {lens})", param="hfov_deg")
    if settings.stabilize_path == "l1":
        raise InputError("the L1 path smooths the image motion vision measures; along the gyro the orientation is "
                         "smoothed by a Gaussian: leave {stabilize_path} out", param="stabilize_path")
    strength = settings.stabilize if strength_s is None or settings.stabilize is None else strength_s
    output = orientation if strength is None else orientation.smoothed(strength)
    if settings.horizon_lock:
        output = output.levelled()
    return GyroPlan(orientation, output, float(focal), lens, bool(settings.undistort), strength)
