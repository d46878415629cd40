"""The readout time measured from a video file or image sequence (:mod:`rsfix.readout.estimate`)."""

from __future__ import annotations

from itertools import islice

from .._blas import one_blas_thread
from ..errors import InputError
from ..lens import focal_from_fov
from ..media.source import open_source
from ..rs.scan import to_scan
from .estimate import ReadoutEstimate, band_data, readout_from_bands

__all__ = ["MAX_FRAMES", "SYNC_FRAMES", "measure_readout", "synchronise_gyro"]

#: Frames read at the most.
MAX_FRAMES = 300
#: Frames a gyro is synchronised on at the most (from the clip's start).
SYNC_FRAMES = 90


def measure_readout(source, *, scan: str = "top-to-bottom", fps: float | None = None,
                    max_frames: int = MAX_FRAMES, fov_deg: float | None = None) -> tuple[ReadoutEstimate, float]:
    """The readout of ``source`` from its first ``max_frames`` frames, and the frame rate it refers to;
    ``fov_deg``: the lens's horizontal field of view (of the stored frame), if known."""
    turn = to_scan(scan)
    with open_source(source, fps=fps) as src, one_blas_thread():
        rate = src.info.fps or fps
        frames = ((f.time_s, turn(f.luma)) for f in islice(src.frames(), max_frames))
        data, n, shape = band_data(frames)
        if not rate:
            return ReadoutEstimate(False, None, None, n, "the frame rate is unknown: give fps"), 0.0
        focal = None if fov_deg is None else focal_from_fov(src.info.width, fov_deg)
        return readout_from_bands(data, n, shape, rate, focal_px=focal), rate


def _check_frame_times(times, info, source) -> None:
    """Refuse frame times that are not one per frame of ``source``."""
    known = info.frames if info.frames and not info.frames_estimated else None
    if known is not None and len(times) != known:
        raise InputError(f"{len(times)} frame times for the {known} frames of {source}: give one time per frame, in "
                         "order (the times of a longer recording: keep the lines of these frames only, e.g. sed -n "
                         "'FIRST,LASTp' FILE)", param="frame_times")


def synchronise_gyro(source, log, *, scan: str = "top-to-bottom", fps: float | None = None,
                     max_frames: int = SYNC_FRAMES, fov_deg: float | None = None, frame_times_s=None,
                     readout=None):
    """:func:`rsfix.gyro.sync.synchronise` of gyro ``log`` with the first ``max_frames`` frames of ``source``
    (their own times: a video's timestamps, an image sequence's ``index / fps``; or ``frame_times_s``, one per
    frame of ``source`` on the log's clock, e.g. from :func:`rsfix.gyro.read.read_frame_times`); ``readout``: the
    readout where it is known, a fraction of the frame period or a :class:`~rsfix.timing.TimingSpec` (resolved
    against the clip's size and frame rate)."""
    from ..gyro.sync import synchronise

    turn = to_scan(scan)
    with open_source(source, fps=fps) as src, one_blas_thread():
        if frame_times_s is not None:
            _check_frame_times(frame_times_s, src.info, source)
        frames = [(f.time_s, turn(f.luma)) for f in islice(src.frames(), max_frames)]
        focal = None if fov_deg is None else focal_from_fov(src.info.width, fov_deg)
        rate, size = src.info.fps or fps, (src.info.height, src.info.width)
    readout_fraction = readout
    if readout is not None and not isinstance(readout, (int, float)):  # a TimingSpec
        readout_fraction = readout.resolve(*size, rate).readout_s * rate if rate else None
    times = [t for t, _ in frames]
    if frame_times_s is not None:
        if len(frame_times_s) < len(frames):
            raise InputError(f"{len(frame_times_s)} frame times for {len(frames)} frames or more of {source}: give "
                             "one time per frame, in order", param="frame_times")
        times = list(frame_times_s[:len(frames)])
    return synchronise([f for _, f in frames], times, log, focal_px=focal, readout_fraction=readout_fraction)
