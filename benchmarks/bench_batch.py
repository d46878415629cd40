"""Batch benchmark (issue #15): 8 short 640x480 clips, `rsfix batch` with 2 workers against one process
correcting them one after another.

Run:  python benchmarks/bench_batch.py [--clips 8] [--frames 60] [--keep DIR]

Both run the default correction: one after another as `rsfix correct` processes (OpenCV's and the
encoder's own threads), and as `rsfix batch` on a local Dask cluster of 2 single-threaded workers
(cluster start-up included).  Prints both times and the speed-up (expect close to 2x on 2
cores).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import bench_video  # noqa: E402  (the clip maker)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", type=int, default=8)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--keep", metavar="DIR")
    a = ap.parse_args()
    d = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="rsfix-batch-"))
    src = d / f"clips{a.frames}"
    src.mkdir(parents=True, exist_ok=True)
    first = src / "c00.mp4"
    if not first.exists():
        bench_video.make_clip(first, 640, 480, a.frames)
    for k in range(1, a.clips):
        if not (src / f"c{k:02d}.mp4").exists():
            (src / f"c{k:02d}.mp4").write_bytes(first.read_bytes())
    common = ["--readout-fraction", "0.9", "--quiet", "--force"]
    (d / "seq").mkdir(exist_ok=True)
    t0 = time.perf_counter()
    for k in range(a.clips):  # one process per clip, as a shell loop would run them
        subprocess.run([sys.executable, "-m", "rsfix", "correct", str(src / f"c{k:02d}.mp4"), "-o",
                        str(d / "seq" / f"c{k:02d}.mp4"), *common], check=True)
    t_seq = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "rsfix", "batch", str(src), "-o", str(d / "batch"), "--workers", "2",
                        *common])
    t_batch = time.perf_counter() - t0
    print(f"{a.clips} clips of {a.frames} frames, 640x480: one after another {t_seq:.1f} s, rsfix batch --workers 2 "
          f"{t_batch:.1f} s (exit {r.returncode}): {t_seq / t_batch:.2f}x")


if __name__ == "__main__":
    main()
