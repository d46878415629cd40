"""One self-contained HTML page: text, tables, images and charts as data URIs, a before/after slider
(inline script and style only: nothing is fetched, it opens offline)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import cv2
import numpy as np

from ..image.dtype import to_rgb8
from ..image.outputs import atomic_path

__all__ = ["Page"]

_STYLE = """
body{font:14px/1.45 system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:24px auto;max-width:1100px;
color:#222;padding:0 16px}h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ddd;padding:3px 8px;text-align:right}
th{background:#f4f4f4}td.l,th.l{text-align:left}img{max-width:100%}.note{color:#666}
.cmp{position:relative;display:inline-block;max-width:100%;line-height:0}.cmp img{display:block}
.cmp .over{position:absolute;top:0;left:0;height:100%;overflow:hidden;border-right:2px solid #fff}
.cmp .over img{max-width:none;height:100%}.scroll{max-height:420px;overflow:auto}
"""

_SCRIPT = """
document.querySelectorAll('.cmpbox').forEach(function(box){
  var r=box.querySelector('input'),a=box.querySelector('.over'),b=box.querySelector('.under');
  function set(){a.style.width=r.value+'%';a.querySelector('img').style.width=b.clientWidth+'px';}
  r.addEventListener('input',set);window.addEventListener('resize',set);
  if(b.complete){set();}else{b.addEventListener('load',set);}
});
"""


def data_uri(image: np.ndarray | bytes, *, quality: int = 88) -> str:
    """A PNG (bytes) or an RGB image (encoded as JPEG) as a data URI."""
    if isinstance(image, (bytes, bytearray)):
        return "data:image/png;base64," + base64.b64encode(image).decode("ascii")
    img = to_rgb8(image)
    bgr = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


class Page:
    """Sections appended in order; :meth:`write` saves the page atomically."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.parts: list[str] = []

    def heading(self, text: str) -> None:
        self.parts.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, text: str, *, note: bool = False) -> None:
        self.parts.append(f"<p{' class=note' if note else ''}>{html.escape(text)}</p>")

    def summary(self, items: dict) -> None:
        rows = "".join(f"<tr><th class=l>{html.escape(str(k))}</th><td class=l>{html.escape(str(v))}</td></tr>"
                       for k, v in items.items())
        self.parts.append(f"<table>{rows}</table>")

    def table(self, headers, rows, *, scroll: bool = False) -> None:
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>" for r in rows)
        t = f"<table><tr>{head}</tr>{body}</table>"
        self.parts.append(f"<div class=scroll>{t}</div>" if scroll else t)

    def image(self, image, alt: str, *, caption: str | None = None) -> None:
        """An image (PNG bytes or an array), with a visible ``caption`` if given."""
        img = f'<img alt="{html.escape(alt)}" src="{data_uri(image)}">'
        self.parts.append(img if caption is None else
                          f"<figure>{img}<figcaption>{html.escape(caption)}</figcaption></figure>")

    def compare(self, before: np.ndarray, after: np.ndarray, caption: str) -> None:
        """Before and after on top of each other: before left of the slider's line, after right of it."""
        self.parts.append(
            f'<figure class=cmpbox><div class=cmp><img class=under alt="after" src="{data_uri(after)}">'
            f'<div class=over style="width:50%"><img alt="before" src="{data_uri(before)}"></div></div>'
            f'<figcaption><input type=range min=0 max=100 value=50 aria-label="before / after"> '
            f'{html.escape(caption)} (left of the line: before; right: after)</figcaption></figure>')

    def to_html(self) -> str:
        return (f"<!doctype html><html lang=en><head><meta charset=utf-8><title>{html.escape(self.title)}</title>"
                f"<style>{_STYLE}</style></head><body><h1>{html.escape(self.title)}</h1>{''.join(self.parts)}"
                f"<script>{_SCRIPT}</script></body></html>")

    def write(self, path: str | Path, *, replace: bool = False) -> None:
        """The page written atomically as UTF-8; a file name with bytes that are not UTF-8 (which Python carries as
        lone surrogates) is shown with a replacement character for each."""
        text = self.to_html().encode("utf-8", "surrogateescape").decode("utf-8", "replace")
        with atomic_path(Path(path), replace=replace) as tmp:
            tmp.write_text(text, encoding="utf-8")


def _fmt(c) -> str:
    if isinstance(c, float):
        return f"{c:.2f}" if np.isfinite(c) else "-"
    return "-" if c is None else str(c)
