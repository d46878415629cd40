"""Video and image-sequence input/output (frames: :mod:`rsfix.video.frames`).

Writers are atomic: they write to a
temporary file or folder beside the target and rename it when complete, so an
error or Ctrl-C leaves no partial output.

Video specifics (PyAV / FFmpeg): the output keeps the input's time base and
every frame's timestamp (variable frame rate too), the rotation (display
matrix), container and stream metadata; audio, subtitle and data streams are
copied packet by packet without re-encoding when the output container takes
them.  Odd frame sizes are padded by one replicated row or column, since
4:2:0 encoders need even sizes.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from itertools import islice

import numpy as np
from typing import Iterator


from ..errors import InputError, RsfixError
from ..image.io import atomic_path, default_mode, read_image, write_image
from .frames import RgbFrame, YuvFrame, plane_array, rgb_to_yuv420

__all__ = ["VideoInfo", "camera_name", "is_still_image", "is_video_file", "is_video_name", "why_not_video",
           "is_sequence", "open_source", "VideoSource", "SequenceSource", "VideoWriter", "SequenceWriter",
           "check_encoder", "IMAGE_EXTS", "VIDEO_EXTS"]

IMAGE_EXTS = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".exr", ".pgm", ".ppm"}
#: Names that mean a video file as an output (anything else without a frame-number field is a folder).
VIDEO_EXTS = {".mp4", ".mkv", ".mov", ".avi", ".webm", ".m4v", ".ts", ".mts", ".m2ts", ".mxf", ".flv", ".wmv",
              ".3gp", ".mpg", ".mpeg", ".ogv", ".y4m", ".gif", ".nut"}
#: Formats PyAV reports for still images: not video even when PyAV can open them.
_IMAGE_DEMUXERS = {"image2", "png_pipe", "jpeg_pipe", "tiff_pipe", "bmp_pipe", "webp_pipe", "ppm_pipe",
                   "pgm_pipe", "exr_pipe", "j2k_pipe", "qoi_pipe"}


def _av():
    try:
        import av
    except ImportError:  # pragma: no cover - av is a dependency
        raise RsfixError("video needs PyAV: pip install av") from None
    return av


@dataclass(frozen=True)
class VideoInfo:
    """What the source says about itself; ``camera``: the make and model its metadata names, if any."""

    width: int
    height: int
    fps: float | None
    frames: int | None
    time_base: Fraction | None = None
    camera: str = ""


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


def is_video_name(spec: str | os.PathLike) -> bool:
    """An output name that means a video file (by its extension)."""
    return Path(str(spec)).suffix.lower() in VIDEO_EXTS


def is_sequence(spec: str | os.PathLike) -> bool:
    """A folder of images or a printf pattern such as ``frames/%05d.png``."""
    s = str(spec)
    return Path(s).is_dir() or bool(re.search(r"%0?\d*d", s))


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
    av = _av()
    try:
        with open(p, "rb") as f, av.open(f) as c:  # a file object: any file name works, UTF-8 or not
            if not c.streams.video or c.format.name in _IMAGE_DEMUXERS:
                return False
            if c.format.name == "gif":  # a single-frame GIF is a still
                return sum(1 for _ in islice(c.decode(video=0), 2)) > 1
            return True
    except (av.FFmpegError, OSError, ValueError, UnicodeError):
        return False


def _bits(codec_context) -> int:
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
    av = _av()
    try:
        with open(p, "rb") as f, av.open(f) as c:
            if not c.streams.video:
                return "it holds audio only" if c.streams.audio else "it holds no video stream"
            n = sum(1 for _ in islice(c.decode(video=0), 2))
            return "no frame could be decoded (truncated or corrupt)" if n == 0 else "it is a single image"
    except (av.FFmpegError, OSError, ValueError, UnicodeError) as e:
        return f"neither an image nor a video FFmpeg can open ({e})"


# -- sources ---------------------------------------------------------------------------

class VideoSource:
    """Decode the video stream of a file; remember the other streams for copying."""

    def __init__(self, path: str | os.PathLike):
        av = _av()
        self.path = Path(path)
        self._file = open(self.path, "rb")  # a file object: any file name works, UTF-8 or not
        try:
            self.container = av.open(self._file)
        except (av.FFmpegError, ValueError) as e:
            self._file.close()
            raise InputError(f"{self.path}: not a readable video ({e})") from None
        if not self.container.streams.video:
            self.container.close()
            self._file.close()
            what = "audio only" if self.container.streams.audio else "no video stream"
            raise InputError(f"{self.path}: {what}: a video to correct needs a video stream")
        self.stream = self.container.streams.video[0]
        self.stream.thread_type = "AUTO"
        cc = self.stream.codec_context
        fps = self.stream.average_rate or self.stream.guessed_rate
        frames = self.stream.frames or None
        if not frames and self.stream.duration and fps:
            frames = int(round(float(self.stream.duration * self.stream.time_base) * float(fps)))
        camera = camera_name({**self.stream.metadata, **self.container.metadata})
        self.info = VideoInfo(cc.width, cc.height, float(fps) if fps else None, frames, self.stream.time_base, camera)
        self.rotation = 0.0  # degrees counter-clockwise, known once the first frame is decoded
        #: Bits per sample of the decoded video: 8, or 10 for anything deeper (kept through the correction)
        self.bit_depth = 10 if _bits(cc) > 8 else 8

    def close(self) -> None:
        self.container.close()
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def frames(self, on_packet=None) -> Iterator[YuvFrame]:
        """Decoded frames as YUV 4:2:0 planes; other streams' packets go to ``on_packet``."""
        av = _av()
        tb = self.stream.time_base
        fps = self.info.fps or 30.0
        index = 0
        try:
            for packet in self.container.demux():
                if packet.stream.index != self.stream.index:
                    if on_packet is not None and packet.dts is not None:
                        on_packet(packet)
                    continue
                for f in packet.decode():
                    yield self._convert(f, tb, fps, index)
                    index += 1
        except av.FFmpegError as e:
            raise InputError(f"{self.path}: the video is corrupt or truncated after {index} frames ({e})") from None
        if index == 0:
            raise InputError(f"{self.path}: no video frame could be decoded (corrupt or truncated file)")

    def _convert(self, f, tb, fps, index) -> YuvFrame:
        if index == 0:
            self.rotation = float(getattr(f, "rotation", 0) or 0)
        deep = self.bit_depth > 8
        if f.format.name not in (("yuv420p10le",) if deep else ("yuv420p", "yuvj420p")):
            f = f.reformat(format="yuv420p10le" if deep else "yuv420p")
        y, u, v = (plane_array(p, np.uint16 if deep else np.uint8) for p in f.planes[:3])
        pts = f.pts
        t = float(pts * tb) if pts is not None and tb is not None else index / fps
        # the views share the decoded frame's buffers, which stay ours while the
        # frame object is referenced (FFmpeg's buffers are reference counted)
        return YuvFrame(y, u, v, t, pts, keepalive=f, bit_depth=10 if deep else 8)


def _pattern_regex(name: str) -> re.Pattern:
    """A printf pattern's file name (``frame_%04d.png``) as a regular expression with the number as a group."""
    m = re.search(r"%0?(\d*)d", name)
    width = m.group(1)
    number = r"(\d+)" if not width else rf"(\d{{{width},}})"
    return re.compile(re.escape(name[:m.start()]) + number + re.escape(name[m.end():]) + "$")


def _pattern_files(spec: str) -> list[Path]:
    """The files of a printf pattern, in the order of their numbers, from the first one found on (no gaps)."""
    folder, name = Path(spec).parent, Path(spec).name
    if not folder.is_dir():
        return []
    rx = _pattern_regex(name)
    numbered = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := rx.match(p.name)))
    out = []
    for k, (n, p) in enumerate(numbered):
        if k and n != numbered[k - 1][0] + 1:
            break  # a gap ends the sequence
        out.append(p)
    return out


class SequenceSource:
    """Frames from a folder of images (sorted by name) or a printf pattern."""

    def __init__(self, spec: str | os.PathLike, fps: float | None):
        s = str(spec)
        if Path(s).is_dir():
            files = sorted(p for p in Path(s).iterdir() if p.suffix.lower() in IMAGE_EXTS)
        else:
            files = _pattern_files(s)
        if not files:
            raise InputError(f"{s}: no image files found (a folder of images or a pattern like frames/%05d.png)")
        if fps is None:
            raise InputError(f"{s}: an image sequence does not say its frame rate: give fps")
        self.files = files
        first = read_image(files[0])
        self.info = VideoInfo(first.shape[1], first.shape[0], float(fps), len(files), None)

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def frames(self, on_packet=None) -> Iterator[RgbFrame]:
        shape = None
        for i, f in enumerate(self.files):
            img = read_image(f)
            if shape is None:
                shape = img.shape
            elif img.shape != shape:
                def what(sh):
                    return f"{sh[1]}x{sh[0]}" + (f" with {sh[2]} channels" if len(sh) == 3 else " gray")
                raise InputError(f"{f}: {what(img.shape)} differs from the first frame's {what(shape)} (a folder "
                                 "of other images? give a pattern such as frames/rs_%d.png)")
            yield RgbFrame(img, i / self.info.fps, i, f.name)


def open_source(spec: str | os.PathLike, *, fps: float | None = None):
    """A :class:`VideoSource` or :class:`SequenceSource` for ``spec``."""
    if is_sequence(spec):
        return SequenceSource(spec, fps)
    p = Path(spec)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    return VideoSource(p)


# -- writers ---------------------------------------------------------------------------

def _pix_fmt(codec: str, bit_depth: int) -> str:
    """yuv420p10le for deep frames when the encoder takes it, else yuv420p."""
    if bit_depth <= 8:
        return "yuv420p"
    try:
        formats = {f.name for f in (_av().codec.Codec(codec, "w").video_formats or ())}
    except Exception:  # unknown to PyAV's tables: try 8 bits
        formats = set()
    return "yuv420p10le" if "yuv420p10le" in formats else "yuv420p"


def check_encoder(codec: str) -> None:
    """Refuse a codec name that is not a video encoder PyAV offers."""
    av = _av()
    try:
        kind = av.codec.Codec(codec, "w").type
    except Exception:  # PyAV raises its UnknownCodecError (a ValueError in some versions) for unknown names
        kind = None
    if kind != "video":
        video = sorted(c for c in av.codecs_available if c in ("libx264", "libx265", "mpeg4", "libvpx-vp9", "prores_ks",
                                                                "ffv1", "libaom-av1", "libsvtav1", "dnxhd"))
        raise InputError(f"{codec!r} is {'not an encoder' if kind is None else 'an ' + kind + ' encoder'}: give a "
                         f"video encoder, e.g. {', '.join(video)}")


def _even(n: int) -> int:
    return n + (n & 1)


class VideoWriter:
    """Encode YUV frames into a video file, copying the source's other streams.

    The output is opened lazily, at the first frame, so the rotation the
    decoder reports with that frame can be written into the header.
    """

    def __init__(self, path: str | os.PathLike, source: VideoSource | None, *, codec: str = "libx264",
                 crf: float | None = 18, preset: str | None = "medium", fps: float | None = None,
                 options: dict | None = None, replace: bool = False):
        self.av = _av()
        self.path = Path(path)
        check_encoder(codec)
        self.source = source
        self.codec, self.crf, self.preset = codec, crf, preset
        self.fps = fps
        self.options = dict(options or {})
        self.atomic = atomic_path(self.path, replace=replace)
        self.tmp = self.atomic.__enter__()
        self.container = None
        self.stream = None
        self.copied: dict = {}
        self.skipped: list[str] = []
        self.buffered: list = []
        self.padded = False
        self.frames_written = 0
        self.pix_fmt = "yuv420p"

    def _open(self, frame: YuvFrame) -> None:
        av = self.av
        try:
            self.container = av.open(str(self.tmp), "w")
        except (av.FFmpegError, ValueError) as e:
            raise InputError(f"{self.path}: cannot write this kind of file ({e}); use .mp4, .mkv or .mov") from None
        src = self.source
        in_stream = src.stream if src is not None else None
        rate = (in_stream.average_rate if in_stream is not None and in_stream.average_rate else None) or \
            Fraction(self.fps or 30).limit_denominator(1001)
        try:
            stream = self.container.add_stream(self.codec, rate=rate)
        except (av.FFmpegError, ValueError, KeyError) as e:
            raise InputError(f"encoder {self.codec!r} is not available ({e}); rsfix lists the encoders PyAV offers "
                             "with: python -c \"import av; print(sorted(av.codecs_available))\"") from None
        w, h = frame.size
        stream.width, stream.height = _even(w), _even(h)
        self.padded = (stream.width, stream.height) != (w, h)
        stream.pix_fmt = self.pix_fmt = _pix_fmt(self.codec, getattr(frame, "bit_depth", 8))
        if in_stream is not None and in_stream.time_base:
            stream.codec_context.time_base = in_stream.time_base
        else:
            stream.codec_context.time_base = Fraction(1, 1) / rate
        opts = dict(self.options)
        if self.codec == "libx265":
            opts.setdefault("x265-params", "log-level=error")
        if self.codec in ("libx264", "libx265"):
            if self.crf is not None:
                opts.setdefault("crf", f"{self.crf:g}")
            if self.preset:
                opts.setdefault("preset", self.preset)
        stream.options = opts
        self.in_time_base = stream.codec_context.time_base
        self._open_encoder(stream, rate)
        if src is not None:
            self._copy_from_source(stream)
        self.stream = stream
        for p in self.buffered:
            self._mux_copy(p)
        self.buffered = []

    def _open_encoder(self, stream, rate: Fraction) -> None:
        av = self.av
        try:
            stream.codec_context.open()
        except (av.FFmpegError, ValueError) as e:
            tb = stream.codec_context.time_base
            if tb.denominator <= 65535:
                raise InputError(f"encoder {self.codec!r} refused the settings for this video ({e})") from None
            # e.g. MPEG-4 part 2 takes time bases up to 1/65535: keep the timestamps in the finest one it takes
            fine = Fraction(1, (65535 // rate.numerator) * rate.numerator) if rate.numerator <= 65535 else \
                Fraction(1, 65535)
            stream.codec_context.time_base = fine
            try:
                stream.codec_context.open()
            except (av.FFmpegError, ValueError) as e2:
                raise InputError(f"encoder {self.codec!r} refused the settings for this video ({e2})") from None

    def _copy_from_source(self, stream) -> None:
        """The source's rotation and metadata, and its other streams (added for copying)."""
        src, in_stream = self.source, self.source.stream
        if src.rotation:
            stream.set_display_rotation(src.rotation)  # PyAV >= 18.1 writes the display matrix
        md = {k: v for k, v in src.container.metadata.items() if k.lower() not in ("encoder",)}
        self.container.metadata.update(md)
        stream.metadata.update({k: v for k, v in in_stream.metadata.items()
                                if k.lower() in ("language", "title", "handler_name", "creation_time")})
        for s in src.container.streams:
            if s.index == in_stream.index:
                continue
            try:
                out = self.container.add_stream_from_template(s)
                out.metadata.update({k: v for k, v in s.metadata.items() if k.lower() != "encoder"})
                self.copied[s.index] = out
            except (self.av.FFmpegError, ValueError) as e:
                self.skipped.append(f"stream #{s.index} ({s.type}, {s.codec_context.name}): {e}")

    def _mux(self, packet) -> None:
        try:
            self.container.mux(packet)
        except self.av.FFmpegError as e:
            raise InputError(f"{self.path}: the output container refused a packet ({e}); try another container "
                             "such as .mkv") from None

    def _mux_copy(self, packet) -> None:
        out = self.copied.get(packet.stream.index)
        if out is None:
            return
        packet.stream = out
        self._mux(packet)

    def copy_packet(self, packet) -> None:
        """Copy a non-video packet of the source unchanged."""
        if self.container is None:
            self.buffered.append(packet)
        else:
            self._mux_copy(packet)

    def write(self, frame) -> None:
        av = self.av
        if isinstance(frame, RgbFrame):
            frame = rgb_to_yuv420(frame)
        if self.container is None:
            self._open(frame)
        w, h = self.stream.width, self.stream.height
        out = av.VideoFrame(w, h, self.pix_fmt)
        deep = self.pix_fmt != "yuv420p"
        planes = (frame.y, frame.u, frame.v)
        if not deep and frame.y.dtype == np.uint16:  # an encoder without 10-bit: down to 8 bits
            planes = tuple((p >> (frame.bit_depth - 8)).astype(np.uint8) for p in planes)
        for plane, data in zip(out.planes, planes):
            dst = plane_array(plane, np.uint16 if deep else np.uint8)
            ph, pw = data.shape
            dst[:ph, :pw] = data
            if dst.shape[1] > pw:
                dst[:ph, pw:] = data[:, -1:]
            if dst.shape[0] > ph:
                dst[ph:, :] = dst[ph - 1:ph, :]
        if frame.pts is not None:
            tb = self.stream.codec_context.time_base
            out.pts = frame.pts if tb == self.in_time_base else int(round(frame.pts * self.in_time_base / tb))
            out.time_base = tb
        else:
            out.pts = self.frames_written
        for p in self.stream.encode(out):
            self._mux(p)
        self.frames_written += 1

    def close(self, ok: bool = True) -> None:
        try:
            if ok and self.container is not None:
                for p in self.stream.encode():
                    self._mux(p)
            if self.container is not None:
                self.container.close()
        finally:
            if ok and self.container is None:
                ok = False
            self.atomic.__exit__(None if ok else RuntimeError, None, None)


class SequenceWriter:
    """Write frames as images into a new folder or printf pattern, renamed into place at the end."""

    def __init__(self, spec: str | os.PathLike, *, force: bool = False):
        s = str(spec)
        if re.search(r"%0?\d*d", s):
            self.final_dir = Path(s).parent
            self.pattern = Path(s).name
        else:
            self.final_dir = Path(s)
            self.pattern = "%06d.png"
        if not self.final_dir.parent.exists():
            raise InputError(f"folder {self.final_dir.parent} does not exist: create it first")
        self.existing = self.final_dir.exists()
        if self.existing and not force:
            # a pattern may share its folder with other files; a bare folder must be empty
            clash = (self.final_dir / (self.pattern % 0)).exists() if re.search(r"%0?\d*d", s) \
                else any(self.final_dir.iterdir())
            if clash:
                raise InputError(f"{self.final_dir} already holds frames: choose another output or allow "
                                 "replacing it (force)")
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.final_dir.name}.", suffix=".part",
                                         dir=str(self.final_dir.parent)))
        self.count = 0
        self.padded = False
        self.skipped: list[str] = []

    def copy_packet(self, packet) -> None:  # pragma: no cover - sequences have no other streams
        pass

    def write(self, frame) -> None:
        img = frame.image if isinstance(frame, RgbFrame) else frame.to_rgb()
        write_image(self.tmp / (self.pattern % self.count), img)
        self.count += 1

    def close(self, ok: bool = True) -> None:
        if not ok:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return
        if not self.existing:
            os.chmod(self.tmp, default_mode(0o777))  # mkdtemp makes it private (0700)
            os.replace(self.tmp, self.final_dir)
            return
        new = {f.name for f in self.tmp.iterdir()}
        rx = _pattern_regex(self.pattern)
        for old in self.final_dir.iterdir():  # frames of an earlier run that this one does not replace
            if rx.match(old.name) and old.name not in new:
                old.unlink()
        for f in sorted(self.tmp.iterdir()):
            os.replace(f, self.final_dir / f.name)
        self.tmp.rmdir()

