"""The gyro synchronised through a simulated camera's recorded stabilisation (issue #34; rsfix.sim.stabilised).

``python benchmarks/stabilised_sync.py --seeds 1-4``: per seed, a camera turning slowly, swaying at 0.5-1 Hz and
shaking with three tones of 2-9 Hz (a 70-degree pinhole, 40 frames of 320x240 at 30 fps); its raw gyro at 400 Hz
(noise 0.01 rad/s, bias, jitter 0.1 ms, offset up to +-0.15 s); the frames rendered along the sway alone (the virtual
camera) as HyperSmooth makes them (``global``: each frame the virtual view at its start, no rolling shutter) and as a
per-frame warp of the sensor's rows (``per-frame``: readout 0.6 kept).  For each: the sync through the recorded
orientations (offset error, match, focal error, the readout found, ``rolling_shutter_removed``) and the raw gyro's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from rsfix.gyro.sync import synchronise  # noqa: E402
from rsfix.image.luma import luma_u8  # noqa: E402
from rsfix.lens import focal_from_fov  # noqa: E402
from rsfix.sim.demo import sample_image  # noqa: E402
from rsfix.sim.gyro import ImuSetup, simulated_log  # noqa: E402
from rsfix.sim.rotating import RotatingCamera  # noqa: E402
from rsfix.sim.simulate import render_clip  # noqa: E402
from rsfix.sim.stabilised import StabilisedCamera, Stabiliser  # noqa: E402
from rsfix.timing import SensorTiming  # noqa: E402

W, H, F, N = 320, 240, 30.0, 40
MODES = ((Stabiliser.GLOBAL, 0.7), (Stabiliser.PER_FRAME, 0.6))


def one(seed: int, scene) -> list[str]:
    rng = np.random.default_rng(seed)
    f = focal_from_fov(W, 70.0)
    rate = tuple(rng.uniform(-6, 6, 3))
    fast = tuple((rng.uniform(2, 9), tuple(rng.uniform(-0.8, 0.8, 3)), rng.uniform(0, 6)) for _ in range(3))
    slow = ((rng.uniform(0.5, 1.0), tuple(rng.uniform(-3, 3, 3)), rng.uniform(0, 6)),)
    cam, virtual = RotatingCamera(rate, f, shake=slow + fast), RotatingCamera(rate, f, shake=slow)
    offset = rng.uniform(-0.15, 0.15)
    imu = ImuSetup(offset_s=offset, rate_hz=400.0, noise_rad_s=0.01, bias_rad_s=(0.01, -0.005, 0.004), jitter_s=1e-4)
    times = np.arange(N) / F
    log = simulated_log(cam, -0.5, N / F + 0.5, imu, seed=seed)
    out = []
    for mode, frac in MODES:
        st = StabilisedCamera(cam, virtual, mode)
        clip = [luma_u8(rs) for rs, _ in render_clip(scene, st, SensorTiming.from_readout_fraction(H, W, frac, F), N)]
        t0 = time.process_time()
        s = synchronise(clip, times, log, in_camera=st.recorded(times))
        cpu = time.process_time() - t0
        raw = synchronise(clip, times, log)
        said = (f"offset {(s.offset_s - offset) * 1e3:+.3f} ms (+- {s.offset_sigma_s * 1e3:.3f}), match {s.match:.4f}, "
                f"axes right {bool(np.array_equal(s.axes, np.eye(3)))}, focal {100 * (s.focal_px / f - 1):+.2f} %, readout {s.readout_fraction:.4f} (+- {s.readout_sigma:.4f}),"
                f" removed {s.rolling_shutter_removed}" if s.synced else f"not synced: {s.reason}")
        out.append(f"  seed {seed} {mode.value}: {said}; {cpu:.1f} s CPU | raw gyro: "
                   + (f"synced (match {raw.match:.3f})" if raw.synced else f"not synced: {raw.reason}"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1-4", help="FIRST-LAST")
    a = ap.parse_args(argv)
    lo, hi = (int(v) for v in a.seeds.split("-"))
    scene = cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC)
    for seed in range(lo, hi + 1):
        print("\n".join(one(seed, scene)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
