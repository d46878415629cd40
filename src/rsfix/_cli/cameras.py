"""``rsfix cameras``: the camera table (readout times, scan directions, fields of view)."""

from __future__ import annotations

import argparse
import json
from collections import Counter

from ..cameras import describe, find, profiles
from ..errors import InputError


def _row(p) -> str:
    ro = "-" if p.readout_ms is None else f"{abs(p.readout_ms):g}"
    direction = p.readout_direction or ("global shutter" if p.global_shutter else "-")
    fov = "-" if p.hfov_deg is None else f"{p.hfov_deg:.1f}"
    return (f"{p.brand + ' ' + p.model:28.28s} {p.lens:22.22s} {p.setting:16.16s} {p.width:>5d}x{p.height:<5d} "
            f"{p.fps:7.3f} {ro:>8s} {direction:14s} {fov:>5s}")


def cmd_cameras(args: argparse.Namespace) -> int:
    query = " ".join(args.query)
    hits = find(query)
    if not hits:
        raise InputError(describe(query))
    if args.readout_only:
        n = len(hits)
        hits = [p for p in hits if p.readout_ms is not None]
        if not hits:
            raise InputError(f"none of the {n} modes matching {query!r} has a measured readout time in the table")
    if args.json:
        print(json.dumps({"cameras": [p.to_json() for p in (hits if args.limit == 0 else hits[:args.limit])],
                          "matches": len(hits)}))
        return 0
    if not query:
        brands = Counter(p.brand for p in profiles())
        with_readout = Counter(p.brand for p in profiles() if p.readout_ms is not None)
        print(f"{len(profiles())} profiles of {len(brands)} brands ({sum(with_readout.values())} with a readout time); "
              "give a name to list its modes, e.g. rsfix cameras gopro hero5")
        for b, n in sorted(brands.items(), key=lambda kv: -kv[1]):
            print(f"  {b:24s} {n:5d} profiles, {with_readout[b]:4d} with a readout time")
        return 0
    shown = hits if args.limit == 0 else hits[:args.limit]
    print(f"{'camera':28s} {'lens':22s} {'setting':16s} {'size':>11s} {'fps':>7s} {'readout':>8s} "
          f"{'direction':14s} {'hfov':>5s}")
    for p in shown:
        print(_row(p))
    if len(shown) < len(hits):
        print(f"... {len(hits) - len(shown)} more (--limit 0 shows all, --readout-only those with a readout time)")
    return 0


def add_cameras_parser(sub) -> None:
    c = sub.add_parser("cameras", help="list cameras and modes of the camera table (readout times, fields of view)",
                       description="The camera table shipped with rsfix, from Gyroflow's lens-profile collection "
                                   "(CC0): per camera, lens, setting, resolution and frame rate, the measured frame "
                                   "readout time in ms and its direction, and the horizontal field of view of the "
                                   "lens model. Matching ignores case, spaces and punctuation ('gopro hero 9', "
                                   "'HERO9'). rsfix correct --camera NAME uses it.")
    c.add_argument("query", nargs="*", metavar="NAME", help="words of the camera's name, in order (none: the brands)")
    c.add_argument("--readout-only", action="store_true", help="only the modes with a measured readout time")
    c.add_argument("--limit", type=int, default=40, metavar="N", help="show at most N modes (default 40; 0: all)")
    c.add_argument("--json", action="store_true", help='print {"cameras": [{brand, model, lens, setting, width, '
                                                       'height, fps, readout_ms, readout_direction, hfov_deg, '
                                                       'global_shutter}, ...]}')
    c.set_defaults(func=cmd_cameras)
