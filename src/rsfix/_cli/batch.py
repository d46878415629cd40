"""``rsfix batch``: many files corrected as one task each on Dask's distributed scheduler.

The client expands the inputs (globs, folders of frames), mirrors their relative paths under OUTDIR,
skips outputs that already exist (every output is written atomically, so an existing one is
complete), and submits one task per file to a local cluster (``--workers`` processes with one thread
each, OpenCV single-threaded) or to ``--scheduler ADDRESS``.  Each task runs ``rsfix correct`` on its
file with the batch's options and returns its result; a failure is that file's result, not the
batch's end.  The summary goes to ``OUTDIR/rsfix-batch.json`` and, with ``--json``, to stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import io
import json
import os
import shutil
import sys
import time
from pathlib import Path

from ..errors import InputError, RsfixError
from ..image.outputs import atomic_path, finished_outputs, mark_finished
from ..media.probe import IMAGE_EXTS, is_video_file, is_video_name
from .correct import add_correct_options, correct_input
from .flags import worded

__all__ = ["SUMMARY", "add_parser", "plan_jobs", "run_one", "cmd_batch"]

#: The summary's file name in OUTDIR.
SUMMARY = "rsfix-batch.json"
_OWN = ("inputs", "outdir", "workers", "scheduler", "func", "command", "command_line")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix batch``'s parser to the top-level parser's subparsers ``sub``."""
    b = sub.add_parser("batch", help="correct many files at once on a Dask cluster",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Correct many videos, stills and folders of frames, one task per file, on Dask's "
                                   "distributed scheduler: a local cluster of --workers processes by default, or "
                                   "--scheduler tcp://host:port. Outputs mirror the inputs' paths under OUTDIR; "
                                   "outputs already there are skipped (a rerun resumes), one failing file does not "
                                   "stop the others, and OUTDIR/rsfix-batch.json lists every file's result. Exit 0 "
                                   "only if every file was corrected. Needs pip install 'dask[distributed]'.",
                       epilog="examples:\n  rsfix batch 'clips/*.mp4' -o fixed --readout-ms 28\n"
                              "  rsfix batch shoot/ -o fixed --camera 'GoPro HERO5 Black' --workers 2 --json\n"
                              "  rsfix batch a.mov b.mov -o fixed --scheduler tcp://10.0.0.5:8786")
    b.set_defaults(func=cmd_batch)
    b.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="video, image, folder of frames, or a folder to search; globs such as 'clips/*.mp4' "
                        "(quoted) are expanded")
    b.add_argument("-o", "--outdir", required=True, metavar="OUTDIR", help="folder for the outputs (created)")
    where = b.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: the cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    add_correct_options(b)
    for action in b._actions:
        if action.dest in ("compare", "report", "motion_log", "input_format", "latency"):
            action.help = argparse.SUPPRESS  # one file's, or a live source's: refused by batch, so not offered
        elif action.dest == "json":
            action.help = "print the summary (every file's result) as JSON"
        elif action.dest == "force":
            action.help = "correct again files whose output exists (default: skip them)"
    return b


def _expand(inputs: list[str]) -> list[Path]:
    """Files and folders named or matched by a glob, in order, each once."""
    out: list[Path] = []
    for spec in inputs:
        matches = sorted(glob.glob(spec, recursive=True)) if glob.has_magic(spec) else [spec]
        if not matches:
            raise InputError(f"{spec}: matches no file")
        for m in matches:
            p = Path(m)
            if not p.exists():
                raise InputError(f"{p}: no such file or folder")
            if p not in out:
                out.append(p)
    return out


def _is_frames(folder: Path) -> bool:
    """A folder of frames: images and nothing that looks like a video (a mixed folder is searched)."""
    files = [f for f in folder.iterdir() if f.is_file() and not f.name.startswith(".")]
    return any(f.suffix.lower() in IMAGE_EXTS for f in files) and not any(is_video_name(f) for f in files)


def plan_jobs(inputs: list[str], outdir: Path) -> list[tuple[Path, Path]]:
    """``(input, output)`` per task: videos, stills and folders of frames; a folder holding no frames is
    searched for those; outputs mirror the inputs' paths relative to their common folder."""
    jobs: list[Path] = []
    done = outdir.resolve()

    def earlier_output(f: Path) -> bool:  # OUTDIR inside a searched folder: its files are this batch's outputs
        return f.resolve().is_relative_to(done)

    for p in _expand(inputs):
        if p.is_dir() and earlier_output(p):
            continue
        if p.is_dir() and not _is_frames(p):
            # by extension too: a broken video is then reported as failed, not left out unseen
            jobs += sorted(f for f in p.rglob("*") if f.is_file() and not f.name.startswith(".") and (
                f.suffix.lower() in IMAGE_EXTS or is_video_name(f) or is_video_file(f)) and f.name != SUMMARY
                and not earlier_output(f))
        else:
            jobs.append(p)
    if not jobs:
        raise InputError("no videos, images or folders of frames among the inputs")
    parents = [str(j.resolve().parent) for j in jobs]
    root = Path(os.path.commonpath(parents))
    pairs = [(j, outdir / j.resolve().relative_to(root)) for j in jobs]
    outs = [o for _, o in pairs]
    for j, o in pairs:
        if o.resolve() == j.resolve():
            raise InputError(f"{j}: the output would replace the input: choose another OUTDIR")
    if len(set(outs)) != len(outs):
        raise InputError("two inputs would write the same output: give inputs with different names")
    return pairs


def run_one(options: dict, source: str, output: str) -> dict:
    """One file through ``rsfix correct`` with the batch's ``options`` (a worker's task): its result."""
    import cv2

    cv2.setNumThreads(1)  # one core per worker: the workers are the parallelism
    args = argparse.Namespace(**options)
    args.input, args.output, args.quiet, args.report = source, output, True, None
    Path(output).parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = {"input": source, "output": output}
    said = io.StringIO()  # the file's warnings, named with the file by the batch (a worker's stderr names none)
    with contextlib.redirect_stderr(said):
        try:
            done = correct_input(args)
            result.update(status="ok", frames=done.frames, readout_ms=done.readout_ms,
                          readout_source=done.readout_source)
        except RsfixError as e:
            result.update(status="failed", reason=worded(e))
        except OSError as e:
            result.update(status="failed", reason=f"{e.strerror or e}" + (f": {e.filename}" if e.filename else ""))
        except Exception as e:  # an rsfix bug: the file fails, the batch goes on
            result.update(status="failed", reason=f"internal error: {type(e).__name__}: {e}")
    warnings = [ln.removeprefix("rsfix: warning: ") for ln in said.getvalue().splitlines()
                if ln.startswith("rsfix: warning: ")]
    if warnings:
        result["warnings"] = warnings
    result["seconds"] = round(time.perf_counter() - t0, 3)
    return result


def _client(args: argparse.Namespace):
    try:
        import logging

        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise InputError("rsfix batch runs on Dask's distributed scheduler, which is not installed: "
                         "pip install 'dask[distributed]' (in a checkout of rsfix: pip install '.[batch]')") from None
    if args.scheduler:
        try:
            return Client(args.scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as e:
            raise InputError(f"--scheduler {args.scheduler}: no Dask scheduler answers there ({e})") from None
    import signal
    import threading

    n = args.workers or os.cpu_count() or 1
    # the worker processes are started ignoring Ctrl-C (an ignored signal stays ignored in a child): a Ctrl-C or
    # `timeout -s INT` reaches the whole process group, and this process stops them (their tracebacks are no news)
    main_thread = threading.current_thread() is threading.main_thread()  # (not _cli.main's: it imports this module)
    before = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.CRITICAL)  # each file's failure is in its result
    finally:
        if before is not None:
            signal.signal(signal.SIGINT, before)
    return Client(cluster), cluster


def _previous(outdir: Path) -> tuple[dict, dict | None]:
    """The results of the last run into ``outdir`` that succeeded, by input (its resolved path; frames, readout,
    seconds), and the options it ran with."""
    try:
        doc = json.loads((outdir / SUMMARY).read_text())
        return ({str(Path(r["input"]).resolve()): {k: v for k, v in r.items() if k not in ("status", "reason")}
                 for r in doc.get("results", []) if r.get("status") in ("ok", "skipped")}, doc.get("options"))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}, None


def _comparable(options: dict) -> dict:
    """The options that change an output (not --force, --json, --quiet)."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in sorted(options.items())
            if k not in ("force", "json", "quiet", "command_line")
            and isinstance(v, (str, int, float, bool, tuple, list, type(None)))}


def _remove_partial(outdir: Path) -> None:
    """What interrupted workers left: the atomic writers' temporary files and folders (``.NAME.*.part*``), and
    the output folders that were made for files not finished (left empty)."""
    for p in outdir.rglob(".*.part*"):
        shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink(missing_ok=True)
    for d in sorted((p for p in outdir.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
        try:
            d.rmdir()  # only if empty
        except OSError:
            pass


def _progress(done: int, total: int, failed: int, frames: int, quiet: bool) -> None:
    if not quiet and sys.stderr.isatty():
        print(f"\rfiles {done}/{total} done ({failed} failed), {frames} frames", end="", file=sys.stderr, flush=True)


def _shown(name: str) -> str:
    """``name`` as valid UTF-8: bytes that are not UTF-8 (lone surrogates in Python) become replacement
    characters."""
    return name.encode("utf-8", "surrogateescape").decode("utf-8", "replace")


def _result(fut, source: str, output: str) -> dict:
    """A finished task's result; a task whose worker died each time it ran it (killed, or out of memory: Dask
    retries a task whose worker dies, ``distributed.scheduler.allowed-failures`` times) fails with that reason."""
    try:
        return fut.result()
    except Exception as e:  # the task did not return: its worker process died under it
        from dask.distributed import KilledWorker

        died = isinstance(e, KilledWorker)
        why = ("the worker process correcting it died each time it was tried (killed, or out of memory: try "
               "fewer --workers, or a smaller --frames)") if died else f"its task failed: {type(e).__name__}: {e}"
        return {"input": source, "output": output, "status": "failed", "reason": why}


def _run(args, todo, options) -> list[dict]:
    """Submit the tasks and gather their results as they finish."""
    from dask.distributed import as_completed

    client, cluster = _client(args)
    results: list[dict] = []
    try:
        # the task's key is text the scheduler sends as UTF-8: a file name that is not (its bytes carried as lone
        # surrogates) is shown with replacement characters there, and kept exact in the task's arguments
        futures = [client.submit(run_one, options, str(s), str(o), key=f"rsfix-{i}-{_shown(s.name)}", pure=False)
                   for i, (s, o) in enumerate(todo)]
        inputs = {f.key: (str(src), str(out)) for f, (src, out) in zip(futures, todo)}
        for fut in as_completed(futures):
            results.append(_result(fut, *inputs[fut.key]))
            _progress(len(results), len(todo), sum(r["status"] == "failed" for r in results),
                      sum(r.get("frames") or 0 for r in results), args.quiet)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results


def _name_finished(todo, started: float) -> None:
    """Mark the outputs of ``todo`` that a worker moved into place since ``started`` (wall clock) as finished, for a
    stopped batch's message, whether or not their results were gathered."""
    named = set(finished_outputs())
    for _, o in todo:
        if o not in named and o.exists() and o.stat().st_mtime >= started - 1:
            mark_finished(o)


def cmd_batch(args: argparse.Namespace) -> int:
    """Correct many files, one task each, on Dask's distributed scheduler; exit 1 if any failed."""
    for flag, value in (("--compare", args.compare), ("--report", args.report), ("--motion-log", args.motion_log)):
        if value:
            raise InputError(f"{flag} names one file: it is for rsfix correct; a batch's results are in "
                             f"OUTDIR/{SUMMARY}")
    for flag, value in (("--gyro", getattr(args, "gyro", None)), ("--frame-times", getattr(args, "frame_times", None))):
        if value:
            raise InputError(f"{flag} belongs to one clip: it is for rsfix correct (a batch reads each camera file's "
                             "own gyro)")
    if getattr(args, "input_format", None) or getattr(args, "latency", None):
        raise InputError(f"--{'input-format' if getattr(args, 'input_format', None) else 'latency'} is for a live "
                         "source: a batch corrects files; give the source to rsfix correct")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: give at least 1")
    outdir = Path(args.outdir)
    if outdir.exists() and not outdir.is_dir():
        raise InputError(f"{outdir}: not a folder: -o takes the folder the outputs go to")
    pairs = plan_jobs(args.inputs, outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    options = {k: v for k, v in vars(args).items() if k not in _OWN}
    todo = [(s, o) for s, o in pairs if args.force or not o.exists()]
    before, old_options = _previous(outdir)
    skipped = [{**before.get(str(s.resolve()), {}), "input": str(s), "output": str(o), "status": "skipped",
                "reason": "already done"} for s, o in pairs if (s, o) not in todo]
    changed = bool(skipped) and old_options is not None and old_options != _comparable(options)
    t0, started = time.perf_counter(), time.time()
    try:
        results = _run(args, todo, options) if todo else []
    except BaseException:  # stopped: the outputs the workers moved into place, gathered or not, are named
        _name_finished(todo, started)
        raise
    finally:  # Ctrl-C, SIGTERM, a worker killed under a file: what was being written when it stopped goes
        _remove_partial(outdir)
    order = {str(s): i for i, (s, _) in enumerate(pairs)}
    results = sorted(results + skipped, key=lambda r: order[r["input"]])
    failed = [r for r in results if r["status"] == "failed"]
    summary = {"outdir": str(outdir), "options": _comparable(options),
               "files": len(results), "ok": sum(r["status"] == "ok" for r in results),
               "failed": len(failed), "skipped": len(skipped), "seconds": round(time.perf_counter() - t0, 3),
               "results": results}
    with atomic_path(outdir / SUMMARY, replace=True) as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    if not args.quiet and sys.stderr.isatty():
        print(file=sys.stderr)
    for r in results:
        for w in r.get("warnings", ()):
            print(f"warning: {r['input']}: {w}", file=sys.stderr)
    if changed:
        print(f"warning: {len(skipped)} outputs already in {outdir} were made with other options; they were kept "
              "(--force corrects them again with these)", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
    else:
        for r in failed:
            reason = r["reason"].removeprefix(f"{r['input']}: ")  # the path once
            print(f"failed: {r['input']}: {reason}")
        print(f"{summary['ok']} corrected, {len(failed)} failed, {len(skipped)} already done "
              f"in {summary['seconds']:.1f} s; summary: {outdir / SUMMARY}")
    return 1 if failed else 0
