"""rsfix: remove rolling-shutter distortion from photos and video.

The packages follow the paper's block diagram: :mod:`rsfix.image` (luma, sampling) ->
:mod:`rsfix.motion` (windows -> Lucas-Kanade -> PMVselect) -> :mod:`rsfix.rs` (scaler -> model ->
PTransform) for the global model, :mod:`rsfix.dense` for the per-pixel one; :mod:`rsfix.still` and
:mod:`rsfix.video` correct stills and clips with either; :mod:`rsfix.sim` simulates exactly and
evaluates.  Settings: :mod:`rsfix.options`, timing: :mod:`rsfix.timing`.  Conventions (axes, units,
sign of motion, time origin): ``docs/conventions.md``; layout: ``docs/architecture.md``.
"""

from __future__ import annotations

from .errors import InputError, NoReliableMotion, RsfixError, TimingError
from . import cameras
from .motion.detector import MotionEstimate, estimate_motion
from .path.readout import ReadoutEstimate, estimate_readout
from .options import CorrectionSettings, EncodeOptions, MotionOptions, VideoInput, WarpOptions
from .rs.correct import Correction, apply_correction, correct_image, plan_correction, velocity_from_preview
from .rs.model import RollingShutterModel, anchor_row
from .rs.scaler import Velocity, displacement_to_velocity, velocity_to_displacement
from .sim.simulate import MotionPath, render_frame, render_global_shutter, simulate_rolling_shutter
from .still import Preview, StillResult, correct_still
from .timing import EffectiveArea, SensorTiming, TimingSpec
from .video.corrector import Corrected, Corrector
from .video.pipeline import VideoReport, correct_video

__version__ = "0.1.0"

__all__ = [
    "InputError", "NoReliableMotion", "RsfixError", "TimingError", "MotionEstimate", "estimate_motion",
    "CorrectionSettings", "EncodeOptions", "MotionOptions", "VideoInput", "WarpOptions",
    "Correction", "apply_correction", "correct_image", "plan_correction", "velocity_from_preview",
    "RollingShutterModel", "anchor_row", "Velocity", "displacement_to_velocity", "velocity_to_displacement",
    "MotionPath", "render_frame", "render_global_shutter", "simulate_rolling_shutter",
    "Preview", "StillResult", "correct_still", "EffectiveArea", "SensorTiming", "TimingSpec",
    "VideoReport", "correct_video", "Corrector", "Corrected", "cameras", "ReadoutEstimate", "estimate_readout", "__version__",
]
