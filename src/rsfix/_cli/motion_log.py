"""``--motion-log``: every frame's motion as CSV or JSON (by the file's extension), written atomically."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from ..image.io import atomic_path


def write_motion_log(path: Path, motions, *, replace: bool = False) -> None:
    """Write :meth:`rsfix.video.temporal.FrameMotion.to_json` of each frame to ``path``."""
    rows = [m.to_json() for m in motions]
    with atomic_path(path, replace=replace) as tmp:
        if path.suffix.lower() == ".json":
            tmp.write_text(json.dumps({"frames": rows}, indent=1))
        else:
            with open(tmp, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["frame"])
                w.writeheader()
                w.writerows(rows)
