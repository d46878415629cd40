"""The dense model: a velocity per pixel from optical flow to the neighbouring frames.

flow (DIS, after a homography pre-alignment or from a coarse translation) -> velocity (the per-pixel
scaler) -> trajectories (how a pixel moves to the anchor instant) -> maps (the per-pixel model) -> views
(neighbours blended in).
"""

from .correct import (
           DENSE,
           DenseCorrection,
           correct_dense,
           correct_dense_from_preview,
           correct_frame,
)
from .flow import dense_flow, dense_flow_both
from .maps import DenseMaps, dense_maps, dense_source_map, neighbour_maps
from .rigid import RigidMotion, fit_rigid_motion, rigid_velocity
from .settings import QUALITY, DenseSettings, FlowSettings, dense_settings
from .trajectories import accelerating_velocity, rigid_change
from .velocity import (
           NeighbourFlow,
           VelocityField,
           measure_flows,
           velocity_field,
           velocity_from_flows,
)
from .views import combine_views, view_fractions

__all__ = ["DENSE", "DenseCorrection", "correct_frame", "correct_dense", "correct_dense_from_preview", "dense_flow", "dense_flow_both", "DenseMaps",
           "dense_maps", "dense_source_map", "neighbour_maps", "RigidMotion", "fit_rigid_motion", "rigid_velocity", "QUALITY", "DenseSettings", "FlowSettings", "dense_settings", "accelerating_velocity",
           "rigid_change", "NeighbourFlow", "VelocityField", "measure_flows", "velocity_field",
           "velocity_from_flows", "combine_views", "view_fractions"]
