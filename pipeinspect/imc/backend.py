"""The vehicle backend over IMC: fly the mission's maneuvers on DUNE (or ``serve-imc``) with imcpy.

Discovery as DUNE expects it: our Announce (an ``imc+udp://`` service on the bound host) goes
by unicast to the discovery ports, a Heartbeat goes to the vehicle every second; the
vehicle's id is learned from its Announce (or, failing that, from the first message that
comes from ``host:port``). Every maneuver is a one-maneuver plan with a unique ``plan_id``
started by ``PlanControl START``; its fate is read from the replies to *our* ``request_id``
(echoed REQUESTs are ignored) and from ``PlanControlState`` for *our* ``plan_id``:
READY + SUCCESS is done, a FAILURE reply or outcome is an ERROR carrying DUNE's message.

DUNE sends no FuelLevel and no side-scan data: the backend runs the project's BatteryModel
on the reported speed, and ``sensor_pose()`` is the latest estimate for the run loop to render
the sonar from. Time is the vehicle's (message stamps), so ``advance`` waits
``duration / speedup`` wall seconds without being told the speedup.

With ``lockstep=True`` (against ``serve-imc --lockstep``) ``advance`` instead asks the vehicle to
simulate exactly ``duration`` and waits for the state at its end: the vehicle never runs ahead of
a slow client, and the backend's clock is the sum of the steps, as in the in-process simulator.
"""

from __future__ import annotations

import asyncio
import atexit
import itertools
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import imcpy
from imcpy.decorators import Periodic, Subscribe

from pipeinspect.backend import FaultSchedule, ManeuverState, VehicleBackend
from pipeinspect.config.errors import UserError
from pipeinspect.config.scenario import Battery, Fault, Scenario
from pipeinspect.geo import LocalFrame
from pipeinspect.guidance.maneuvers import Maneuver, ManeuverStatus, Reference, StationKeeping
from pipeinspect.imc.clock import LOCKSTEP_TOPIC, RemoteClock
from pipeinspect.imc.convert import maneuver_to_imc, reference_to_imc, state_from_imc, truth_from_imc
from pipeinspect.imc.node import (
    BROADCAST_ID,
    DISCOVERY_PORTS,
    LinkStats,
    LoopbackNode,
    is_loopback,
    udp_services,
)
from pipeinspect.imc.validate import ManeuverError, state_ok, validate_maneuver, validate_reference
from pipeinspect.vehicle.battery import BatteryModel
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.world import World

log = logging.getLogger(__name__)

CLIENT_ID = 0x4001
PC = imcpy.PlanControl
PCS = imcpy.PlanControlState
MIN_STATION_RADIUS = 10.0  # DUNE's StationKeeping minimum


@dataclass
class _Command:
    """One maneuver sent as a plan, and what the vehicle has said about it."""

    plan_id: str
    request_id: int
    kind: str
    started_at: float
    sent_wall: float
    acked: bool = False
    executing: bool = False
    status: ManeuverStatus = ManeuverStatus.RUNNING
    message: str = ""


LOCKSTEP_RESEND = 1.0  # wall s before a lockstep request is sent again
LOCKSTEP_CHECK = 1.5  # wall s of listening at connect: a real-time vehicle reports unasked meanwhile


@dataclass
class _Step:
    """One lockstep step's states, as they arrived (the run loop consumes them in order)."""

    t: float
    state: VehicleState
    pose: VehicleState
    truth: VehicleState | None


@dataclass
class _Lockstep:
    """The lockstep clock and queue. Backend time 0 is the first state's stamp; each requested step
    has its time fixed when it is asked for (the float sum of the durations, as the simulator
    adds them), and the state answering it gets exactly that time."""

    stamp0: float | None = None
    time: float = 0.0  # the step the run loop has consumed
    expected: deque[float] = field(default_factory=deque)  # asked for, not yet arrived
    arrived: deque[_Step] = field(default_factory=deque)  # arrived, not yet consumed
    truth: VehicleState | None = None  # SimulatedState of the step whose EstimatedState comes next
    waiting_since: float | None = None
    ahead_warned: bool = False
    unasked: int = 0  # states that answered no request

    def time_of(self, stamp: float) -> float | None:
        """The step time a stamp answers; None when it answers nothing asked (a repeat)."""
        if self.stamp0 is None:
            return None
        t = stamp - self.stamp0
        while self.expected and self.expected[0] < t - 1e-3:
            self.expected.popleft()  # lost on the way: the next state supersedes it
        if self.expected and abs(self.expected[0] - t) < 1e-3:
            return self.expected[0]
        return None

    def ask(self, duration: float, steps: int) -> float:
        """Plan ``steps`` steps of ``duration`` after the last one planned; returns the last time."""
        t = self.expected[-1] if self.expected else (self.arrived[-1].t if self.arrived else self.time)
        for _ in range(steps):
            t = t + duration
            self.expected.append(t)
        return t


class VehicleLinkError(UserError, RuntimeError):
    """The vehicle did not answer (no EstimatedState within the connect timeout)."""


class ImcBackend(VehicleBackend):
    """A :class:`~pipeinspect.backend.VehicleBackend` that commands a DUNE vehicle over IMC.

    ``silence_timeout`` (wall s) without a message from the vehicle sets :attr:`link_lost`
    and turns :meth:`maneuver_state` into ERROR "vehicle silent ..."; ``reply_timeout``
    (wall s) without any answer to a START does the same for that maneuver; ``timeout``
    bounds :meth:`wait_ready`. ``seabed_depth(north, east)`` (the scenario world's) gives the
    sensor pose an altitude over the *project's* seabed, which the sonar is rendered on.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 6002,
        frame: LocalFrame | None = None,
        battery_spec: Battery | None = None,
        *,
        imc_id: int = CLIENT_ID,
        sys_name: str = "ccu-pipeinspect",
        bind_host: str = "127.0.0.1",
        bind_port: int = 0,
        announce_ports: Iterable[int] = DISCOVERY_PORTS,
        listen_ports: Iterable[int] | None = None,
        silence_timeout: float = 5.0,
        reply_timeout: float = 5.0,
        timeout: float = 60.0,
        seabed_depth: Callable[[float, float], float] | None = None,
        faults: Sequence[Fault] = (),
        world: World | None = None,
        max_extrapolation: float = 2.0,
        truth_extrapolation: float = 3.0,
        lockstep: bool = False,
        lockstep_steps: int = 1,
        link_grace: float = 10.0,
    ) -> None:
        if frame is None:
            raise ValueError("ImcBackend needs the scenario's LocalFrame (frame=...)")
        self.frame = frame
        self.vehicle_addr = (host, port)
        self.battery = BatteryModel(battery_spec or Battery())
        self.silence_timeout = silence_timeout
        self.link_grace = link_grace
        self.reply_timeout = reply_timeout
        self.timeout = timeout
        self.seabed_depth = seabed_depth or (world.seabed_depth if world is not None else None)
        # The scenario's faults on the vehicle clock: battery drops hit our BatteryModel, sonar
        # dropouts are read by the run loop's perception; DUNE's navigation is its own.
        self.faults = FaultSchedule(list(faults))
        self.max_extrapolation = max_extrapolation
        # DUNE's SimulatedState reaches a client at 0.5 Hz: the true pose is dead-reckoned across
        # a whole gap (and a late one) rather than frozen for 2 s and jumping.
        self.truth_extrapolation = max(truth_extrapolation, max_extrapolation)
        self.max_lag = 1.0
        self._due: float | None = None
        self.lockstep = lockstep
        self.lockstep_steps = max(1, int(lockstep_steps))
        self._ls = _Lockstep()
        self.clock = RemoteClock()
        self._lock = threading.Lock()
        self._fresh = threading.Condition(self._lock)
        self._ids = itertools.count(1)
        self._cmd: _Command | None = None
        self._state: VehicleState | None = None
        self._pose: VehicleState | None = None
        self._truth: VehicleState | None = None
        self._last_heard: float | None = None
        self._vehicle_fuel: float | None = None
        self._near_xy = False
        self.vehicle_id: int | None = None
        self.vehicle_name = ""
        self.op_mode: int | None = None
        self.last_error = ""
        self.node = _ClientNode(self, imc_id, sys_name, bind_host, bind_port, announce_ports, listen_ports)

    @classmethod
    def for_scenario(cls, scenario: Scenario, host: str = "127.0.0.1", port: int = 6002, *,
                     world: World | None = None, base_dir: Path | None = None, connect: bool = True,
                     **options: Any) -> ImcBackend:
        """The backend for ``scenario`` (its frame, battery, faults and seabed), connected unless
        ``connect=False``; closed at interpreter exit if the caller does not close it."""
        world = world or World(scenario, base_dir)
        # Lockstep asks for one tree tick's steps at a time (the run loop's steps_per_tick).
        options.setdefault("lockstep_steps", round(1.0 / (scenario.mission.tick_rate_hz * scenario.time_step)))
        backend = cls(host, port, world.frame, scenario.vehicle.battery, faults=scenario.faults, world=world,
                      **options)
        atexit.register(backend.close)
        try:
            return backend.connect() if connect else backend.start()
        except BaseException:
            backend.close()
            raise

    # -- lifecycle ------------------------------------------------------------------------
    def start(self) -> ImcBackend:
        self.node.start()
        return self

    def connect(self) -> ImcBackend:
        """Start and wait for the first EstimatedState (in lockstep, and check the vehicle is)."""
        self.start()
        self.wait_ready()
        if self.lockstep:
            deadline = time.monotonic() + LOCKSTEP_CHECK
            with self._fresh:
                while self._ls.unasked < 2 and time.monotonic() < deadline:
                    self._fresh.wait(deadline - time.monotonic())
                if self._ls.unasked >= 2:
                    host, port = self.vehicle_addr
                    raise VehicleLinkError(
                        f"--imc-lockstep: the vehicle at {host}:{port} runs on its own clock (its states arrive "
                        "unasked); start it with `pipeinspect serve-imc --lockstep`, or run without --imc-lockstep")
        return self

    def wait_ready(self, timeout: float | None = None) -> VehicleState:
        limit = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + limit
        with self._fresh:
            while self._state is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    host, port = self.vehicle_addr
                    raise VehicleLinkError(
                        f"no EstimatedState from {host}:{port} within {limit:.0f} s "
                        f"(is DUNE or `pipeinspect serve-imc` running there? {self.node.stats})")
                self._fresh.wait(min(left, 0.2))
            return self._state.copy()

    def close(self) -> None:
        self.node.close()
        atexit.unregister(self.close)

    def __enter__(self) -> ImcBackend:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- link status ----------------------------------------------------------------------
    @property
    def stats(self) -> LinkStats:
        return self.node.stats

    @property
    def connected(self) -> bool:
        return self._state is not None

    @property
    def silent_for(self) -> float:
        """Wall seconds since the vehicle last said anything (0 before it ever did)."""
        heard = self._last_heard
        return 0.0 if heard is None else time.monotonic() - heard

    @property
    def link_lost(self) -> bool:
        """The vehicle spoke once and has been silent for ``silence_timeout``: fail-safe time.
        In lockstep the vehicle speaks only when asked: lost is a step unanswered that long."""
        if self.lockstep:
            since = self._ls.waiting_since
            return since is not None and time.monotonic() - since > self.silence_timeout
        return self._last_heard is not None and self.silent_for > self.silence_timeout

    @property
    def link_dead(self) -> bool:
        """Silent for ``silence_timeout + link_grace``: the fail-safe had its chance, the link is
        gone for good and the run must end (its clock would only extrapolate from here)."""
        return self._last_heard is not None and self.silent_for > self.silence_timeout + self.link_grace

    @property
    def speedup(self) -> float:
        """Vehicle seconds per wall second, measured from the message stamps."""
        return self.clock.rate

    # -- VehicleBackend -------------------------------------------------------------------
    @property
    def time(self) -> float:
        with self._lock:
            return self._now()

    @property
    def due_time(self) -> float:
        """When the last step of the schedule was due (vehicle clock): ``time`` minus this is
        how late the caller is."""
        with self._lock:
            return self._now() if self._due is None else self._due

    def _now(self) -> float:
        if self.lockstep and self._ls.stamp0 is not None:
            return self._ls.time
        # Never before the newest report: a busy client's clock estimate can trail the stamps by
        # a tick, and a pose from the "future" would be extrapolated backwards by nobody.
        now = self.clock.now()
        for s in (self._truth, self._pose):
            if s is not None and s.t > now:
                now = s.t
        return now

    def execute(self, maneuver: Maneuver) -> None:
        try:
            validate_maneuver(maneuver)
        except ManeuverError as err:  # never sent: the maneuver fails here, as DUNE would refuse it
            with self._lock:
                self._cmd = _Command(f"pipeinspect-invalid-{maneuver.kind}", -1, maneuver.kind,
                                     self.clock.now(), time.monotonic(), status=ManeuverStatus.ERROR,
                                     message=f"invalid maneuver: {err}")
            log.warning("maneuver not sent: %s", err)
            return
        if isinstance(maneuver, StationKeeping) and maneuver.radius < MIN_STATION_RADIUS:
            log.warning("StationKeeping radius %.1f m raised to DUNE's %.0f m minimum", maneuver.radius,
                        MIN_STATION_RADIUS)
            maneuver = replace(maneuver, radius=MIN_STATION_RADIUS)
        arg = maneuver_to_imc(maneuver)
        self._lockstep_command()
        n = next(self._ids)
        msg = PC()
        msg.type, msg.op = PC.TypeEnum.REQUEST, PC.OperationEnum.START
        msg.request_id = n % 65536
        msg.plan_id = f"pipeinspect-{n}-{maneuver.kind}"
        msg.flags = 0
        msg.arg = arg
        with self._lock:
            self._cmd = _Command(msg.plan_id, msg.request_id, maneuver.kind, self._now(), time.monotonic())
            self._near_xy = False
        log.info("start %s (request %d)", msg.plan_id, msg.request_id)
        self.node.call(self.node.send_vehicle, msg)

    def send_reference(self, ref: Reference) -> None:
        try:
            validate_reference(ref)
        except ManeuverError as err:
            log.warning("reference not sent: %s", err)
            return
        self._lockstep_command()
        self.node.call(self.node.send_vehicle, reference_to_imc(ref))

    def stop(self) -> None:
        msg = PC()
        msg.type, msg.op = PC.TypeEnum.REQUEST, PC.OperationEnum.STOP
        msg.request_id = next(self._ids) % 65536
        msg.flags = 0
        with self._lock:
            if self._cmd is not None:
                msg.plan_id = self._cmd.plan_id
            self._cmd = None  # the FAILURE outcome a STOP leaves is ours, not an error
        self.node.call(self.node.send_vehicle, msg)

    def abort(self) -> None:
        """IMC Abort, addressed to the vehicle's id exactly (DUNE ignores it otherwise)."""
        if self.vehicle_id is None:
            log.warning("Abort not sent: the vehicle's IMC id is not known yet")
            return
        with self._lock:
            self._cmd = None
        self.node.call(self.node.send_vehicle, imcpy.Abort())

    def advance(self, duration: float) -> None:
        """Wait until the vehicle clock reaches the end of this step. Steps are laid end to end
        (the next starts where this one was due, not when the caller came back), so the
        caller's own work between calls does not stretch its tick; more than ``max_lag``
        behind, the schedule restarts from now."""
        if self.lockstep:
            self._advance_lockstep(duration)
            return
        now = self.time
        base = self._due if self._due is not None and now - self._due <= self.max_lag else now
        target = self._due = base + duration
        while True:
            now = self.time
            if now >= target - 1e-9:
                return
            rate = self.clock.rate
            wait = (target - now) / rate if math.isfinite(rate) and rate > 0 else 0.01
            time.sleep(min(max(wait, 0.0), 0.1) if math.isfinite(wait) else 0.01)

    def _advance_lockstep(self, duration: float) -> None:
        """Consume the next step's states; when none has arrived, ask for ``lockstep_steps`` more
        (one tree tick's worth: the mission commands only between ticks, so the vehicle is never
        ahead when a command goes out) and wait. A request is repeated every ``LOCKSTEP_RESEND``
        wall s (a datagram may be lost) until ``silence_timeout``, then :attr:`link_lost`."""
        with self._fresh:
            ls = self._ls
            if ls.stamp0 is None:
                raise VehicleLinkError("lockstep: no state from the vehicle yet (call connect() first)")
            if not ls.arrived and not ls.expected:
                ls.ask(duration, self.lockstep_steps)
            first = time.monotonic()
            ls.waiting_since = first
            while not ls.arrived:
                if time.monotonic() - first > self.silence_timeout:
                    return  # link_lost says so from now on; the run loop fails safe
                if not ls.expected:
                    ls.ask(duration, self.lockstep_steps)
                request = imcpy.Event()
                request.topic = LOCKSTEP_TOPIC
                request.data = f"until={ls.stamp0 + ls.expected[-1]!r}"
                self.node.call(self.node.send_vehicle, request)
                self._fresh.wait_for(lambda: bool(ls.arrived), timeout=LOCKSTEP_RESEND)
            ls.waiting_since = None
            step = ls.arrived.popleft()
            ls.time = self._due = step.t
            self._state, self._pose = step.state, step.pose
            if step.truth is not None:
                self._truth = step.truth

    def _lockstep_command(self) -> None:
        """A command while the vehicle is ahead of us would land on a later step than asked."""
        if self.lockstep and (self._ls.arrived or self._ls.expected) and not self._ls.ahead_warned:
            self._ls.ahead_warned = True
            log.warning("lockstep: a command while %d step(s) are ahead: the vehicle applies it late",
                        len(self._ls.arrived) + len(self._ls.expected))

    def estimated_state(self) -> VehicleState | None:
        """DUNE's latest estimate, dead-reckoned to :attr:`time` (at most ``max_extrapolation`` s):
        reports come at ~2 Hz, the run loop steps at 10 Hz and pings the sonar on the way."""
        with self._lock:
            return None if self._state is None else self._project(self._state, self._now())

    def sensor_pose(self) -> VehicleState | None:
        """Ground truth when the vehicle sends SimulatedState (DUNE's simulator, ``serve-imc``),
        otherwise the estimate; at the project's seabed altitude either way."""
        with self._lock:
            now = self._now()
            truth = self._truth
            if truth is not None and now - truth.t <= self.truth_extrapolation:
                return self._project(truth, now, self.truth_extrapolation)
            return None if self._pose is None else self._project(self._pose, now)

    def _project(self, s: VehicleState, t: float, limit: float | None = None) -> VehicleState:
        dt = min(max(t - s.t, 0.0), self.max_extrapolation if limit is None else limit)
        p = s.copy()
        if dt > 0.0:
            p.t = s.t + dt
            p.north += s.vn * dt
            p.east += s.ve * dt
            p.depth = max(s.depth + s.w * dt, 0.0)
            p.psi = math.remainder(s.psi + s.r * dt, math.tau)
            if self.seabed_depth is not None and (s is self._pose or s is self._truth):
                p.altitude = self.seabed_depth(p.north, p.east) - p.depth
            else:
                p.altitude = s.altitude - (p.depth - s.depth)
        return p

    def maneuver_state(self) -> ManeuverState:
        with self._lock:
            cmd = self._cmd
            if self.link_lost:
                kind = cmd.kind if cmd else "none"
                started = cmd.started_at if cmd else 0.0
                return ManeuverState(ManeuverStatus.ERROR, kind, f"vehicle silent for {self.silent_for:.1f} s",
                                     started)
            if cmd is None:
                return ManeuverState(ManeuverStatus.IDLE)
            if (cmd.status is ManeuverStatus.RUNNING and not (cmd.acked or cmd.executing)
                    and time.monotonic() - cmd.sent_wall > self.reply_timeout):
                cmd.status = ManeuverStatus.ERROR
                cmd.message = f"no reply to PlanControl START {cmd.plan_id} within {self.reply_timeout:.0f} s"
            near = self._near_xy and cmd.kind == "follow_reference"
            return ManeuverState(cmd.status, cmd.kind, cmd.message, cmd.started_at, near)

    def fuel_level(self) -> float | None:
        with self._lock:
            if self._vehicle_fuel is not None:
                return self._vehicle_fuel
            return self.battery.percent if self._state is not None else None

    def energy_used_wh(self) -> float | None:
        """Our battery model's estimate (DUNE's simulator reports no energy)."""
        with self._lock:
            return self.battery.used_wh

    # -- from the loop thread ---------------------------------------------------------------
    def _heard(self) -> None:
        self._last_heard = time.monotonic()

    def _on_estimated_state(self, msg: imcpy.EstimatedState) -> None:
        if not state_ok(msg):
            self.stats.bad_fields += 1
            return
        with self._fresh:
            prev = self._state
            t_clock = self.clock.observe(msg.timestamp)
            t: float | None = t_clock
            if self.lockstep:
                ls = self._ls
                if ls.stamp0 is None:
                    ls.stamp0, t = msg.timestamp, 0.0
                elif (t := ls.time_of(msg.timestamp)) is None:
                    if not ls.expected and msg.timestamp != ls.stamp0:
                        ls.unasked += 1  # nobody asked: a vehicle on its own clock
                        self._fresh.notify_all()
                    return  # a repeat of a state already had
                prev = ls.arrived[-1].state if ls.arrived else self._state
            assert t is not None
            state = state_from_imc(msg, self.frame, t)
            if self.seabed_depth is not None:
                pose_alt = self.seabed_depth(state.north, state.east) - state.depth
                if state.altitude < 0:  # DUNE reports -1 without a bottom lock
                    state.altitude = pose_alt
                pose = state.copy()
                pose.altitude = pose_alt
            else:
                pose = state.copy()
            if prev is not None and t > prev.t:
                self.battery.step(max(state.u, 0.0), t - prev.t)
            for f in self.faults.due(t):
                if f.kind == "battery_drop" and f.level is not None:
                    self.battery.set_percent(min(f.level, self.battery.percent))
                else:
                    log.warning("fault %s at t=%.0f s cannot be applied to an IMC vehicle", f.kind, f.time)
            if self.lockstep and self._state is not None:
                ls = self._ls
                ls.expected.popleft()
                truth = ls.truth if ls.truth is not None and ls.truth.t == t else None
                ls.arrived.append(_Step(t, state, pose, truth))
                ls.truth = None
            else:
                self._state, self._pose = state, pose
            self._fresh.notify_all()

    def _on_simulated_state(self, msg: imcpy.SimulatedState) -> None:
        if not state_ok(msg):
            self.stats.bad_fields += 1
            return
        with self._lock:
            t = self.clock.to_time(msg.timestamp)
            if self.lockstep:
                t = 0.0 if self._ls.stamp0 == msg.timestamp else self._ls.time_of(msg.timestamp)
            if t is None:
                return
            truth = truth_from_imc(msg, self.frame, t)
            if self.seabed_depth is not None:
                truth.altitude = self.seabed_depth(truth.north, truth.east) - truth.depth
            elif self._state is not None:
                truth.altitude = self._state.altitude
            if self.lockstep and t > 0.0:
                self._ls.truth = truth  # its EstimatedState follows: the step is complete then
            else:
                self._truth = truth

    def _on_plan_control(self, msg: imcpy.PlanControl) -> None:
        with self._lock:
            cmd = self._cmd
            if cmd is None or msg.request_id != cmd.request_id or msg.op != PC.OperationEnum.START:
                return
            if msg.type == PC.TypeEnum.FAILURE:
                cmd.status = ManeuverStatus.ERROR
                cmd.message = msg.info or f"plan {cmd.plan_id} failed"
                log.warning("vehicle: %s: %s", cmd.plan_id, cmd.message)
            elif msg.type in (PC.TypeEnum.SUCCESS, PC.TypeEnum.IN_PROGRESS):
                cmd.acked = True

    def _on_plan_state(self, msg: imcpy.PlanControlState) -> None:
        with self._lock:
            cmd = self._cmd
            if cmd is None or msg.plan_id != cmd.plan_id or cmd.status is not ManeuverStatus.RUNNING:
                return
            if msg.state == PCS.StateEnum.EXECUTING:
                cmd.executing = True
            elif msg.state in (PCS.StateEnum.READY, PCS.StateEnum.BLOCKED):
                if cmd.executing and msg.last_outcome == PCS.LastPlanOutcomeEnum.SUCCESS:
                    cmd.status = ManeuverStatus.DONE
                elif (cmd.executing or cmd.acked) and msg.last_outcome == PCS.LastPlanOutcomeEnum.FAILURE:
                    cmd.status = ManeuverStatus.ERROR
                    cmd.message = cmd.message or self.last_error or f"plan {cmd.plan_id} failed"

    def _on_vehicle_state(self, msg: imcpy.VehicleState) -> None:
        with self._lock:
            self.op_mode = int(msg.op_mode)
            self.last_error = msg.last_error

    def _on_follow_ref_state(self, msg: imcpy.FollowRefState) -> None:
        with self._lock:
            self._near_xy = bool(int(msg.proximity) & int(imcpy.FollowRefState.ProximityBits.XY_NEAR))

    def _on_fuel(self, msg: imcpy.FuelLevel) -> None:
        with self._lock:
            self._vehicle_fuel = float(msg.value) if math.isfinite(msg.value) and 0.0 <= msg.value <= 100.0 else None


class _ClientNode(LoopbackNode):
    """The backend's IMC side: discovery, heartbeat, filtering, and the handlers."""

    def __init__(self, backend: ImcBackend, imc_id: int, sys_name: str, host: str, port: int,
                 announce_ports: Iterable[int], listen_ports: Iterable[int] | None) -> None:
        super().__init__(imc_id, sys_name, imcpy.SystemType.CCU, host, port, announce_ports, listen_ports)
        self.backend = backend

    def on_started(self) -> None:
        assert self._loop is not None
        self._loop.create_task(self._announce_loop())

    def send_announce(self, stamp: float | None = None) -> None:
        """To the discovery ports, and straight to the vehicle's port too: a vehicle whose discovery
        port we cannot reach (another range, all five taken) still learns us."""
        super().send_announce(stamp)
        self.send_to(self.announce, self.backend.vehicle_addr, dst=BROADCAST_ID, stamp=stamp)

    async def _announce_loop(self) -> None:
        while True:
            self.send_announce()
            await asyncio.sleep(1.0 if not self.backend.connected else 10.0)

    @Periodic(1.0)
    def _heartbeat(self) -> None:
        if self.backend.vehicle_id is not None:
            self.send_vehicle(imcpy.Heartbeat())

    def send_vehicle(self, msg: imcpy.Message) -> None:
        vid = self.backend.vehicle_id
        self.send_to(msg, self.backend.vehicle_addr, dst=BROADCAST_ID if vid is None else vid)

    def _is_vehicle_addr(self, host: str, port: int) -> bool:
        vh, vp = self.backend.vehicle_addr
        return port == vp and (host == vh or (is_loopback(host) and is_loopback(vh)))

    def accept(self, msg: imcpy.Message, addr: tuple[str, int], channel: str) -> bool:
        b = self.backend
        if isinstance(msg, imcpy.PlanControl) and msg.type == PC.TypeEnum.REQUEST:
            self.stats.echoes += 1  # DUNE echoes requests (ours, src = us): never a reply
            return False
        if isinstance(msg, imcpy.Announce):
            return True
        if not self._is_vehicle_addr(*addr):
            return False  # only the vehicle's own address is listened to, whatever src a datagram claims
        if b.vehicle_id is None:
            b.vehicle_id = msg.src
            log.info("vehicle id 0x%04X learned from its traffic", msg.src)
        if msg.src != b.vehicle_id or msg.dst not in (self.imc_id, BROADCAST_ID):
            return False
        b._heard()
        return True

    @Subscribe(imcpy.Announce)
    def _vehicle_announce(self, msg: imcpy.Announce) -> None:
        if msg.src == self.imc_id:
            return
        if self.backend.vehicle_id not in (None, msg.src):
            self.stats.dropped += 1  # bound to one vehicle: another system announcing its address is not it
            return
        if any(self._is_vehicle_addr(h, p) for h, p in udp_services(msg.services)):
            if self.backend.vehicle_id != msg.src:
                log.info("vehicle %s (0x%04X) announced", msg.sys_name, msg.src)
            self.backend.vehicle_id = msg.src
            self.backend.vehicle_name = msg.sys_name[:64]

    @Subscribe(imcpy.EstimatedState)
    def _estimated_state(self, msg: imcpy.EstimatedState) -> None:
        self.backend._on_estimated_state(msg)

    @Subscribe(imcpy.SimulatedState)
    def _simulated_state(self, msg: imcpy.SimulatedState) -> None:
        self.backend._on_simulated_state(msg)

    @Subscribe(imcpy.PlanControl)
    def _plan_control(self, msg: imcpy.PlanControl) -> None:
        self.backend._on_plan_control(msg)

    @Subscribe(imcpy.PlanControlState)
    def _plan_state(self, msg: imcpy.PlanControlState) -> None:
        self.backend._on_plan_state(msg)

    @Subscribe(imcpy.VehicleState)
    def _vehicle_state(self, msg: imcpy.VehicleState) -> None:
        self.backend._on_vehicle_state(msg)

    @Subscribe(imcpy.FollowRefState)
    def _follow_ref_state(self, msg: imcpy.FollowRefState) -> None:
        self.backend._on_follow_ref_state(msg)

    @Subscribe(imcpy.FuelLevel)
    def _fuel(self, msg: imcpy.FuelLevel) -> None:
        self.backend._on_fuel(msg)
