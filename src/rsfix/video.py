"""Correcting video files and image sequences end to end, streaming.

Pipeline per frame: decode -> orient to the scan direction -> luma to the
:class:`~rsfix.temporal.MotionTracker` (velocity from both neighbours) ->
model (:func:`rsfix.correct.plan_correction`) plus an optional fixed zoom ->
warp (all planes) -> orient back -> encode.  Frames wait only until their
neighbours' motion is known (at most ``window`` frames), so memory does not
grow with the length of the clip.  ``zoom="auto"`` first runs the motion pass
alone over the whole clip (decoding it twice) to find the smallest fixed zoom
that hides every undefined border.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .correct import plan_correction
from .dense import check_trajectory, combine_views, dense_maps, dense_settings
from .flow import dense_flow_both
from .errors import InputError
from .framing import SCANS, auto_zoom, zoom_matrix
from .framing import from_scan as _from_scan
from .framing import to_scan as _to_scan
from .framing import zoom_grid as _zoom_grid, zoom_maps
from .trajectory import focal_from_fov
from .model import accelerating_source_map, anchor_row
from .imageio import atomic_path, check_output
from .temporal import FrameMotion, MotionTracker
from .timing import SensorTiming
from .videoio import SequenceWriter, VideoSource, VideoWriter, is_sequence, open_source

__all__ = ["VideoReport", "correct_video"]

@dataclass(frozen=True)
class VideoReport:
    frames: int
    seconds: float
    zoom: float
    uncorrected: int
    padded: bool
    skipped_streams: tuple[str, ...]
    motions: tuple[FrameMotion, ...] = ()


class Progress:
    """``frames, fps, ETA`` on one stderr line, redrawn at most 4 times a second."""

    def __init__(self, total: int | None, enabled: bool, label: str = "correcting"):
        self.total, self.enabled, self.label = total, enabled, label
        self.start = time.perf_counter()
        self.last = 0.0
        self.n = 0

    def update(self, n: int = 1) -> None:
        self.n += n
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.25 and (self.total is None or self.n < self.total):
            return
        self.last = now
        el = now - self.start
        fps = self.n / el if el > 0 else 0.0
        if self.total:
            eta = (self.total - self.n) / fps if fps > 0 else 0.0
            bar = "#" * int(24 * self.n / self.total)
            msg = f"\r{self.label} [{bar:24s}] {self.n}/{self.total} frames  {fps:5.1f} fps  ETA {eta:4.0f} s"
        else:
            msg = f"\r{self.label} {self.n} frames  {fps:5.1f} fps"
        sys.stderr.write(msg)
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.n:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _write_log(path: Path, motions: list[FrameMotion]) -> None:
    rows = [m.to_json() for m in motions]
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".json":
            tmp.write_text(json.dumps({"frames": rows}, indent=1))
        else:
            with open(tmp, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["frame"])
                w.writeheader()
                w.writerows(rows)


def _run_global(frames, warp, tr: MotionTracker, precomputed, velocity, source) -> None:
    """One velocity per frame: from the precomputed pass, a given velocity, or the tracker (with lookahead)."""
    pending: deque = deque()
    done = 0

    def emit(ms) -> None:
        nonlocal done
        for m in ms:
            warp(pending.popleft(), m)
            done += 1

    for f in frames:
        pending.append(f)
        i = done + len(pending) - 1
        if precomputed is not None:
            if i >= len(precomputed):
                raise InputError(f"{source}: changed while being read (more frames on the second pass)")
            emit([precomputed[i]])
        elif velocity is not None:
            emit([FrameMotion(i, f.time_s, None, tuple(velocity), True, 0)])
        else:
            emit(tr.push(f.time_s, f.luma))
    if precomputed is None and velocity is None:
        emit(tr.finish())


def _run_dense(frames, write, timing: SensorTiming, anchor: float, quality, zgrid, interp: str, border: str,
               source, trajectory: str = "constant", focal_px: float | None = None) -> None:
    """Per-pixel velocity from both neighbours (one at the ends); three frames in memory.

    ``zgrid``: the zoom's sampling grid (:func:`rsfix.framing.zoom_grid`), or None without zoom.
    """
    index = 0

    settings = dense_settings(quality)

    def emit(cur, neighbours, flows) -> None:
        nonlocal index
        dm = dense_maps(flows, timing.row_time_s, anchor, quality=settings, trajectory=trajectory,
                        luma=cur.luma if trajectory == "rigid" else None, focal_px=focal_px)
        v, reliable = dm.velocity, dm.reliable
        (mx, my), *maps = zoom_maps([dm.own, *dm.neighbours], zgrid)  # every map sampled at the zoomed grid
        med = np.median(v.reshape(-1, 2), axis=0)
        m = FrameMotion(index, cur.time_s, None, (float(med[0]), float(med[1])), bool(reliable.mean() > 0.5),
                        len(neighbours))

        def sample(frame, x, y):
            return frame.warp_map(x, y, interp=interp, border=border)

        out = combine_views(sample(cur, mx, my), (mx, my), neighbours, maps, settings.agreement_levels, sample)
        write(out, m)
        index += 1

    def towards(cur, n, fwd_bwd, cur_first: bool):
        """(flow cur -> n, flow back, dt) from the pair's flows (the back flow is used only by the check)."""
        fwd, bwd = fwd_bwd
        return (fwd, bwd, n.time_s - cur.time_s) if cur_first else (bwd, fwd, n.time_s - cur.time_s)

    window: deque = deque()
    # pairs[i]: the flows window[i] -> window[i + 1] and back, measured once for both frames (one homography)
    pairs: deque = deque()
    for f in frames:
        window.append(f)
        if len(window) >= 2:
            pairs.append(dense_flow_both(window[-2].luma, window[-1].luma, settings.flow))
        if len(window) == 2 and index == 0:
            emit(window[0], [window[1]], [towards(window[0], window[1], pairs[0], True)])
        elif len(window) == 3:
            emit(window[1], [window[0], window[2]], [towards(window[1], window[0], pairs[0], False),
                                                    towards(window[1], window[2], pairs[1], True)])
            window.popleft()
            pairs.popleft()
    if len(window) == 2:
        emit(window[1], [window[0]], [towards(window[1], window[0], pairs[0], False)])
    elif index == 0:
        raise InputError(f"{source}: a single frame: the dense model needs at least two frames")


def correct_video(source: str | Path, output: str | Path, *, timing_for: Callable[[int, int, float], SensorTiming],
                  fps: float | None = None, velocity: tuple[float, float] | None = None, anchor: str = "middle",
                  interp: str = "linear", border: str = "replicate", zoom: float | str | None = None,
                  scan: str = "top-to-bottom", smooth: bool = True, motion_options: dict | None = None,
                  codec: str = "libx264", crf: float | None = 18, preset: str | None = "medium",
                  motion_log: str | Path | None = None, progress: bool = False, force: bool = False,
                  model: str = "global", quality: str = "balanced", trajectory: str = "constant",
                  hfov_deg: float | None = None, inputs=()) -> VideoReport:
    """Correct a video file or image sequence; write a video file or image sequence.

    Parameters
    ----------
    source, output : path or pattern
        A video file (detected by content), a folder of images or a printf
        pattern such as ``frames/%05d.png``.
    timing_for : callable (rows, cols, fps) -> SensorTiming
        Builds the timing of a scan-oriented frame (rows are read in order).
    fps : float, optional
        Frame rate of an image sequence (a video says its own).
    velocity : (vx, vy), optional
        Known constant velocity in px/s of the scan-oriented frame; skips motion detection.
    anchor, interp, border : str
        As for :func:`rsfix.correct.correct_image`.
    zoom : None, float or "auto"
        Fixed zoom about the centre applied to every frame; "auto" finds the
        smallest that hides the borders the correction leaves undefined.
    scan : one of :data:`SCANS`
    smooth : bool
        Check each frame's motion against its neighbours' (see :mod:`rsfix.temporal`).
    codec, crf, preset : encoder settings (crf and preset apply to libx264/libx265).
    motion_log : path, optional
        Per-frame displacement, velocity and validity as CSV or JSON (by extension).
    progress : bool
        Progress bar on stderr.
    model : {"global", "dense"}
        One velocity per frame (the paper's model), or a per-pixel velocity
        from optical flow to both neighbours (:mod:`rsfix.dense`).
    quality : {"fast", "balanced", "best"}
        Dense flow quality.
    trajectory : {"constant", "rigid", "accelerating"}
        Dense model: how a pixel moves between its row's instant and the anchor's
        (:func:`rsfix.dense.correct_dense`).  ``accelerating`` uses the change of each pixel's
        velocity from the pair before the frame to the pair after it (the first and last frames,
        with one neighbour, keep their constant velocity).
    hfov_deg : float, optional
        Horizontal field of view of the lens, over the stored frame's width, for the rigid
        trajectories (:func:`rsfix.trajectory.focal_from_fov`; default: the narrow-angle model).
    """
    if model not in ("global", "dense"):
        raise InputError(f"unknown model {model!r}: use 'global' or 'dense'")
    if model == "dense" and (zoom == "auto" or velocity is not None):
        raise InputError("--model dense measures motion per pixel: --velocity and --zoom auto work with "
                         "--model global (a fixed --zoom factor works with both)")
    check_trajectory(trajectory, model=model, hfov_deg=hfov_deg)
    if scan not in SCANS:
        raise InputError(f"unknown scan direction {scan!r}: use one of {', '.join(SCANS)}")
    out_is_seq = is_sequence(output) or Path(str(output)).suffix == ""  # a folder of images
    if not out_is_seq:
        check_output(output, [source, *inputs], force=force)
    if motion_log is not None:
        check_output(motion_log, [source, output], force=force)
    to_scan, from_scan = _to_scan(scan), _from_scan(scan)
    t_start = time.perf_counter()

    src = open_source(source, fps=fps)
    try:
        info = src.info
        nominal_fps = info.fps or fps
        if not nominal_fps:
            raise InputError(f"{source}: the frame rate is unknown: give --fps")
        rows, cols = (info.height, info.width) if scan in SCANS[:2] else (info.width, info.height)
        timing = timing_for(rows, cols, nominal_fps)

        def tracker() -> MotionTracker:
            return MotionTracker(timing.row_time_s, smooth=smooth, motion_options=motion_options)

        def affine_of(m: FrameMotion) -> np.ndarray:
            return plan_correction(m.velocity_px_s, timing, anchor=anchor).affine

        motions: list[FrameMotion] = []
        zoom_value = 1.0
        precomputed: list[FrameMotion] | None = None
        if zoom == "auto":
            precomputed = []
            tr = tracker()
            bar = Progress(info.frames, progress, "measuring motion")
            with open_source(source, fps=fps) as first_pass:  # motion only: a second decode of the clip
                for f in first_pass.frames():
                    luma = to_scan(f.luma)
                    if velocity is None:
                        precomputed += tr.push(f.time_s, luma)
                    else:
                        precomputed.append(FrameMotion(len(precomputed), f.time_s, None, tuple(velocity), True, 0))
                    bar.update()
            if velocity is None:
                precomputed += tr.finish()
            bar.close()
            zoom_value = auto_zoom([affine_of(m) for m in precomputed], cols, rows)
        elif zoom is not None:
            zoom_value = float(zoom)
            if not np.isfinite(zoom_value) or zoom_value < 1.0:
                raise InputError(f"--zoom {zoom} must be 'auto' or a number >= 1")
        zmat = zoom_matrix(zoom_value, cols, rows)
    except BaseException:
        src.close()
        raise

    writer = None
    bar = Progress(info.frames, progress)
    try:
        if out_is_seq:
            writer = SequenceWriter(output, force=force)
        else:
            writer = VideoWriter(output, src if isinstance(src, VideoSource) else None, codec=codec, crf=crf,
                                 preset=preset, fps=nominal_fps)
        frames = (f.map_planes(to_scan) for f in src.frames(on_packet=writer.copy_packet))

        def write(frame, m: FrameMotion) -> None:
            writer.write(frame.map_planes(from_scan))
            motions.append(m)
            bar.update()

        a_row = anchor_row(timing, anchor)
        zgrid = _zoom_grid(zoom_value, cols, rows) if zoom_value != 1.0 else None  # for maps (the affine has zmat)
        if model == "dense":
            focal = None if hfov_deg is None else focal_from_fov(info.width, hfov_deg)
            _run_dense(frames, write, timing, a_row, quality, zgrid, interp, border, source, trajectory, focal)
        else:
            def warp(frame, m: FrameMotion) -> None:
                # without acceleration the per-row map is the affine model exactly, and the affine warp is faster
                if trajectory == "accelerating" and m.acceleration_px_s2 != (0.0, 0.0):
                    maps = accelerating_source_map(m.velocity_px_s, m.acceleration_px_s2, timing, a_row,
                                                   velocity_row=m.velocity_offset_s / timing.row_time_s)
                    (mx, my), = zoom_maps([maps], zgrid)
                    write(frame.warp_map(mx, my, interp=interp, border=border), m)
                else:
                    write(frame.warp(affine_of(m) @ zmat, interp=interp, border=border), m)

            _run_global(frames, warp, tracker(), precomputed, velocity, source)
        writer.close(ok=True)
    except BaseException:
        if writer is not None:
            writer.close(ok=False)
        raise
    finally:
        src.close()
        bar.close()
    uncorrected = sum(not m.valid for m in motions)
    if motion_log is not None:
        _write_log(Path(motion_log), motions)
    return VideoReport(len(motions), time.perf_counter() - t_start, zoom_value, uncorrected, writer.padded,
                       tuple(writer.skipped), tuple(motions))
