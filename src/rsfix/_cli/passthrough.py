"""``rsfix correct`` on a clip whose camera removed the rolling shutter itself: the frames passed through unchanged.

Where the gyro, synchronised through the camera's recorded stabilisation (GoPro HyperSmooth's CORI/IORI:
:mod:`rsfix.gyro.in_camera`), finds no rolling shutter left in the frames
(:attr:`rsfix.gyro.sync.GyroSync.rolling_shutter_removed`) and no flag gives a readout, there is nothing for a
per-row correction to undo: a correction with the sensor's readout (the file's ``SROT``) would add skew.  The input
is then copied to OUTPUT as it is (every stream, nothing decoded or encoded), and stderr says so with the override:
a readout given (``--readout-ms``, ``--readout-fraction``, ...) corrects the frames with it; ``--no-gyro`` leaves
the gyro out (the correction then runs with the file's readout, as without a gyro).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..image.outputs import atomic_path, check_output
from ..options import CorrectionSettings
from .camera import TIMING_FLAGS

__all__ = ["VideoPassedThrough", "passes_through", "pass_through", "OVERRIDE"]

#: How to have such a clip corrected anyway (said with every refusal and note).
OVERRIDE = ("give the readout (--readout-ms MS or --readout-fraction R) to correct it with that anyway, or --no-gyro "
            "to correct it with the file's readout")


def removed_said(sync) -> str:
    """What the sync found: the readout left in the frames, with its uncertainty."""
    return (f"the camera removed the rolling shutter itself: synchronised through its recorded stabilisation "
            f"({sync.in_camera}), the gyro finds {sync.readout_fraction:.3f} of the frame period "
            f"(+- {sync.readout_sigma:.3f}) left in the frames")


def passes_through(args: argparse.Namespace, sync, live: bool) -> bool:
    """Whether the clip is passed through: the rolling shutter removed by the camera, and no readout given."""
    return (sync is not None and bool(sync.in_camera) and sync.rolling_shutter_removed and not live
            and not any(getattr(args, k, None) is not None for k in TIMING_FLAGS))


def _refuse(args: argparse.Namespace, settings: CorrectionSettings, sync) -> None:
    """Refuse what a copy of the input cannot do."""
    asked = [flag for flag, on in (("--stabilize", settings.stabilize is not None),
                                   ("--zoom", settings.zoom != 1.0), ("--report", bool(args.report)),
                                   ("--motion-log", args.motion_log is not None), ("--velocity", args.velocity is not None),
                                   ("--frames", getattr(args, "frames", None) is not None),
                                   ("--duration", getattr(args, "duration", None) is not None)) if on]
    if Path(args.output).suffix.lower() != Path(args.input).suffix.lower():
        asked.append(f"an output of another container ({Path(args.output).suffix or 'none'})")
    if asked:
        raise InputError(f"{removed_said(sync)}, so rsfix leaves its frames as they are (a copy of the file), which "
                         f"{', '.join(asked)} cannot be: leave {'it' if len(asked) == 1 else 'them'} out, or "
                         f"{OVERRIDE}")


@dataclass(frozen=True)
class VideoPassedThrough:
    """A clip passed through unchanged (module docstring): ``rsfix correct``'s result for it.  ``seconds``: the whole
    command's (the gyro's sync included), ``copy_seconds`` the copy's; ``readout_ms``: the rolling shutter the gyro
    finds left in the frames (nothing was corrected with it)."""

    source: str
    output: str
    frames: int
    seconds: float
    gyro: dict
    reason: str
    in_camera_stabilisation: bool | None = True
    copy_seconds: float = 0.0
    readout_ms: float | None = None

    readout_source = "gyro"

    def to_json(self) -> dict:
        """The ``--json`` document: the frames, unchanged, and the gyro block that says why."""
        return {"frames": self.frames, "seconds": self.seconds, "copy_seconds": self.copy_seconds,
                "passed_through": True, "uncorrected_frames": self.frames,
                "frames_by_model": {"unchanged": self.frames}, "readout_ms": self.readout_ms,
                "readout_source": self.readout_source, "readout_detail": self.reason,
                "in_camera_stabilisation": self.in_camera_stabilisation, "gyro": self.gyro}

    def lines(self) -> list[str]:
        return [f"passed {self.frames} frames through unchanged (the file copied: every stream, nothing re-encoded, "
                f"in {self.copy_seconds:.1f} s; {self.seconds:.1f} s with the gyro's sync): {self.reason}; {OVERRIDE}",
                f"wrote {self.output}"]

    def warnings(self) -> list[str]:
        return []


def pass_through(args: argparse.Namespace, settings: CorrectionSettings, info, sync, gyro: dict,
                 started: float) -> VideoPassedThrough:
    """Copy INPUT to OUTPUT unchanged (after refusing what a copy cannot do), saying why on stderr; ``started``: the
    command's ``time.perf_counter()`` at its start."""
    _refuse(args, settings, sync)
    check_output(args.output, [args.input], force=args.force)
    reason = f"{removed_said(sync)}: nothing for a per-row correction to undo"
    if args.json:  # without --json the result's own lines say it (once)
        print(f"rsfix: {reason}; the frames are passed through unchanged (the file copied: every stream, nothing "
              f"re-encoded); {OVERRIDE}", file=sys.stderr)
    start = time.perf_counter()
    with atomic_path(args.output, replace=args.force) as tmp:
        shutil.copyfile(args.input, tmp)
    end = time.perf_counter()
    left_ms = None if sync.readout_fraction is None or not info.fps else sync.readout_fraction / info.fps * 1e3
    return VideoPassedThrough(str(args.input), str(args.output), int(info.frames or 0), end - started, gyro, reason,
                              copy_seconds=end - start, readout_ms=left_ms)
