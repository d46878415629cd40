"""What a path holds: a video file, a still image or an image sequence; the stream's facts (VideoInfo); the camera that made it."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from fractions import Fraction
from itertools import islice
from pathlib import Path

from ..errors import RsfixError
from .telemetry import FileCamera

__all__ = ["IMAGE_EXTS", "VIDEO_EXTS", "VideoInfo", "camera_name", "is_video_name", "is_sequence", "is_still_image", "is_video_file", "why_not_video"]


IMAGE_EXTS = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".exr", ".pgm", ".ppm"}


#: Names that mean a video file as an output (anything else without a frame-number field is a folder).
VIDEO_EXTS = {".mp4", ".mkv", ".mov", ".avi", ".webm", ".m4v", ".ts", ".mts", ".m2ts", ".mxf", ".flv", ".wmv",
              ".3gp", ".mpg", ".mpeg", ".ogv", ".y4m", ".gif", ".nut"}


#: Formats PyAV reports for still images: not video even when PyAV can open them.
_IMAGE_DEMUXERS = {"image2", "png_pipe", "jpeg_pipe", "tiff_pipe", "bmp_pipe", "webp_pipe", "ppm_pipe",
                   "pgm_pipe", "exr_pipe", "j2k_pipe", "qoi_pipe"}


def pyav():
    try:
        import av
    except ImportError:  # pragma: no cover - av is a dependency
        raise RsfixError("video needs PyAV: pip install av") from None
    return av


@dataclass(frozen=True)
class VideoInfo:
    """What the source says about itself; ``camera``: the make and model its metadata names, if any;
    ``file_camera``: what the camera wrote about its capture (:mod:`rsfix.media.telemetry`)."""

    width: int
    height: int
    fps: float | None
    frames: int | None
    time_base: Fraction | None = None
    camera: str = ""
    file_camera: FileCamera = FileCamera()
    #: ``frames`` guessed from the duration at the average rate (the file does not say it): a variable frame rate
    #: makes the guess wrong; ``duration_s`` is then what the file says of its length.
    frames_estimated: bool = False
    duration_s: float | None = None


#: Metadata keys that name the camera's make and model (QuickTime/MP4, Android, EXIF-like).
_MAKE_KEYS = ("com.apple.quicktime.make", "make", "com.android.manufacturer", "manufacturer")


_MODEL_KEYS = ("com.apple.quicktime.model", "model", "com.android.model")


def camera_name(metadata: dict) -> str:
    """``"make model"`` from container or stream metadata (empty when it names no camera)."""
    md = {k.lower(): str(v).strip() for k, v in metadata.items()}
    make = next((md[k] for k in _MAKE_KEYS if md.get(k)), "")
    model = next((md[k] for k in _MODEL_KEYS if md.get(k)), "")
    if make and model.lower().startswith(make.lower()):
        make = ""
    return " ".join(x for x in (make, model) if x)


def gopro_name(model: str) -> str:
    """The camera table's name for the model GoPro's settings name (``HERO8 Black`` -> ``GoPro HERO8 Black``)."""
    if not model:
        return ""
    return model if model.lower().startswith("gopro") else f"GoPro {model}"


def is_video_name(spec: str | os.PathLike) -> bool:
    """An output name that means a video file (by its extension)."""
    return Path(str(spec)).suffix.lower() in VIDEO_EXTS


def is_pattern(spec: str | os.PathLike) -> bool:
    """A printf pattern such as ``frames/%05d.png``."""
    return bool(re.search(r"%0?\d*d", str(spec)))


def is_sequence(spec: str | os.PathLike) -> bool:
    """A folder of images or a printf pattern such as ``frames/%05d.png``."""
    return Path(str(spec)).is_dir() or is_pattern(spec)


#: The first bytes of the still-image formats OpenCV reads.
_IMAGE_MAGIC = (b"\x89PNG", b"\xff\xd8\xff", b"BM", b"II*\x00", b"MM\x00*", b"P5", b"P6", b"P2", b"P3",
                b"\x76\x2f\x31\x01")


def is_still_image(path: str | os.PathLike) -> bool:
    """True when the file starts like a still image (PNG, JPEG, BMP, TIFF, PNM, EXR, WebP; not a GIF)."""
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError:
        return False
    return head.startswith(_IMAGE_MAGIC) or (head[:4] == b"RIFF" and head[8:12] == b"WEBP")


def is_video_file(path: str | os.PathLike) -> bool:
    """True when ``path`` is a video file, judged by its content (not its extension); an animated GIF is one."""
    p = Path(path)
    if not p.is_file() or is_still_image(p):
        return False
    av = pyav()
    try:
        with open(p, "rb") as f, av.open(f) as c:  # a file object: any file name works, UTF-8 or not
            if not c.streams.video or c.format.name in _IMAGE_DEMUXERS:
                return False
            if c.format.name == "gif":  # a single-frame GIF is a still
                return sum(1 for _ in islice(c.decode(video=0), 2)) > 1
            return True
    except (av.FFmpegError, OSError, ValueError, UnicodeError):
        return False


def stream_bits(codec_context) -> int:
    """Bits per sample of a decoder's pixel format (8 when it cannot tell)."""
    try:
        fmt = codec_context.format
        return max(int(c.bits) for c in fmt.components) if fmt is not None else 8
    except (AttributeError, ValueError, TypeError):
        return 8


def why_not_video(path: str | os.PathLike) -> str:
    """Why ``path`` is not a video rsfix can read (for messages)."""
    p = Path(path)
    if p.stat().st_size == 0:
        return "the file is empty"
    av = pyav()
    try:
        with open(p, "rb") as f, av.open(f) as c:
            if not c.streams.video:
                return "it holds audio only" if c.streams.audio else "it holds no video stream"
            n = sum(1 for _ in islice(c.decode(video=0), 2))
            return "no frame could be decoded (truncated or corrupt)" if n == 0 else "it is a single image"
    except (av.FFmpegError, OSError, ValueError, UnicodeError) as e:
        return f"neither an image nor a video FFmpeg can open ({e})"
