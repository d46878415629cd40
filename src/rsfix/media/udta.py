"""A camera's own ``moov/udta`` boxes carried into a re-encoded MP4 or QuickTime file.

A GoPro keeps its global telemetry in ``moov/udta``: ``GPMF`` (the model ``MINF`` and the readout ``SROT`` that
telemetry-parser and Gyroflow read), ``FIRM`` (firmware), ``LENS``, ``CAME``, ``SETT`` and others.  FFmpeg's muxer
writes none of them (it knows the standard tags only), so they are appended here to the written file's ``udta``.
That is done only where the file ends with its ``moov`` and the ``moov`` with its ``udta`` (or has none): the
bytes then go at the end and no sample offset moves (FFmpeg writes ``moov`` last without ``faststart``).  The
readout it states (``SROT``) is set to 0 in a corrected file: its rows no longer show the camera's readout.
"""

from __future__ import annotations

import os
import struct

from .telemetry import _boxes, _read_moov, top_level_boxes

__all__ = ["CAMERA_UDTA_SKIPPED", "TAIL_PADDING", "copy_camera_udta"]

#: Bytes of a ``free`` box after the copied boxes.
TAIL_PADDING = 128

#: ``udta`` boxes not carried over: FFmpeg writes its own location and metadata, and ``free`` is padding.
CAMERA_UDTA_SKIPPED = (b"free", b"meta", b"\xa9xyz", b"loci", b"\xa9too", b"\xa9enc")


def _camera_boxes(src) -> bytes:
    """The source's ``moov/udta`` boxes a muxer does not write (whole boxes, in order), or b""."""
    moov = _read_moov(src)
    if moov is None:
        return b""
    return b"".join(moov[s - 8:e] for kind, start, end in _boxes(moov) if kind == b"udta"  # every udta's children
                    for k, s, e in _boxes(moov, start, end)  # whole: the 8-byte header (32-bit sizes) and payload
                    if k not in CAMERA_UDTA_SKIPPED and struct.unpack(">I", moov[s - 8:s - 4])[0] == e - s + 8)


def _tail_layout(path) -> tuple[int, int, int | None] | None:
    """(moov's offset, its size, its udta's offset or None) where moov is the file's last box and udta (if any) the
    moov's last child, with 32-bit sizes; else None."""
    with open(path, "rb") as f:
        total = f.seek(0, os.SEEK_END)
        boxes = list(top_level_boxes(f, total))
        if not boxes or any(hlen != 8 for _, _, hlen, _ in boxes):  # a 64-bit size: not handled
            return None
        pos, size, _, kind = boxes[-1]
        f.seek(pos)
        if kind != b"moov" or pos + size != total or struct.unpack(">I", f.read(4))[0] != size:  # (0: to the end)
            return None
        moov = f.read(size - 4)[4:]
    children = list(_boxes(moov))
    if not children or children[-1][2] != len(moov):
        return None
    if children[-1][0] == b"udta" and struct.unpack(">I", moov[children[-1][1] - 8:children[-1][1] - 4])[0] > 8:
        return pos, size, pos + 8 + children[-1][1] - 8
    if any(kind == b"udta" for kind, _, _ in children):
        return None  # a udta not at the end: its growth would move what follows
    return pos, size, None


def _with_readout(boxes: bytes, readout_ms: float) -> bytes:
    """``boxes`` with every GPMF ``SROT`` (one 32-bit float, ms) set to ``readout_ms``."""
    key = b"SROTf\x04\x00\x01"
    out, at = bytearray(boxes), boxes.find(key)
    while at >= 0:
        out[at + 8:at + 12] = struct.pack(">f", readout_ms)
        at = boxes.find(key, at + 12)
    return bytes(out)


def copy_camera_udta(src, out, *, readout_ms: float | None = None) -> str:
    """Append ``src``'s camera ``udta`` boxes (module docstring) to the MP4/MOV ``out`` in place, their stated
    readout (GoPro ``SROT``) set to ``readout_ms`` where given (a corrected file's rows are read at once: 0, so
    that the next tool does not correct its rolling shutter again); a note where they cannot be copied ('' where
    they were, or the source has none)."""
    boxes = _camera_boxes(src)
    if not boxes:
        return ""
    if readout_ms is not None:
        boxes = _with_readout(boxes, readout_ms)
    names = ", ".join(k.decode("latin1") for k, _, _ in _boxes(boxes))
    # padding after them, as the camera writes (telemetry-parser reads a GPMF box that ends the file 4 bytes short)
    boxes += struct.pack(">I4s", TAIL_PADDING, b"free") + bytes(TAIL_PADDING - 8)
    layout = _tail_layout(out)
    if layout is None:
        return f"the camera's own metadata boxes ({names}) were not copied: the output's layout does not allow it"
    moov_at, moov_size, udta_at = layout
    with open(out, "r+b") as f:
        if udta_at is None:
            boxes = struct.pack(">I4s", len(boxes) + 8, b"udta") + boxes
        else:
            f.seek(udta_at)
            (udta_size,) = struct.unpack(">I", f.read(4))
            f.seek(udta_at)
            f.write(struct.pack(">I", udta_size + len(boxes)))
        f.seek(moov_at)
        f.write(struct.pack(">I", moov_size + len(boxes)))
        f.seek(0, os.SEEK_END)
        f.write(boxes)
    return ""
