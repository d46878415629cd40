"""rsfix: remove rolling-shutter distortion from photos and video.

The packages follow the paper's block diagram: :mod:`rsfix.image` (luma, sampling) ->
:mod:`rsfix.motion` (windows -> Lucas-Kanade -> PMVselect) -> :mod:`rsfix.rs` (scaler -> model ->
PTransform) for the global model, :mod:`rsfix.dense` for the per-pixel one; :mod:`rsfix.still` and
:mod:`rsfix.video` correct stills and clips with either; :mod:`rsfix.sim` simulates exactly and
evaluates.  Settings: :mod:`rsfix.options`, timing: :mod:`rsfix.timing`.  Conventions (axes, units,
sign of motion, time origin): ``docs/conventions.md``; layout: ``docs/architecture.md``.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

__version__ = "0.1.0"

#: Where each public name lives; loaded on first use (``import rsfix`` stays light, so the command line starts
#: fast and Ctrl-C during its start is handled).
_WHERE = {
    "InputError": "errors", "NoReliableMotion": "errors", "RsfixError": "errors", "TimingError": "errors",
    "MotionEstimate": "motion.detector", "estimate_motion": "motion.detector",
    "ReadoutEstimate": "readout.estimate", "estimate_readout": "readout.estimate",
    "CorrectionSettings": "options", "EncodeOptions": "options", "MotionOptions": "options", "VideoInput": "options",
    "WarpOptions": "options",
    "Correction": "rs.correct", "velocity_from_preview": "rs.correct",
    "RollingShutterModel": "rs.model", "anchor_row": "rs.model",
    "Velocity": "rs.scaler", "displacement_to_velocity": "rs.scaler", "velocity_to_displacement": "rs.scaler",
    "MotionPath": "sim.simulate", "render_frame": "sim.simulate", "render_global_shutter": "sim.simulate",
    "simulate_rolling_shutter": "sim.simulate",
    "Preview": "still", "StillResult": "still", "correct_still": "still",
    "EffectiveArea": "timing", "SensorTiming": "timing", "TimingSpec": "timing",
    "Corrected": "video.corrector", "Corrector": "video.corrector",
    "VideoReport": "video.pipeline", "correct_video": "video.pipeline",
}

#: Deprecated (a still is corrected by ``correct_still``): importable for one release, they warn when called.
_DEPRECATED = {"apply_correction": "rs.correct", "correct_image": "rs.correct", "plan_correction": "rs.correct"}

__all__ = [*_WHERE, "cameras", "__version__"]


def __getattr__(name: str):
    if name == "cameras":
        return import_module(".cameras", __name__)
    where = _WHERE.get(name) or _DEPRECATED.get(name)
    if where is not None:
        value = getattr(import_module("." + where, __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rsfix' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and editors: the same names, imported eagerly
    from . import cameras
    from .errors import InputError, NoReliableMotion, RsfixError, TimingError
    from .motion.detector import MotionEstimate, estimate_motion
    from .options import (
        CorrectionSettings,
        EncodeOptions,
        MotionOptions,
        VideoInput,
        WarpOptions,
    )
    from .readout.estimate import ReadoutEstimate, estimate_readout
    from .rs.correct import Correction, velocity_from_preview
    from .rs.model import RollingShutterModel, anchor_row
    from .rs.scaler import Velocity, displacement_to_velocity, velocity_to_displacement
    from .sim.simulate import (
        MotionPath,
        render_frame,
        render_global_shutter,
        simulate_rolling_shutter,
    )
    from .still import Preview, StillResult, correct_still
    from .timing import EffectiveArea, SensorTiming, TimingSpec
    from .video.corrector import Corrected, Corrector
    from .video.pipeline import VideoReport, correct_video
