"""Frame sources: a video file decoded by PyAV (VideoSource) or an image sequence; open_source picks one."""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import InputError
from ..image.frame import YuvFrame, plane_array
from .colour import NATIVE_FORMATS, PACKED_RGB, Colour, HdrMetadata, format_bits
from .probe import VideoInfo, camera_name, gopro_name, is_sequence, pyav, stream_bits
from .sequence import SequenceSource
from .telemetry import FileCamera, read_file_camera

__all__ = ["VideoSource", "open_source"]


#: Containers that store no presentation order apart from the decoding order (B-frames came out of order).
NO_REORDER = {".avi", ".flv"}


class VideoSource:
    """Decode the video stream of a file; remember the other streams for copying."""

    def __init__(self, path: str | os.PathLike, *, input_format: str | None = None):
        av = pyav()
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
        camera = camera_name(metadata) or gopro_name(own.model)
        self.info = VideoInfo(cc.width, cc.height, float(fps) if fps else None, frames, self.stream.time_base, camera,
                              own, estimated, duration)
        self.rotation = 0.0  # degrees counter-clockwise, known once the first frame is decoded
        self.colour = Colour()  # likewise
        self.input_pix_fmt = ""  # likewise
        self.hdr: HdrMetadata | None = None  # likewise
        #: The encoder profile's name (ProRes: HQ, 4444, ...), if the decoder says
        self.profile = getattr(cc, "profile", None) if cc.name == "prores" else None
        #: Bits per sample of the decoded video (kept through the correction)
        self.bit_depth = stream_bits(cc)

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
        av = pyav()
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

    def copy_rest(self, on_packet, until_s: float, ahead_s: float = 2.0) -> None:
        """After a run that stopped at a frame limit: the other streams' packets that start before ``until_s``
        (the end of the last frame) but come later in the file (a camera writes each second of telemetry after
        its frames), read until the video is ``ahead_s`` past ``until_s``."""
        for packet in self.container.demux():
            t = packet_start_s(packet)
            if packet.stream.index == self.stream.index:
                if t is not None and t > until_s + ahead_s:
                    return
            elif packet.dts is not None and t is not None and t < until_s:
                on_packet(packet)

    def _convert(self, f, tb, fps, index) -> YuvFrame:
        if index == 0:
            self.rotation = float(getattr(f, "rotation", 0) or 0)
            self.colour = Colour.of(f)
            self.hdr = HdrMetadata.of(f)
            self.input_pix_fmt = f.format.name
        name = f.format.name
        if name not in NATIVE_FORMATS:  # packed RGB: planar RGB; others (nv12, p010, ...): planar YUV 4:2:0
            name = PACKED_RGB.get(name) or ("yuv420p10le" if self.bit_depth > 8 else "yuv420p")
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


def packet_start_s(packet) -> float | None:
    """When a demuxed packet starts, in seconds (None where it has no timestamp)."""
    return float(packet.pts * packet.time_base) if packet.pts is not None and packet.time_base else None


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
