"""Cross-field checks of a scenario: the geometry must make sense as a whole.

Each problem is ``"field.path: what is wrong"``; the schema's validator raises them together.
:func:`mission_problems` adds what only a mission run needs (a pipeline to find, inside the
area it searches).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pipeinspect.config import limits as L

if TYPE_CHECKING:
    from pipeinspect.config.scenario import Pipeline, Scenario


def pipeline_points(p: Pipeline, lat0: float, lon0: float) -> list[tuple[float, float]]:
    """A pipeline's vertices as local (north, east) metres."""
    if p.points is not None:
        return [(float(n), float(e)) for n, e in p.points]
    from pipeinspect.geo import LocalFrame

    assert p.points_latlon is not None
    frame = LocalFrame(lat0, lon0)
    return [frame.ned(la, lo) for la, lo in p.points_latlon]


def _pipeline_problems(i: int, p: Pipeline, lat0: float, lon0: float) -> list[str]:
    where = f"pipelines[{i}]"
    out: list[str] = []
    pts = pipeline_points(p, lat0, lon0)
    far = [k for k, (n, e) in enumerate(pts) if not (math.isfinite(n) and math.isfinite(e))
           or max(abs(n), abs(e)) > L.MAX_EXTENT_M]
    if far:
        field = "points_latlon" if p.points is None else "points"
        return [f"{where}.{field}[{far[0]}]: more than {L.MAX_EXTENT_M / 1000:.0f} km from the origin"]
    seg = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:], strict=False)]
    short = [k for k, s in enumerate(seg) if s < L.MIN_SEGMENT_M]
    if short:
        out.append(f"{where}.points[{short[0] + 1}]: repeats the previous point (zero-length segment)")
        return out
    length = sum(seg)
    if length < 1.0:
        out.append(f"{where}: the pipe is {length:.3g} m long; expected at least 1 m")
    previous_end = -1.0
    for k, b in sorted(enumerate(p.buried), key=lambda kb: kb[1].start):
        if b.end > length + 1e-6:
            out.append(f"{where}.buried[{k}]: end ({b.end:g} m) is past the pipe's end ({length:.1f} m)")
        if b.start < previous_end:
            out.append(f"{where}.buried[{k}]: overlaps another buried interval (starts at {b.start:g} m, "
                       f"before {previous_end:g} m)")
        previous_end = max(previous_end, b.end)
    return out


def scenario_problems(s: Scenario) -> list[str]:
    """What is inconsistent in ``s`` as a whole (empty when nothing is)."""
    from shapely.geometry import Point, Polygon

    out: list[str] = []
    for i, p in enumerate(s.pipelines):
        out += _pipeline_problems(i, p, s.origin.lat, s.origin.lon)
    area = Polygon([(e, n) for n, e in s.survey_area.corners()])
    rows = s.survey_area.width / s.mission.survey_hstep
    if rows > L.MAX_ROWS:
        out.append(f"mission.survey_hstep: survey_area.width / survey_hstep = {rows:.3g} rows, "
                   f"more than {L.MAX_ROWS}")
    steps = s.mission.max_mission_time / s.time_step
    if steps > L.MAX_STEPS:
        out.append(f"time_step: max_mission_time / time_step = {steps:.3g} steps, more than {L.MAX_STEPS:.0e}")
    n0, e0 = s.vehicle.start
    start = Point(e0, n0)
    if area.distance(start) > L.MAX_START_DISTANCE_M:
        out.append(f"vehicle.start: {area.distance(start) / 1000:.1f} km from the survey area; "
                   f"expected within {L.MAX_START_DISTANCE_M / 1000:.0f} km")
    for k, z in enumerate(s.restricted_zones):
        if Polygon([(e, n) for n, e in z.polygon]).contains(start):
            out.append(f"vehicle.start: inside restricted_zones[{k}] ({z.name[:40]})")
    seabed_depths = [s.seabed.depth_at(n, e) for n, e in (*s.survey_area.corners(), s.vehicle.start)]
    if any(d is not None and d <= 0.5 for d in seabed_depths):
        out.append("seabed: the slope puts the seabed at or above the surface inside the survey area or at "
                   "the start; expected a depth > 0.5 m everywhere the vehicle goes")
    start_seabed = seabed_depths[-1]
    if start_seabed is not None and s.vehicle.start_depth >= start_seabed:
        out.append(f"vehicle.start_depth: {s.vehicle.start_depth:g} m is at or below the seabed "
                   f"({start_seabed:.1f} m) at the start")
    for name in ("tracking_speed", "inspection_speed"):
        v = getattr(s.mission, name)
        if v > s.vehicle.max_speed:
            out.append(f"mission.{name}: {v:g} m/s is above vehicle.max_speed ({s.vehicle.max_speed:g})")
    return out


def mission_problems(s: Scenario) -> list[str]:
    """What a mission run (the tree, not a fixed ``plan``) needs beyond a consistent scenario."""
    if s.plan:
        return []
    from shapely.geometry import LineString, Polygon

    if not s.pipelines:
        return ["pipelines: the mission needs at least one pipeline to find"]
    area = Polygon([(e, n) for n, e in s.survey_area.corners()])
    out = []
    for i, p in enumerate(s.pipelines):
        line = LineString([(e, n) for n, e in pipeline_points(p, s.origin.lat, s.origin.lon)])
        if not line.intersects(area):
            out.append(f"pipelines[{i}]: lies entirely outside survey_area, so the survey can never find it")
    # Flown at the inspection altitude the camera must see at least the crown of a pipe lying on the seabed
    # straight below it (turbid water: a 4 m inspection in 3 m of visibility imaged nothing, and ended partial).
    cam, alt = s.sensors.camera, s.mission.inspection_altitude
    crown = max(p.diameter for p in s.pipelines)
    if alt - cam.mount_down_m - crown > cam.visibility_m:
        out.append(f"mission.inspection_altitude: {alt:g} m puts the camera {alt - cam.mount_down_m:.2f} m above the "
                   f"seabed and {alt - cam.mount_down_m - crown:.2f} m above the crown of the largest pipe, farther than "
                   f"sensors.camera.visibility_m ({cam.visibility_m:g} m): the inspection would image nothing; expected "
                   f"an inspection_altitude of at most {cam.visibility_m + cam.mount_down_m + crown:.2f} m (lower, to "
                   "image the seabed beside the pipe too), or the visibility the water has")
    return out
