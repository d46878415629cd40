"""``rsfix`` command line: argument parsing and error reporting."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import threading

from .. import __version__
from ..errors import NoReliableMotion, RsfixError
from ..image.outputs import finished_outputs, remove_partial_outputs
from ..options import (AFFINES, ANCHORS, BORDERS, DEFAULT_MAX_CROP, DEFAULT_STRENGTH_S, INTERPOLATIONS, LATENCIES,
                       METHODS, MODELS, QUALITIES, SCALERS, SCANS, STABILIZE_PATHS, TRAJECTORIES)
from . import batch, commands
from .args import (add_timing_options, rates, fix_negative_values, frame_rate, percent, positive_int, positive_seconds,
                   seconds, size_pair, vector)
from .cameras import add_cameras_parser
from .reports import add_report_parsers

DESCRIPTION = """\
Remove rolling-shutter distortion (skew and stretch from a CMOS sensor's row-by-row
readout) from photos and video. Motion is measured with the paper's detector (16
template windows, Lucas-Kanade, PMVselect) and removed with an exact affine model
(--model global), or per pixel from optical flow (--model dense, for real footage).

Conventions: x right, y down, pixels; motion (dx, dy) means content at (x, y) in the
first frame is at (x + dx, y + dy) in the second; velocity is in pixels per second.
"""

EPILOG = """\
examples:
  rsfix demo                                  simulate, detect and correct the sample photo
  rsfix motion prev.png curr.png --json       measure global and per-window motion
  rsfix correct shot.png -o fixed.png --preview prev.png curr.png --fps 30 --readout-fraction 0.9
  rsfix correct shot.png -o fixed.png --velocity -12.5,3 --readout-ms 30
  rsfix correct clip.mp4 -o fixed.mp4 --readout-fraction 0.9 --model dense --zoom 1.05
  rsfix correct drive.mp4 -o fixed.mp4 --readout-ms 28 --model dense --trajectory rigid+accelerating --fov 70
  rsfix simulate photo.png -o rs_%02d.png --velocity 300,0 --fps 30 --readout-ms 30
  rsfix bench paper --plot fig9.png           the paper's Table I / Fig. 9 on exact simulation
  rsfix eval ../shared/data/rs-pairs/fastec --readout-fraction 1.0 --sheet sheet.png
  rsfix cameras gopro hero5                   readout times and fields of view of a camera's modes
  rsfix correct clip.mp4 -o fixed.mp4 --camera "sony a7s iii"
"""


CORRECT_DESCRIPTION = """\
Correct INPUT for rolling shutter. For a still image, motion is measured on two preview frames
(--preview, the paper's capture mode: the preview may be smaller than INPUT) or given
(--velocity). For a video file (detected by its content) or an image sequence, motion is
measured between each frame and its neighbours; audio and other streams are copied, timestamps
and rotation kept. OUTPUT is written atomically, never over INPUT.
"""

CORRECT_EPILOG = """\
examples:
  still, motion from two preview frames (capture mode), the paper's global model:
    rsfix correct shot.png -o fixed.png --preview prev.png curr.png --fps 30 --readout-ms 28
  a frame of a burst corrected with the frame before it, per-pixel motion:
    rsfix correct f2.png -o fixed.png --preview f1.png f2.png --fps 30 --readout-ms 28 --model dense
  hand-held video, per-pixel motion, a small fixed zoom to hide the borders:
    rsfix correct clip.mp4 -o fixed.mp4 --readout-fraction 0.9 --model dense --zoom 1.05
  footage from a moving car (points speed up as they stream away from where it is heading):
    rsfix correct drive.mp4 -o fixed.mp4 --readout-ms 28 --model dense --trajectory rigid+accelerating --fov 70
  a vibrating camera (jello: the motion changes within each frame):
    rsfix correct shaky.mp4 -o fixed.mp4 --readout-ms 28 --trajectory path
  also stabilise, in the same warp (Gaussian path, zoom auto); or the L1 path, still where it can, zoom per frame:
    rsfix correct walk.mp4 -o steady.mp4 --readout-ms 28 --stabilize
    rsfix correct walk.mp4 -o steady.mp4 --readout-ms 28 --stabilize-path l1 --zoom dynamic
  a webcam, live (each frame written once the next is read; Ctrl-C ends it and keeps what was read):
    rsfix correct /dev/video0 --input-format v4l2 -o live.mkv --readout-ms 30
"""


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line, with where to read more (not the whole usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_correct_options(c: argparse.ArgumentParser) -> None:
    """The options of ``rsfix correct`` (all but INPUT and OUTPUT); ``rsfix batch`` takes them too."""
    src = c.add_mutually_exclusive_group()
    src.add_argument("--preview", nargs=2, metavar=("PREV", "CURR"),
                     help="still image: two consecutive preview frames to measure motion on (needs --fps)")
    src.add_argument("--velocity", type=vector, metavar="VX,VY",
                     help="content velocity in pixels per second of INPUT's grid (turned as --scan says), e.g. "
                          "-12.5,3 (for a video: the same for every frame, motion detection skipped)")
    add_timing_options(c, camera=True)
    c.add_argument("--preview-readout-ms", type=float, metavar="MS",
                   help="readout time of the preview frames, if not the same as INPUT's")
    c.add_argument("--anchor", choices=ANCHORS, default="middle",
                   help="which row's instant the result shows: middle (default, halves the largest shift) "
                        "or top (the paper)")
    c.add_argument("--interp", choices=INTERPOLATIONS, default="linear",
                   help="sampling (default linear; the paper used nearest)")
    c.add_argument("--border", choices=BORDERS, default="replicate",
                   help="what fills pixels whose source lies outside INPUT (default replicate)")
    c.add_argument("--model", choices=MODELS, default="global",
                   help="global: one velocity for the frame, the paper's model (default); dense: a velocity per "
                        "pixel from optical flow, the choice for real footage with rotation, parallax or moving "
                        "objects (needs measured motion: --preview, or a video)")
    c.add_argument("--quality", choices=QUALITIES, default="balanced",
                   help="dense flow quality: fast (DIS fast preset, started from the coarse translation where the "
                        "motion is large; neighbours only fill what the frame missed: about 50 pairs per second at "
                        "640x480, a 640x480 video about 30 fps end to end), balanced (default: DIS after a "
                        "homography pre-alignment, neighbours' views blended in: about 10 pairs per second), best "
                        "(at full resolution with a forward-backward check: about 3 per second). Speeds and PSNR: "
                        "the README's table")
    c.add_argument("--trajectory", choices=TRAJECTORIES, default="auto",
                   help="how each pixel moves between its row's instant and the anchor's: auto (default): in video "
                        "with the global model, path for the frames whose motion changes within the frame (shake, "
                        "vibration) and constant for the others, chosen per frame and written to --motion-log; "
                        "with the dense model, accelerating for every frame with a neighbour on each side "
                        "(constant at the ends of each shot); elsewhere constant; constant: with its measured "
                        "velocity; rigid (dense model; video, or a "
                        "still given as its own second --preview frame): along the path of a static scene seen by a "
                        "camera moving at constant 3D velocity, for footage from a vehicle or a walker; accelerating "
                        "(video, either model): the velocity changes linearly in time, measured from the frame "
                        "before and after; rigid+accelerating (dense model): accelerating where a frame has a "
                        "neighbour on each side, rigid at the ends of each shot and for a still: auto with rigid "
                        "at the ends, for vehicle footage (three real driving frames: 28.01 dB, auto 27.93, "
                        "constant 27.76); path (video, global model): "
                        "every row along the camera's path fitted "
                        "finer than the frame from bands of rows over several frames (jello; simulated 2-10 Hz: "
                        "92-100 %% of the exact correction's gain)")
    c.add_argument("--fov", type=float, metavar="DEG",
                   help="horizontal field of view of the lens in degrees (over INPUT's stored width): the camera's "
                        "pan and tilt then move off-centre pixels as a pinhole's, in the global model's rotation "
                        "field and its sub-frame path (jello) (a camera that turns; one that slides sideways, as "
                        "from a car's side window, moves them evenly: leave it out) and --trajectory rigid or "
                        "rigid+accelerating (a phone's main camera is about 65-75; a dashcam's or action camera's "
                        "fisheye goes in --lens, whose distortion this pinhole model lacks: a fisheye's field of "
                        "view here makes things worse). "
                        "Default: in video, estimated from the pans (the log's focal_px), else a narrow-angle model")
    c.add_argument("--lens", metavar="FILE",
                   help="the lens's profile (Gyroflow JSON, OpenCV fisheye model): the motion is measured and the "
                        "rotation corrected in its undistorted geometry, and the lens's geometry written back "
                        "(action cameras, drones; a simulated 117-degree fisheye: 98-100 %% of the exact gain, "
                        "88-98 %% without); its frame_readout_time, where it has one, is the readout unless one is "
                        "given. Default: the camera table's lens with --camera")
    c.add_argument("--undistort", action="store_true",
                   help="with a lens: write the undistorted (rectilinear) picture instead of the lens's geometry")
    c.add_argument("--affine", choices=AFFINES, default="exact",
                   help="global model's matrix: exact (default) or the paper's first-order Eq. 10 (needs --anchor top)")
    c.add_argument("--scaler", choices=SCALERS, default="exact",
                   help="displacement to velocity: exact (default) or the paper's v = D F")
    add_motion_options(c)
    f = c.add_argument_group("framing (stills and video)")
    f.add_argument("--scan", choices=SCANS,
                   help="readout direction of the sensor as the picture is stored (default top-to-bottom, or the "
                        "camera table's with --camera; portrait or rotated mounts differ). --velocity and the "
                        "reported motion are then in the readout's grid: flipped or transposed (docs/conventions.md)")
    f.add_argument("--zoom", metavar="auto|dynamic|Z",
                   help="zoom about the centre to hide the borders the correction leaves undefined: 'auto' (video: the "
                        "smallest fixed zoom for the whole clip, sized from the global model's motion), 'dynamic' "
                        "(video: each frame's own, changing slowly: never below what hides that frame's borders, "
                        "so calm stretches are cropped less) or a factor from 1 to 4 (default: none, see --border; "
                        "with --stabilize: auto)")
    v = c.add_argument_group("video (INPUT a video file, a folder of images or a pattern like frames/%05d.png)")
    v.add_argument("--no-smooth", action="store_true",
                   help="use each frame's two neighbour estimates as they are (default: each estimate is checked "
                        "against a robust line through its neighbours' and dropped if it disagrees by more than "
                        "they vary among themselves, so one bad estimate does no harm and a vibrating camera's "
                        "estimates are kept)")
    v.add_argument("--stabilize", nargs="?", type=seconds, const=DEFAULT_STRENGTH_S, metavar="SECONDS",
                   help="also stabilise, in the same warp: the camera's path is smoothed by a Gaussian of SECONDS "
                        f"(its standard deviation, up to 10; default {DEFAULT_STRENGTH_S:g}: larger holds the view "
                        "steadier and "
                        "crops more) and each frame is moved onto it, its roll too where the camera rolls; the zoom "
                        "is then 'auto' unless --zoom is given; cuts restart the smoothing")
    v.add_argument("--stabilize-path", choices=STABILIZE_PATHS,
                   help="how --stabilize smooths the path (implies --stabilize): gaussian (default; SECONDS sets "
                        "it) or l1, the L1-optimal path of Grundmann et al. 2011: it holds the view still where "
                        "the crop allows, pans at constant speed elsewhere and eases between, and never moves a "
                        "frame further than the crop hides (--max-crop, or the --zoom factor given)")
    v.add_argument("--max-crop", type=percent, metavar="PERCENT",
                   help=f"the l1 path's largest crop, percent of the width and of the height (default "
                        f"{100 * DEFAULT_MAX_CROP:g}: the output shows at least 90 %% of each, a zoom of up to 1.11; a "
                        "larger crop holds steadier); the zoom then follows from the result (auto, or dynamic); "
                        "with --stabilize-path l1 only")
    v.add_argument("--motion-log", metavar="FILE", help="write per-frame displacement, velocity, acceleration, "
                                                       "validity, the model used and, with --stabilize, the measured "
                                                       "and smoothed path (.csv or .json)")
    v.add_argument("--input-format", metavar="FMT",
                   help="read INPUT with this FFmpeg input format: a device or a filter graph, read live, once "
                        "(--input-format v4l2 /dev/video0; --input-format lavfi 'testsrc2=size=640x480:rate=30'); "
                        "Ctrl-C then ends the input and the frames so far are written; not with --zoom auto or "
                        "--stabilize; --latency is then 'low' unless given")
    v.add_argument("--latency", choices=LATENCIES, default=None,
                   help="how many frames after a frame its correction waits for: 'full' (default for files: the "
                        "robust check of each frame's motion looks at the 3 pairs after it, the sub-frame path "
                        "(jello) at the 5 after it) or 'low' (default for --input-format: a frame is written once "
                        "its next neighbour is read, checked against the frames before it; no sub-frame path); "
                        "the dense model holds 2 frames with 'full', 1 with 'low'")
    stop = v.add_mutually_exclusive_group()
    stop.add_argument("--frames", type=positive_int, metavar="N", help="stop after N frames (any video input)")
    stop.add_argument("--duration", type=positive_seconds, metavar="S", help="stop after S seconds of video")
    v.add_argument("--codec", help="video encoder PyAV offers (default: the input's codec family where the encoder "
                                   "and the container allow: libx264 for H.264, libx265 for HEVC, prores_ks for "
                                   "ProRes (the input's profile), dnxhd, ffv1, libvpx-vp9, libsvtav1; else libx264). "
                                   "The input's bit depth, chroma layout, alpha, colour primaries, transfer, "
                                   "matrix and range are kept where the encoder takes them")
    v.add_argument("--crf", type=float, default=18,
                   help="quality for libx264/libx265 (default 18; lower is better; VP9 takes it 13 higher on its own "
                        "0-63 scale)")
    v.add_argument("--preset", default="medium", help="speed preset for libx264/libx265 (default medium)")
    v.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--compare", metavar="FILE", help="also write INPUT | OUTPUT side by side (a PNG or JPEG)")
    c.add_argument("--report", metavar="FILE.html",
                   help="also write a self-contained HTML report (opens offline): the settings and readout used, "
                        "video: a chart and table of every frame's velocity and acceleration with cuts and frames "
                        "left uncorrected, the stabilised path; the frames with the largest correction before and "
                        "after (a slider); stills: the windows' motion vectors. Needs matplotlib: "
                        "pip install matplotlib")
    c.add_argument("--force", action="store_true", help="overwrite OUTPUT (and the --compare file) if they exist")
    c.add_argument("--json", action="store_true", help="print velocity, timing and the affine map as JSON")

def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rsfix", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"rsfix {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    m = sub.add_parser("motion", help="measure motion between two frames",
                       description="Measure the global motion between two consecutive frames and the vector of "
                                   "each template window. Prints dx, dy in pixels (content at (x, y) in PREV is at "
                                   "(x + dx, y + dy) in CURR). Exits 1 when no window gives reliable motion.")
    m.add_argument("prev", metavar="PREV", help="earlier frame (image file)")
    m.add_argument("curr", metavar="CURR", help="later frame, same size")
    add_motion_options(m)
    m.add_argument("--json", action="store_true", help="print the result as JSON")
    m.add_argument("--plot", metavar="FILE", help="write PREV with each window and its vector drawn "
                                                  "(green valid, red rejected, yellow global); OpenCV drawing, no "
                                                  "extra package needed")
    m.add_argument("--force", action="store_true", help="overwrite the plot file")
    m.set_defaults(func=commands.cmd_motion)

    c = sub.add_parser("correct", help="correct a rolling-shutter image or video",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description=CORRECT_DESCRIPTION, epilog=CORRECT_EPILOG)
    c.add_argument("input", metavar="INPUT", help="image, video file, folder of images or pattern (frames/%%05d.png)")
    c.add_argument("-o", "--output", required=True, metavar="OUTPUT",
                   help="corrected image, video file (.mp4, .mkv, .mov), folder (frames 000000.png..., OpenEXR "
                        "for float frames) or pattern")
    add_correct_options(c)
    c.set_defaults(func=commands.cmd_correct)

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
    b.set_defaults(func=batch.cmd_batch)

    s = sub.add_parser("simulate", help="render rolling-shutter frames or a clip of a still image with known motion",
                       description="Render frames 0..N-1 of INPUT moving at a constant velocity (--velocity) or "
                                   "along a per-frame velocity path (--path) with an exact rolling shutter (row r "
                                   "of frame i read at t = i/F + r tau), sub-pixel accurate. OUT_PATTERN is a "
                                   "printf pattern such as rs_%02d.png, a folder, or a video file (.mp4, .mkv, "
                                   ".mov). --truth writes the global-shutter frames alongside.")
    s.add_argument("input", metavar="INPUT", help="still image (the scene)")
    s.add_argument("-o", "--output", required=True, metavar="OUT_PATTERN", help="e.g. frames/rs_%%02d.png")
    s.add_argument("--velocity", type=vector, metavar="VX,VY", help="constant content velocity, px/s")
    s.add_argument("--path", metavar="FILE", help="per-frame velocities: CSV lines 'vx,vy' (px/s) or a JSON list "
                                                  "[[vx, vy], ...]; velocity k holds from frame k to k+1")
    s.add_argument("--rotation", type=rates, metavar="WX,WY,WZ",
                   help="a camera turning at these rates (deg/s about x right, y down, z forward: tilt, pan, roll) "
                        "in place of --velocity/--path; INPUT is its view at t = 0 (needs --fov or --lens)")
    s.add_argument("--fov", type=float, metavar="DEG", help="--rotation: the pinhole lens's horizontal field of view "
                                                            "over the output's width")
    s.add_argument("--lens", metavar="FILE", help="--rotation through this fisheye lens instead (a Gyroflow lens "
                                                  "profile, OpenCV fisheye model, scaled to the output's size; its "
                                                  "focal length and k1..k4, about the frame's centre)")
    s.add_argument("--fps", type=frame_rate, required=True, metavar="F", help="frame rate")
    s.add_argument("--readout-ms", type=float, required=True, metavar="MS", help="readout time of a frame")
    s.add_argument("--frames", type=int, default=2, metavar="N", help="number of frames (default 2)")
    s.add_argument("--size", type=size_pair, metavar="WxH", help="output size, a window centred in INPUT "
                                                                 "(default: INPUT's size)")
    s.add_argument("--truth", metavar="GS_OUT",
                   help="also write the global-shutter frame at each frame's middle-row instant (pattern, folder "
                        "or video)")
    s.add_argument("--crf", type=float, default=18, help="libx264 quality of a video output (default 18; 0 is "
                                                         "lossless)")
    s.add_argument("--force", action="store_true", help="overwrite existing files")
    s.set_defaults(func=commands.cmd_simulate)

    d = sub.add_parser("demo", help="run the whole pipeline on the built-in sample photo",
                       description="Simulate rolling shutter on the built-in sample photograph with known motion, "
                                   "detect the motion, correct, and write before/after images to DIR "
                                   "(rs_0.png, rs_1.png, corrected.png, truth.png, compare.png; replaced only with "
                                   "--force). Prints true vs estimated motion and the PSNR gain.")
    d.add_argument("-o", "--output", default="rsfix-demo", metavar="DIR",
                   help="folder to write to (default rsfix-demo)")
    d.add_argument("--force", action="store_true", help="replace the pictures of an earlier run")
    d.set_defaults(func=commands.cmd_demo)
    add_report_parsers(sub)
    add_cameras_parser(sub)
    r = sub.add_parser("readout", help="measure the sensor's readout time from a shaky video",
                       description="Measure the readout time from the footage: between two frames each band of rows "
                                   "moved by the camera's motion over one frame period starting at that band's read "
                                   "instant; when the motion changes within frames (hand-held shake, vibration), "
                                   "only the right readout lets one smooth motion explain every band of every pair. "
                                   "With steady motion the readout cannot be seen: it says so (exit code 1). Reads "
                                   "at most --frames frames.")
    r.add_argument("input", metavar="INPUT", help="video file, folder of images or pattern (frames/%%05d.png)")
    r.add_argument("--scan", choices=SCANS, default="top-to-bottom", help="readout direction (default top-to-bottom)")
    r.add_argument("--fps", type=frame_rate, metavar="F", help="frame rate of an image sequence")
    r.add_argument("--frames", type=int, default=300, metavar="N", help="frames to read at the most (default 300)")
    r.add_argument("--fov", type=float, metavar="DEG",
                   help="the lens's horizontal field of view, if known (a phone's main camera: about 65-75); a turning "
                        "camera's off-centre motion is then modelled with it instead of the one that fits best")
    r.add_argument("--json", action="store_true",
                   help='print {"observable", "readout_fraction", "readout_ms", "uncertainty_fraction", "scan", '
                        '"frames_used", "reason", "model"} (model: the camera motion the bands were fitted with)')
    r.set_defaults(func=commands.cmd_readout)
    return p


def add_motion_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("motion detection")
    g.add_argument("--method", choices=METHODS, default="lk",
                   help="lk (default): a coarse stage on a small copy finds motion up to half the frame, the 16 "
                        "windows refine it, and their vectors count when they agree (moving objects split off "
                        "as groups; no agreement: no reliable motion); paper: the paper's detector as published; "
                        "exhaustive: full SSD search (the paper's baseline)")
    g.add_argument("--grid", type=size_pair, default=(4, 4), metavar="GxG",
                   help="window grid, columns x rows (default 4x4; the default method needs 5 windows or more)")
    g.add_argument("--template", type=size_pair, metavar="MxN",
                   help="template window size (default 10x10 at 320x240, scaled with the image)")
    g.add_argument("--search", type=size_pair, metavar="UxV",
                   help="search window size (default 80x80 at 320x240, scaled with the image)")


def threading_main() -> bool:
    """Signal handlers can be installed only from the main thread."""
    return threading.current_thread() is threading.main_thread()


#: Library parameter names as the command line spells them, in the library's messages.
FLAGS = (("allow replacing it (force)", "pass --force"), ("give fps", "give --fps"),
         ("set model to 'dense'", "add --model dense"), ("set model to 'global'", "add --model global"),
         ("the field of view (fov)", "--fov"), ("set trajectory 'rigid+accelerating' (or 'rigid'), or model 'global'",
                                                "add --trajectory rigid+accelerating (or rigid), or --model global"),
         ("readout_fraction needs the frame rate (fps)", "--readout-fraction needs the frame rate (--fps F)"),
         ("blank_ms needs the frame rate (fps)", "--blank-ms needs the frame rate (--fps F)"))


def as_flags(message: str, error: RsfixError) -> str:
    """A library message in the command line's words, with a hint where one helps."""
    for name, flag in FLAGS:
        message = message.replace(name, flag)
    if isinstance(error, NoReliableMotion) and "preview" in message:
        message += " (the dense model does not need it: --model dense; or give --velocity VX,VY)"
    return message


class Terminated(BaseException):
    """SIGTERM (``kill``, ``timeout``): unwinds like Ctrl-C, so partial outputs are removed."""


def _terminate(signum, frame):
    raise Terminated()


def _signal_behind(e: BaseException) -> BaseException | None:
    """The Ctrl-C or SIGTERM behind an exception: a signal that lands while Python builds a class (a lazy import)
    comes out wrapped in a RuntimeError (``Error calling __set_name__``)."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, (Terminated, KeyboardInterrupt)):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _unfinished(done_before: int) -> str:
    """What a signal left: nothing, or the outputs this command had finished before it."""
    done = finished_outputs()[done_before:]
    if not done:
        return "no output was written"
    return f"finished before it: {', '.join(map(str, done))}; the outputs not finished were not written"


def _stopped(command: str, signal_error: BaseException, done_before: int) -> int:
    """Ctrl-C (exit 130) or SIGTERM (exit 143): partial outputs removed, what was finished named."""
    remove_partial_outputs()
    if isinstance(signal_error, Terminated):
        print(f"rsfix {command}: terminated; {_unfinished(done_before)}", file=sys.stderr)
        return 143
    print(f"rsfix {command}: interrupted; {_unfinished(done_before)}", file=sys.stderr)
    return 130


def main(argv: list[str] | None = None) -> int:
    import signal

    if threading_main():
        signal.signal(signal.SIGTERM, _terminate)
    argv = fix_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # said by the command's own parser, which names its own --help
        sub = getattr(args, "command", None)
        chosen = parser._subparsers._group_actions[0].choices.get(sub) if sub and parser._subparsers else None
        (chosen or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    args.command_line = "rsfix " + " ".join(shlex.quote(a) for a in argv)  # for reports
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    done_before = len(finished_outputs())
    try:
        return int(args.func(args) or 0)
    except RsfixError as e:
        print(f"rsfix {args.command}: error: {as_flags(str(e), e)}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (rsfix cameras | head): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:  # the file system refused (a path through a file, a full disk, ...): not an rsfix bug
        where = f": {e.filename}" if e.filename else ""
        print(f"rsfix {args.command}: error: {e.strerror or e}{where}", file=sys.stderr)
        return 1
    except (Terminated, KeyboardInterrupt) as e:
        return _stopped(args.command, e, done_before)
    except Exception as e:  # an rsfix bug, not a user error: one line, traceback on request
        if _signal_behind(e) is not None:
            return _stopped(args.command, _signal_behind(e), done_before)
        if os.environ.get("RSFIX_DEBUG"):
            raise
        print(f"rsfix {args.command}: internal error: {type(e).__name__}: {e} "
              "(set RSFIX_DEBUG=1 for a traceback, and please report it)", file=sys.stderr)
        return 3
