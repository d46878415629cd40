"""Choosing the encoder: the codec a container and source call for, the pixel format it can take, its options; odd sizes."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError
from .colour import NATIVE_FORMATS, format_bits, format_chroma
from .probe import pyav

__all__ = ["choose_format", "format_change", "FAMILY_ENCODERS", "default_encoder", "encoder_options", "check_encoder", "ODD_SIZE_ENCODERS"]


def _encoder_formats(codec: str) -> list[str]:
    try:
        return [f.name for f in (pyav().codec.Codec(codec, "w").video_formats or ())]
    except Exception:  # unknown to PyAV's tables
        return []


def choose_format(codec: str, pix_fmt: str) -> str:
    """The encoder's pixel format nearest ``pix_fmt``: itself; its limited-range name (``yuvj`` -> ``yuv``,
    the range then tagged); without alpha; the same chroma at the nearest bit depth (deeper first);
    then 4:2:0 at that depth, then ``yuv420p``."""
    formats = [f for f in _encoder_formats(codec) if f in NATIVE_FORMATS]
    if not formats:
        return "yuv420p"
    plain = pix_fmt.replace("yuvj", "yuv")
    bits, chroma, alpha = format_bits(plain), format_chroma(plain), plain.startswith(("yuva", "gbrap"))
    for name in (pix_fmt, plain, plain.replace("yuva", "yuv")):
        if name in formats:
            return name
    if plain.startswith("gbr"):  # planar RGB: the encoder's at the nearest depth, else YUV 4:4:4 (converted)
        rgb = [f for f in formats if f.startswith("gbr") and f.startswith("gbrap") == alpha] or \
            [f for f in formats if f.startswith("gbr")]
        if rgb:
            return min(rgb, key=lambda f: (format_bits(f) < bits, abs(format_bits(f) - bits)))
    formats = [f for f in formats if not f.startswith("gbr")]
    for want_chroma in (chroma, "420"):
        same = [f for f in formats if format_chroma(f) == want_chroma and not f.startswith("yuvj")
                and f.startswith("yuva") == alpha]
        same = same or [f for f in formats if format_chroma(f) == want_chroma and not f.startswith(("yuvj", "yuva"))]
        if same:
            return min(same, key=lambda f: (format_bits(f) < bits, abs(format_bits(f) - bits)))
    return "yuv420p" if "yuv420p" in formats else formats[0]


def format_change(input_fmt: str, output_fmt: str, codec: str) -> str:
    """A note when the output's pixel format is not the input's ('' when it is, or when the difference is
    only how FFmpeg decodes the codec: ProRes 4444 decodes as 12-bit, its encoder takes 10)."""
    if not input_fmt or not output_fmt or input_fmt.replace("yuvj", "yuv") == output_fmt.replace("yuvj", "yuv"):
        return ""
    if codec == "prores_ks" and input_fmt.replace("12le", "10le") == output_fmt:
        return ""
    alternatives = [c for c in ("libx265", "prores_ks", "ffv1") if c != codec]
    others = [c for c in alternatives if input_fmt in _encoder_formats(c)]
    keep = f"--codec {' or '.join(others)} keeps it" if others else f"nor does {' or '.join(alternatives)}"
    return (f"the input's pixel format {input_fmt} is written as {output_fmt}: the encoder {codec} takes no "
            f"{input_fmt} ({keep})")


#: Encoder for each decoder family, when the output is to keep the input's codec.
FAMILY_ENCODERS = {"h264": "libx264", "hevc": "libx265", "prores": "prores_ks", "ffv1": "ffv1", "dnxhd": "dnxhd",
                   "vp9": "libvpx-vp9", "av1": "libsvtav1"}


#: Containers that take only some codecs (by extension).
_MP4_CODECS = ("libx264", "libx265", "libsvtav1", "libaom-av1", "libvpx-vp9", "mpeg4")


#: WebM takes VP8, VP9 and AV1 only.
_WEBM_CODECS = ("libvpx-vp9", "libvpx", "libsvtav1", "libaom-av1")


def default_encoder(source, output: str | os.PathLike) -> tuple[str, str]:
    """The encoder for ``output`` when none is given: the input's family where PyAV has its encoder and the
    container takes it, else libx264 (VP9 for WebM); and why, when it is not the input's family ('' otherwise)."""
    enc, why = _family_encoder(source, output)
    if Path(output).suffix.lower() == ".webm" and enc not in _WEBM_CODECS:
        return "libvpx-vp9", "WebM takes VP8, VP9 or AV1: written as VP9 (libvpx-vp9)"
    return enc, why


def _family_encoder(source, output: str | os.PathLike) -> tuple[str, str]:
    name = getattr(getattr(getattr(source, "stream", None), "codec_context", None), "name", None)
    if name is None:
        return "libx264", ""
    if name in ("rawvideo", "wrapped_avframe"):  # a live source or uncompressed video: H.264 as usual
        return "libx264", ""
    enc = FAMILY_ENCODERS.get(name)
    if enc is None or enc not in pyav().codecs_available:
        return "libx264", f"no encoder for the input's codec {name} here: written as H.264 (libx264)"
    if Path(output).suffix.lower() in (".mp4", ".m4v") and enc not in _MP4_CODECS:
        return "libx264", (f"{enc} does not go into {Path(output).suffix}: written as H.264 (libx264); "
                           "use .mov or .mkv to keep the input's codec")
    return enc, ""


def encoder_options(codec: str, pix_fmt: str, crf, preset, source_profile: str | None) -> dict:
    """The encoder's own options: quality for x264/x265 and VP9, the ProRes profile (the input's, or HQ / 4444 by
    layout), DNxHR's profile by layout, FFV1 version 3."""
    opts: dict = {}
    if codec in ("libx264", "libx265"):
        if crf is not None:
            opts["crf"] = f"{crf:g}"
        if preset:
            opts["preset"] = preset
        if codec == "libx265":
            opts["x265-params"] = "log-level=error"
    elif codec == "prores_ks":
        names = {"proxy": "0", "lt": "1", "standard": "2", "hq": "3", "4444": "4", "4444xq": "5"}
        given = names.get((source_profile or "").lower().replace(" ", ""))
        opts["profile"] = given or ("4" if format_chroma(pix_fmt) == "444" else "3")
    elif codec == "dnxhd":
        opts["profile"] = "dnxhr_444" if format_chroma(pix_fmt) == "444" else \
            "dnxhr_hqx" if format_bits(pix_fmt) > 8 else "dnxhr_hq"
    elif codec == "ffv1":
        opts["level"] = "3"
    elif codec == "libvpx-vp9":  # constant quality, as crf for x264 (VP9's scale: 0-63, 31 is its usual default)
        opts.update({"crf": f"{min(63.0, crf + 13.0) if crf is not None else 31:g}", "b": "0", "row-mt": "1"})
    return opts


def check_encoder(codec: str) -> None:
    """Refuse a codec name that is not a video encoder PyAV offers."""
    av = pyav()
    try:
        kind = av.codec.Codec(codec, "w").type
    except Exception:  # PyAV raises its UnknownCodecError (a ValueError in some versions) for unknown names
        kind = None
    if kind != "video":
        video = sorted(c for c in av.codecs_available if c in ("libx264", "libx265", "mpeg4", "libvpx-vp9", "prores_ks",
                                                                "ffv1", "libaom-av1", "libsvtav1", "dnxhd"))
        raise InputError(f"{codec!r} is {'not an encoder' if kind is None else 'an ' + kind + ' encoder'}: give a "
                         f"video encoder, e.g. {', '.join(video)}")


#: Encoders that take a 4:2:0 or 4:2:2 frame of odd width or height as it is (others get a row or column more).
ODD_SIZE_ENCODERS = frozenset({"ffv1", "libvpx-vp9", "libsvtav1", "mpeg4", "prores_ks"})


def even_size(n: int) -> int:
    return n + (n & 1)
