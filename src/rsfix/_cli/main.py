"""``rsfix`` command line: the top-level parser built from the commands' own (one module each), the chosen
command run, and its errors and signals reported."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import threading

from .. import __version__
from ..errors import RsfixError
from ..image.outputs import finished_outputs, remove_partial_outputs
from . import batch, bench, cameras, correct, demo, eval, motion, readout, simulate
from .args import fix_negative_values
from .flags import worded

#: The commands, in the order ``rsfix --help`` lists them: each module's ``add_parser(sub)`` adds its parser.
COMMANDS = (motion, correct, batch, simulate, demo, bench, eval, cameras, readout)

DESCRIPTION = """\
Remove rolling-shutter distortion (skew and stretch from a CMOS sensor's row-by-row
readout) from photos and video. Motion is measured with the paper's detector (16
template windows, Lucas-Kanade, PMVselect) and removed with an exact affine model
(--model global), or per pixel from optical flow (--model dense, for real footage).

Conventions: x right, y down, pixels; motion (dx, dy) means content at (x, y) in the
first frame is at (x + dx, y + dy) in the second; velocity is in pixels per second.
"""

EPILOG = """\
examples:
  rsfix demo                                  simulate, detect and correct the sample photo
  rsfix motion prev.png curr.png --json       measure global and per-window motion
  rsfix correct shot.png -o fixed.png --preview prev.png curr.png --fps 30 --readout-fraction 0.9
  rsfix correct shot.png -o fixed.png --velocity -12.5,3 --readout-ms 30
  rsfix correct clip.mp4 -o fixed.mp4 --readout-fraction 0.9 --model dense --zoom 1.05
  rsfix correct drive.mp4 -o fixed.mp4 --readout-ms 28 --model dense --trajectory rigid+accelerating --fov 70
  rsfix simulate photo.png -o rs_%02d.png --velocity 300,0 --fps 30 --readout-ms 30
  rsfix bench paper --plot fig9.png           the paper's Table I / Fig. 9 on exact simulation
  rsfix eval ../shared/data/rs-pairs/fastec --readout-fraction 1.0 --sheet sheet.png
  rsfix cameras gopro hero5                   readout times and fields of view of a camera's modes
  rsfix correct clip.mp4 -o fixed.mp4 --camera "sony a7s iii"
"""


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line, with where to read more (not the whole usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rsfix", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"rsfix {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def threading_main() -> bool:
    """Signal handlers can be installed only from the main thread."""
    return threading.current_thread() is threading.main_thread()


class Terminated(BaseException):
    """SIGTERM (``kill``, ``timeout``): unwinds like Ctrl-C, so partial outputs are removed."""


def _terminate(signum, frame):
    raise Terminated()


def _signal_behind(e: BaseException) -> BaseException | None:
    """The Ctrl-C or SIGTERM behind an exception: a signal that lands while Python builds a class (a lazy import)
    comes out wrapped in a RuntimeError (``Error calling __set_name__``)."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, (Terminated, KeyboardInterrupt)):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _unfinished(done_before: int) -> str:
    """What a signal left: nothing, or the outputs this command had finished before it."""
    done = [p for p in finished_outputs()[done_before:] if p.exists()]  # a sequence's frames in its removed folder
    if not done:
        return "no output was written"
    return f"finished before it: {', '.join(map(str, done))}; the outputs not finished were not written"


def _stopped(command: str, signal_error: BaseException, done_before: int) -> int:
    """Ctrl-C (exit 130) or SIGTERM (exit 143): partial outputs removed, what was finished named."""
    remove_partial_outputs()
    if isinstance(signal_error, Terminated):
        print(f"rsfix {command}: terminated; {_unfinished(done_before)}", file=sys.stderr)
        return 143
    print(f"rsfix {command}: interrupted; {_unfinished(done_before)}", file=sys.stderr)
    return 130


def _printable_paths() -> None:
    """A file name whose bytes are not UTF-8 (Python carries them as lone surrogates) printed as its bytes on
    stdout and escaped on stderr, where a strict stream (a UTF-8 locale outside Python's UTF-8 mode) would
    raise after the work was done."""
    for stream, errors in ((sys.stdout, "surrogateescape"), (sys.stderr, "backslashreplace")):
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            stream.reconfigure(errors=errors)


def main(argv: list[str] | None = None) -> int:
    import signal

    before = signal.signal(signal.SIGTERM, _terminate) if threading_main() else None
    try:
        return _main(argv)
    finally:  # a caller's own handler back (main() called inside another program, or a test runner)
        if before is not None:
            signal.signal(signal.SIGTERM, before)


def _main(argv: list[str] | None) -> int:
    _printable_paths()
    argv = fix_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # said by the command's own parser, which names its own --help
        sub = getattr(args, "command", None)
        chosen = parser._subparsers._group_actions[0].choices.get(sub) if sub and parser._subparsers else None
        (chosen or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    args.command_line = "rsfix " + " ".join(shlex.quote(a) for a in argv)  # for reports
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    done_before = len(finished_outputs())
    try:
        return int(args.func(args) or 0)
    except RsfixError as e:
        print(f"rsfix {args.command}: error: {worded(e)}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (rsfix cameras | head): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:  # the file system refused (a path through a file, a full disk, ...): not an rsfix bug
        where = f": {e.filename}" if e.filename else ""
        print(f"rsfix {args.command}: error: {e.strerror or e}{where}", file=sys.stderr)
        return 1
    except (Terminated, KeyboardInterrupt) as e:
        return _stopped(args.command, e, done_before)
    except Exception as e:  # an rsfix bug, not a user error: one line, traceback on request
        if _signal_behind(e) is not None:
            return _stopped(args.command, _signal_behind(e), done_before)
        if os.environ.get("RSFIX_DEBUG"):
            raise
        print(f"rsfix {args.command}: internal error: {type(e).__name__}: {e} "
              "(set RSFIX_DEBUG=1 for a traceback, and please report it)", file=sys.stderr)
        return 3
