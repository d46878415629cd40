"""Dense model benchmark (issue #5): speed of each quality setting at 640x480, and its PSNR.

Run:  python benchmarks/bench_dense.py [--data ../shared/data/rs-pairs] [--repeat 5]

Times one dense correction of a 640x480 pair (flow, velocity field, source
map, remap) per setting (and two with ``--trajectory rigid``); with --data, also the mean PSNR / SSIM of each
setting (and of the global model and the uncorrected frame) on every dataset
folder inside (readout fraction 1.0, middle-scanline truth).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from rsfix import CorrectionSettings, SensorTiming, simulate_rolling_shutter
from rsfix.sim.demo import sample_image
from rsfix.dense import QUALITY, correct_dense
from rsfix.sim.evaluate import evaluate_sequence, find_sequences, summarise
from rsfix.image.luma import luma_u8


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", metavar="DIR", help="folder of datasets (e.g. ../shared/data/rs-pairs)")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    src = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(480, 640, 1.0, 30.0)
    rs0, rs1 = simulate_rolling_shutter(src, (450.0, 120.0), t, frames=2)
    def timed(fn) -> float:
        ts = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts))

    # baseline measured in the same run: one bare DIS flow (fast preset) on the pair's luma, since this
    # machine's speed drifts by up to 1.5x between runs
    l0, l1 = luma_u8(rs0), luma_u8(rs1)
    base = timed(lambda: cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST).calc(l1, l0, None))
    print("dense correction of one 640x480 pair (median of %d runs)" % a.repeat)
    print(f"  {'baseline':11s} {base * 1e3:7.1f} ms  one DIS fast flow alone")
    times = {}
    # each quality setting with the constant trajectory, and two with the rigid one (--trajectory rigid)
    variants = [(q, "constant") for q in QUALITY] + [("fast", "rigid"), ("best", "rigid")]
    for q, tr in variants:
        name = q if tr == "constant" else f"{q} rigid"
        times[q, tr] = timed(lambda: correct_dense(rs1, [(rs0, -1 / 30.0)], t.row_time_s, 239.5,
                                                   CorrectionSettings("dense", quality=q, trajectory=tr)))
        dt = times[q, tr]
        print(f"  {name:11s} {dt * 1e3:7.1f} ms  {1 / dt:6.1f} fps  {dt / base:5.1f}x baseline"
              + ("   (target >= 10 fps)" if name == "fast" else ""))
    if a.data:
        for ds in sorted(p for p in Path(a.data).iterdir() if p.is_dir()):
            print(f"\n{ds.name}: mean over {len(find_sequences(ds))} pairs, readout fraction 1.0")
            print(f"  {'setting':20s} {'PSNR':>7s} {'SSIM':>7s} {'worst pair gain':>16s} {'time':>9s}")
            base = None
            for q, tr in variants:
                settings = CorrectionSettings("dense", quality=q, trajectory=tr)
                res = [r for s in find_sequences(ds) for r in evaluate_sequence(s, 1.0, settings)]
                m = summarise(res)
                if base is None:
                    base = m
                    print(f"  {'uncorrected':20s} {m['psnr_raw']:7.2f} {m['ssim_raw']:7.3f}")
                    worst = min(r.psnr_corrected - r.psnr_raw for r in res)
                    print(f"  {'global':20s} {m['psnr_corrected']:7.2f} {m['ssim_corrected']:7.3f} {worst:+14.2f}dB")
                worst = min(r.psnr_dense - r.psnr_raw for r in res)
                name = "dense " + q + ("" if tr == "constant" else " rigid")
                print(f"  {name:20s} {m['psnr_dense']:7.2f} {m['ssim_dense']:7.3f} {worst:+14.2f}dB "
                      f"{times[q, tr] * 1e3:7.1f}ms")


if __name__ == "__main__":
    main()
