"""What an assumed readout gives (issue #32): the fixed readout fraction rsfix falls back on when nothing
states or measures a clip's own.

Run:  python benchmarks/assumed_readout.py [--cases 40] [--seed N] [--photos DIR]

Fresh cases are drawn at random on every run (the seed is printed; ``--seed`` repeats a run): a true
readout fraction uniform in 0.2-1.0, a pan of 2-40 px per frame in any direction (half the cases with a
hand-held shake on top), content cut at random from the shipped photo (or the photos of ``--photos``), a
320x240 clip of 8 frames at 30 fps rendered with an exact rolling shutter.  Each clip is corrected with the
global model at each assumed fraction and at its true one; the gain is the PSNR gained over the
uncorrected frames (interior, against the global-shutter truth) as a share of what the true readout gains.
A negative gain is a clip made worse than leaving it alone.  Prints, per assumed fraction, the median and
5th percentile of the gain, and the share of clips made worse; then the same split by true readout.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from rsfix import CorrectionSettings, Corrector, MotionPath, SensorTiming, TimingSpec
from rsfix.evaluate.metrics import psnr
from rsfix.image.io import read_image
from rsfix.sim.demo import sample_image
from rsfix.sim.simulate import render_clip

FPS, W, H, FRAMES = 30.0, 320, 240, 8
ASSUMED = tuple(round(float(a), 2) for a in np.arange(0.2, 1.01, 0.1))


def _photos(folder: str | None) -> list[np.ndarray]:
    if not folder:
        return [sample_image()]
    files = sorted(p for p in Path(folder).rglob("*") if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    return [read_image(p)[..., :3] for p in files] or [sample_image()]


def _case(rng: np.random.Generator, photos: list[np.ndarray]) -> dict:
    """One fresh case: content, motion and the true readout fraction."""
    photo = photos[rng.integers(len(photos))]
    scale = rng.uniform(1.5, 3.0)
    big = cv2.resize(photo, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    speed = rng.uniform(2.0, 40.0) * FPS
    angle = rng.uniform(0, 2 * np.pi)
    pan = (speed * np.cos(angle), speed * np.sin(angle))
    if rng.random() < 0.5:
        path = MotionPath.shake((2.0, 4.0), tuple(rng.uniform(1.0, 4.0, 2)), FRAMES + 2, FPS, pan_px_s=pan,
                                seed=int(rng.integers(1 << 30)))
    else:
        path = MotionPath.constant(pan)
    return {"scene": big, "path": path, "true": float(rng.uniform(0.2, 1.0)), "speed_px": speed / FPS}


def _score(frames, truths, fraction: float) -> float:
    """Mean interior PSNR of the clip corrected with readout ``fraction`` (frames 1..n-2)."""
    c = Corrector(TimingSpec(readout_fraction=fraction, fps=FPS), CorrectionSettings())
    out = []
    for f in frames:
        out += c.push(f)
    out += c.finish()
    mask = np.zeros((H, W), bool)
    mask[H // 8:-H // 8, W // 8:-W // 8] = True
    return float(np.mean([psnr(o.image, truths[o.index], mask=mask) for o in out[1:-1]]))


def _gains(case: dict) -> dict[float, float] | None:
    timing = SensorTiming.from_readout_fraction(H, W, case["true"], FPS)
    pairs = list(render_clip(case["scene"], case["path"], timing, FRAMES))
    frames, truths = [p[0] for p in pairs], [p[1] for p in pairs]
    mask = np.zeros((H, W), bool)
    mask[H // 8:-H // 8, W // 8:-W // 8] = True
    raw = float(np.mean([psnr(f, t, mask=mask) for f, t in zip(frames[1:-1], truths[1:-1])]))
    exact = _score(frames, truths, case["true"])
    if exact - raw < 1.0:  # too little distortion to judge a share of the gain by
        return None
    return {a: (_score(frames, truths, a) - raw) / (exact - raw) for a in ASSUMED}


def _row(label: str, g: np.ndarray) -> str:
    if not len(g):
        return f"{label:>10}  (no case)"
    return (f"{label:>10}  median {np.median(g):6.2f}  p5 {np.percentile(g, 5):6.2f}  "
            f"worse than uncorrected {np.mean(g < 0) * 100:5.1f} %  (n={len(g)})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--seed", type=int, default=None, help="repeat a run (default: a new seed, printed)")
    ap.add_argument("--photos", default=None, help="a folder of photos to cut content from (default: the shipped one)")
    a = ap.parse_args()
    seed = a.seed if a.seed is not None else int(time.time() * 1000) % (1 << 31)
    print(f"seed {seed}; {a.cases} cases; assumed fractions {ASSUMED}")
    rng = np.random.default_rng(seed)
    photos = _photos(a.photos)
    rows, trues = [], []
    t0 = time.perf_counter()
    while len(rows) < a.cases:
        case = _case(rng, photos)
        g = _gains(case)
        if g is not None:
            rows.append(g)
            trues.append(case["true"])
    trues = np.array(trues)
    print(f"({time.perf_counter() - t0:.0f} s)\nshare of the true readout's PSNR gain, per assumed fraction:")
    for f in ASSUMED:
        print(_row(f"{f:.1f}", np.array([r[f] for r in rows])))
    for lo, hi in ((0.2, 0.4), (0.4, 0.7), (0.7, 1.0)):
        sel = (trues >= lo) & (trues < hi + 1e-9)
        print(f"\ntrue readout {lo:.1f}-{hi:.1f}:")
        for f in ASSUMED:
            print(_row(f"{f:.1f}", np.array([r[f] for r, s in zip(rows, sel) if s])))


if __name__ == "__main__":
    main()
