"""Live benchmark (issue #16): the global model at 640x480 as a live source, frames per second and latency.

Run:  python benchmarks/bench_live.py [--frames 300] [--keep DIR]

A 640x480 clip (simulated rolling shutter, readout 0.9, moving along a changing path; `bench_video.py`'s)
is read three ways:
  * as a live source through FFmpeg's lavfi (`movie=clip.mp4`, what `--input-format lavfi` reads),
    corrected and encoded end to end by `correct_video` with latency `low` (the CLI's default for
    live sources) and `full`: frames per second (target >= 30) and the latency in frames;
  * its decoded frames pushed one by one into `rsfix.Corrector`: the time each push takes, and the
    latency of a frame from its arrival to its output at the clip's 30 fps (it waits for its next
    neighbour, 1/30 s, then for that push's correction).
Each timing is the best of 2 runs; the machine is noisy, compare within a run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_video import make_clip  # noqa: E402

from rsfix import CorrectionSettings, Corrector, EncodeOptions, TimingSpec, VideoInput, correct_video  # noqa: E402
from rsfix.media.source import VideoSource

FPS = 30
TIMING = TimingSpec(readout_fraction=0.9)


def end_to_end(clip: Path, out: Path, latency: str, frames: int) -> tuple[float, int, int]:
    """Best-of-2 (fps, latency in frames, frames left uncorrected) of correcting the clip read through lavfi."""
    best, rep = 0.0, None
    for _ in range(2):
        rep = correct_video(VideoInput(f"movie={clip}", "lavfi", frames), out, TIMING,
                            CorrectionSettings(latency=latency), encode=EncodeOptions(preset="veryfast"), force=True)
        best = max(best, rep.frames / rep.seconds)
    return best, rep.latency_frames, rep.uncorrected


def pushes(clip: Path, latency: str) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Seconds each push took, and (frame, push that gave it out) for every frame."""
    with VideoSource(clip) as src:
        decoded = list(src.frames())
    c = Corrector(TIMING, CorrectionSettings(latency=latency), fps=FPS)
    took, out = [], []
    for k, f in enumerate(decoded):
        t0 = time.perf_counter()
        done = c.push(f)
        took.append(time.perf_counter() - t0)
        out += [(d.index, k) for d in done]
    out += [(d.index, len(decoded)) for d in c.finish()]
    return np.array(took), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--keep", type=Path, help="keep the clips in this folder")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = args.keep or Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        clip = d / "live640.mp4"
        make_clip(clip, 640, 480, args.frames, FPS)
        print(f"640x480, {args.frames} frames at {FPS} fps, read live through lavfi (movie=...), "
              "global model, libx264 veryfast")
        for latency in ("low", "full"):
            fps, held, bad = end_to_end(clip, d / f"out_{latency}.mp4", latency, args.frames)
            print(f"  latency {latency:4s}: {fps:6.1f} fps end to end (target >= 30), each frame written {held} "
                  f"frames after it was read, {bad} frames without reliable motion")
        print("rsfix.Corrector alone on the decoded frames (push by push)")
        for latency in ("low", "full"):
            best = None
            for _ in range(2):
                took, out = pushes(clip, latency)
                best = took if best is None or np.median(took) < np.median(best) else best
            held = max(k - i for i, k in out[:-1])
            # frame i arrives at i / FPS; it comes out when push k (arriving at k / FPS) has been corrected
            ms = [1e3 * ((k - i) / FPS + best[k]) for i, k in out if k < len(best)]
            print(f"  latency {latency:4s}: push median {1e3 * np.median(best):5.1f} ms, 95th percentile "
                  f"{1e3 * np.percentile(best, 95):5.1f} ms ({1 / np.median(best):5.0f} frames/s); held {held} "
                  f"frames; arrival to output median {np.median(ms):5.1f} ms, max {max(ms):5.1f} ms")


if __name__ == "__main__":
    main()
