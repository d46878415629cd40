"""Core benchmark (issue #2): motion estimation and correction speed and accuracy.

Run:  python benchmarks/bench_core.py [--pairs N] [--repeat R]

Prints, for 320x240 and 1920x1080 rolling-shutter pairs rendered with the
exact simulator from the shipped photograph (known motion):
  * rsfix LK (16 windows, PMVselect) per pair,
  * cv2.phaseCorrelate on the full luma frame,
  * exhaustive SSD search of the centred template (cv2.matchTemplate engine,
    and at 320x240 the direct term-by-term engine, the paper's algorithm),
with the median error against ground truth and the time ratios measured in
this same run; then correcting a 1080p RGB frame against one cv2.remap of it.
Timings are medians of R runs on this machine; ratios are what to compare.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from rsfix import MotionOptions, SensorTiming, correct_still, estimate_motion, simulate_rolling_shutter
from rsfix.sim.demo import sample_image
from rsfix.image.luma import to_luma
from rsfix.rs.scaler import displacement_to_velocity, velocity_to_displacement


def timed(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def phase_correlate(a, b):
    (dx, dy), _ = cv2.phaseCorrelate(to_luma(a).astype(np.float64), to_luma(b).astype(np.float64))
    return np.array([dx, dy])


def pairs(width, height, n, seed=3):
    scale = max(width / 400, height / 300) * 1.25
    src = sample_image()
    src = cv2.resize(src, (int(512 * scale), int(512 * scale)), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(height, width, 1.0, 30.0)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        ang = rng.uniform(0, 2 * np.pi)
        mag = rng.uniform(2, 15) * width / 320
        v = displacement_to_velocity((mag * np.cos(ang), mag * np.sin(ang)), t).as_array()
        f0, f1 = simulate_rolling_shutter(src, v, t, frames=2)
        out.append((f0, f1, velocity_to_displacement(v, t)))
    return out


def bench_motion(width, height, n, repeat, direct):
    methods = {
        "rsfix lk": lambda a, b: estimate_motion(a, b).global_px,
        "phaseCorrelate full frame": phase_correlate,
        "exhaustive (matchTemplate)": lambda a, b: estimate_motion(a, b, MotionOptions("exhaustive")).global_px,
    }
    if direct:
        from rsfix.motion.exhaustive import exhaustive_search
        from rsfix.image.luma import luma_255

        methods["exhaustive (direct, paper)"] = lambda a, b: exhaustive_search(luma_255(a), luma_255(b),
                                                                               engine="direct")[0]
    data = pairs(width, height, n)
    rows = {}
    for name, fn in methods.items():
        times, errs = [], []
        for f0, f1, truth in data:
            r = repeat if "direct" not in name else 1
            t, d = timed(lambda: fn(f0, f1), r)
            times.append(t)
            errs.append(np.inf if d is None else float(np.hypot(*(np.asarray(d) - truth))))
        rows[name] = (float(np.median(times)), float(np.median(errs)), float(np.max(errs)))
    base = rows["rsfix lk"][0]
    print(f"\nmotion estimation per pair at {width}x{height} ({n} pairs, displacement 2-15 px at 320 wide, scaled)")
    print(f"  {'method':28s} {'time/pair':>11s} {'x rsfix':>9s} {'median err':>11s} {'max err':>9s}")
    for name, (t, med, mx) in rows.items():
        print(f"  {name:28s} {t * 1e3:9.3f}ms {t / base:9.1f} {med:9.3f}px {mx:7.3f}px")
    return rows


def bench_correct(repeat):
    h, w = 1080, 1920
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur((rng.random((h, w, 3)) * 255).astype(np.uint8), (0, 0), 1.0)
    t = SensorTiming.from_readout_fraction(h, w, 1.0, 30.0)
    mx, my = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    mx += 0.3 * my / h * 30
    my *= 1.01
    t_remap, _ = timed(lambda: cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), repeat)
    t_corr, _ = timed(lambda: correct_still(img, t, velocity=(600.0, 200.0)), repeat)
    print("\ncorrecting a 1080p RGB uint8 frame (linear)")
    print(f"  one cv2.remap:         {t_remap * 1e3:8.3f} ms")
    print(f"  rsfix correct_still:   {t_corr * 1e3:8.3f} ms   ratio {t_corr / t_remap:.2f} (target <= 1.5)")
    return t_corr / t_remap


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    print(f"OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads")
    small = bench_motion(320, 240, a.pairs, a.repeat, direct=True)
    big = bench_motion(1920, 1080, a.pairs, a.repeat, direct=False)
    ratio = bench_correct(a.repeat)
    lk_s, lk_b = small["rsfix lk"], big["rsfix lk"]
    ph = big["phaseCorrelate full frame"]
    print("\ntargets")
    print(f"  1080p: phaseCorrelate / rsfix = {ph[0] / lk_b[0]:.1f}x (target >= 10x); "
          f"median error {lk_b[1]:.3f} px vs {ph[1]:.3f} px (target: no worse)")
    for name in ("exhaustive (direct, paper)", "exhaustive (matchTemplate)"):
        print(f"  320x240: {name} / rsfix = {small[name][0] / lk_s[0]:.0f}x (target >= 1000x; paper 478x)")
    print(f"  1080p correction / one remap = {ratio:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
