"""Exceptions raised by rsfix.

Every error that a user can cause (bad file, bad timing, bad option) is an
:class:`RsfixError`; its message names the problem and, where there is one,
the fix.  The CLI prints it on one line and exits non-zero.
"""

from __future__ import annotations

__all__ = ["RsfixError", "InputError", "TimingError", "NoReliableMotion"]


class RsfixError(ValueError):
    """Base class of all user-facing rsfix errors."""


class InputError(RsfixError):
    """An input file or array cannot be used (unreadable, wrong size, ...)."""


class TimingError(RsfixError):
    """Sensor timing values are impossible (NaN, negative, b*F >= 1, ...)."""


class NoReliableMotion(RsfixError):
    """No template window gave a reliable motion vector (flat or inconsistent frames); ``reason`` says why."""

    def __init__(self, message: str, reason: str = ""):
        super().__init__(message)
        self.reason = reason
