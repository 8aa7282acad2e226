"""Detect the pipe in a recorded side-scan file (XTF): ``pipeinspect detector run FILE.xtf --out DIR``.

The file's pings go through exactly what the mission runs online
(:class:`~pipeinspect.perception.online.OnlineDetector`: a window of ``window_pings`` per side,
nadir left, resized to the model input, every ``stride_pings``), georeferenced with the
pings' own navigation (lat/lon, heading, altitude from each ping header, in a local frame at
the first ping). Overlapping windows see one crossing several times: detections on the same
side whose waterfall boxes mostly overlap (intersection ≥ half the smaller box) are merged
into the best-scoring one. The nadir's first bottom return is rejected as in the mission.

Output: ``DIR/detections.csv`` (one row per merged detection) and ``DIR/run.json`` (the
resolved settings, the file's segments and the counts).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeinspect.config.scenario import SideScan
from pipeinspect.geo import LocalFrame
from pipeinspect.perception.boxes import Box
from pipeinspect.perception.detector import Detector, OnnxDetector
from pipeinspect.perception.georef import PipeDetection, in_nadir_zone
from pipeinspect.perception.history import StateHistory
from pipeinspect.perception.online import OnlineDetector
from pipeinspect.record.xtf import XTF_EPOCH, XtfFile, XtfSegment, read_xtf, to_utc
from pipeinspect.sensors.sidescan import Ping
from pipeinspect.vehicle.state import VehicleState

CSV_COLUMNS = ["time_utc", "t", "ping", "side", "slant_range", "ground_range", "lat", "lon", "north", "east",
               "score", "sample0", "ping0", "sample1", "ping1"]


@dataclass(frozen=True)
class OfflineSettings:
    model: str | None = None
    window_pings: int = 256
    stride_pings: int = 20
    score_threshold: float | None = None  # None: the model's operating point (its metadata), else 0.3
    pipe_diameter: float = 0.0
    merge_overlap: float = 0.5
    flip_average: bool = True  # each window also with its ping order reversed, the maps averaged


@dataclass(frozen=True)
class FileDetection:
    """A merged detection with its box in whole-file waterfall coordinates (side samples, ping index)."""

    det: PipeDetection
    box: Box  # x: side sample from the nadir, y: ping index in the file


def _states(seg: XtfSegment, frame: LocalFrame) -> list[VehicleState]:
    north, east = frame.to_ned(seg.lat, seg.lon)
    return [VehicleState(t=float(t), north=float(n), east=float(e), depth=float(d), altitude=float(a),
                         psi=math.radians(float(h)))
            for t, n, e, d, a, h in zip(seg.times, north, east, seg.depth, seg.altitude, seg.heading, strict=True)]


def detect_segment(seg: XtfSegment, detector: Detector, frame: LocalFrame, settings: OfflineSettings) -> list[FileDetection]:
    """Every detection of one segment, windows run as the mission runs them (not yet merged)."""
    if len(seg) < 8:  # too few pings for a detector window
        return []
    history = StateHistory(maxlen=len(seg) + 1)
    states = _states(seg, frame)
    for s in states:
        history.add(s)
    # The sonar spec is only the waterfall geometry here: model_construct skips the simulator's
    # limits (range ≤ 150 m, ≤ 4096 samples), which a real sonar's file may exceed.
    spec = SideScan.model_construct(range=seg.slant_range, samples_per_side=seg.samples_per_side)
    window = min(settings.window_pings, max(len(seg), 8))
    online = OnlineDetector(detector, spec, frame, history, window_pings=window, stride_pings=settings.stride_pings,
                            pipe_radius=settings.pipe_diameter / 2.0)
    found: list[FileDetection] = []
    n = seg.samples_per_side

    def poll() -> None:
        first = seg.first_ping + online.pings_received - min(online.pings_received, window)
        for d in online.poll():
            if d.box is None or in_nadir_zone(d.slant_range, d.ground_range):
                continue
            found.append(FileDetection(d, Box(d.box.x0, d.box.y0 + first, d.box.x1, d.box.y1 + first, d.score)))

    for k, state in enumerate(states):
        online.add_ping(Ping(state.t, seg.port[k], seg.starboard[k], seg.slant_range, n, state, state))
        poll()
    return found


def merge(found: list[FileDetection], overlap: float) -> list[FileDetection]:
    """Greedy, best score first: drop a detection whose box shares ≥ ``overlap`` of the smaller box with a kept one."""
    kept: list[FileDetection] = []
    for f in sorted(found, key=lambda f: -f.det.score):
        b = f.box
        dup = False
        for k in kept:
            if k.det.side != f.det.side:
                continue
            iw = min(b.x1, k.box.x1) - max(b.x0, k.box.x0)
            ih = min(b.y1, k.box.y1) - max(b.y0, k.box.y0)
            if iw <= 0 or ih <= 0:
                continue
            smaller = min(b.width * b.height, k.box.width * k.box.height)
            if smaller > 0 and iw * ih >= overlap * smaller:
                dup = True
                break
        if not dup:
            kept.append(f)
    return sorted(kept, key=lambda f: (f.det.t, f.det.side))


def detect_file(xtf: XtfFile, settings: OfflineSettings, detector: Detector | None = None) -> tuple[list[FileDetection], LocalFrame]:
    """All merged detections of a read XTF file, and the local frame their north/east are in."""
    first = xtf.segments[0]
    frame = LocalFrame(float(first.lat[0]), float(first.lon[0]))
    det = detector if detector is not None else OnnxDetector(settings.model, threads=1,
                                                             score_threshold=settings.score_threshold,
                                                             flip_average=settings.flip_average)
    found: list[FileDetection] = []
    for seg in xtf.segments:
        found.extend(detect_segment(seg, det, frame, settings))
    return merge(found, settings.merge_overlap), frame


def write_detections(path: Path, dets: list[FileDetection]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for fd in dets:
            d, b = fd.det, fd.box
            stamp = to_utc(int(round(d.t * 1e9))).isoformat(timespec="milliseconds").replace("+00:00", "Z")
            w.writerow([stamp, f"{d.t:.3f}", d.ping_index, d.side, f"{d.slant_range:.2f}", f"{d.ground_range:.2f}",
                        f"{d.lat:.8f}", f"{d.lon:.8f}", f"{d.north:.2f}", f"{d.east:.2f}", f"{d.score:.3f}",
                        f"{b.x0:.1f}", f"{b.y0:.1f}", f"{b.x1:.1f}", f"{b.y1:.1f}"])


def run_file(path: str | Path, out_dir: str | Path, settings: OfflineSettings) -> dict[str, Any]:
    """Read, detect, write ``detections.csv`` and ``run.json``; returns the summary (XtfError on bad input)."""
    xtf = read_xtf(path)
    dets, frame = detect_file(xtf, settings)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_detections(out / "detections.csv", dets)
    summary: dict[str, Any] = {
        "file": str(path), "pings": xtf.pings, "program": xtf.program, "intensity_scale": xtf.scale,
        "pings_without_altitude": xtf.pings_without_altitude, "truncated": xtf.truncated,
        "segments": [{"first_ping": s.first_ping, "pings": len(s), "slant_range_m": s.slant_range,
                      "samples_per_side": s.samples_per_side, "heading_from": s.heading_source,
                      "altitude_from": s.altitude_source} for s in xtf.segments],
        "frame_origin": [frame.lat0, frame.lon0], "time_epoch": XTF_EPOCH.isoformat(),
        "settings": asdict(settings), "detections": len(dets),
        "detections_per_side": {s: sum(1 for d in dets if d.det.side == s) for s in ("port", "starboard")},
        "score_median": round(float(np.median([d.det.score for d in dets])), 3) if dets else None,
    }
    (out / "run.json").write_text(json.dumps(summary, indent=2))
    return summary
