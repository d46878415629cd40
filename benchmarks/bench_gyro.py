"""The correction along the gyro at 1080p (issue #35): its cost against the global model and a plain transcode.

Run:  python benchmarks/bench_gyro.py [--frames 90] [--keep DIR]

A 1080p clip of the shipped photo seen by a camera that turns (8-15 deg/s) and shakes (three tones of 2-9 Hz) through
a 70-degree pinhole, readout 0.9, exact rolling shutter, H.264; the gyro log its IMU would write (400 Hz, axes
turned, 37 ms offset, bias and noise).  The gyro is synchronised with the clip (timed apart), then the clip is
corrected (a) along the gyro, (b) by the global model from its frames (defaults, the readout given), (c) along the
gyro with ``stabilize`` 0.5 s and zoom auto; each against (d) a plain PyAV transcode with the same encoder
settings (libx264, crf 18, preset medium), measured in the same run.  Best of 2 runs each; the ratios are what to
compare (the machine is noisy).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2

from bench_dense import encode_rgb
from bench_video import CRF, PRESET, transcode
from rsfix import CorrectionSettings, EncodeOptions, TimingSpec
from rsfix.lens import focal_from_fov, fov_from_focal
from rsfix.path.orientation import CameraOrientation
from rsfix.readout.measure import synchronise_gyro
from rsfix.sim.demo import sample_image
from rsfix.sim.gyro import ImuSetup, simulated_log
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip
from rsfix.timing import SensorTiming
from rsfix.video.pipeline import correct_video

W, H, F = 1920, 1080, 30


def make_clip(path: Path, n: int):
    """The clip and its camera (module docstring)."""
    cam = RotatingCamera((8.0, -15.0, 9.0), focal_from_fov(W, 70.0),
                         shake=((2.3, (0.5, -0.4, 0.3), 0.2), (5.1, (0.3, 0.3, -0.2), 1.0), (8.7, (-0.2, 0.2, 0.2), 2.1)))
    scene = cv2.resize(sample_image(), (3600, 3600), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    encode_rgb(path, (rs for rs, _ in render_clip(scene, cam, t, n, interp="linear")), F, (W, H))
    return cam


def best_of(runs: int, fn) -> float:
    return min(fn() for _ in range(runs))


def timed(src: Path, dst: Path, settings: CorrectionSettings, velocity=None) -> float:
    t0 = time.perf_counter()
    correct_video(src, dst, TimingSpec(readout_fraction=0.9), settings, encode=EncodeOptions(crf=CRF, preset=PRESET),
                  velocity=velocity, force=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--keep", type=Path, default=None, help="keep the clips in this folder")
    a = ap.parse_args()
    d = a.keep or Path(tempfile.mkdtemp(prefix="rsfix-bench-gyro-"))
    d.mkdir(parents=True, exist_ok=True)
    clip = d / "turning_1080p.mp4"
    t0 = time.perf_counter()
    cam = make_clip(clip, a.frames)
    print(f"{a.frames} frames of 1080p rendered in {time.perf_counter() - t0:.0f} s: {clip}")
    imu = ImuSetup(axes=((0, -1, 0), (1, 0, 0), (0, 0, 1)), offset_s=0.037, rate_hz=400.0, noise_rad_s=0.005,
                   bias_rad_s=(0.01, -0.01, 0.004), jitter_s=1e-4)
    log = simulated_log(cam, -0.5, a.frames / F + 0.5, imu, seed=1)
    t0 = time.perf_counter()
    sync = synchronise_gyro(clip, log)
    print(f"sync {time.perf_counter() - t0:.1f} s: synced {sync.synced} {sync.reason} offset "
          f"{None if sync.offset_s is None else round((sync.offset_s - imu.offset_s) * 1e3, 2)} ms off, focal "
          f"{None if sync.focal_px is None else round(100 * (sync.focal_px / cam.focal_px - 1), 1)} % off")
    if not sync.synced:
        raise SystemExit("the gyro did not synchronise: nothing to time")
    orientation = CameraOrientation.from_gyro(log, sync)
    fov = fov_from_focal(W, sync.focal_px)
    base = best_of(2, lambda: transcode(clip, d / "plain.mp4"))
    rows = {"gyro": best_of(2, lambda: timed(clip, d / "gyro.mp4", CorrectionSettings(hfov_deg=fov), orientation)),
            "global (vision)": best_of(2, lambda: timed(clip, d / "global.mp4", CorrectionSettings())),
            "gyro, stabilised": best_of(2, lambda: timed(clip, d / "stab.mp4", CorrectionSettings(
                hfov_deg=fov, stabilize=0.5, zoom="auto"), orientation))}
    print(f"plain transcode: {base:.1f} s ({a.frames / base:.1f} fps)")
    for name, s in rows.items():
        print(f"{name:18s} {s:6.1f} s  {a.frames / s:5.1f} fps  ratio {s / base:.2f}x")


if __name__ == "__main__":
    main()
