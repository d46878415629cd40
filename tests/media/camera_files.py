"""Camera-like files made with PyAV alone: H.264 video, AAC audio (any layout), a ``tmcd`` timecode track and a
GPMF telemetry track (tag ``gpmd``, handler "GoPro MET"), the layout of a GoPro file.

The timecode track is written by the muxer from the video's ``timecode`` metadata, so reading the file back
gives what a camera file gives: a data stream with no FFmpeg codec and a ``timecode`` (the stream that broke
the writer).  MOV refuses a new ``bin_data`` stream, though it takes a copied one: a ``.mov`` is made as an
MP4 in memory and copied.
"""

from __future__ import annotations

import io
import struct
from fractions import Fraction

import av
import numpy as np


def _klv(key: bytes, typ: bytes, size: int, count: int, payload: bytes) -> bytes:
    return key + struct.pack(">cBH", typ, size, count) + payload + b"\0" * (-len(payload) % 4)


def _nest(key: bytes, *children: bytes) -> bytes:
    body = b"".join(children)
    return key + struct.pack(">cBH", b"\0", 4, len(body) // 4) + body


def gpmf_payload(gyro_rad_s, accl_m_s2=None) -> bytes:
    """One GPMF sample (a second of a GoPro's "GoPro MET" track) with a GYRO stream (and an ACCL one)."""
    def strm(key, name, unit, values, scale):
        raw = np.round(np.asarray(values, float) * scale).astype(">i2")
        return _nest(b"STRM", _klv(b"STNM", b"c", len(name), 1, name), _klv(b"SIUN", b"c", len(unit), 1, unit),
                     _klv(b"SCAL", b"s", 2, 1, struct.pack(">h", scale)),
                     _klv(key, b"s", 6, len(raw), raw.tobytes()))
    streams = [strm(b"GYRO", b"Gyroscope", b"rad/s", gyro_rad_s, 1000)]
    if accl_m_s2 is not None:
        streams.append(strm(b"ACCL", b"Accelerometer", b"m/s2", accl_m_s2, 400))
    return _nest(b"DEVC", _klv(b"DVID", b"L", 4, 1, struct.pack(">I", 1)),
                 _klv(b"DVNM", b"c", 6, 1, b"Camera"), *streams)


def _copy_to_mov(buf, path) -> None:
    with av.open(buf) as src, av.open(str(path), "w") as out:
        streams = {}
        for st in src.streams:
            if st.type == "data" and st.name is None and "timecode" in st.metadata:
                continue  # the video's timecode metadata makes it again
            streams[st.index] = o = out.add_stream_from_template(st)
            o.metadata.update({k: v for k, v in st.metadata.items() if k in ("handler_name", "timecode")})
        for pk in src.demux():
            if pk.dts is not None and pk.stream.index in streams:
                pk.stream = streams[pk.stream.index]
                out.mux(pk)


def _audio(out, a, seconds: float, layout: str) -> None:
    nch = a.codec_context.layout.nb_channels
    t = np.arange(int(seconds * 48000)) / 48000
    sig = np.stack([0.2 * np.sin(2 * np.pi * (220 + 110 * c) * t) for c in range(nch)]).astype(np.float32)
    for i in range(0, sig.shape[1], 1024):
        fr = av.AudioFrame.from_ndarray(np.ascontiguousarray(sig[:, i:i + 1024]), format="fltp", layout=layout)
        fr.sample_rate, fr.pts = 48000, i
        out.mux(a.encode(fr))
    out.mux(a.encode(None))


def _telemetry(out, d, seconds: float, packet_s: float = 1.0) -> None:
    rate_hz = 200
    for sec in range(int(np.ceil(seconds / packet_s - 1e-9))):
        t = sec * packet_s + np.arange(rate_hz) / rate_hz
        gyro = np.stack([0.5 * np.sin(2 * np.pi * t), 0.2 * np.cos(2 * np.pi * t), 0.1 + 0 * t], -1)
        pk = av.Packet(gpmf_payload(gyro, np.tile([0.0, 9.81, 0.0], (rate_hz, 1))))
        pk.stream = d
        pk.time_base = Fraction(1, 1000)  # else the ticks are read in the stream's time base
        start = int(round(sec * packet_s * 1000))
        pk.pts = pk.dts = start
        pk.duration = int(min(round(packet_s * 1000), round(seconds * 1000) - start))
        out.mux(pk)


def camera_file(path, frames, *, fps: int = 30, timecode: str | None = "01:02:03:04", audio_layout: str | None = "stereo",
                gpmf: bool = True, fmt: str | None = None, packet_s: float = 1.0):
    """Write ``frames`` (uint8 RGB arrays of one even size) as a camera-like file at ``path`` (.mp4 or .mov);
    ``packet_s``: the telemetry's packet length (a GoPro at 29.97 fps writes one every 30 frames, 1.001 s)."""
    if str(path).lower().endswith(".mov"):
        buf = io.BytesIO()
        camera_file(buf, frames, fps=fps, timecode=timecode, audio_layout=audio_layout, gpmf=gpmf, fmt="mp4",
                    packet_s=packet_s)
        buf.seek(0)
        _copy_to_mov(buf, path)
        return path
    h, w = frames[0].shape[:2]
    seconds = len(frames) / fps
    out = av.open(path if isinstance(path, io.BytesIO) else str(path), "w", format=fmt)
    v = out.add_stream("libx264", rate=fps)
    v.width, v.height, v.pix_fmt = w, h, "yuv420p"
    v.options = {"preset": "ultrafast", "crf": "10"}
    if timecode:
        v.metadata["timecode"] = timecode
    a = out.add_stream("aac", rate=48000) if audio_layout else None
    if a is not None:
        a.layout = audio_layout
    d = out.add_data_stream("bin_data") if gpmf else None  # the mp4 muxer tags bin_data gpmd
    if d is not None:
        d.time_base = Fraction(1, 1000)
        d.metadata["handler_name"] = "GoPro MET"
    for i, img in enumerate(frames):
        f = av.VideoFrame.from_ndarray(np.ascontiguousarray(img[..., :3]), format="rgb24")
        f.pts = i
        out.mux(v.encode(f))
    if a is not None:
        _audio(out, a, seconds, audio_layout)
    if d is not None:
        _telemetry(out, d, seconds, packet_s)
    out.mux(v.encode(None))
    out.close()
    return path


def packets(path, kind: str) -> list[bytes]:
    """The payloads of every packet of the streams of one kind (``audio``, ``data``: those with an FFmpeg codec,
    the telemetry, not the timecode) of a file."""
    with av.open(str(path)) as c:
        idx = {s.index for s in c.streams if s.type == kind and s.name is not None}
        return [bytes(p) for p in c.demux() if p.stream.index in idx and p.size]
