"""The paper's global model: scaler (displacement to velocity), rolling-shutter model, rotation field, scan
direction, PTransform (:func:`frame_correction`; ``apply_correction``, ``correct_image`` and ``plan_correction`` are
deprecated: :func:`rsfix.still.correct_still`)."""

from .correct import (  # noqa: F401 (deprecated, kept one release)
           Correction,
           FrameCorrection,
           apply_correction,
           correct_image,
           frame_correction,
           plan_correction,
           velocity_from_preview,
)
from .model import RollingShutterModel, accelerating_source_map, anchor_row
from .scaler import (
           Velocity,
           displacement_to_velocity,
           exact_velocity,
           velocity_to_displacement,
)
from .scan import from_scan, to_scan

__all__ = ["Correction", "FrameCorrection", "frame_correction", "velocity_from_preview",
           "from_scan", "to_scan", "RollingShutterModel", "accelerating_source_map",
           "anchor_row", "Velocity", "displacement_to_velocity", "exact_velocity", "velocity_to_displacement"]
