"""Pictures for people, drawn with OpenCV (no plotting dependency).

* :func:`draw_motion`: the window vectors on the frame (the paper's Fig. 8),
* :func:`side_by_side`: labelled panels (before | after, contact sheets),
* :func:`line_chart`: per-frame curves (the paper's Fig. 9).

All return RGB uint8 images.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..image.dtype import to_rgb8
from ..motion.detector import MotionEstimate

__all__ = ["draw_motion", "side_by_side", "line_chart", "label"]

GREEN, RED, YELLOW, WHITE, BLACK = (40, 200, 60), (230, 40, 40), (255, 210, 0), (255, 255, 255), (0, 0, 0)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def label(image: np.ndarray, text: str, *, scale: float = 0.5) -> np.ndarray:
    """Write ``text`` at the top-left corner on a dark band."""
    img = to_rgb8(image).copy()
    (tw, th), base = cv2.getTextSize(text, FONT, scale, 1)
    cv2.rectangle(img, (0, 0), (tw + 8, th + base + 6), BLACK, -1)
    cv2.putText(img, text, (4, th + 3), FONT, scale, WHITE, 1, cv2.LINE_AA)
    return img


def draw_motion(frame: np.ndarray, estimate: MotionEstimate, *, gain: float | None = None) -> np.ndarray:
    """Draw each window and its vector from the window centre; the global vector from the image centre.

    Valid windows are green, rejected ones red, the global vector yellow.
    Vectors are drawn ``gain`` times their length (default: so the largest
    is about one window spacing); the gain is written on the picture.
    """
    img = to_rgb8(frame).copy()
    h, w = img.shape[:2]
    vec = np.asarray(estimate.local_px, dtype=np.float64)
    lengths = np.hypot(vec[:, 0], vec[:, 1])
    ok = np.asarray(estimate.valid, bool) & np.isfinite(lengths)
    longest = float(lengths[ok].max()) if ok.any() else float(np.nanmedian(lengths)) if len(vec) else 0.0
    if gain is None:
        gain = 1.0 if longest <= 0 else max(1.0, min(10.0, 0.12 * min(w, h) / longest))
    thick = max(1, int(round(min(w, h) / 240)))
    for (x, y, ww, hh), v, ok in zip(estimate.windows, vec, estimate.valid):
        col = GREEN if ok else RED
        cv2.rectangle(img, (int(x), int(y)), (int(x + ww - 1), int(y + hh - 1)), col, thick)
        c = np.array([x + (ww - 1) / 2, y + (hh - 1) / 2])
        if np.isfinite(v).all():
            e = c + gain * v
            cv2.arrowedLine(img, tuple(int(round(a)) for a in c), tuple(int(round(a)) for a in e), col, thick,
                            cv2.LINE_AA, tipLength=0.25)
    text = f"vectors x{gain:.1f}"
    if estimate.global_px is not None:
        c = np.array([(w - 1) / 2, (h - 1) / 2])
        e = c + gain * np.asarray(estimate.global_px)
        cv2.arrowedLine(img, tuple(int(round(a)) for a in c), tuple(int(round(a)) for a in e), YELLOW, thick + 2,
                        cv2.LINE_AA, tipLength=0.2)
        text += f"  global ({estimate.global_px[0]:+.2f}, {estimate.global_px[1]:+.2f}) px"
    else:
        text += "  global: no reliable motion"
    text += f"  valid {int(np.sum(estimate.valid))}/{len(estimate.valid)}"
    return label(img, text, scale=max(0.4, min(w, h) / 600))


def side_by_side(images, labels=None, *, height: int | None = None, gap: int = 4) -> np.ndarray:
    """Panels left to right, each resized to ``height`` (default: the first's), optionally labelled."""
    panels = [to_rgb8(i) for i in images]
    height = panels[0].shape[0] if height is None else int(height)
    out = []
    for k, p in enumerate(panels):
        if p.shape[0] != height:
            p = cv2.resize(p, (max(1, round(p.shape[1] * height / p.shape[0])), height), interpolation=cv2.INTER_AREA)
        if labels is not None and labels[k]:
            p = label(p, labels[k])
        out.append(p)
        if k < len(panels) - 1 and gap:
            out.append(np.full((height, gap, 3), 255, np.uint8))
    return np.hstack(out)


def line_chart(x, series: dict, *, title: str = "", ylabel: str = "", size=(640, 360)) -> np.ndarray:
    """Curves ``series[name] = (values, rgb, marker)`` over ``x``; marker in {"o", "s", "x", None}."""
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 60, 130, 30, 40
    x = np.asarray(x, dtype=np.float64)
    ys = [np.asarray(v, dtype=np.float64) for v, _, _ in series.values()]
    allv = np.concatenate([y[np.isfinite(y)] for y in ys] + [np.zeros(1)])
    y0, y1 = float(allv.min()), float(allv.max())
    if y1 - y0 < 1e-9:
        y0, y1 = y0 - 1, y1 + 1
    pad = 0.05 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad
    x0, x1 = float(x.min()), float(x.max()) if x.max() > x.min() else float(x.min()) + 1

    def px(xv, yv):
        return (int(round(left + (xv - x0) / (x1 - x0) * (w - left - right))),
                int(round(h - bottom - (yv - y0) / (y1 - y0) * (h - top - bottom))))

    cv2.rectangle(img, (left, top), (w - right, h - bottom), BLACK, 1)
    for t in np.linspace(y0, y1, 6):
        p = px(x0, t)
        cv2.line(img, (left - 4, p[1]), (w - right, p[1]), (225, 225, 225), 1)
        text = f"{t:.0f}" if abs(y1 - y0) > 10 else f"{t:.1f}"
        text = "0" if text in ("-0", "-0.0") else text
        cv2.putText(img, text, (4, p[1] + 4), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
    for xv in x:
        p = px(xv, y0)
        cv2.putText(img, f"{xv:g}", (p[0] - 4, h - bottom + 16), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
    for k, (name, (vals, col, marker)) in enumerate(series.items()):
        pts = [px(a, b) for a, b in zip(x, np.asarray(vals, dtype=np.float64)) if np.isfinite(b)]
        for a, b in zip(pts[:-1], pts[1:]):
            cv2.line(img, a, b, col, 2, cv2.LINE_AA)
        for p in pts:
            if marker == "o":
                cv2.circle(img, p, 4, col, -1, cv2.LINE_AA)
            elif marker == "s":
                cv2.rectangle(img, (p[0] - 4, p[1] - 4), (p[0] + 4, p[1] + 4), col, 1)
            elif marker == "x":
                cv2.drawMarker(img, p, col, cv2.MARKER_CROSS, 9, 2)
        ly = top + 14 + 18 * k
        cv2.line(img, (w - right + 8, ly - 4), (w - right + 28, ly - 4), col, 2)
        cv2.putText(img, name, (w - right + 32, ly), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, top - 10), FONT, 0.5, BLACK, 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (4, top - 10), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
    return img
