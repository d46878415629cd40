"""``rsfix batch`` (issue #15) on a local Dask cluster of 2 workers: small clips, one of them broken."""

import json
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from helpers import clip_frames, make_clip, textured

from rsfix._cli.main import main
from rsfix.sim.simulate import MotionPath
from rsfix.media.source import VideoSource

pytest.importorskip("distributed")


@pytest.fixture()
def inputs(tmp_path):
    d = tmp_path / "shoot"
    (d / "day2").mkdir(parents=True)
    frames, _, _ = clip_frames(textured(), MotionPath.constant((200.0, 30.0)), 6)
    for name in ("a.mp4", "day2/b.mp4"):
        make_clip(d / name, frames)
    (d / "broken.mp4").write_bytes((d / "a.mp4").read_bytes()[:3000])
    return d


def summary(out):
    return json.loads((out / "rsfix-batch.json").read_text())


def test_batch_corrects_each_file_reports_failures_and_resumes(inputs, tmp_path, capsys, monkeypatch):
    out = tmp_path / "fixed"
    assert main(["batch", str(inputs), "-o", str(out), "--readout-ms", "20", "--workers", "2", "--quiet"]) == 1
    doc = summary(out)
    by = {r["input"].split("shoot/")[1]: r for r in doc["results"]}
    assert doc["ok"] == 2 and doc["failed"] == 1 and by["broken.mp4"]["status"] == "failed"
    assert "corrupt" in by["broken.mp4"]["reason"] or "readable" in by["broken.mp4"]["reason"]
    assert by["a.mp4"]["frames"] == 6 and by["a.mp4"]["readout_ms"] == 20.0
    with VideoSource(out / "day2" / "b.mp4") as v:  # the inputs' relative paths
        assert v.info.frames == 6
    assert not (out / "broken.mp4").exists() and not list(out.rglob(".*part*"))
    printed = capsys.readouterr().out
    assert "failed: " in printed and "2 corrected, 1 failed, 0 already done" in printed, printed
    # a rerun skips what is done (and keeps its results, the inputs now given relative); --json prints the summary
    monkeypatch.chdir(inputs.parent)
    assert main(["batch", "shoot/*.mp4", "shoot/day2", "-o", str(out), "--readout-ms", "20",
                 "--workers", "2", "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["skipped"] == 2 and doc["failed"] == 1
    assert {r["status"] for r in doc["results"] if "broken" not in r["input"]} == {"skipped"}
    assert all(r.get("frames") == 6 for r in doc["results"] if r["status"] == "skipped")
    # other options: the outputs are kept, and that is said
    assert main(["batch", str(inputs / "*.mp4"), "-o", str(out), "--readout-ms", "30", "--workers", "2",
                 "--quiet"]) == 1
    assert "made with other options" in capsys.readouterr().err


def test_batch_refuses_per_file_options_and_bad_inputs(inputs, tmp_path, capsys):
    out = tmp_path / "fixed"
    assert main(["batch", str(inputs), "-o", str(out), "--readout-ms", "20", "--report", "r.html"]) == 1
    assert "--report names one file" in capsys.readouterr().err
    assert main(["batch", str(tmp_path / "nothing*.mp4"), "-o", str(out), "--readout-ms", "20"]) == 1
    assert "matches no file" in capsys.readouterr().err
    assert main(["batch", str(inputs / "a.mp4"), "-o", str(inputs), "--readout-ms", "20"]) == 1
    assert "would replace the input" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # the refused options are not offered either
        main(["batch", "--help"])
    shown = capsys.readouterr().out
    offered = {line.split()[0].rstrip(",") for line in shown.splitlines() if line.lstrip().startswith("--")}
    assert "--readout-ms" in offered and not offered & {"--report", "--compare", "--motion-log", "--input-format",
                                                        "--latency"}


def test_an_outdir_inside_the_searched_folder_is_not_an_input(inputs):
    from rsfix._cli.batch import plan_jobs

    out = inputs / "fixed"
    (out / "day2").mkdir(parents=True)
    for name in ("a.mp4", "day2/b.mp4"):  # a first run's outputs
        (out / name).write_bytes((inputs / name).read_bytes())
    for given in ([str(inputs)], [str(inputs / "*")]):
        pairs = plan_jobs(given, out)
        assert sorted(str(j.relative_to(inputs)) for j, _ in pairs) == ["a.mp4", "broken.mp4", "day2/b.mp4"], pairs
        assert all(o.parent in (out, out / "day2") for _, o in pairs)  # not fixed/fixed/...


def test_interrupting_a_batch_leaves_no_partial_output(tmp_path):
    d = tmp_path / "many"
    d.mkdir()
    import cv2

    scene = cv2.resize(textured(), (1000, 800))
    frames = [cv2.resize(f, (640, 480)) for f in clip_frames(scene, MotionPath.constant((200.0, 30.0)), 30)[0]]
    make_clip(d / "c0.mp4", frames)
    (d / "sub").mkdir()
    for k in range(1, 6):  # some in a subfolder: its output folder is made when a worker starts on one
        (d / ("sub" if k > 3 else "") / f"c{k}.mp4").write_bytes((d / "c0.mp4").read_bytes())
    out = tmp_path / "fixed"
    p = subprocess.Popen([sys.executable, "-m", "rsfix", "batch", str(d), "-o", str(out), "--readout-ms", "20",
                          "--workers", "2", "--model", "dense"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and not (out.exists() and list(out.rglob(".*part*"))):
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert not list(out.rglob(".*part*")), list(out.rglob("*"))
    assert not [q for q in out.rglob("*") if q.is_dir() and not any(q.iterdir())], list(out.rglob("*"))  # no empty
    assert b"distributed" not in err and b"Traceback" not in err, err.decode()[-2000:]  # Dask's shutdown noise


def test_a_name_that_is_not_utf8_and_warnings_named_by_file(tmp_path, capsys):
    """A file name with a Latin-1 byte goes through Dask (its task key is shown with a replacement character) and
    the summary is written; each file's warnings come back named with its file (a worker's stderr named none)."""
    import os

    d = tmp_path / "in"
    d.mkdir()
    frames, _, _ = clip_frames(textured(), MotionPath.constant((200.0, 30.0)), 5)
    name = os.fsdecode(os.fsencode(str(d)) + b"/caf\xe9.mp4")
    make_clip(name, frames)
    out = tmp_path / "out"
    assert main(["batch", str(d), "-o", str(out), "--workers", "1", "--quiet"]) == 0  # no readout: assumed
    doc = summary(out)
    assert doc["ok"] == 1 and doc["results"][0]["readout_source"] == "assumed"
    assert any("readout time is assumed" in w for w in doc["results"][0]["warnings"])
    err = capsys.readouterr().err
    assert "warning: " in err and "caf" in err and "readout time is assumed" in err
    assert os.path.exists(os.fsencode(str(out)) + b"/caf\xe9.mp4")


def _workers(pid: int) -> list[int]:
    """The Dask worker processes below process ``pid`` (multiprocessing's spawned children), from /proc."""
    from pathlib import Path

    kids: dict[int, list[int]] = {}
    for st in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = st.read_text().rsplit(")", 1)[1].split()
            kids.setdefault(int(fields[1]), []).append(int(st.parent.name))
        except (OSError, IndexError, ValueError):
            continue
    out, todo = [], [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            todo.append(c)
            try:
                cmd = (Path("/proc") / str(c) / "cmdline").read_bytes()
            except OSError:
                continue
            if b"spawn_main" in cmd:
                out.append(c)
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the workers through /proc")
@pytest.mark.parametrize("allowed", [3, 0])
def test_a_worker_killed_in_the_middle_of_a_file(tmp_path, allowed):
    """SIGKILL of the worker correcting a file (as the kernel's OOM killer sends): Dask retries the file on a
    restarted worker and it finishes (nothing partial left); where retries are not allowed
    (``distributed.scheduler.allowed-failures`` 0: a worker that dies each time), that file fails with the reason
    in rsfix-batch.json, the other one is corrected, exit 1."""
    import os

    import cv2

    d = tmp_path / "in"
    d.mkdir()
    scene = cv2.resize(textured(), (1000, 800))
    frames = [cv2.resize(f, (640, 480)) for f in clip_frames(scene, MotionPath.constant((200.0, 30.0)), 40)[0]]
    make_clip(d / "a.mp4", frames)
    (d / "b.mp4").write_bytes((d / "a.mp4").read_bytes())
    out = tmp_path / "fixed"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": str(allowed)}
    p = subprocess.Popen([sys.executable, "-m", "rsfix", "batch", str(d), "-o", str(out), "--readout-ms", "20",
                          "--workers", "2", "--model", "dense", "--json"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env=env)
    deadline = time.time() + 90
    while time.time() < deadline and len(list(out.rglob(".*part*")) if out.exists() else []) < 2:
        time.sleep(0.05)  # both workers are writing: each has its file
    victims = _workers(p.pid)
    assert len(victims) == 2, victims
    os.kill(victims[0], signal.SIGKILL)  # one of them
    stdout, err = p.communicate(timeout=240)
    doc = summary(out)
    assert not list(out.rglob(".*part*")), list(out.rglob("*"))
    if allowed:
        assert p.returncode == 0, err.decode()[-2000:]
        assert doc["ok"] == 2
        for name in ("a.mp4", "b.mp4"):
            with VideoSource(out / name) as v:
                assert sum(1 for _ in v.frames()) == 40
    else:
        assert p.returncode == 1, err.decode()[-2000:]
        bad = [r for r in doc["results"] if r["status"] == "failed"]
        assert len(bad) == 1 and "worker process correcting it died" in bad[0]["reason"], doc
        assert doc["ok"] == 1 and not (out / Path(bad[0]["output"]).name).exists()
