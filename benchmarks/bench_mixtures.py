"""Homography mixtures (Grundmann et al., ICCP 2012; issue #20) against the global model and the exact correction.

Run:  python benchmarks/bench_mixtures.py [--frames 12] [--only steady|jello|real|readout] [--data /work/shared/data]

Simulated clips: the rotation benchmark's (``bench_rotation.py``: roll, yaw + pitch and all three axes through
40, 60 and 90 degree pinholes, 640x360, readout 0.9; the same through a GoPro-wide fisheye, by the default
command without and with ``--lens``; a pure pan), its turning-camera jello clips (320x240, readout 0.8, 16
frames) and the jello benchmark's translation shakes (``bench_jello.py``, 320x240, readouts 0.3, 0.6, 1.0,
twice ``--frames``).  Each frame is corrected by the default command (``correct_video`` with the true
readout), by the mixture with no readout given ("calibration-free": the readout taken to fill the frame
period, fraction 1.0) and by the mixture with the true readout; mean PSNR against the global-shutter truth (a
border left out: 24 px, 16 px on 320x240), the share of the exact correction's gain, and the time per frame
(the default's includes reading and writing its PNGs; the mixture's is its two fits per frame and one map,
no I/O); then each family's mean.  Each frame's mixtures are fitted to its neighbours (both where there are
two).

Real data (``--data``): the rs-pairs (rs_1 corrected; the global model and the dense one (``fast``) by
``rsfix eval``'s own path, :func:`rsfix.evaluate.pairs.evaluate_sequence`, the mixture fitted from rs_1 to rs_0,
and a single homography in its place) and the rs-sequences (every frame with a truth, with both neighbours),
at the readouts ``rsfix eval`` is given (1.0 Fastec and Carla, 0.42 BS-RSC) and with the mixture's "no
readout" (1.0).  PSNR over the whole RGB image, as ``rsfix eval``.

Readout check: the mixtures' per-row displacements fed to the readout measurement
(:func:`rsfix.readout.estimate.readout_from_bands`) beside the bands' own (:func:`rsfix.readout.estimate.estimate_readout`),
on 30-frame shaky clips with known readouts and on the phone clip (readout unknown).

Results and their reading: ``docs/mixtures.md``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from bench_jello import clip_scores
from bench_rotation import MOTIONS, SHAKES
from rsfix import CorrectionSettings, MotionPath, SensorTiming
from rsfix.lens import focal_from_fov
from rsfix.image.io import read_image
from rsfix.readout.estimate import estimate_readout
from rsfix.readout.estimate import readout_from_bands
from rsfix.lens import Lens
from rsfix.evaluate.mixtures import correct_with_mixtures, mixture_band_data, mixture_between
from rsfix.sim.demo import sample_image
from rsfix.evaluate.pairs import evaluate_sequence
from rsfix.evaluate.metrics import psnr
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip

F = 30.0


def clip_mixtures(frames):
    """Per consecutive pair, the mixture from frame k to k+1 and from k+1 to k (None where the fit failed)."""
    fw, bw = [], []
    for k in range(len(frames) - 1):
        fw.append(mixture_between(frames[k], frames[k + 1]).mixture)
        bw.append(mixture_between(frames[k + 1], frames[k]).mixture)
    return fw, bw


def neighbours(k: int, fw, bw) -> list:
    """Frame k's mixtures to its neighbours, ``(mixture, j)``."""
    out = []
    if k > 0 and bw[k - 1] is not None:
        out.append((bw[k - 1], -1))
    if k < len(fw) and fw[k] is not None:
        out.append((fw[k], 1))
    return out


def corrected(frames, readouts, anchor_row=None, timing: dict | None = None):
    """Every frame corrected by its mixtures, per readout fraction: ``{R: [image, ...]}`` (uncorrected where no
    mixture could be fitted).  ``timing``: filled with the seconds per frame of the fits (``"fit"``, two per
    frame) and of one correction (``"map"``)."""
    readouts = tuple(dict.fromkeys(readouts))  # once each (a true readout of 1.0 is the calibration-free one)
    t0 = time.perf_counter()
    fw, bw = clip_mixtures(frames)
    t1 = time.perf_counter()
    out = {r: [] for r in readouts}
    for k, f in enumerate(frames):
        mixes = neighbours(k, fw, bw)
        for r in readouts:
            out[r].append(correct_with_mixtures(f, mixes, r, anchor_row) if mixes else f)
    if timing is not None:
        timing["fit"] = (t1 - t0) / len(frames)
        timing["map"] = (time.perf_counter() - t1) / len(frames) / len(readouts)
    return out


#: The columns of a simulated clip's row beside raw and exact.
MIX_COLS = ("mixture R=1", "mixture R known")


def sim_row(name, photo, path, t, frames, border, methods=None):
    """One simulated clip: raw, exact, the default command (``methods``: name -> settings; default ``{"default":
    {}}``) and the two mixtures, printed with their shares of the exact gain and times per frame; returned as a
    dict (PSNRs, ``"share " + column``, ``"s/frame " + column``)."""
    methods = methods or {"default": {}}
    raw, ex, got, seconds = clip_scores(photo, path, t, frames, methods, border=border)
    pairs = list(render_clip(photo, path, t, frames))
    m = np.zeros((t.rows, t.cols), bool)
    m[border:-border, border:-border] = True
    r_true = round(t.readout_s * t.fps, 12)
    timing: dict = {}
    fixed = corrected([p[0] for p in pairs], (1.0, r_true), timing=timing)
    for key, r in zip(MIX_COLS, (1.0, r_true)):
        got[key] = float(np.mean([psnr(c, gs, mask=m) for c, (_, gs) in zip(fixed[r], pairs)]))
    cells = " ".join(f"{v:6.2f} ({(v - raw) / (ex - raw) * 100:4.0f} %)" for v in got.values())
    per = {k: s / frames for k, s in seconds.items()}
    per["mixture"] = timing["fit"] + timing["map"]
    times = ", ".join(f"{k} {v * 1e3:.0f}" for k, v in per.items())
    print(f"{name:30s} {raw:6.2f} {ex:6.2f} {cells}   ms/frame: {times}", flush=True)
    out = {"raw": raw, "exact": ex, **got}
    out.update({f"share {k}": (v - raw) / (ex - raw) for k, v in got.items()})
    out.update({f"s/frame {k}": v for k, v in per.items()})
    return out


def header(first="clip", methods=("default",)):
    cols = tuple(methods) + MIX_COLS
    print(f"{first:30s} {'raw':>6s} {'exact':>6s} " + " ".join(f"{c:>15s}" for c in cols))


def family(name: str, rows: list) -> None:
    """The mean of a family of clips' rows: PSNR, share of the exact gain (mean and worst), time per frame."""
    keys = [k for k in rows[0] if not k.startswith(("share ", "s/frame ", "raw", "exact"))]
    cells = " ".join(f"{np.mean([r[k] for r in rows]):6.2f} ({np.mean([r['share ' + k] for r in rows]) * 100:4.0f} %)"
                     for k in keys)
    worst = ", ".join(f"{k} {min(r['share ' + k] for r in rows) * 100:.0f} %" for k in keys)
    times = ", ".join(f"{k[8:]} {np.mean([r[k] for r in rows]) * 1e3:.0f}" for k in rows[0] if k.startswith("s/fr"))
    raw, ex = np.mean([r["raw"] for r in rows]), np.mean([r["exact"] for r in rows])
    print(f"{'MEAN ' + name:30s} {raw:6.2f} {ex:6.2f} {cells}   ms/frame: {times}")
    print(f"{'':30s} worst share: {worst}", flush=True)


def steady(frames: int) -> None:
    w, h = 640, 360
    photo = cv2.resize(sample_image(), (int(w * 2.2), int(h * 2.6)), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(h, w, 0.9, F)
    print(f"\nsteady rotations, {w}x{h}, readout 0.9, {frames} frames; PSNR dB (share of the exact gain)")
    header()
    rows = []
    for fov in (40.0, 60.0, 90.0):
        for name, rate in MOTIONS.items():
            rows.append(sim_row(f"{name}, fov {fov:g}", photo, RotatingCamera(rate, focal_from_fov(w, fov)), t,
                                frames, 24))
    family("pinhole rotations (9)", rows)
    k = (0.0460807, 0.0463912, -0.0572097, 0.0280224)
    fx = 879.574 * w / 1920
    lens = Lens(fx, fx, (w - 1) / 2, (h - 1) / 2, k, w, h)
    print(f"\nfisheye lens, {lens.hfov_deg:.0f} degrees (the default command without and with --lens)")
    methods = {"default": {}, "default --lens": {"lens": lens}}
    header(methods=methods)
    rows = [sim_row(f"{name}, fisheye", photo, RotatingCamera(rate, fx, fisheye=k), t, frames, 24, methods)
            for name, rate in MOTIONS.items()]
    family("fisheye rotations (3)", rows)
    print()
    header()
    sim_row("pan (translation)", photo, MotionPath.constant((-300.0, 60.0)), t, frames, 24)


def jello(frames: int) -> None:
    w, h = 320, 240
    photo = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(h, w, 0.8, F)
    print(f"\njello on turning cameras, {w}x{h}, readout 0.8, 70-degree pinhole, 16 frames")
    header()
    rows = [sim_row(name, photo, RotatingCamera(rate, focal_from_fov(w, 70.0), shake=tones), t, 16, 16)
            for name, (rate, tones) in SHAKES.items()]
    family("turning jello (3)", rows)
    print(f"\ntranslation jello (bench_jello's clips), {w}x{h}, {frames} frames")
    header()
    motions = {"hand 2-6 Hz": ((2.0, 3.5, 6.0), (4.0, 3.0, 2.0)), "vib 5 Hz": ((5.0,), (4.0,)),
               "vib 8 Hz": ((8.0,), (3.0,)), "vib 10 Hz": ((10.0,), (2.0,))}
    rows = {r: [] for r in (0.3, 0.6, 1.0)}
    for seed, (name, (freqs, amps)) in enumerate(motions.items()):
        for r in rows:
            t = SensorTiming.from_readout_fraction(h, w, r, F)
            path = MotionPath.shake(freqs, amps, frames, F, pan_px_s=(120.0, 40.0), seed=seed)
            rows[r].append(sim_row(f"{name} R={r}", photo, path, t, frames, 16))
    for r, v in rows.items():
        family(f"translation jello R={r} (4)", v)
    family("translation jello (12)", sum(rows.values(), []))


def _rgb(img):
    return img[:, :, :3] if img.ndim == 3 and img.shape[2] == 4 else img


def real(data: Path) -> None:
    print("\nreal pairs: rs_1 against its GS truth (whole RGB image), PSNR dB")
    print("(global: rsfix eval's; dense: --quality fast, for reference; the mixture's fit and map timed per pair;")
    print(" 1 block: a single homography in the mixture's place, at the true readout)")
    print(f"{'pair':22s} {'R':>5s} {'raw':>6s} {'global':>7s} {'dense':>7s} {'mix R=1':>8s} {'mix R':>7s}"
          f" {'1 block':>7s}   ms  residual px, matches")
    for group, r in (("fastec", 1.0), ("carla", 1.0), ("bsrsc", 0.42)):
        rows = []
        for seq in sorted((data / "rs-pairs" / group).iterdir()):
            g = evaluate_sequence(seq, r, CorrectionSettings(quality="fast"), dense=True)[0]
            rs0, rs1 = _rgb(read_image(seq / "rs_0.png")), _rgb(read_image(seq / "rs_1.png"))
            gs = _rgb(read_image(seq / "gs_1.png"))
            t0 = time.perf_counter()
            fit = mixture_between(rs1, rs0)
            m1 = psnr(correct_with_mixtures(rs1, [(fit.mixture, -1)], 1.0) if fit else rs1, gs)
            ms = (time.perf_counter() - t0) * 1e3  # tracking, fit and one correction
            mr = psnr(correct_with_mixtures(rs1, [(fit.mixture, -1)], r) if fit else rs1, gs)
            one = mixture_between(rs1, rs0, blocks=1)
            m1b = psnr(correct_with_mixtures(rs1, [(one.mixture, -1)], r) if one else rs1, gs)
            rows.append((g.psnr_raw, g.psnr_global, g.psnr_dense, m1, mr, m1b))
            print(f"{group + '/' + seq.name:22s} {r:5.2f} {g.psnr_raw:6.2f} {g.psnr_global:7.2f} "
                  f"{g.psnr_dense:7.2f} {m1:8.2f} {mr:7.2f} {m1b:7.2f} {ms:4.0f}  {fit.residual_px:.2f}, {fit.matches}"
                  f"{'' if fit else ' ' + fit.reason}{'  ' + g.note if g.note else ''}", flush=True)
        mean = np.mean(rows, axis=0)
        print(f"{group + ' mean':22s} {r:5.2f} " + " ".join(f"{v:{n}.2f}" for v, n in zip(mean, (6, 7, 7, 8, 7, 7))))
    print("\nreal sequences: every frame with a truth (both neighbours), PSNR dB; R = 1 is the true readout")
    print("(global and dense --quality fast: rsfix eval's, as video; the mixture's two fits and map timed per frame)")
    print(f"{'frame/truth':22s} {'R':>5s} {'raw':>6s} {'global':>7s} {'dense':>7s} {'mix R=1':>8s}")
    for name in ("fastec_01", "carla_town05"):
        seq = data / "rs-sequences" / name
        res = evaluate_sequence(seq, 1.0, CorrectionSettings(quality="fast"), dense=True, keep_images=True)
        frames = sorted(seq.glob("rs_*.png"), key=lambda p: int(p.stem[3:]))
        rs = [_rgb(read_image(p)) for p in frames]
        timing: dict = {}
        fixed = {a: corrected(rs, (1.0,), 0.0 if a == "top" else None, timing)[1.0] for a in {x.anchor for x in res}}
        rows = []
        for x in res:
            k = int(x.name.split("/")[1])
            gs = x.images["truth"]
            row = [psnr(img, gs) for img in (x.images["rs"], x.images["corrected"], x.images["dense"],
                                             fixed[x.anchor][k])]
            rows.append(row)
            print(f"{x.name + ' ' + x.truth:22s} {1.0:5.2f} {row[0]:6.2f} {row[1]:7.2f} {row[2]:7.2f} {row[3]:8.2f}",
                  flush=True)
        mean = np.mean(rows, axis=0)
        print(f"{name + ' mean':22s} {1.0:5.2f} {mean[0]:6.2f} {mean[1]:7.2f} {mean[2]:7.2f} {mean[3]:8.2f}   "
              f"mixture {(timing['fit'] + timing['map']) * 1e3:.0f} ms/frame ({timing['fit'] * 1e3:.0f} fitting)")


def readout(data: Path) -> None:
    w, h = 320, 240
    photo = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    print("\nreadout check, 30 frames 320x240: true fraction, the bands' measurement, the mixtures'")
    print(f"{'clip':24s} {'true':>5s} {'bands':>14s} {'mixtures':>14s}")
    clips = {"hand 2-6 Hz": ((2.0, 3.5, 6.0), (4.0, 3.0, 2.0)), "vib 8 Hz": ((8.0,), (3.0,)), "steady": ((), ())}
    for seed, (name, (freqs, amps)) in enumerate(clips.items()):
        for r in (0.4, 0.8):
            t = SensorTiming.from_readout_fraction(h, w, r, F)
            path = MotionPath.shake(freqs, amps, 30, F, pan_px_s=(120.0, 40.0), seed=seed)
            frames = [p[0] for p in render_clip(photo, path, t, 30)]
            print(f"{name:24s} {r:5.2f} {_said(estimate_readout(frames, F)):>14s} {_said(_mix_readout(frames)):>14s}",
                  flush=True)
    for name, (rate, tones) in SHAKES.items():
        t = SensorTiming.from_readout_fraction(h, w, 0.8, F)
        cam = RotatingCamera(rate, focal_from_fov(w, 70.0), shake=tones)
        frames = [p[0] for p in render_clip(photo, cam, t, 30)]
        print(f"{name:24s} {0.8:5.2f} {_said(estimate_readout(frames, F)):>14s} {_said(_mix_readout(frames)):>14s}",
              flush=True)
    phone = sorted((data / "real-clips" / "phone_gyro" / "frames").glob("*.jpg"))
    if phone:
        frames = [read_image(p) for p in phone]
        print(f"{'phone clip (103 frames)':24s} {'?':>5s} {_said(estimate_readout(frames, F)):>14s} "
              f"{_said(_mix_readout(frames)):>14s}")


def _mix_readout(frames):
    fw = [mixture_between(frames[k], frames[k + 1]).mixture for k in range(len(frames) - 1)]
    times = np.arange(len(frames)) / F
    h, w = frames[0].shape[:2]
    return readout_from_bands(mixture_band_data(fw, times, w), len(frames), (h, w), F)


def _said(est) -> str:
    return f"{est.readout_fraction:.2f} +- {est.uncertainty_fraction:.2f}" if est.observable else "not observable"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--only", choices=("steady", "jello", "real", "readout"))
    ap.add_argument("--data", type=Path, default=Path("/work/shared/data"))
    a = ap.parse_args()
    parts = {"steady": lambda: steady(a.frames), "jello": lambda: jello(2 * a.frames),
             "real": lambda: real(a.data), "readout": lambda: readout(a.data)}
    for name, run in parts.items():
        if a.only in (None, name):
            run()


if __name__ == "__main__":
    main()
