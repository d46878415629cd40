"""Pixel formats and colour: bit depth and chroma of a format, the colour description and HDR metadata a stream carries and an output keeps."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

__all__ = ["NATIVE_FORMATS", "format_bits", "format_chroma", "Colour", "HdrMetadata"]


#: Planar YUV layouts kept as decoded (4:2:0, 4:2:2, 4:4:4; with alpha; 8, 10, 12 bits; full-range j).
NATIVE_FORMATS = frozenset(
    [f"yuv{c}p" for c in ("420", "422", "444")] + [f"yuvj{c}p" for c in ("420", "422", "444")]
    + [f"yuva{c}p" for c in ("420", "422", "444")]
    + [f"{k}{c}p{b}le" for k in ("yuv", "yuva") for c in ("420", "422", "444") for b in ("10", "12")]
    + ["gbrp", "gbrap"] + [f"{k}{b}le" for k in ("gbrp", "gbrap") for b in ("10", "12", "16")])


#: Packed RGB layouts, rearranged losslessly into planar RGB (``gbrp``/``gbrap`` at their depth) to be warped.
PACKED_RGB = {"rgb24": "gbrp", "bgr24": "gbrp", "rgb0": "gbrp", "bgr0": "gbrp", "0rgb": "gbrp", "0bgr": "gbrp",
               "rgba": "gbrap", "bgra": "gbrap", "argb": "gbrap", "abgr": "gbrap", "rgb48le": "gbrp16le",
               "rgba64le": "gbrap16le"}


def format_bits(name: str) -> int:
    """Bits per sample of a planar YUV format name (``yuv422p10le`` -> 10)."""
    m = re.search(r"p(\d+)(le|be)$", name)
    return int(m.group(1)) if m else 8


def format_chroma(name: str) -> str:
    """``420``, ``422`` or ``444`` of a planar YUV format name (planar RGB: ``444``)."""
    if name.startswith("gbr"):
        return "444"
    m = re.search(r"(420|422|444)", name)
    return m.group(1) if m else "420"


@dataclass(frozen=True)
class Colour:
    """A stream's colour description, FFmpeg's enumerations (0 / 2: unspecified): primaries, transfer,
    matrix and range (1 limited, 2 full)."""

    primaries: int = 2
    transfer: int = 2
    matrix: int = 2
    range: int = 0

    @classmethod
    def of(cls, frame) -> "Colour":
        def get(name, default):
            try:
                return int(getattr(frame, name))
            except (AttributeError, TypeError, ValueError):
                return default
        return cls(get("color_primaries", 2), get("color_trc", 2), get("colorspace", 2), get("color_range", 0))

    def apply(self, target) -> None:
        """Set on a codec context or a frame (what PyAV takes)."""
        for attr, value in (("color_primaries", self.primaries), ("color_trc", self.transfer),
                            ("colorspace", self.matrix), ("color_range", self.range)):
            try:
                setattr(target, attr, value)
            except (AttributeError, TypeError, ValueError):
                pass


@dataclass(frozen=True)
class HdrMetadata:
    """HDR10 static metadata of a stream: mastering display (x265's ``master-display`` string: G, B, R, white
    point in 0.00002 units, luminance max/min in 0.0001 cd/m2) and content light level (MaxCLL, MaxFALL)."""

    master_display: str | None = None
    max_cll: tuple[int, int] | None = None

    @classmethod
    def of(cls, frame) -> "HdrMetadata | None":
        """From a decoded frame's side data (FFmpeg's AVMasteringDisplayMetadata and AVContentLightMetadata)."""
        md = cll = None
        try:
            for kind, data in frame.side_data.items():
                raw = bytes(data)
                if "MASTERING_DISPLAY" in str(kind) and len(raw) >= 88:
                    v = np.frombuffer(raw[:88], "<i4").astype(np.float64)
                    r = v[0:16:2] / np.maximum(v[1:16:2], 1)  # R, G, B (x, y), white point (x, y)
                    lum = v[16:20:2] / np.maximum(v[17:20:2], 1)  # min, max
                    xy = [int(round(c * 50000)) for c in r]
                    md = (f"G({xy[2]},{xy[3]})B({xy[4]},{xy[5]})R({xy[0]},{xy[1]})WP({xy[6]},{xy[7]})"
                          f"L({int(round(lum[1] * 10000))},{int(round(lum[0] * 10000))})")
                elif "CONTENT_LIGHT" in str(kind) and len(raw) >= 8:
                    a, b = np.frombuffer(raw[:8], "<u4")
                    cll = (int(a), int(b))
        except (AttributeError, TypeError, ValueError):
            return None
        return cls(md, cll) if md or cll else None

    def x265_params(self) -> str:
        parts = ["hdr10=1"]
        if self.master_display:
            parts.append(f"master-display={self.master_display}")
        if self.max_cll:
            parts.append(f"max-cll={self.max_cll[0]},{self.max_cll[1]}")
        return ":".join(parts)
