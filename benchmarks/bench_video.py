"""Video benchmark (issues #4, #17, #19, #21): correction cost against a plain transcode, real time, memory.

Run:  python benchmarks/bench_video.py [--frames 150] [--keep DIR] [--quick]

Clips (simulated rolling shutter, readout 0.9, moving along a changing path), H.264:
  * 1080p of the shipped photo, and of the same photo made flat (cartoon-like: fast to encode,
    so any overhead shows), and 10-bit (High 10, yuv420p10le in and out);
  * 1080p of the photo swaying on sines of 60 and 18 px (0.35 and 0.6 Hz) and drifting at 120 px/s (issue
    #37's moving footage);
  * 4K (a third of the frames) of the photo and of the cartoon;
  * 640x480 for real time.
Each is corrected with the default (global model, trajectory auto), and the same clip is decoded
and re-encoded by plain PyAV with the same encoder settings (libx264, crf 18, preset medium; the
same pixel format): the wall-time ratio (#17 target <= 1.15; `--trajectory accelerating` <= 1.35), beside the
serial floor (decode, RGB, one warpAffine, encode: #37's) and `--interp linear`.
Also: `--trajectory constant` (#19: the default within 1.5x of it), `--stabilize` (#21: within
1.2x of the default), 640x480 frames per second (target >= 30), peak memory at 1080p for two
lengths and at 4K (targets < 1 GB at 1080p and < 1.5 GB at 4K, flat in the length).  Best of 2 runs
each; ratios are what to compare (the machine is noisy), and beside the wall times, the CPU seconds of the same
runs (every thread of the process: x264's, OpenCV's, the decoder's), steadier on a shared machine.  ``--quick``:
the 1080p photo and drift clips only.
"""

from __future__ import annotations

import argparse
import json
import resource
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


def cartoon(img: np.ndarray) -> np.ndarray:
    """Flat regions with sharp edges: the photo smoothed and posterised to 6 levels per channel."""
    flat = cv2.bilateralFilter(cv2.medianBlur(img, 7), 9, 60, 9)
    return (np.round(flat / 51.0) * 51).astype(np.uint8)


def make_clip(path: Path, w: int, h: int, n: int, fps: int = 30, *, content: str = "photo", bits: int = 8) -> None:
    src = cv2.resize(sample_image(), (int(w * 1.4), int(w * 1.4)), interpolation=cv2.INTER_CUBIC)
    if content == "cartoon":
        src = cartoon(src)
    k = np.arange(n + 1)
    if content == "drift":  # sways on sines of 60 and 18 px (0.35 and 0.6 Hz) and drifts at 120 px/s (issue #37)
        t = k / fps
        v = np.stack([60 * 2 * np.pi * 0.35 * np.cos(2 * np.pi * 0.35 * t) + 120.0,
                      18 * 2 * np.pi * 0.6 * np.cos(2 * np.pi * 0.6 * t)], axis=1) / fps
    else:
        v = np.stack([w * (0.4 + 0.3 * np.sin(k / 20)), h * 0.2 * np.cos(k / 15)], axis=1)
        # bounce back and forth so the content stays in view
        v *= np.where((k // 60) % 2 == 0, 1.0, -1.0)[:, None]
    path_ = MotionPath.per_frame(v, fps)
    t = SensorTiming.from_readout_fraction(h, w, 0.9, fps)
    out = av.open(str(path), "w")
    s = out.add_stream("libx264", rate=fps)
    s.width, s.height, s.pix_fmt = w, h, "yuv420p10le" if bits > 8 else "yuv420p"
    s.options = {"crf": "16", "preset": "veryfast"}
    for i in range(n):
        img = render_frame(src, path_, frame_time_s=i / fps, row_time_s=t.row_time_s, size=(w, h), interp="linear")
        f = av.VideoFrame.from_ndarray(img, format="rgb24")
        f.pts = i
        f.time_base = Fraction(1, fps)
        for p in s.encode(f.reformat(format=s.pix_fmt) if bits > 8 else f):
            out.mux(p)
    for p in s.encode():
        out.mux(p)
    out.close()


def _reencode(src: Path, dst: Path, frame=None) -> float:
    """Decode ``src`` and encode it to ``dst`` with the benchmark's settings, each frame through ``frame`` (a
    decoded PyAV frame -> the frame to encode; None: as it is); the seconds it took."""
    t0 = time.perf_counter()
    inp = av.open(str(src))
    vin = inp.streams.video[0]
    vin.thread_type = "AUTO"
    out = av.open(str(dst), "w")
    s = out.add_stream("libx264", rate=vin.average_rate)
    s.width, s.height = vin.width, vin.height
    s.pix_fmt = "yuv420p10le" if vin.codec_context.pix_fmt.endswith("10le") else "yuv420p"
    s.codec_context.time_base = vin.time_base
    s.options = {"crf": str(CRF), "preset": PRESET}
    for f in inp.decode(vin):
        f.pict_type = av.video.frame.PictureType.NONE
        for p in s.encode(f if frame is None else frame(f)):
            out.mux(p)
    for p in s.encode():
        out.mux(p)
    out.close()
    inp.close()
    return time.perf_counter() - t0


def transcode(src: Path, dst: Path) -> float:
    """Plain PyAV decode + encode with the same settings (the baseline)."""
    return _reencode(src, dst)


def serial_floor(src: Path, dst: Path, interp: int = cv2.INTER_LINEAR) -> float:
    """The naive serial loop (issue #37's floor): decode, to RGB, one ``cv2.warpAffine`` (a small shear), back,
    encode with the same settings."""
    m = np.float32([[1.0, 0.01, -2.0], [0.0, 1.0, 0.0]])

    def warped(f):
        img = f.to_ndarray(format="rgb24")
        g = av.VideoFrame.from_ndarray(cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), flags=interp,
                                                      borderMode=cv2.BORDER_REPLICATE), format="rgb24")
        g.pts, g.time_base = f.pts, f.time_base
        return g

    return _reencode(src, dst, warped)


def rsfix_correct(src: Path, dst: Path, trajectory: str = "auto", stabilize: float | None = None,
                  interp: str | None = None) -> float:
    from rsfix import CorrectionSettings, EncodeOptions, TimingSpec, WarpOptions
    from rsfix.video.pipeline import correct_video

    t0 = time.perf_counter()
    settings = CorrectionSettings(trajectory=trajectory, stabilize=stabilize, zoom="auto" if stabilize else 1.0,
                                  warp=WarpOptions() if interp is None else WarpOptions(interp))
    correct_video(src, dst, TimingSpec(readout_fraction=0.9), settings,
                  encode=EncodeOptions(crf=CRF, preset=PRESET), force=True)
    return time.perf_counter() - t0


def fresh_peak_mb(module: str, call: str) -> float:
    """Peak memory (MB) of a fresh process that imports ``module`` of this folder as ``b`` and runs ``call``:
    its VmHWM (ru_maxrss would carry the high-water mark of the benchmark process it was forked from across
    exec)."""
    code = (f"import re, sys; from pathlib import Path; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"import {module} as b; {call}; "
            "print(int(re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1)) / 1024)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def peak_rss_mb(src: Path, dst: Path) -> float:
    """Peak memory of a fresh process correcting ``src`` (:func:`fresh_peak_mb`)."""
    return fresh_peak_mb("bench_video", f"b.rsfix_correct(Path({str(src)!r}), Path({str(dst)!r}))")


def _clips(d: Path, n: int, quick: bool) -> dict:
    clips = {"1080p photo": (d / f"clip1080_{n}.mp4", 1920, 1080, n, "photo", 8),
             "1080p drift": (d / f"drift1080_{n}.mp4", 1920, 1080, n, "drift", 8),
             "1080p_2x": (d / f"clip1080_{2 * n}.mp4", 1920, 1080, 2 * n, "photo", 8),
             "480p": (d / "clip480_300.mp4", 640, 480, 300, "photo", 8)}
    if not quick:
        clips.update({"1080p cartoon": (d / f"cartoon1080_{n}.mp4", 1920, 1080, n, "cartoon", 8),
                      "1080p 10-bit": (d / f"clip1080_10bit_{n}.mp4", 1920, 1080, n, "photo", 10),
                      "4K photo": (d / f"clip2160_{n // 3}.mp4", 3840, 2160, n // 3, "photo", 8),
                      "4K cartoon": (d / f"cartoon2160_{n // 3}.mp4", 3840, 2160, n // 3, "cartoon", 8)})
    for name, (p, w, h, k, content, bits) in clips.items():
        if not p.exists():
            print(f"making {name} clip ({k} frames)...", flush=True)
            make_clip(p, w, h, k, content=content, bits=bits)
    return clips


def _cpu_s() -> float:
    """CPU seconds of this process so far, every thread (x264's, OpenCV's, the decoder's) counted."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def best_of(fn, runs: int = 2) -> tuple[float, float]:
    """``fn()`` (which returns its wall seconds) ``runs`` times: the fastest wall time and that run's CPU seconds
    (on a shared machine the CPU is the steadier number)."""
    best = None
    for _ in range(runs):
        c0 = _cpu_s()
        wall = fn()
        run = (wall, _cpu_s() - c0)
        best = run if best is None or run[0] < best[0] else best
    return best


def _ratios(name: str, clip: Path, d: Path, res: dict) -> None:
    """The default, the serial floor, linear and accelerating against a transcode of ``clip`` (best of 2 each):
    wall-time ratios, and CPU ratios of the same runs."""
    runs = {"transcode": lambda: transcode(clip, d / "base.mp4"), "floor": lambda: serial_floor(clip, d / "floor.mp4"),
            "default": lambda: rsfix_correct(clip, d / "fixed.mp4"),
            "linear": lambda: rsfix_correct(clip, d / "fixed_l.mp4", interp="linear"),
            "accelerating": lambda: rsfix_correct(clip, d / "fixed_a.mp4", "accelerating")}
    t = {k: best_of(fn) for k, fn in runs.items()}
    (base, base_cpu), (default, default_cpu) = t["transcode"], t["default"]
    print(f"  {name:14s} transcode {base:6.2f} s; serial floor {t['floor'][0] / base:.3f}x; default {default:6.2f} s "
          f"({default / base:.3f}x; target <= 1.15 and <= the floor), --interp linear {t['linear'][0] / base:.3f}x, "
          f"accelerating {t['accelerating'][0] / base:.3f}x (target <= 1.35)", flush=True)
    print(f"  {'':14s} CPU: transcode {base_cpu:6.2f} s; floor {t['floor'][1] / base_cpu:.3f}x; default "
          f"{default_cpu / base_cpu:.3f}x; linear {t['linear'][1] / base_cpu:.3f}x; accelerating "
          f"{t['accelerating'][1] / base_cpu:.3f}x", flush=True)
    res[name] = {f"{k}_s": v[0] for k, v in t.items()} | {f"{k}_cpu_s": v[1] for k, v in t.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--keep", metavar="DIR", help="keep the clips in DIR (reused on the next run)")
    ap.add_argument("--quick", action="store_true", help="the 1080p photo clip only")
    a = ap.parse_args()
    d = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="rsfix-bench-"))
    d.mkdir(parents=True, exist_ok=True)
    clips = _clips(d, a.frames, a.quick)
    res: dict = {}
    print(f"\nrsfix against a plain PyAV decode + encode (libx264 crf {CRF} preset {PRESET}), best of 2 runs each:")
    for name in [k for k in clips if k not in ("1080p_2x", "480p")]:
        _ratios(name, clips[name][0], d, res)
    p1080 = clips["1080p photo"][0]
    t_rs = res["1080p photo"]["default_s"]
    t_const = min(rsfix_correct(p1080, d / "fixed_c.mp4", "constant") for _ in range(2))
    t_stab = min(rsfix_correct(p1080, d / "fixed_s.mp4", stabilize=0.5) for _ in range(2))
    res.update({"1080p_constant_s": t_const, "1080p_stabilize_s": t_stab})
    print(f"\n1080p photo: --trajectory constant {t_const:.2f} s (default / constant {t_rs / t_const:.3f}; jello target "
          f"<= 1.5); --stabilize {t_stab:.2f} s (/ default {t_stab / t_rs:.3f}; target <= 1.2)")
    t480 = min(rsfix_correct(clips["480p"][0], d / "fixed480.mp4") for _ in range(2))
    print(f"\n640x480, 300 frames, end to end: {300 / t480:.1f} fps (target >= 30)")
    m1, m2 = peak_rss_mb(p1080, d / "m1.mp4"), peak_rss_mb(clips["1080p_2x"][0], d / "m2.mp4")
    n = clips["1080p photo"][3]
    print(f"\npeak memory: 1080p {m1:.0f} MB for {n} frames, {m2:.0f} MB for {2 * n} frames (target < 1024 MB, "
          "not growing with length)", end="")
    res.update({"480p_fps": 300 / t480, "rss_mb_1080p": [m1, m2]})
    if "4K photo" in clips:
        m4 = peak_rss_mb(clips["4K photo"][0], d / "m4.mp4")
        print(f"; 4K {m4:.0f} MB for {clips['4K photo'][3]} frames (target < 1536 MB)", end="")
        res["rss_mb_4k"] = m4
    print()
    print(json.dumps(res))


if __name__ == "__main__":
    main()
