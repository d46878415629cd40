"""Ground truth: the exact rolling-shutter simulator (a moving or turning camera, pinhole or fisheye) and
the demo."""

from .simulate import (
           MotionPath,
           render_clip,
           render_frame,
           render_global_shutter,
           simulate_rolling_shutter,
)

__all__ = ["MotionPath", "render_clip", "render_frame", "render_global_shutter",
           "simulate_rolling_shutter"]
