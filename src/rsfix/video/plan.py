"""What a video correction knows before its frames: the plan (timing, zoom, framing, the first pass's motion),
the settings a video takes, and the per-frame models built from them (tracker, the global model's correction).

:class:`~rsfix.video.corrector.Corrector` and :func:`~rsfix.video.pipeline.correct_video` share these."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..lens import focal_from_fov
from ..options import CorrectedBy, CorrectionSettings
from ..rs.correct import FrameCorrection, frame_correction, frame_lens, rotation_field
from ..rs.model import anchor_row
from ..stabilize.framing import Framing
from ..stabilize.smooth import StabilisedPath
from ..timing import SensorTiming
from .temporal import FrameMotion, MotionTracker

__all__ = ["Plan", "fixed_plan", "split_motion", "check_video_settings", "known_motion", "focal_px", "tracker_for",
           "corrections_for"]


@dataclass(frozen=True)
class Plan:
    """What is known before the frames are corrected."""

    timing: SensorTiming      # of the scan-oriented frames
    fps: float                # nominal
    zoom: float
    anchor_row: float
    precomputed: list | None  # every frame's motion, from the first pass (zoom "auto", stabilisation)
    total: int | None
    framing: Framing          # each frame's zoom and stabilising shift
    stabilised: StabilisedPath | None
    bands: list | None        # every pair's bands, from the first pass
    gyro: object = None       # GyroPlan (rsfix.video.gyro_run): the frames corrected along the gyro


def fixed_plan(t: SensorTiming, fps: float, settings: CorrectionSettings, total: int | None = None,
               gyro=None) -> Plan:
    """The plan of a fixed zoom without stabilisation (or with the gyro's): nothing to measure first."""
    zoom = float(settings.zoom)
    return Plan(t, fps, zoom, anchor_row(t, settings.anchor), None, total, Framing(zoom, t.cols, t.rows), None, None,
                gyro)


def check_video_settings(settings: CorrectionSettings, velocity, gyro: bool = False) -> None:
    if settings.horizon_lock and not gyro:
        raise InputError("the horizon lock levels the picture by the accelerometer's gravity: it needs a gyro log with "
                         "an accelerometer, and the correction along it", param="horizon_lock")
    if settings.affine != "exact" or settings.scaler != "exact":
        raise InputError("affine and scaler 'paper' are for still images; video uses the exact model")
    if settings.trajectory == "path" and velocity is not None:
        raise InputError("trajectory 'path' measures the motion within frames: a given velocity works with the other "
                         "trajectories")
    if settings.model.uses_flow and velocity is not None:
        raise InputError("the dense model measures motion per pixel: a given velocity works with the global model")


def split_motion(velocity, settings: CorrectionSettings):
    """``(velocity, orientation)`` of the known motion a video correction was given (``velocity``: a constant
    velocity, or a :class:`~rsfix.path.orientation.CameraOrientation` from a gyro)."""
    if velocity is None or not hasattr(velocity, "rotations"):
        check_video_settings(settings, velocity)
        settings.check_fov_used()
        return velocity, None
    check_video_settings(settings, None, gyro=True)
    return None, velocity


def known_motion(velocity, i: int, time_s: float) -> FrameMotion:
    return FrameMotion(i, time_s, None, tuple(velocity), True, 0)


def focal_px(settings: CorrectionSettings, t: SensorTiming) -> float | None:
    """The lens's focal length in pixels, from the field of view over the stored frame's width."""
    width = t.rows if settings.scan.is_transposed else t.cols
    return None if settings.hfov_deg is None else focal_from_fov(width, settings.hfov_deg)


def tracker_for(settings: CorrectionSettings, t: SensorTiming) -> MotionTracker:
    return MotionTracker(t.row_time_s, smooth=settings.smooth, motion=settings.motion, focal_px=focal_px(settings, t),
                         lens=frame_lens(settings, t), lookahead=0 if settings.latency == "low" else None)


def corrections_for(settings: CorrectionSettings, t: SensorTiming, anchor: float):
    """The function giving a frame's global-model :class:`~rsfix.rs.correct.FrameCorrection` from its
    :class:`FrameMotion`, and what corrected it: the rotation field (``"rotation"``, :mod:`rsfix.rs.rotation`;
    with no motion where the frame has none) where it matters, else the affine (``"constant"``; ``"none"`` where
    the frame has no motion)."""
    focal, lens = focal_px(settings, t), frame_lens(settings, t)

    def correction(m: FrameMotion) -> tuple[FrameCorrection, CorrectedBy]:
        turn = rotation_field(m.velocity_px_s if m.valid else (0.0, 0.0), m.roll_rad_s if m.valid else 0.0,
                              focal if m.focal_px is None else m.focal_px, t, anchor, lens, settings.undistort)
        if (m.valid or settings.undistort) and turn.matters(t.cols, t.rows):
            return frame_correction(None, t, rows=turn), CorrectedBy.ROTATION
        return frame_correction(m.velocity_px_s, t, anchor=settings.anchor), \
            CorrectedBy.CONSTANT if m.valid else CorrectedBy.UNCORRECTED

    return correction
