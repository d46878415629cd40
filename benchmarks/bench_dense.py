"""Dense model benchmark (issues #5, #18): speed and PSNR of each quality setting, working resolution against full.

Run:  python benchmarks/bench_dense.py [--data ../shared/data/rs-pairs] [--repeat 5]
                                       [--video 1920x1080,3840x2160] [--frames 30] [--keep DIR] [--before SRC]

* One dense correction of a 640x480 pair (flow, velocity field, source map, remap) per setting (and two with
  ``--trajectory rigid``), against one bare DIS flow measured in the same run.
* ``--data``: the mean PSNR / SSIM of each setting (and of the global model and the uncorrected frame) on every
  dataset folder inside (readout fraction 1.0, BS-RSC 0.42; middle-scanline truth), and each setting's PSNR
  with flow at full resolution, at its working resolution (the default) and one halving below it.
* ``--video``: clips synthesised from real photographs (a mosaic of the ``--data`` truths, else the shipped
  photo) moving along a hand-held path, with a disc moving along another (two regions moving differently),
  readout 0.9, 30 fps, H.264.  Per size and setting: PSNR against the exact global-shutter truth with the
  video path (both neighbours), working resolution against full; end-to-end ``correct_video`` frames per
  second (libx264 crf 18, preset medium, the defaults) against full-resolution flow, the library in
  ``--before`` (e.g. main's ``src``, timed in the same run) and a plain PyAV transcode; peak memory (VmHWM
  of a fresh process) for two clip lengths at the largest size.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from rsfix import CorrectionSettings, MotionPath, SensorTiming, simulate_rolling_shutter
from rsfix.sim.demo import sample_image
from rsfix.dense import QUALITY, correct_dense
from rsfix.dense.working import working_level
from rsfix.evaluate.pairs import evaluate_sequence, find_sequences, summarise
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import render_frame
from rsfix.image.io import read_image
from rsfix.image.luma import luma_u8

FPS, READOUT, VIDEO_QUALITIES = 30, 0.9, ("fast", "balanced")
#: The readout fraction each dataset is evaluated with (BS-RSC: where its PSNR peaks, see the data README).
READOUTS = {"bsrsc": 0.42}


def timed(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def at_width(quality: str, width) -> CorrectionSettings:
    """The dense model with ``quality``'s preset measuring flow at most ``width`` wide (``"full"``: full size,
    ``"default"``: the preset's own working grid)."""
    q = QUALITY[quality]
    if width == "default":
        return CorrectionSettings("dense", quality=q)
    return CorrectionSettings("dense", quality=replace(q, working_width=None if width == "full" else width,
                                                       min_working_width=None))


# -- one 640x480 pair ------------------------------------------------------------------------------------------

def bench_pair(repeat: int) -> dict:
    src = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(480, 640, 1.0, 30.0)
    rs0, rs1 = simulate_rolling_shutter(src, (450.0, 120.0), t, frames=2)
    # baseline measured in the same run: one bare DIS flow (fast preset) on the pair's luma, since this
    # machine's speed drifts by up to 1.5x between runs
    l0, l1 = luma_u8(rs0), luma_u8(rs1)
    base = timed(lambda: cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST).calc(l1, l0, None), repeat)
    print("dense correction of one 640x480 pair (median of %d runs)" % repeat)
    print(f"  {'baseline':11s} {base * 1e3:7.1f} ms  one DIS fast flow alone")
    times = {}
    for q, tr in VARIANTS:
        name = q if tr == "constant" else f"{q} rigid"
        times[q, tr] = dt = timed(lambda: correct_dense(rs1, [(rs0, -1 / 30.0)], t.row_time_s, 239.5,
                                                        CorrectionSettings("dense", quality=q, trajectory=tr)), repeat)
        print(f"  {name:11s} {dt * 1e3:7.1f} ms  {1 / dt:6.1f} fps  {dt / base:5.1f}x baseline"
              + {"fast": "   (target >= 30 fps, #16)", "balanced": "   (target >= 10 fps, #16)"}.get(name, ""),
              flush=True)
    return times


#: Each quality setting with the constant trajectory, and two with the rigid one (--trajectory rigid).
VARIANTS = [(q, "constant") for q in QUALITY] + [("fast", "rigid"), ("best", "rigid")]


# -- the shared real pairs -------------------------------------------------------------------------------------

def _mean_dense(ds: Path, readout: float, settings: CorrectionSettings):
    res = [r for s in find_sequences(ds) for r in evaluate_sequence(s, readout, settings)]
    return res, summarise(res)


def bench_pairs(data: Path, times: dict) -> None:
    for ds in sorted(p for p in data.iterdir() if p.is_dir()):
        readout = READOUTS.get(ds.name, 1.0)
        print(f"\n{ds.name}: mean over {len(find_sequences(ds))} pairs, readout fraction {readout}")
        print(f"  {'setting':20s} {'PSNR':>7s} {'SSIM':>7s} {'worst pair gain':>16s} {'time':>9s}")
        base = None
        for q, tr in VARIANTS:
            res, m = _mean_dense(ds, readout, CorrectionSettings("dense", quality=q, trajectory=tr))
            if base is None:
                base = m
                print(f"  {'uncorrected':20s} {m['psnr_raw']:7.2f} {m['ssim_raw']:7.3f}")
                worst = min(r.psnr_global - r.psnr_raw for r in res)
                print(f"  {'global':20s} {m['psnr_global']:7.2f} {m['ssim_global']:7.3f} {worst:+14.2f}dB")
            worst = min(r.psnr_dense - r.psnr_raw for r in res)
            name = "dense " + q + ("" if tr == "constant" else " rigid")
            print(f"  {name:20s} {m['psnr_dense']:7.2f} {m['ssim_dense']:7.3f} {worst:+14.2f}dB "
                  f"{times[q, tr] * 1e3:7.1f}ms", flush=True)
        bench_working_pairs(ds, readout)


def bench_working_pairs(ds: Path, readout: float) -> None:
    """Each setting's PSNR with flow at full resolution, at its working width and one halving below."""
    w = read_image(find_sequences(ds)[0] / "rs_1.png").shape[1]
    print(f"  working resolution ({w} px wide frames): PSNR with flow at full size / the setting's working width "
          "/ one halving below it")
    for q in QUALITY:
        own = QUALITY[q]
        below = (w >> working_level((1 << 20, w), own.working_width, own.min_working_width)) // 2
        full, work, half = (_mean_dense(ds, readout, at_width(q, k))[1]["psnr_dense"]
                            for k in ("full", "default", below))
        print(f"    {q:9s} {full:7.2f} / {work:7.2f} ({work - full:+.2f} dB) / {half:7.2f} ({half - full:+.2f} dB; "
              f"at most {below} px)", flush=True)


# -- simulated clips -------------------------------------------------------------------------------------------

def photos(data: str | None) -> list[np.ndarray]:
    """The real photographs the clips are made of: the truths of the shared pairs, else the shipped photo."""
    ims = [read_image(p)[..., :3] for p in sorted(Path(data).glob("*/*/gs_1.png"))] if data else []
    return ims or [sample_image()]


def mosaic(ims: list[np.ndarray], w: int, h: int, tile_h: int = 480) -> np.ndarray:
    """A ``w x h`` wall of the photos at their own scale (``tile_h`` rows each; every other round mirrored)."""
    rows, k = [], 0
    while sum(r.shape[0] for r in rows) < h:
        row = []
        while sum(t.shape[1] for t in row) < w:
            im = ims[k % len(ims)]
            im = cv2.resize(im, (int(round(im.shape[1] * tile_h / im.shape[0])), tile_h), interpolation=cv2.INTER_AREA)
            row.append(im[:, ::-1] if (k // len(ims)) % 2 else im)
            k += 1
        rows.append(np.hstack(row)[:, :w])
    return np.ascontiguousarray(np.vstack(rows)[:h])


class Scene:
    """A hand-held camera over a wall of photos, and a disc of other photos moving its own way across it."""

    def __init__(self, w: int, h: int, data: str | None, frames: int) -> None:
        ims = photos(data)
        self.size = (w, h)
        self.wall = mosaic(ims, int(w * 1.6), int(h * 1.6))
        self.disc_image = mosaic(ims[::-1], int(w * 1.6), int(w * 1.6))
        disc = np.zeros(self.disc_image.shape[:2], np.uint8)
        c = disc.shape[1] // 2
        cv2.ellipse(disc, (c, c), (int(0.17 * w), int(0.22 * h)), 0, 0, 360, 255, -1)
        self.disc = cv2.GaussianBlur(disc, (0, 0), 1.5)
        self.camera = MotionPath.shake((1.3, 2.9, 5.1), (0.03 * w, 0.012 * w, 0.003 * w), frames + 2, FPS,
                                       pan_px_s=(0.1 * w, 0.0), seed=1)
        self.object = MotionPath.shake((1.7, 3.7), (0.02 * w, 0.01 * w), frames + 2, FPS,
                                       pan_px_s=(-0.35 * w, 0.05 * w), seed=2)
        self.timing = SensorTiming.from_readout_fraction(h, w, READOUT, FPS)

    def frame(self, i: int, truth: bool = False) -> np.ndarray:
        """Rolling-shutter frame ``i``, or its global-shutter truth at the middle row's instant."""
        tau = self.timing.row_time_s
        t0, row_time = (i / FPS + (self.size[1] - 1) / 2 * tau, 0.0) if truth else (i / FPS, tau)
        kw = dict(frame_time_s=t0, row_time_s=row_time, size=self.size, interp="linear")
        wall = render_frame(self.wall, self.camera, **kw).astype(np.float32)
        disc = render_frame(self.disc_image, self.object, **kw).astype(np.float32)
        alpha = render_frame(self.disc, self.object, **kw)[..., None].astype(np.float32) / 255
        return (wall + alpha * (disc - wall) + 0.5).astype(np.uint8)


def encode_rgb(path: Path, frames, fps: float, size: tuple[int, int]) -> None:
    """RGB frames (an iterable) to an H.264 file (crf 16, veryfast), frame i at ``i / fps``."""
    import av

    out = av.open(str(path), "w")
    s = out.add_stream("libx264", rate=fps)
    s.width, s.height, s.pix_fmt = size[0], size[1], "yuv420p"
    s.options = {"crf": "16", "preset": "veryfast"}
    for i, img in enumerate(frames):
        f = av.VideoFrame.from_ndarray(img, format="rgb24")
        f.pts, f.time_base = i, Fraction(1, int(round(fps)))
        for p in s.encode(f):
            out.mux(p)
    for p in s.encode():
        out.mux(p)
    out.close()


def make_clip(path: Path, scene: Scene, n: int) -> None:
    encode_rgb(path, (scene.frame(i) for i in range(n)), FPS, scene.size)


def video_psnr(scene: Scene, settings: CorrectionSettings, frames: range) -> float:
    """Mean PSNR (inside a margin of 1/12 of each side) of ``frames`` corrected by the video path."""
    from rsfix import Corrector, TimingSpec

    w, h = scene.size
    corrector = Corrector(TimingSpec(readout_ms=scene.timing.readout_s * 1e3, fps=FPS),
                          replace(settings, trajectory="constant"))
    out: dict = {}
    for i in range(frames.start - 1, frames.stop + 1):
        for c in corrector.push(scene.frame(i)):
            out[c.index + frames.start - 1] = c.image
    out.update((c.index + frames.start - 1, c.image) for c in corrector.finish())
    mask = np.zeros((h, w), bool)
    mask[h // 12:-(h // 12), w // 12:-(w // 12)] = True
    return float(np.mean([psnr(out[i], scene.frame(i, truth=True), mask=mask) for i in frames]))


# -- end to end ------------------------------------------------------------------------------------------------

def correct_clip(src: Path, dst: Path, quality: str, width="default") -> float:
    """Seconds for ``correct_video`` with the dense model (``width``: a working width, ``"full"``, or the preset's)."""
    from rsfix import EncodeOptions, TimingSpec
    from rsfix.video.pipeline import correct_video

    settings = CorrectionSettings("dense", quality=quality) if width == "default" else at_width(quality, width)
    t0 = time.perf_counter()
    correct_video(src, dst, TimingSpec(readout_fraction=READOUT), settings, encode=EncodeOptions(), force=True)
    return time.perf_counter() - t0


def before_seconds(before: str, src: Path, dst: Path, quality: str) -> float:
    """Seconds for ``correct_video`` of ``src`` by the library in ``before`` (a checkout's ``src``, e.g. main's:
    the speed before this change, timed in the same run), in a fresh process."""
    code = ("import sys, time; sys.path.insert(0, %r); "
            "from rsfix import CorrectionSettings, EncodeOptions, TimingSpec; "
            "from rsfix.video.pipeline import correct_video; t0 = time.perf_counter(); "
            "correct_video(%r, %r, TimingSpec(readout_fraction=%r), CorrectionSettings('dense', quality=%r), "
            "encode=EncodeOptions(), force=True); print(time.perf_counter() - t0)"
            % (before, str(src), str(dst), READOUT, quality))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def peak_rss_mb(src: Path, dst: Path, quality: str) -> float:
    """Peak memory of a fresh process correcting ``src`` (``bench_video.fresh_peak_mb``)."""
    from bench_video import fresh_peak_mb

    return fresh_peak_mb("bench_dense", f"b.correct_clip(Path({str(src)!r}), Path({str(dst)!r}), {quality!r})")


def bench_size(w: int, h: int, n: int, data: str | None, d: Path, before: str | None) -> dict:
    """PSNR (working against full flow) and end-to-end speed (against full flow, the ``before`` library and a
    transcode) at one size."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_video import transcode

    scene = Scene(w, h, data, n)
    clip = d / f"dense_{w}x{h}_{n}.mp4"
    if not clip.exists():
        make_clip(clip, scene, n)
    base = min(transcode(clip, d / "base.mp4") for _ in range(2))
    print(f"\n{w}x{h}, {n} frames (hand-held wall of photos, a disc moving its own way; readout {READOUT}):")
    print(f"  plain transcode (libx264 crf 18 medium): {n / base:5.2f} fps")
    res = {"transcode_fps": n / base}
    for q in VIDEO_QUALITIES:
        sim = range(2, 5)
        p_full, p_work = (video_psnr(scene, CorrectionSettings("dense", quality=q) if k == "default" else
                                     at_width(q, k), sim) for k in ("full", "default"))
        work = min(correct_clip(clip, d / "out.mp4", q) for _ in range(2))
        full = correct_clip(clip, d / "out_full.mp4", q, "full")
        old = before_seconds(before, clip, d / "out_before.mp4", q) if before else float("nan")
        was = f"before {n / old:5.2f} fps, " if before else ""  # --before not given: nothing to compare with
        than = f"{old / work:4.1f}x before; " if before else ""
        print(f"  {q:9s} {was}full-resolution flow {n / full:5.2f} fps, working resolution "
              f"{n / work:5.2f} fps ({than}{base / work:.2f} of a transcode's speed); "
              f"PSNR full-resolution flow {p_full:6.2f}, working {p_work:6.2f} dB ({p_work - p_full:+.2f}; "
              f"frames {sim.start}-{sim.stop - 1})", flush=True)
        res[q] = {"fps_before": n / old, "fps_full": n / full, "fps": n / work, "psnr_full": p_full, "psnr": p_work}
    return res


def transcode_rss_mb(src: Path, dst: Path) -> float:
    """Peak memory of a fresh process that only decodes and encodes ``src`` (``bench_video.transcode``)."""
    from bench_video import fresh_peak_mb

    return fresh_peak_mb("bench_video", f"b.transcode(Path({str(src)!r}), Path({str(dst)!r}))")


def bench_memory(w: int, h: int, n: int, data: str | None, d: Path) -> None:
    """Peak memory for ``n`` and ``2 n`` frames (x264 at preset medium holds about 40 frames: give n >= 50)."""
    scene = Scene(w, h, data, 2 * n)
    for k in (n, 2 * n):
        clip = d / f"dense_{w}x{h}_{k}.mp4"
        if not clip.exists():
            make_clip(clip, scene, k)
    t1, t2 = (transcode_rss_mb(d / f"dense_{w}x{h}_{k}.mp4", d / "m.mp4") for k in (n, 2 * n))
    print(f"\n  peak memory {w}x{h}, plain transcode: {t1:.0f} MB for {n} frames, {t2:.0f} MB for {2 * n}")
    for q in VIDEO_QUALITIES:
        m1, m2 = (peak_rss_mb(d / f"dense_{w}x{h}_{k}.mp4", d / "m.mp4", q) for k in (n, 2 * n))
        print(f"  peak memory {w}x{h} {q}: {m1:.0f} MB for {n} frames, {m2:.0f} MB for {2 * n} (target < 2048 MB, "
              "flat in the length)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", metavar="DIR", help="folder of datasets (e.g. ../shared/data/rs-pairs)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--video", default="", metavar="WxH,...", help="clip sizes, e.g. 1920x1080,3840x2160")
    ap.add_argument("--frames", type=int, default=30, help="frames per clip (a third of them at 4K and above)")
    ap.add_argument("--keep", metavar="DIR", help="keep the clips in DIR (reused on the next run)")
    ap.add_argument("--skip-pairs", action="store_true", help="only the clips")
    ap.add_argument("--memory-frames", type=int, default=50, help="the shorter clip of the memory test (0: none)")
    ap.add_argument("--before", metavar="SRC", help="the src folder of another checkout (e.g. main's) to time too")
    a = ap.parse_args()
    if not a.skip_pairs:
        times = bench_pair(a.repeat)
        if a.data:
            bench_pairs(Path(a.data), times)
    sizes = [tuple(int(v) for v in re.split("x", s)) for s in a.video.split(",") if s]
    if sizes:
        d = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="rsfix-bench-dense-"))
        d.mkdir(parents=True, exist_ok=True)
        for w, h in sizes:
            bench_size(w, h, a.frames if w < 3000 else max(6, a.frames // 3), a.data, d, a.before)
        w, h = max(sizes)
        if a.memory_frames > 0:
            bench_memory(w, h, a.memory_frames, a.data, d)


if __name__ == "__main__":
    main()
