"""Video: frames, file and sequence I/O, motion over time, and the streaming correction pipeline."""

from .frames import Frame, RgbFrame, YuvFrame
from .io import SequenceWriter, VideoInfo, VideoWriter, is_sequence, is_video_file, open_source
from .pipeline import Progress, VideoReport, correct_video
from .temporal import FrameMotion, MotionTracker

__all__ = ["Frame", "RgbFrame", "YuvFrame", "SequenceWriter", "VideoInfo", "VideoWriter", "is_sequence",
           "is_video_file", "open_source", "Progress", "VideoReport", "correct_video", "FrameMotion", "MotionTracker"]
