"""The paper's global model: scaler (displacement to velocity), rolling-shutter model, framing, PTransform."""

from .correct import Correction, apply_correction, correct_image, plan_correction, velocity_from_preview
from .framing import auto_zoom, from_scan, to_scan, zoom_matrix
from .model import RollingShutterModel, accelerating_source_map, anchor_row
from .scaler import Velocity, displacement_to_velocity, exact_velocity, velocity_to_displacement

__all__ = ["Correction", "apply_correction", "correct_image", "plan_correction", "velocity_from_preview",
           "auto_zoom", "from_scan", "to_scan", "zoom_matrix", "RollingShutterModel", "accelerating_source_map",
           "anchor_row", "Velocity", "displacement_to_velocity", "exact_velocity", "velocity_to_displacement"]
