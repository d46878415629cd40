"""``--motion-log``: every frame's motion as CSV or JSON (by the file's extension), written atomically."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from ..image.io import atomic_path
from ..path.bands import BANDS


def _flat(row: dict) -> dict:
    """A CSV row: the path's per-band shifts as columns ``band0_dx_px``, ``band0_dy_px``, ... (empty: no path)."""
    shifts = row.pop("band_shift_px")
    for k in range(BANDS):
        for c, name in enumerate(("dx", "dy")):
            row[f"band{k}_{name}_px"] = "" if shifts is None else shifts[k][c]
    return row


def write_motion_log(path: Path, motions, *, replace: bool = False) -> None:
    """Write :meth:`rsfix.video.temporal.FrameMotion.to_json` of each frame to ``path``."""
    rows = [m.to_json() for m in motions]
    with atomic_path(path, replace=replace) as tmp:
        if path.suffix.lower() == ".json":
            tmp.write_text(json.dumps({"frames": rows}, indent=1))
        else:
            rows = [_flat(r) for r in rows]
            with open(tmp, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["frame"])
                w.writeheader()
                w.writerows(rows)
