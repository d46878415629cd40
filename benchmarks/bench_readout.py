"""Readout measurement benchmark (issue #11): the readout fraction measured from simulated footage.

Run:  python benchmarks/bench_readout.py [--frames 30] [--h264]

Clips of the shipped photo (320x240 at 30 fps) under hand-held shake (several tones, 2-6 Hz) and
vibration (one tone, 5, 8 and 10 Hz) with a slow pan, for readout fractions 0.25-1.0, rendered with
an exact rolling shutter (optionally through H.264, crf 18), and steady pans.  Prints each clip's
measured fraction and the share within 0.03 of the truth (target: 90 %), that steady clips say
"not observable", and the time against correcting the same frames with the global model.  Then turning
cameras (issue #20; a 70-degree pinhole, 30 frames): shake in pan and tilt, in roll too, and a steady roll
with shake, at fractions 0.4 and 0.8, and steady rotations (which must say "not observable").
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from rsfix import CorrectionSettings, MotionPath, SensorTiming, TimingSpec
from rsfix.readout.estimate import estimate_readout
from rsfix.sim.demo import sample_image
from rsfix.sim.simulate import render_clip

F = 30.0


def shake(freqs, amps, n, seed, pan=(120.0, 40.0)) -> MotionPath:
    return MotionPath.shake(freqs, amps, n, F, pan_px_s=pan, seed=seed)


def h264(frames):
    """Frames through H.264 (crf 18) and back, as RGB."""
    import av
    import io

    buf = io.BytesIO()
    with av.open(buf, "w", format="mp4") as c:
        s = c.add_stream("libx264", rate=int(F))
        s.width, s.height, s.pix_fmt, s.options = frames[0].shape[1], frames[0].shape[0], "yuv420p", {"crf": "18"}
        for f in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(f, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    buf.seek(0)
    with av.open(buf) as c:
        return [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--h264", action="store_true", help="encode and decode each clip (crf 18)")
    a = ap.parse_args()
    photo = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    motions = {"hand 2-6 Hz": ((2.0, 3.5, 6.0), (4.0, 3.0, 2.0)), "hand strong": ((1.5, 3.0, 5.0), (8.0, 5.0, 3.0)),
               "vib 5 Hz": ((5.0,), (3.0,)), "vib 8 Hz": ((8.0,), (2.0,)), "vib 10 Hz": ((10.0,), (1.5,))}
    errors, t_measure, t_correct = [], 0.0, 0.0
    print(f"{'motion':12s} {'truth':>5s} {'measured':>8s} {'+-':>5s}")
    for seed, (name, (freqs, amps)) in enumerate(motions.items()):
        for r in (0.25, 0.4, 0.6, 0.8, 1.0):
            t = SensorTiming.from_readout_fraction(240, 320, r, F)
            frames = [rs for rs, _ in render_clip(photo, shake(freqs, amps, a.frames, seed), t, a.frames)]
            frames = h264(frames) if a.h264 else frames
            t0 = time.perf_counter()
            e = estimate_readout(frames, F)
            t_measure += time.perf_counter() - t0
            err = abs(e.readout_fraction - r) if e.observable else np.inf
            errors.append(err)
            print(f"{name:12s} {r:5.2f} {e.readout_fraction if e.observable else '-':>8} "
                  f"{f'{e.uncertainty_fraction:.2f}' if e.observable else '':>5}")
    steady = []
    for r in (0.4, 1.0):
        t = SensorTiming.from_readout_fraction(240, 320, r, F)
        frames = [rs for rs, _ in render_clip(photo, MotionPath.constant((200.0, 50.0)), t, a.frames)]
        steady.append(estimate_readout(h264(frames) if a.h264 else frames, F).observable)
        # the global model's correction of the same frames, for the time comparison
        from rsfix.still import Preview, correct_still

        t0 = time.perf_counter()
        for k in range(1, len(frames)):
            correct_still(frames[k], TimingSpec(readout_fraction=r, fps=F), CorrectionSettings(),
                          preview=Preview(frames[k - 1], frames[k], is_input=True))
        t_correct += (time.perf_counter() - t0) * len(errors) / 2
    errors = np.array(errors)
    print(f"\nwithin 0.03 of the truth: {np.mean(errors <= 0.03) * 100:.0f} % of {len(errors)} clips (target 90 %); "
          f"within 0.05: {np.mean(errors <= 0.05) * 100:.0f} %; not observable: {np.sum(~np.isfinite(errors))}")
    print(f"steady clips observable: {steady} (target: all False)")
    print(f"time in memory: measuring {t_measure:.1f} s, correcting the same frames (global model, stills path, "
          f"estimated) {t_correct:.1f} s")
    turning(photo, a.frames, a.h264)
    file_timing(photo)


def turning(photo, frames: int, encode: bool) -> None:
    """Turning cameras (module docstring): the measured fraction and the bands' model."""
    from rsfix.lens import focal_from_fov
    from rsfix.sim.rotating import RotatingCamera

    f = focal_from_fov(320, 70.0)
    yaw_pitch = ((3.0, (0.6, 0.8, 0.0), 0.3), (6.0, (0.3, 0.3, 0.0), 1.0))
    cams = {"pan/tilt shake": RotatingCamera((0, 5, 0), f, shake=yaw_pitch),
            "roll shake too": RotatingCamera((0, 5, 0), f, shake=((3.0, (0.6, 0.8, 1.5), 0.3),
                                                                  (6.0, (0.3, 0.3, 0.8), 1.0))),
            "steady roll + shake": RotatingCamera((0, 5, 20), f, shake=yaw_pitch)}
    print(f"\nturning cameras, 70-degree pinhole: {'truth':>5s} {'measured':>8s} {'+-':>5s}  model")
    for name, cam in cams.items():
        for r in (0.4, 0.8):
            t = SensorTiming.from_readout_fraction(240, 320, r, F)
            got = [rs for rs, _ in render_clip(photo, cam, t, frames)]
            e = estimate_readout(h264(got) if encode else got, F)
            print(f"{name:35s} {r:5.2f} {e.readout_fraction if e.observable else '-':>8} "
                  f"{f'{e.uncertainty_fraction:.2f}' if e.observable else '':>5}  {e.model}")
    t = SensorTiming.from_readout_fraction(240, 320, 0.6, F)
    for rate, fov in (((0, 8, 20), 70.0), ((8, 20, 0), 90.0), ((10, 15, 25), 60.0)):
        got = [rs for rs, _ in render_clip(photo, RotatingCamera(rate, focal_from_fov(320, fov)), t, frames)]
        e = estimate_readout(h264(got) if encode else got, F)
        print(f"steady {rate} deg/s, {fov:g} degrees: observable {e.observable} (target: False)")


def file_timing(photo, n: int = 300) -> None:
    """``rsfix readout`` against ``rsfix correct`` (global model) on one 640x360 H.264 clip of ``n`` frames."""
    import sys
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    from helpers import make_clip
    from rsfix import EncodeOptions, correct_video
    from rsfix.readout.measure import measure_readout

    big = cv2.resize(photo, (1600, 1600), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(360, 640, 0.6, F)
    frames = [rs for rs, _ in render_clip(big, shake((2.0, 3.5, 6.0), (8.0, 6.0, 4.0), n, 7, pan=(240, 80)), t, n)]
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "clip.mp4"
        make_clip(src, frames, fps=int(F), crf=18)
        t0 = time.perf_counter()
        est, _ = measure_readout(src)
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        correct_video(src, Path(d) / "out.mp4", TimingSpec(readout_fraction=0.6), encode=EncodeOptions())
        t_corr = time.perf_counter() - t0
    print(f"{n} frames of 640x360 H.264: rsfix readout {t_read:.1f} s (measured {est.readout_fraction}, truth 0.6), "
          f"rsfix correct (global) {t_corr:.1f} s: ratio {t_read / t_corr:.2f} (target <= 1)")


if __name__ == "__main__":
    main()
