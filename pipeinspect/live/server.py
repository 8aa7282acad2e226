"""The run served live over the Foxglove WebSocket protocol (foxglove-sdk), and recorded alike.

:class:`LiveView` is a run observer. Every channel is created in its own foxglove ``Context``
whose sinks are the WebSocket server (bound to 127.0.0.1, only with ``--live``) and an MCAP file
in the run folder (``foxglove.mcap``): what is replayed in Foxglove is exactly what was served.

Frames: ``map`` is the local frame in ENU (x east, y north, z up: what Foxglove's 3D panel
expects), ``base_link`` the vehicle (FLU). What is streamed is throttled in *simulated* time
(see :data:`RATES`), so the recording is the same at any speed-up and streaming stays cheap.
"""

from __future__ import annotations

import itertools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeinspect.observer import RunObserver, TickState

if TYPE_CHECKING:
    from pipeinspect.mission.run import MissionRun
    from pipeinspect.vehicle.state import VehicleState

# Hz of simulated time per stream. Chosen so that streaming costs <= 10 % of a full-fidelity run's
# wall time (bench/bench_live.py), which flies at over 100x real time: a viewer sees more than enough.
# The vehicle moves in 3D at "pose" (/tf); the map's fix, the images and the scene are slower.
RATES = {"pose": 2.0, "fix": 1.0, "scene": 0.2, "waterfall": 0.1, "camera": 1.0, "metrics": 0.1,
         "static": 1 / 60.0, "tree": 0.2, "blackboard": 0.2}
WATERFALL_PINGS = 300  # rows of the streamed waterfall window (30 s at 10 pings/s: windows overlap)
WATERFALL_COLS = 300  # columns it is resampled to (port | starboard)
TRAIL_POINTS = 300  # vehicle trail kept in the scene (thinned by 2 when full; the vehicle itself rides on /tf)
PIPE_POINTS = 200  # stored pipe positions drawn (3D) …
MAP_POINTS = 100  # … and on the map
MAX_BOXES = 40  # most recent detector boxes drawn on the waterfall
SEABED_CELLS = 20  # seabed mesh resolution (cells per side)

# topic → schema: every channel the live view has (the tests subscribe to each)
TOPICS = {
    "/vehicle/fix": "foxglove.LocationFix",
    "/tf": "foxglove.FrameTransform",
    "/scene/static": "foxglove.SceneUpdate",
    "/scene/mission": "foxglove.SceneUpdate",
    "/map/geojson": "foxglove.GeoJSON",
    "/sss/waterfall": "foxglove.RawImage",
    "/sss/detections": "foxglove.ImageAnnotations",
    "/camera/image": "foxglove.CompressedImage",
    "/tree/status": "pipeinspect.TreeStatus",
    "/blackboard": "pipeinspect.Blackboard",
    "/maneuver": "pipeinspect.Maneuver",
    "/metrics": "pipeinspect.Metrics",
}

SONAR_TOPICS = frozenset({"/sss/waterfall", "/sss/detections"})  # only when the run simulates the sonar


def topics_for(perception: Any) -> dict[str, str]:
    """The channels a run's live view advertises (the sonar ones only when there are pings)."""
    has_sonar = hasattr(perception, "waterfall")
    return {t: s for t, s in TOPICS.items() if has_sonar or t not in SONAR_TOPICS}


def _object(title: str, required: dict[str, str]) -> dict[str, Any]:
    return {"title": title, "type": "object", "required": list(required),
            "properties": {k: {"type": v} for k, v in required.items()}}


# JSON channels: named JSON schemas (what a Raw Messages or Plot panel shows)
JSON_SCHEMAS = {
    "/tree/status": _object("pipeinspect.TreeStatus", {"t": "number", "tick": "integer", "phase": "string",
                                                       "active_branch": "array", "statuses": "object"}),
    "/blackboard": _object("pipeinspect.Blackboard", {"t": "number", "phase": "string"}),
    "/maneuver": _object("pipeinspect.Maneuver", {"t": "number", "kind": "string", "status": "string"}),
    "/metrics": _object("pipeinspect.Metrics", {"t": "number"}),
}


@dataclass
class _Every:
    """True at most ``hz`` times per simulated second."""

    hz: float
    next_t: float = -1.0

    def due(self, t: float) -> bool:
        if t + 1e-9 < self.next_t:
            return False
        self.next_t = max(self.next_t + 1.0 / self.hz, t) if self.next_t >= 0 else t + 1.0 / self.hz
        return True


class LiveView(RunObserver):
    """Streams pose, scene, sonar, camera, tree and metrics to Foxglove sinks (server and/or MCAP)."""

    def __init__(self, mcap_path: Path | None, port: int | None = 8765, host: str = "127.0.0.1") -> None:
        import foxglove

        from pipeinspect.config.loader import ConfigError

        self.fg = foxglove
        self.ctx = foxglove.Context()
        self.server: Any = None
        self.mcap: Any = None
        if port is not None:
            try:
                self.server = foxglove.start_server(name="pipeinspect", host=host, port=port, context=self.ctx)
            except Exception as err:  # the SDK raises a RuntimeError when the port is taken
                raise ConfigError(f"--live-port: cannot serve on {host}:{port} ({err}); expected a free TCP port") from err
        if mcap_path is not None:
            mcap_path.parent.mkdir(parents=True, exist_ok=True)  # made before the run makes its folder
            self.mcap = foxglove.open_mcap(mcap_path, allow_overwrite=True, context=self.ctx)
        # CPU seconds this observer spent on the run loop's thread (thread time: a busy machine that
        # preempts the loop does not inflate it; bench/bench_live.py prints it)
        self.cpu = 0.0
        self.sent: dict[str, int] = dict.fromkeys(TOPICS, 0)
        # … per part of the stream
        self.parts: dict[str, float] = dict.fromkeys(("pose", "tree", "blackboard", "scene", "waterfall", "metrics",
                                                      "camera"), 0.0)

    @property
    def port(self) -> int | None:
        return self.server.port() if self.server is not None else None

    # -- setup -------------------------------------------------------------------------------------
    def on_start(self, run: MissionRun) -> None:
        a = time.thread_time()
        from foxglove import channels as ch

        c = self.ctx
        self.run = run
        self.frame = run.world.frame
        self.epoch_ns = time.time_ns()  # sim t = 0 is the wall time the run started
        typed = {"/vehicle/fix": ch.LocationFixChannel, "/tf": ch.FrameTransformChannel,
                 "/scene/static": ch.SceneUpdateChannel, "/scene/mission": ch.SceneUpdateChannel,
                 "/map/geojson": ch.GeoJsonChannel, "/sss/waterfall": ch.RawImageChannel,
                 "/sss/detections": ch.ImageAnnotationsChannel, "/camera/image": ch.CompressedImageChannel}
        self.ch: dict[str, Any] = {
            t: typed[t](t, context=c) if t in typed else self.fg.Channel(t, schema=JSON_SCHEMAS[t], context=c)
            for t in topics_for(run.perception)
        }
        self.every = {k: _Every(v) for k, v in RATES.items()}
        self.trail: list[tuple[float, float, float]] = []
        self.trail_every = 1.0
        sss = run.scenario.sensors.sidescan
        self.n_side = sss.samples_per_side
        self.cols = np.linspace(0, 2 * self.n_side - 1, WATERFALL_COLS).round().astype(int)
        self.ring = np.zeros((WATERFALL_PINGS, WATERFALL_COLS), np.uint8)
        self.pings = 0  # pings written into the ring
        self.has_sonar = hasattr(run.perception, "waterfall")
        self.last_maneuver: tuple[str, str] | None = None
        self.cpu += time.thread_time() - a

    def _stamp(self, t: float) -> tuple[Any, int]:
        ns = self.epoch_ns + int(round(t * 1e9))
        return self.fg.messages.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000), ns

    # -- every step --------------------------------------------------------------------------------
    def on_step(self, run: MissionRun, truth: VehicleState, est: VehicleState) -> None:
        t = truth.t
        if not self.every["pose"].due(t):
            return
        a = time.thread_time()
        m = self.fg.messages
        ts, ns = self._stamp(t)
        if self.every["fix"].due(t):
            lat, lon = self.frame.latlon(est.north, est.east)
            self.ch["/vehicle/fix"].log(m.LocationFix(
                timestamp=ts, frame_id="base_link", latitude=lat, longitude=lon, altitude=-est.depth,
                heading=math.degrees(est.psi) % 360.0), log_time=ns)
            self.sent["/vehicle/fix"] += 1
        # ENU: x east, y north, z up; yaw from east anticlockwise; body FLU
        q = _quat_rpy(truth.phi, -truth.theta, math.pi / 2 - truth.psi)
        self.ch["/tf"].log(m.FrameTransform(
            timestamp=ts, parent_frame_id="map", child_frame_id="base_link",
            translation=m.Vector3(x=truth.east, y=truth.north, z=-truth.depth),
            rotation=m.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])), log_time=ns)
        self.sent["/tf"] += 1
        if not self.trail or t - self.trail[-1][0] >= self.trail_every:
            self.trail.append((t, truth.east, truth.north))
            if len(self.trail) > TRAIL_POINTS:
                self.trail = self.trail[::2]
                self.trail_every *= 2
        if self.every["static"].due(t):
            self._static(ts, ns)
        b = time.thread_time() - a
        self.parts["pose"] += b
        self.cpu += b

    def _take_pings(self, run: MissionRun) -> None:
        """Copy the pings the sonar made since the last image into the ring (vectorised, at image time)."""
        wf = run.perception.waterfall.pings  # the perception's own window of recent pings
        new = min(run.perception.pings - self.pings, len(wf), WATERFALL_PINGS)
        if new <= 0:
            return
        sel = list(itertools.islice(wf, len(wf) - new, len(wf)))
        rows = np.concatenate([np.stack([p.port for p in sel])[:, ::-1], np.stack([p.starboard for p in sel])],
                              axis=1)[:, self.cols]
        rows = (np.clip(rows, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        idx = (self.pings + np.arange(new)) % WATERFALL_PINGS
        self.ring[idx] = rows
        self.pings = run.perception.pings

    # -- every tick --------------------------------------------------------------------------------
    def on_tick(self, run: MissionRun, state: TickState) -> None:
        a = time.thread_time()
        t = state.t
        ts, ns = self._stamp(t)
        from pipeinspect.report.html import active_branch

        # the tree when its statuses change (and now and then for a late viewer); the blackboard at its rate
        if state.changed or self.every["tree"].due(t):
            branch = active_branch(run.root, state.active)
            self._json("/tree/status", ns, {"t": round(t, 2), "tick": state.tick, "phase": state.phase,
                                            "active_branch": branch, "active_leaf": branch[-1] if branch else None,
                                            "statuses": state.statuses, "changed": state.changed})
        b = time.thread_time()
        self.parts["tree"] += b - a
        if self.every["blackboard"].due(t):
            self._json("/blackboard", ns, {"t": round(t, 2), **{k: _plain(v) for k, v in _blackboard(run).items()}})
        c = time.thread_time()
        self.parts["blackboard"] += c - b
        ms = run.backend.maneuver_state()
        key = (ms.kind, str(getattr(ms.status, "name", ms.status)))
        if key != self.last_maneuver or state.tick % 10 == 0:
            self.last_maneuver = key
            self._json("/maneuver", ns, {"t": round(t, 2), "kind": ms.kind, "status": key[1], "message": ms.message,
                                         "started_at": round(ms.started_at, 2), "near": bool(ms.near_xy)})
        d = time.thread_time()
        if self.every["scene"].due(t):
            self._mission_scene(run, ts, ns)
        e = time.thread_time()
        self.parts["scene"] += e - d
        if self.has_sonar and self.every["waterfall"].due(t):
            self._take_pings(run)
            if self.pings:
                self._waterfall(run, ts, ns)
        f = time.thread_time()
        self.parts["waterfall"] += f - e
        if self.every["metrics"].due(t):
            self._json("/metrics", ns, self._live_metrics(run, t))
        g = time.thread_time()
        self.parts["metrics"] += g - f
        self.cpu += g - a

    def on_camera(self, run: MissionRun, t: float, frame: Any) -> None:
        if not self.every["camera"].due(t):
            return
        a = time.thread_time()
        ts, ns = self._stamp(t)
        self.ch["/camera/image"].log(self.fg.messages.CompressedImage(
            timestamp=ts, frame_id="camera", data=_jpeg(frame.rgb, 80), format="jpeg"), log_time=ns)
        self.sent["/camera/image"] += 1
        b = time.thread_time() - a
        self.parts["camera"] += b
        self.cpu += b

    def on_end(self, run: MissionRun, metrics: dict[str, Any]) -> None:
        a = time.thread_time()
        ts, ns = self._stamp(run.backend.time)
        self._mission_scene(run, ts, ns)
        self._json("/metrics", ns, {"t": round(run.backend.time, 2), "final": True, **_plain(metrics)})
        self.cpu += time.thread_time() - a
        self.close()

    def close(self) -> None:
        if self.mcap is not None:
            self.mcap.close()
            self.mcap = None
        if self.server is not None:
            self.server.stop()
            self.server = None

    # -- messages ----------------------------------------------------------------------------------
    def _live_metrics(self, run: MissionRun, t: float) -> dict[str, Any]:
        """The run's metrics so far (the expensive world sampling made once)."""
        from scipy.spatial import cKDTree

        from pipeinspect.mission.metrics import BIN, DETECTED_WITHIN, exposed_samples

        if not hasattr(self, "_samples"):
            self._samples = exposed_samples(run.world)
        pos = self._positions(run)
        key = _positions_key(pos)
        if key != getattr(self, "_detected_key", ()):  # the look-up only when the positions moved
            detected = 0.0
            if len(pos) and len(self._samples):
                d, _ = cKDTree(pos).query(self._samples)
                detected = float(np.count_nonzero(d <= DETECTED_WITHIN) * BIN)
            self._detected_key, self._detected = key, detected
        detected = self._detected
        return {"t": round(t, 2), "battery_pct": _plain(run.backend.fuel_level()), "stored_positions": len(pos),
                "detections": len(run.perception.all_detections), "pipe_length_detected_m": round(detected, 1),
                "pipe_length_imaged_m": round(run.imaged.length(run.world), 1),
                "pipe_length_exposed_m": round(len(self._samples) * BIN, 1), "phases": list(run.phases_seen)}

    def _positions(self, run: MissionRun) -> np.ndarray:
        """The stored pipe positions, made once per tick for the scene and the metrics alike."""
        t = run.backend.time
        if getattr(self, "_pos_t", None) != t:
            self._pos, self._pos_t = run.stored_positions(), t
        return self._pos

    def _json(self, topic: str, ns: int, msg: dict[str, Any]) -> None:
        self.ch[topic].log(msg, log_time=ns)
        self.sent[topic] += 1

    def _static(self, ts: Any, ns: int) -> None:
        """Seabed, survey area and restricted zones (re-sent now and then for late subscribers)."""
        m = self.fg.messages
        run = self.run
        sc = run.scenario
        lines = [_line(m, _survey_corners(sc), (0.9, 0.72, 0.0, 1.0), 0.6, z=0.0)]
        for zone in run.world.zones.specs:
            pts = [(float(p[1]), float(p[0])) for p in zone.polygon]
            lines.append(_line(m, [*pts, pts[0]], (0.85, 0.1, 0.1, 1.0), 1.0, z=0.0))
        seabed = m.SceneEntity(timestamp=ts, frame_id="map", id="seabed", triangles=[self._seabed_mesh(m)])
        borders = m.SceneEntity(timestamp=ts, frame_id="map", id="areas", lines=lines)
        self.ch["/scene/static"].log(m.SceneUpdate(entities=[seabed, borders]), log_time=ns)
        self.sent["/scene/static"] += 1

    def _seabed_mesh(self, m: Any) -> Any:
        if not hasattr(self, "_mesh"):
            sc = self.run.scenario
            c = np.array(_survey_corners(sc))
            pts = [(p[1], p[0]) for pl in self.run.world.pipelines for p in pl.points]
            allp = np.vstack([c, np.array(pts).reshape(-1, 2)]) if pts else c
            lo, hi = allp.min(axis=0) - 100.0, allp.max(axis=0) + 100.0
            xs, ys = np.linspace(lo[0], hi[0], SEABED_CELLS + 1), np.linspace(lo[1], hi[1], SEABED_CELLS + 1)
            east, north = np.meshgrid(xs, ys)
            depth = np.asarray(self.run.world.bathymetry.depth(north, east))
            points = []
            for i in range(SEABED_CELLS):
                for j in range(SEABED_CELLS):
                    quad = [(i, j), (i, j + 1), (i + 1, j + 1), (i, j), (i + 1, j + 1), (i + 1, j)]
                    points += [m.Point3(x=float(east[a, b]), y=float(north[a, b]), z=-float(depth[a, b])) for a, b in quad]
            self._mesh = m.TriangleListPrimitive(points=points, color=m.Color(r=0.76, g=0.69, b=0.5, a=1.0))
        return self._mesh

    def _mission_scene(self, run: MissionRun, ts: Any, ns: int) -> None:
        """The pipe as known so far (stored positions), the vehicle's trail and the vehicle."""
        m = self.fg.messages
        pos = self._positions(run)
        key = _positions_key(pos)
        changed = key != getattr(self, "_pos_key", None)
        self._pos_key = key
        entities = []
        if len(pos) and changed:  # the pipe as known is rebuilt only when the stored positions moved
            sel = pos[:: max(1, math.ceil(len(pos) / PIPE_POINTS))]
            z = 0.3 - np.asarray(run.world.bathymetry.depth(sel[:, 0], sel[:, 1]), dtype=float)
            pts = [m.Point3(x=float(e), y=float(n), z=float(h)) for (n, e), h in zip(sel, z, strict=True)]
            self._pipe_entity = m.SceneEntity(timestamp=ts, frame_id="map", id="pipe_known", lines=[
                m.LinePrimitive(type=m.LinePrimitiveLineType.LineStrip, points=pts, thickness=4.0, scale_invariant=True,
                                color=m.Color(r=0.0, g=0.69, b=0.31, a=1.0))])
        if len(pos):
            entities.append(self._pipe_entity)
        if len(self.trail) >= 2:
            truth = run.backend.sensor_pose()
            tz = -(truth.depth if truth is not None else 0.0)
            entities.append(m.SceneEntity(timestamp=ts, frame_id="map", id="trail", lines=[
                m.LinePrimitive(type=m.LinePrimitiveLineType.LineStrip, thickness=2.0, scale_invariant=True,
                                points=self._trail_points(m),
                                pose=m.Pose(position=m.Vector3(x=0.0, y=0.0, z=tz),
                                            orientation=m.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                color=m.Color(r=0.12, g=0.31, b=0.84, a=1.0))]))
        entities.append(m.SceneEntity(timestamp=ts, frame_id="base_link", id="vehicle", frame_locked=True, arrows=[
            m.ArrowPrimitive(pose=m.Pose(position=m.Vector3(x=-1.0, y=0.0, z=0.0),
                                         orientation=m.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                             shaft_length=1.6, shaft_diameter=0.25, head_length=0.5, head_diameter=0.45,
                             color=m.Color(r=1.0, g=0.85, b=0.0, a=1.0))]))
        self.ch["/scene/mission"].log(m.SceneUpdate(entities=entities), log_time=ns)
        self.sent["/scene/mission"] += 1
        self._geojson(run, pos, ns, changed)

    def _trail_points(self, m: Any) -> list[Any]:
        """The trail as Point3s at z = 0, each made once (the line is drawn at the vehicle's depth)."""
        cache = getattr(self, "_trail_cache", None)
        if cache is None or len(cache) > len(self.trail) or cache[0][0] != self.trail[0][0]:
            cache = []
        for t, e, n in self.trail[len(cache):]:
            cache.append((t, m.Point3(x=e, y=n, z=0.0)))
        self._trail_cache = cache
        return [p for _, p in cache]

    def _geojson(self, run: MissionRun, pos: np.ndarray, ns: int, changed: bool = True) -> None:
        """For the Map panel: the survey area and the pipe as known so far, in WGS84 (the text
        made again only when the stored positions moved; re-sent as it is for late viewers)."""
        if changed or not hasattr(self, "_geojson_text"):
            feats: list[dict[str, Any]] = [
                {"type": "Feature", "properties": {"name": "survey area", "style": {"color": "#e6b800"}},
                 "geometry": {"type": "LineString",
                              "coordinates": self._lonlat(np.array([(n, e) for e, n in _survey_corners(run.scenario)]))}}]
            if len(pos) >= 2:
                sel = pos[:: max(1, math.ceil(len(pos) / MAP_POINTS))]
                feats.append({"type": "Feature", "properties": {"name": "pipe as known", "style": {"color": "#00b050"}},
                              "geometry": {"type": "LineString", "coordinates": self._lonlat(sel)}})
            self._geojson_text = json.dumps({"type": "FeatureCollection", "features": feats})
        self.ch["/map/geojson"].log(self.fg.messages.GeoJson(geojson=self._geojson_text), log_time=ns)
        self.sent["/map/geojson"] += 1

    def _lonlat(self, ne: np.ndarray) -> list[list[float]]:
        """[[lon, lat], …] degrees of local (north, east) rows, in one vectorised conversion."""
        lat, lon = self.frame.to_latlon(ne[:, 0], ne[:, 1])
        return [[round(float(x), 7), round(float(y), 7)] for x, y in zip(lon, lat, strict=True)]

    def _waterfall(self, run: MissionRun, ts: Any, ns: int) -> None:
        """The last pings, newest at the bottom, and the detector's boxes in that image's pixels."""
        m = self.fg.messages
        n = min(self.pings, WATERFALL_PINGS)
        start = self.pings % WATERFALL_PINGS
        img = np.concatenate([self.ring[start:], self.ring[:start]]) if self.pings >= WATERFALL_PINGS else self.ring[:n]
        # raw mono8: no encoding on the hot path (the MCAP writer compresses its chunks)
        self.ch["/sss/waterfall"].log(m.RawImage(timestamp=ts, frame_id="sss", width=WATERFALL_COLS, height=n,
                                                 encoding="mono8", step=WATERFALL_COLS, data=img.tobytes()),
                                      log_time=ns)
        self.sent["/sss/waterfall"] += 1
        first = self.pings - n
        sx = WATERFALL_COLS / (2 * self.n_side)
        boxes = []
        for d in run.perception.all_detections[-MAX_BOXES:]:
            box = getattr(d, "box", None)
            if box is None or not hasattr(d, "ping_index"):
                continue
            r0, r1 = d.ping_index - (box.cy - box.y0) - first, d.ping_index + (box.y1 - box.cy) - first
            if r0 < 0 or r1 > n:
                continue
            c0, c1 = (self.n_side - box.x1, self.n_side - box.x0) if d.side == "port" else \
                (self.n_side + box.x0, self.n_side + box.x1)
            corners = [(c0 * sx, r0), (c1 * sx, r0), (c1 * sx, r1), (c0 * sx, r1)]
            boxes.append(m.PointsAnnotation(timestamp=ts, type=m.PointsAnnotationType.LineLoop, thickness=1.5,
                                            points=[m.Point2(x=float(x), y=float(y)) for x, y in corners],
                                            outline_color=m.Color(r=0.0, g=1.0, b=1.0, a=1.0)))
        self.ch["/sss/detections"].log(m.ImageAnnotations(timestamp=ts, points=boxes), log_time=ns)
        self.sent["/sss/detections"] += 1


def _positions_key(pos: np.ndarray) -> tuple[float, ...] | None:
    """Cheap identity of the stored positions: their count, first and last (a fix moves them all)."""
    if not len(pos):
        return None
    return (float(len(pos)), *map(float, pos[0]), *map(float, pos[-1]))


def _jpeg(img: np.ndarray, quality: int) -> bytes:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def _quat_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation yaw·pitch·roll."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def _survey_corners(sc: Any) -> list[tuple[float, float]]:
    """Survey-area corners as (east, north), closed."""
    a = sc.survey_area
    b = math.radians(a.bearing)
    d, r = np.array([math.cos(b), math.sin(b)]), np.array([-math.sin(b), math.cos(b)])
    c0 = np.array([a.north, a.east])
    cs = [c0, c0 + a.length * d, c0 + a.length * d + a.width * r, c0 + a.width * r, c0]
    return [(float(c[1]), float(c[0])) for c in cs]


def _line(m: Any, pts: list[tuple[float, float]], rgba: tuple[float, float, float, float], width: float,
          z: float) -> Any:
    return m.LinePrimitive(type=m.LinePrimitiveLineType.LineStrip, thickness=width * 2, scale_invariant=True,
                           points=[m.Point3(x=x, y=y, z=z) for x, y in pts],
                           color=m.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]))


def _blackboard(run: MissionRun) -> dict[str, Any]:
    """The mission's blackboard, each key as plain data (the tracker summarised)."""
    import py_trees

    from pipeinspect.mission import keys

    storage = py_trees.blackboard.Blackboard.storage
    out: dict[str, Any] = {}
    for key in keys.ALL_KEYS:
        value = storage.get(f"{run.ctx.namespace}/{key}")
        if key == keys.TRACKER and value is not None:
            value = {"positions": len(value.positions), "pass": value.pass_index, "end_to_end": value.end_to_end,
                     "last_fresh_time": value.last_fresh_time, "search_started": value.search_started}
        elif key == keys.VEHICLE and value is not None:
            value = {"north": value.north, "east": value.east, "depth": value.depth, "altitude": value.altitude,
                     "heading_deg": math.degrees(value.psi) % 360.0, "u": value.u}
        elif key == keys.INSPECTION and value is not None:
            value = {"waypoints": len(value)}
        elif key == keys.DETECTIONS and value is not None:
            value = len(value)
        elif key == keys.MANEUVER and value is not None:
            value = {"kind": value.kind, "status": str(getattr(value.status, "name", value.status))}
        out[key] = value
    return out


def _plain(v: Any) -> Any:
    """JSON-safe: enums to their value, numpy scalars to Python, inf to a string."""
    v = getattr(v, "value", v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else str(f)
    if isinstance(v, (np.integer, int)):
        return int(v)
    return v if v is None or isinstance(v, str) else str(v)
