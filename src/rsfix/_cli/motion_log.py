"""``--motion-log``: every frame's motion as CSV or JSON (by the file's extension), written atomically."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..image.outputs import atomic_path
from ..path.bands import BANDS

__all__ = ["UNITS", "write_motion_log", "gyro_turns"]


def _flat(row: dict) -> dict:
    """A CSV row: the path's per-band shifts as columns ``band0_dx_px``, ``band0_dy_px``, ... (empty: no path);
    the gyro's turn as ``gyro_turn_x_rad``, ... (where there is a synchronised gyro)."""
    if "gyro_turn_rad" in row:
        turn = row.pop("gyro_turn_rad")
        for c, name in enumerate("xyz"):
            row[f"gyro_turn_{name}_rad"] = "" if turn is None else turn[c]
    shifts = row.pop("band_shift_px")
    for k in range(BANDS):
        for c, name in enumerate(("dx", "dy")):
            row[f"band{k}_{name}_px"] = "" if shifts is None else shifts[k][c]
    return row


#: What the columns mean (the JSON log carries it; ``docs/conventions.md`` has the conventions).
UNITS = {"time_s": "the frame's presentation time, s",
         "dx_px, dy_px": "the content's displacement from this frame to the next, px (empty: not measured or dropped)",
         "vx_px_s, vy_px_s": "the velocity the frame was corrected with, px/s of the scan-oriented frame (empty: "
                             "no reliable motion, the frame was left as it was)",
         "ax_px_s2, ay_px_s2": "its change, px/s per second (0: not measured, e.g. at the ends of a shot)",
         "roll_deg_s, focal_px": "the camera's roll rate and the focal length the rotation field used",
         "band_spread_px, path_residual_px": "the sub-frame path's criterion (trajectory auto/path)",
         "bandK_dx_px, bandK_dy_px / band_shift_px": "the path's shift of band K's centre row from the anchor, px",
         "camera_*_px, smoothed_*_px": "stabilisation: the measured and smoothed camera path, px",
         "camera_roll_deg, smoothed_roll_deg": "stabilisation of a rolling camera: the measured and smoothed roll",
         "zoom": "zoom dynamic: the frame's zoom about the centre (empty: the clip's fixed zoom)",
         "model": "what corrected the frame: constant, accelerating, rotation, path, dense (constant), "
                  "dense-accelerating, dense-rigid, none (--model auto: constant or accelerating where one velocity "
                  "fit the frame's flow, dense-* where it did not)",
         "flow_unreliable": "the dense model: the share of pixels whose flow failed the checks, filled from "
                            "reliable surroundings (empty: no flow)",
         "gyro_turn_x_rad, ... / gyro_turn_rad": "a synchronised gyro's turn from this frame's first row to the "
                                                 "next's, rad about the camera's x right, y down, z forward (of the "
                                                 "scan-oriented frame), less its bias (empty: no gyro there)"}


def gyro_turns(log, sync, motions, frame_times=None) -> np.ndarray | None:
    """The turn each frame's motion-log row carries (:func:`rsfix.gyro.sync.frame_turns`; None without a
    synchronised gyro), the frames placed as they were synchronised: at ``frame_times`` (``--frame-times``, on the
    log's clock), or their own times."""
    if log is None or sync is None or not sync.synced:
        return None
    from ..gyro.sync import frame_turns

    times = [m.time_s for m in motions] if frame_times is None else frame_times[:len(motions)]
    return frame_turns(log, sync, times)


def write_motion_log(path: Path, motions, *, replace: bool = False, about: dict | None = None,
                     gyro_turns=None) -> None:
    """Write :meth:`rsfix.video.temporal.FrameMotion.to_json` of each frame to ``path``; the JSON form also
    holds ``about`` (the clip's frame rate, readout, ...) and :data:`UNITS`.  ``gyro_turns``: (N, 3) rad, a
    synchronised gyro's turn from each frame to the next (:func:`gyro_turns`), beside the vision estimate."""
    rows = [m.to_json() for m in motions]
    if gyro_turns is not None:
        for k, row in enumerate(rows):
            turn = gyro_turns[k] if k < len(gyro_turns) else None
            row["gyro_turn_rad"] = None if turn is None or not np.isfinite(turn).all() else \
                [round(float(v), 7) for v in turn]
    with atomic_path(path, replace=replace) as tmp:
        if path.suffix.lower() == ".json":
            tmp.write_text(json.dumps({**(about or {}), "units": UNITS, "frames": rows}, indent=1))
        else:
            rows = [_flat(r) for r in rows]
            with open(tmp, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["frame"])
                w.writeheader()
                w.writerows(rows)
