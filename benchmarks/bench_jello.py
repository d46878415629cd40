"""Jello benchmark (issue #19): shaky clips corrected per frame and along the fitted path, against the exact
correction that knows the true path.

Run:  python benchmarks/bench_jello.py [--frames 24]

Clips of the shipped photo (320x240, 30 fps) under hand-held shake (2-6 Hz) and vibration (5, 8,
10 Hz) with a slow pan, readout fractions 0.3-1.0, exact rolling shutter, written as PNG
sequences; corrected with the global model (`constant`, `accelerating`), `--trajectory path` and the
default `auto` (the path where it explains the motion better, per frame).
Prints the mean PSNR (border of 16 px left out) against the global-shutter truth and each
method's share of the exact correction's gain (target: >= 85 % for the default), and the time.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from rsfix import CorrectionSettings, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.image.io import read_image, write_image
from rsfix.sim.demo import sample_image
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import exact_correction, render_clip

F = 30.0


def shake(freqs, amps, n, seed, pan=(120.0, 40.0)) -> MotionPath:
    return MotionPath.shake(freqs, amps, n, F, pan_px_s=pan, seed=seed)


def clip_scores(photo, path, t: SensorTiming, frames: int, methods: dict, *, border: int = 16):
    """Frames 0..frames-1 of ``photo`` moved by ``path`` (a :class:`MotionPath` or a turning camera) through
    ``t``'s rolling shutter, written as PNGs and corrected by ``correct_video`` with each of ``methods``
    (name -> :class:`CorrectionSettings` keywords): the mean PSNR against the global-shutter truth (a
    ``border`` left out) uncorrected, exactly corrected with the true path (the best any method can do),
    per method, and each method's seconds."""
    pairs = list(render_clip(photo, path, t, frames))
    m = np.zeros((t.rows, t.cols), bool)
    m[border:-border, border:-border] = True
    raw = np.mean([psnr(rs, gs, mask=m) for rs, gs in pairs])
    ex = np.mean([psnr(exact_correction(rs, path, k / t.fps, t), gs, mask=m) for k, (rs, gs) in enumerate(pairs)])
    got, seconds = {}, {}
    fraction = round(t.readout_s * t.fps, 12)
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "in"
        src.mkdir()
        for k, (rs, _) in enumerate(pairs):
            write_image(src / f"{k:04d}.png", rs)
        for name, opts in methods.items():
            out = Path(d) / name.replace(" ", "_")
            t0 = time.perf_counter()
            correct_video(src, out, TimingSpec(readout_fraction=fraction, fps=t.fps), CorrectionSettings(**opts))
            seconds[name] = time.perf_counter() - t0
            got[name] = np.mean([psnr(read_image(out / f"{k:06d}.png"), gs, mask=m) for k, (_, gs) in enumerate(pairs)])
    return raw, ex, got, seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=24)
    a = ap.parse_args()
    photo = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    motions = {"hand 2-6 Hz": ((2.0, 3.5, 6.0), (4.0, 3.0, 2.0)), "vib 5 Hz": ((5.0,), (4.0,)),
               "vib 8 Hz": ((8.0,), (3.0,)), "vib 10 Hz": ((10.0,), (2.0,)), "steady": ((), ())}
    methods = {"constant": {"trajectory": "constant"}, "accelerating": {"trajectory": "accelerating"},
               "path": {"trajectory": "path"}, "auto (default)": {}}
    print(f"{'clip':22s} {'raw':>6s} {'exact':>6s} " + " ".join(f"{k:>18s}" for k in methods))
    shares = {k: [] for k in methods}
    seconds = {k: 0.0 for k in methods}
    for seed, (name, (freqs, amps)) in enumerate(motions.items()):
        for r in (0.3, 0.6, 1.0):
            t = SensorTiming.from_readout_fraction(240, 320, r, F)
            raw, ex, got, took = clip_scores(photo, shake(freqs, amps, a.frames, seed), t, a.frames, methods)
            cells = []
            for mname, v in got.items():
                seconds[mname] += took[mname]
                share = (v - raw) / (ex - raw) if ex > raw + 0.5 else float("nan")
                if name != "steady":
                    shares[mname].append(share)
                cells.append(f"{v:6.2f} ({share * 100:4.0f} %)" if np.isfinite(share) else f"{v:6.2f}")
            print(f"{name + f' R={r}':22s} {raw:6.2f} {ex:6.2f} " + " ".join(f"{c:>18s}" for c in cells))
    print()
    for k, v in shares.items():
        v = np.array(v)
        print(f"{k:13s} share of the exact gain on shaky clips: mean {np.nanmean(v) * 100:.0f} %, "
              f"min {np.nanmin(v) * 100:.0f} %, >= 85 % on {np.mean(v >= 0.85) * 100:.0f} % of clips; "
              f"time {seconds[k]:.1f} s")


if __name__ == "__main__":
    main()
