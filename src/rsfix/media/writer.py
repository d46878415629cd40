"""Writing a video atomically: the corrected frames encoded, every other stream of the input copied.

The writer writes to a temporary file beside the target and renames it when complete, so an error or
Ctrl-C leaves no partial output.  The output keeps the input's time base and every frame's timestamp
(variable frame rate too), the rotation (display matrix), container and stream metadata; audio,
subtitle and data streams are copied packet by packet without re-encoding when the output container
takes them.  Odd frame sizes are padded by one replicated row or column for the encoders that need
even sizes (:data:`rsfix.media.encode.ODD_SIZE_ENCODERS` take them as they are).
"""

from __future__ import annotations

import os
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..image.frame import (
    RgbFrame,
    YuvFrame,
    plane_array,
    rgb_to_planar16,
    rgb_to_yuv420,
)
from ..image.outputs import atomic_path
from .colour import NATIVE_FORMATS, Colour, format_bits, format_chroma
from .encode import (
    ODD_SIZE_ENCODERS,
    check_encoder,
    choose_format,
    default_encoder,
    encoder_options,
    even_size,
)
from .probe import pyav
from .source import NO_REORDER, VideoSource
from .streams import (
    ISO_FORMATS,
    StreamAction,
    clean_handler,
    opus_layout,
    plan_streams,
    source_timecode,
    stream_label,
)
from .udta import copy_camera_udta

__all__ = ["VideoWriter"]

#: The stream metadata an output keeps (others, like the encoder's name or a stale timecode, are the input's).
KEPT_METADATA = ("language", "title", "handler_name", "creation_time")


def _kept_metadata(metadata) -> dict:
    """The keys of :data:`KEPT_METADATA`, the handler name cleaned (:func:`rsfix.media.streams.clean_handler`)."""
    kept = {k: v for k, v in metadata.items() if k.lower() in KEPT_METADATA}
    for k in [k for k in kept if k.lower() == "handler_name"]:
        name = clean_handler(kept.pop(k))
        if name:
            kept[k] = name
    return kept


class VideoWriter:
    """Encode YUV frames into a video file, copying the source's other streams.

    The output is opened lazily, at the first frame, so the rotation the
    decoder reports with that frame can be written into the header.
    """

    def __init__(self, path: str | os.PathLike, source: VideoSource | None, *, codec: str | None = None,
                 crf: float | None = 18, preset: str | None = "medium", fps: float | None = None,
                 options: dict | None = None, replace: bool = False):
        self.av = pyav()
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
        stream.width = even_size(w) if pad and chroma in ("420", "422") else w
        stream.height = even_size(h) if pad and chroma == "420" else h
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
        if self.path.suffix.lower() in NO_REORDER:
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
        """The source's rotation and metadata, its timecode, and its other streams (added for copying, or dropped
        with a note: :func:`rsfix.media.streams.plan_streams`)."""
        src, in_stream = self.source, self.source.stream
        if src.rotation:
            stream.set_display_rotation(src.rotation)  # PyAV >= 18.1 writes the display matrix
        md = {k: v for k, v in src.container.metadata.items() if k.lower() not in ("encoder",)}
        self.container.metadata.update(md)
        stream.metadata.update(_kept_metadata(in_stream.metadata))
        fps = float(stream.average_rate or 0) or float(self.fps or 30)
        by_index = {s.index: s for s in src.container.streams}
        for plan in plan_streams(src.container, in_stream.index, self.container.format.name, fps):
            if plan.action is StreamAction.TIMECODE:
                stream.metadata["timecode"] = source_timecode(src.container)
                if self.container.format.name not in ISO_FORMATS:
                    self.skipped.append(plan.note())
            elif plan.action is StreamAction.DROP:
                self.skipped.append(plan.note())
            else:
                self._add_copy(by_index[plan.index], plan)

    def _add_copy(self, s, plan) -> None:
        """Stream ``s`` added for copying its packets as they are (audio the container refuses: as Opus)."""
        try:
            out = self.container.add_stream_from_template(s)
        except (self.av.FFmpegError, ValueError) as e:
            if not (s.type == "audio" and self._transcode_audio(s)):
                self.skipped.append(f"stream #{s.index} ({plan.label}): dropped: {self.path.suffix} does not take it "
                                    f"({e})")
            return
        out.metadata.clear()  # the template's: a stale timecode, the handler name with its length byte
        out.metadata.update(_kept_metadata(s.metadata))
        self.copied[s.index] = out

    def _transcode_audio(self, s) -> bool:
        """An audio stream the container will not take as it is, re-encoded to Opus (WebM's; Matroska and MP4 take
        it too) where it can be: True, and said in the note."""
        av = self.av
        if "libopus" not in av.codecs_available:
            return False
        try:
            out = self.container.add_stream("libopus", rate=48000)
            channels = s.codec_context.layout.nb_channels
            out.layout, opus_options = opus_layout(channels, s.codec_context.layout)
            if opus_options:
                out.options = opus_options
            dec = av.CodecContext.create(s.codec_context.name, "r")
            if s.codec_context.extradata:
                dec.extradata = s.codec_context.extradata
            dec.sample_rate, dec.layout = s.codec_context.sample_rate, s.codec_context.layout
        except (av.FFmpegError, ValueError, TypeError) as e:
            self.skipped.append(f"stream #{s.index} ({stream_label(s)}): dropped: {self.path.suffix} does not take "
                                f"it and it could not be re-encoded as Opus ({e})")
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
                    except self.av.FFmpegError as e:
                        if ok:  # else discarding anyway: the error that brought us here is the one to report
                            raise InputError(f"{self.path}: the output container could not be finished ({e}); "
                                             "nothing was written: try another container such as .mkv") from None
                    except Exception:
                        if ok:
                            raise
            done = ok and self.container is not None
            if done:
                self._camera_udta()
        finally:
            self.atomic.__exit__(None if done else RuntimeError, None, None)

    def _camera_udta(self) -> None:
        """A camera's own ``udta`` boxes (a GoPro's GPMF settings: model, readout) copied into an MP4/MOV output,
        its readout set to 0 (the frames are corrected; :mod:`rsfix.media.udta`); a note where they cannot be."""
        src = getattr(self.source, "path", None)
        if src is None or getattr(self.source, "live", False) or self.path.suffix.lower() not in (".mp4", ".mov"):
            return
        note = copy_camera_udta(src, self.tmp, readout_ms=0.0)
        if note:
            self.skipped.append(note)
