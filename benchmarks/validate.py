"""The fresh-case harness (issue #33): every feature on cases drawn at random on each run.

Run:  python benchmarks/validate.py [--cases 40] [--seed N] [--photos DIR] [--features a,b] [--json out.json]
      python benchmarks/validate.py --short            (CI's mode: fixed seeds, 3 cases a feature)
      python benchmarks/validate.py --feature motion_pair --case-seed 1234   (one case again)
      python benchmarks/validate.py --features approach_pair --seed N --dense-trajectory constant   (the same
                                    cases with the pairs' dense model along another trajectory, to compare)

Cases come from :mod:`rsfix.evaluate.harness` (content, motion 0-1/4 frame per frame, readout 0.2-1.0,
24-60 fps, shake in half the cases).  Prints per feature each measure's median and bad-tail percentile (p5
where higher is better, p95 where lower is) and the failures by class with the seeds that reproduce them.
``--photos`` adds photos (e.g. ``../shared/data/rs-pairs``: every PNG/JPEG below it) to the content.
The pair features (``pan_pair``, ``object_pair``, ``approach_pair``) score the global model, the dense model and
``--model auto`` (``gain_auto_db`` ...); ``auto_global`` is 1 where auto took one velocity for the pair.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from rsfix.evaluate.harness import FEATURES, features as feature_table, run, run_case, summarise
from rsfix.image.io import read_image
from rsfix.options import TRAJECTORIES


def _photos(folder: str | None, most: int = 12) -> list:
    if not folder:
        return []
    files = sorted(p for p in Path(folder).rglob("*") if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    step = max(1, len(files) // most)
    return [read_image(p) for p in files[::step][:most]]


def _print(doc: dict) -> None:
    for name, f in doc.items():
        print(f"\n{name}: {f['cases']} cases, {f['failed_share'] * 100:.0f} % failed")
        for m, s in f["measures"].items():
            tail = ", ".join(f"{k} {v:.3f}" for k, v in s.items() if k != "median")
            print(f"  {m:>15}: median {s['median']:.3f}, {tail}")
        for why, seeds in f["failures"].items():
            print(f"  failed ({len(seeds)}): {why}; seeds {seeds[:8]}{' ...' if len(seeds) > 8 else ''}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=40, help="cases a feature (default 40)")
    ap.add_argument("--seed", type=int, default=None, help="the run's seed (default: a new one, printed)")
    ap.add_argument("--photos", default=None, help="a folder of photos added to the content")
    ap.add_argument("--features", default=",".join(FEATURES), help=f"comma-separated, of {', '.join(FEATURES)}")
    ap.add_argument("--short", action="store_true", help="CI's mode: seed 0, 3 cases a feature, built-in content")
    ap.add_argument("--feature", default=None, help="with --case-seed: run one case and print it")
    ap.add_argument("--case-seed", type=int, default=None)
    ap.add_argument("--json", default=None, help="write every case and the summary here")
    ap.add_argument("--dense-trajectory", default="auto", choices=TRAJECTORIES,
                    help="the pair features' dense model and auto with this --trajectory (default auto, as rsfix "
                         "correct; constant: the default before, to compare on the same cases)")
    a = ap.parse_args(argv)
    photos = _photos(a.photos)
    table = feature_table(a.dense_trajectory)
    if a.feature is not None:
        r = run_case(a.feature, a.case_seed or 0, photos, table)
        print(json.dumps({"feature": r.feature, "seed": r.seed, "case": r.case, "measures": r.measures,
                          "failure": r.failure}, indent=1))
        return 0
    seed = 0 if a.short else (a.seed if a.seed is not None else int(time.time()) % 100000)
    cases = 3 if a.short else a.cases
    features = [f for f in a.features.split(",") if f]
    print(f"seed {seed}, {cases} cases a feature, {len(photos)} extra photos"
          + ("" if a.dense_trajectory == "auto" else f", the pairs' dense model with {a.dense_trajectory}"))
    t0 = time.perf_counter()
    results = run(features, cases, seed, photos,
                  progress=lambda r: print(".", end="", flush=True, file=sys.stderr), table=table)
    doc = summarise(results)
    print(f"\n({time.perf_counter() - t0:.0f} s)", end="")
    _print(doc)
    if a.json:
        Path(a.json).write_text(json.dumps({"seed": seed, "summary": doc, "cases": [
            {"feature": r.feature, "seed": r.seed, "case": r.case, "measures": r.measures, "failure": r.failure}
            for r in results]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
