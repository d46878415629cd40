"""``--report FILE.html`` (issue #15): self-contained pages, checked in a real browser."""

import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from helpers import textured

from rsfix import MotionPath, SensorTiming
from rsfix._cli.main import main
from rsfix.image.io import read_image, write_image
from rsfix.sim.simulate import render_clip

pytest.importorskip("matplotlib")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep")
    t = SensorTiming.from_readout_fraction(180, 240, 0.8, 30.0)
    pairs = list(render_clip(textured((400, 520), seed=3), MotionPath.shake((4.0,), (3.0,), 12, 30.0,
                                                                          pan_px_s=(150.0, 30.0)), t, 12))
    src = d / "in"
    src.mkdir()
    for k, (rs, gs) in enumerate(pairs):
        write_image(src / f"{k:03d}.png", rs)
    return d, src, pairs


def self_contained(page: str) -> None:
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", page), "fetches something"
    assert "<link" not in page and "@import" not in page and "url(http" not in page


def test_video_report(clip, capsys):
    d, src, _ = clip
    out, rep = d / "out.mp4", d / "video.html"
    assert main(["correct", str(src), "-o", str(out), "--fps", "30", "--readout-fraction", "0.8", "--stabilize",
                 "--quiet", "--report", str(rep)]) == 0
    page = rep.read_text()
    self_contained(page)
    assert page.count("data:image/png;base64,") == 2  # the motion chart and the stabilised path
    # 3 frames before / after (before left of the line), and where each correction moved the picture
    assert page.count('alt="before"') == 3 and page.count("data:image/jpeg;base64,") == 9
    assert "left of the line: before; right: after" in page and page.count("|after - before| x4</figcaption>") == 3
    assert page.count("<tr>") >= 12 + 1 and "stabilised" in page and "0.5 s" in page
    assert "--readout-fraction 0.8 --stabilize" in page  # the command as typed
    # the L1 path with a dynamic zoom: the report gives the crop bound and the zoom's range
    assert main(["correct", str(src), "-o", str(d / "l1.mp4"), "--fps", "30", "--readout-fraction", "0.8",
                 "--stabilize-path", "l1", "--zoom", "dynamic", "--quiet", "--report", str(d / "l1.html")]) == 0
    page = (d / "l1.html").read_text()
    assert "L1 path (crop at most 10 %)" in page and "dynamic: " in page and ", mean " in page


def test_still_and_eval_reports(clip, tmp_path):
    d, src, pairs = clip
    rep = tmp_path / "still.html"
    assert main(["correct", str(src / "001.png"), "-o", str(tmp_path / "s.png"), "--preview", str(src / "000.png"),
                 str(src / "001.png"), "--fps", "30", "--readout-fraction", "0.8", "--report", str(rep)]) == 0
    page = rep.read_text()
    self_contained(page)
    assert "Motion vectors of the windows" in page and page.count("data:image/jpeg;base64,") == 3
    summary = dict(re.findall(r"<th class=l>([^<]*)</th><td class=l>([^<]*)</td>", page))
    assert re.fullmatch(r"\([+-]\d+\.\d, [+-]\d+\.\d\)", summary["velocity (px/s)"]), summary  # it showed "-"
    assert "(given) at 30 fps" in summary["readout"] and summary["anchor"] == "middle", summary
    seq = tmp_path / "seqs" / "a"
    seq.mkdir(parents=True)
    for k in (0, 1):
        write_image(seq / f"rs_{k}.png", pairs[k][0])
    write_image(seq / "gs_1.png", pairs[1][1])
    for model, shown in (("global", ["global"]), ("dense", ["dense"]), ("both", ["global", "dense"])):
        rep = tmp_path / f"eval-{model}.html"
        assert main(["eval", str(tmp_path / "seqs"), "--readout-fraction", "0.8", "--model", model, "--quality",
                     "fast", "--report", str(rep)]) == 0
        page = rep.read_text()
        self_contained(page)
        assert ">a<" in page and ">mean<" in page and page.count("data:image/jpeg;base64,") == 1
        assert re.findall(r"<th>([^<]*)</th>", page) == ["sequence", "truth", "PSNR RS", *(f"PSNR {m}" for m in shown),
                                                         "SSIM RS", *(f"SSIM {m}" for m in shown), "note"]
        assert f"RS, corrected ({', '.join(shown)}), truth" in page  # the models' pictures only


def test_report_refuses_what_it_cannot_do(clip, tmp_path, capsys, monkeypatch):
    d, src, _ = clip
    assert main(["correct", str(src), "-o", str(tmp_path / "o.mp4"), "--fps", "30", "--readout-ms", "20",
                 "--report", str(tmp_path / "r.pdf")]) == 1
    assert "give a file name ending in .html" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if not installed
    assert main(["correct", str(src), "-o", str(tmp_path / "o.mp4"), "--fps", "30", "--readout-ms", "20",
                 "--report", str(tmp_path / "r.html")]) == 1
    assert "pip install matplotlib" in capsys.readouterr().err
    assert not (tmp_path / "o.mp4").exists()  # refused before any work


def screenshot(page, tmp_path, name):
    """A headless Chromium screenshot of ``page`` and what it logged (console messages included)."""
    png = tmp_path / f"{name}.png"
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                        "--enable-logging=stderr", "--v=0", "--window-size=1200,1600", f"--screenshot={png}",
                        page.as_uri()], capture_output=True, text=True, timeout=120)
    assert png.exists(), r.stderr[-2000:]
    return read_image(png), r.stderr


def console_errors(log: str) -> list[str]:
    return [line for line in log.splitlines() if "CONSOLE" in line and ("Uncaught" in line or "rror" in line)]


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (.ci/run installs Debian's chromium)")
def test_the_report_renders_in_a_browser(clip, tmp_path):
    d, src, _ = clip
    rep = tmp_path / "video.html"
    assert main(["correct", str(src), "-o", str(tmp_path / "out.mp4"), "--fps", "30", "--readout-fraction", "0.8",
                 "--quiet", "--report", str(rep)]) == 0
    img, log = screenshot(rep, tmp_path, "report")
    assert not console_errors(log), console_errors(log)
    gray = img[..., :3].mean(axis=2)
    assert gray.std() > 20  # not blank
    # the chart: a wide band below the summary with drawn lines (not page background), and the frames
    busy_rows = (np.abs(np.diff(gray, axis=1)) > 30).sum(axis=1)
    assert (busy_rows > 20).sum() > 300, (busy_rows > 20).sum()
    # the check itself can fail: a page with a script error is caught
    bad = tmp_path / "bad.html"
    bad.write_text("<!doctype html><html><body><p>x</p><script>nosuchfunction()</script></body></html>")
    _, log = screenshot(bad, tmp_path, "bad")
    assert console_errors(log)


def test_a_file_name_that_is_not_utf8_gets_its_report(tmp_path, texture):
    """A name with a Latin-1 byte (Python carries it as a lone surrogate): the report is written as UTF-8, the
    name shown with a replacement character (it was an internal error after the video was written)."""
    import os

    from tests.helpers import clip_frames, make_clip

    rs, _, _ = clip_frames(texture, MotionPath.constant((120.0, 0.0)), 6)
    src = os.fsdecode(os.fsencode(str(tmp_path)) + b"/caf\xe9.mp4")
    make_clip(src, rs)
    out, rep = src.replace(".mp4", "-out.mp4"), src.replace(".mp4", ".html")
    assert main(["correct", src, "-o", out, "--readout-ms", "20", "--report", rep, "--quiet"]) == 0
    with open(os.fsencode(rep), "rb") as f:
        text = f.read().decode("utf-8")  # valid UTF-8
    assert "caf\ufffd.mp4" in text and os.path.exists(os.fsencode(out))
