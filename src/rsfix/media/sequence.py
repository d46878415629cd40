"""Image sequences: a folder or printf pattern of frames read (SequenceSource) and written atomically (SequenceWriter)."""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import InputError
from ..image.frame import RgbFrame
from ..image.io import read_image, write_image
from ..image.outputs import default_mode, mark_finished
from .probe import IMAGE_EXTS, VideoInfo, is_pattern, is_sequence

__all__ = ["SequenceSource", "check_sequence_output", "SequenceWriter"]


def _pattern_regex(name: str) -> re.Pattern:
    """A printf pattern's file name (``frame_%04d.png``) as a regular expression with the number as a group."""
    m = re.search(r"%0?(\d*)d", name)
    width = m.group(1)
    number = r"(\d+)" if not width else rf"(\d{{{width},}})"
    return re.compile(re.escape(name[:m.start()]) + number + re.escape(name[m.end():]) + "$")


def _sequence_files(spec: str) -> list[Path]:
    """The image files of a folder (by name) or a printf pattern (by number)."""
    if Path(spec).is_dir():
        return sorted(p for p in Path(spec).iterdir() if p.suffix.lower() in IMAGE_EXTS)
    return _pattern_files(spec)


def _pattern_files(spec: str) -> list[Path]:
    """The files of a printf pattern, in the order of their numbers, from the first one found on (no gaps)."""
    folder, name = Path(spec).parent, Path(spec).name
    if not folder.is_dir():
        return []
    rx = _pattern_regex(name)
    numbered = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := rx.match(p.name)))
    out = []
    for k, (n, p) in enumerate(numbered):
        if k and n != numbered[k - 1][0] + 1:
            break  # a gap ends the sequence
        out.append(p)
    return out


class SequenceSource:
    """Frames from a folder of images (sorted by name) or a printf pattern."""

    def __init__(self, spec: str | os.PathLike, fps: float | None):
        s = str(spec)
        files = _sequence_files(s)
        if not files:
            raise InputError(f"{s}: no image files found (a folder of images or a pattern like frames/%05d.png)")
        if fps is None:
            raise InputError(f"{s}: an image sequence does not say its frame rate: give {{fps}}", param="fps")
        self.files = files
        first = read_image(files[0])
        self.info = VideoInfo(first.shape[1], first.shape[0], float(fps), len(files), None)
        #: Bits per sample of the first image: 8, 16 (16-bit PNG / TIFF) or 32 (float, e.g. OpenEXR).
        self.bit_depth = 32 if first.dtype.kind == "f" else 8 * first.dtype.itemsize
        alpha = first.ndim == 3 and first.shape[2] == 4
        #: What a video writer is given (:func:`rsfix.image.frame.rgb_to_planar16`) where that is not 8-bit 4:2:0
        kind = "" if first.dtype == np.uint8 else "f32" if first.dtype.kind == "f" else "16"
        self.input_pix_fmt = f"gbr{'a' if alpha else ''}p{kind}le" if kind else ""

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def frames(self, on_packet=None) -> Iterator[RgbFrame]:
        shape = None
        for i, f in enumerate(self.files):
            img = read_image(f)
            if shape is None:
                shape = img.shape
            elif img.shape != shape:
                def what(sh):
                    return f"{sh[1]}x{sh[0]}" + (f" with {sh[2]} channels" if len(sh) == 3 else " gray")
                raise InputError(f"{f}: {what(img.shape)} differs from the first frame's {what(shape)} (a folder "
                                 "of other images? give a pattern such as frames/rs_%d.png)")
            yield RgbFrame(img, i / self.info.fps, i, f.name)


def _sequence_target(spec: str) -> tuple[Path, str]:
    """A sequence output's folder and file-name pattern (a bare folder gets ``%06d.png``; float frames are written
    as ``%06d.exr`` there, :meth:`SequenceWriter.write`)."""
    if is_pattern(spec):
        return Path(spec).parent, Path(spec).name
    return Path(spec), "%06d.png"


def check_sequence_output(spec: str | os.PathLike, inputs=()) -> None:
    """Refuse, even where replacing is allowed, a sequence output (folder or pattern) whose frames would replace or
    remove an input's: the input frames' own folder, or a pattern that names an input file."""
    spec = str(spec)
    folder, pattern = _sequence_target(spec)
    if not folder.is_dir():
        return
    here, rx, bare = folder.resolve(), _pattern_regex(pattern), not is_pattern(spec)
    for i in (str(i) for i in inputs if i is not None):
        files = _sequence_files(i) if is_sequence(i) else [Path(i)]
        mine = [f for f in files if f.parent.resolve() == here and (bare or rx.match(f.name))]
        if mine:
            raise InputError(f"output {spec} would replace or remove the input frames ({mine[0]}): choose another "
                             "folder or pattern")


def _check_pattern(pattern: str) -> None:
    """Refuse a file-name pattern that does not number the frames (``rs_%02d.png`` does)."""
    try:
        names = {pattern % 0, pattern % 1}
    except (TypeError, ValueError):
        raise InputError(f"output pattern {pattern!r} needs one printf field for the frame number, e.g. rs_%02d.png") \
            from None
    if len(names) == 1:
        raise InputError(f"output pattern {pattern!r} gives the same name to every frame: add a field like %02d")


class SequenceWriter:
    """Write frames as images into a new folder or printf pattern, renamed into place at the end.

    ``parents``: make the missing folders above the target (removed again, if left empty, when the writing fails).
    """

    def __init__(self, spec: str | os.PathLike, *, force: bool = False, parents: bool = False):
        s = str(spec)
        self.final_dir, self.pattern = _sequence_target(s)
        self.bare = not is_pattern(s)  # the format follows the frames (float: OpenEXR)
        if not self.bare:
            _check_pattern(self.pattern)
        self.made = [d for d in self.final_dir.parents if not d.exists()] if parents else []  # deepest first
        if not self.final_dir.parent.exists() and not parents:
            raise InputError(f"folder {self.final_dir.parent} does not exist: create it first")
        self.final_dir.parent.mkdir(parents=True, exist_ok=True)
        self.existing = self.final_dir.exists()
        if self.existing and not force:
            # a pattern may share its folder with other files, not with its own frames; a bare folder must be empty
            rx = _pattern_regex(self.pattern)
            clash = any(f.name if self.bare else rx.match(f.name) for f in self.final_dir.iterdir())
            if clash:
                raise InputError(f"{self.final_dir} already holds frames: choose another output or allow "
                                 "replacing it ({force})", param="force")
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.final_dir.name}.", suffix=".part",
                                         dir=str(self.final_dir.parent)))
        self.count = 0
        self.padded = False
        self.skipped: list[str] = []

    def copy_packet(self, packet) -> None:  # pragma: no cover - sequences have no other streams
        pass

    def write(self, frame) -> None:
        img = frame.image if isinstance(frame, RgbFrame) else frame.to_rgb()
        if self.bare and self.count == 0 and img.dtype.kind == "f":
            self.pattern = "%06d.exr"  # float frames (HDR: values above 1) would be clipped in PNG
        write_image(self.tmp / (self.pattern % self.count), img)
        self.count += 1

    def close(self, ok: bool = True) -> None:
        if not ok:
            shutil.rmtree(self.tmp, ignore_errors=True)
            for d in self.made:
                if d.is_dir() and not any(d.iterdir()):
                    d.rmdir()
            return
        if not self.final_dir.exists():  # (another writer may have made it since: its frames are then kept)
            os.chmod(self.tmp, default_mode(0o777))  # mkdtemp makes it private (0700)
            os.replace(self.tmp, self.final_dir)
            mark_finished(self.final_dir)
            return
        new = {f.name for f in self.tmp.iterdir()}
        rx = _pattern_regex(self.pattern)
        for old in self.final_dir.iterdir():  # frames of an earlier run that this one does not replace
            if rx.match(old.name) and old.name not in new:
                old.unlink()
        for f in sorted(self.tmp.iterdir()):
            os.replace(f, self.final_dir / f.name)
        self.tmp.rmdir()
        mark_finished(self.final_dir)
