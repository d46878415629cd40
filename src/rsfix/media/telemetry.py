"""What a camera wrote about its own capture into the file: in-camera stabilisation and the readout time.

FFmpeg's metadata leaves out GoPro's settings, which GoPro cameras (HERO5 and later) keep in a ``GPMF`` box in the
MP4's ``moov/udta`` in GoPro's key-length-value format (GPMF, as documented by GoPro's ``gpmf-parser`` and read by
ExifTool and Gyroflow's telemetry-parser).  Of those, rsfix reads:

- ``EISE`` (electronic stabilisation on: ``Y``/``N``) and ``EISA`` (its mode: ``HS EIS``, ``HS High``, ``N/A``, ...):
  with stabilisation on, each frame was warped after it was read, and its rows are no longer the sensor's;
- ``SROT``: the sensor's readout time in ms (float), the time Gyroflow's lens profiles call ``frame_readout_time``;
- ``MINF``: the camera model (``HERO8 Black``), for the camera table.

Container and stream tags that FFmpeg does read and whose names say stabilisation (``...stabilization...``) count
too.  Only the file's header is read (``moov``), never the frames.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass

__all__ = ["FileCamera", "read_file_camera", "parse_gpmf", "stabilisation_tags"]

#: ``moov`` boxes larger than this are not read (a real one holds sample tables: a few MB for an hour).
MAX_MOOV_BYTES = 256 << 20


@dataclass(frozen=True)
class FileCamera:
    """What the file's own metadata says about its capture (every field empty when it says nothing).

    Attributes
    ----------
    model : str
        The camera model the file names in its GoPro settings (``"HERO8 Black"``), or "".
    readout_ms : float or None
        The sensor's readout time of one frame, in ms (GoPro ``SROT``).
    stabilised : bool or None
        In-camera (electronic) stabilisation on (True), off (False), or not said (None).
    stabilisation : str
        How the file says it, for messages (``"GoPro EISE 'Y', EISA 'HS High'"``).
    """

    model: str = ""
    readout_ms: float | None = None
    stabilised: bool | None = None
    stabilisation: str = ""


def _boxes(data: bytes, start: int = 0, end: int | None = None):
    """``(type, payload_start, payload_end)`` of the ISO-BMFF boxes in ``data[start:end]``."""
    end = len(data) if end is None else end
    pos = start
    while pos + 8 <= end:
        size, kind = struct.unpack(">I4s", data[pos:pos + 8])
        head = 8
        if size == 1:
            if pos + 16 > end:
                return
            size, head = struct.unpack(">Q", data[pos + 8:pos + 16])[0], 16
        elif size == 0:
            size = end - pos
        if size < head or pos + size > end:
            return
        yield kind, pos + head, pos + size
        pos += size


def top_level_boxes(f, total: int):
    """``(offset, size, header_length, type)`` of the top-level boxes of the open MP4/QuickTime file ``f`` of
    ``total`` bytes, in order, up to the first that is not a well-formed box."""
    pos = 0
    while pos + 8 <= total:
        f.seek(pos)
        head = f.read(16)
        if len(head) < 8:
            return
        size, kind = struct.unpack(">I4s", head[:8])
        hlen = 8
        if size == 1 and len(head) == 16:
            size, hlen = struct.unpack(">Q", head[8:16])[0], 16
        elif size == 0:
            size = total - pos
        if size < hlen or not kind.isascii():
            return
        yield pos, size, hlen, kind
        pos += size


def _read_moov(path: str | os.PathLike) -> bytes | None:
    """The ``moov`` box's payload of an MP4/QuickTime file, or None (not such a file, or no moov)."""
    try:
        with open(path, "rb") as f:
            total = f.seek(0, os.SEEK_END)
            for pos, size, hlen, kind in top_level_boxes(f, total):
                if kind == b"moov":
                    if size - hlen > MAX_MOOV_BYTES:
                        return None
                    f.seek(pos + hlen)
                    return f.read(size - hlen)
    except OSError:
        return None
    return None


#: GPMF types rsfix reads: character strings and big-endian numbers (struct format per type letter).
_GPMF_NUMBERS = {"f": "f", "d": "d", "L": "I", "l": "i", "S": "H", "s": "h", "B": "B", "b": "b", "J": "Q", "j": "q"}


def parse_gpmf(data: bytes) -> dict[str, object]:
    """The leaf values of a GPMF key-length-value block, by key (the first one of each key; nested blocks flattened).

    A key's value is a ``str`` (type ``c``), a number or a tuple of numbers; other types are left out.
    """
    out: dict[str, object] = {}
    pos = 0
    while pos + 8 <= len(data):
        key = data[pos:pos + 4].decode("latin-1")
        kind = chr(data[pos + 4])
        size = data[pos + 5]
        repeat = struct.unpack(">H", data[pos + 6:pos + 8])[0]
        n = size * repeat
        body = data[pos + 8:pos + 8 + n]
        pos += 8 + (n + 3) // 4 * 4
        if len(body) < n or not key.isprintable():
            break
        if kind == "\0":
            for k, v in parse_gpmf(body).items():
                out.setdefault(k, v)
        elif key in out:
            continue
        elif kind == "c":
            out[key] = body.split(b"\0")[0].decode("latin-1").strip()
        elif kind in _GPMF_NUMBERS:
            fmt = _GPMF_NUMBERS[kind]
            width = struct.calcsize(fmt)
            if width and n % width == 0 and n:
                values = struct.unpack(f">{n // width}{fmt}", body)
                out[key] = values[0] if len(values) == 1 else values
    return out


def _gopro(settings: dict[str, object]) -> FileCamera:
    """A :class:`FileCamera` from GoPro's settings."""
    eise, eisa = settings.get("EISE"), settings.get("EISA")
    said = [f"{k} {v!r}" for k, v in (("EISE", eise), ("EISA", eisa)) if isinstance(v, str) and v]
    stabilised = None
    if isinstance(eise, str) and eise[:1] in ("Y", "N"):
        stabilised = eise[:1] == "Y"
    elif isinstance(eisa, str) and eisa:
        stabilised = eisa.upper() not in ("N", "N/A", "NO", "OFF")
    srot = settings.get("SROT")
    readout = float(srot) if isinstance(srot, float) and 0.0 < srot < 1000.0 else None
    model = settings.get("MINF")
    return FileCamera(model=model if isinstance(model, str) else "", readout_ms=readout, stabilised=stabilised,
                      stabilisation="GoPro " + ", ".join(said) if said else "")


_YES = ("1", "true", "yes", "on", "y")
_NO = ("0", "false", "no", "off", "n", "none")


def stabilisation_tags(metadata: dict) -> tuple[bool | None, str]:
    """Whether container or stream tags say stabilisation was on (a key naming stabilisation, a yes/no value)."""
    for k, v in metadata.items():
        low = str(k).lower()
        if "stabili" in low:
            value = str(v).strip().lower()
            if value in _YES or value in _NO:
                return value in _YES, f"the tag {k}={v}"
    return None, ""


def read_file_camera(path: str | os.PathLike, metadata: dict | None = None) -> FileCamera:
    """What the file at ``path`` says about its capture: GoPro's settings in ``moov/udta/GPMF``, else ``metadata``'s
    stabilisation tags (FFmpeg's container and stream metadata)."""
    moov = _read_moov(path)
    found = FileCamera()
    if moov is not None:
        for kind, a, b in _boxes(moov):
            if kind != b"udta":
                continue
            for sub, c, d in _boxes(moov, a, b):
                if sub == b"GPMF":
                    found = _gopro(parse_gpmf(moov[c:d]))
                    break
    if found.stabilised is None and metadata:
        on, how = stabilisation_tags(metadata)
        if on is not None:
            found = FileCamera(found.model, found.readout_ms, on, how)
    return found
