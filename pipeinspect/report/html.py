"""``report.html`` of a run: one self-contained page that opens in any browser, offline.

The mission map (vector SVG, pan and zoom), a timeline of phases, maneuvers and the tree's active
branch, the waterfall excerpt with the detector's boxes, camera thumbnails along the pipe, the
metrics and the outcome in words. :class:`ReportCollector` is a run observer: it keeps what the
run folder does not (the active branch per tick, a few small camera thumbnails) and writes the
page when the run ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeinspect.observer import RunObserver, TickState
from pipeinspect.report.page import (
    MANEUVER_COLOURS,
    PALETTE,
    PHASE_COLOURS,
    esc,
    page,
    png_data_uri,
    polyline,
)
from pipeinspect.report.timeline import Segment, extend

if TYPE_CHECKING:
    from pipeinspect.mission.run import MissionRun

MAX_THUMBS = 12
THUMB_WIDTH = 160
MAX_MAP_POINTS = 4000
BRANCH_ROOT = "priorities"


@dataclass
class Thumb:
    t: float
    north: float
    east: float
    uri: str


def branch_root(root: Any) -> Any:
    """The priorities selector the running branch hangs from (``root`` when the tree has none)."""
    return next((n for n in root.iterate() if n.name == BRANCH_ROOT), root)


def active_branch(root: Any, active: set[str], start: Any = None) -> list[str]:
    """The running branch under the priorities selector (``start``, when the caller found it
    already): at each composite the last child ticked.

    Selectors and sequences tick children in order and stop at the running one, so the last
    ticked child is the one the tree is in."""
    node = start if start is not None else branch_root(root)
    path: list[str] = []
    while True:
        ticked = [c for c in getattr(node, "children", []) if c.name in active]
        if not ticked:
            return path
        node = ticked[-1]
        path.append(node.name)


@dataclass
class ReportCollector(RunObserver):
    """Collects the timeline and thumbnails during the run; writes report.html at the end."""

    branches: list[Segment] = field(default_factory=list)
    phases: list[Segment] = field(default_factory=list)  # the run's phase timeline, taken at the end
    maneuvers: list[Segment] = field(default_factory=list)
    thumbs: list[Thumb] = field(default_factory=list)
    thumb_every: float = 20.0  # s between kept thumbnails; doubles when they would exceed MAX_THUMBS
    _next_thumb: float = -1.0
    _branch_root: Any = None

    def on_tick(self, run: MissionRun, state: TickState) -> None:
        extend(self.maneuvers, state.t, run.backend.maneuver_state().kind)
        if self._branch_root is None:  # the tree's shape is fixed for the run: find the selector once
            self._branch_root = branch_root(run.root)
        extend(self.branches, state.t, " › ".join(active_branch(run.root, state.active, self._branch_root)) or "-")

    def on_camera(self, run: MissionRun, t: float, frame: Any) -> None:
        if t < self._next_thumb:
            return
        self._next_thumb = t + self.thumb_every
        uri, _, _ = png_data_uri(frame.rgb, THUMB_WIDTH, fmt="JPEG")
        self.thumbs.append(Thumb(t, frame.pose.north, frame.pose.east, uri))
        if len(self.thumbs) > MAX_THUMBS:
            self.thumbs = self.thumbs[::2]
            self.thumb_every *= 2

    def on_end(self, run: MissionRun, metrics: dict[str, Any]) -> None:
        end = run.backend.time
        for segs in (self.maneuvers, self.branches):
            if segs:
                segs[-1].t1 = end
        self.phases = list(run.phase_timeline)  # the run's, as its metrics count it (pop-ups apart)
        write_run_report(run, metrics, self)


# -- the page ----------------------------------------------------------------------------------------
def write_run_report(run: MissionRun, metrics: dict[str, Any], col: ReportCollector) -> Path:
    sc = run.scenario
    title = f"{sc.name} · seed {run.opt.seed}"
    outcome = outcome_words(metrics)
    ok = metrics.get("outcome") == "completed" and not metrics.get("error")
    header = (f"<h1>pipeinspect run — {esc(title)}</h1><div class=\"outcome\" id=\"outcome\">"
              f"<span class=\"badge {'ok' if ok else 'warn' if metrics.get('outcome') == 'failsafe' else 'bad'}\">"
              f"{esc(metrics.get('outcome'))}</span> {esc(outcome)}</div>")
    body = [
        f"<section id=\"map\"><h2>Mission map</h2>{_map(run, col)}</section>",
        f"<section id=\"metrics\"><h2>Metrics</h2>{_metrics_table(metrics)}</section>",
        f"<section id=\"timeline\" class=\"wide\"><h2>Timeline</h2>{_timeline(col, metrics, run)}</section>",
        f"<section id=\"waterfall\"><h2>Side-scan waterfall excerpt</h2>{_waterfall(run)}</section>",
        f"<section id=\"camera\"><h2>Camera along the pipe</h2>{_thumbs(col)}</section>",
    ]
    path = run.out / "report.html"
    path.write_text(page(f"pipeinspect · {title}", header, "".join(body)), encoding="utf-8")
    return path


def outcome_words(m: dict[str, Any]) -> str:
    """The outcome as a sentence an operator reads first."""
    t = m.get("mission_time_s") or m.get("sim_time_s") or 0.0
    exposed, detected = m.get("pipe_length_exposed_m") or 0.0, m.get("pipe_length_detected_m") or 0.0
    imaged = m.get("imaged_fraction")
    rms = m.get("track_rms_m")
    found = "found the pipeline" if m.get("stored_positions") else "did not find the pipeline"
    parts = [f"The vehicle {found}"]
    if m.get("stored_positions"):
        parts.append(f", detected {detected:.0f} m of the {exposed:.0f} m exposed"
                     + (f" (track RMS {rms:.2f} m)" if rms is not None else ""))
        if imaged is not None:
            parts.append(f" and imaged {100 * imaged:.0f} % of it with the camera")
    parts.append(".")
    outcome = m.get("outcome")
    if outcome == "completed":
        parts.append(f" The mission completed after {t:.0f} s")
    elif outcome == "failsafe":
        parts.append(f" The fail-safe ({m.get('failsafe')}) stopped the mission at {t:.0f} s")
    elif outcome == "error":
        parts.append(f" The run stopped on an error at {m.get('sim_time_s', 0):.0f} s: {m.get('error')}")
    else:
        parts.append(f" The run reached its time limit at {m.get('sim_time_s', 0):.0f} s")
    parts.append(", surfaced in station keeping." if m.get("ended_surfaced_station_keeping") else
                 ", not surfaced in station keeping.")
    if m.get("monitor_violations"):
        parts.append(f" Runtime monitor violations: {', '.join(str(v.get('name', v)) for v in m['monitor_violations'])}.")
    return "".join(parts)


def _metrics_table(m: dict[str, Any]) -> str:
    rows = []
    for k, v in m.items():
        if isinstance(v, dict):
            v = ", ".join(f"{a} {b}" for a, b in v.items())
        elif isinstance(v, list):
            v = " → ".join(map(str, v)) if all(isinstance(x, str) for x in v) else f"{len(v)} items"
        rows.append(f"<tr><th>{esc(k)}</th><td class=\"num\">{esc('-' if v is None else v)}</td></tr>")
    return f"<div class=\"scroll\"><table>{''.join(rows)}</table></div>"


def _decimate(rows: list[Any], n: int) -> list[Any]:
    if len(rows) <= n:
        return rows
    step = math.ceil(len(rows) / n)
    return rows[::step] + [rows[-1]]


def _map(run: MissionRun, col: ReportCollector) -> str:
    """The mission in local metres as SVG (x = east, y = −north), layers toggled from the legend."""
    sc = run.scenario
    layers: dict[str, tuple[str, str, list[str]]] = {}  # id → (label, colour, elements)

    def add(layer: str, label: str, colour: str, element: str) -> None:
        layers.setdefault(layer, (label, colour, []))[2].append(element)

    xy = lambda n, e: (float(e), -float(n))  # noqa: E731
    for zone in run.world.zones.specs:
        pts = [xy(p[0], p[1]) for p in zone.polygon]
        add("zones", "restricted zones", "#d62728",
            f"<polygon points=\"{' '.join(f'{x:.1f},{y:.1f}' for x, y in pts)}\" fill=\"#ff000022\" stroke=\"#d62728\" "
            f"vector-effect=\"non-scaling-stroke\"><title>restricted zone {esc(zone.name)}</title></polygon>")
    a = sc.survey_area
    b = math.radians(a.bearing)
    d, r = np.array([math.cos(b), math.sin(b)]), np.array([-math.sin(b), math.cos(b)])
    c0 = np.array([a.north, a.east])
    corners = [c0, c0 + a.length * d, c0 + a.length * d + a.width * r, c0 + a.width * r, c0]
    add("survey", "survey area", "#e6b800", polyline([xy(*c) for c in corners], fill="none", stroke="#e6b800",
                                                      stroke_dasharray="6 4", stroke_width=1.5,
                                                      vector_effect="non-scaling-stroke"))
    for pipe in run.world.pipelines:
        s = pipe.sample(1.0)
        buried = s[:, 3] >= 1.0
        start = 0
        for k in range(1, len(s) + 1):
            if k < len(s) and buried[k] == buried[start]:
                continue
            seg = [xy(p[0], p[1]) for p in s[max(start - 1, 0):k]]
            add("pipes", "pipeline (dashed: buried)", "#555555",
                polyline(seg, fill="none", stroke="#555", stroke_width=4 if not buried[start] else 2, stroke_opacity=0.6,
                         stroke_dasharray="5 4" if buried[start] else None, vector_effect="non-scaling-stroke"))
            start = k
    path = _decimate(run.path, MAX_MAP_POINTS)
    if path:
        labels = [("inspection" if p.phase == "inspect" and p.kind == "goto" else p.kind) for p in path]
        start = 0
        for k in range(1, len(path) + 1):
            if k < len(path) and labels[k] == labels[start]:
                continue
            lab = labels[start]
            seg = [xy(p.north, p.east) for p in path[max(start - 1, 0):k]]
            add(f"m-{lab}", _label(lab), MANEUVER_COLOURS.get(lab, "#000"),
                polyline(seg, fill="none", stroke=MANEUVER_COLOURS.get(lab, "#000"), stroke_width=1.6,
                         vector_effect="non-scaling-stroke",
                         class_="track")
                .replace("/>", f"><title>{esc(_label(lab))} {path[start].t:.0f}–{path[k - 1].t:.0f} s</title>"
                              "</polyline>"))
            start = k
        x0, y0 = xy(path[0].north, path[0].east)
        add("start", "start", "#000", f"<circle cx=\"{x0:.1f}\" cy=\"{y0:.1f}\" r=\"6\" fill=\"#000\"><title>start"
                                      "</title></circle>")
    pos = run.stored_positions()
    for n, e in _decimate(list(pos), 1500):
        x, y = xy(n, e)
        add("stored", "stored pipe positions", "#00b050",
            f"<circle cx=\"{x:.1f}\" cy=\"{y:.1f}\" r=\"1.6\" fill=\"#00b050\" fill-opacity=\"0.6\"/>")
    for t, n, e in run.lost_events:
        x, y = xy(n, e)
        add("lost", "AUV at last detection", "#d62728",
            f"<rect x=\"{x - 5:.1f}\" y=\"{y - 5:.1f}\" width=\"10\" height=\"10\" fill=\"#d62728\">"
            f"<title>pipe lost after {t:.0f} s</title></rect>")
    for th in col.thumbs:
        x, y = xy(th.north, th.east)
        add("camera", "camera thumbnails", "#d62ad6",
            f"<a href=\"#thumb-{th.t:.0f}\"><circle cx=\"{x:.1f}\" cy=\"{y:.1f}\" r=\"4\" fill=\"#fff\" "
            f"stroke=\"#d62ad6\" stroke-width=\"2\"><title>camera at {th.t:.0f} s</title></circle></a>")
    # Frame the vehicle's path and the pipes (a far-away zone must not shrink the mission to a dot).
    pts = [(p.north, p.east) for p in path] + [tuple(q[:2]) for p in run.world.pipelines for q in p.points]
    if not pts:
        pts = [tuple(c) for c in corners]
    arr = np.array(pts, dtype=float)
    lo, hi = arr.min(axis=0), arr.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 20.0
    vb = (lo[1] - pad, -hi[0] - pad, hi[1] - lo[1] + 2 * pad, hi[0] - lo[0] + 2 * pad)
    grid = _grid(vb)
    groups = "".join(f"<g data-layer=\"{esc(k)}\">{''.join(v[2])}</g>" for k, v in layers.items())
    legend = "".join(
        f"<label><input type=\"checkbox\" data-layer=\"{esc(k)}\" checked><span class=\"swatch\" "
        f"style=\"background:{v[1]}\"></span>{esc(v[0])}</label>" for k, v in layers.items())
    return ("<div class=\"toolbar\"><button data-zoom-for=\"mapsvg\" data-zoom=\"in\">+</button>"
            "<button data-zoom-for=\"mapsvg\" data-zoom=\"out\">−</button>"
            "<button data-zoom-for=\"mapsvg\" data-zoom=\"reset\">reset</button>"
            "<span class=\"muted\">wheel to zoom, drag to pan; local metres, north up</span></div>"
            f"<svg id=\"mapsvg\" class=\"zoomable\" viewBox=\"{' '.join(f'{v:.1f}' for v in vb)}\" "
            f"preserveAspectRatio=\"xMidYMid meet\" xmlns=\"http://www.w3.org/2000/svg\">{grid}{groups}</svg>"
            f"<div class=\"legend\">{legend}</div>")


def _grid(vb: tuple[float, float, float, float]) -> str:
    span = max(vb[2], vb[3])
    step = 10 ** math.floor(math.log10(span / 4))
    if span / step > 10:
        step *= 2 if span / step < 20 else 5
    out = ["<g class=\"grid\" stroke=\"#c9d6e2\" vector-effect=\"non-scaling-stroke\">"]
    x = math.floor(vb[0] / step) * step
    while x <= vb[0] + vb[2]:
        out.append(f"<line x1=\"{x:.0f}\" y1=\"{vb[1]:.0f}\" x2=\"{x:.0f}\" y2=\"{vb[1] + vb[3]:.0f}\" "
                   f"vector-effect=\"non-scaling-stroke\"/><text x=\"{x:.0f}\" y=\"{vb[1] + vb[3] - 4:.0f}\" "
                   f"font-size=\"{span / 70:.1f}\" fill=\"#789\" stroke=\"none\">E {x:.0f}</text>")
        x += step
    y = math.floor(vb[1] / step) * step
    while y <= vb[1] + vb[3]:
        out.append(f"<line x1=\"{vb[0]:.0f}\" y1=\"{y:.0f}\" x2=\"{vb[0] + vb[2]:.0f}\" y2=\"{y:.0f}\" "
                   f"vector-effect=\"non-scaling-stroke\"/><text x=\"{vb[0] + 4:.0f}\" y=\"{y - 3:.0f}\" "
                   f"font-size=\"{span / 70:.1f}\" fill=\"#789\" stroke=\"none\">N {-y:.0f}</text>")
        y += step
    out.append("</g>")
    return "".join(out)


def _label(kind: str) -> str:
    return {"rows": "Rows", "goto": "Goto", "follow_reference": "Tracking", "station_keeping": "StationKeeping",
            "inspection": "inspection (Goto, camera on)", "popup": "PopUp", "follow_path": "FollowPath"}.get(kind, kind)


def _timeline(col: ReportCollector, m: dict[str, Any], run: MissionRun) -> str:
    """Three lanes over simulated time: phase, maneuver, active branch; detections as ticks."""
    end = max([s.t1 for s in col.phases] + [float(m.get("sim_time_s") or 1.0), 1.0])
    w, lane, left, top = 1200, 26, 120, 8
    x = lambda t: left + (w - left - 10) * t / end  # noqa: E731
    lanes = [("phase", col.phases, lambda v: PHASE_COLOURS.get(v, "#999")),
             ("maneuver", col.maneuvers, lambda v: MANEUVER_COLOURS.get(v, "#999"))]
    branch_colours: dict[str, str] = {}
    for s in col.branches:
        branch_colours.setdefault(s.value, PALETTE[len(branch_colours) % len(PALETTE)])
    lanes.append(("tree branch", col.branches, lambda v: branch_colours[v]))
    parts: list[str] = []
    for i, (name, segs, colour) in enumerate(lanes):
        y = top + i * (lane + 6)
        parts.append(f"<text x=\"{left - 8}\" y=\"{y + 17}\" text-anchor=\"end\" font-size=\"12\">{esc(name)}</text>")
        for s in segs:
            x0, x1 = x(s.t0), x(max(s.t1, s.t0 + end / 2000))
            label = s.value if name != "maneuver" else _label(s.value)
            text = (f"<text x=\"{x0 + 3:.1f}\" y=\"{y + 17}\" font-size=\"11\" fill=\"#fff\">{esc(label.split(' › ')[-1] if name == 'tree branch' else label)}</text>"
                    if x1 - x0 > 9 * len(label.split(' › ')[-1]) else "")
            parts.append(f"<g class=\"seg\" data-lane=\"{esc(name)}\"><rect x=\"{x0:.1f}\" y=\"{y}\" "
                         f"width=\"{x1 - x0:.1f}\" height=\"{lane}\" fill=\"{colour(s.value)}\"><title>{esc(label)}: "
                         f"{s.t0:.0f}–{s.t1:.0f} s</title></rect>{text}</g>")
    y = top + len(lanes) * (lane + 6)
    parts.append(f"<text x=\"{left - 8}\" y=\"{y + 12}\" text-anchor=\"end\" font-size=\"12\">detections</text>")
    dets = run.perception.all_detections
    for det in _decimate(list(dets), 600):
        xt = x(det.t)
        parts.append(f"<line x1=\"{xt:.1f}\" y1=\"{y}\" x2=\"{xt:.1f}\" y2=\"{y + 14}\" stroke=\"#00b050\"/>")
    y += 22
    for k in range(6):
        t = end * k / 5
        parts.append(f"<text x=\"{x(t):.1f}\" y=\"{y + 12}\" text-anchor=\"middle\" font-size=\"11\">{t:.0f} s</text>")
    h = y + 18
    legend = " · ".join(f"<span class=\"swatch\" style=\"background:{c}\"></span>{esc(v)}"
                        for v, c in branch_colours.items())
    return (f"<svg class=\"timeline\" viewBox=\"0 0 {w} {h}\" xmlns=\"http://www.w3.org/2000/svg\">{''.join(parts)}</svg>"
            f"<div class=\"legend\">tree branches: {legend}</div>")


def _waterfall(run: MissionRun) -> str:
    excerpt = getattr(run.perception, "excerpt", None)
    if excerpt is None:
        why = ("no sonar images with oracle perception" if run.opt.perception == "oracle"
               else "no detection was made, so no excerpt was kept")
        return f"<p class=\"muted\">No waterfall excerpt: {why}.</p>"
    image, boxes, meta = excerpt
    rgb = waterfall_rgb(image)
    uri, w, h = png_data_uri(rgb, 560, fmt="JPEG")
    sx, sy = w / image.shape[1], h / image.shape[0]
    shown = thin_boxes(boxes)
    rects = "".join(
        f"<rect x=\"{x0 * sx:.1f}\" y=\"{y0 * sy:.1f}\" width=\"{(x1 - x0) * sx:.1f}\" height=\"{(y1 - y0) * sy:.1f}\" "
        f"fill=\"none\" stroke=\"cyan\" stroke-width=\"1.2\"><title>score {score:.2f}</title></rect>"
        for x0, y0, x1, y1, score in shown)
    return (f"<div class=\"waterfall\"><img src=\"{uri}\" width=\"{w}\" height=\"{h}\" alt=\"side-scan waterfall\">"
            f"<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">{rects}</svg></div>"
            f"<p class=\"muted\">{esc(meta)}; detector boxes in cyan ({len(shown)} of {len(boxes)} shown: overlapping "
            "boxes of successive detector runs thinned, as in waterfall.png); port ← slant range → starboard, "
            "time downwards.</p>")


def thin_boxes(boxes: list[tuple[float, float, float, float, float]]) -> list[tuple[float, float, float, float, float]]:
    """One box per neighbourhood, best score first (the rule of report.plots.waterfall_excerpt)."""
    shown: list[tuple[float, float, float, float, float]] = []
    for b in sorted(boxes, key=lambda b: -b[4]):
        cx, cy = 0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])
        if any(abs(cx - 0.5 * (s[0] + s[2])) < 40 and abs(cy - 0.5 * (s[1] + s[3])) < 0.6 * (b[3] - b[1]) for s in shown):
            continue
        shown.append(b)
    return shown


def waterfall_rgb(image: np.ndarray) -> np.ndarray:
    """Sonar intensities → copper-coloured RGB uint8 (the colour map of waterfall.png)."""
    from matplotlib import colormaps

    vmax = float(np.percentile(image, 99.5)) or 1.0
    norm = np.clip(np.asarray(image, dtype=np.float32) / vmax, 0.0, 1.0)
    return (colormaps["copper"](norm)[..., :3] * 255).astype(np.uint8)


def _thumbs(col: ReportCollector) -> str:
    if not col.thumbs:
        return "<p class=\"muted\">No camera images (the camera renders during inspection, without --no-images).</p>"
    figs = "".join(f"<figure id=\"thumb-{t.t:.0f}\"><img src=\"{t.uri}\" width=\"{THUMB_WIDTH}\" alt=\"camera at "
                   f"{t.t:.0f} s\"><figcaption>{t.t:.0f} s · N {t.north:.0f} E {t.east:.0f}</figcaption></figure>"
                   for t in col.thumbs)
    return f"<div class=\"thumbs\">{figs}</div>"
