"""Reading and writing images: RGB(A) order in memory, atomic writes, never over an input."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError

__all__ = ["read_image", "write_image", "check_output", "atomic_path", "EIGHT_BIT_EXTS"]

#: Image formats that hold 8 bits per channel only.
EIGHT_BIT_EXTS = (".jpg", ".jpeg", ".bmp", ".webp")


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
    data = np.frombuffer(p.read_bytes(), dtype=np.uint8)  # any file name works, UTF-8 or not
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise InputError(f"{p}: not a readable image (PNG, JPEG, TIFF, BMP, ... expected)")
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
    return img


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
        raise InputError(f"output {out} already exists: choose another name or allow replacing it (force)")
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
        stem = self.target.stem if self.target.stem.isascii() else "rsfix"  # encoders take ASCII names best
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".part{self.target.suffix}",
                                       dir=str(self.target.parent))
        except OSError as e:
            raise InputError(f"cannot write in {self.target.parent}: {e.strerror or e}") from None
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def _finish(self) -> None:
        try:
            self._move()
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
            raise InputError(f"{self.target} appeared while rsfix was writing it (another program or run?): "
                             "it was left as it is; choose another name or pass --force") from None
        except OSError:  # no hard links here (some network or FAT file systems): check, then move
            if self.target.exists():
                raise InputError(f"{self.target} appeared while rsfix was writing it: it was left as it is; "
                                 "choose another name or pass --force") from None
            os.replace(self.tmp, self.target)
            return
        self.tmp.unlink()

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            if exc_type is None:
                self._finish()
        finally:
            try:
                self.tmp.unlink()
            except FileNotFoundError:
                pass
        return False


def write_image(path: str | os.PathLike, image: np.ndarray, *, replace: bool = False) -> None:
    """Write an RGB(A) or gray image atomically (temporary file, then moved into place).

    An existing file at ``path`` is replaced only with ``replace``.  A 16-bit or float image written
    to a format that holds only 8 bits (JPEG, BMP, WebP) is scaled to 8 bits.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if not ext or not cv2.haveImageWriter("x" + ext):
        raise InputError(f"{p}: cannot write images with extension {ext or '(none)'!r}: use .png, .jpg, .tif, ...")
    img = np.asarray(image)
    if ext in EIGHT_BIT_EXTS and img.dtype != np.uint8:
        from .dtype import data_range

        img = np.clip(img.astype(np.float64) * (255.0 / data_range(img.dtype)) + 0.5, 0, 255).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2BGRA)
    ok, buf = cv2.imencode(ext, img)
    if not ok:
        raise InputError(f"{p}: OpenCV could not encode a {img.dtype} image of shape {img.shape} as {ext}")
    with atomic_path(p, replace=replace) as tmp:
        tmp.write_bytes(buf.tobytes())
