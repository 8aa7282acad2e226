"""FollowPath and PopUp on the built-in simulator."""

from __future__ import annotations

import math

import pytest

from pipeinspect.config.loader import load_scenario
from pipeinspect.guidance.maneuvers import FollowPath, ManeuverStatus, PopUp, ZUnits
from pipeinspect.sim.simulator import Simulator


def _sim() -> Simulator:
    sim = Simulator(load_scenario("scenarios/default.yaml"))
    sim.reset(seed=3)
    return sim


def test_follow_path_visits_every_point_and_finishes() -> None:
    sim = _sim()
    la, lo = sim.frame.latlon(0.0, 0.0)
    lat, lon = math.radians(la), math.radians(lo)
    pts = ((60.0, 0.0, 0.0), (60.0, 60.0, 0.0), (120.0, 60.0, 0.0))
    sim.execute(FollowPath(lat, lon, 5.0, pts, ZUnits.DEPTH, speed=1.2))
    closest = [1e9] * len(pts)
    for _ in range(4000):
        sim.step()
        s = sim.truth
        for i, (x, y, _) in enumerate(pts):
            closest[i] = min(closest[i], math.hypot(s.north - x, s.east - y))
        if sim.maneuver_state().status is ManeuverStatus.DONE:
            break
    assert sim.maneuver_state().status is ManeuverStatus.DONE
    assert max(closest) < 8.0


def _dive(sim: Simulator, depth: float = 10.0) -> None:
    from pipeinspect.guidance.maneuvers import Goto

    la, lo = sim.frame.latlon(100.0, 0.0)
    sim.execute(Goto(math.radians(la), math.radians(lo), depth, ZUnits.DEPTH, 1.5))
    for _ in range(600):
        sim.step()
    assert sim.truth.depth > 5.0


def _fly(sim: Simulator, steps: int = 4000) -> tuple[float, float]:
    """Step until DONE; (min depth, surface time) seen."""
    min_depth, surface = 1e9, 0.0
    for _ in range(steps):
        sim.step()
        min_depth = min(min_depth, sim.truth.depth)
        surface += sim.dt if sim.truth.depth <= 0.5 else 0.0
        if sim.maneuver_state().status is not ManeuverStatus.RUNNING:
            break
    return min_depth, surface


def test_popup_waits_at_the_surface_then_dives_back_and_is_done() -> None:
    sim = _sim()
    _dive(sim)
    flags = PopUp.FLG_CURR_POS | PopUp.FLG_WAIT_AT_SURFACE
    sim.execute(PopUp(0.0, 0.0, 6.0, ZUnits.DEPTH, duration=15.0, radius=10.0, flags=flags))
    min_depth, surface = _fly(sim)
    assert sim.maneuver_state().status is ManeuverStatus.DONE
    assert min_depth <= 0.5
    assert surface >= 15.0
    assert abs(sim.truth.depth - 6.0) <= 1.0  # DUNE's PopUp ends back at z


def test_popup_without_wait_takes_a_fix_and_goes_down() -> None:
    sim = _sim()
    _dive(sim)
    sim.execute(PopUp(0.0, 0.0, 4.0, ZUnits.DEPTH, duration=60.0, flags=PopUp.FLG_CURR_POS))
    min_depth, surface = _fly(sim)
    assert sim.maneuver_state().status is ManeuverStatus.DONE
    assert min_depth <= 0.5 and surface < 15.0  # the duration only applies with WAIT/STATION_KEEP


def test_popup_goes_to_the_point_first() -> None:
    sim = _sim()
    _dive(sim)
    la, lo = sim.frame.latlon(150.0, 80.0)
    sim.execute(PopUp(math.radians(la), math.radians(lo), 8.0, ZUnits.DEPTH, speed=1.5, duration=5.0,
                      flags=PopUp.FLG_STATION_KEEP))
    surfaced_at = None
    for _ in range(4000):
        sim.step()
        if surfaced_at is None and sim.truth.depth <= 0.5:
            surfaced_at = (sim.truth.north, sim.truth.east)
        if sim.maneuver_state().status is not ManeuverStatus.RUNNING:
            break
    assert sim.maneuver_state().status is ManeuverStatus.DONE
    assert surfaced_at is not None and math.hypot(surfaced_at[0] - 150.0, surfaced_at[1] - 80.0) < 25.0


def test_follow_path_point_z_is_an_offset() -> None:
    sim = _sim()
    la, lo = sim.frame.latlon(0.0, 0.0)
    pts = ((80.0, 0.0, 0.0), (200.0, 0.0, 4.0))
    sim.execute(FollowPath(math.radians(la), math.radians(lo), 3.0, pts, ZUnits.DEPTH, speed=1.5))
    depth_mid = None
    for _ in range(4000):
        sim.step()
        if depth_mid is None and sim.truth.north > 70.0:
            depth_mid = sim.truth.depth
        if sim.maneuver_state().status is not ManeuverStatus.RUNNING:
            break
    assert depth_mid is not None and abs(depth_mid - 3.0) < 0.7
    assert abs(sim.truth.depth - 7.0) < 0.7


def test_popup_climbs_and_dives_circling_like_dunes_elevator() -> None:
    """DUNE's PopUp climbs and dives on a loiter (Elevate, radius 15 m, the maneuver's speed)
    around where each began; a straight climb at 1 m/s ended 130 m past the point."""
    from pipeinspect.guidance.executors import ELEVATOR_RADIUS

    sim = _sim()
    _dive(sim, depth=20.0)
    for _ in range(400):  # level at 20 m
        sim.step()
    start = (sim.truth.north, sim.truth.east)
    sim.execute(PopUp(0.0, 0.0, 20.0, ZUnits.DEPTH, speed=1.5, flags=PopUp.FLG_CURR_POS))
    farthest, speeds, surfaced = 0.0, [], False
    for _ in range(6000):
        sim.step()
        surfaced = surfaced or sim.truth.depth <= 0.3
        farthest = max(farthest, math.hypot(sim.truth.north - start[0], sim.truth.east - start[1]))
        speeds.append(sim.truth.u)
        if sim.maneuver_state().status is not ManeuverStatus.RUNNING:
            break
    assert sim.maneuver_state().status is ManeuverStatus.DONE and surfaced
    assert abs(sim.truth.depth - 20.0) <= 0.5
    # up circling the start, down circling where it surfaced (within a diameter of the start)
    assert farthest <= 3.0 * ELEVATOR_RADIUS + 5.0
    assert sorted(speeds)[len(speeds) // 2] == pytest.approx(1.5, abs=0.05)  # the maneuver's speed, not 1 m/s
