"""Reading and writing images: RGB(A) order in memory, atomic writes, never over an input."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError

__all__ = ["read_image", "write_image", "check_output", "atomic_path"]


def read_image(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as gray, RGB or RGBA (uint8 or uint16), keeping alpha.

    Raises
    ------
    InputError
        If the file does not exist or is not a readable image.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if p.is_dir():
        raise InputError(f"{p}: is a folder, not an image file")
    data = np.fromfile(str(p), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise InputError(f"{p}: not a readable image (PNG, JPEG, TIFF, BMP, ... expected)")
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
    return img


def check_output(output: str | os.PathLike, inputs=(), *, force: bool = False) -> Path:
    """Refuse an output that is one of the inputs, or that exists (unless ``force``)."""
    out = Path(output)
    for i in inputs:
        if i is None:
            continue
        ip = Path(i)
        if out.resolve() == ip.resolve() or (out.exists() and ip.exists() and os.path.samefile(out, ip)):
            raise InputError(f"output {out} is the input file: choose another output path")
    if out.is_dir():
        raise InputError(f"output {out} is a folder: give a file name")
    if out.exists() and not force:
        raise InputError(f"output {out} already exists: choose another name or allow replacing it (force)")
    if not out.parent.exists():
        raise InputError(f"output folder {out.parent} does not exist: create it first")
    return out


def default_mode(base: int = 0o666) -> int:
    """``base`` less the process umask: the mode ``open()`` would give a new file (0o777 for folders)."""
    mask = os.umask(0)
    os.umask(mask)
    return base & ~mask


class atomic_path:
    """Context manager giving a temporary path beside ``target``; renamed onto it on success.

    On an exception (or Ctrl-C) the temporary file is removed, so no partial
    output is ever left under the target name.
    """

    def __init__(self, target: str | os.PathLike):
        self.target = Path(target)

    def __enter__(self) -> Path:
        fd, tmp = tempfile.mkstemp(prefix=f".{self.target.stem}.", suffix=f".part{self.target.suffix}",
                                   dir=str(self.target.parent))
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            # mkstemp creates the file private (0600); the output gets the usual mode for new files
            os.chmod(self.tmp, default_mode(0o666))
            os.replace(self.tmp, self.target)
        else:
            try:
                self.tmp.unlink()
            except FileNotFoundError:
                pass
        return False


def write_image(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an RGB(A) or gray image atomically (temporary file, then rename)."""
    p = Path(path)
    ext = p.suffix.lower()
    if not ext or not cv2.haveImageWriter("x" + ext):
        raise InputError(f"{p}: cannot write images with extension {ext or '(none)'!r}: use .png, .jpg, .tif, ...")
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2BGRA)
    ok, buf = cv2.imencode(ext, img)
    if not ok:
        raise InputError(f"{p}: OpenCV could not encode a {img.dtype} image of shape {img.shape} as {ext}")
    with atomic_path(p) as tmp:
        buf.tofile(str(tmp))
