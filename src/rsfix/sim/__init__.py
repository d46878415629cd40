"""Ground truth and evaluation: the exact simulator, metrics, real-pair evaluation, the paper's experiment, the demo."""

from .metrics import psnr, ssim
from .simulate import MotionPath, render_clip, render_frame, render_global_shutter, simulate_rolling_shutter

__all__ = ["psnr", "ssim", "MotionPath", "render_clip", "render_frame", "render_global_shutter",
           "simulate_rolling_shutter"]
