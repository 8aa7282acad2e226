"""The mission's environment rates for probabilistic verification: from a scenario, or measured.

:func:`rates_from_scenario` derives per-tick probabilities from the scenario's geometry and
parameters (survey length, where the swath first meets a pipe, buried gaps, timers, battery,
perception); every duration becomes a geometric one with the same mean. :func:`calibrate`
measures them from the tree logs of flown runs (a campaign): for each input and context the
observed transitions between ticks, for each nondeterministic leaf its observed outcomes, and
how pipe losses ended (re-detection: a gap; search timer: an end).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pipeinspect.config.scenario import Scenario
from pipeinspect.guidance.maneuvers import Rows, rows_waypoints
from pipeinspect.mission import keys
from pipeinspect.verification.probabilistic import Chain, MissionShape, Rates
from pipeinspect.world.world import World

S, T, INS, E = (p.value for p in keys.Phase)
M_SEARCH, M_STEER, M_TRACK, M_INSPECT, M_SURF, M_STATION = (s.value for s in keys.Status)
MISSION_SHAPE = MissionShape(phase=keys.PHASE, status=keys.STATUS, reversed=keys.REVERSED,
                             lost_input=keys.PIPE_LOST_IN, expired_input=keys.SEARCH_EXPIRED_IN, track_phase=T)
MIN_OBSERVATIONS = 20  # transitions from one value in one context before a measured chain replaces the prior


def _geometric(mean_ticks: float) -> float:
    """Per-tick probability of a geometric duration with this mean (>= 1 tick)."""
    if not math.isfinite(mean_ticks) or mean_ticks <= 0.0:
        return 0.0
    return min(1.0, 1.0 / max(mean_ticks, 1.0))


def _survey_path(scenario: Scenario, world: World) -> list[tuple[float, float]]:
    area, p = scenario.survey_area, scenario.mission
    bearing = math.radians(area.bearing)
    lat, lon = world.frame.latlon(area.north, area.east)
    rows = Rows(math.radians(lat), math.radians(lon), bearing, area.width, area.length, p.survey_hstep,
                p.survey_altitude, speed=scenario.vehicle.cruise_speed, coff=15.0, flags=Rows.FLG_CURVE_RIGHT)
    return [(scenario.vehicle.start[0], scenario.vehicle.start[1]), *rows_waypoints(rows, world.frame)]


def _path_samples(path: list[tuple[float, float]], spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing`` m along a polyline, with their distance along it."""
    pts, dist = [np.array(path[:1], dtype=float)], [np.zeros(1)]
    walked = 0.0
    for (n0, e0), (n1, e1) in zip(path[:-1], path[1:], strict=False):
        seg = math.hypot(n1 - n0, e1 - e0)
        k = max(int(seg / spacing), 1)
        f = np.arange(1, k + 1) / k
        pts.append(np.column_stack([n0 + f * (n1 - n0), e0 + f * (e1 - e0)]))
        dist.append(walked + f * seg)
        walked += seg
    return np.concatenate(pts), np.concatenate(dist)


def _first_sighting(scenario: Scenario, world: World, path: list[tuple[float, float]]) -> tuple[float, float, int | None]:
    """(path length, distance along the path where the swath first covers an exposed pipe, which pipe)."""
    ss = scenario.sensors.sidescan
    alt = scenario.mission.survey_altitude
    reach = math.sqrt(max(ss.range**2 - alt**2, 0.0)) * 0.9
    pts, along_path = _path_samples(path, 5.0)
    total = float(along_path[-1])
    best: tuple[float, int] | None = None
    for idx, pipe in enumerate(world.pipelines):
        dist, along = pipe.nearest_many(pts[:, 0], pts[:, 1])
        seen = (dist > alt) & (dist <= reach) & (pipe.burial_at(along) < 1.0)
        if seen.any():
            at = float(along_path[int(np.argmax(seen))])
            if best is None or at < best[0]:
                best = (at, idx)
    if best is None:
        return total, math.inf, None
    return total, best[0], best[1]


def _zone_hazards(scenario: Scenario, path: list[tuple[float, float]], pipe: Any, tick: float) -> tuple[float, float]:
    """Per-tick zone-warning hazards while surveying (from where the survey path first comes within
    the warning distance) and while tracking (if the pipe passes that close to a zone)."""
    from shapely.geometry import LineString, Point, Polygon

    if not scenario.restricted_zones:
        return 0.0, 0.0
    zones = [(Polygon([(n, e) for n, e in z.polygon]), z.warning_distance) for z in scenario.restricted_zones]
    search, track = 0.0, 0.0
    walked = 0.0
    for (n0, e0), (n1, e1) in zip(path[:-1], path[1:], strict=False):
        seg = math.hypot(n1 - n0, e1 - e0)
        steps = max(int(seg / 10.0), 1)
        hit = next((walked + k / steps * seg for k in range(steps + 1)
                    if any(poly.distance(Point(n0 + k / steps * (n1 - n0), e0 + k / steps * (e1 - e0))) <= w
                           for poly, w in zones)), None)
        if hit is not None:
            search = _geometric(hit / scenario.vehicle.cruise_speed / tick)
            break
        walked += seg
    if pipe is not None:
        line = LineString([tuple(p) for p in pipe.points])
        if any(poly.distance(line) <= w + scenario.mission.standoff for poly, w in zones):
            track = _geometric(pipe.length / scenario.mission.tracking_speed / tick)
    return search, track


def local_search_seconds(scenario: Scenario) -> tuple[float, float]:
    """(flying the ring pattern, the Goto back from its end to the last known position): the
    local search ends when its pattern is flown (``LocalSearch`` sets the search deadline), not
    on ``search_timeout``, which only counts before the pattern is commanded."""
    from pipeinspect.mission.behaviours.actions import ring_points, swath_at

    p, v = scenario.mission, scenario.vehicle
    swath = swath_at(scenario.sensors.sidescan.range, p.tracking_altitude)
    pts = ring_points((0.0, 0.0), (1.0, 0.0), 1.0, swath, p.local_search_reach, p.local_search_sweep,
                      p.local_search_probe, p.standoff)
    length = math.dist((0.0, 0.0), pts[0]) + sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))
    return length / v.cruise_speed, math.dist((0.0, 0.0), pts[-1]) / v.cruise_speed


def popup_seconds(scenario: Scenario, depth: float) -> float:
    """A GPS pop-up from tracking altitude: up to the surface, ``popup_duration`` there (the dive
    back ends the maneuver too, see :func:`inspection_seconds`)."""
    p, v = scenario.mission, scenario.vehicle
    return max(depth - p.tracking_altitude, 0.0) / v.climb_rate(v.cruise_speed) + p.popup_duration


def inspection_seconds(scenario: Scenario, length: float, depth: float, travelled: float) -> float:
    """The inspection of a pipe ``length`` m long: [the pop-up before it, when ``popup_at`` has
    it and ``travelled`` m since the launch reach ``popup_min_distance``: the Goto out to its
    point, surfacing, the fix, the dive back], the lead-in, then the route at the
    inspection speed (``InspectSegments``). The PopUp ends back at depth at its point, APPROACH m
    before the route."""
    from pipeinspect.mission.behaviours.actions import InspectSegments, NavigationFix

    p, v = scenario.mission, scenario.vehicle
    t = (InspectSegments.LEAD_IN + length) / p.inspection_speed
    if "before_inspection" in p.popup_at and travelled >= p.popup_min_distance:
        dive = max(depth - p.inspection_altitude, 0.0) / v.climb_rate(v.cruise_speed)  # back down at camera altitude
        t += NavigationFix.APPROACH / v.cruise_speed + popup_seconds(scenario, depth) + dive
    return t


def rates_from_scenario(scenario: Scenario, base_dir: Path | None = None) -> Rates:
    """Prior rates from the scenario alone (no flown runs)."""
    world = World(scenario, base_dir)
    p, v = scenario.mission, scenario.vehicle
    tick = 1.0 / p.tick_rate_hz
    path = _survey_path(scenario, world)
    survey_len, first_at, pipe_idx = _first_sighting(scenario, world, path)
    t_survey = survey_len / v.cruise_speed
    t_first = first_at / v.cruise_speed
    pipe = world.pipelines[pipe_idx] if pipe_idx is not None else None
    length = pipe.length if pipe is not None else 0.0
    # Losses over both passes: each fully buried stretch the lost timer outlasts (twice), each sonar
    # dropout that outlasts it while tracking, and the two ends.
    gaps = [min(b, length) - max(a, 0.0) for a, b, level in (pipe.buried if pipe else []) if level >= 1.0]
    gap_times = [g / p.tracking_speed - p.lost_timeout for g in gaps if g / p.tracking_speed > p.lost_timeout] * 2
    t_pass = max(length / p.tracking_speed, tick)
    t_ring, t_back = local_search_seconds(scenario)
    depth = world.seabed_depth(*v.start)
    if "first_end" in p.popup_at and first_at + length >= p.popup_min_distance:
        t_back += popup_seconds(scenario, depth)
    track_from, track_to = t_first, t_first + 2.0 * t_pass + 2.0 * t_ring
    for f in scenario.faults:
        if f.kind == "sonar_dropout" and f.end is not None and pipe is not None:
            overlap = min(f.end, track_to) - max(f.time, track_from)
            if overlap > p.lost_timeout:
                gap_times.append(overlap - p.lost_timeout)
    n_losses = len(gap_times) + 2
    loss_hazard = _geometric((2.0 * t_pass / n_losses) / tick) if pipe is not None else 0.0
    t_redetect = (sum(gap_times) / len(gap_times) if gap_times else 0.0) + 20.0  # across the gap, then the pattern
    # battery: hotel + propulsion at cruise until the low threshold
    b = v.battery
    power_cruise = b.hotel_w + b.propulsion_w_per_ms3 * v.cruise_speed**3
    usable_wh = max(b.initial_percent - b.low_percent, 0.0) / 100.0 * b.capacity_wh
    t_battery = usable_wh * 3600.0 / power_cruise
    # Depletion is a deterministic budget, not a hazard: it counts only where the mission may outlast it.
    battery = _geometric(t_battery / tick) if t_battery < p.max_mission_time else 0.0
    for f in scenario.faults:
        if f.kind == "battery_drop" and f.level is not None and f.level <= b.low_percent:
            battery = min(1.0, battery + _geometric(f.time / tick))
    zone_search, zone_track = _zone_hazards(scenario, path, pipe, tick)
    t_surface = max(depth - p.survey_altitude, 1.0) / v.climb_rate(v.cruise_speed) + 10.0
    # the inspection (pop-up, lead-in, route) as done reports every spacing/speed s, the last one ending it
    t_done = p.inspection_spacing / p.inspection_speed
    n_wp = max(inspection_seconds(scenario, length, depth, first_at + 2.0 * length) / t_done, 1.0)
    wanted = len(world.pipelines) if p.pipelines == "all" else (1 if p.pipelines == "first" else int(p.pipelines))
    n_pipes = max(min(wanted, len(world.pipelines)), 1)
    more = 1.0 - 1.0 / n_pipes
    inputs: dict[str, dict[str, Chain]] = {
        keys.BATTERY_LOW_IN: {"*/*/*": Chain(battery, 1.0)},
        keys.ZONE_WARNING_IN: {"*/*/*": Chain(0.0, 1.0), f"{S}/*/*": Chain(zone_search, 1.0),
                               f"{T}/*/*": Chain(zone_track, 1.0)},
        keys.LINK_LOST_IN: {"*/*/*": Chain(0.0, 0.0)},
        keys.PIPE_LOST_IN: {
            "*/*/*": Chain(0.0, 1.0),
            f"{S}/*/*": Chain(0.0, 1.0 - _geometric(t_first / tick)),
            f"{S}/{M_STEER}/*": Chain(0.0, 0.0),
            f"{T}/{M_TRACK}/*": Chain(loss_hazard, 0.5),
            f"{T}/{M_STEER}/1": Chain(0.0, 0.0),  # tracking back from the far end: the pipe is there
        },
        keys.SEARCH_EXPIRED_IN: {
            "*/*/*": Chain(0.0, 0.0),
            f"{T}/{M_SEARCH}/*": Chain(_geometric(t_ring / tick), 1.0),  # the ring pattern flown
            f"{T}/{M_STEER}/0": Chain(0.0, 1.0),  # going back to the last known position: still expired
        },
        keys.NEAR_PIPE_IN: {"*/*/*": Chain(0.0, 0.0),
                            f"{S}/{M_STEER}/*": Chain(_geometric((p.tracking_distance + p.standoff) / v.cruise_speed / tick), 1.0)},
        keys.MANEUVER_DONE_IN: {
            "*/*/*": Chain(0.0, 0.0),
            # a survey that crosses a pipe is not completed before it sees it (misses aside)
            f"{S}/{M_SEARCH}/*": Chain(0.0 if pipe is not None else _geometric(t_survey / tick), 0.0),
            f"{T}/{M_SEARCH}/*": Chain(_geometric(p.local_search_length * 3 / v.cruise_speed / tick), 0.0),
            f"{T}/{M_STEER}/*": Chain(_geometric(t_back / tick), 0.0),
            f"{INS}/*/*": Chain(_geometric(t_done / tick), 0.0),
        },
        keys.SURFACED_IN: {"*/*/*": Chain(0.0, 0.0), f"*/{M_SURF}/*": Chain(_geometric(t_surface / tick), 1.0),
                           f"*/{M_STATION}/*": Chain(1.0, 1.0)},
    }
    not_done = f"{keys.MANEUVER_DONE_IN}=0:"
    outcomes = {
        # the survey ends when done; not done, only when the budget is short (one pipe in this chain: never)
        "RowsTask": {"FAILURE": 1.0, "RUNNING": 0.0, f"{not_done}FAILURE": 0.0, f"{not_done}RUNNING": 1.0},
        "goto_last_known": {"SUCCESS": 1.0, "RUNNING": 0.0},
        # the inspection ends when its path is done, or at once without a stored segment (not here)
        "goto_segments": {"SUCCESS": 1.0 / n_wp, "RUNNING": 1.0 - 1.0 / n_wp,
                          f"{not_done}SUCCESS": 0.0, f"{not_done}RUNNING": 1.0},
        # another pipe after this one: as many as the scenario asks for and has (geometric count)
        "next_pipe": {f"SUCCESS/{E}": 1.0 - more, f"SUCCESS/{S}": more},
    }
    power = {
        "*/*/*": power_cruise,
        f"*/{M_TRACK}/*": b.hotel_w + b.propulsion_w_per_ms3 * p.tracking_speed**3,
        f"*/{M_INSPECT}/*": b.hotel_w + b.propulsion_w_per_ms3 * p.inspection_speed**3,
        f"*/{M_STATION}/*": b.hotel_w,
    }
    timers = {f"{S}/{M_SEARCH}/*": (keys.PIPE_LOST_IN, False), f"{T}/{M_SEARCH}/*": (keys.SEARCH_EXPIRED_IN, True)}
    return Rates(tick_s=tick, inputs=inputs, outcomes=outcomes, timers=timers, gap_fraction=len(gap_times) / n_losses,
                 gap_redetect=_geometric(t_redetect / tick), end_redetect=0.0, power_w=power,
                 source=f"scenario {scenario.name}")


# -- calibration from tree logs ---------------------------------------------------------------------


def _ticks(log_path: Path) -> Iterable[tuple[int, dict[str, Any], dict[str, str], set[str]]]:
    """(tick, variables, statuses, active nodes) for every tick, filling the ticks the log left out
    (it writes only what changed)."""
    vars_: dict[str, Any] = {}
    status: dict[str, str] = {}
    active: set[str] = set()
    last: int | None = None
    with log_path.open() as fh:
        for line in fh:
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue  # a run killed mid-write leaves a partial last line
            tick = int(rec.get("tick", 0))
            if last is not None:
                for k in range(last + 1, tick):
                    yield k, vars_, status, active
            vars_ = {**vars_, **rec.get("vars", {})}
            status = {**status, **rec.get("status", {})}
            active = (active | set(rec.get("active_on", []))) - set(rec.get("active_off", []))
            last = tick
            yield tick, vars_, status, active


def _context(v: Mapping[str, Any]) -> str:
    return f"{v.get(keys.PHASE, S)}/{v.get(keys.STATUS, 'none')}/{1 if v.get(keys.REVERSED) else 0}"


def calibrate(tree_logs: Iterable[Path], prior: Rates, inputs: Iterable[str], leaves: Iterable[str] = ()) -> Rates:
    """Rates measured from tree logs; the prior fills contexts with fewer than MIN_OBSERVATIONS."""
    inputs = list(inputs)
    leaves = set(leaves)
    counts: dict[str, dict[str, list[list[int]]]] = {k: defaultdict(lambda: [[0, 0], [0, 0]]) for k in inputs}
    outcome_counts: dict[str, dict[str, int]] = {leaf: defaultdict(int) for leaf in leaves}
    phased = {leaf for leaf in leaves if any("/" in k.partition(":")[2] or ("/" in k and ":" not in k)
                                             for k in prior.outcomes.get(leaf, {}))}
    ended_by_redetection = ended_by_timer = 0
    redetect_ticks = 0
    runs = 0
    for path in tree_logs:
        runs += 1
        prev: dict[str, Any] | None = None
        loss_start: int | None = None
        for tick, v, status, active in _ticks(path):
            if prev is not None:
                ctx = _context(prev)
                for k in inputs:
                    if k in prev and k in v:
                        counts[k][ctx][int(bool(prev[k]))][int(bool(v[k]))] += 1
                lost_prev, lost_now = bool(prev.get(keys.PIPE_LOST_IN)), bool(v.get(keys.PIPE_LOST_IN))
                if prev.get(keys.PHASE) == T and prev.get(keys.STATUS) == M_TRACK and not lost_prev and lost_now:
                    loss_start = tick
                if loss_start is not None:
                    if lost_prev and not lost_now:
                        ended_by_redetection += 1
                        redetect_ticks += tick - loss_start
                        loss_start = None
                    elif v.get(keys.SEARCH_EXPIRED_IN) and not prev.get(keys.SEARCH_EXPIRED_IN):
                        ended_by_timer += 1
                        loss_start = None
                # outcomes of a tick with the maneuver done, and (apart) of one without; keyed
                # STATUS/phase where the prior tells same-status outcomes apart by the phase
                qualifier = "" if v.get(keys.MANEUVER_DONE_IN) else f"{keys.MANEUVER_DONE_IN}=0:"
                for leaf in leaves & active:
                    if leaf in status:
                        phase = f"/{v.get(keys.PHASE, S)}" if leaf in phased else ""
                        outcome_counts[leaf][qualifier + status[leaf] + phase] += 1
            prev = dict(v)
    table: dict[str, dict[str, Chain]] = {}
    for k in inputs:
        measured = dict(prior.inputs.get(k, {}))
        for ctx, c in counts[k].items():
            phase, st, rv = ctx.split("/")
            base = prior.chain(k, phase, st, rv == "1") or Chain(0.5, 0.5)
            n_f, n_t = sum(c[0]), sum(c[1])
            rise = c[0][1] / n_f if n_f >= MIN_OBSERVATIONS else base.rise
            stay = c[1][1] / n_t if n_t >= MIN_OBSERVATIONS else base.stay
            measured[ctx] = Chain(rise, stay)
        table[k] = measured
    outcomes = {leaf: dict(table) for leaf, table in prior.outcomes.items()}
    for leaf, oc in outcome_counts.items():
        for done in (True, False):  # each part replaces the prior's where it was seen often enough
            part = {s: n for s, n in oc.items() if (":" not in s) == done}
            total = sum(part.values())
            if total >= MIN_OBSERVATIONS // 4:
                kept = {s: w for s, w in outcomes.get(leaf, {}).items() if (":" not in s) != done}
                outcomes[leaf] = {**kept, **{s: n / total for s, n in part.items()}}
    losses = ended_by_redetection + ended_by_timer
    gap_fraction = ended_by_redetection / losses if losses >= 5 else prior.gap_fraction
    gap_redetect = (ended_by_redetection / redetect_ticks if redetect_ticks > 0 and ended_by_redetection >= 5
                    else prior.gap_redetect)
    return replace(prior, inputs=table, outcomes=outcomes, gap_fraction=gap_fraction, gap_redetect=min(gap_redetect, 1.0),
                   source=f"calibrated from {runs} runs (prior: {prior.source})")
