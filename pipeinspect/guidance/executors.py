"""Executors: fly a maneuver on the *estimated* state, like DUNE's maneuver tasks.

Each executor turns the navigation estimate into a :class:`VehicleCommand` every step and
reports IDLE/RUNNING/DONE/ERROR like a one-maneuver PlanControlState. Path following is
line-of-sight along the legs, so current pushes the vehicle sideways and guidance corrects.
"""

from __future__ import annotations

import math

from pipeinspect.geo import LocalFrame
from pipeinspect.guidance.maneuvers import (
    FollowPath,
    FollowReference,
    Goto,
    Maneuver,
    ManeuverStatus,
    PopUp,
    Reference,
    Rows,
    StationKeeping,
    ZUnits,
    rows_waypoints,
)
from pipeinspect.vehicle.dynamics import VehicleCommand
from pipeinspect.vehicle.state import VehicleState

LOOKAHEAD = 12.0  # m, line-of-sight look-ahead
ARRIVAL_RADIUS = 4.0  # m, a waypoint counts as reached within this
CRAB_TIME_CONSTANT = 5.0  # s, smoothing of the measured crab angle (course over ground − heading)
ILOS_GAIN = 0.02  # 1/s: integral action on the cross-track error (integral line-of-sight)
ILOS_LIMIT = 6.0  # m: bound on the integral term (anti wind-up)
ILOS_BAND = 10.0  # m: integrate only this close to the leg (not while converging from afar)


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class CourseControl:
    """Steer a course over ground rather than a heading: the vehicle measures its velocity over
    ground (DVL bottom lock), so the crab angle the current imposes is known and cancelled —
    without it line-of-sight guidance settles metres off the line in a cross current."""

    def __init__(self) -> None:
        self.crab = 0.0
        self._t: float | None = None

    def heading_for(self, course: float, est: VehicleState) -> float:
        dt = 0.0 if self._t is None else est.t - self._t
        self._t = est.t
        if math.hypot(est.vn, est.ve) > 0.3 and est.u > 0.3:
            measured = wrap(math.atan2(est.ve, est.vn) - est.psi)
            # A new maneuver starts from the crab the vehicle has now, not from zero: every
            # re-commanded path would otherwise begin with a sideways transient in a current.
            gain = 1.0 if dt == 0.0 else min(dt / CRAB_TIME_CONSTANT, 1.0)
            self.crab += wrap(measured - self.crab) * gain
        return wrap(course - self.crab)


class ManeuverExecutor:
    """Base executor. ``update`` is called once per simulation step."""

    kind = "none"

    def __init__(self, maneuver: Maneuver | None, frame: LocalFrame) -> None:
        self.maneuver = maneuver
        self.frame = frame
        self.status = ManeuverStatus.IDLE
        self.message = ""
        self.start_time = 0.0
        self.cmd = VehicleCommand()
        self.course = CourseControl()

    def start(self, est: VehicleState) -> None:
        self.status = ManeuverStatus.RUNNING
        self.start_time = est.t

    def update(self, est: VehicleState) -> VehicleCommand:
        self.cmd.speed = 0.0
        self.cmd.heading = est.psi
        return self.cmd

    def fail(self, why: str) -> None:
        self.status = ManeuverStatus.ERROR
        self.message = why

    def _set_z(self, z: float, units: ZUnits) -> None:
        self.cmd.z = z
        self.cmd.z_is_altitude = units == ZUnits.ALTITUDE


class PathExecutor(ManeuverExecutor):
    """Follow a polyline of local waypoints with line-of-sight guidance."""

    def __init__(self, maneuver: Maneuver, frame: LocalFrame, radius: float = ARRIVAL_RADIUS) -> None:
        super().__init__(maneuver, frame)
        self.waypoints: list[tuple[float, float]] = []
        self.leg = 0
        self.radius = radius
        self.cross_integral = 0.0  # m, integral line-of-sight state of the current leg
        self.cross_track = 0.0  # m, signed cross-track error of the current leg (+: right of it)
        self._int_leg = -1
        self._int_t: float | None = None

    def _cross_course(self, cross: float, est: VehicleState) -> float:
        """Line-of-sight course correction with integral action: whatever the crab-angle
        estimate misses (a biased velocity over ground, a current that changes along the
        leg) the integral removes, so the steady cross-track offset goes to zero."""
        if self._int_leg != self.leg:
            self._int_leg, self.cross_integral = self.leg, 0.0
        dt = 0.0 if self._int_t is None else max(est.t - self._int_t, 0.0)
        self._int_t = est.t
        if abs(cross) < ILOS_BAND:
            self.cross_integral += ILOS_GAIN * cross * dt
            self.cross_integral = min(max(self.cross_integral, -ILOS_LIMIT), ILOS_LIMIT)
        self.cross_track = cross
        return math.atan2(cross + self.cross_integral, LOOKAHEAD)

    def _follow(self, est: VehicleState, speed: float) -> None:
        while self.leg < len(self.waypoints) - 1:
            (an, ae), (bn, be) = self.waypoints[self.leg], self.waypoints[self.leg + 1]
            dn, de = bn - an, be - ae
            seg = math.hypot(dn, de)
            if seg < 1e-6:
                self.leg += 1
                continue
            dn, de = dn / seg, de / seg
            rn, re = est.north - an, est.east - ae
            along = rn * dn + re * de
            if along >= seg or math.hypot(bn - est.north, be - est.east) < self.radius:
                self.leg += 1
                continue
            cross = -rn * de + re * dn  # positive: vehicle is right of the leg
            self.cmd.heading = self.course.heading_for(math.atan2(de, dn) - self._cross_course(cross, est), est)
            self.cmd.speed = speed
            return
        self.status = ManeuverStatus.DONE
        self.cmd.speed = 0.0


class GotoExecutor(PathExecutor):
    kind = "goto"

    def __init__(self, maneuver: Goto, frame: LocalFrame, radius: float = ARRIVAL_RADIUS) -> None:
        super().__init__(maneuver, frame, radius)
        self.goto = maneuver
        self.target = frame.ned(math.degrees(maneuver.lat), math.degrees(maneuver.lon))

    def start(self, est: VehicleState) -> None:
        super().start(est)
        self.waypoints = [(est.north, est.east), self.target]
        self._set_z(self.goto.z, self.goto.z_units)

    def update(self, est: VehicleState) -> VehicleCommand:
        if self.status is ManeuverStatus.RUNNING:
            if self.goto.timeout and est.t - self.start_time > self.goto.timeout:
                self.fail("goto timed out")
            else:
                self._follow(est, self.goto.speed)
        if self.status is not ManeuverStatus.RUNNING:
            self.cmd.speed = 0.0
        return self.cmd


class RowsExecutor(PathExecutor):
    kind = "rows"

    def __init__(self, maneuver: Rows, frame: LocalFrame, radius: float = ARRIVAL_RADIUS) -> None:
        super().__init__(maneuver, frame, radius)
        self.rows = maneuver
        self.pattern = rows_waypoints(maneuver, frame)

    def start(self, est: VehicleState) -> None:
        super().start(est)
        self.waypoints = [(est.north, est.east), *self.pattern]
        self._set_z(self.rows.z, self.rows.z_units)

    def update(self, est: VehicleState) -> VehicleCommand:
        if self.status is ManeuverStatus.RUNNING:
            self._follow(est, self.rows.speed)
        if self.status is not ManeuverStatus.RUNNING:
            self.cmd.speed = 0.0
        return self.cmd


class FollowPathExecutor(PathExecutor):
    """Fly through the FollowPath's points at one speed; DONE after the last. Like DUNE, each
    point's z is the maneuver's z plus the point's z offset, commanded on the leg to that point."""

    kind = "follow_path"

    def __init__(self, maneuver: FollowPath, frame: LocalFrame, radius: float = ARRIVAL_RADIUS) -> None:
        super().__init__(maneuver, frame, radius)
        self.path = maneuver
        n0, e0 = frame.ned(math.degrees(maneuver.lat), math.degrees(maneuver.lon))
        self.pattern = [(n0 + x, e0 + y) for x, y, _ in maneuver.points]
        self.z_of_leg = [maneuver.z + dz for _, _, dz in maneuver.points]

    def start(self, est: VehicleState) -> None:
        super().start(est)
        self.waypoints = [(est.north, est.east), *self.pattern]
        self._set_z(self.z_of_leg[0] if self.z_of_leg else self.path.z, self.path.z_units)

    def update(self, est: VehicleState) -> VehicleCommand:
        if self.status is ManeuverStatus.RUNNING:
            if self.path.timeout and est.t - self.start_time > self.path.timeout:
                self.fail("follow path timed out")
            else:
                self._follow(est, self.path.speed)
                if self.leg < len(self.z_of_leg):
                    self._set_z(self.z_of_leg[self.leg], self.path.z_units)
        if self.status is not ManeuverStatus.RUNNING:
            self.cmd.speed = 0.0
        return self.cmd


POPUP_FIX_TIME = 1.0  # s at the surface until a GPS fix (DUNE's GPS reports at 1 Hz)
ELEVATOR_RADIUS = 15.0  # m: DUNE's "PopUp -- Elevator Radius" (etc/auv/maneuvers.ini)
ELEVATOR_TOLERANCE = 0.3  # m: DUNE's Elevate is over this close to its z (c_elevator_tolerance)


class PopUpExecutor(PathExecutor):
    """DUNE's PopUp: transit to the point at z (skipped with FLG_CURR_POS), climb to the surface
    circling where the climb began (DUNE's Elevate: a loiter of ``ELEVATOR_RADIUS`` at the
    maneuver's speed, clockwise up, counter-clockwise down), at the surface either station-keep
    within ``radius`` for ``duration`` s (FLG_STATION_KEEP or FLG_WAIT_AT_SURFACE: DUNE sets both
    when either is given) or just take a GPS fix, then dive back to z circling where it surfaced;
    DONE there. ERROR past ``timeout``."""

    kind = "popup"

    def __init__(self, maneuver: PopUp, frame: LocalFrame, radius: float = ARRIVAL_RADIUS) -> None:
        super().__init__(maneuver, frame, radius)
        self.popup = maneuver
        self.target = frame.ned(math.degrees(maneuver.lat), math.degrees(maneuver.lon))
        self.stage = "transit"
        self.surfaced_at: float | None = None
        self.keep = bool(maneuver.flags & (PopUp.FLG_STATION_KEEP | PopUp.FLG_WAIT_AT_SURFACE))
        self.station: StationKeepingExecutor | None = None
        self.centre = self.target

    def start(self, est: VehicleState) -> None:
        super().start(est)
        if self.popup.flags & PopUp.FLG_CURR_POS:
            self._ascend(est)
        else:
            self.waypoints = [(est.north, est.east), self.target]
            self._set_z(self.popup.z, self.popup.z_units)

    def _ascend(self, est: VehicleState) -> None:
        self.stage = "ascend"
        self.centre = (est.north, est.east)
        self._set_z(0.0, ZUnits.DEPTH)

    def _loiter(self, est: VehicleState, clockwise: bool) -> None:
        """Circle ``centre`` at ``ELEVATOR_RADIUS``: the tangent course, turned towards the circle
        by the line-of-sight angle of the radial error (from the centre the vehicle first runs out
        to the circle along its heading)."""
        dn, de = est.north - self.centre[0], est.east - self.centre[1]
        dist = math.hypot(dn, de)
        sign = 1.0 if clockwise else -1.0
        bearing = math.atan2(de, dn) if dist > 1e-6 else est.psi - sign * math.pi / 2.0
        radial = math.atan2(dist - ELEVATOR_RADIUS, LOOKAHEAD)
        self.cmd.heading = self.course.heading_for(bearing + sign * (math.pi / 2.0 + radial), est)
        self.cmd.speed = self.popup.speed

    def update(self, est: VehicleState) -> VehicleCommand:
        if self.status is not ManeuverStatus.RUNNING:
            self.cmd.speed = 0.0
            return self.cmd
        if self.popup.timeout and est.t - self.start_time > self.popup.timeout:
            self.fail("popup timed out")
            self.cmd.speed = 0.0
            return self.cmd
        if self.stage == "transit":
            self._follow(est, self.popup.speed)
            if self.status is ManeuverStatus.DONE:  # reached the point: now up
                self.status = ManeuverStatus.RUNNING
                self._ascend(est)
        if self.stage == "ascend":
            self._loiter(est, clockwise=True)
            if est.depth <= ELEVATOR_TOLERANCE:
                self.stage = "surface"
                self.surfaced_at = est.t
                if self.keep:
                    la, lo = self.frame.latlon(est.north, est.east)
                    sk = StationKeeping(math.radians(la), math.radians(lo), 0.0, ZUnits.DEPTH,
                                        max(self.popup.radius, 1.0), 0.0, self.popup.speed)
                    self.station = StationKeepingExecutor(sk, self.frame)
                    self.station.start(est)
        if self.stage == "surface":
            assert self.surfaced_at is not None
            if self.station is not None:
                self.cmd = self.station.update(est)
            else:
                self.cmd.speed = 0.0
            wait = self.popup.duration if self.keep else POPUP_FIX_TIME
            if est.t - self.surfaced_at >= wait:
                self.stage = "descend"
                self.station = None
                self.centre = (est.north, est.east)
                self.cmd = VehicleCommand(est.psi, self.popup.speed)
                self._set_z(self.popup.z, self.popup.z_units)
        if self.stage == "descend":
            self._loiter(est, clockwise=False)
            z_now = est.altitude if self.cmd.z_is_altitude else est.depth
            if abs(z_now - self.cmd.z) <= ELEVATOR_TOLERANCE or (not self.cmd.z_is_altitude and self.cmd.z <= 0.0):
                self.status = ManeuverStatus.DONE
                self.cmd.speed = 0.0
        return self.cmd


class StationKeepingExecutor(ManeuverExecutor):
    """Drive back to the centre whenever outside ``radius``; idle (drift) inside it."""

    kind = "station_keeping"

    def __init__(self, maneuver: StationKeeping, frame: LocalFrame) -> None:
        super().__init__(maneuver, frame)
        self.sk = maneuver
        self.centre = frame.ned(math.degrees(maneuver.lat), math.degrees(maneuver.lon))
        self.inside_time = 0.0
        self._returning = True
        self._last_t: float | None = None

    def start(self, est: VehicleState) -> None:
        super().start(est)
        self._set_z(self.sk.z, self.sk.z_units)

    def update(self, est: VehicleState) -> VehicleCommand:
        if self.status is not ManeuverStatus.RUNNING:
            self.cmd.speed = 0.0
            return self.cmd
        dt = 0.0 if self._last_t is None else est.t - self._last_t
        self._last_t = est.t
        dn, de = self.centre[0] - est.north, self.centre[1] - est.east
        dist = math.hypot(dn, de)
        # Hysteresis: go back at the edge, stop near the centre, so the vehicle is not always driving.
        if dist > 0.8 * self.sk.radius:
            self._returning = True
        elif dist < 0.3 * self.sk.radius:
            self._returning = False
        if self._returning:
            self.cmd.heading = self.course.heading_for(math.atan2(de, dn), est)
            self.cmd.speed = self.sk.speed
        else:
            self.cmd.speed = 0.0
        if dist <= self.sk.radius:
            self.inside_time += dt
        if self.sk.duration and self.inside_time >= self.sk.duration:
            self.status = ManeuverStatus.DONE
            self.cmd.speed = 0.0
        return self.cmd


class FollowReferenceExecutor(ManeuverExecutor):
    """Steer to the latest :class:`Reference`; ERROR when none arrives for ``timeout`` s."""

    kind = "follow_reference"

    def __init__(self, maneuver: FollowReference, frame: LocalFrame) -> None:
        super().__init__(maneuver, frame)
        self.fr = maneuver
        self.reference: Reference | None = None
        self.ref_ned: tuple[float, float] | None = None
        self.last_ref_time = 0.0
        self.near_xy = False
        self.near_z = False

    def start(self, est: VehicleState) -> None:
        super().start(est)
        self.last_ref_time = est.t

    def set_reference(self, ref: Reference, t: float) -> None:
        if self.status is not ManeuverStatus.RUNNING:
            return
        self.last_ref_time = t
        if ref.done:
            self.status = ManeuverStatus.DONE
            return
        self.reference = ref
        self.ref_ned = self.frame.ned(math.degrees(ref.lat), math.degrees(ref.lon))
        self._set_z(ref.z, ref.z_units)

    def update(self, est: VehicleState) -> VehicleCommand:
        if self.status is ManeuverStatus.RUNNING and est.t - self.last_ref_time > self.fr.timeout:
            self.fail(f"no Reference for {self.fr.timeout:.1f} s")
        if self.status is not ManeuverStatus.RUNNING or self.reference is None or self.ref_ned is None:
            self.cmd.speed = 0.0 if self.status is not ManeuverStatus.RUNNING else self.cmd.speed
            return self.cmd
        dn, de = self.ref_ned[0] - est.north, self.ref_ned[1] - est.east
        dist = math.hypot(dn, de)
        self.near_xy = dist < 5.0
        z_now = est.altitude if self.cmd.z_is_altitude else est.depth
        self.near_z = abs(z_now - self.reference.z) < 1.0
        if dist > 1.0:
            self.cmd.heading = self.course.heading_for(math.atan2(de, dn), est)
        self.cmd.speed = self.reference.speed
        return self.cmd


def make_executor(maneuver: Maneuver, frame: LocalFrame) -> ManeuverExecutor:
    if isinstance(maneuver, Goto):
        return GotoExecutor(maneuver, frame)
    if isinstance(maneuver, Rows):
        return RowsExecutor(maneuver, frame)
    if isinstance(maneuver, StationKeeping):
        return StationKeepingExecutor(maneuver, frame)
    if isinstance(maneuver, FollowReference):
        return FollowReferenceExecutor(maneuver, frame)
    if isinstance(maneuver, FollowPath):
        return FollowPathExecutor(maneuver, frame)
    if isinstance(maneuver, PopUp):
        return PopUpExecutor(maneuver, frame)
    raise TypeError(f"unsupported maneuver {type(maneuver).__name__}")
