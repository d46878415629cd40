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
import threading
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path
from itertools import islice

import numpy as np
from typing import Iterator


from ..errors import InputError, RsfixError
from ..image.io import atomic_path, default_mode, mark_finished, read_image, write_image
from .frames import RgbFrame, YuvFrame, plane_array, rgb_to_planar16, rgb_to_yuv420
from .telemetry import FileCamera, read_file_camera

__all__ = ["VideoInfo", "check_sequence_output", "camera_name", "is_still_image", "is_video_file", "is_video_name",
           "why_not_video",
           "is_sequence", "open_source", "VideoSource", "SequenceSource", "VideoWriter", "SequenceWriter",
           "check_encoder", "IMAGE_EXTS", "VIDEO_EXTS"]

IMAGE_EXTS = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".exr", ".pgm", ".ppm"}
#: Names that mean a video file as an output (anything else without a frame-number field is a folder).
VIDEO_EXTS = {".mp4", ".mkv", ".mov", ".avi", ".webm", ".m4v", ".ts", ".mts", ".m2ts", ".mxf", ".flv", ".wmv",
              ".3gp", ".mpg", ".mpeg", ".ogv", ".y4m", ".gif", ".nut"}
#: Containers that store no presentation order apart from the decoding order (B-frames came out of order).
_NO_REORDER = {".avi", ".flv"}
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
    """What the source says about itself; ``camera``: the make and model its metadata names, if any;
    ``file_camera``: what the camera wrote about its capture (:mod:`rsfix.video.telemetry`)."""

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


def _gopro_name(model: str) -> str:
    """The camera table's name for the model GoPro's settings name (``HERO8 Black`` -> ``GoPro HERO8 Black``)."""
    if not model:
        return ""
    return model if model.lower().startswith("gopro") else f"GoPro {model}"


def is_video_name(spec: str | os.PathLike) -> bool:
    """An output name that means a video file (by its extension)."""
    return Path(str(spec)).suffix.lower() in VIDEO_EXTS


def _is_pattern(spec: str | os.PathLike) -> bool:
    """A printf pattern such as ``frames/%05d.png``."""
    return bool(re.search(r"%0?\d*d", str(spec)))


def is_sequence(spec: str | os.PathLike) -> bool:
    """A folder of images or a printf pattern such as ``frames/%05d.png``."""
    return Path(str(spec)).is_dir() or _is_pattern(spec)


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


# -- pixel formats and colour ---------------------------------------------------------

#: Planar YUV layouts kept as decoded (4:2:0, 4:2:2, 4:4:4; with alpha; 8, 10, 12 bits; full-range j).
NATIVE_FORMATS = frozenset(
    [f"yuv{c}p" for c in ("420", "422", "444")] + [f"yuvj{c}p" for c in ("420", "422", "444")]
    + [f"yuva{c}p" for c in ("420", "422", "444")]
    + [f"{k}{c}p{b}le" for k in ("yuv", "yuva") for c in ("420", "422", "444") for b in ("10", "12")]
    + ["gbrp", "gbrap"] + [f"{k}{b}le" for k in ("gbrp", "gbrap") for b in ("10", "12", "16")])
#: Packed RGB layouts, rearranged losslessly into planar RGB (``gbrp``/``gbrap`` at their depth) to be warped.
_PACKED_RGB = {"rgb24": "gbrp", "bgr24": "gbrp", "rgb0": "gbrp", "bgr0": "gbrp", "0rgb": "gbrp", "0bgr": "gbrp",
               "rgba": "gbrap", "bgra": "gbrap", "argb": "gbrap", "abgr": "gbrap", "rgb48le": "gbrp16le",
               "rgba64le": "gbrap16le"}


def format_bits(name: str) -> int:
    """Bits per sample of a planar YUV format name (``yuv422p10le`` -> 10)."""
    m = re.search(r"p(\d+)(le|be)$", name)
    return int(m.group(1)) if m else 8


def format_chroma(name: str) -> str:
    """``420``, ``422`` or ``444`` of a planar YUV format name (planar RGB: ``444``)."""
    if name.startswith("gbr"):
        return "444"
    m = re.search(r"(420|422|444)", name)
    return m.group(1) if m else "420"


@dataclass(frozen=True)
class Colour:
    """A stream's colour description, FFmpeg's enumerations (0 / 2: unspecified): primaries, transfer,
    matrix and range (1 limited, 2 full)."""

    primaries: int = 2
    transfer: int = 2
    matrix: int = 2
    range: int = 0

    @classmethod
    def of(cls, frame) -> "Colour":
        def get(name, default):
            try:
                return int(getattr(frame, name))
            except (AttributeError, TypeError, ValueError):
                return default
        return cls(get("color_primaries", 2), get("color_trc", 2), get("colorspace", 2), get("color_range", 0))

    def apply(self, target) -> None:
        """Set on a codec context or a frame (what PyAV takes)."""
        for attr, value in (("color_primaries", self.primaries), ("color_trc", self.transfer),
                            ("colorspace", self.matrix), ("color_range", self.range)):
            try:
                setattr(target, attr, value)
            except (AttributeError, TypeError, ValueError):
                pass


@dataclass(frozen=True)
class HdrMetadata:
    """HDR10 static metadata of a stream: mastering display (x265's ``master-display`` string: G, B, R, white
    point in 0.00002 units, luminance max/min in 0.0001 cd/m2) and content light level (MaxCLL, MaxFALL)."""

    master_display: str | None = None
    max_cll: tuple[int, int] | None = None

    @classmethod
    def of(cls, frame) -> "HdrMetadata | None":
        """From a decoded frame's side data (FFmpeg's AVMasteringDisplayMetadata and AVContentLightMetadata)."""
        md = cll = None
        try:
            for kind, data in frame.side_data.items():
                raw = bytes(data)
                if "MASTERING_DISPLAY" in str(kind) and len(raw) >= 88:
                    v = np.frombuffer(raw[:88], "<i4").astype(np.float64)
                    r = v[0:16:2] / np.maximum(v[1:16:2], 1)  # R, G, B (x, y), white point (x, y)
                    lum = v[16:20:2] / np.maximum(v[17:20:2], 1)  # min, max
                    xy = [int(round(c * 50000)) for c in r]
                    md = (f"G({xy[2]},{xy[3]})B({xy[4]},{xy[5]})R({xy[0]},{xy[1]})WP({xy[6]},{xy[7]})"
                          f"L({int(round(lum[1] * 10000))},{int(round(lum[0] * 10000))})")
                elif "CONTENT_LIGHT" in str(kind) and len(raw) >= 8:
                    a, b = np.frombuffer(raw[:8], "<u4")
                    cll = (int(a), int(b))
        except (AttributeError, TypeError, ValueError):
            return None
        return cls(md, cll) if md or cll else None

    def x265_params(self) -> str:
        parts = ["hdr10=1"]
        if self.master_display:
            parts.append(f"master-display={self.master_display}")
        if self.max_cll:
            parts.append(f"max-cll={self.max_cll[0]},{self.max_cll[1]}")
        return ":".join(parts)


# -- sources ---------------------------------------------------------------------------

class VideoSource:
    """Decode the video stream of a file; remember the other streams for copying."""

    def __init__(self, path: str | os.PathLike, *, input_format: str | None = None):
        av = _av()
        self.path = Path(path)
        self.live = input_format is not None
        self.stop = threading.Event()  # a live source ends when set (Ctrl-C)
        self._file = None if self.live else open(self.path, "rb")  # a file object: any file name works
        try:
            self.container = av.open(str(path), format=input_format) if self.live else av.open(self._file)
        except (av.FFmpegError, ValueError) as e:
            if self._file is not None:
                self._file.close()
            what = f"FFmpeg's {input_format!r} input cannot open it" if self.live else "not a readable video"
            raise InputError(f"{path}: {what} ({e})") from None
        if not self.container.streams.video:
            self.container.close()
            if self._file is not None:
                self._file.close()
            what = "audio only" if self.container.streams.audio else "no video stream"
            raise InputError(f"{self.path}: {what}: a video to correct needs a video stream")
        try:
            self._describe()
        except BaseException:  # not left open, whatever went wrong reading what the file says
            self.close()
            raise

    def _describe(self) -> None:
        """The stream and what the file says of itself (after opening)."""
        self.stream = self.container.streams.video[0]
        self.stream.thread_type = "AUTO"
        cc = self.stream.codec_context
        fps = self.stream.average_rate or self.stream.guessed_rate
        frames = self.stream.frames or None
        duration = float(self.stream.duration * self.stream.time_base) if self.stream.duration else \
            self.container.duration / 1e6 if self.container.duration else None  # Matroska: the container's
        estimated = not frames and bool(duration and fps)
        if estimated:
            frames = int(round(duration * float(fps)))
        metadata = {**self.stream.metadata, **self.container.metadata}
        own = FileCamera() if self.live else read_file_camera(self.path, metadata)
        camera = camera_name(metadata) or _gopro_name(own.model)
        self.info = VideoInfo(cc.width, cc.height, float(fps) if fps else None, frames, self.stream.time_base, camera,
                              own, estimated, duration)
        self.rotation = 0.0  # degrees counter-clockwise, known once the first frame is decoded
        self.colour = Colour()  # likewise
        self.input_pix_fmt = ""  # likewise
        self.hdr: HdrMetadata | None = None  # likewise
        #: The encoder profile's name (ProRes: HQ, 4444, ...), if the decoder says
        self.profile = getattr(cc, "profile", None) if cc.name == "prores" else None
        #: Bits per sample of the decoded video (kept through the correction)
        self.bit_depth = _bits(cc)

    def close(self) -> None:
        self.container.close()
        if self._file is not None:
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
                if self.stop.is_set():
                    return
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
            self.colour = Colour.of(f)
            self.hdr = HdrMetadata.of(f)
            self.input_pix_fmt = f.format.name
        name = f.format.name
        if name not in NATIVE_FORMATS:  # packed RGB: planar RGB; others (nv12, p010, ...): planar YUV 4:2:0
            name = _PACKED_RGB.get(name) or ("yuv420p10le" if self.bit_depth > 8 else "yuv420p")
            f = f.reformat(format=name)
        bits = format_bits(name)
        alpha = name.startswith(("yuva", "gbrap"))
        planes = [plane_array(p, np.uint16 if bits > 8 else np.uint8) for p in f.planes[:4 if alpha else 3]]
        pts = f.pts
        t = float(pts * tb) if pts is not None and tb is not None else index / fps
        # the views share the decoded frame's buffers, which stay ours while the
        # frame object is referenced (FFmpeg's buffers are reference counted)
        return YuvFrame(*planes[:3], t, pts, keepalive=f, bit_depth=bits, a=planes[3] if len(planes) > 3 else None,
                        full_range=name.startswith("yuvj") or self.colour.range == 2, pix_fmt=name)


def _pattern_regex(name: str) -> re.Pattern:
    """A printf pattern's file name (``frame_%04d.png``) as a regular expression with the number as a group."""
    m = re.search(r"%0?(\d*)d", name)
    width = m.group(1)
    number = r"(\d+)" if not width else rf"(\d{{{width},}})"
    return re.compile(re.escape(name[:m.start()]) + number + re.escape(name[m.end():]) + "$")


def _sequence_files(spec: str) -> list[Path]:
    """The image files of a folder (by name) or a printf pattern (by number)."""
    if Path(spec).is_dir():
        return sorted(p for p in Path(spec).iterdir() if p.suffix.lower() in IMAGE_EXTS)
    return _pattern_files(spec)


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
        files = _sequence_files(s)
        if not files:
            raise InputError(f"{s}: no image files found (a folder of images or a pattern like frames/%05d.png)")
        if fps is None:
            raise InputError(f"{s}: an image sequence does not say its frame rate: give fps")
        self.files = files
        first = read_image(files[0])
        self.info = VideoInfo(first.shape[1], first.shape[0], float(fps), len(files), None)
        #: Bits per sample of the first image: 8, 16 (16-bit PNG / TIFF) or 32 (float, e.g. OpenEXR).
        self.bit_depth = 32 if first.dtype.kind == "f" else 8 * first.dtype.itemsize
        alpha = first.ndim == 3 and first.shape[2] == 4
        #: What a video writer is given (:func:`rsfix.video.frames.rgb_to_planar16`) where that is not 8-bit 4:2:0
        kind = "" if first.dtype == np.uint8 else "f32" if first.dtype.kind == "f" else "16"
        self.input_pix_fmt = f"gbr{'a' if alpha else ''}p{kind}le" if kind else ""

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


def open_source(spec: str | os.PathLike, *, fps: float | None = None, input_format: str | None = None):
    """A :class:`VideoSource` or :class:`SequenceSource` for ``spec``; with ``input_format`` anything FFmpeg
    opens with that input format (a device such as ``v4l2``, a ``lavfi`` filter graph)."""
    if input_format is not None:
        return VideoSource(spec, input_format=input_format)
    if is_sequence(spec):
        return SequenceSource(spec, fps)
    p = Path(spec)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    return VideoSource(p)


# -- writers ---------------------------------------------------------------------------

def _encoder_formats(codec: str) -> list[str]:
    try:
        return [f.name for f in (_av().codec.Codec(codec, "w").video_formats or ())]
    except Exception:  # unknown to PyAV's tables
        return []


def choose_format(codec: str, pix_fmt: str) -> str:
    """The encoder's pixel format nearest ``pix_fmt``: itself; its limited-range name (``yuvj`` -> ``yuv``,
    the range then tagged); without alpha; the same chroma at the nearest bit depth (deeper first);
    then 4:2:0 at that depth, then ``yuv420p``."""
    formats = [f for f in _encoder_formats(codec) if f in NATIVE_FORMATS]
    if not formats:
        return "yuv420p"
    plain = pix_fmt.replace("yuvj", "yuv")
    bits, chroma, alpha = format_bits(plain), format_chroma(plain), plain.startswith(("yuva", "gbrap"))
    for name in (pix_fmt, plain, plain.replace("yuva", "yuv")):
        if name in formats:
            return name
    if plain.startswith("gbr"):  # planar RGB: the encoder's at the nearest depth, else YUV 4:4:4 (converted)
        rgb = [f for f in formats if f.startswith("gbr") and f.startswith("gbrap") == alpha] or \
            [f for f in formats if f.startswith("gbr")]
        if rgb:
            return min(rgb, key=lambda f: (format_bits(f) < bits, abs(format_bits(f) - bits)))
    formats = [f for f in formats if not f.startswith("gbr")]
    for want_chroma in (chroma, "420"):
        same = [f for f in formats if format_chroma(f) == want_chroma and not f.startswith("yuvj")
                and f.startswith("yuva") == alpha]
        same = same or [f for f in formats if format_chroma(f) == want_chroma and not f.startswith(("yuvj", "yuva"))]
        if same:
            return min(same, key=lambda f: (format_bits(f) < bits, abs(format_bits(f) - bits)))
    return "yuv420p" if "yuv420p" in formats else formats[0]


def format_change(input_fmt: str, output_fmt: str, codec: str) -> str:
    """A note when the output's pixel format is not the input's ('' when it is, or when the difference is
    only how FFmpeg decodes the codec: ProRes 4444 decodes as 12-bit, its encoder takes 10)."""
    if not input_fmt or not output_fmt or input_fmt.replace("yuvj", "yuv") == output_fmt.replace("yuvj", "yuv"):
        return ""
    if codec == "prores_ks" and input_fmt.replace("12le", "10le") == output_fmt:
        return ""
    alternatives = [c for c in ("libx265", "prores_ks", "ffv1") if c != codec]
    others = [c for c in alternatives if input_fmt in _encoder_formats(c)]
    keep = f"--codec {' or '.join(others)} keeps it" if others else f"nor does {' or '.join(alternatives)}"
    return (f"the input's pixel format {input_fmt} is written as {output_fmt}: the encoder {codec} takes no "
            f"{input_fmt} ({keep})")


#: Encoder for each decoder family, when the output is to keep the input's codec.
FAMILY_ENCODERS = {"h264": "libx264", "hevc": "libx265", "prores": "prores_ks", "ffv1": "ffv1", "dnxhd": "dnxhd",
                   "vp9": "libvpx-vp9", "av1": "libsvtav1"}
#: Containers that take only some codecs (by extension).
_MP4_CODECS = ("libx264", "libx265", "libsvtav1", "libaom-av1", "libvpx-vp9", "mpeg4")


#: WebM takes VP8, VP9 and AV1 only.
_WEBM_CODECS = ("libvpx-vp9", "libvpx", "libsvtav1", "libaom-av1")


def default_encoder(source, output: str | os.PathLike) -> tuple[str, str]:
    """The encoder for ``output`` when none is given: the input's family where PyAV has its encoder and the
    container takes it, else libx264 (VP9 for WebM); and why, when it is not the input's family ('' otherwise)."""
    enc, why = _family_encoder(source, output)
    if Path(output).suffix.lower() == ".webm" and enc not in _WEBM_CODECS:
        return "libvpx-vp9", "WebM takes VP8, VP9 or AV1: written as VP9 (libvpx-vp9)"
    return enc, why


def _family_encoder(source, output: str | os.PathLike) -> tuple[str, str]:
    name = getattr(getattr(getattr(source, "stream", None), "codec_context", None), "name", None)
    if name is None:
        return "libx264", ""
    if name in ("rawvideo", "wrapped_avframe"):  # a live source or uncompressed video: H.264 as usual
        return "libx264", ""
    enc = FAMILY_ENCODERS.get(name)
    if enc is None or enc not in _av().codecs_available:
        return "libx264", f"no encoder for the input's codec {name} here: written as H.264 (libx264)"
    if Path(output).suffix.lower() in (".mp4", ".m4v") and enc not in _MP4_CODECS:
        return "libx264", (f"{enc} does not go into {Path(output).suffix}: written as H.264 (libx264); "
                           "use .mov or .mkv to keep the input's codec")
    return enc, ""


def encoder_options(codec: str, pix_fmt: str, crf, preset, source_profile: str | None) -> dict:
    """The encoder's own options: quality for x264/x265 and VP9, the ProRes profile (the input's, or HQ / 4444 by
    layout), DNxHR's profile by layout, FFV1 version 3."""
    opts: dict = {}
    if codec in ("libx264", "libx265"):
        if crf is not None:
            opts["crf"] = f"{crf:g}"
        if preset:
            opts["preset"] = preset
        if codec == "libx265":
            opts["x265-params"] = "log-level=error"
    elif codec == "prores_ks":
        names = {"proxy": "0", "lt": "1", "standard": "2", "hq": "3", "4444": "4", "4444xq": "5"}
        given = names.get((source_profile or "").lower().replace(" ", ""))
        opts["profile"] = given or ("4" if format_chroma(pix_fmt) == "444" else "3")
    elif codec == "dnxhd":
        opts["profile"] = "dnxhr_444" if format_chroma(pix_fmt) == "444" else \
            "dnxhr_hqx" if format_bits(pix_fmt) > 8 else "dnxhr_hq"
    elif codec == "ffv1":
        opts["level"] = "3"
    elif codec == "libvpx-vp9":  # constant quality, as crf for x264 (VP9's scale: 0-63, 31 is its usual default)
        opts.update({"crf": f"{min(63.0, crf + 13.0) if crf is not None else 31:g}", "b": "0", "row-mt": "1"})
    return opts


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


#: Encoders that take a 4:2:0 or 4:2:2 frame of odd width or height as it is (others get a row or column more).
ODD_SIZE_ENCODERS = frozenset({"ffv1", "libvpx-vp9", "libsvtav1", "mpeg4", "prores_ks"})


def _even(n: int) -> int:
    return n + (n & 1)


class VideoWriter:
    """Encode YUV frames into a video file, copying the source's other streams.

    The output is opened lazily, at the first frame, so the rotation the
    decoder reports with that frame can be written into the header.
    """

    def __init__(self, path: str | os.PathLike, source: VideoSource | None, *, codec: str | None = None,
                 crf: float | None = 18, preset: str | None = "medium", fps: float | None = None,
                 options: dict | None = None, replace: bool = False):
        self.av = _av()
        self.path = Path(path)
        self.note = ""  # why the output's codec is not the input's, when it is chosen here
        if codec is None:
            codec, self.note = default_encoder(source, path)
        else:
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
        self.transcoded: dict = {}  # source stream index -> (decoder, resampler, output stream): audio re-encoded
        self.skipped: list[str] = []
        self.buffered: list = []
        self.padded = False
        self.frames_written = 0
        self.pix_fmt = "yuv420p"
        self.colour = Colour()
        self.said_clipped = False  # float frames above 1 (the note is made once)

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
        self.pix_fmt = choose_format(self.codec, getattr(frame, "pix_fmt", "yuv420p"))
        w, h = frame.size
        chroma = format_chroma(self.pix_fmt)
        pad = self.codec not in ODD_SIZE_ENCODERS  # x264, x265: whole chroma samples only
        stream.width = _even(w) if pad and chroma in ("420", "422") else w
        stream.height = _even(h) if pad and chroma == "420" else h
        self.padded = (stream.width, stream.height) != (w, h)
        stream.pix_fmt = self.pix_fmt
        if in_stream is not None and in_stream.time_base:
            stream.codec_context.time_base = in_stream.time_base
        else:
            stream.codec_context.time_base = Fraction(1, 1) / rate
        self.colour = getattr(src, "colour", None) or Colour()
        if getattr(frame, "full_range", False) and not self.pix_fmt.startswith("yuvj"):
            self.colour = replace(self.colour, range=2)  # yuvj* written as yuv* tagged full range
        if getattr(frame, "rgb", False) and not self.pix_fmt.startswith("gbr"):  # converted: BT.709, limited range
            self.colour = replace(self.colour, matrix=1, range=1)
        self.colour.apply(stream.codec_context)
        opts = encoder_options(self.codec, self.pix_fmt, self.crf, self.preset, getattr(src, "profile", None))
        hdr = getattr(src, "hdr", None)
        if hdr is not None and self.codec == "libx265":
            opts["x265-params"] = opts.get("x265-params", "log-level=error") + ":" + hdr.x265_params()
        elif hdr is not None:
            self.note = "; ".join(filter(None, [self.note, f"the HDR mastering display and light level metadata are "
                                                           f"not written by {self.codec} (libx265 writes them)"]))
        opts.update(self.options)
        stream.options = opts
        if self.path.suffix.lower() in _NO_REORDER:
            stream.codec_context.max_b_frames = 0  # the container keeps no presentation order: no B-frames
        if self.codec == "libx265" and self.path.suffix.lower() in (".mp4", ".m4v", ".mov"):
            stream.codec_context.codec_tag = "hvc1"  # what QuickTime and iOS play (FFmpeg writes hev1)
        self.in_time_base = stream.codec_context.time_base
        if self.path.suffix.lower() == ".avi":  # AVI has no timestamps: one tick a frame (a finer time base reads
            stream.codec_context.time_base = Fraction(1, 1) / rate  # back as that many frames a second)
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
                if not (s.type == "audio" and self._transcode_audio(s)):
                    self.skipped.append(f"stream #{s.index} ({s.type}, {s.codec_context.name}): {e}")

    def _transcode_audio(self, s) -> bool:
        """An audio stream the container will not take as it is, re-encoded to Opus (WebM's; Matroska and MP4 take
        it too) where it can be: True, and said in the note."""
        av = self.av
        if "libopus" not in av.codecs_available:
            return False
        try:
            out = self.container.add_stream("libopus", rate=48000)
            dec = av.CodecContext.create(s.codec_context.name, "r")
            if s.codec_context.extradata:
                dec.extradata = s.codec_context.extradata
            dec.sample_rate, dec.layout = s.codec_context.sample_rate, s.codec_context.layout
        except (av.FFmpegError, ValueError, TypeError) as e:
            self.skipped.append(f"stream #{s.index} (audio, {s.codec_context.name}): not re-encoded ({e})")
            return False
        out.metadata.update({k: v for k, v in s.metadata.items() if k.lower() != "encoder"})
        resampler = av.AudioResampler(format="flt", layout=out.codec_context.layout, rate=48000)
        self.transcoded[s.index] = (dec, resampler, out)
        self.note = "; ".join(filter(None, [self.note, f"audio stream #{s.index} ({s.codec_context.name}) re-encoded "
                                                       f"as Opus: {self.path.suffix} does not take it as it is"]))
        return True

    def _encode_audio(self, entry, packet) -> None:
        """A re-encoded stream's packet (None: what its decoder, resampler and encoder still hold) decoded,
        resampled, encoded and written."""
        dec, resampler, out = entry
        for frame in dec.decode(packet):
            frame.pts = None  # the resampler and the encoder count the samples
            for f in resampler.resample(frame):
                for p in out.encode(f):
                    self._mux(p)
        if packet is None:
            for f in resampler.resample(None):
                for p in out.encode(f):
                    self._mux(p)
            for p in out.encode(None):
                self._mux(p)

    def _mux(self, packet) -> None:
        try:
            self.container.mux(packet)
        except self.av.FFmpegError as e:
            raise InputError(f"{self.path}: the output container refused a packet ({e}); try another container "
                             "such as .mkv") from None

    def _mux_copy(self, packet) -> None:
        if packet.stream.index in self.transcoded:
            self._encode_audio(self.transcoded[packet.stream.index], packet)
            return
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
        if isinstance(frame, RgbFrame):  # 8 bits as 4:2:0; deeper frames through FFmpeg's converter, bits kept
            img = frame.image
            colour = img if img.ndim == 2 else img[..., :3]
            if img.dtype.kind == "f" and not self.said_clipped and np.nanmax(colour) > 1.0:
                self.said_clipped = True
                self.note = "; ".join(filter(None, [self.note, "float frames with values above 1 (HDR) are clipped "
                                                               "to 1 in video: write OpenEXR frames to keep them"]))
            frame = rgb_to_yuv420(frame) if img.dtype == np.uint8 else rgb_to_planar16(frame)
        if self.container is None:
            self._open(frame)
        w, h = self.stream.width, self.stream.height
        own = frame.pix_fmt if frame.pix_fmt in NATIVE_FORMATS else "yuv420p"
        same = own.replace("yuvj", "yuv") == self.pix_fmt.replace("yuvj", "yuv")  # j: the range is tagged
        out = av.VideoFrame(w, h, self.pix_fmt if same else own)
        bits = format_bits(own)
        planes = [frame.y, frame.u, frame.v] + ([frame.a] if frame.a is not None else [])
        for plane, data in zip(out.planes, planes):
            dst = plane_array(plane, np.uint16 if bits > 8 else np.uint8)
            ph, pw = data.shape
            dst[:ph, :pw] = data
            if dst.shape[1] > pw:
                dst[:ph, pw:] = data[:, -1:]
            if dst.shape[0] > ph:
                dst[ph:, :] = dst[ph - 1:ph, :]
        self.colour.apply(out)
        if not same:  # another layout or depth: FFmpeg's converter (chroma resampled, RGB to YUV, alpha dropped)
            to_yuv = own.startswith("gbr") and not self.pix_fmt.startswith("gbr")
            out = out.reformat(format=self.pix_fmt, dst_colorspace=self.colour.matrix if to_yuv else None,
                               dst_color_range=self.colour.range if to_yuv else None)
            self.colour.apply(out)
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
        """Flush the encoders and publish the file (``ok``), or discard it.  The file is published only when
        the flush and the container's close succeed (a full disk, an encoder error: nothing is left)."""
        done = False
        try:
            try:
                if ok and self.container is not None:
                    for p in self.stream.encode():
                        self._mux(p)
                    for entry in self.transcoded.values():
                        self._encode_audio(entry, None)
            finally:
                if self.container is not None:
                    try:
                        self.container.close()
                    except Exception:
                        if ok:
                            raise  # discarding anyway: the error that brought us here is the one to report
            done = ok and self.container is not None
        finally:
            self.atomic.__exit__(None if done else RuntimeError, None, None)


def _sequence_target(spec: str) -> tuple[Path, str]:
    """A sequence output's folder and file-name pattern (a bare folder gets ``%06d.png``; float frames are written
    as ``%06d.exr`` there, :meth:`SequenceWriter.write`)."""
    if _is_pattern(spec):
        return Path(spec).parent, Path(spec).name
    return Path(spec), "%06d.png"


def check_sequence_output(spec: str | os.PathLike, inputs=()) -> None:
    """Refuse, even where replacing is allowed, a sequence output (folder or pattern) whose frames would replace or
    remove an input's: the input frames' own folder, or a pattern that names an input file."""
    spec = str(spec)
    folder, pattern = _sequence_target(spec)
    if not folder.is_dir():
        return
    here, rx, bare = folder.resolve(), _pattern_regex(pattern), not _is_pattern(spec)
    for i in (str(i) for i in inputs if i is not None):
        files = _sequence_files(i) if is_sequence(i) else [Path(i)]
        mine = [f for f in files if f.parent.resolve() == here and (bare or rx.match(f.name))]
        if mine:
            raise InputError(f"output {spec} would replace or remove the input frames ({mine[0]}): choose another "
                             "folder or pattern")


class SequenceWriter:
    """Write frames as images into a new folder or printf pattern, renamed into place at the end."""

    def __init__(self, spec: str | os.PathLike, *, force: bool = False):
        s = str(spec)
        self.final_dir, self.pattern = _sequence_target(s)
        self.bare = not _is_pattern(s)  # the format follows the frames (float: OpenEXR)
        if not self.final_dir.parent.exists():
            raise InputError(f"folder {self.final_dir.parent} does not exist: create it first")
        self.existing = self.final_dir.exists()
        if self.existing and not force:
            # a pattern may share its folder with other files; a bare folder must be empty
            clash = any(self.final_dir.iterdir()) if self.bare else (self.final_dir / (self.pattern % 0)).exists()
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
        if self.bare and self.count == 0 and img.dtype.kind == "f":
            self.pattern = "%06d.exr"  # float frames (HDR: values above 1) would be clipped in PNG
        write_image(self.tmp / (self.pattern % self.count), img)
        self.count += 1

    def close(self, ok: bool = True) -> None:
        if not ok:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return
        if not self.existing:
            os.chmod(self.tmp, default_mode(0o777))  # mkdtemp makes it private (0700)
            os.replace(self.tmp, self.final_dir)
            mark_finished(self.final_dir)
            return
        new = {f.name for f in self.tmp.iterdir()}
        rx = _pattern_regex(self.pattern)
        for old in self.final_dir.iterdir():  # frames of an earlier run that this one does not replace
            if rx.match(old.name) and old.name not in new:
                old.unlink()
        for f in sorted(self.tmp.iterdir()):
            os.replace(f, self.final_dir / f.name)
        self.tmp.rmdir()
        mark_finished(self.final_dir)

