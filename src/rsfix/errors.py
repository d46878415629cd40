"""Exceptions raised by rsfix.

Every error that a user can cause (bad file, bad timing, bad option) is an
:class:`RsfixError`; its message names the problem and, where there is one,
the fix.  The CLI prints it on one line and exits non-zero.

An error carries the parameter it is about (``param``: a keyword or settings
field such as ``"readout_ms"``, or None), and its message names parameters as
fields, so that each front end spells them its own way without reading the
text: ``{fps}`` is a parameter, ``{model=dense}`` a value to give one, and
``{set}`` the verb that asks for it.  ``str(error)`` spells them as the library
does (``fps``, ``model='dense'``, ``set``); :meth:`RsfixError.spelled` as a
front end does (the CLI: ``--fps``, ``--model dense``, ``add``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Callable

__all__ = ["RsfixError", "InputError", "TimingError", "NoReliableMotion", "Spelling", "LIBRARY_SPELLING"]

#: A field of a message: ``{set}``, ``{name}`` or ``{name=value}`` (a lower-case identifier; other braces are text).
_FIELD = re.compile(r"\{([a-z][a-z0-9_]*)(?:=([^{}]+))?\}")


def _keyword_value(name: str, value: str) -> str:
    return f"{name}={value!r}"


@dataclass(frozen=True)
class Spelling:
    """How a front end spells the parameters a message names.

    ``name`` spells a parameter (``fps``), ``value`` a value given to one (``model``, ``"dense"``) and ``verb`` is
    what one does to give it (a keyword is set, an option added).
    """

    name: Callable[[str], str] = str
    value: Callable[[str, str], str] = _keyword_value
    verb: str = "set"


#: The library's own spelling: the keywords as Python takes them.
LIBRARY_SPELLING = Spelling()


def _spell(template: str, spelling: Spelling) -> str:
    def field(m: re.Match) -> str:
        name, value = m.group(1), m.group(2)
        if value is not None:
            return spelling.value(name, value)
        return spelling.verb if name == "set" else spelling.name(name)

    return _FIELD.sub(field, template)


class RsfixError(ValueError):
    """Base class of all user-facing rsfix errors; ``param`` names the parameter the error is about (or None)."""

    def __init__(self, message: str, param: str | None = None):
        self.template = message
        self.param = param
        super().__init__(_spell(message, LIBRARY_SPELLING))

    def spelled(self, spelling: Spelling) -> str:
        """The message with its parameters spelled as ``spelling`` says (``str(error)``: the library's words)."""
        return _spell(self.template, spelling)

    def __reduce__(self):  # pickled whole (a worker's error): the template and param, not the spelled message only
        return self.__class__, (self.template,), self.__dict__.copy()


class InputError(RsfixError):
    """An input file or array cannot be used (unreadable, wrong size, ...)."""


class TimingError(RsfixError):
    """Sensor timing values are impossible (NaN, negative, b*F >= 1, ...)."""


class NoReliableMotion(RsfixError):
    """No template window gave a reliable motion vector (flat or inconsistent frames); ``reason`` says why."""

    def __init__(self, message: str, reason: str = "", param: str | None = None):
        super().__init__(message, param)
        self.reason = reason
