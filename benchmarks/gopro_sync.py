"""The product's sync of a GoPro file through its recorded stabilisation (issue #34): offset, match, the rolling shutter
left in the frames, and the time it takes beside a plain decode of the file.

``python benchmarks/gopro_sync.py ../shared/data/real-clips/gopro_max/max-heromode.mp4`` runs
:func:`rsfix.readout.measure.synchronise_gyro` with the file's embedded gyro and its CORI/IORI
(:mod:`rsfix.gyro.in_camera`), as ``rsfix correct`` does, then (``--profile``) the same frames with the readout fixed
at a few values, to show how the match falls towards the sensor's readout (the file's ``SROT``).  The reference is
``benchmarks/gopro_in_camera.py`` (the frames re-rendered with HyperSmooth undone, all 315 frames, 4.5 min): -17.61 ms
(+- 0.04), match 0.934, readout 0.008.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from rsfix.gyro.in_camera import recorded_orientation  # noqa: E402
from rsfix.gyro.read import embedded_gyro  # noqa: E402
from rsfix.gyro.sync import sync_window, synchronise  # noqa: E402
from rsfix.media.source import open_source  # noqa: E402
from rsfix.readout.measure import SYNC_FRAMES, synchronise_gyro  # noqa: E402

PROFILE = (0.0, 0.05, 0.1, 0.2, 0.3, 0.62)


def _decode_s(path: str) -> tuple[float, int, float]:
    """A plain decode of every frame (s), the frame count and rate."""
    t0 = time.perf_counter()
    with open_source(path) as src:
        n = sum(1 for _ in src.frames())
        rate = float(src.info.fps)
    return time.perf_counter() - t0, n, rate


def _profile(path: str, log, ic, n: int, rate: float) -> list[dict]:
    """The sync's window with the readout fixed at each of :data:`PROFILE`."""
    start = sync_window(log, np.arange(n) / rate, SYNC_FRAMES, ic)
    with open_source(path) as src:
        frames = [(f.time_s, f.luma) for f in itertools.islice(src.frames(), start, start + SYNC_FRAMES)]
    out = []
    for r in PROFILE:
        s = synchronise([f for _, f in frames], [t for t, _ in frames], log, in_camera=ic.from_frame(start),
                        readout_fraction=r)
        out.append({"readout": r, "offset_ms": s.offset_s and round(s.offset_s * 1e3, 2),
                    "match": s.match and round(s.match, 4), "residual_px": s.residual_px and round(s.residual_px, 4)})
    return [{"window_start": start}] + out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("video")
    ap.add_argument("--profile", action="store_true", help="also the match at fixed readouts")
    a = ap.parse_args(argv)
    decode, n, rate = _decode_s(a.video)
    t0, c0 = time.perf_counter(), time.process_time()
    log, ic = embedded_gyro(a.video), recorded_orientation(a.video)
    s = synchronise_gyro(a.video, log, in_camera=ic)
    doc = {k: v for k, v in s.to_json().items() if k not in ("bias_rad_s",)}
    res = {"frames": n, "decode_s": round(decode, 2), "sync_s": round(time.perf_counter() - t0, 2),
           "sync_cpu_s": round(time.process_time() - c0, 2), "sync": doc}
    if a.profile:
        res["fixed_readouts"] = _profile(a.video, log, ic, n, rate)
    print(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
