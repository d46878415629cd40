"""The library's parameters as the command line spells them: one table, and the library's errors worded with it.

A library error names its parameters as fields (:mod:`rsfix.errors`); the CLI spells each field by this table
(``fps`` -> ``--fps``, ``model=dense`` -> ``--model dense``), never by reading the message's text.
"""

from __future__ import annotations

from ..errors import NoReliableMotion, RsfixError, Spelling

__all__ = ["FLAGS", "flag", "worded"]

#: Library parameter (a keyword or settings field) -> the option of the command line that gives it.
FLAGS = {
    "blank_ms": "--blank-ms",
    "force": "--force",
    "fps": "--fps",
    "frame_times": "--frame-times",
    "gyro": "--gyro",
    "gyro_log": "--gyro-log",
    "hfov_deg": "--fov",
    "horizon_lock": "--horizon-lock",
    "imu_axes": "--imu-axes",
    "lens": "--lens",
    "model": "--model",
    "pixel_clock_hz": "--pixel-clock",
    "preview": "--preview",
    "readout_fraction": "--readout-fraction",
    "readout_ms": "--readout-ms",
    "stabilize_path": "--stabilize-path",
    "trajectory": "--trajectory",
    "velocity": "--velocity",
}


def flag(param: str) -> str:
    """The option that gives ``param`` (the parameter's own name where the command line has none)."""
    return FLAGS.get(param, param)


#: Parameters as options: ``--fps``, a value as ``--model dense``; one adds an option.
CLI_SPELLING = Spelling(name=flag, value=lambda param, value: f"{flag(param)} {value}", verb="add")

#: What else a command can do when there is no reliable motion on what a parameter gave (said after the message).
_NO_MOTION_HINTS = {"preview": "the dense model does not need it: --model dense; or give --velocity VX,VY"}


def worded(error: RsfixError) -> str:
    """``error``'s message in the command line's words, with a hint where one helps."""
    message = error.spelled(CLI_SPELLING)
    hint = _NO_MOTION_HINTS.get(error.param) if isinstance(error, NoReliableMotion) else None
    return f"{message} ({hint})" if hint else message
