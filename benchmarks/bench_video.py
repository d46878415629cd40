"""Video benchmark (issue #4): correction cost against a plain transcode, real-time 640x480, memory.

Run:  python benchmarks/bench_video.py [--frames 150] [--keep DIR]

1. A 1080p H.264 clip (simulated rolling shutter of the shipped photo, moving
   along a changing path) is corrected with the global model, and the same
   clip is decoded and re-encoded by plain PyAV with the same encoder settings
   (libx264, crf 18, preset medium): wall-time ratio (target <= 1.25).
2. A 640x480 clip corrected end to end: frames per second (target >= 30).
3. Peak memory (max RSS of a fresh process) correcting 1080p clips of two
   lengths (target < 1 GB, not growing with length).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

from rsfix import MotionPath, SensorTiming
from rsfix.sim.demo import sample_image
from rsfix.sim.simulate import render_frame

CRF, PRESET = 18, "medium"


def make_clip(path: Path, w: int, h: int, n: int, fps: int = 30) -> None:
    src = cv2.resize(sample_image(), (int(w * 1.4), int(w * 1.4)), interpolation=cv2.INTER_CUBIC)
    k = np.arange(n + 1)
    v = np.stack([w * (0.4 + 0.3 * np.sin(k / 20)), h * 0.2 * np.cos(k / 15)], axis=1)
    # bounce back and forth so the content stays in view
    v *= np.where((k // 60) % 2 == 0, 1.0, -1.0)[:, None]
    path_ = MotionPath.per_frame(v, fps)
    t = SensorTiming.from_readout_fraction(h, w, 0.9, fps)
    out = av.open(str(path), "w")
    s = out.add_stream("libx264", rate=fps)
    s.width, s.height, s.pix_fmt = w, h, "yuv420p"
    s.options = {"crf": "16", "preset": "veryfast"}
    for i in range(n):
        img = render_frame(src, path_, frame_time_s=i / fps, row_time_s=t.row_time_s, size=(w, h), interp="linear")
        f = av.VideoFrame.from_ndarray(img, format="rgb24")
        f.pts = i
        f.time_base = Fraction(1, fps)
        for p in s.encode(f):
            out.mux(p)
    for p in s.encode():
        out.mux(p)
    out.close()


def transcode(src: Path, dst: Path) -> float:
    """Plain PyAV decode + encode with the same settings (the baseline)."""
    t0 = time.perf_counter()
    inp = av.open(str(src))
    vin = inp.streams.video[0]
    vin.thread_type = "AUTO"
    out = av.open(str(dst), "w")
    s = out.add_stream("libx264", rate=vin.average_rate)
    s.width, s.height, s.pix_fmt = vin.width, vin.height, "yuv420p"
    s.codec_context.time_base = vin.time_base
    s.options = {"crf": str(CRF), "preset": PRESET}
    for f in inp.decode(vin):
        f.pict_type = av.video.frame.PictureType.NONE
        for p in s.encode(f):
            out.mux(p)
    for p in s.encode():
        out.mux(p)
    out.close()
    inp.close()
    return time.perf_counter() - t0


def rsfix_correct(src: Path, dst: Path, trajectory: str = "auto", stabilize: float | None = None) -> float:
    from rsfix import CorrectionSettings, EncodeOptions, TimingSpec
    from rsfix.video.pipeline import correct_video

    t0 = time.perf_counter()
    settings = CorrectionSettings(trajectory=trajectory, stabilize=stabilize, zoom="auto" if stabilize else 1.0)
    correct_video(src, dst, TimingSpec(readout_fraction=0.9), settings,
                  encode=EncodeOptions(crf=CRF, preset=PRESET), force=True)
    return time.perf_counter() - t0


def peak_rss_mb(src: Path, dst: Path) -> float:
    code = ("import resource, sys; from pathlib import Path; sys.path.insert(0, %r); import bench_video as b; "
            "b.rsfix_correct(Path(%r), Path(%r)); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)" % (str(Path(__file__).parent),
                                                                                 str(src), str(dst)))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--keep", metavar="DIR", help="keep the clips in DIR (reused on the next run)")
    a = ap.parse_args()
    d = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="rsfix-bench-"))
    d.mkdir(parents=True, exist_ok=True)
    clips = {"1080p": (d / f"clip1080_{a.frames}.mp4", 1920, 1080, a.frames),
             "1080p_2x": (d / f"clip1080_{2 * a.frames}.mp4", 1920, 1080, 2 * a.frames),
             "480p": (d / "clip480_300.mp4", 640, 480, 300)}
    for name, (p, w, h, n) in clips.items():
        if not p.exists():
            print(f"making {name} clip ({n} frames)...", flush=True)
            make_clip(p, w, h, n)
    res = {}
    p1080 = clips["1080p"][0]
    t_base = min(transcode(p1080, d / "base.mp4") for _ in range(2))
    t_rs = min(rsfix_correct(p1080, d / "fixed.mp4") for _ in range(2))
    t_const = min(rsfix_correct(p1080, d / "fixed_c.mp4", "constant") for _ in range(2))
    t_stab = min(rsfix_correct(p1080, d / "fixed_s.mp4", stabilize=0.5) for _ in range(2))
    res["1080p_transcode_s"], res["1080p_rsfix_s"], res["1080p_constant_s"] = t_base, t_rs, t_const
    res["1080p_stabilize_s"] = t_stab
    n = clips["1080p"][3]
    print(f"\n1080p H.264, {n} frames, libx264 crf {CRF} preset {PRESET} (best of 2 runs each)")
    print(f"  plain PyAV decode + encode:          {t_base:7.2f} s  ({n / t_base:5.1f} fps)")
    print(f"  rsfix correct (default, auto):       {t_rs:7.2f} s  ({n / t_rs:5.1f} fps)")
    print(f"  rsfix --trajectory constant:         {t_const:7.2f} s  ({n / t_const:5.1f} fps)")
    print(f"  ratio default / transcode:           {t_rs / t_base:7.3f}   (target <= 1.25)")
    print(f"  rsfix --stabilize (zoom auto):       {t_stab:7.2f} s  ({n / t_stab:5.1f} fps)")
    print(f"  ratio default / constant:            {t_rs / t_const:7.3f}   (jello target <= 1.5)")
    print(f"  ratio --stabilize / default:         {t_stab / t_rs:7.3f}   (stabilisation target <= 1.2)")
    p480 = clips["480p"][0]
    t480 = min(rsfix_correct(p480, d / "fixed480.mp4") for _ in range(2))
    print(f"\n640x480, 300 frames, end to end: {300 / t480:.1f} fps (target >= 30)")
    m1 = peak_rss_mb(p1080, d / "m1.mp4")
    m2 = peak_rss_mb(clips["1080p_2x"][0], d / "m2.mp4")
    print(f"\npeak memory correcting 1080p: {m1:.0f} MB for {n} frames, {m2:.0f} MB for {2 * n} frames "
          "(target < 1024 MB, not growing with length)")
    res.update({"480p_fps": 300 / t480, "rss_mb": [m1, m2]})
    print(json.dumps(res))


if __name__ == "__main__":
    main()
