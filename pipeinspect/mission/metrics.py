"""Mission metrics: what was detected, imaged and located, per pipe and in total, and the outcome.

Two frames are kept apart on purpose:

- the *estimated* frame is where the mission stores pipe positions (the navigation estimate at
  each ping): what a client of the survey receives. ``track_rms_m`` compares those positions
  with the true pipe, so it includes the navigation error: the accuracy a client gets;
- the *true* frame is where things really were: a detection's true position is the true pose
  at its ping displaced by its ground range (perception knows the truth in simulation).
  ``pipe_length_detected_m`` is measured there, so navigation drift does not hide a pipe that
  was in fact tracked; the vehicle's true path gives ``tracking_offset_rms_m``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from pipeinspect.world.pipeline import PipelineModel
from pipeinspect.world.world import World

BIN = 0.5  # m: along-pipe resolution of the detected/imaged bookkeeping
DETECTED_WITHIN = 5.0  # m: a true detection position this close to an exposed pipe point detects it
COMPLETE_FRACTION = 0.9  # a target pipe imaged below this fraction of its exposed length makes the run partial
INSPECTION_NEAR = 15.0  # m: camera-on samples farther than this from every pipe are transits, not inspection
END_MARGIN = 1.0  # m: path samples whose nearest pipe point is this close to an end are past the pipe


class ImagedPipe:
    """Along-pipe bins (per pipeline) that appeared in the camera's pipe segmentation."""

    bin_m = BIN

    def __init__(self) -> None:
        self.bins: dict[str, set[int]] = {}

    def add(self, name: str, along: Iterable[float]) -> None:
        arr = np.asarray(list(along) if not isinstance(along, np.ndarray) else along, dtype=float)
        if arr.size:
            self.bins.setdefault(name, set()).update(np.floor(arr / BIN).astype(int).tolist())

    def pipe_length(self, pipe: PipelineModel) -> float:
        """Imaged length of one pipe, counting only its exposed parts (at most its exposed
        length: a bin counts by its centre, so a buried stretch's edges can leave part of a bin over)."""
        idx = self.exposed_bins(pipe)
        return min(float(idx.size * BIN), pipe.exposed_length())

    def exposed_bins(self, pipe: PipelineModel) -> np.ndarray:
        idx = np.array(sorted(self.bins.get(pipe.name, set())), dtype=int)
        idx = idx[(idx >= 0) & ((idx + 1) * BIN <= pipe.length + 1e-9)]
        return idx[pipe.exposed((idx + 0.5) * BIN)] if idx.size else idx

    def length(self, world: World) -> float:
        return sum(self.pipe_length(p) for p in world.pipelines)


@dataclass(frozen=True)
class PathSample:
    """One sample of the vehicle's path (1 Hz in a run): true and estimated position, maneuver."""

    t: float
    north: float
    east: float
    est_north: float
    est_east: float
    kind: str
    phase: str
    camera_on: bool = False


def exposed_samples(world: World) -> np.ndarray:
    """(north, east) every BIN metres along the exposed parts of every pipeline."""
    pts = [s[s[:, 3] < 1.0, :2] for s in (p.sample(BIN) for p in world.pipelines)]
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def _exposed_pipe_samples(pipe: PipelineModel) -> np.ndarray:
    s = pipe.sample(BIN)
    return s[s[:, 3] < 1.0, :2]


def detected_length(world: World, positions: np.ndarray) -> float:
    """Exposed pipe length (m) within DETECTED_WITHIN of some position (give true-frame positions)."""
    return sum(_pipe_detected(p, positions) for p in world.pipelines)


def _pipe_detected(pipe: PipelineModel, positions: np.ndarray) -> float:
    samples = _exposed_pipe_samples(pipe)
    if not len(samples) or not len(positions):
        return 0.0
    d, _ = cKDTree(positions).query(samples)
    return float(np.count_nonzero(d <= DETECTED_WITHIN) * BIN)


def _rms(values: np.ndarray) -> float | None:
    return float(math.sqrt(float(np.mean(values**2)))) if values.size else None


def nearest_pipe(world: World, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each (north, east): index of the nearest pipeline, distance to it and along-pipe position."""
    if not len(positions) or not world.pipelines:
        empty = np.zeros(0)
        return empty.astype(int), empty, empty
    dist, along = zip(*(p.nearest_many(positions[:, 0], positions[:, 1]) for p in world.pipelines), strict=True)
    d, a = np.stack(dist), np.stack(along)
    k = np.argmin(d, axis=0)
    cols = np.arange(len(positions))
    return k, d[k, cols], a[k, cols]


def track_rms(world: World, positions: np.ndarray) -> float | None:
    """RMS horizontal distance of stored positions to the nearest true pipe (None without positions)."""
    _, d, _ = nearest_pipe(world, positions)
    return _rms(d)


def _interior(world: World, k: np.ndarray, along: np.ndarray) -> np.ndarray:
    """Samples whose nearest pipe point is not an end (beyond an end the distance is no offset)."""
    lengths = np.array([p.length for p in world.pipelines])[k] if len(k) else np.zeros(0)
    return (along > END_MARGIN) & (along < lengths - END_MARGIN)


def tracking_offset(world: World, path: Sequence[PathSample], standoff: float) -> tuple[float | None, float | None]:
    """(RMS, mean) of the true lateral distance to the pipe minus the commanded stand-off, over the
    path samples flown in tracking (phase track, FollowReference) beside an interior point of a pipe."""
    pts = np.array([(s.north, s.east) for s in path if s.phase == "track" and s.kind == "follow_reference"])
    if not len(pts):
        return None, None
    k, d, a = nearest_pipe(world, pts.reshape(-1, 2))
    off = (d - standoff)[_interior(world, k, a)]
    return _rms(off), (float(np.mean(off)) if off.size else None)


def inspection_offset(world: World, path: Sequence[PathSample]) -> float | None:
    """RMS true horizontal distance to the pipe axis while the camera is on and the vehicle is over a pipe
    (within INSPECTION_NEAR: camera-on transits to the first waypoint are left out)."""
    pts = np.array([(s.north, s.east) for s in path if s.camera_on])
    if not len(pts):
        return None
    k, d, a = nearest_pipe(world, pts.reshape(-1, 2))
    keep = _interior(world, k, a) & (d <= INSPECTION_NEAR)
    return _rms(d[keep])


def nav_error(path: Sequence[PathSample]) -> tuple[float | None, float | None]:
    """(RMS, max) horizontal distance between the estimated and the true position over the run."""
    if not path:
        return None, None
    e = np.array([math.hypot(s.est_north - s.north, s.est_east - s.east) for s in path])
    return _rms(e), float(e.max())


@dataclass(frozen=True)
class StoredPoint:
    """A stored (fresh) pipe position: where the mission put it and where the detection really was."""

    t: float
    north: float  # estimated frame, as stored (and corrected, if the mission corrects it)
    east: float
    true_north: float
    true_east: float


def pipes_targeted(policy: Any, found: dict[str, float | None], names: list[str]) -> list[str]:
    """The pipes the mission is asked to inspect: ``mission.pipelines`` = ``all`` (default), ``first``
    or N — the first N pipes found (in the order found; pipes not found fill up in scenario order)."""
    if policy is None or policy == "all":
        return list(names)
    n = 1 if policy == "first" else int(policy)
    order = sorted((t, i) for i, name in enumerate(names) if (t := found.get(name)) is not None)
    ranked = [names[i] for _, i in order] + [x for x in names if found.get(x) is None]
    return ranked[: max(n, 0)]


def per_pipe(world: World, stored: Sequence[StoredPoint], imaged: ImagedPipe) -> list[dict[str, Any]]:
    """Per pipeline: exposed, detected (true frame), imaged length and fraction, track RMS (stored
    positions attributed to this pipe by their true position), when it was found."""
    est = np.array([(p.north, p.east) for p in stored], dtype=float).reshape(-1, 2)
    true = np.array([(p.true_north, p.true_east) for p in stored], dtype=float).reshape(-1, 2)
    times = np.array([p.t for p in stored], dtype=float)
    k, dtrue, _ = nearest_pipe(world, true)
    out = []
    for i, pipe in enumerate(world.pipelines):
        mine = (k == i) & (dtrue <= DETECTED_WITHIN) if len(k) else np.zeros(0, dtype=bool)
        exposed = pipe.exposed_length()
        detected = min(_pipe_detected(pipe, true), exposed)  # samples include both ends: cap the half bin
        img = imaged.pipe_length(pipe)
        rms = _rms(pipe.nearest_many(est[mine, 0], est[mine, 1])[0]) if np.any(mine) else None
        out.append({
            "name": pipe.name, "length_m": round(pipe.length, 2), "exposed_m": round(exposed, 2),
            "detected_m": round(detected, 2),
            "detected_fraction": round(detected / exposed, 4) if exposed > 0 else None,
            "imaged_m": round(img, 2), "imaged_fraction": round(img / exposed, 4) if exposed > 0 else None,
            "track_rms_m": round(rms, 3) if rms is not None else None,
            "stored_positions": int(np.count_nonzero(mine)),
            "found_time_s": round(float(times[mine].min()), 2) if np.any(mine) else None,
        })
    return out


@dataclass(frozen=True)
class Outcome:
    outcome: str
    reason: str | None


def judge_outcome(ended: str, failsafe: str | None, pipes: list[dict[str, Any]], targets: list[str],
                  mission_reason: str | None = None, detail: str | None = None) -> Outcome:
    """The run's outcome from how it ended and what it achieved.

    ``ended``: ``end`` (the mission's own end: surface + station keeping held), ``failsafe``,
    ``time limit`` or ``error``. A mission that ended on its own is ``no_pipeline_found`` when no
    stored position lies on a pipeline, ``partial`` when a target pipe was imaged below
    COMPLETE_FRACTION of its exposed length or never found (with the mission's reason for
    stopping early first, when it gives one), else ``completed``. ``detail`` explains the ``time limit`` / ``error`` cases.
    """
    if ended == "failsafe":
        return Outcome("failsafe", f"fail-safe: {failsafe}" if failsafe else "fail-safe")
    if ended != "end":
        return Outcome(ended, detail)
    if not any(p["found_time_s"] is not None for p in pipes):
        return Outcome("no_pipeline_found", "no stored position lies on a pipeline" if pipes else "no pipeline in the scenario")
    short = []
    for p in pipes:
        if p["name"] not in targets or p["exposed_m"] <= 0:
            continue
        if p["found_time_s"] is None:
            short.append(f"pipe {p['name']} never found")
        elif (p["imaged_fraction"] or 0.0) < COMPLETE_FRACTION:
            short.append(f"pipe {p['name']} imaged {p['imaged_fraction']:.2f} of its exposed length")
    if short:  # the mission's own reason (its budget) explains the shortfall; alone it is no shortfall
        return Outcome("partial", "; ".join(r for r in (mission_reason, *short) if r))
    return Outcome("completed", None)


def inspection_passes(passes: Sequence[Any], current: tuple[float, float] = (0.0, 0.0)) -> dict[str, Any]:
    """The inspection passes against the straight-line time at the commanded speed.

    A pass is the FollowPath over a pipe's stored route from its first point to its end; the
    lead-in before it (the approach, a turn after a pop-up, the dive to camera altitude) and
    the pop-up are counted apart. ``straight_line_s`` is the route's length / the commanded
    (through-water) speed; ``with_current_s`` is the same line flown in the scenario's water
    current (north, east m/s): along each leg the ground speed is the current's along-leg part
    plus the speed left after crabbing against its cross part. Totals are over the passes
    that were flown to the end.
    """
    rows: list[dict[str, Any]] = []
    for p in passes:
        flown = p.started_at is not None and p.ended_at is not None
        with_current = _line_time(p.route, p.speed, current)
        rows.append({
            "route_m": round(p.route_m, 1),
            "speed_mps": p.speed,
            "straight_line_s": round(p.route_m / p.speed, 1),
            "with_current_s": _rounded(with_current, 1),
            "lead_in_s": round(p.started_at - p.commanded_at, 1) if p.started_at is not None else None,
            "pass_s": round(p.ended_at - p.started_at, 1) if flown else None,
            "restarts": p.restarts,
            "weaves": p.weaves,
            "extends": p.extends,
            "turnabouts": p.turnabouts,
        })
    done = [r for r in rows if r["pass_s"] is not None]

    def total(key: str) -> float | None:
        values = [r[key] for r in done]
        return round(sum(values), 1) if values and None not in values else None

    pass_s, line_s, current_s = total("pass_s"), total("straight_line_s"), total("with_current_s")
    return {
        "inspection_pass_s": pass_s,
        "inspection_straight_line_s": line_s,
        "inspection_pass_ratio": round(pass_s / line_s, 3) if pass_s is not None and line_s else None,
        "inspection_with_current_s": current_s,
        "inspection_pass_ratio_current": round(pass_s / current_s, 3) if pass_s is not None and current_s else None,
        "inspection_lead_in_s": total("lead_in_s"),
        "inspection_passes": rows,
    }


def _line_time(route: Sequence[tuple[float, float]], speed: float, current: tuple[float, float]) -> float | None:
    """Seconds to fly ``route`` at ``speed`` through water moving at ``current`` (None: a leg the
    current makes impossible to hold)."""
    t = 0.0
    for (an, ae), (bn, be) in zip(route, route[1:], strict=False):
        seg = math.hypot(bn - an, be - ae)
        if seg < 1e-9:
            continue
        un, ue = (bn - an) / seg, (be - ae) / seg
        along = current[0] * un + current[1] * ue
        cross = -current[0] * ue + current[1] * un
        if abs(cross) >= speed:
            return None
        ground = along + math.sqrt(speed * speed - cross * cross)
        if ground <= 0.0:
            return None
        t += seg / ground
    return t


def _rounded(x: float | None, nd: int) -> float | None:
    return None if x is None else round(x, nd)
