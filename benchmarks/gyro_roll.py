"""The roll rate measured from footage (the global model's rotation field) against the phone clip's gyroscope.

Run:  python benchmarks/gyro_roll.py ../shared/data/real-clips/phone_gyro [--offset-ms -35]

Each pair of frames whose agreeing windows show a roll (:func:`rsfix.rs.rotation.window_rotation`, as
``rsfix correct`` measures it) is compared with the gyroscope's rate about the camera's optical axis
averaged over the pair's interval.  The axis mapping (camera z = -gyro z) and the clock offset (about
-35 ms) are the ones ``benchmarks/gyro_readout.py`` finds from the bands; the roll ``r_r`` is the
camera's ``w_z`` (``docs/conventions.md``).  Prints how many pairs gave a roll, the correlation, the
RMS of both and of their difference.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rsfix import SensorTiming
from rsfix.image.io import read_image
from rsfix.image.luma import luma_u8
from rsfix.video.temporal import MotionTracker


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path)
    ap.add_argument("--offset-ms", type=float, default=-35.0, help="gyro clock minus frame clock")
    a = ap.parse_args()
    files = sorted((a.folder / "frames").glob("frame_*.jpg"))
    stamps = np.loadtxt(a.folder / "framestamp.txt")
    first = int(files[0].stem.split("_")[1])
    times = stamps[first:first + len(files)]
    gyro = np.loadtxt(a.folder / "gyro.txt", delimiter=",")
    h, w = read_image(files[0]).shape[:2]
    t = SensorTiming.from_readout_ms(h, w, 33.3, fps=1.0 / float(np.median(np.diff(times))))
    tracker = MotionTracker(t.row_time_s)
    for f, ts in zip(files, times):
        tracker.push(float(ts), luma_u8(read_image(f)))
    tracker.finish()
    est = np.array(tracker.pair_roll)
    ok = np.isfinite(est)
    # the gyro's mean rate about the camera's z axis over each pair's interval (camera z = -gyro z)
    tg = gyro[:, 3] - a.offset_ms / 1e3
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (gyro[1:, 2] + gyro[:-1, 2]) * np.diff(tg))])
    angle = -np.interp(times, tg, cum)
    truth = np.diff(angle) / np.diff(times)
    e, g = est[ok], truth[ok]
    print(f"{len(files)} frames, {ok.sum()} of {len(est)} pairs gave a roll")
    deg, rms = np.degrees, (lambda x: float(np.sqrt(np.mean(x ** 2))))
    print(f"correlation with the gyro: {np.corrcoef(e, g)[0, 1]:.2f}; RMS roll: footage {deg(rms(e)):.2f} deg/s, "
          f"gyro {deg(rms(g)):.2f} deg/s (all pairs: {deg(rms(truth)):.2f}); "
          f"RMS difference {deg(rms(e - g)):.2f} deg/s")


if __name__ == "__main__":
    main()
