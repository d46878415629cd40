"""The dense default's output and CPU against another checkout's (issue #37: faster, the same output).

Run:  python benchmarks/compare_dense.py --before ../main/src [--data ../shared/data/rs-pairs]
                                         [--video 1920x1080] [--frames 30] [--repeat 3] [--keep DIR]

* ``--video``: ``bench_dense.py``'s clip (a hand-held wall of photos, a disc moving its own way) corrected end to
  end by ``correct_video`` (``--model dense``, ``balanced``, the default kernel) with this checkout's library and
  with ``--before``'s, each in a fresh process, alternating, ``--repeat`` times: the CPU seconds a frame (the
  process's, decoder and x264 included) and the frame rate of each run; then the two outputs decoded and compared
  with each other (the pixels that differ, the largest difference) and with the clip's global-shutter truths
  (mean PSNR inside a margin of 1/12 of each side, mean sharpness kept, :func:`rsfix.evaluate.quality.sharpness_kept`).
* ``--data``: every pair of each dataset folder corrected with the dense default by each library (readout fraction
  1.0, BS-RSC 0.42): mean PSNR as ``rsfix eval`` gives it and mean sharpness kept (against the truth; BS-RSC's
  against the input, as ``sharpness.py`` judges it).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

#: Readout fraction per dataset (``bench_dense.READOUTS``) and the datasets judged against their input.
READOUTS, AGAINST_INPUT = {"bsrsc": 0.42}, ("bsrsc",)

_RUN = """
import json, sys, time
sys.path.insert(0, {src!r})
from rsfix import CorrectionSettings, EncodeOptions, TimingSpec
from rsfix.video.pipeline import correct_video
c0, w0 = time.process_time(), time.perf_counter()
r = correct_video({clip!r}, {out!r}, TimingSpec(readout_fraction={readout!r}), CorrectionSettings("dense"),
                  encode=EncodeOptions(), force=True)
print(json.dumps({{"cpu": time.process_time() - c0, "wall": time.perf_counter() - w0, "frames": r.frames}}))
"""

_PAIRS = """
import json, sys
from pathlib import Path
sys.path.insert(0, {src!r})
from rsfix import CorrectionSettings
from rsfix.evaluate.pairs import evaluate_sequence, find_sequences
from rsfix.evaluate.quality import sharpness_kept
out = {{}}
for ds in sorted(p for p in Path({data!r}).iterdir() if p.is_dir()):
    res = [r for s in find_sequences(ds) for r in evaluate_sequence(s, {readouts!r}.get(ds.name, 1.0),
           CorrectionSettings("dense"), global_model=False, keep_images=True)]
    ref = "rs" if ds.name in {against!r} else "truth"
    out[ds.name] = [[r.psnr_dense, sharpness_kept(r.images["dense"], r.images[ref])] for r in res]
print(json.dumps(out))
"""


def _python(code: str) -> dict:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def decoded(path: Path) -> list[np.ndarray]:
    """Every frame of a video as 8-bit RGB."""
    import av

    with av.open(str(path)) as c:
        return [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]


def frame_scores(frames: list[np.ndarray], truths: list[np.ndarray]) -> tuple[float, float]:
    """Mean PSNR (inside a margin of 1/12 of each side) and mean sharpness kept against the truths."""
    from rsfix.evaluate.metrics import psnr
    from rsfix.evaluate.quality import sharpness_kept

    h, w = truths[0].shape[:2]
    mask = np.zeros((h, w), bool)
    mask[h // 12:-(h // 12), w // 12:-(w // 12)] = True
    m = (slice(h // 12, -(h // 12)), slice(w // 12, -(w // 12)))
    return (float(np.mean([psnr(f, t, mask=mask) for f, t in zip(frames, truths)])),
            float(np.mean([sharpness_kept(f[m], t[m]) for f, t in zip(frames, truths)])))


def compare_video(w: int, h: int, n: int, before: str, repeat: int, d: Path) -> None:
    import bench_dense as b

    scene = b.Scene(w, h, None, n)
    clip = d / f"dense_{w}x{h}_{n}.mp4"
    if not clip.exists():
        b.make_clip(clip, scene, n)
    srcs = {"before": before, "this": str(Path(__file__).resolve().parents[1] / "src")}
    runs: dict = {k: [] for k in srcs}
    for _ in range(repeat):
        for k, src in srcs.items():
            runs[k].append(_python(_RUN.format(src=src, clip=str(clip), out=str(d / f"out_{k}.mp4"),
                                               readout=b.READOUT)))
    print(f"\n{w}x{h}, {n} frames, the dense default end to end (alternating, {repeat} runs each):")
    for k, rs in runs.items():
        cpu = [r["cpu"] / r["frames"] * 1e3 for r in rs]
        fps = [r["frames"] / r["wall"] for r in rs]
        print(f"  {k:6s} CPU a frame {' '.join(f'{c:6.1f}' for c in cpu)} ms (median {np.median(cpu):6.1f}); "
              f"fps {' '.join(f'{f:5.2f}' for f in fps)}")
    outs = {k: decoded(d / f"out_{k}.mp4") for k in srcs}
    diff = [np.abs(a.astype(np.int16) - c) for a, c in zip(outs["before"], outs["this"])]
    print(f"  outputs: {np.mean([float((x > 0).mean()) for x in diff]):.4%} of the RGB values differ, "
          f"at most by {max(int(x.max()) for x in diff)}")
    truths = [scene.frame(i, truth=True) for i in range(n)]
    for k, frames in outs.items():
        p, s = frame_scores(frames, truths)
        print(f"  {k:6s} PSNR {p:.3f} dB, sharpness kept {s:.4f} (against the truths, every frame)")


def compare_pairs(data: str, before: str) -> None:
    srcs = {"before": before, "this": str(Path(__file__).resolve().parents[1] / "src")}
    res = {k: _python(_PAIRS.format(src=src, data=data, readouts=READOUTS, against=AGAINST_INPUT))
           for k, src in srcs.items()}
    print(f"\nshared pairs ({data}), the dense default: mean PSNR / sharpness kept")
    for ds in res["this"]:
        cells = []
        for k in srcs:
            v = np.array(res[k][ds])
            cells.append(f"{k} {v[:, 0].mean():.3f} dB / {v[:, 1].mean():.4f}")
        worst = np.max(np.abs(np.array(res["this"][ds]) - np.array(res["before"][ds])), axis=0)
        print(f"  {ds:8s} {'; '.join(cells)}; largest change of a pair {worst[0]:.4f} dB / {worst[1]:.4f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", required=True, metavar="SRC", help="the src folder of another checkout")
    ap.add_argument("--data", metavar="DIR", help="folder of datasets (e.g. ../shared/data/rs-pairs)")
    ap.add_argument("--video", default="1920x1080", metavar="WxH", help="clip size ('' for none)")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", metavar="DIR", help="keep the clip and the outputs in DIR")
    a = ap.parse_args()
    d = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="rsfix-compare-dense-"))
    d.mkdir(parents=True, exist_ok=True)
    if a.video:
        w, h = (int(v) for v in a.video.split("x"))
        compare_video(w, h, a.frames, a.before, a.repeat, d)
    if a.data:
        compare_pairs(a.data, a.before)


if __name__ == "__main__":
    main()
