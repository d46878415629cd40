"""Reading and writing images: RGB(A) order in memory, atomic writes, never over an input."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from .outputs import atomic_path

__all__ = ["read_image", "write_image", "check_image_extension", "EIGHT_BIT_EXTS", "jpeg_exif"]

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
    if img is None and p.suffix.lower() == ".exr":
        return _read_exr(p)
    if img is None:
        raise InputError(f"{p}: not a readable image (PNG, JPEG, TIFF, BMP, ... expected)")
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
    return img


def _read_exr(p: Path) -> np.ndarray:
    """An OpenEXR image through FFmpeg (OpenCV's wheels leave EXR out): float32 RGB(A) or gray."""
    import av

    try:
        with open(p, "rb") as f, av.open(f) as c:
            frame = next(c.decode(video=0))
    except (av.FFmpegError, StopIteration, ValueError) as e:
        raise InputError(f"{p}: not a readable OpenEXR image ({e})") from None
    if frame.format.name not in ("gbrpf32le", "gbrapf32le", "grayf32le"):
        frame = frame.reformat(format="gbrpf32le")
    planes = [np.frombuffer(q, np.float32).reshape(frame.height, -1)[:, :frame.width] for q in frame.planes]
    if len(planes) == 1:
        return planes[0].copy()
    rgb = [planes[2], planes[0], planes[1]] + planes[3:]  # FFmpeg's planes are G, B, R (, A)
    return np.ascontiguousarray(np.dstack(rgb))


def _write_exr(p: Path, img: np.ndarray, replace: bool) -> None:
    """Write float32 OpenEXR through FFmpeg (integer images are scaled to 0..1)."""
    import av

    from .dtype import data_range

    x = img.astype(np.float32) if img.dtype.kind == "f" else (img.astype(np.float32) / data_range(img.dtype))
    h, w = x.shape[:2]
    chans = 1 if x.ndim == 2 else x.shape[2]
    fmt = {1: "grayf32le", 3: "gbrpf32le", 4: "gbrapf32le"}.get(chans)
    if fmt is None:
        raise InputError(f"{p}: cannot write a {chans}-channel image as OpenEXR")
    cc = av.codec.CodecContext.create("exr", "w")
    cc.width, cc.height, cc.pix_fmt = w, h, fmt
    cc.open()
    frame = av.VideoFrame(w, h, fmt)
    order = [x] if chans == 1 else [x[..., 1], x[..., 2], x[..., 0]] + ([x[..., 3]] if chans == 4 else [])
    for plane, data in zip(frame.planes, order):
        np.frombuffer(plane, np.float32).reshape(h, -1)[:, :w] = data
    packets = cc.encode(frame) + cc.encode(None)
    with atomic_path(p, replace=replace) as tmp:
        tmp.write_bytes(b"".join(bytes(k) for k in packets))


def check_image_extension(path: str | os.PathLike) -> None:
    """Raise :class:`InputError` unless :func:`write_image` can write ``path``'s format (its extension)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext != ".exr" and (not ext or not cv2.haveImageWriter("x" + ext)):
        raise InputError(f"{p}: cannot write images with extension {ext or '(none)'!r}: use .png, .jpg, .tif, ...")


def jpeg_exif(path: str | os.PathLike) -> bytes | None:
    """The EXIF segment (APP1, marker included) of a JPEG file, or None (not a JPEG, or no EXIF): the orientation
    a phone records, which :func:`write_image` can carry into the corrected JPEG (``exif``)."""
    try:
        with open(path, "rb") as f:
            data = f.read(1 << 20)  # the APP segments come first; EXIF is at most 64 KB
    except OSError:
        return None
    if data[:2] != b"\xff\xd8":
        return None
    k = 2
    while k + 4 <= len(data) and data[k] == 0xFF and data[k + 1] not in (0xDA, 0xD9):  # up to the image data
        n = int.from_bytes(data[k + 2:k + 4], "big")
        if data[k + 1] == 0xE1 and data[k + 4:k + 10] == b"Exif\x00\x00":
            return data[k:k + 2 + n]
        k += 2 + n
    return None


def _with_exif(jpeg: bytes, exif: bytes) -> bytes:
    """``jpeg`` with the APP1 segment ``exif`` after its JFIF header (or its start)."""
    k = 2
    if jpeg[2:4] == b"\xff\xe0":
        k += 2 + int.from_bytes(jpeg[4:6], "big")
    return jpeg[:k] + exif + jpeg[k:]


def _storable(img: np.ndarray, ext: str) -> np.ndarray:
    """``img`` in a sample type the format holds, scaled by its dtype's range: 8 bits for JPEG, BMP and WebP;
    8 or 16 for PNG and PNM (floats become 16 bits); TIFF also takes float32."""
    keep = (np.uint8,) if ext in EIGHT_BIT_EXTS else \
        (np.uint8, np.uint16, np.float32) if ext in (".tif", ".tiff") else (np.uint8, np.uint16)
    if img.dtype in keep:
        return img
    if img.dtype == np.float64 and np.float32 in keep:
        return img.astype(np.float32)
    from .dtype import rescaled

    return rescaled(img, np.uint16 if np.uint16 in keep else np.uint8)


def write_image(path: str | os.PathLike, image: np.ndarray, *, replace: bool = False,
                exif: bytes | None = None) -> None:
    """Write an RGB(A) or gray image atomically (temporary file, then moved into place); a JPEG gets the EXIF
    segment ``exif`` (:func:`jpeg_exif`: the input's orientation and camera tags), other formats ignore it.

    An existing file at ``path`` is replaced only with ``replace``.  An image whose sample type the format does
    not hold is scaled by its type's range (floats: 0-1) to one it does: 8 bits for JPEG, BMP and WebP, 16 bits
    for PNG and PNM (floats; TIFF and OpenEXR keep them).
    """
    p = Path(path)
    ext = p.suffix.lower()
    check_image_extension(p)
    if ext == ".exr" and not cv2.haveImageWriter("x.exr"):
        _write_exr(p, np.asarray(image), replace)
        return
    img = _storable(np.asarray(image), ext)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2BGRA)
    ok, buf = cv2.imencode(ext, img)
    if not ok:
        raise InputError(f"{p}: OpenCV could not encode a {img.dtype} image of shape {img.shape} as {ext}")
    data = buf.tobytes()
    if exif and ext in (".jpg", ".jpeg"):
        data = _with_exif(data, exif)
    with atomic_path(p, replace=replace) as tmp:
        tmp.write_bytes(data)
