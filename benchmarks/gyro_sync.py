"""Gyro synchronisation on fresh simulated clips (issue #34): offset, axes, readout and focal length against the
exact truth.

Run:  python benchmarks/gyro_sync.py [--clips 6] [--seed N] [--fov 50,90]
                                     [--phone ../shared/data/real-clips/phone_gyro]

Each clip is drawn at random (the seed is printed): a camera turning slowly with three shake tones of 2-11 Hz
(0.2-1 degree each), a pinhole of 50-90 degrees (``--fov LO,HI``: 90,110 for wide lenses), readout 0.5-1.0,
45 frames of 320x240 at 30 fps of the shipped photo, rendered with an exact rolling shutter; its IMU
(rsfix.sim.gyro) at 200-1000 Hz with its axes turned at random, an offset of up to +-0.2 s, a bias of up to
0.02 rad/s, noise 0.01 rad/s and 0.1 ms jitter.  Times are wall and CPU seconds of the synchronisation alone.

``--phone DIR`` also synchronises the shared phone clip (``frames/``, ``framestamp.txt``, ``gyro.txt`` as
``wx,wy,wz,t`` without a header) on its first 90 frames, as ``rsfix correct --frame-times`` does, with the readout
free and given (0.86), and prints what it finds (no truth: its match and uncertainty are the claim).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from rsfix.gyro.read import GyroAxes, GyroLog
from rsfix.gyro.sync import AXIS_MAPPINGS, synchronise
from rsfix.image.io import read_image
from rsfix.image.luma import luma_u8
from rsfix.lens import focal_from_fov
from rsfix.sim.demo import sample_image
from rsfix.sim.gyro import ImuSetup, simulated_log
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip
from rsfix.timing import SensorTiming

W, H, F, N = 320, 240, 30.0, 45


def one(seed: int, scene, fov_range: tuple[float, float] = (50.0, 90.0)) -> dict:
    rng = np.random.default_rng(seed)
    fov = float(rng.uniform(*fov_range))
    f = focal_from_fov(W, fov)
    frac = float(rng.uniform(0.5, 1.0))
    tones = tuple((float(rng.uniform(2, 11)), tuple(float(a) for a in rng.uniform(0.2, 1.0, 3) * rng.choice([-1, 1], 3)),
                   float(rng.uniform(0, 6))) for _ in range(3))
    cam = RotatingCamera(tuple(rng.uniform(-15, 15, 3)), f, shake=tones)
    t = SensorTiming.from_readout_fraction(H, W, frac, F)
    clip = [luma_u8(rs) for rs, _ in render_clip(scene, cam, t, N)]
    axes = AXIS_MAPPINGS[rng.integers(24)]
    imu = ImuSetup(axes=tuple(map(tuple, axes)), offset_s=float(rng.uniform(-0.2, 0.2)),
                   rate_hz=float(rng.uniform(200, 1000)), noise_rad_s=0.01, bias_rad_s=tuple(rng.uniform(-0.02, 0.02, 3)),
                   jitter_s=1e-4)
    log = simulated_log(cam, -0.5, N / F + 0.5, imu, seed=seed)
    t0, c0 = time.perf_counter(), time.process_time()
    s = synchronise(clip, np.arange(N) / F, log)
    return {"seed": seed, "fov": fov, "synced": s.synced, "reason": s.reason, "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - c0,
            "offset_err_ms": None if s.offset_s is None else (s.offset_s - imu.offset_s) * 1e3,
            "axes_right": s.axes is not None and bool(np.array_equal(s.axes, axes)),
            "readout_err": None if s.readout_fraction is None else s.readout_fraction - frac,
            "focal_err": None if s.focal_px is None else s.focal_px / f - 1, "match": s.match}


def phone(folder: Path) -> None:
    """The shared phone clip's sync (module docstring)."""
    stamps = np.loadtxt(folder / "framestamp.txt")
    files = sorted((folder / "frames").glob("frame_*.jpg"))[:90]
    times = stamps[[int(f.stem.split("_")[1]) for f in files]]  # file frame_0099 is framestamp's line 100
    g = np.loadtxt(folder / "gyro.txt", delimiter=",")
    log = GyroLog(g[:, 3], g[:, :3], None, GyroAxes.IMU, "gyro.txt")
    frames = [luma_u8(read_image(f)) for f in files]
    for given in (None, 0.86):
        t0 = time.perf_counter()
        s = synchronise(frames, times, log, readout_fraction=given).to_json()
        print(f"phone clip, readout {'free' if given is None else f'given {given}'}: synced {s['synced']} "
              f"{s['reason']}; offset {s['offset_ms']} ms (+- {s['offset_uncertainty_ms']}), axes {s['axes']}, focal "
              f"{s['focal_px'] and round(s['focal_px'])} px, match {s['match'] and round(s['match'], 3)}, residual "
              f"{s['residual_px'] and round(s['residual_px'], 2)} px, {s['pairs']} pairs; {s['readout_note']} "
              f"({time.perf_counter() - t0:.1f} s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", type=int, default=6)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--fov", default="50,90", metavar="LO,HI", help="the pinholes' fields of view drawn (degrees)")
    ap.add_argument("--phone", type=Path, metavar="DIR", help="also the shared phone clip's folder")
    a = ap.parse_args()
    fov_range = tuple(float(v) for v in a.fov.split(","))
    if a.phone is not None:
        phone(a.phone)
    seed = a.seed if a.seed is not None else int(time.time()) % 100000
    print(f"seed {seed}, {a.clips} clips, fields of view {fov_range[0]:g}-{fov_range[1]:g} degrees")
    scene = cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC)
    rows = [one(seed + k, scene, fov_range) for k in range(a.clips)]
    for r in rows:
        print(f"  seed {r['seed']}: fov {r['fov']:.0f}, synced {r['synced']} {r['reason']}; offset "
              f"{r['offset_err_ms'] if r['offset_err_ms'] is None else round(r['offset_err_ms'], 3)} ms, axes "
              f"{r['axes_right']}, readout {r['readout_err'] if r['readout_err'] is None else round(r['readout_err'], 4)}, "
              f"focal {r['focal_err'] if r['focal_err'] is None else round(100 * r['focal_err'], 1)} %, "
              f"match {r['match'] if r['match'] is None else round(r['match'], 4)}, {r['seconds']:.1f} s "
              f"({r['cpu_seconds']:.1f} s CPU)")
    ok = [r for r in rows if r["synced"]]
    print(f"synced {len(ok)} of {len(rows)}; offset within 1 ms: {sum(abs(r['offset_err_ms']) < 1 for r in ok)}; "
          f"axes right: {sum(r['axes_right'] for r in ok)}; readout within 0.02: "
          f"{sum(r['readout_err'] is not None and abs(r['readout_err']) < 0.02 for r in ok)}; focal within 3 %: "
          f"{sum(abs(r['focal_err']) < 0.03 for r in ok)}")
    if ok:
        worst = (lambda key, k=1.0: max(abs(r[key]) * k for r in ok if r[key] is not None))
        print(f"worst: offset {worst('offset_err_ms'):.3f} ms, readout {worst('readout_err'):.4f}, focal "
              f"{worst('focal_err', 100):.1f} %; median {np.median([r['seconds'] for r in rows]):.1f} s a clip "
              f"({np.median([r['cpu_seconds'] for r in rows]):.1f} s CPU)")


if __name__ == "__main__":
    main()
