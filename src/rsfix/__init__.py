"""rsfix: remove rolling-shutter distortion from photos and video.

The library follows the paper's block diagram, one module per block:
:mod:`rsfix.luma` -> :mod:`rsfix.windows` -> :mod:`rsfix.lk` ->
:mod:`rsfix.pmvselect` (together :mod:`rsfix.motion`) -> :mod:`rsfix.scaler`
-> :mod:`rsfix.model` -> :mod:`rsfix.ptransform`, with :mod:`rsfix.timing`
for sensor timing and :mod:`rsfix.simulate` for exact ground truth.
Conventions (axes, units, sign of motion, time origin) are in
``docs/conventions.md``.
"""

from __future__ import annotations

from .correct import Correction, apply_correction, correct_image, plan_correction, velocity_from_preview
from .errors import InputError, NoReliableMotion, RsfixError, TimingError
from .model import RollingShutterModel, anchor_row
from .motion import MotionEstimate, estimate_motion
from .scaler import Velocity, displacement_to_velocity, velocity_to_displacement
from .simulate import MotionPath, render_frame, render_global_shutter, simulate_rolling_shutter
from .timing import EffectiveArea, SensorTiming

__version__ = "0.1.0"

__all__ = [
    "Correction", "apply_correction", "correct_image", "plan_correction", "velocity_from_preview",
    "InputError", "NoReliableMotion", "RsfixError", "TimingError",
    "RollingShutterModel", "anchor_row", "MotionEstimate", "estimate_motion",
    "Velocity", "displacement_to_velocity", "velocity_to_displacement",
    "MotionPath", "render_frame", "render_global_shutter", "simulate_rolling_shutter",
    "EffectiveArea", "SensorTiming", "__version__",
]
