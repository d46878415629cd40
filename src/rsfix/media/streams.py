"""What becomes of each stream of the input beside the video: copied, re-encoded, carried as the video's
timecode, or dropped with a reason.

Camera files carry more than picture and sound: a GoPro writes a timecode track (``tmcd``), its telemetry
(GPMF, tag ``gpmd``, handler "GoPro MET": gyroscope, accelerometer, GPS) and a file-recovery index ("SOS").
The output container decides what it can hold:

- MP4 and MOV take audio and telemetry as they are.  A timecode track is not copied (FFmpeg has no codec
  for it: the MP4 muxer refuses it at the header, MOV at the trailer); the new video stream is given the
  source's start timecode and the muxer writes a new ``tmcd`` track from it.
- Matroska and WebM take no data streams: telemetry is dropped with a note, the timecode kept as a tag.
- A data stream FFmpeg has no codec for and that is not a timecode (GoPro's SOS: byte offsets into the
  source file, meaningless in a new one) is dropped with a note.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

__all__ = ["StreamAction", "StreamPlan", "plan_streams", "clean_handler", "source_timecode", "opus_layout", "stream_label",
           "ISO_FORMATS", "MATROSKA_FORMATS"]

#: FFmpeg's muxers of the ISO family (MP4, MOV, ...): they take data tracks and write timecode tracks.
ISO_FORMATS = frozenset({"mp4", "mov", "ipod", "3gp", "3g2", "ismv", "psp"})
#: Matroska's muxers: audio, video and subtitles only.
MATROSKA_FORMATS = frozenset({"matroska", "webm"})
#: The highest frame rate a ``tmcd`` track can count (its frame field is one byte).
TIMECODE_MAX_FPS = 255
#: Channel layouts libopus takes in its default mapping family ("5.1" is FL FR FC LFE BL BR).
OPUS_LAYOUTS = {1: "mono", 2: "stereo", 3: "3.0", 4: "quad", 5: "5.0", 6: "5.1", 7: "6.1", 8: "7.1"}


class StreamAction(str, Enum):
    """What the writer does with one stream of the input."""

    COPY = "copy"  #: packets copied as they are (audio re-encoded to Opus where the container refuses it)
    TIMECODE = "timecode"  #: the start timecode carried by the new video stream
    DROP = "drop"  #: not written; the reason says why


@dataclass(frozen=True)
class StreamPlan:
    """One input stream's fate: its index, a short description, the action and (for a drop) why."""

    index: int
    label: str
    action: StreamAction
    reason: str = ""

    def note(self) -> str:
        """The one-line note a user reads for a stream not copied as it is ("" for a copy)."""
        if self.action is StreamAction.COPY:
            return ""
        return f"stream #{self.index} ({self.label}): {self.reason}"


def clean_handler(name: str | None) -> str | None:
    """A track's handler name without the length byte and padding some cameras write (GoPro: ``'\\x0bGoPro MET  '``
    is ``'GoPro MET'``), which tools that find telemetry by its name need.

    >>> clean_handler('\\x0bGoPro MET  ')
    'GoPro MET'
    >>> clean_handler('SoundHandler')
    'SoundHandler'
    """
    if not name:
        return None
    if len(name) > 1 and ord(name[0]) == len(name) - 1:
        name = name[1:]
    return name.strip(" \x00") or None


def _codec_name(stream) -> str | None:
    """FFmpeg's codec of a stream; None for a data stream it has no codec for (PyAV gives data streams no codec
    context, and the codec's name as the stream's)."""
    return getattr(stream, "name", None)


def stream_label(stream) -> str:
    """``audio, aac``; a data stream with its handler, which names it (``data, bin_data "GoPro MET"``)."""
    label = f"{stream.type}, {_codec_name(stream) or 'no codec'}"
    handler = clean_handler(stream.metadata.get("handler_name")) if stream.type == "data" else None
    return f'{label} "{handler}"' if handler else label


def is_timecode_track(stream) -> bool:
    """A ``tmcd`` track: a data stream with no FFmpeg codec and a ``timecode`` (FFmpeg's MOV demuxer sets it)."""
    return stream.type == "data" and _codec_name(stream) is None and "timecode" in stream.metadata


def source_timecode(container) -> str | None:
    """The start timecode the input states (its timecode track, a stream's or the container's metadata)."""
    for s in container.streams:
        if s.metadata.get("timecode"):
            return s.metadata["timecode"]
    return container.metadata.get("timecode")


def _timecode_plan(s, fmt: str, fps: float) -> StreamPlan:
    label = stream_label(s)
    if fmt in ISO_FORMATS and fps <= TIMECODE_MAX_FPS:
        return StreamPlan(s.index, label, StreamAction.TIMECODE, "timecode written again as the video's timecode "
                                                                 "track, from the same start")
    if fmt in MATROSKA_FORMATS:
        return StreamPlan(s.index, label, StreamAction.TIMECODE, "timecode kept as the video's TIMECODE tag "
                                                                 "(Matroska has no timecode track)")
    why = f"a timecode track counts at most {TIMECODE_MAX_FPS} frames a second" if fmt in ISO_FORMATS else \
        "this container has no timecode track: write .mp4 or .mov to keep it"
    return StreamPlan(s.index, label, StreamAction.DROP, f"dropped: {why}")


def _data_plan(s, fmt: str) -> StreamPlan:
    label = stream_label(s)
    if fmt in MATROSKA_FORMATS:
        return StreamPlan(s.index, label, StreamAction.DROP, "dropped: Matroska and WebM take no data streams "
                                                             "(telemetry among them): write .mp4 or .mov to keep it")
    if _codec_name(s) is None:
        return StreamPlan(s.index, label, StreamAction.DROP, "dropped: a data stream FFmpeg has no codec for (a "
                                                             "camera's recovery index and the like) cannot be copied")
    return StreamPlan(s.index, label, StreamAction.COPY)


def plan_streams(container, video_index: int, fmt: str, fps: float) -> list[StreamPlan]:
    """The plan for every stream of the input ``container`` but its video ``video_index``, into the output
    format ``fmt`` (FFmpeg's muxer name, e.g. ``mp4``, ``matroska``) at ``fps`` frames a second."""
    plans = []
    for s in container.streams:
        if s.index == video_index:
            continue
        if is_timecode_track(s):
            plans.append(_timecode_plan(s, fmt, fps))
        elif s.type == "data":
            plans.append(_data_plan(s, fmt))
        else:  # audio, subtitles, attachments: the container decides when the stream is added
            plans.append(StreamPlan(s.index, stream_label(s), StreamAction.COPY))
    return plans


def opus_layout(channels: int, layout) -> tuple[object, dict]:
    """The layout (and encoder options) that keeps ``channels`` channels in Opus: a named layout for up to 8
    (libopus's default mapping), else the input's ``layout`` as discrete channels (mapping family 255)."""
    if channels in OPUS_LAYOUTS:
        return OPUS_LAYOUTS[channels], {}
    return layout, {"mapping_family": "255"}
