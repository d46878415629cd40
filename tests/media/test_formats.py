"""Faithful video (issue #22): a correction changes geometry and nothing else.

A matrix of clips is generated here (PyAV's encoders): each is corrected with ``--velocity 0,0`` (no
motion: the output must be the input again) and the output is probed: the same pixel format (bit
depth, chroma layout, alpha), colour primaries, transfer, matrix and range, and the planes at >= 50 dB
PSNR at native depth (lossless codecs: bit-exact).  x264 and x265 are run at ``--crf 8`` so that
what is measured is the pipeline, not the re-encoding (at the default crf 18 the 8-bit clip comes
back at 47 dB: the encoder's loss).
"""

import numpy as np
import pytest

from helpers import textured

from rsfix._cli.main import main
from rsfix.image.io import read_image, write_image
from rsfix.image.frame import plane_array
from rsfix.media.colour import format_bits

av = pytest.importorskip("av")

W, H, N = 192, 144, 4
# name: (encoder, pix_fmt, extension, colour (primaries, transfer, matrix, range), options)
MATRIX = {
    "8-bit limited H.264": ("libx264", "yuv420p", ".mp4", (1, 1, 1, 1), {"crf": "10"}),
    "8-bit full range H.264": ("libx264", "yuvj420p", ".mp4", (1, 1, 1, 2), {"crf": "10"}),
    "10-bit HLG HEVC": ("libx265", "yuv420p10le", ".mp4", (9, 18, 9, 1), {"crf": "10"}),
    "10-bit PQ HEVC": ("libx265", "yuv420p10le", ".mkv", (9, 16, 9, 1), {"crf": "10"}),
    "4:2:2 10-bit H.264": ("libx264", "yuv422p10le", ".mkv", (1, 1, 1, 1), {"crf": "10"}),
    "ProRes 422 HQ": ("prores_ks", "yuv422p10le", ".mov", (1, 1, 1, 1), {"profile": "3"}),
    "ProRes 4444 with alpha": ("prores_ks", "yuva444p10le", ".mov", (1, 1, 1, 1), {"profile": "4"}),
    "FFV1 10-bit (lossless)": ("ffv1", "yuv420p10le", ".mkv", (1, 1, 1, 1), {}),
    "FFV1 10-bit RGB (lossless)": ("ffv1", "gbrp10le", ".mkv", (1, 13, 0, 2), {}),
    "FFV1 10-bit RGBA (lossless)": ("ffv1", "gbrap10le", ".mkv", (1, 13, 0, 2), {}),
}


def _content(k: int, fmt: str) -> av.VideoFrame:
    """A smooth, moving texture (and a gradient alpha) as a frame of ``fmt``."""
    tex = textured((H + 40, W + 40), seed=5, sigma=5.0)
    rgb = np.ascontiguousarray(tex[k * 2:k * 2 + H, k * 3:k * 3 + W]).astype(np.uint16) * 257
    if fmt.startswith(("yuva", "gbrap")):
        alpha = np.tile(np.linspace(0, 65535, W, dtype=np.float64), (H, 1)).astype(np.uint16)[..., None]
        return av.VideoFrame.from_ndarray(np.dstack([rgb, alpha]), format="rgba64le").reformat(format=fmt)
    return av.VideoFrame.from_ndarray(rgb, format="rgb48le").reformat(format=fmt)


def make(path, codec, fmt, colour, options):
    with av.open(str(path), "w") as c:
        s = c.add_stream(codec, rate=30)
        s.width, s.height, s.pix_fmt = W, H, fmt
        cc = s.codec_context
        cc.color_primaries, cc.color_trc, cc.colorspace, cc.color_range = colour
        s.options = dict({"x265-params": "log-level=error"} if codec == "libx265" else {}, **options)
        for k in range(N):
            f = _content(k, fmt)
            f.color_primaries, f.color_trc, f.colorspace, f.color_range = colour
            f.pts = k
            for p in s.encode(f):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def probe(path):
    """pix_fmt, (primaries, transfer, matrix, range) and the planes of every frame."""
    with av.open(str(path)) as c:
        frames = list(c.decode(video=0))
    f = frames[0]
    bits = format_bits(f.format.name)
    dtype = np.uint16 if bits > 8 else np.uint8
    planes = [[plane_array(p, dtype).astype(np.float64) for p in g.planes] for g in frames]
    return f.format.name, (int(f.color_primaries), int(f.color_trc), int(f.colorspace), int(f.color_range)), planes, bits


@pytest.mark.parametrize("name", list(MATRIX))
def test_the_output_is_the_input_in_its_own_format(name, tmp_path, capsys):
    codec, fmt, ext, colour, options = MATRIX[name]
    if codec not in av.codecs_available:
        pytest.skip(f"{codec} not in this PyAV build")
    src, out = tmp_path / f"in{ext}", tmp_path / f"out{ext}"
    make(src, codec, fmt, colour, options)
    crf = ["--crf", "8"] if codec in ("libx264", "libx265") else []
    assert main(["correct", str(src), "-o", str(out), "--velocity", "0,0", "--readout-ms", "20", "--quiet", *crf]) == 0
    printed = capsys.readouterr().out
    fmt_in, colour_in, a, bits = probe(src)
    fmt_out, colour_out, b, _ = probe(out)
    if codec == "libx265" and ext == ".mp4":
        with av.open(str(out)) as c:
            assert c.streams.video[0].codec_context.codec_tag == "hvc1"  # QuickTime and iOS play it
    assert "note" not in printed, printed
    assert fmt_out == fmt_in, (fmt_out, fmt_in)  # ProRes 4444 decodes as 12-bit both times (encoded as 10)
    assert colour_out == colour_in, (colour_out, colour_in)
    assert len(a) == len(b) == N
    peak = (1 << bits) - 1
    for fa, fb in zip(a, b):
        assert len(fa) == len(fb)  # alpha kept where it was
        for pa, pb in zip(fa, fb):
            if codec == "ffv1":
                assert np.array_equal(pa, pb)
            else:
                mse = np.mean((pa - pb) ** 2)
                assert 10 * np.log10(peak ** 2 / max(mse, 1e-12)) >= 50.0, (name, mse)


def test_a_16_bit_png_sequence_stays_16_bit(tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    tex = textured((H + 40, W + 40), seed=9, sigma=2.0).astype(np.uint16) * 257 + 3  # not a multiple of 257
    for k in range(N):
        write_image(src / f"{k:03d}.png", np.ascontiguousarray(tex[k * 2:k * 2 + H, k * 3:k * 3 + W]))
    out = tmp_path / "out"
    assert main(["correct", str(src), "-o", str(out), "--velocity", "0,0", "--readout-ms", "20", "--fps", "30",
                 "--quiet"]) == 0
    for k in range(N):
        a, b = read_image(src / f"{k:03d}.png"), read_image(out / f"{k:06d}.png")
        assert b.dtype == np.uint16 and np.array_equal(a, b)
    # into video: FFV1 keeps all 16 bits (planar RGB), x264 the 10 it takes, and says so (it wrote 8 bits, silently)
    assert main(["correct", str(src), "-o", str(tmp_path / "o.mkv"), "--velocity", "0,0", "--readout-ms", "20", "--fps",
                 "30", "--codec", "ffv1", "--quiet"]) == 0
    with av.open(str(tmp_path / "o.mkv")) as c:
        frames = list(c.decode(video=0))
    assert len(frames) == N and frames[0].format.name == "gbrp16le"
    for k, f in enumerate(frames):
        rgb = np.dstack([plane_array(f.planes[i], np.uint16) for i in (2, 0, 1)])  # planes G, B, R
        assert np.array_equal(rgb, read_image(src / f"{k:03d}.png"))  # bit for bit
    # a gray ramp over four 8-bit levels: x264 takes 10 bits, so about 16 distinct luma levels come out, not 4-5
    ramp = tmp_path / "ramp"
    ramp.mkdir()
    for k in range(N):
        write_image(ramp / f"{k}.png", np.tile(np.linspace(32768, 33792, W).astype(np.uint16), (H, 1)))
    capsys.readouterr()
    assert main(["correct", str(ramp), "-o", str(tmp_path / "o.mp4"), "--velocity", "0,0", "--readout-ms", "20",
                 "--fps", "30", "--crf", "0"]) == 0
    assert "gbrp16le is written as yuv444p10le" in capsys.readouterr().out
    with av.open(str(tmp_path / "o.mp4")) as c:
        y = plane_array(next(c.decode(video=0)).planes[0], np.uint16)
    assert len(np.unique(y[H // 2, 8:-8])) >= 12, np.unique(y)


def test_an_encoder_without_the_inputs_layout_says_so(tmp_path, capsys):
    src, out = tmp_path / "in.mov", tmp_path / "out.mp4"
    make(src, "prores_ks", "yuv422p10le", (1, 1, 1, 1), {"profile": "3"})
    assert main(["correct", str(src), "-o", str(out), "--velocity", "0,0", "--readout-ms", "20", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "prores_ks does not go into .mp4" in printed  # the codec falls back to H.264, and says so
    fmt_out, colour_out, _, _ = probe(out)
    assert fmt_out == "yuv422p10le" and colour_out == (1, 1, 1, 1)  # libx264 keeps 4:2:2 10-bit


def test_hdr10_metadata_is_carried(tmp_path, capsys):
    """PQ HEVC with a mastering display and content light level: both come out as they went in."""
    from rsfix.media.colour import HdrMetadata

    if "libx265" not in av.codecs_available:
        pytest.skip("libx265 not in this PyAV build")
    md = "G(13250,34500)B(7500,3000)R(34000,16000)WP(15635,16450)L(10000000,1)"
    src, out = tmp_path / "hdr.mkv", tmp_path / "out.mkv"
    make(src, "libx265", "yuv420p10le", (9, 16, 9, 1),
         {"crf": "10", "x265-params": f"log-level=error:hdr10=1:master-display={md}:max-cll=1000,400"})
    assert main(["correct", str(src), "-o", str(out), "--velocity", "0,0", "--readout-ms", "20", "--quiet"]) == 0
    assert "note" not in capsys.readouterr().out
    with av.open(str(out)) as c:
        f = next(c.decode(video=0))
    assert HdrMetadata.of(f) == HdrMetadata(md, (1000, 400))
    assert (int(f.color_primaries), int(f.color_trc), int(f.colorspace)) == (9, 16, 9)


def test_an_exr_sequence_stays_float(tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    tex = textured((H + 40, W + 40), seed=4, sigma=2.0).astype(np.float32) / 255.0
    for k in range(N):
        write_image(src / f"{k:03d}.exr", np.ascontiguousarray(tex[k * 2:k * 2 + H, k * 3:k * 3 + W]))
    assert read_image(src / "000.exr").dtype == np.float32
    out = tmp_path / "out" / "%03d.exr"
    out.parent.mkdir()
    assert main(["correct", str(src), "-o", str(out), "--velocity", "0,0", "--readout-ms", "20", "--fps", "30",
                 "--quiet"]) == 0
    for k in range(N):
        a, b = read_image(src / f"{k:03d}.exr"), read_image(tmp_path / "out" / f"{k:03d}.exr")
        assert b.dtype == np.float32 and np.abs(a - b).max() < 1e-6
    # into a bare folder: OpenEXR too (its default, PNG, would clip values above 1), HDR levels kept
    write_image(src / "000.exr", np.ascontiguousarray(tex[:H, :W]) * 4, replace=True)
    assert main(["correct", str(src), "-o", str(tmp_path / "plain"), "--velocity", "0,0", "--readout-ms", "20",
                 "--fps", "30", "--quiet"]) == 0
    assert sorted(p.name for p in (tmp_path / "plain").iterdir()) == [f"{k:06d}.exr" for k in range(N)]
    assert read_image(tmp_path / "plain" / "000000.exr").max() > 1.5
    # into video: clipped at 1, and said
    assert main(["correct", str(src), "-o", str(tmp_path / "o.mkv"), "--velocity", "0,0", "--readout-ms", "20",
                 "--fps", "30", "--codec", "ffv1"]) == 0
    assert "values above 1 (HDR) are clipped" in capsys.readouterr().out


def test_rgb_to_an_encoder_without_rgb_is_converted_and_said(tmp_path, capsys):
    """Planar RGB into H.264 (no RGB in libx264): 4:4:4 YUV at the same depth, tagged BT.709, the picture
    the same to within the conversion's rounding."""
    src, out = tmp_path / "rgb.mkv", tmp_path / "out.mkv"
    make(src, "ffv1", "gbrp10le", (1, 13, 0, 2), {})
    assert main(["correct", str(src), "-o", str(out), "--velocity", "0,0", "--readout-ms", "20", "--quiet",
                 "--codec", "libx264", "--crf", "4"]) == 0
    assert "gbrp10le is written as yuv444p10le" in capsys.readouterr().out
    fmt_out, colour_out, _, _ = probe(out)
    assert fmt_out == "yuv444p10le" and colour_out[2] == 1  # BT.709 matrix
    with av.open(str(src)) as a, av.open(str(out)) as b:
        for fa, fb in zip(a.decode(video=0), b.decode(video=0)):
            x, y = (f.to_ndarray(format="rgb24").astype(np.float64) for f in (fa, fb))
            assert 10 * np.log10(255 ** 2 / np.mean((x - y) ** 2)) >= 40.0
