"""The paper's global model: scaler (displacement to velocity), rolling-shutter model, rotation field, scan
direction, PTransform."""

from .correct import Correction, apply_correction, correct_image, plan_correction, velocity_from_preview
from .scan import from_scan, to_scan
from .model import RollingShutterModel, accelerating_source_map, anchor_row
from .scaler import Velocity, displacement_to_velocity, exact_velocity, velocity_to_displacement

__all__ = ["Correction", "apply_correction", "correct_image", "plan_correction", "velocity_from_preview",
           "from_scan", "to_scan", "RollingShutterModel", "accelerating_source_map",
           "anchor_row", "Velocity", "displacement_to_velocity", "exact_velocity", "velocity_to_displacement"]
