"""Clips corrected: motion over time, cuts, jello, the plan, the streaming Corrector and correct_video
(files: :mod:`rsfix.media`)."""

from .pipeline import Progress, VideoReport, correct_video
from .temporal import FrameMotion, MotionTracker

__all__ = ["Progress", "VideoReport", "correct_video", "FrameMotion", "MotionTracker"]
