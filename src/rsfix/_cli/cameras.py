"""``rsfix cameras``: the camera table (readout times, scan directions, fields of view)."""

from __future__ import annotations

import argparse
import json
import unicodedata
from collections import Counter

from ..cameras import describe, find, profiles
from ..errors import InputError


def _width(text: str) -> int:
    """Columns ``text`` takes on a terminal (East Asian wide characters take two)."""
    return sum(2 if unicodedata.east_asian_width(c) in "WF" else 1 for c in text)


def _fit(text: str, width: int) -> str:
    """``text`` cut to at most ``width`` columns (with an ellipsis) and padded to them."""
    if _width(text) > width:
        while _width(text) > width - 1:
            text = text[:-1]
        text += "…"
    return text + " " * (width - _width(text))


#: The table's columns: header, the widest it gets, right-aligned; the setting (free text) comes last, uncut.
_COLUMNS = (("camera", 30, False), ("lens", 26, False), ("size", 11, True), ("fps", 7, True),
            ("readout ms", 10, True), ("direction", 14, False), ("hfov", 15, True), ("setting", None, False))
#: The hfov column's place: profiles alike in every other column are one row, their fields of view a range.
_HFOV = 6


def _cells(p) -> list[str]:
    return [p.brand + " " + p.model, p.lens, f"{p.width}x{p.height}", f"{p.fps:.3f}",
            "-" if p.readout_ms is None else f"{abs(p.readout_ms):g}",
            p.readout_direction or ("global shutter" if p.global_shutter else "-"),
            "-" if p.hfov_deg is None else f"{p.hfov_deg:.1f}", p.setting]


def _grouped(hits) -> list[list[str]]:
    """One row for the profiles that a user could not tell apart (alike in every column but the field of view of
    their lens models, which calibrations of one mode give a little differently): the fields of view as a range
    with the number of profiles."""
    groups: dict[tuple, list] = {}
    for p in hits:
        cells = _cells(p)
        groups.setdefault(tuple(cells[:_HFOV] + cells[_HFOV + 1:]), []).append(p.hfov_deg)
    rows = []
    for key, fovs in groups.items():
        known = [f for f in fovs if f is not None]
        span = "-" if not known else f"{min(known):.1f}" if max(known) - min(known) < 0.05 else \
            f"{min(known):.1f}-{max(known):.1f}"
        hfov = span if len(fovs) == 1 else f"{span} ({len(fovs)})"
        rows.append(list(key[:_HFOV]) + [hfov] + list(key[_HFOV:]))
    return rows


def _table(rows: list[list[str]]) -> list[str]:
    """Header and rows, each column as wide as its content needs (up to its limit)."""
    needs = [max([_width(h)] + [_width(r[k]) for r in rows]) for k, (h, _, _) in enumerate(_COLUMNS)]
    widths = [n if top is None else min(top, n) for n, (_, top, _) in zip(needs, _COLUMNS)]
    out = []
    for cells in [[h for h, _, _ in _COLUMNS]] + rows:
        parts = []
        for k, (c, w, (_, top, right)) in enumerate(zip(cells, widths, _COLUMNS)):
            if top is None:
                parts.append(c)
            elif right:
                parts.append(" " * max(0, w - _width(c)) + c)
            else:
                parts.append(_fit(c, w))
        out.append("  ".join(parts).rstrip())
    return out


def cmd_cameras(args: argparse.Namespace) -> int:
    """List the camera table's brands, or the modes matching the query."""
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
    rows = _grouped(hits)
    shown = rows if args.limit == 0 else rows[:args.limit]
    print("\n".join(_table(shown)))
    if len(shown) < len(rows):
        print(f"... {len(rows) - len(shown)} more (--limit 0 shows all, --readout-only those with a readout time)")
    if len(rows) < len(hits):
        print(f"({len(hits)} profiles; those alike but for their lens model's field of view are one row, with the "
              "range and the number of profiles)")
    return 0


#: ``rsfix cameras --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
The camera table shipped with rsfix, from Gyroflow's lens-profile collection (CC0): per camera, lens, setting,
resolution and frame rate, the measured frame readout time in ms and its direction, and the horizontal field of view
of the lens model. Matching ignores case, spaces and punctuation ('gopro hero 9', 'HERO9'). rsfix correct --camera
NAME uses it.
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix cameras``'s parser to the top-level parser's subparsers ``sub``."""
    c = sub.add_parser("cameras", help="list cameras and modes of the camera table (readout times, fields of view)",
                       description=DESCRIPTION)
    c.set_defaults(func=cmd_cameras)
    c.add_argument("query", nargs="*", metavar="NAME", help="words of the camera's name, in order (none: the brands)")
    c.add_argument("--readout-only", action="store_true", help="only the modes with a measured readout time")
    c.add_argument("--limit", type=int, default=40, metavar="N", help="show at most N modes (default 40; 0: all)")
    c.add_argument("--json", action="store_true", help='print {"cameras": [{brand, model, lens, setting, width, '
                                                       'height, fps, readout_ms, readout_direction, hfov_deg, '
                                                       'global_shutter}, ...]}')
    return c
