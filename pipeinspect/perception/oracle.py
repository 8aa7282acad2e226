"""Oracle perception: detections from ground-truth geometry instead of images (fast campaigns).

Per call (one ping), for each pipeline, the across-track line of the TRUE pose is
intersected with the pipe polyline; a crossing is seen if the pipe is exposed there
(burial < 1), within the swath (slant range of the pipe axis ≤ the range setting) and
beyond the nadir zone (slant range ≥ ``NADIR_ZONE`` × altitude: the first bottom return, where the
mission drops a detector's boxes too, so an oracle sees no pipe a detector could not). Its slant range (plus noise) is then
georeferenced from the ESTIMATED pose exactly as a detector box would be, so navigation
drift moves oracle detections just as it moves real ones. Misses and false alarms are drawn
from the given rates; everything random comes from ``rng``.

A pipe that crosses the track steeply lies along the across-track line rather than across
it: no single ping line meets it at a point, yet the beam sweeps over it between two calls
(a short streak across range lasting a few pings). Such pipe, clipped to the strip swept
since the previous call and to the swath, is reported as one detection per ``STREAK_CHUNK``
of its length, as a detector reports boxes along a streak.

Every detection carries ``pipe_bearing``: the true axis direction at the crossing plus
``bearing_noise`` (the navigation heading is the true one, so the estimated frame agrees);
a false alarm carries a random one.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pipeinspect.config.scenario import SideScan
from pipeinspect.geo import LocalFrame
from pipeinspect.perception.georef import NADIR_ZONE, Georeferencer, PipeDetection, Side
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.world import World

STREAK_CHUNK = 25.0  # m of pipe per detection along a steep crossing's streak
MAX_SWEEP = 5.0  # m: at most this much track between two calls counts as swept (after a gap: none)


class OraclePerception:
    def __init__(
        self, world: World, sidescan_spec: SideScan, frame: LocalFrame, rng: np.random.Generator,
        miss_rate: float = 0.0, false_alarm_rate: float = 0.0, position_noise: float = 0.0,
        pipe_radius: float = 0.0, bearing_noise: float = 0.0,
    ) -> None:
        for name, v in (("miss_rate", miss_rate), ("false_alarm_rate", false_alarm_rate)):
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"OraclePerception {name} must be in [0, 1], got {v}")
        if position_noise < 0.0:
            raise ValueError(f"OraclePerception position_noise must be >= 0, got {position_noise}")
        self.world = world
        self.spec = sidescan_spec
        self.rng = rng
        self.miss_rate = miss_rate
        self.false_alarm_rate = false_alarm_rate
        self.position_noise = position_noise
        self.pipe_radius = pipe_radius
        self.bearing_noise = bearing_noise  # rad, 1-sigma
        self._last_pose: VehicleState | None = None
        self.georef = Georeferencer(frame)
        self.calls = 0
        # Plain-float segments: (n0, e0, dn, de, length, cum-along, radius, pipe index)
        self._segs: list[tuple[float, float, float, float, float, float, float, int]] = []
        for k, p in enumerate(world.pipelines):
            for i in range(len(p.seg_len)):
                n0, e0 = (float(v) for v in p.points[i])
                dn, de = (float(v) for v in p.seg_dir[i])
                self._segs.append((n0, e0, dn, de, float(p.seg_len[i]), float(p.cum[i]), 0.5 * p.diameter, k))

    def crossings(self, pose: VehicleState) -> list[tuple[Side, float, float, int, float]]:
        """Every crossing of the across-track line with a pipe: (side, ground range of the pipe
        axis, along-pipe distance, pipeline index, |sin| of the angle between line and pipe)."""
        cs, sn = math.cos(pose.psi), math.sin(pose.psi)
        rn, re = -sn, cs  # starboard unit vector
        out: list[tuple[Side, float, float, int, float]] = []
        for n0, e0, dn, de, length, cum, _, k in self._segs:
            den = rn * de - re * dn  # cross(ray, segment)
            if abs(den) < 1e-9:
                continue
            wn, we = n0 - pose.north, e0 - pose.east
            y = (wn * de - we * dn) / den  # signed distance along the starboard ray
            s = (wn * re - we * rn) / den  # distance along the segment
            if 0.0 <= s <= length:
                side: Side = "starboard" if y >= 0.0 else "port"
                out.append((side, abs(y), cum + s, k, abs(den)))
        return out

    def observe(self, true_pose: VehicleState, est_pose: VehicleState, t: float) -> list[PipeDetection]:
        """What the detector would report for the ping at time ``t``."""
        self.calls += 1
        rng = self.rng
        est = est_pose.copy()
        est.t = t
        out = []
        rmax = self.spec.range
        hit: set[tuple[int, Side]] = set()
        for side, g, along, k, _ in self.crossings(true_pose):
            pipe = self.world.pipelines[k]
            burial = float(pipe.burial_at(along))
            if burial >= 1.0:
                continue
            zc = 0.5 * pipe.diameter * (1.0 - 2.0 * burial)  # axis height above the seabed
            slant = math.hypot(g, true_pose.altitude - zc)
            if slant > rmax or slant < NADIR_ZONE * true_pose.altitude:
                continue
            hit.add((k, side))
            det = self._detect(slant, side, est, 0.0, self._axis(k, along))
            if det is not None:
                out.append(det)
        out.extend(self._streaks(true_pose, est, hit))
        self._last_pose = true_pose.copy()
        if self.false_alarm_rate and rng.random() < self.false_alarm_rate:
            side_fa: Side = "port" if rng.random() < 0.5 else "starboard"
            slant = float(rng.uniform(min(true_pose.altitude, rmax), rmax))
            score = float(rng.uniform(0.3, 0.7))
            out.append(replace(self.georef.from_state(slant, side_fa, est, self.pipe_radius, score, None, self.calls - 1),
                               pipe_bearing=float(rng.uniform(0.0, math.pi))))
        return out

    def _detect(self, slant: float, side: Side, est: VehicleState, along_off: float, axis: float) -> PipeDetection | None:
        """A detection of pipe at ``slant`` on ``side`` (``along_off`` m ahead), or None for a miss."""
        rng = self.rng
        if self.miss_rate and rng.random() < self.miss_rate:
            return None
        if self.position_noise:
            slant = max(slant + rng.normal(0.0, self.position_noise), 0.0)
            along_off += float(rng.normal(0.0, self.position_noise))
        bearing = axis + (float(rng.normal(0.0, self.bearing_noise)) if self.bearing_noise else 0.0)
        det = self.georef.from_state(slant, side, est, self.pipe_radius, 1.0, None, self.calls - 1, along_off)
        return replace(det, pipe_bearing=bearing % math.pi)

    def _axis(self, k: int, along: float) -> float:
        """Bearing of pipeline ``k``'s axis at ``along`` (radians, modulo π)."""
        pipe = self.world.pipelines[k]
        i = int(np.clip(np.searchsorted(pipe.cum, along, side="right") - 1, 0, len(pipe.seg_len) - 1))
        dn, de = (float(v) for v in pipe.seg_dir[i])
        return math.atan2(de, dn) % math.pi

    def _streaks(self, pose: VehicleState, est: VehicleState, hit: set[tuple[int, Side]]) -> list[PipeDetection]:
        """Pipe swept by the beam since the last call that no ping line met at a point (steep crossings)."""
        last = self._last_pose
        if last is None:
            return []
        cs, sn = math.cos(pose.psi), math.sin(pose.psi)
        swept = (pose.north - last.north) * cs + (pose.east - last.east) * sn
        if not 0.0 < swept <= MAX_SWEEP:
            return []
        rmax, alt = self.spec.range, pose.altitude
        out: list[PipeDetection] = []
        for n0, e0, dn, de, length, cum, _, k in self._segs:
            wn, we = n0 - pose.north, e0 - pose.east
            x0, xd = wn * cs + we * sn, dn * cs + de * sn  # along-track: x(s) = x0 + xd s
            y0, yd = -wn * sn + we * cs, -dn * sn + de * cs  # starboard: y(s) = y0 + yd s
            lo, hi = _clip(0.0, length, x0, xd, -swept, 0.0)
            if hi <= lo:
                continue
            for side, sign in (("port", -1.0), ("starboard", 1.0)):
                if (k, side) in hit:
                    continue
                a, b = _clip(lo, hi, sign * y0, sign * yd, 0.0, rmax)
                if b - a <= 0.0:
                    continue
                pieces = max(1, math.ceil((b - a) / STREAK_CHUNK))
                for j in range(pieces):
                    sc = a + (j + 0.5) * (b - a) / pieces
                    pipe = self.world.pipelines[k]
                    burial = float(pipe.burial_at(cum + sc))
                    if burial >= 1.0:
                        continue
                    zc = 0.5 * pipe.diameter * (1.0 - 2.0 * burial)
                    slant = math.hypot(y0 + yd * sc, alt - zc)
                    if slant > rmax or slant < NADIR_ZONE * alt:
                        continue
                    det = self._detect(slant, side, est, x0 + xd * sc, math.atan2(de, dn) % math.pi)  # type: ignore[arg-type]
                    if det is not None:
                        out.append(det)
        return out


def _clip(lo: float, hi: float, c0: float, c1: float, vmin: float, vmax: float) -> tuple[float, float]:
    """The part of [lo, hi] where vmin <= c0 + c1 s <= vmax."""
    if abs(c1) < 1e-12:
        return (lo, hi) if vmin <= c0 <= vmax else (lo, lo)
    s0, s1 = (vmin - c0) / c1, (vmax - c0) / c1
    if s0 > s1:
        s0, s1 = s1, s0
    return max(lo, s0), min(hi, s1)
