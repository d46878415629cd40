"""End-to-end speed of the sharper kernel and the phase-weighted blending (issue #36), against bilinear in the same run.

Run:  python benchmarks/bench_sharp_video.py [--size 1920x1080] [--frames 20] [--keep DIR]

The clip of ``bench_dense.py --video`` (a hand-held wall of photographs, a disc moving its own way, readout 0.9,
H.264), corrected by ``correct_video`` (libx264 crf 18 medium) with each model and each setting; printed: frames
per second, the ratio to the same model with bilinear sampling, and a plain transcode's rate.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_dense import READOUT, Scene, make_clip  # noqa: E402
from bench_video import transcode  # noqa: E402

from rsfix import CorrectionSettings, EncodeOptions, TimingSpec  # noqa: E402
from rsfix.dense.settings import PHASE_STRENGTH, QUALITY  # noqa: E402
from rsfix.options import Quality, WarpOptions  # noqa: E402
from rsfix.video.pipeline import correct_video  # noqa: E402


def settings_list() -> list[tuple[str, CorrectionSettings]]:
    """(label, settings): each model bilinear first (the baseline), then the sharper settings."""
    balanced = QUALITY[Quality.BALANCED]
    out = []
    for interp in ("linear", "cubic", "cubic-clamped", "cubic-phase"):
        out.append((f"global {interp}", CorrectionSettings(warp=WarpOptions(interp))))
    for interp, phase in (("linear", 0.0), ("cubic-clamped", 0.0), ("cubic-clamped", PHASE_STRENGTH)):
        q = replace(balanced, phase_strength=phase)
        out.append((f"dense balanced {interp} phase {phase:g}",
                    CorrectionSettings(model="dense", quality=q, warp=WarpOptions(interp))))
    return out


def seconds(src: Path, dst: Path, settings: CorrectionSettings) -> float:
    t0 = time.perf_counter()
    correct_video(src, dst, TimingSpec(readout_fraction=READOUT), settings, encode=EncodeOptions(), force=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--keep", metavar="DIR")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    d = Path(args.keep or tempfile.mkdtemp(prefix="rsfix-sharp-"))
    d.mkdir(parents=True, exist_ok=True)
    clip = d / f"sharp_{w}x{h}_{args.frames}.mp4"
    if not clip.exists():
        make_clip(clip, Scene(w, h, None, args.frames), args.frames)
    base = transcode(clip, d / "base.mp4")
    print(f"{w}x{h}, {args.frames} frames; plain transcode {args.frames / base:.2f} fps")
    first: dict = {}
    for label, s in settings_list():
        t = min(seconds(clip, d / "out.mp4", s) for _ in range(2))
        model = label.split()[0]
        first.setdefault(model, t)
        print(f"  {label:38s} {args.frames / t:6.2f} fps ({first[model] / t:4.2f}x the bilinear rate)", flush=True)


if __name__ == "__main__":
    main()
