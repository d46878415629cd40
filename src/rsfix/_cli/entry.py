"""The ``rsfix`` command's entry point: light to import, so Ctrl-C while the libraries load ends quietly."""

from __future__ import annotations

import sys


def main() -> int:
    try:
        from .main import main as run  # numpy, OpenCV and PyAV load here
    except KeyboardInterrupt:
        print("rsfix: interrupted while starting", file=sys.stderr)
        return 130
    return run()
