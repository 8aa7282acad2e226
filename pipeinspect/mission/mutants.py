"""Mutants of the mission tree (deliberate bugs) for the mutation suite of the verification.

The standard families come from the tree itself (``verification.mutants.families``); the
mutants added here are the mission's own: swapped priorities, a fail-safe without station
keeping, an end branch that does not surface, a battery condition that never triggers (in code
and abstraction, or in ``update()`` only), a fail-safe that does not latch, and the inputs
computed wrongly by the topics2bb leaves (a threshold off, a timeout doubled, a zone's warning
band ignored, a gate on the phase dropped) or a maneuver commanded at the wrong depth, to the wrong
place (latitude and longitude swapped, degrees for radians, the origin for the vehicle's position,
behind the vehicle, a Rows bearing in degrees) or at the wrong speed, or not commanded again after it
failed, or the wrong decision for another pipe — which the model cannot see:
only the checks of the inputs and commands against their meanings
(:mod:`pipeinspect.mission.meanings`) kill those. Leaves are found by class, so renamed nodes
keep their mutants.
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Callable, Mapping
from typing import Any

from py_trees import composites
from py_trees.common import Status

from pipeinspect.guidance.maneuvers import PopUp
from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.actions import (
    ApproachPipe,
    InspectSegments,
    KeepStation,
    LocalSearch,
    NextPipe,
    ReturnToLastKnown,
    Surface,
    SurveyRows,
    TrackPipe,
)
from pipeinspect.mission.behaviours.conditions import FailsafeNeeded
from pipeinspect.mission.behaviours.topics import (
    Battery2BB,
    Detections2BB,
    TopicLeaf,
    VehicleState2BB,
    Zones2BB,
)
from pipeinspect.mission.budget import budget_short
from pipeinspect.mission.verification_model import build_for_model, mission_environment
from pipeinspect.verification.abstraction import Value
from pipeinspect.verification.mutants import Mutant, Tree, families, patch_leaf, remove, swap_nodes


def _leaf_of(root: Tree, cls: type) -> Tree | None:
    return next((n for n in root.iterate() if isinstance(n, cls)), None)


def _blind(key: str) -> Callable[[Any], Any]:
    """An ``update()`` that runs the leaf's own code with ``key`` always read as False."""

    def update(self: Any) -> Any:
        real_get = self.get
        self.get = lambda k, default=None: False if k == key else real_get(k, default)
        try:
            return type(self).update(self)
        finally:
            del self.get

    return update


def _blind_outcomes(key: str) -> Callable[[Any, Mapping[str, Value]], Any]:
    def outcomes(self: Any, v: Mapping[str, Value]) -> Any:
        return type(self).model_outcomes(self, {**v, key: False})

    return outcomes


def _rewrite_read(cls: type[TopicLeaf], after: Callable[[Any], None]) -> Callable[[Tree], None]:
    """The topic leaf's ``read()`` as written, then ``after(leaf)`` overwriting some of what it wrote."""

    def apply(root: Tree) -> None:
        leaf = _leaf_of(root, cls)
        if leaf is None:
            return

        def read(self: Any) -> None:
            cls.read(self)
            after(self)

        leaf.read = types.MethodType(read, leaf)  # type: ignore[attr-defined]

    return apply


def _battery_low_strict(leaf: Any) -> None:
    pct = leaf.get(keys.BATTERY_PCT)
    low = pct is not None and pct < leaf.ctx.scenario.vehicle.battery.low_percent
    leaf.set_flag(keys.BATTERY_LOW_IN, bool(low))


def _surfaced_at_5m(leaf: Any) -> None:
    state = leaf.ctx.backend.estimated_state()
    leaf.set_flag(keys.SURFACED_IN, bool(state is not None and state.depth < 5.0))


def _link_never_stale(leaf: Any) -> None:
    leaf.set_flag(keys.LINK_LOST_IN, bool(leaf.ctx.backend.link_lost))


def _zone_inside_only(leaf: Any) -> None:
    leaf.set_flag(keys.ZONE_WARNING_IN, bool(leaf.get(keys.ZONE_DISTANCE) <= 0.0))


def _lost_after_twice_the_timeout(leaf: Any) -> None:
    tracker, now = leaf.get(keys.TRACKER), leaf.get(keys.NOW, 0.0)
    fresh = tracker.last_fresh_time
    leaf.set_flag(keys.PIPE_LOST_IN, bool(fresh is None or now - fresh > 2.0 * leaf.ctx.params.lost_timeout))


def _search_expires_in_any_phase(leaf: Any) -> None:
    tracker, now = leaf.get(keys.TRACKER), leaf.get(keys.NOW, 0.0)
    if tracker.lost(now):
        leaf.set_flag(keys.SEARCH_EXPIRED_IN, bool(tracker.search_expired(now)))


def _budget_short_with(leaf: Any, any_phase: bool, battery: bool) -> None:
    state, now = leaf.get(keys.VEHICLE), leaf.get(keys.NOW, 0.0)
    pct = leaf.get(keys.BATTERY_PCT) if battery else None
    searching = any_phase or leaf.get(keys.PHASE) == keys.Phase.SEARCH
    leaf.set_flag(keys.BUDGET_SHORT_IN, bool(searching and budget_short(leaf.ctx, leaf.get(keys.TRACKER), now, pct, state)))


INPUT_MUTANTS = (
    ("battery_low_strict", "batteryLow only below the low percent, not at it", Battery2BB, _battery_low_strict),
    ("surfaced_at_5m", "surfaced already at 5 m depth", VehicleState2BB, _surfaced_at_5m),
    ("link_never_stale", "a silent vehicle never reads as a lost link", VehicleState2BB, _link_never_stale),
    ("zone_warning_inside_only", "the zone warning only inside the zone, not in its warning band", Zones2BB,
     _zone_inside_only),
    ("pipe_lost_after_twice_the_timeout", "pipeLostTimeout after twice lost_timeout", Detections2BB,
     _lost_after_twice_the_timeout),
    ("search_expires_in_any_phase", "searchExpired also outside tracking", Detections2BB, _search_expires_in_any_phase),
    ("budget_short_in_any_phase", "budgetShort also outside the search", Detections2BB,
     lambda leaf: _budget_short_with(leaf, any_phase=True, battery=True)),
    ("budget_short_ignores_battery", "budgetShort from the time left only, the battery never asked", Detections2BB,
     lambda leaf: _budget_short_with(leaf, any_phase=False, battery=False)),
)


def _command_rewritten(cls: type, rewrite: Callable[[Any, Any], Any]) -> Callable[[Tree], None]:
    """The leaf's maneuvers (not its GPS pop-ups) commanded as ``rewrite(leaf, maneuver)`` makes them."""

    def apply(root: Tree) -> None:
        leaf = _leaf_of(root, cls)
        if leaf is None:
            return
        real = leaf.command  # type: ignore[attr-defined]

        def command(self: Any, maneuver: Any) -> None:
            real(maneuver if maneuver.kind == "popup" else rewrite(self, maneuver))

        leaf.command = types.MethodType(command, leaf)  # type: ignore[attr-defined]

    return apply


def _command_changed(cls: type, **fields: float) -> Callable[[Tree], None]:
    """The leaf's maneuvers (not its GPS pop-ups) commanded with ``fields`` changed."""
    return _command_rewritten(cls, lambda _leaf, m: dataclasses.replace(m, **fields))


def _latlon_swapped(_leaf: Any, m: Any) -> Any:
    return dataclasses.replace(m, lat=m.lon, lon=m.lat)


def _latlon_in_degrees(_leaf: Any, m: Any) -> Any:
    return dataclasses.replace(m, lat=math.degrees(m.lat), lon=math.degrees(m.lon))


def _at_origin(leaf: Any, m: Any) -> Any:
    lat, lon = leaf.ctx.latlon_rad(0.0, 0.0)
    return dataclasses.replace(m, lat=lat, lon=lon)


def _bearing_in_degrees(_leaf: Any, m: Any) -> Any:
    return dataclasses.replace(m, bearing=math.degrees(m.bearing)) if m.kind == "rows" else m


def _behind(leaf: Any, m: Any) -> Any:
    """The same distance from the vehicle, the other way."""
    state = leaf.vehicle()
    n, e = leaf.ctx.frame.ned(math.degrees(m.lat), math.degrees(m.lon))
    lat, lon = leaf.ctx.latlon_rad(2.0 * state.north - n, 2.0 * state.east - e)
    return dataclasses.replace(m, lat=lat, lon=lon)


def _reference_rewritten(rewrite: Callable[[Any], Any]) -> Callable[[Tree], None]:
    """TrackPipe's streamed References as ``rewrite(reference)`` makes them."""

    def apply(root: Tree) -> None:
        leaf = _leaf_of(root, TrackPipe)
        if leaf is None:
            return
        ctx = leaf.ctx  # type: ignore[attr-defined]
        real = ctx.reference

        def reference(ref: Any) -> None:
            real(rewrite(ref))

        ctx.reference = reference

    return apply


def _failure_ignored(cls: type) -> Callable[[Tree], None]:
    """The leaf never sees its maneuver fail: it waits on a maneuver the vehicle dropped."""

    def apply(root: Tree) -> None:
        leaf = _leaf_of(root, cls)
        if leaf is not None:
            leaf.failed = lambda: False  # type: ignore[attr-defined]

    return apply


def _update_changed(cls: type, change: Callable[[Any, Callable[[], Any]], Any]) -> Callable[[Tree], None]:
    """The ``update()`` of the tree's leaf of class ``cls`` run through ``change(leaf, real_update)``."""

    def apply(root: Tree) -> None:
        leaf = _leaf_of(root, cls)
        if leaf is None:
            return
        real = leaf.update
        leaf.update = types.MethodType(lambda self: change(self, real), leaf)  # type: ignore[method-assign]

    return apply


def _ignoring_budget(leaf: Any, real: Callable[[], Any]) -> Any:
    leaf.feedback_message = ""
    status = real()
    if leaf.feedback_message.startswith(("time budget", "battery budget")):  # it ended for the budget: go on anyway
        leaf.set(keys.PHASE, keys.Phase.SEARCH)
        leaf.set(keys.REVERSED, False)
    return status


def _keeping_false_tracks(leaf: Any, real: Callable[[], Any]) -> Any:
    tracker = leaf.get(keys.TRACKER)
    if tracker is None:
        return real()
    tracker.track_is_pipe = lambda: True
    try:
        return real()
    finally:
        del tracker.track_is_pipe


def _wanting_every_pipe(leaf: Any, real: Callable[[], Any]) -> Any:
    leaf._wanted = lambda _tracker: True
    try:
        return real()
    finally:
        del leaf._wanted


def _leaf_changed(cls: type, change: Callable[[Any], None]) -> Callable[[Tree], None]:
    """``change(leaf)`` on the tree's leaf of class ``cls`` (it patches the instance)."""

    def apply(root: Tree) -> None:
        leaf = _leaf_of(root, cls)
        if leaf is not None:
            change(leaf)

    return apply


def _never_commands(leaf: Any) -> None:
    leaf.command = lambda _maneuver: None


def _streams_nothing(leaf: Any) -> None:
    leaf.ctx.reference = lambda _ref: None


def _aims_at_the_standoff(leaf: Any, m: Any) -> Any:
    """The approach to the stand-off point itself: the vehicle arrives along the survey row, across the pipe."""
    state, tracker = leaf.vehicle(), leaf.get(keys.TRACKER)
    target = tracker.standoff_point((state.north, state.east)) if tracker is not None and state is not None else None
    if target is None:
        return m
    lat, lon = leaf.ctx.latlon_rad(*target)
    return dataclasses.replace(m, lat=lat, lon=lon)


def _ends_with_two_points(leaf: Any, real: Callable[[], Any]) -> Any:
    """``len(waypoints) <= 2`` for ``< 2``: a straight pipe's two-point route is never flown."""
    if len(leaf.get(keys.INSPECTION) or []) <= 2:
        leaf.ctx.camera_on = False
        leaf.set(keys.PHASE, keys.Phase.END)
        return Status.SUCCESS
    return real()


def _camera_left_off(leaf: Any) -> None:
    real = leaf._follow

    def follow(pts: Any) -> None:
        real(pts)
        leaf.ctx.camera_on = False

    leaf._follow = follow


def _camera_kept_on_when_stopped(leaf: Any) -> None:
    leaf.terminate = lambda _new_status: None


def _fixes_again(leaf: Any) -> None:
    """The GPS fix is wanted whenever the scenario names the point, fixed already or not."""
    fix = leaf.fix
    fix.wanted = lambda tracker: tracker is not None and fix.point in fix.ctx.params.popup_at


def _never_fixes(leaf: Any) -> None:
    """The GPS fix is never wanted (the scenario's popup_at ignored)."""
    leaf.fix.wanted = lambda tracker: False


def _fixes_however_near(leaf: Any) -> None:
    """The GPS fix is wanted however little the vehicle travelled since the last one (popup_min_distance ignored)."""
    fix = leaf.fix
    fix.wanted = lambda tracker: (tracker is not None and fix.point in fix.ctx.params.popup_at
                                  and fix.point not in tracker.fixes_done)


def _fix_ignores_velocity(leaf: Any) -> None:
    """The fix takes all the estimate's motion at the surface for its jump, the reported velocity's share too."""
    real = leaf.fix.watch

    def watch(state: Any) -> None:
        still = state.copy()
        still.vn = still.ve = 0.0
        real(still)

    leaf.fix.watch = watch


def _flies_the_route_it_was_given(leaf: Any) -> None:
    """The inspection flies the route it was given as it began, not the one planned again from the positions its
    GPS fix corrected."""
    real_initialise, real_update, real_start = leaf.initialise, leaf.update, leaf._start
    given: dict[str, Any] = {}

    def initialise() -> None:
        given.clear()
        real_initialise()

    def update() -> Any:
        given.setdefault("route", leaf.get(keys.INSPECTION))
        return real_update()

    def start(state: Any, waypoints: Any, again: bool = False) -> None:
        real_start(state, waypoints if again or not given.get("route") else given["route"], again)

    leaf.initialise, leaf.update, leaf._start = initialise, update, start


def _popup_where_it_is(leaf: Any) -> None:
    """The inspection's PopUp flagged FLG_CURR_POS: the vehicle surfaces where it is, not on the route's approach."""
    real = leaf.fix.popup

    def popup(*args: Any) -> Any:
        return dataclasses.replace(real(*args), flags=PopUp.FLG_CURR_POS)

    leaf.fix.popup = popup


def _waits_after_its_fix(leaf: Any) -> None:
    """Once its GPS fix ends, the leaf takes its old maneuver for running: it commands nothing more."""
    real_finish, real_command = leaf.fix.finish, leaf.command
    waiting = [False]

    def finish(*args: Any) -> Any:
        waiting[0] = True
        return real_finish(*args)

    def command(maneuver: Any) -> None:
        if waiting[0] and maneuver.kind != "popup":
            leaf._commanded_at = leaf.now()
            return
        real_command(maneuver)

    leaf.fix.finish, leaf.command = finish, command


def _tracking_on_no_side(leaf: Any, real: Callable[[], Any]) -> Any:
    """TrackPipe without ``start_tracking``: no travel direction or side picked for the pipe."""
    tracker = leaf.get(keys.TRACKER)
    if tracker is None:
        return real()
    tracker.start_tracking = lambda *_args: None
    try:
        return real()
    finally:
        del tracker.start_tracking


def _search_expires_at_once(leaf: Any, real: Callable[[], Any]) -> Any:
    status = real()
    tracker = leaf.get(keys.TRACKER)
    if tracker is not None and leaf._commanded_at == leaf.now():
        tracker.search_deadline = leaf.now()
    return status


def _searches_behind(leaf: Any) -> None:
    """The local search's pattern about the way the vehicle came, not the way the pipe went on."""
    real = leaf._pattern

    def pattern(tracker: Any, state: Any) -> Any:
        d, turned = tracker.direction, state.copy()
        turned.psi += math.pi
        tracker.direction = None if d is None else (-d[0], -d[1])
        try:
            return real(tracker, turned)
        finally:
            tracker.direction = d

    leaf._pattern = pattern


def _approaches_backwards(leaf: Any) -> None:
    """The approach leads its Goto along the pipe against the way the vehicle heads."""
    real_update = leaf.update

    def update() -> Any:
        state = leaf.vehicle()
        tracker = leaf.get(keys.TRACKER)
        if leaf._sign == 0.0 and state is not None and tracker is not None and tracker.direction is not None:
            d = tracker.direction
            leaf._sign = -1.0 if math.cos(state.psi) * d[0] + math.sin(state.psi) * d[1] >= 0.0 else 1.0
        return real_update()

    leaf.update = update


def _never_infills(leaf: Any) -> None:
    leaf._infill_wanted = lambda tracker: False


def _resumes_from_the_start(leaf: Any) -> None:
    """The survey's farthest row reached is never recorded: it comes back to its first row every time."""
    leaf._row_at = lambda state, offset: 0


def _resumes_a_row_on(leaf: Any) -> None:
    """The survey comes back a row past the one it was flying, which is left unflown."""
    real = leaf._row_at
    leaf._row_at = lambda state, offset: real(state, offset) + 1


def _pattern_cut(keep: Callable[[tuple[Any, ...]], tuple[Any, ...]]) -> Callable[[Any], None]:
    """The local search's FollowPath with only ``keep(points)`` of its points."""

    def change(leaf: Any) -> None:
        real = leaf._pattern

        def pattern(tracker: Any, state: Any) -> Any:
            path, length = real(tracker, state)
            return dataclasses.replace(path, points=keep(path.points)), length

        leaf._pattern = pattern

    return change


_searches_without_probe = _pattern_cut(lambda pts: pts[:-2])  # its probe leg along the lost line (its last two points)
_searches_first_ring_only = _pattern_cut(lambda pts: pts[: max(2, len(pts) // 3)])  # its first third: the first ring


def _corrects_away(leaf: Any) -> None:
    """The inspection's correction moves the route the wrong way across (a sign slip)."""
    real = leaf._correct

    def correct(state: Any) -> None:
        leaf._offset = -leaf._offset
        real(state)

    leaf._correct = correct


def _camera_mirrored(leaf: Any) -> None:
    """The camera's sightings read port for starboard."""
    real = leaf._measure

    def measure(state: Any) -> None:
        sightings = leaf.ctx.camera_sightings
        sightings[:] = [dataclasses.replace(c, starboard=-c.starboard) for c in sightings]
        real(state)

    leaf._measure = measure


DECISION_MUTANTS = (
    ("next_pipe_ignores_budget", "another pipe searched for when the budget no longer covers one",
     _update_changed(NextPipe, _ignoring_budget)),
    ("next_pipe_keeps_false_tracks", "a track of false alarms taken for an inspected pipe",
     _update_changed(NextPipe, _keeping_false_tracks)),
    ("next_pipe_ignores_policy", "another pipe searched for beyond mission.pipelines", _update_changed(NextPipe, _wanting_every_pipe)),
)


COMMAND_MUTANTS = (
    ("surface_goes_to_5m", "the surface Goto stops at 5 m depth", Surface, _command_changed(Surface, z=5.0)),
    ("station_keeping_at_3m", "station keeping at 3 m depth, not at the surface", KeepStation,
     _command_changed(KeepStation, z=3.0)),
    ("inspection_at_survey_altitude", "the inspection flown at 8 m altitude, out of the camera's range",
     InspectSegments, _command_changed(InspectSegments, z=8.0)),
    # Where a maneuver goes, which no abstraction states either: the classic slips of IMC positions.
    ("surface_goto_latlon_swapped", "the surface Goto with latitude and longitude swapped", Surface,
     _command_rewritten(Surface, _latlon_swapped)),
    ("surface_goto_behind", "the surface Goto aimed behind the vehicle", Surface, _command_rewritten(Surface, _behind)),
    ("station_keeping_at_origin", "station keeping at the scenario's origin, not where the vehicle is", KeepStation,
     _command_rewritten(KeepStation, _at_origin)),
    ("rows_bearing_in_degrees", "the survey's Rows bearing given in degrees, not radians", SurveyRows,
     _command_rewritten(SurveyRows, _bearing_in_degrees)),
    ("approach_latlon_in_degrees", "the approach Goto's position in degrees, not radians", ApproachPipe,
     _command_rewritten(ApproachPipe, _latlon_in_degrees)),
    ("return_goto_at_origin", "the return to the last known position goes to the origin", ReturnToLastKnown,
     _command_rewritten(ReturnToLastKnown, _at_origin)),
    ("local_search_latlon_in_degrees", "the local search's path start in degrees, not radians", LocalSearch,
     _command_rewritten(LocalSearch, _latlon_in_degrees)),
    ("inspection_latlon_swapped", "the inspection path's start with latitude and longitude swapped", InspectSegments,
     _command_rewritten(InspectSegments, _latlon_swapped)),
    ("tracking_reference_latlon_swapped", "the tracking References with latitude and longitude swapped", TrackPipe,
     _reference_rewritten(lambda r: _latlon_swapped(None, r))),
    ("tracking_reference_too_fast", "the tracking References 0.5 m/s faster than the tracking speed",
     TrackPipe, _reference_rewritten(lambda r: dataclasses.replace(r, speed=r.speed + 0.5))),
    # A failed maneuver not commanded again: the vehicle holds nothing while the tree waits on it.
    ("surface_ignores_failure", "a failed surface Goto is not commanded again", Surface, _failure_ignored(Surface)),
    ("tracking_ignores_failure", "a failed FollowReference is not started again", TrackPipe,
     _failure_ignored(TrackPipe)),
    ("survey_ignores_failure", "failed Rows are not commanded again", SurveyRows, _failure_ignored(SurveyRows)),
    # A maneuver leaf that runs without its maneuver, or a stage that ends or flies blind.
    ("tracking_never_commands", "TrackPipe never starts its FollowReference", TrackPipe,
     _leaf_changed(TrackPipe, _never_commands)),
    ("local_search_never_commands", "the local search never commands its pattern", LocalSearch,
     _leaf_changed(LocalSearch, _never_commands)),
    ("tracking_streams_nothing", "TrackPipe streams no References", TrackPipe, _leaf_changed(TrackPipe, _streams_nothing)),
    ("tracking_on_no_side", "TrackPipe never picks the side of the pipe it tracks on", TrackPipe,
     _update_changed(TrackPipe, _tracking_on_no_side)),
    ("approach_to_the_standoff", "the approach aims at the stand-off point, not ahead along the pipe", ApproachPipe,
     _command_rewritten(ApproachPipe, _aims_at_the_standoff)),
    ("inspection_skips_two_points", "a two-point inspection route ends at once (<= 2 for < 2)", InspectSegments,
     _update_changed(InspectSegments, _ends_with_two_points)),
    ("inspection_camera_off", "the inspection flies its route with the camera off", InspectSegments,
     _leaf_changed(InspectSegments, _camera_left_off)),
    ("inspection_camera_on_when_stopped", "the inspection, preempted, leaves the camera on", InspectSegments,
     _leaf_changed(InspectSegments, _camera_kept_on_when_stopped)),
    ("return_waits_after_fix", "after its GPS fix the return to the last known position commands nothing",
     ReturnToLastKnown, _leaf_changed(ReturnToLastKnown, _waits_after_its_fix)),
    ("return_fixes_again", "the return to the last known position asks for a GPS fix at the first end again, "
     "fixed already or not", ReturnToLastKnown, _leaf_changed(ReturnToLastKnown, _fixes_again)),
    ("inspection_fixes_again", "the inspection asks for a GPS fix before it again, fixed already or not",
     InspectSegments, _leaf_changed(InspectSegments, _fixes_again)),
    ("local_search_behind", "the local search's pattern about the way the vehicle came", LocalSearch,
     _leaf_changed(LocalSearch, _searches_behind)),
    ("local_search_first_ring_only", "the local search flies its first ring only", LocalSearch,
     _leaf_changed(LocalSearch, _searches_first_ring_only)),
    ("inspection_corrects_away", "the inspection's corrections move the route away from the pipe seen", InspectSegments,
     _leaf_changed(InspectSegments, _corrects_away)),
    ("inspection_camera_mirrored", "the inspection reads the camera's sightings port for starboard", InspectSegments,
     _leaf_changed(InspectSegments, _camera_mirrored)),
    ("return_never_fixes", "the return to the last known position never asks for the GPS fix popup_at names",
     ReturnToLastKnown, _leaf_changed(ReturnToLastKnown, _never_fixes)),
    ("inspection_never_fixes", "the inspection never asks for the GPS fix popup_at names", InspectSegments,
     _leaf_changed(InspectSegments, _never_fixes)),
    ("return_fix_ignores_velocity", "the return's GPS fix takes the vehicle's own motion at the surface for the jump",
     ReturnToLastKnown, _leaf_changed(ReturnToLastKnown, _fix_ignores_velocity)),
    ("inspection_fixes_however_near", "the inspection asks for a GPS fix however little was travelled since the "
     "last", InspectSegments, _leaf_changed(InspectSegments, _fixes_however_near)),
    ("inspection_ignores_its_fix", "the inspection flies the route it was given, not the one its GPS fix corrected",
     InspectSegments, _leaf_changed(InspectSegments, _flies_the_route_it_was_given)),
    ("inspection_popup_where_it_is", "the inspection's GPS pop-up where the vehicle is, not on the route's approach",
     InspectSegments, _leaf_changed(InspectSegments, _popup_where_it_is)),
    ("local_search_without_probe", "the local search's pattern without its probe leg along the lost line",
     LocalSearch, _leaf_changed(LocalSearch, _searches_without_probe)),
    ("approach_backwards", "the approach led back along the pipe, against the way the vehicle heads", ApproachPipe,
     _leaf_changed(ApproachPipe, _approaches_backwards)),
    ("survey_never_infills", "a survey that found nothing ends with the strips under its rows unseen", SurveyRows,
     _leaf_changed(SurveyRows, _never_infills)),
    ("survey_resumes_from_the_start", "the survey comes back to its first row every time", SurveyRows,
     _leaf_changed(SurveyRows, _resumes_from_the_start)),
    ("survey_resumes_a_row_on", "the survey comes back a row past the one it was flying", SurveyRows,
     _leaf_changed(SurveyRows, _resumes_a_row_on)),
    ("local_search_expires_at_once", "the local search's deadline set to now", LocalSearch,
     _update_changed(LocalSearch, _search_expires_at_once)),
)


def mission_mutants() -> list[Mutant]:
    """Every mutant of the shipped mission tree (the mission's own, then the families)."""
    root, _ = build_for_model(namespace="/mission_mutants")
    out: list[Mutant] = []
    names = {n.name for n in root.iterate()}
    if {"failsafe_trigger", "detect_pipeline"} <= names:
        out.append(Mutant("swap:failsafe_trigger/detect_pipeline", "detect_pipeline before the fail-safe",
                          swap_nodes("failsafe_trigger", "detect_pipeline")))
    failsafe = _leaf_of(root, FailsafeNeeded)
    if failsafe is not None and failsafe.parent is not None:
        seq = failsafe.parent
        keep = next((c for c in seq.children if isinstance(c, KeepStation)), None)
        if keep is not None:
            out.append(Mutant(f"remove:{keep.name}", "no station keeping after the emergency surface", remove(keep.name)))
        name = failsafe.name
        out.append(Mutant("battery_never_triggers", "the battery condition never triggers (code and abstraction)",
                          patch_leaf(name, _blind(keys.BATTERY_LOW_IN), _blind_outcomes(keys.BATTERY_LOW_IN))))
        out.append(Mutant("battery_never_triggers_in_update", "the same bug in update() only",
                          patch_leaf(name, _blind(keys.BATTERY_LOW_IN))))
        out.append(Mutant("failsafe_no_latch", "the fail-safe does not latch (code and abstraction)",
                          patch_leaf(name, _blind(keys.FAILSAFE_FIRED), _blind_outcomes(keys.FAILSAFE_FIRED))))
        out.append(Mutant("failsafe_no_latch_in_update", "the fail-safe does not latch in update() only",
                          patch_leaf(name, _blind(keys.FAILSAFE_FIRED))))
    top = failsafe.parent.parent if failsafe is not None and failsafe.parent is not None else None
    if top is not None:
        for branch in top.children:
            surface = next((c for c in branch.children if isinstance(c, Surface)), None)
            if failsafe is not None and branch is not failsafe.parent and isinstance(branch, composites.Sequence) and surface is not None:
                out.append(Mutant(f"{branch.name}_skips_surfacing", f"the '{branch.name}' branch does not surface",
                                  remove(surface.name)))
    for name, text, cls, after in INPUT_MUTANTS:
        if _leaf_of(root, cls) is not None:
            out.append(Mutant(name, text, _rewrite_read(cls, after)))
    for name, text, leaf_cls, mutation in COMMAND_MUTANTS:
        if _leaf_of(root, leaf_cls) is not None:
            out.append(Mutant(name, text, mutation))
    if _leaf_of(root, NextPipe) is not None:
        out.extend(Mutant(name, text, mutation) for name, text, mutation in DECISION_MUTANTS)
    out.extend(families(root, mission_environment(), branch_root=top.name if top is not None else None))
    seen: set[str] = set()
    unique = []
    for m in out:
        if m.name not in seen:
            seen.add(m.name)
            unique.append(m)
    return unique
