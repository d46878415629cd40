"""``rsfix correct``: its options (``rsfix batch`` takes them too), and one input corrected: a still
(:mod:`.correct_still`) or a video, image sequence or live source (:mod:`.correct_video`)."""

from __future__ import annotations

import argparse
import json
import sys

from ..media.probe import is_sequence, is_video_file
from ..options import (
    AFFINES,
    ANCHORS,
    BORDERS,
    DEFAULT_MAX_CROP,
    DEFAULT_STRENGTH_S,
    LATENCIES,
    MODELS,
    QUALITIES,
    SCALERS,
    SCANS,
    STABILIZE_PATHS,
    TRAJECTORIES,
)
from .args import (
    add_interp_option,
    add_motion_options,
    add_timing_options,
    percent,
    positive_int,
    positive_seconds,
    seconds,
    vector,
    zoom_value,
)
from .correct_still import StillCorrected, correct_still_input
from .correct_video import VideoCorrected, correct_video_input
from .passthrough import VideoPassedThrough

__all__ = ["add_correct_options", "add_parser", "correct_input", "cmd_correct", "CorrectResult"]

#: One input through ``rsfix correct``: ``frames``, ``readout_ms``, ``readout_source``, ``to_json()`` (the
#: ``--json`` document), ``lines()`` (what is printed without it) and ``warnings()`` (said on stderr after).
CorrectResult = StillCorrected | VideoCorrected | VideoPassedThrough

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
    add_interp_option(c, "sampling")
    c.add_argument("--border", choices=BORDERS, default="replicate",
                   help="what fills pixels whose source lies outside INPUT (default replicate)")
    c.add_argument("--model", choices=MODELS, default="global",
                   help="global: one velocity for the frame, the paper's model (default); dense: a velocity per "
                        "pixel from optical flow, the choice for real footage with rotation, parallax or moving "
                        "objects (needs measured motion: --preview, or a video); auto: the dense model's flow, and "
                        "each frame corrected with one velocity where one fits it (as the global model corrects: "
                        "sharper, nothing to tear), per pixel where depth or moving objects break it (said per "
                        "frame in --motion-log's model column, and in --json)")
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
                        "with the dense model, accelerating for every frame with a neighbour on each side, "
                        "rigid at the ends of each shot and for a still given as its own second --preview frame "
                        "(as rigid+accelerating), constant for a still corrected with another image's preview "
                        "flow (capture mode); with the global model on a still, constant; constant: with its measured "
                        "velocity; rigid (dense model; video, or a "
                        "still given as its own second --preview frame): along the path of a static scene seen by a "
                        "camera moving at constant 3D velocity, for footage from a vehicle or a walker; accelerating "
                        "(video, either model): the velocity changes linearly in time, measured from the frame "
                        "before and after; rigid+accelerating (dense model): accelerating where a frame has a "
                        "neighbour on each side, rigid at the ends of each shot and for a still given as its own "
                        "second --preview frame (what auto does there; refused in capture mode); path (video, "
                        "global model): "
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
    f.add_argument("--zoom", metavar="auto|dynamic|Z", type=zoom_value,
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
                        "is then 'auto' unless --zoom is given, and SECONDS is lowered where the crop would pass "
                        "--max-crop (said); along a gyro, its orientation is smoothed; cuts restart the smoothing")
    v.add_argument("--stabilize-path", choices=STABILIZE_PATHS,
                   help="how --stabilize smooths the path (implies --stabilize): gaussian (default; SECONDS sets "
                        "it) or l1, the L1-optimal path of Grundmann et al. 2011: it holds the view still where "
                        "the crop allows, pans at constant speed elsewhere and eases between, and never moves a "
                        "frame further than the crop hides (--max-crop, or the --zoom factor given)")
    v.add_argument("--horizon-lock", action="store_true",
                   help="keep the horizon level: each frame is turned about its centre so that the gravity the "
                        "camera's accelerometer felt points straight down the picture (along a synchronised gyro "
                        "with an accelerometer only; with --stabilize, the smoothed view is levelled)")
    v.add_argument("--max-crop", type=percent, metavar="PERCENT",
                   help=f"the stabilisation's largest crop, percent of the width and of the height (default "
                        f"{100 * DEFAULT_MAX_CROP:g}: the output shows at least 90 %% of each, a zoom of up to 1.11; a "
                        "larger crop holds steadier): the l1 path keeps within it, and the Gaussian's SECONDS is "
                        "lowered (and said) where its zoom would crop more; the zoom then follows from the result "
                        "(auto, or dynamic for l1); with --stabilize")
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
    c.add_argument("--json", action="store_true",
                   help="print the result as JSON: a still's velocity, timing and affine map; a video's frames, "
                        "readout, models, gyro, stabilisation, sharpness kept and its notes (\"notes\")")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix correct``'s parser to the top-level parser's subparsers ``sub``."""
    c = sub.add_parser("correct", help="correct a rolling-shutter image or video",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description=CORRECT_DESCRIPTION, epilog=CORRECT_EPILOG)
    c.set_defaults(func=cmd_correct)
    c.add_argument("input", metavar="INPUT", help="image, video file, folder of images or pattern (frames/%%05d.png)")
    c.add_argument("-o", "--output", required=True, metavar="OUTPUT",
                   help="corrected image, video file (.mp4, .mkv, .mov), folder (frames 000000.png..., OpenEXR "
                        "for float frames) or pattern")
    add_correct_options(c)
    return c


def correct_input(args: argparse.Namespace) -> CorrectResult:
    """Correct INPUT as ``rsfix correct``'s options say and write its outputs; what was done (nothing printed on
    stdout: :func:`cmd_correct` prints it, ``rsfix batch`` keeps it in its summary)."""
    if getattr(args, "input_format", None) or is_sequence(args.input) or is_video_file(args.input):
        return correct_video_input(args)
    return correct_still_input(args)


def cmd_correct(args: argparse.Namespace) -> int:
    """Correct INPUT, then print what was done (``--json``: as JSON) and any warnings."""
    done = correct_input(args)
    print(json.dumps(done.to_json()) if args.json else "\n".join(done.lines()))
    for warning in done.warnings():
        print(warning, file=sys.stderr)
    return 0
