"""The mission as the model checker sees it: the real tree, its environment, and a replay harness.

The model is derived from the executable tree (each leaf's ``abstraction()``); only the
environment — which inputs exist and how they may change between ticks — is declared here.
Counterexamples are replayed on a freshly built real tree over a :class:`ScriptedBackend`,
with the counterexample's inputs forced onto the blackboard by the topics2bb leaves.
"""

from __future__ import annotations

import itertools
import math
import random
import statistics
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import py_trees
from shapely.geometry import LineString, Point

from pipeinspect.config.loader import scenario_from_dict
from pipeinspect.config.scenario import Scenario
from pipeinspect.geo import LocalFrame
from pipeinspect.guidance.maneuvers import Rows, rows_waypoints
from pipeinspect.mission import keys
from pipeinspect.mission.acceptance import (
    acceptance_flights as acceptance_flights,  # the tree module's flights
)
from pipeinspect.mission.behaviours.actions import (
    ApproachPipe,
    InspectSegments,
    LocalSearch,
    NextPipe,
    ReturnToLastKnown,
    SurveyRows,
    TrackPipe,
)
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.meanings import (
    MissionInputHarness,
    NextPipeBefore,
    Situation,
    ground_range,
    mission_command_meanings,
    mission_input_meanings,
    mission_reference_meaning,
    next_pipe_decision,
)
from pipeinspect.mission.tracker import KnownPipe, PipeTracker, StoredPosition
from pipeinspect.mission.tree import build_mission_tree
from pipeinspect.perception.camera_offset import CameraSighting
from pipeinspect.sim.scripted import ScriptedBackend, ScriptedDetection, ScriptedDetections
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.verification.abstraction import EnvInput, Value, boolean_input
from pipeinspect.verification.inputs import InputMeaning

_NAMESPACES = itertools.count()
CAMERA_HALF_WIDTH = 2.4  # m either side of the track the harness's camera sees the pipe (at the camera altitude)
MODEL_VARIABLES = (keys.PHASE, keys.STATUS, keys.FAILSAFE_FIRED, keys.REVERSED, keys.PIPE_LOST)


def mission_environment() -> tuple[EnvInput, ...]:
    """The environment inputs and their update rules.

    The battery never recovers (``batteryLow`` latches); every other input may change at any
    tick — the pipe may appear, be lost, the timers expire and maneuvers finish whenever.
    ``budgetShort`` is not an input of the model: the one leaf that reads it (the survey) may
    end at any tick in its abstraction.
    """
    return (
        boolean_input(keys.BATTERY_LOW_IN, latch=True),
        boolean_input(keys.ZONE_WARNING_IN),
        boolean_input(keys.LINK_LOST_IN),
        boolean_input(keys.PIPE_LOST_IN, initial=True),
        boolean_input(keys.SEARCH_EXPIRED_IN),
        boolean_input(keys.NEAR_PIPE_IN),
        boolean_input(keys.MANEUVER_DONE_IN),
        boolean_input(keys.SURFACED_IN),
    )


def _scenario() -> Scenario:
    # The zone, far from the survey area, is met only by the inputs' check, which drives the vehicle about it.
    # The rows' bearing is neither 0 nor 90 degrees, so one in the wrong unit or from the wrong axis shows.
    return scenario_from_dict({
        "name": "verification",
        "origin": {"lat": 41.185, "lon": -8.7062},
        "survey_area": {"north": 0.0, "east": 0.0, "length": 200.0, "width": 200.0, "bearing": 30.0},
        # A second pipe wanted, not a third: NextPipe's decision goes both ways. GPS pop-ups at both points, 50 m after
        # the last fix (the harness's trackers have travelled 0-200 m since): the fix stages run, and are skipped too.
        "mission": {"pipelines": 2, "popup_at": ["first_end", "before_inspection"], "popup_min_distance": 50.0},
        "restricted_zones": [{"name": "verification_zone", "polygon": [[2000.0, 2000.0], [2000.0, 2100.0], [2100.0, 2100.0], [2100.0, 2000.0]],
                              "warning_distance": 20.0}],
    })


def build_for_model(namespace: str = "/mission_model") -> tuple[py_trees.behaviour.Behaviour, MissionContext]:
    backend = ScriptedBackend(LocalFrame(41.185, -8.7062))
    ctx = MissionContext(backend, _scenario(), detections=ScriptedDetections(), namespace=namespace, overrides={})
    return build_mission_tree(ctx), ctx


TreeMutation = Callable[[py_trees.behaviour.Behaviour], object]


def make_replay_tree(mutation: TreeMutation | None = None) -> tuple[
        py_trees.behaviour.Behaviour, Callable[..., None], Callable[[], dict[str, Value]]]:
    """A fresh real mission tree (``mutation`` applied), ``apply_inputs`` and a reader of the model variables.

    ``apply_inputs(tick, env_values, outcomes=...)`` forces the env inputs through the
    topics2bb overrides and drives the nondeterministic choices of the model: a maneuver leaf
    whose model outcome is a completion sees its maneuver as done (the report is about its own
    maneuver, or — the inspection — its last segment is done); one whose model outcome is
    RUNNING sees it as not done (the report belongs to the previous maneuver). That is the
    hidden fact the abstraction leaves open; a leaf that still does not follow is a reported
    mismatch. The replay scripts no detections, so an empty inspection list is replaced by one
    segment (what the stored positions would give); the abstraction does not see the list.
    ``choices`` (leaf -> outcome index) drives the choice after an inspection: another pipe
    (``next_pipe``'s second outcome) is wanted or not — the scenario's ``pipelines`` policy,
    which the abstraction leaves open.
    """
    root, ctx = _fresh_tree("replay", mutation)
    backend = ctx.backend
    reader = py_trees.blackboard.Client(name="replay_reader", namespace=ctx.namespace)
    for key in (*keys.INPUT_KEYS, *MODEL_VARIABLES):
        reader.register_key(key, access=py_trees.common.Access.READ)
    leaves = {n.name: n for n in root.iterate() if not n.children}
    forced: list[py_trees.behaviour.Behaviour] = []
    forced_wanted: list[py_trees.behaviour.Behaviour] = []
    store = py_trees.blackboard.Blackboard.storage
    inspection = f"{ctx.namespace.rstrip('/')}/{keys.INSPECTION}"

    def apply_inputs(tick: int, env_values: dict[str, Value], outcomes: dict[str, str] | None = None,
                     choices: dict[str, int] | None = None) -> None:
        backend.advance(1.0)
        # the budget is never short in the replay (the survey's choice to end is driven through done())
        ctx.overrides = {keys.BUDGET_SHORT_IN: False, **{k: bool(v) for k, v in env_values.items()}}
        while forced:
            vars(forced.pop()).pop("done", None)
        while forced_wanted:
            vars(forced_wanted.pop()).pop("_wanted", None)
        for name, index in (choices or {}).items():
            leaf = leaves.get(name)
            if isinstance(leaf, NextPipe):
                leaf._wanted = (lambda _tracker, w=index == 1: w)  # type: ignore[method-assign,misc]
                forced_wanted.append(leaf)
        if not store.get(inspection):  # the replay stores no detections: one segment stands for them
            store[inspection] = [(0.0, 0.0)]
        for name, status in (outcomes or {}).items():
            leaf = leaves.get(name)
            if leaf is not None and callable(getattr(leaf, "done", None)):
                done = status != "RUNNING"
                leaf.done = (lambda d=done: d)  # type: ignore[attr-defined]
                forced.append(leaf)

    def read_variables() -> dict[str, Value]:
        out: dict[str, Value] = {}
        for key in MODEL_VARIABLES:
            if reader.exists(key):
                value: Any = reader.get(key)
                out[key] = getattr(value, "value", value)
        return out

    return root, apply_inputs, read_variables


def mission_tree_and_environment(mutation: TreeMutation | None = None) -> tuple[
        py_trees.behaviour.Behaviour, tuple[EnvInput, ...], Callable[[], Any]]:
    """The contract of ``pipeinspect verify``: (root, environment, make_tree for replay).

    ``mutation`` (a function changing a tree in place) is applied to the model's tree and to
    every replay tree alike (the mutation suite).
    """
    root, _ = build_for_model(namespace=f"/mission_model_{next(_NAMESPACES)}" if mutation else "/mission_model")
    if mutation is not None:
        mutation(root)
    return root, mission_environment(), lambda: make_replay_tree(mutation)


class MissionHarness:
    """Concretisation of the abstract mission variables for :mod:`pipeinspect.verification.conformance`.

    What is concretised, and how:

    * env inputs (``batteryLow`` … ``surfaced``): written to their blackboard input keys, and
      forced through ``ctx.overrides`` (the replay's path) for the topics2bb leaves themselves;
    * model variables ``phase``/``status``: the enums ``keys.Phase``/``keys.Status`` of the value
      (``status`` = ``"none"`` stays the string); booleans as they are;
    * the concrete context the abstraction leaves open: every tick the clock advances 1 s and
      ``maneuverFailed``/``pipeDetected`` are random (they only re-command), and so is
      ``budgetShort`` (not a model input: the survey's abstraction may end at any tick); at the start of some
      histories (a fresh leaf; about one in seven) the vehicle moves to a random pose at depth, the detector delivers
      0–5 detections along a random straight pipe (the tracker is empty, has a frontier, or a
      line) through the real topics2bb leaves, and the inspection list gets 0–4 waypoints; about one tracker in
      three has inspected a pipe that others were seen crossing (the survey resumes at a crossing);
    * every maneuver a leaf commands, and every Reference TrackPipe streams, is held to its meaning
      (:func:`mission_command_meanings`, :func:`mission_reference_meaning`: the kind of maneuver, its
      depth or altitude, speed and place), which no abstraction states; a maneuver leaf that runs with the
      vehicle state (and, if it reads one, a tracker with a last sighting) must have commanded its
      maneuver, command it again once it failed, and once its GPS fix ended; TrackPipe streams a Reference every such tick
      and tracks on a side of the pipe;
      the inspection ends only with its route flown (or fewer than two points), flies with the camera on
      and ends with it off (stopped too); a local search's deadline leaves time to fly its pattern; and NextPipe's
      decision is held to :func:`next_pipe_decision` (its tracker given a flown track, and a cost to
      budget, half the time each);
    * while the inspection runs, the vehicle moves on along its FollowPath and the camera and side-scan
      report the pipe near it (:meth:`_fly_inspection`), so the pass's corrections run too; the
      scenario asks for GPS pop-ups at both points, so the fix stages run.
    """

    def __init__(self, root: py_trees.behaviour.Behaviour, ctx: MissionContext) -> None:
        self.root, self.ctx = root, ctx
        self.backend: ScriptedBackend = ctx.backend  # type: ignore[assignment]
        self.topics = [n for n in root.iterate() if n.name == "topics2bb"]
        self.writer = py_trees.blackboard.Client(name="conformance", namespace=ctx.namespace)
        for key in keys.ALL_KEYS:
            self.writer.register_key(key, access=py_trees.common.Access.WRITE)
        self._extra: dict[str, bool] = {}
        self._waypoints: list[tuple[float, float]] = []
        self._prepared = False
        # direct blackboard storage: the harness writes ~15 keys per tick, clients would dominate
        self._store = py_trees.blackboard.Blackboard.storage
        self._ns = ctx.namespace.rstrip("/") + "/"
        self._commands = mission_command_meanings(ctx)
        self._reference = mission_reference_meaning(ctx)
        self._executed = 0
        self._referenced = 0
        self._failed_due = False
        self._can_start = False
        self._inspection_may_end = True
        self._stopped_with_camera = False
        self._fix_over = False
        self._fixed_before: frozenset[str] = frozenset()
        self._fix_point: str | None = None  # the leaf's GPS fix point (its NavigationFix), if it has one
        self._fix_wanted = self._fix_due = False
        self._odometry_rng = random.Random(0)  # its own: the checker's draws stay as they were without it
        self._first_command = False
        self._pipe_east, self._clutter = 0.0, True
        self._next_pipe = next_pipe_decision(ctx)
        self._before: NextPipeBefore | None = None
        self._rng: Any = None

    def prepare(self, rng: Any, fresh: bool) -> None:
        b = self.backend
        self._rng = rng
        b.advance(1.0)
        self._extra = {keys.MANEUVER_FAILED_IN: rng.random() < 0.2, keys.PIPE_DETECTED_IN: rng.random() < 0.5,
                       keys.BUDGET_SHORT_IN: rng.random() < 0.1}
        if not fresh or (self._prepared and rng.random() > 0.15):
            if fresh:
                self._travelled_since_fix()
            return  # a new concrete context for about one fresh start in seven (the topics ticks are costly)
        self._prepared = True
        b.move_to(rng.uniform(-100, 300), rng.uniform(-100, 300), rng.uniform(-3.14, 3.14))
        assert b.state is not None
        b.state.depth, b.state.altitude = rng.uniform(2.0, 20.0), rng.uniform(2.0, 30.0)
        n0, e0, heading = rng.uniform(0, 200), rng.uniform(0, 200), rng.uniform(-3.14, 3.14)
        assert isinstance(self.ctx.detections, ScriptedDetections)
        for k in range(rng.randrange(6)):
            s = rng.uniform(0, 20) + 10.0 * k
            self.ctx.detections.push(b.t, n0 + s * math.cos(heading), e0 + s * math.sin(heading))
        self.ctx.overrides = dict(self._extra)
        self._store[self._ns + keys.TRACKER] = None  # a new tracker per history (Detections2BB makes it)
        self._store[self._ns + keys.PHASE] = keys.Phase.SEARCH  # … which stores detections while searching
        for t in self.topics:  # the real subscribers fill vehicle_state, tracker, maneuver_state …
            for _ in t.tick():
                pass
        self._travelled_since_fix()
        tracker = self._store.get(self._ns + keys.TRACKER)
        if tracker is not None and rng.random() < 0.3:  # a pipe inspected already, and others seen crossing it
            tracker.known.append(KnownPipe(((-5000.0, -5000.0), (-5000.0, -4900.0)), None, None, None))
            tracker.crossings = [(rng.uniform(0, 200), rng.uniform(0, 200), rng.uniform(-3.14, 3.14))
                                 for _ in range(rng.randrange(1, 3))]
        if tracker is not None and rng.random() < 0.3:  # a GPS fix flown already on this track, at one point or both
            tracker.fixes_done = set(rng.sample(list(self.ctx.params.popup_at), rng.randrange(1, 3)))
        self._waypoints = [(n0 + 10.0 * k, e0) for k in range(rng.randrange(5))]
        # Where the inspected pipe truly runs: the stored route's line (north from (n0, e0)) moved across by up
        # to 2.5 m (the navigation drifted since it was stored); half the histories add side-scan clutter.
        self._pipe_east, self._clutter = e0 + rng.uniform(-2.5, 2.5), rng.random() < 0.5

    def _travelled_since_fix(self) -> None:
        """The tracker's vehicle travelled 0-200 m since its last fix (popup_min_distance: 50 m), drawn afresh for
        each history from the harness's own generator (the checker's draws stay as they were without it)."""
        tracker = self._store.get(self._ns + keys.TRACKER)
        if tracker is None:
            return
        t = self.backend.t
        tracker.odometry = [(t - 200.0, 0.0), (t, self._odometry_rng.uniform(0.0, 4.0 * self.ctx.params.popup_min_distance))]
        tracker.last_fix_time = t - 200.0

    def concretise(self, leaf: py_trees.behaviour.Behaviour, values: Any) -> None:
        self.ctx.overrides = {**{k: bool(v) for k, v in values.items() if k in keys.INPUT_KEYS}, **self._extra}
        store = self._store
        for key, value in values.items():
            store[self._ns + key] = _concrete(key, value)
        for key, value in self._extra.items():
            store[self._ns + key] = value
        store[self._ns + keys.NOW] = self.backend.time
        store[self._ns + keys.INSPECTION] = self._waypoints
        if isinstance(leaf, InspectSegments) and leaf.status == py_trees.common.Status.RUNNING:
            self._fly_inspection()
        self._executed = len(self.backend.executed)
        self._referenced = len(self.backend.references)
        self._can_start = self._can_command(leaf)
        self._failed_due = self._must_command_again(leaf)
        # What the leaf had commanded as it enters the tick (a stopped leaf is initialised afresh by it).
        running = leaf.status == py_trees.common.Status.RUNNING
        commanded_at = getattr(leaf, "_commanded_at", None) if running else None
        reported = commanded_at is not None and commanded_at < self.backend.time
        done = bool(store[self._ns + keys.MANEUVER_DONE_IN])
        # A GPS fix (the leaf's own PopUp) that ended before this tick: the leaf must go on with its own maneuver.
        last = self.backend.executed[-1] if self.backend.executed else None
        self._fix_over = (self._can_start and reported and bool(getattr(leaf, "_fixing", False))
                          and last is not None and last.kind == "popup"
                          and (done or bool(store[self._ns + keys.MANEUVER_FAILED_IN])))
        # A stopped inspection (preempted by the fail-safe, say) must have turned the camera off.
        self._stopped_with_camera = (isinstance(leaf, InspectSegments) and leaf.status == py_trees.common.Status.INVALID
                                     and self.ctx.camera_on)
        if isinstance(leaf, InspectSegments):  # what lets it end (ManeuverLeaf.done, or its fix ending)
            self._inspection_may_end = (len(self._waypoints) < 2 or (commanded_at is not None and leaf._fixing)
                                        or (reported and done))
        self._before = self._next_pipe_before(leaf)
        tracker = store.get(self._ns + keys.TRACKER)
        self._fixed_before = frozenset(tracker.fixes_done) if tracker is not None else frozenset()
        # A GPS fix the scenario asks for at the leaf's point, not flown yet on this track, far enough from the
        # last: the leaf's first maneuver of its run must be it (the inspection's, given a route to fly).
        self._fix_point = point = getattr(getattr(leaf, "fix", None), "point", None)
        p = self.ctx.params
        self._first_command = commanded_at is None
        self._fix_due = (point is not None and tracker is not None and point in p.popup_at
                         and point not in self._fixed_before and tracker.distance_since_fix() >= p.popup_min_distance)
        self._fix_wanted = (self._fix_due and commanded_at is None and store.get(self._ns + keys.VEHICLE) is not None
                            and (not isinstance(leaf, InspectSegments) or len(self._waypoints) >= 2))

    def _fly_inspection(self) -> None:
        """While the inspection runs, the vehicle flies on along its last FollowPath (5–40 m, a metre or two
        off it), the camera sees the pipe beside it half the time and the side-scan reports 0–2 detections
        near it: the pass's progress, its corrections from the camera and side-scan, and its weaves run too."""
        b, rng = self.backend, self._rng
        last = b.executed[-1] if b.executed else None
        if last is None or last.kind != "follow_path" or b.state is None:
            return
        pts = Situation(b.state, None, [], self.ctx.frame.ned).path(last)
        arc = _arc_of(pts, (b.state.north, b.state.east)) + rng.uniform(5.0, 40.0)
        for (an, ae), (bn, be) in itertools.pairwise(pts):
            seg = math.hypot(bn - an, be - ae)
            if arc <= seg or (bn, be) == pts[-1]:
                f = min(arc / seg, 1.0) if seg > 0 else 0.0
                psi = math.atan2(be - ae, bn - an)
                off = rng.gauss(0.0, 1.5)
                b.move_to(an + f * (bn - an) - off * math.sin(psi), ae + f * (be - ae) + off * math.cos(psi), psi)
                break
            arc -= seg
        state = b.state
        cs, sn = math.cos(state.psi), math.sin(state.psi)
        forward = rng.uniform(-1.0, 1.0)  # the pipe's point the camera sees, on its line (north-going)
        dn, de = forward, self._pipe_east - state.east
        body = (dn * cs + de * sn, -dn * sn + de * cs)
        if rng.random() < 0.5 and abs(body[1]) <= CAMERA_HALF_WIDTH:
            self.ctx.camera_sightings.append(CameraSighting(b.t, body[0], body[1] + rng.gauss(0.0, 0.1)))
        detections = [ScriptedDetection(b.t, state.north + rng.uniform(-10.0, 5.0), self._pipe_east + rng.gauss(0.0, 0.3),
                                        ground_range=abs(self._pipe_east - state.east)) for _ in range(rng.randrange(3))]
        if self._clutter:
            detections += [ScriptedDetection(b.t, state.north + rng.uniform(-5.0, 5.0), state.east + rng.uniform(-5.0, 5.0),
                                             ground_range=rng.uniform(0.0, 40.0)) for _ in range(rng.randrange(3))]
        self._store[self._ns + keys.DETECTIONS] = detections

    def flight_problems(self, leaf: py_trees.behaviour.Behaviour) -> list[str]:
        """The leaf flown through its :data:`FLIGHTS`: the inspection through scripted passes, then its GPS fix; the
        survey through a whole survey that finds nothing; the return through its GPS fix. Other leaves fly none."""
        for flight in FLIGHTS.get(type(leaf), ()):  # the first that finds something wrong says it
            problems = _put_back(flight, leaf, self.ctx, self._store, self._ns)
            if problems:
                return problems
        return []

    def _next_pipe_before(self, leaf: py_trees.behaviour.Behaviour) -> NextPipeBefore | None:
        """For NextPipe: a track flown end to end (its fresh positions) half the time, a cost to budget for
        the pipe half the time, and the state its decision is judged on."""
        if not isinstance(leaf, NextPipe):
            return None
        store, rng = self._store, self._rng
        tracker = store.get(self._ns + keys.TRACKER)
        if tracker is None:
            return NextPipeBefore(None, False, 0, store[self._ns + keys.PHASE])
        now = self.backend.time
        if rng.random() < 0.5 and not tracker.track_is_pipe():
            n0, e0 = rng.uniform(0, 200), rng.uniform(0, 200)
            tracker.positions.extend(StoredPosition(now, n0 + 10.0 * k, e0, 0.0, 0.0, 0.9, tracker.pipe_first_pass, True)
                                     for k in range(12))
        if rng.random() < 0.5:
            tracker.work_since = (now - rng.uniform(0.0, 12000.0), rng.uniform(20.0, 100.0))
        return NextPipeBefore(tracker, tracker.track_is_pipe(), len(tracker.known), store[self._ns + keys.PHASE])

    def _can_command(self, leaf: py_trees.behaviour.Behaviour) -> bool:
        """A maneuver leaf with what it needs to command: the vehicle state and, if it reads a tracker, a last
        sighting."""
        store = self._store
        tracker = store.get(self._ns + keys.TRACKER)
        return (type(leaf) in self._commands and store.get(self._ns + keys.VEHICLE) is not None
                and (keys.TRACKER not in getattr(leaf, "READS", ()) or (tracker is not None and tracker.frontier is not None)))

    def _must_command_again(self, leaf: py_trees.behaviour.Behaviour) -> bool:
        """The leaf's own maneuver failed before this tick, and it has what it needs to command another
        (``_can_start``, set first)."""
        commanded_at = getattr(leaf, "_commanded_at", None)
        store = self._store
        return (self._can_start and commanded_at is not None and commanded_at < self.backend.time
                and bool(store.get(self._ns + keys.MANEUVER_FAILED_IN)) and not store.get(self._ns + keys.MANEUVER_DONE_IN))

    def command_problems(self, leaf: py_trees.behaviour.Behaviour) -> list[str]:
        """What ``leaf`` did in the tick that breaks its meaning: the maneuvers it commanded, or (NextPipe) its
        decision."""
        meaning = self._commands.get(type(leaf))
        if meaning is None:
            return self._decision_problems()
        store = self._store
        situation = Situation(store.get(self._ns + keys.VEHICLE), store.get(self._ns + keys.TRACKER),
                              self._waypoints, self.ctx.frame.ned)
        new = self.backend.executed[self._executed:]
        problems = [f"commanded {m!r}, but it must command {meaning.text}" for m in new
                    if not meaning.holds(m, situation)]
        if isinstance(leaf, TrackPipe):
            problems += [f"streamed {r!r}, but it must stream {self._reference.text}"
                         for r in self.backend.references[self._referenced:] if not self._reference.holds(r, situation)]
        running = leaf.status == py_trees.common.Status.RUNNING
        if self._failed_due and running and not new:
            problems.append("its maneuver failed and it runs on, but it commanded nothing: a failed maneuver must be "
                            "commanded again")
        if self._fix_over and running and not new:
            problems.append("its GPS fix ended and it runs on, but it must command its own maneuver again: the "
                            "vehicle waits at the surface")
        if self._can_start and running and getattr(leaf, "_commanded_at", None) is None:
            problems.append("it runs without having commanded its maneuver, but it must command one once it has the "
                            "vehicle state (and a last sighting): the vehicle goes on with whatever it did before")
        if (isinstance(leaf, TrackPipe) and self._can_start and running
                and len(self.backend.references) == self._referenced):
            problems.append("it streamed no Reference this tick, but it must stream one every tick it tracks: the "
                            "vehicle heads for a stale point")
        point = self._fix_point
        if isinstance(leaf, ApproachPipe) and self._first_command:
            problems += self._approach_side_problems(new, situation)
        if self._fix_wanted and new and new[0].kind != "popup":
            problems.append(f"it started with {new[0].kind} without the GPS fix the scenario asks for at {point} "
                            "(mission.popup_at, not yet flown on this track), but it must fly that fix first")
        if point in self._fixed_before and any(m.kind == "popup" for m in new):
            problems.append(f"it commanded a GPS pop-up at {point}, where this track's fix was flown already, but it "
                            "must fix once per point: the vehicle surfaces again for nothing")
        elif not self._fix_due and any(m.kind == "popup" for m in new):
            problems.append(f"it commanded a GPS pop-up at {point} that the scenario does not ask for (mission.popup_at, "
                            "or less than popup_min_distance travelled since the last fix), but it must surface only "
                            "for the fixes asked for")
        tracker = situation.tracker
        if (isinstance(leaf, TrackPipe) and running and tracker is not None and tracker.direction is not None
                and tracker.frontier is not None and tracker.side not in (-1.0, 1.0)):
            problems.append("it tracks a pipe of known direction on no side of it, but it must pick the side to "
                            "track at the stand-off (PipeTracker.start_tracking)")
        if isinstance(leaf, InspectSegments):
            problems += self._inspection_problems(leaf, new)
        if isinstance(leaf, LocalSearch):
            problems += self._search_deadline_problems(new, situation)
        return problems

    def _approach_side_problems(self, new: list[Any], situation: Situation) -> list[str]:
        """The approach's first Goto leads ahead along the pipe the way the vehicle heads (clearly along or against
        it: more than about 12 degrees off square), not back behind it: it arrives heading along the pipe."""
        tracker, state = situation.tracker, situation.state
        d = getattr(tracker, "direction", None)
        if d is None or state is None or not new:
            return []
        standoff = tracker.standoff_point((state.north, state.east))
        heading = math.cos(state.psi) * d[0] + math.sin(state.psi) * d[1]
        if standoff is None or abs(heading) < 0.2:
            return []
        n, e = situation.place(new[0])
        if ((n - standoff[0]) * d[0] + (e - standoff[1]) * d[1]) * heading >= 0.0:
            return []
        return ["it led its approach back along the pipe, against the way the vehicle heads, but it must lead it "
                "ahead the way the vehicle heads (it arrives heading along the pipe, without turning about)"]

    def _inspection_problems(self, leaf: py_trees.behaviour.Behaviour, new: list[Any]) -> list[str]:
        """The inspection ends only when its route is flown (its FollowPath done) or there is none to fly
        (fewer than two stored points), with the camera off; it flies its FollowPaths with the camera on."""
        problems = []
        if self._stopped_with_camera:
            problems.append("it was stopped with the camera on, but it must turn it off when it is stopped")
        if leaf.status == py_trees.common.Status.SUCCESS:
            if not self._inspection_may_end:
                problems.append(f"it ended with a route of {len(self._waypoints)} points not flown, but it must fly "
                                "its route (its FollowPath done) before it ends")
            if self.ctx.camera_on:
                problems.append("it ended with the camera still on, but it must turn it off as it ends")
        elif any(m.kind == "follow_path" for m in new) and not self.ctx.camera_on:
            problems.append("it flies its route with the camera off, but it must image it (camera on)")
        return problems

    def _search_deadline_problems(self, new: list[Any], situation: Situation) -> list[str]:
        """A local search's deadline leaves time to fly its pattern at cruise speed (the search expires by it)."""
        paths = [m for m in new if m.kind == "follow_path"]
        tracker = situation.tracker
        if not paths or tracker is None:
            return []
        pts = situation.path(paths[-1])
        length = sum(math.dist(a, b) for a, b in itertools.pairwise(pts))
        flight = length / self.ctx.scenario.vehicle.cruise_speed
        deadline = getattr(tracker, "search_deadline", None)
        left = None if deadline is None else deadline - self.backend.time
        if left is None or not flight <= left <= 2.0 * flight + 300.0:
            when = "never" if left is None else f"in {left:.0f} s"
            return [f"its pattern takes {flight:.0f} s at cruise speed and the search expires {when}, but it must "
                    "leave the pattern's flying time (at most twice it + 300 s)"]
        return []

    def _decision_problems(self) -> list[str]:
        before = self._before
        if before is None or before.phase == keys.Phase.SEARCH:  # already searching: both decisions look alike
            return []
        store = self._store
        text, another = self._next_pipe
        meant = another(before, self.backend.time, store.get(self._ns + keys.BATTERY_PCT),
                        store.get(self._ns + keys.VEHICLE))
        resumed = store[self._ns + keys.PHASE] == keys.Phase.SEARCH
        if resumed == meant:
            return []
        return [f"{'resumed' if resumed else 'did not resume'} the survey (the track held a pipe: "
                f"{before.track_is_pipe}, {before.inspected_before} inspected before), but {text}"]

    def read(self, names: Any) -> dict[str, Value]:
        store = self._store
        out: dict[str, Value] = {}
        for key in names:
            value = store[self._ns + key]
            out[key] = getattr(value, "value", value)
        return out


FLIGHT_ON_PIPE = 1.0  # m: over the last part of the pass the vehicle flies this close to the pipe (median)
SEEN_OVER = 30.0  # m of a pass's last leg over which the camera must keep the pipe in view (``seen_from``)


@dataclass(frozen=True)
class ScriptedPass:
    """One scripted pass: a stored route of ``legs`` (metres, turns in degrees, right positive), the pipe
    ``offset`` m to the route's right (negative: left) and ``along`` m on along its first leg, and whether the
    side-scan reports it. Over the last leg from ``on_from`` of it on the vehicle must fly on the pipe, and
    where ``seen_from`` is set, from that many metres into the last leg on, for SEEN_OVER m, keep the pipe
    in the camera's view."""

    legs: tuple[tuple[float, float], ...]  # (length, turn before the leg)
    offset: float
    sonar: bool = True
    along: float = 0.0
    on_from: float = 0.6
    seen_from: float | None = None

    def text(self) -> str:
        shape = " then ".join(f"{length:g} m" + (f" after a {turn:+g} deg bend" if turn else "")
                              for length, turn in self.legs)
        along = f" and {self.along:g} m on along it" if self.along else ""
        return (f"a stored route of {shape}, the pipe {abs(self.offset):.1f} m to its "
                f"{'right' if self.offset > 0 else 'left'}{along}{'' if self.sonar else ', the side-scan seeing nothing'}")


INSPECTION_PASSES = (
    ScriptedPass(((200.0, 0.0),), -1.6),
    ScriptedPass(((200.0, 0.0),), 2.1),
    ScriptedPass(((100.0, 0.0), (120.0, 35.0)), -1.2),  # a bend the pass turns on its route
    ScriptedPass(((100.0, 0.0), (120.0, -60.0)), 1.4),  # sharper than TURNABOUT_TURN: flown past, then the next leg
    # The frame slipped 6 m along the leg before a 100-degree bend (an error the camera cannot see along it): the next
    # leg lies 6 m across its stored line. From its first 30 m on the leaf must fly it on the pipe, and from 10 m
    # past the bend on keep the pipe in view: where the camera lost the pipe in the bend places the next leg
    # (without that, restarts find the leg only 40-50 m on, which the first check alone lets pass).
    ScriptedPass(((100.0, 0.0), (120.0, 100.0)), 1.0, along=6.0, on_from=0.25, seen_from=10.0),
    ScriptedPass(((200.0, 0.0),), 3.6, sonar=False),  # beyond the camera's view and no side-scan line: it must sweep
)


def _stop(leaf: Any) -> None:
    """Stop ``leaf`` unless it is stopped already: its next tick initialises it afresh."""
    if leaf.status != py_trees.common.Status.INVALID:
        leaf.stop(py_trees.common.Status.INVALID)


def _put_back(flight: Callable[..., list[str]], leaf: Any, ctx: MissionContext, store: Any, ns: str) -> list[str]:
    """``flight(leaf, ctx, backend, store, ns)`` on the leaf stopped before and after, with the vehicle, the camera
    and the blackboard keys a flight writes put back afterwards, so the rest of the check goes on from where it
    was."""
    backend: ScriptedBackend = ctx.backend  # type: ignore[assignment]
    assert backend.state is not None
    keep_state, keep_camera = backend.state.copy(), ctx.camera_on
    names = (keys.NOW, keys.VEHICLE, keys.INSPECTION, keys.DETECTIONS, keys.TRACKER, keys.MANEUVER_DONE_IN,
             keys.MANEUVER_FAILED_IN, keys.PHASE, keys.STATUS, keys.BUDGET_SHORT_IN, keys.BATTERY_PCT, keys.END_REASON)
    kept = {k: store.get(ns + k) for k in names}
    try:
        _stop(leaf)
        return flight(leaf, ctx, backend, store, ns)
    finally:
        _stop(leaf)
        backend.state, ctx.camera_on = keep_state, keep_camera
        ctx.camera_sightings.clear()
        for k, v in kept.items():
            store[ns + k] = v


FIX_TOLERANCE = 0.1  # of the jump (+ 0.1 m): the fix's share of each stored position, as the distance says


def fix_flight(leaf: ReturnToLastKnown | InspectSegments, ctx: MissionContext, backend: ScriptedBackend, store: Any,
               ns: str) -> list[str]:
    """Fly ``leaf`` through its GPS fix at the end of a 200 m track (the return at the first end; the inspection
    before its pass, its route planned from the track): the vehicle, 18 m beside the last stored position, surfaces
    at 1 m/s (2 s ticks, crabbing), and at its second tick at the surface the navigation estimate jumps 2-6 m (the
    GPS fix; the reported velocity does not explain it), then the PopUp is done. The fix must move each position
    stored since the previous fix by its share of that jump, in proportion to the distance travelled since (the last
    nearly by all of it), keep it in a frame off by nothing (every reading agrees), and move the frontier by all of
    the jump; the inspection must then fly the route planned from the corrected positions."""
    p, rng = ctx.scenario.mission, random.Random(2)
    tracker = PipeTracker(p)
    t0 = backend.t
    n0, e0 = rng.uniform(-100.0, 100.0), rng.uniform(-100.0, 100.0)
    for k in range(21):  # a pipe tracked north, a position every 10 m
        tracker.log_odometry(t0 + 10.0 * k, n0 + 10.0 * k, e0 + 18.0, 8.0)
        tracker.positions.append(StoredPosition(t0 + 10.0 * k, n0 + 10.0 * k, e0, 0.0, 0.0, 0.9, tracker.pipe_first_pass,
                                                True))
    tracker.last_fix_time, tracker.frontier, tracker.direction, tracker.side = t0, (n0 + 200.0, e0), (1.0, 0.0), 1.0
    before = [(q.north, q.east, tracker._distance_at(q.t)) for q in tracker.positions]
    jump = (rng.choice((-1.0, 1.0)) * rng.uniform(2.0, 6.0), rng.choice((-1.0, 1.0)) * rng.uniform(2.0, 6.0))
    backend.advance(200.0)
    vn, ve, dt = 0.8, 0.6, 2.0  # on along the pipe, crabbing; 2 s ticks
    state = VehicleState(t=backend.t, north=n0 + 200.0, east=e0 + 18.0, depth=8.0, altitude=p.tracking_altitude,
                         psi=math.atan2(ve, vn), u=1.0, vn=vn, ve=ve)
    backend.state = state
    inspecting = isinstance(leaf, InspectSegments)
    if inspecting:
        store[ns + keys.INSPECTION] = tracker.inspection_waypoints(p.inspection_spacing, (state.north, state.east))
    executed, up, done = len(backend.executed), 0, False
    for _ in range(60):
        store[ns + keys.NOW], store[ns + keys.VEHICLE], store[ns + keys.TRACKER] = backend.t, state.copy(), tracker
        store[ns + keys.MANEUVER_DONE_IN], store[ns + keys.MANEUVER_FAILED_IN] = done, False
        for _ in leaf.tick():
            pass
        kinds = [m.kind for m in backend.executed[executed:]]
        if leaf.status != py_trees.common.Status.RUNNING or (kinds and kinds[-1] != "popup"):
            break  # the fix over (or never begun): the leaf went on with its own maneuver
        backend.advance(dt)
        state.t, state.north, state.east = backend.t, state.north + vn * dt, state.east + ve * dt
        state.depth = max(state.depth - 1.0, 0.0)
        if state.depth <= 0.0:
            up += 1
            if up == 2:
                state.north, state.east = state.north + jump[0], state.east + jump[1]
            done = up >= 2 + int(p.popup_duration / dt)
        tracker.log_odometry(backend.t, state.north, state.east, state.depth)
    where = f"(a jump of {jump[0]:+.1f} m north, {jump[1]:+.1f} m east at the surface)"
    if not any(m.kind == "popup" for m in backend.executed[executed:]):
        return ["flown to its first end with popup_at asking for a fix there, it commanded no PopUp, but it must fly "
                "the fix"]
    after = [m for m in backend.executed[executed:] if m.kind != "popup"]
    total = tracker._distance_at(backend.t)
    for q, (n, e, s) in zip(tracker.positions, before, strict=True):
        share = s / total
        moved = (q.north - n, q.east - e)
        if math.dist(moved, (share * jump[0], share * jump[1])) > FIX_TOLERANCE * math.hypot(*jump) + 0.1:
            return [f"flown through its GPS fix {where}, it moved the position stored {s:.0f} m after the previous fix "
                    f"by ({moved[0]:+.2f}, {moved[1]:+.2f}) m, but it must move it by its share of the jump "
                    f"({share:.2f}: the distance since the previous fix over the distance at this one)"]
        if q.nav_offset is not None and math.hypot(*q.nav_offset) > 0.1:
            return [f"flown through its GPS fix {where}, every reading at the surface agreeing, it kept the position "
                    f"stored {s:.0f} m after the previous fix in a frame {math.hypot(*q.nav_offset):.2f} m off, but it "
                    "must find the frame the last reading set right when all readings agree"]
    if tracker.frontier is None or math.dist(tracker.frontier, (n0 + 200.0 + jump[0], e0 + jump[1])) > 0.2:
        return [f"flown through its GPS fix {where}, it left the frontier at {tracker.frontier}, but it must move it "
                "by the whole jump"]
    if inspecting:
        pts = [(q.north, q.east) for q in tracker.positions]
        (an, ae), (bn, be) = pts[0], pts[-1]
        run = 300.0 / math.hypot(bn - an, be - ae)  # … run on past both ends (a lead-in, an overshoot)
        corrected = LineString([(an - run * (bn - an), ae - run * (be - ae)), *pts,
                                (bn + run * (bn - an), be + run * (be - ae))])
        paths = [m for m in after if m.kind == "follow_path"]
        off = max((corrected.distance(Point(pt)) for pt in Situation(None, None, [], ctx.frame.ned).path(paths[0])[1:]),
                  default=math.inf) if paths else math.inf
        if off > FLIGHT_ON_PIPE:
            return [f"flown through its GPS fix {where} before its pass, it then flew a route {off:.1f} m off the "
                    "corrected positions, but it must plan its route again from them"]
    return []


SURVEY_STEP = 20.0  # m the vehicle flies per tick of the scripted survey
NADIR_GAP = 2.0  # m either side of the track the side-scan does not see a pipe


def survey_flight(leaf: SurveyRows, ctx: MissionContext, backend: ScriptedBackend, store: Any, ns: str) -> list[str]:
    """Fly ``leaf`` through a whole survey that finds nothing, interrupted twice (a sighting that came to nothing,
    at a random point of the first pattern and of the next): the vehicle flies each Rows it commands (the guidance's
    own layout of it, :func:`rows_waypoints`) SURVEY_STEP m a tick. Each time the survey comes back it must resume
    on the rows it was flying, within a row of where it was; and it must end (FAILURE, phase end) only once every
    place across the area was within the side-scan's ground range of a row flown end to end — and, with
    ``mission.survey_infill``, outside every such row's nadir gap too."""
    sc, p, rng = ctx.scenario, ctx.scenario.mission, random.Random(1)
    area, sonar = sc.survey_area, sc.sensors.sidescan
    bearing = math.radians(area.bearing)
    reach = ground_range(sonar.range, p.survey_altitude if p.survey_depth <= 0.0 else None)

    def across(n: float, e: float) -> float:
        return -(n - area.north) * math.sin(bearing) + (e - area.east) * math.cos(bearing)

    tracker = PipeTracker(p)
    state = VehicleState(t=backend.t, north=area.north - 30.0 * math.cos(bearing), east=area.east - 30.0 * math.sin(bearing),
                         depth=5.0, altitude=p.survey_altitude, psi=bearing, u=sc.vehicle.cruise_speed)
    backend.state = state
    interrupts = [rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8)]
    rows_flown: list[float] = []  # across of each row flown end to end
    path: list[tuple[float, float]] = []
    row_arcs: list[tuple[float, float, float]] = []  # (arc at its start, arc at its end, across) of the Rows' rows
    rows_lines: tuple[float, float] = (0.0, 1.0)  # (first row's across, hstep) of the Rows flown
    arc, executed, done = 0.0, len(backend.executed), False
    problems: list[str] = []
    for _ in range(4000):
        store[ns + keys.NOW], store[ns + keys.VEHICLE], store[ns + keys.TRACKER] = backend.t, state.copy(), tracker
        store[ns + keys.MANEUVER_DONE_IN], store[ns + keys.MANEUVER_FAILED_IN] = done, False
        store[ns + keys.BUDGET_SHORT_IN], store[ns + keys.BATTERY_PCT] = False, 90.0
        for _ in leaf.tick():
            pass
        if leaf.status != py_trees.common.Status.RUNNING:
            break
        new = [m for m in backend.executed[executed:] if isinstance(m, Rows)]
        executed = len(backend.executed)
        if new:
            m = new[-1]
            if problems := _resumed_far(m, ctx, across(state.north, state.east), rows_lines, arc, path):
                return problems
            pts = rows_waypoints(m, ctx.frame)
            path, arc, done = [(state.north, state.east), *pts], 0.0, False
            cum = np.concatenate([[0.0], np.cumsum([math.dist(a, b) for a, b in itertools.pairwise(path)])])
            row_arcs = [(float(cum[1 + 2 * i]), float(cum[2 + 2 * i]), across(*pts[2 * i])) for i in range(len(pts) // 2)]
            first = across(*pts[0])
            rows_lines = (first, m.hstep)
        if len(path) >= 2 and not done:
            before = arc
            arc += SURVEY_STEP
            (state.north, state.east), state.psi, done = _along(path, arc)
            rows_flown += [c for a0, a1, c in row_arcs if before < a1 <= arc]
            total = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
            if interrupts and arc >= interrupts[0] * total and not done:
                interrupts.pop(0)  # a sighting: the tree leaves the survey, which comes back to it later
                leaf.stop(py_trees.common.Status.INVALID)
        backend.advance(SURVEY_STEP / sc.vehicle.cruise_speed)
    if leaf.status != py_trees.common.Status.FAILURE or store[ns + keys.PHASE] != keys.Phase.END:
        return [f"flown through a survey that finds nothing, it did not end it ({leaf.status.name}), but it must end "
                "with phase end once the area is covered"]
    gap = NADIR_GAP if p.survey_infill else 0.0
    for c in np.arange(0.0, area.width + 1e-9, 1.0):
        if not any(gap <= abs(c - r) <= reach for r in rows_flown):
            seen = "its side-scan's ground range" + (" (out of every nadir gap)" if gap else "")
            return [f"flown through a survey that finds nothing, it ended with the strip {c:.0f} m across the area "
                    f"never within {seen} of a row flown end to end (rows at "
                    f"{', '.join(str(r) for r in sorted({round(x) for x in rows_flown}))} m), but it must "
                    "cover the whole area before it ends"]
    return []


def _resumed_far(m: Any, ctx: MissionContext, here: float, lines: tuple[float, float], arc: float,
                 path: list[tuple[float, float]]) -> list[str]:
    """A Rows commanded as the survey comes back (``path`` was being flown, ``arc`` m of it): it must start on the
    row lines it was flying, within a row of the vehicle (``here``, m across)."""
    if not path or arc >= sum(math.dist(a, b) for a, b in itertools.pairwise(path)):
        return []  # the first Rows, or the next pass after one flown to its end
    sc = ctx.scenario
    area, bearing = sc.survey_area, math.radians(sc.survey_area.bearing)
    n, e = ctx.frame.ned(math.degrees(m.lat), math.degrees(m.lon))
    start = -(n - area.north) * math.sin(bearing) + (e - area.east) * math.cos(bearing)
    first, hstep = lines
    k = (start - first) / hstep
    if abs(k - round(k)) * hstep <= 1.0 and here - hstep - 1.0 <= start <= here + hstep + 1.0:
        return []
    return [f"interrupted {round(here):d} m across the area, on rows {round(first):d} + k x {hstep:g} m, the survey "
            f"came back with Rows starting {round(start):d} m across, but it must resume on the row it was flying (within a row)"]


def inspection_flights(leaf: InspectSegments, ctx: MissionContext, backend: ScriptedBackend, store: Any,
                       ns: str) -> list[str]:
    """Fly ``leaf`` through the scripted :data:`INSPECTION_PASSES`: the pipe beside its stored route (the navigation
    drifted since it was stored), the vehicle flying each FollowPath it commands at the inspection speed, the camera
    seeing the pipe within ±CAMERA_HALF_WIDTH of the track, the side-scan (where it reports) on its line. Its
    corrections must bring the vehicle onto the pipe — over the last 40 % of the route's last leg it flies within
    FLIGHT_ON_PIPE of it — and the pass must end (SUCCESS) in time. The blackboard keys it writes, the vehicle and the
    camera are put back afterwards (:func:`_put_back`)."""
    for k, spec in enumerate(INSPECTION_PASSES):
        problem = _inspection_flight(leaf, ctx, backend, store, ns, random.Random(k), spec)
        if problem:
            return [problem]
    return []


def _inspection_flight(leaf: InspectSegments, ctx: MissionContext, backend: ScriptedBackend, store: Any, ns: str,
                       rng: random.Random, spec: ScriptedPass) -> str | None:
    p = ctx.scenario.mission
    heading = rng.uniform(-math.pi, math.pi)
    n0, e0 = rng.uniform(-100.0, 100.0), rng.uniform(-100.0, 100.0)
    waypoints, psi = [(n0, e0)], heading
    for length, turn in spec.legs:
        psi += math.radians(turn)
        n, e = waypoints[-1]
        waypoints += [(n + s * math.cos(psi), e + s * math.sin(psi)) for s in np.arange(10.0, length + 1e-9, 10.0)]
    right = (-math.sin(heading), math.cos(heading))  # the drift moves the whole route: one shift
    d = (math.cos(heading), math.sin(heading))
    shift = (spec.offset * right[0] + spec.along * d[0], spec.offset * right[1] + spec.along * d[1])
    pipe = LineString([(n + shift[0], e + shift[1]) for n, e in waypoints])
    last_leg = spec.legs[-1][0]
    state = VehicleState(t=backend.t, north=n0 - 60.0 * d[0], east=e0 - 60.0 * d[1], depth=10.0,
                         altitude=p.inspection_altitude, psi=heading, u=p.inspection_speed)
    backend.state = state
    _stop(leaf)  # each pass from a fresh start
    ctx.camera_sightings.clear()
    path: list[tuple[float, float]] = []
    arc, executed, flown = 0.0, len(backend.executed), []
    route_length = sum(length for length, _ in spec.legs)
    for _ in range(int(3 * (route_length + 150.0) / p.inspection_speed)):
        backend.advance(1.0)
        new = [m for m in backend.executed[executed:] if m.kind == "follow_path"]
        executed = len(backend.executed)
        if new:  # a FollowPath goes to its first point, then along
            path, arc = [(state.north, state.east), *Situation(None, None, [], ctx.frame.ned).path(new[-1])], 0.0
        done = False
        if len(path) >= 2:
            arc += p.inspection_speed
            (state.north, state.east), state.psi, done = _along(path, arc)
        here = Point(state.north, state.east)
        along = pipe.project(here)
        nearest = pipe.interpolate(along)
        flown.append((along, pipe.distance(here)))
        vn, ve = nearest.x - state.north, nearest.y - state.east
        cs, sn = math.cos(state.psi), math.sin(state.psi)
        body = (vn * cs + ve * sn, -vn * sn + ve * cs)
        if ctx.camera_on and abs(body[1]) <= CAMERA_HALF_WIDTH and abs(body[0]) <= CAMERA_HALF_WIDTH:
            ctx.camera_sightings.append(CameraSighting(backend.t, body[0], body[1] + rng.gauss(0.0, 0.05)))
        store[ns + keys.DETECTIONS] = [
            ScriptedDetection(backend.t, nearest.x + rng.gauss(0.0, 0.3), nearest.y + rng.gauss(0.0, 0.3),
                              ground_range=math.hypot(vn, ve))] if spec.sonar and rng.random() < 0.5 else []
        store[ns + keys.NOW], store[ns + keys.VEHICLE] = backend.t, state.copy()
        store[ns + keys.INSPECTION], store[ns + keys.TRACKER] = waypoints, None
        store[ns + keys.MANEUVER_DONE_IN], store[ns + keys.MANEUVER_FAILED_IN] = done, False
        for _ in leaf.tick():
            pass
        if leaf.status != py_trees.common.Status.RUNNING:
            break
    where = f"({spec.text()})"
    if leaf.status != py_trees.common.Status.SUCCESS:
        return (f"flown over a pipe {where}, it did not end its pass ({leaf.status.name} after {len(flown)} s), but it must "
                "end it once its route is flown")
    last = [off for a, off in flown if route_length - (1.0 - spec.on_from) * last_leg <= a < route_length - 1.0]
    if not last or statistics.median(last) > FLIGHT_ON_PIPE:
        off = statistics.median(last) if last else math.inf
        share = f"the last {100.0 * (1.0 - spec.on_from):.0f} %"
        return (f"flown over a pipe {where}, it flew {share} of the route's last leg {off:.1f} m beside the pipe, "
                f"but it must correct its route onto the pipe (within {FLIGHT_ON_PIPE:g} m)")
    if spec.seen_from is not None:
        start = route_length - last_leg + spec.seen_from
        early = [off for a, off in flown if start <= a < start + SEEN_OVER]
        off = max(early) if early else math.inf
        if off > CAMERA_HALF_WIDTH:
            return (f"flown over a pipe {where}, it flew up to {off:.1f} m beside the pipe {spec.seen_from:g}-"
                    f"{spec.seen_from + SEEN_OVER:g} m into the route's last leg, but it must keep the pipe in the "
                    f"camera's view there (within {CAMERA_HALF_WIDTH:g} m): where the camera lost the pipe in the "
                    "bend tells where the next leg starts")
    return None


def _along(path: list[tuple[float, float]], arc: float) -> tuple[tuple[float, float], float, bool]:
    """The point ``arc`` m along the polyline ``path``, its heading, and whether the path ends there."""
    for (an, ae), (bn, be) in itertools.pairwise(path):
        seg = math.hypot(bn - an, be - ae)
        if arc <= seg and seg > 0.0:
            f = arc / seg
            return (an + f * (bn - an), ae + f * (be - ae)), math.atan2(be - ae, bn - an), False
        arc -= seg
    (an, ae), (bn, be) = path[-2], path[-1]
    return (bn, be), math.atan2(be - ae, bn - an), True


# The scripted flights of each leaf that flies any, in order (the inspection's passes, then its fix before the pass).
FLIGHTS: dict[type, tuple[Callable[..., list[str]], ...]] = {
    InspectSegments: (inspection_flights, fix_flight), SurveyRows: (survey_flight,), ReturnToLastKnown: (fix_flight,)}


def _arc_of(pts: list[tuple[float, float]], p: tuple[float, float]) -> float:
    """Arc length along the polyline ``pts`` of the point nearest ``p``. (Not the inspection's own ``_project``:
    the harness must not move the vehicle with the code under check, whose bugs would move it along.)"""
    best, best_arc, arc = math.inf, 0.0, 0.0
    for (an, ae), (bn, be) in itertools.pairwise(pts):
        dn, de = bn - an, be - ae
        seg2 = dn * dn + de * de
        f = min(max(((p[0] - an) * dn + (p[1] - ae) * de) / seg2, 0.0), 1.0) if seg2 > 0 else 0.0
        d = math.hypot(an + f * dn - p[0], ae + f * de - p[1])
        if d < best:
            best, best_arc = d, arc + f * math.sqrt(seg2)
        arc += math.sqrt(seg2)
    return best_arc


def _concrete(key: str, value: Value) -> Any:
    if key == keys.PHASE:
        return keys.Phase(str(value))
    if key == keys.STATUS and value != "none":
        return keys.Status(str(value))
    return value


def conformance_subject(mutation: TreeMutation | None = None) -> tuple[
        py_trees.behaviour.Behaviour, tuple[EnvInput, ...], MissionHarness]:
    """A fresh real mission tree (``mutation`` applied), its environment and its harness."""
    root, ctx = _fresh_tree("conformance", mutation)
    return root, mission_environment(), MissionHarness(root, ctx)


def input_subject(mutation: TreeMutation | None = None) -> tuple[MissionInputHarness, tuple[InputMeaning, ...]]:
    """The harness of the topics2bb leaves of a fresh real tree (``mutation`` applied) and the
    meanings of the inputs they write (:mod:`pipeinspect.mission.meanings`)."""
    root, ctx = _fresh_tree("inputs", mutation)
    return MissionInputHarness(root, ctx), mission_input_meanings(ctx)


def _fresh_tree(use: str, mutation: TreeMutation | None) -> tuple[py_trees.behaviour.Behaviour, MissionContext]:
    """A real mission tree in a blackboard namespace of its own, ``mutation`` applied."""
    root, ctx = build_for_model(namespace=f"/mission_{use}_{next(_NAMESPACES)}")
    if mutation is not None:
        mutation(root)
    return root, ctx
