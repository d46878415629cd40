"""Outputs in progress: checked before any work, written to a temporary path beside the target and moved onto it when complete, removed on a signal; never over an input."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import InputError

__all__ = ["check_output", "default_mode", "finished_outputs", "mark_finished", "remove_partial_outputs", "atomic_path"]


def check_output(output: str | os.PathLike, inputs=(), *, force: bool = False, outputs=()) -> Path:
    """Refuse an output that is one of the inputs or of the other ``outputs``, that exists (unless
    ``force``), or whose folder is missing or cannot be written to."""
    out = Path(output)
    for others, what in ((inputs, "the input file"), (outputs, "another output of this command")):
        for i in others:
            if i is None:
                continue
            ip = Path(i)
            if out.resolve() == ip.resolve() or (out.exists() and ip.exists() and os.path.samefile(out, ip)):
                raise InputError(f"output {out} is {what} ({ip}): choose another output path")
    if out.is_dir():
        raise InputError(f"output {out} is a folder: give a file name")
    if out.exists() and not force:
        raise InputError(f"output {out} already exists: choose another name or allow replacing it ({{force}})",
                         param="force")
    if not out.parent.exists():
        raise InputError(f"output folder {out.parent} does not exist: create it first")
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise InputError(f"output folder {out.parent} cannot be written to (permission denied): choose another")
    return out


def default_mode(base: int = 0o666) -> int:
    """``base`` less the process umask: the mode ``open()`` would give a new file (0o777 for folders)."""
    mask = os.umask(0)
    os.umask(mask)
    return base & ~mask


#: Temporary files of :class:`atomic_path` not yet moved or removed (:func:`remove_partial_outputs`).
_LIVE: set = set()


#: Every output moved into place in this process, in order (:func:`finished_outputs`).
_FINISHED: list = []


def finished_outputs() -> list[Path]:
    """The outputs moved into place so far in this process, in order (the CLI names them when a signal ends a
    command after some were finished)."""
    return list(_FINISHED)


def mark_finished(path: str | os.PathLike) -> None:
    """Record an output moved into place by other means than :class:`atomic_path` (a folder of frames)."""
    _FINISHED.append(Path(path))


def remove_partial_outputs() -> None:
    """Remove every temporary output still open: for a signal that lands between a temporary file's creation
    and the code that would clean it up (the CLI calls this when Ctrl-C or SIGTERM ends a command)."""
    import threading

    for t in threading.enumerate():  # an encoder thread still writing would make the file again
        if t.name.startswith("rsfix-") and t is not threading.current_thread():
            try:
                t.join(timeout=2.0)
            except RuntimeError:  # still starting (a signal cut its start short): it has no file yet
                pass
    for p in list(_LIVE):
        try:
            p.unlink()
        except OSError:
            pass
        _LIVE.discard(p)


class atomic_path:
    """Context manager giving a temporary path beside ``target``; moved onto it on success.

    On an exception (Ctrl-C and SIGTERM included) the temporary file is removed, so no partial
    output is ever left.  The final move refuses to replace a file that appeared at ``target``
    meanwhile (another process, another output of the same run) unless ``replace``: it links the
    temporary file to the target name, which fails when that name exists.
    """

    def __init__(self, target: str | os.PathLike, *, replace: bool = False):
        self.target = Path(target)
        self.replace = replace

    def __enter__(self) -> Path:
        self.existed = not self.replace and self.target.exists()  # before: the caller's to decide, not a race
        stem = self.target.stem if self.target.stem.isascii() else "rsfix"  # encoders take ASCII names best
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".part{self.target.suffix}",
                                       dir=str(self.target.parent))
        except OSError as e:
            raise InputError(f"cannot write in {self.target.parent}: {e.strerror or e}") from None
        _LIVE.add(Path(tmp))
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def _finish(self) -> None:
        try:
            self._move()
            _FINISHED.append(self.target)
        except InputError:
            raise
        except OSError as e:
            raise InputError(f"cannot write {self.target}: {e.strerror or e}") from None

    def _move(self) -> None:
        # mkstemp creates the file private (0600); the output gets the usual mode for new files
        os.chmod(self.tmp, default_mode(0o666))
        if self.replace:
            os.replace(self.tmp, self.target)
            return
        try:
            os.link(self.tmp, self.target)
        except FileExistsError:
            raise self._exists() from None
        except OSError:  # no hard links here (some network or FAT file systems): check, then move
            if self.target.exists():
                raise self._exists() from None
            os.replace(self.tmp, self.target)
            return
        self.tmp.unlink()

    def _exists(self) -> InputError:
        if self.existed:
            return InputError(f"{self.target} exists and was left as it is: choose another name, or replace it "
                              "(--force on the command line, replace=True in the library)")
        return InputError(f"{self.target} appeared while rsfix was writing it (another program or run?): it was "
                          "left as it is; choose another name or pass --force")

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            if exc_type is None:
                self._finish()
        finally:
            try:
                self.tmp.unlink()
            except FileNotFoundError:
                pass
            _LIVE.discard(self.tmp)
        return False
