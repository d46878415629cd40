"""The readout time measured from a video file or image sequence (:mod:`rsfix.readout.estimate`)."""

from __future__ import annotations

from itertools import islice

import numpy as np

from .._blas import one_blas_thread
from ..errors import InputError
from ..lens import focal_from_fov
from ..media.source import open_source
from ..rs.scan import to_scan
from .estimate import ReadoutEstimate, band_data, readout_from_bands

__all__ = ["MAX_FRAMES", "SYNC_FRAMES", "SYNC_SEARCH_FRAMES", "measure_readout", "synchronise_gyro"]

#: Frames read at the most.
MAX_FRAMES = 300
#: Frames a gyro is synchronised on at the most (consecutive: the window of them the gyro turns the most in).
SYNC_FRAMES = 90
#: The window a gyro is synchronised on lies within this many frames from the clip's start.
SYNC_SEARCH_FRAMES = 600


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


def _window(src, log, frame_times_s, max_frames: int, in_camera) -> int:
    """The first frame of the window a gyro is synchronised on (:func:`rsfix.gyro.sync.sync_window`) among the
    first :data:`SYNC_SEARCH_FRAMES` of ``src``, at their nominal times (a video's ``index / fps``) or ``frame_times_s``."""
    from ..gyro.sync import sync_window

    rate, known = src.info.fps, src.info.frames
    if frame_times_s is not None:
        times = np.asarray(frame_times_s, np.float64)[:SYNC_SEARCH_FRAMES]
    elif rate and known:
        times = np.arange(min(known, SYNC_SEARCH_FRAMES)) / rate
    else:
        return 0
    return sync_window(log, times, max_frames, in_camera)


def synchronise_gyro(source, log, *, scan: str = "top-to-bottom", fps: float | None = None,
                     fov_deg: float | None = None, frame_times_s=None, readout=None, in_camera=None):
    """:func:`rsfix.gyro.sync.synchronise` of gyro ``log`` with :data:`SYNC_FRAMES` consecutive frames of ``source``,
    those among its first :data:`SYNC_SEARCH_FRAMES` over which the gyro turns the most
    (:func:`rsfix.gyro.sync.sync_window`), at their own times (a video's timestamps, an image sequence's
    ``index / fps``; or ``frame_times_s``, one per frame of ``source`` on the log's clock, e.g. from
    :func:`rsfix.gyro.read.read_frame_times`); ``readout``: the readout where it is known, a fraction of the frame
    period or a :class:`~rsfix.timing.TimingSpec` (resolved against the clip's size and frame rate); ``in_camera``:
    the orientations the camera's own stabilisation recorded (:func:`rsfix.gyro.in_camera.recorded_orientation`),
    one per frame of ``source``, composed with the gyro (rows read top to bottom only: the recorded orientations
    are in the stored frame's axes)."""
    from ..gyro.sync import synchronise

    if in_camera is not None and str(scan) != "top-to-bottom":
        raise InputError("the camera's recorded stabilisation is in the stored frame's axes: a clip whose rows are "
                         "read otherwise is synchronised without it", param="scan")
    turn = to_scan(scan)
    with open_source(source, fps=fps) as src, one_blas_thread():
        if frame_times_s is not None:
            _check_frame_times(frame_times_s, src.info, source)
        start = _window(src, log, frame_times_s, SYNC_FRAMES, in_camera)
        frames = [(f.time_s, turn(f.luma)) for f in islice(src.frames(), start, start + SYNC_FRAMES)]
        focal = None if fov_deg is None else focal_from_fov(src.info.width, fov_deg)
        rate, size = src.info.fps or fps, (src.info.height, src.info.width)
    readout_fraction = readout
    if readout is not None and not isinstance(readout, (int, float)):  # a TimingSpec
        readout_fraction = readout.resolve(*size, rate).readout_s * rate if rate else None
    times = [t for t, _ in frames]
    if frame_times_s is not None:
        if len(frame_times_s) < start + len(frames):
            raise InputError(f"{len(frame_times_s)} frame times for {start + len(frames)} frames or more of {source}: "
                             "give one time per frame, in order", param="frame_times")
        times = list(frame_times_s[start:start + len(frames)])
    return synchronise([f for _, f in frames], times, log, focal_px=focal, readout_fraction=readout_fraction,
                       in_camera=None if in_camera is None else in_camera.from_frame(start))
