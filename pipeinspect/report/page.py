"""Self-contained HTML pages: the stylesheet and script inlined, images as data URIs, no network.

Shared by the run report and the campaign report; small SVG helpers live here too.
"""

from __future__ import annotations

import base64
import html
import io
import math
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

# The paper's Fig. 2 colours (as report.plots): Rows yellow, Goto green, Tracking blue.
MANEUVER_COLOURS = {"rows": "#e6b800", "goto": "#2ca02c", "follow_reference": "#1f4fd6", "station_keeping": "#7f7f7f",
                    "popup": "#9467bd", "follow_path": "#17becf", "none": "#bbbbbb", "inspection": "#d62ad6"}
PHASE_COLOURS = {"search": "#e6b800", "track": "#1f4fd6", "inspect": "#d62ad6", "end": "#7f7f7f",
                 "popup": "#9467bd", "fail-safe": "#d62728"}
PALETTE = ["#3a7ca5", "#e07a1f", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
           "#7f7f7f"]


def esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _asset(name: str) -> str:
    return resources.files("pipeinspect.report").joinpath("assets", name).read_text(encoding="utf-8")


def page(title: str, header: str, body: str) -> str:
    """A complete HTML document with the shared CSS and JS inlined."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            # The report must never reach the network: forbid it, so a stray URL fails loudly in tests.
            "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
            "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">"
            f"<title>{esc(title)}</title><style>{_asset('report.css')}</style></head>"
            f"<body><header>{header}</header><main>{body}</main>"
            f"<script>{_asset('report.js')}</script></body></html>\n")


def png_data_uri(rgb: NDArray[np.uint8], max_width: int | None = None, fmt: str = "PNG") -> tuple[str, int, int]:
    """Encode an H×W(×3) uint8 image (downscaled to ``max_width``) as a data URI; return (uri, w, h)."""
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb))
    if max_width is not None and img.width > max_width:
        img = img.resize((max_width, max(1, round(img.height * max_width / img.width))), Image.Resampling.BILINEAR)
    buf = io.BytesIO()
    if fmt == "JPEG":
        img.convert("RGB").save(buf, format="JPEG", quality=70)
    else:
        img.save(buf, format="PNG", optimize=True)
    mime = "image/jpeg" if fmt == "JPEG" else "image/png"
    return f"data:{mime};base64,{base64.b64encode(buf.getvalue()).decode()}", img.width, img.height


def polyline(points: list[tuple[float, float]], **attrs: Any) -> str:
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in points)
    return f"<polyline points=\"{pts}\" {_attrs(attrs)}/>"


def _attrs(attrs: dict[str, Any]) -> str:
    return " ".join(f"{k.rstrip('_').replace('_', '-')}=\"{esc(v)}\"" for k, v in attrs.items() if v is not None)


def histogram_svg(values: list[float], label: str, colour: str = PALETTE[0], bins: int = 20) -> str:
    """A vector histogram with axis ticks (the campaign's distributions)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    w, h, left, bottom = 360, 200, 40, 34
    if not len(v):
        return ""
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    counts, edges = np.histogram(v, bins=bins, range=(lo, hi))
    top = max(1, int(counts.max()))
    pw, ph = w - left - 8, h - bottom - 18
    parts = [f"<svg class=\"plot\" viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\" role=\"img\">",
             f"<text x=\"{w / 2}\" y=\"12\" text-anchor=\"middle\" font-size=\"12\">{esc(label)} (n={len(v)})</text>"]
    bw = pw / bins
    for i, c in enumerate(counts):
        bh = ph * c / top
        parts.append(f"<rect x=\"{left + i * bw:.1f}\" y=\"{18 + ph - bh:.1f}\" width=\"{max(bw - 1, 0.5):.1f}\" "
                     f"height=\"{bh:.1f}\" fill=\"{colour}\"><title>{edges[i]:.4g}–{edges[i + 1]:.4g}: {c}</title></rect>")
    y0 = 18 + ph
    parts.append(f"<line x1=\"{left}\" y1=\"{y0}\" x2=\"{left + pw}\" y2=\"{y0}\" stroke=\"#333\"/>")
    for frac in (0.0, 0.5, 1.0):
        x = left + frac * pw
        anchor = {0.0: "start", 0.5: "middle", 1.0: "end"}[frac]
        parts.append(f"<text x=\"{x:.1f}\" y=\"{y0 + 14}\" text-anchor=\"{anchor}\" font-size=\"10\">"
                     f"{lo + frac * (hi - lo):.4g}</text>")
    parts.append(f"<text x=\"{left - 4}\" y=\"22\" text-anchor=\"end\" font-size=\"10\">{top}</text>")
    parts.append(f"<text x=\"{left - 4}\" y=\"{y0}\" text-anchor=\"end\" font-size=\"10\">0</text>")
    parts.append(f"<text x=\"{left + pw / 2}\" y=\"{h - 2}\" text-anchor=\"middle\" font-size=\"10\">runs per bin</text>")
    parts.append("</svg>")
    return "".join(parts)
