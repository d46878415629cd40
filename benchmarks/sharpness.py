"""Sharpness benchmark (issue #36): what each interpolation and blending keeps, beside PSNR.

Run:  python benchmarks/sharpness.py --data ../shared/data [--interp linear,cubic-clamped] [--models global,dense]
                                     [--sequences] [--clip] [--frames 103] [--quality best] [--agreement none]

* Every pair of ``rs-pairs/*`` (readout fraction 1.0, BS-RSC 0.42), corrected with each model and each
  ``--interp``: the mean PSNR against the truth, the sharpness kept (:func:`rsfix.evaluate.quality.sharpness_kept`,
  against the truth; BS-RSC's truth is blurrier than its RS frames, so there against the input), the mean and
  the largest torn share (:func:`rsfix.evaluate.quality.torn_share`), per dataset.
* ``--sequences``: the same of ``rs-sequences/*`` (readout 1.0), corrected as video, each frame with both
  neighbours, against each truth (first and middle scanline).
* ``--clip``: the shared phone clip (``real-clips/phone_gyro``, readout fraction 0.9, 30 fps) corrected as a
  video with each model and ``--interp``; the sharpness kept of every frame against its input frame: min, mean,
  max and max / min (:func:`rsfix.evaluate.quality.flicker`).
* ``--gopro``: the same of the shared GoPro file (``real-clips/gopro_max``, readout 20.6 ms as its ``SROT``
  states; HyperSmooth was on, so its rows are not the sensor's), its first ``--frames`` frames.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from rsfix import CorrectionSettings
from rsfix.evaluate.pairs import evaluate_sequence, find_sequences
from rsfix.evaluate.quality import flicker, sharpness_kept, torn_share
from rsfix.image.io import read_image
from rsfix.dense.settings import QUALITY
from rsfix.options import Quality, WarpOptions
from rsfix.timing import TimingSpec

#: The readout fraction each dataset is evaluated with (BS-RSC: where its PSNR peaks, see the data README).
READOUTS = {"fastec": 1.0, "carla": 1.0, "bsrsc": 0.42}
#: Datasets whose truth is blurrier than the RS frames: sharpness is judged against the input there.
AGAINST_INPUT = ("bsrsc",)
KEYS = {"global": "corrected", "dense": "dense", "auto": "auto"}


def pair_scores(data: Path, settings: CorrectionSettings, models: list[str]) -> dict:
    """(dataset, model) -> lists of (psnr, sharpness kept, torn share), one per pair."""
    out: dict = {}
    for name, rf in READOUTS.items():
        folder = data / "rs-pairs" / name
        if not folder.exists():
            continue
        for seq in find_sequences(folder):
            _score(out, name, evaluate_sequence(seq, rf, settings, dense="dense" in models,
                                                global_model="global" in models, keep_images=True,
                                                auto="auto" in models), models)
    return out


def sequence_scores(data: Path, settings: CorrectionSettings, models: list[str]) -> dict:
    """:func:`pair_scores` of the ``rs-sequences`` (corrected as video, each frame with both neighbours)."""
    out: dict = {}
    for seq in find_sequences(data / "rs-sequences"):
        _score(out, seq.name, evaluate_sequence(seq, 1.0, settings, dense="dense" in models,
                                                global_model="global" in models, keep_images=True,
                                                auto="auto" in models), models)
    return out


def _score(out: dict, name: str, results, models) -> None:
    """Add each result's (PSNR as rsfix eval gives it, sharpness kept, torn share) per model to ``out``."""
    for r in results:
        im = r.images
        ref = im["rs"] if name in AGAINST_INPUT else im["truth"]
        for m in models:
            img = im[KEYS[m]]
            p = getattr(r, f"psnr_{m}")
            out.setdefault((name, m), []).append((p, sharpness_kept(img, ref), torn_share(img, im["truth"], im["rs"])))


def clip_scores(data: Path, settings: CorrectionSettings, frames: int) -> tuple[np.ndarray, float]:
    """The sharpness kept of each corrected frame of the phone clip against its input, and the seconds taken."""
    from rsfix.video.pipeline import correct_video

    src = sorted((data / "real-clips" / "phone_gyro" / "frames").glob("*.jpg"))[:frames]
    with tempfile.TemporaryDirectory(prefix="rsfix-sharp-") as tmp:
        inp = Path(tmp) / "in"
        inp.mkdir()
        for i, p in enumerate(src):
            shutil.copy(p, inp / f"{i:04d}.jpg")
        t0 = time.perf_counter()
        correct_video(inp / "%04d.jpg", Path(tmp) / "out" / "%04d.png", TimingSpec(readout_fraction=0.9, fps=30.0),
                      settings)
        dt = time.perf_counter() - t0
        outs = sorted((Path(tmp) / "out").glob("*.png"))
        vals = np.array([sharpness_kept(read_image(o), read_image(p)) for o, p in zip(outs, sorted(inp.iterdir()))])
    return vals, dt


def gopro_scores(data: Path, settings: CorrectionSettings, frames: int) -> tuple[np.ndarray, float]:
    """:func:`clip_scores` of the shared GoPro file (readout 20.6 ms, its ``SROT``), the first ``frames`` frames."""
    import av

    from rsfix.options import VideoInput
    from rsfix.video.pipeline import correct_video

    src = data / "real-clips" / "gopro_max" / "max-heromode.mp4"
    with tempfile.TemporaryDirectory(prefix="rsfix-sharp-") as tmp:
        t0 = time.perf_counter()
        correct_video(VideoInput(str(src), max_frames=frames), Path(tmp) / "%04d.png", TimingSpec(readout_ms=20.6),
                      settings)
        dt = time.perf_counter() - t0
        outs = sorted(Path(tmp).glob("*.png"))
        with av.open(str(src)) as f:
            ins = [fr.to_ndarray(format="rgb24") for fr, _ in zip(f.decode(video=0), outs)]
        vals = np.array([sharpness_kept(read_image(o), i) for o, i in zip(outs, ins)])
    return vals, dt


def quality(name: str, agreement: str, phase: float | None = None, floor: float | None = None):
    """The quality ``name``, or its preset with the views' ``agreement_levels``, ``phase_strength`` and
    ``floor_levels`` replaced."""
    if agreement == "preset" and phase is None and floor is None:
        return name
    q = QUALITY[Quality(name)]
    if agreement != "preset":
        q = replace(q, agreement_levels=None if agreement == "none" else float(agreement))
    q = q if floor is None else replace(q, floor_levels=floor)
    return q if phase is None else replace(q, phase_strength=phase)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--interp", default="linear,cubic-clamped")
    ap.add_argument("--models", default="global,dense")
    ap.add_argument("--quality", default="best", help="the dense model's quality on the pairs (rsfix eval's)")
    ap.add_argument("--clip", action="store_true", help="also the phone clip (slow)")
    ap.add_argument("--gopro", action="store_true", help="also the GoPro file's first --frames frames (slow)")
    ap.add_argument("--no-pairs", action="store_true")
    ap.add_argument("--sequences", action="store_true", help="also rs-sequences (as video: both neighbours)")
    ap.add_argument("--frames", type=int, default=103)
    ap.add_argument("--agreement", default="preset", help="the dense views' agreement_levels: preset (the quality's "
                                                           "own), none (no blending) or a number")
    ap.add_argument("--phase", type=float, help="the dense views' phase_strength (default: the quality's own)")
    ap.add_argument("--floor", type=float, help="the dense views' floor_levels (default: the quality's own)")
    args = ap.parse_args()
    models = args.models.split(",")
    print(f"{'interp':14s} {'dataset':12s} {'model':6s} {'PSNR':>6s} {'sharp':>6s} {'min':>5s} {'torn%':>6s} "
          f"{'max%':>6s}")
    for interp in args.interp.split(","):
        base = CorrectionSettings(quality=quality(args.quality, args.agreement, args.phase, args.floor),
                                  warp=WarpOptions(interp))
        scores = {} if args.no_pairs else pair_scores(args.data, base, models)
        if args.sequences:
            scores.update(sequence_scores(args.data, base, models))
        if scores:
            for (name, m), v in scores.items():
                a = np.array(v)
                print(f"{interp:14s} {name:12s} {m:6s} {a[:, 0].mean():6.2f} {a[:, 1].mean():6.3f} "
                      f"{a[:, 1].min():5.3f} {100 * a[:, 2].mean():6.2f} {100 * a[:, 2].max():6.2f}", flush=True)
        if args.gopro:
            for m in models:
                s = CorrectionSettings(model=m, quality=quality("balanced", args.agreement, args.phase, args.floor),
                                       warp=WarpOptions(interp))
                vals, dt = gopro_scores(args.data, s, args.frames)
                print(f"{interp:14s} {'gopro':12s} {m:6s} sharpness min {vals.min():.3f} mean {vals.mean():.3f} "
                      f"max {vals.max():.3f} max/min {flicker(vals):.2f} ({len(vals)} frames, {dt:.0f} s)",
                      flush=True)
        if args.clip:
            for m in models:
                s = CorrectionSettings(model=m, quality=quality("balanced", args.agreement, args.phase, args.floor),
                                       warp=WarpOptions(interp))
                vals, dt = clip_scores(args.data, s, args.frames)
                print(f"{interp:14s} {'phone':12s} {m:6s} sharpness min {vals.min():.3f} mean {vals.mean():.3f} "
                      f"max {vals.max():.3f} max/min {flicker(vals):.2f} ({len(vals)} frames, {dt:.0f} s)",
                      flush=True)


if __name__ == "__main__":
    main()
