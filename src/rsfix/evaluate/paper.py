"""The paper's Section V experiment, reproduced on exact simulation.

Ten consecutive 320 x 240 frames of a real photograph under an accelerating
camera motion; the global motion from frame 0 to each later frame is measured
by the proposed detector (16 windows, m = n = 10, U = V = 80) and by the
exhaustive SSD search (centred 120 x 90 template).  The paper's global motions
relative to frame 0 are the ground truth path.

How the path is rendered: the scene point imaged at the image centre of frame 0
(row a = (H - 1) / 2, read at ``a tau``) must appear ``D_k`` away in frame k,
i.e. at row ``a + D_k,y``, which is read at ``s_k = k / F + (a + D_k,y) tau``.
The content displacement ``p(t)`` is therefore the piecewise-linear path
through the knots ``(s_k, D_k)``: constant velocity between knots,
accelerating along the path, exactly what the simulator renders.

Displacements up to 63 px exceed what an 80 x 80 search window reaches
around a fixed template (35 px).  The detector is re-centred: the search for
frame k starts at the estimate for frame k - 1 (``initial=``), as a tracker
over the sequence would; windows whose content has left the frame are
rejected by their validity test and PMVselect votes among the rest.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from ..image.luma import luma_255
from ..motion.detector import estimate_motion
from ..motion.exhaustive import exhaustive_search
from ..options import MotionOptions
from ..sim.demo import sample_image
from ..sim.simulate import MotionPath, render_frame
from ..timing import SensorTiming

__all__ = ["PAPER_PATH_PX", "PaperFrame", "PaperResult", "paper_path", "run_paper_experiment"]

#: Global motion of frames 1..9 relative to frame 0 in the paper's Table I (px).
PAPER_PATH_PX = ((2, -1), (7, -2), (15, 0), (22, 0), (31, 0), (38, 1), (45, 3), (53, 5), (63, 7))


@dataclass(frozen=True)
class PaperFrame:
    index: int
    truth_px: tuple[float, float]
    proposed_px: tuple[float, float] | None
    local_px: np.ndarray
    valid: np.ndarray
    exhaustive_px: tuple[float, float]
    proposed_s: float
    exhaustive_s: float


@dataclass(frozen=True)
class PaperResult:
    frames: tuple[PaperFrame, ...]
    proposed_s: float
    exhaustive_s: float
    exhaustive_engine: str

    def to_json(self) -> dict:
        f = lambda v: None if v is None else [float(v[0]), float(v[1])]  # noqa: E731
        return {"frames": [{"index": fr.index, "truth": f(fr.truth_px), "proposed": f(fr.proposed_px),
                            "exhaustive": f(fr.exhaustive_px),
                            "local": [[float(a), float(b)] for a, b in fr.local_px],
                            "valid": [bool(v) for v in fr.valid]} for fr in self.frames],
                "proposed_s": self.proposed_s, "exhaustive_s": self.exhaustive_s,
                "exhaustive_engine": self.exhaustive_engine}


def paper_path(path_px, timing: SensorTiming) -> MotionPath:
    """The content path whose frame-0-to-frame-k motion at the image centre is ``path_px[k - 1]``."""
    a = (timing.rows - 1) / 2.0
    d = np.vstack([np.zeros((1, 2)), np.asarray(path_px, dtype=np.float64).reshape(-1, 2)])
    k = np.arange(len(d))
    s = k / timing.fps + (a + d[:, 1]) * timing.row_time_s
    return MotionPath(s, d)


def run_paper_experiment(*, path_px=PAPER_PATH_PX, size=(320, 240), fps: float = 30.0,
                         readout_fraction: float = 0.9, engine: str = "direct",
                         source: np.ndarray | None = None, repeat: int = 5) -> PaperResult:
    """Render the sequence, measure it with both methods, time them.

    Parameters
    ----------
    path_px : sequence of (dx, dy)
        Ground-truth global motion of frames 1.. relative to frame 0.
    size : (width, height)
    fps, readout_fraction : float
        Timing of the simulated camera.
    engine : {"direct", "opencv"}
        Exhaustive-search engine: "direct" is the paper's term-by-term SSD.
    source : ndarray, optional
        Scene photograph (default: the shipped sample, upscaled to 640 x 640).
    repeat : int
        The proposed detector's time per frame is the median of this many
        runs (it takes about a millisecond, so one run is at the mercy of the
        machine's noise); the exhaustive search runs once.
    """
    w, h = size
    timing = SensorTiming.from_readout_fraction(h, w, readout_fraction, fps)
    if source is None:
        source = cv2.resize(sample_image(), (2 * w, 2 * w), interpolation=cv2.INTER_CUBIC)
    path = paper_path(path_px, timing)
    frames = [render_frame(source, path, frame_time_s=k / fps, row_time_s=timing.row_time_s, size=size)
              for k in range(len(path_px) + 1)]
    paper = MotionOptions("paper")
    estimate_motion(frames[0], frames[1], paper)  # warm-up (imports, OpenCV's first-call set-up), not timed
    out = []
    guess = None
    l0 = luma_255(frames[0])
    for k in range(1, len(frames)):
        times = []
        for _ in range(max(1, repeat)):
            t0 = time.perf_counter()
            est = estimate_motion(frames[0], frames[k], paper, initial=guess)
            times.append(time.perf_counter() - t0)
        t_prop = float(np.median(times))
        if est.global_px is not None:
            guess = tuple(est.global_px)
        t0 = time.perf_counter()
        d_ex, _ = exhaustive_search(l0, luma_255(frames[k]), engine=engine)
        t_ex = time.perf_counter() - t0
        out.append(PaperFrame(k, tuple(float(v) for v in path_px[k - 1]),
                              None if est.global_px is None else tuple(float(v) for v in est.global_px),
                              est.local_px, est.valid, (float(d_ex[0]), float(d_ex[1])), t_prop, t_ex))
    return PaperResult(tuple(out), sum(f.proposed_s for f in out), sum(f.exhaustive_s for f in out), engine)
