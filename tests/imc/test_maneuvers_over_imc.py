"""FollowPath, PopUp, a long approach and link loss, flown through IMC against ``serve-imc``.

Most run in lockstep (the server steps only when the backend asks), so what they check does
not depend on the machine's load; the link-loss one runs in real time, as DUNE does.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import imcpy
import pytest

from pipeinspect.config import Scenario
from pipeinspect.guidance.maneuvers import FollowPath, Goto, ManeuverStatus, PopUp, ZUnits
from pipeinspect.imc.backend import ImcBackend
from pipeinspect.imc.server import ImcSimServer
from pipeinspect.vehicle.state import VehicleState
from tests.imc.conftest import REALTIME_ONLY, wait_until


@pytest.fixture
def lockstep(scenario: Scenario, discovery: list[int]) -> Iterator[tuple[ImcSimServer, ImcBackend]]:
    srv = ImcSimServer(scenario, seed=3, port=0, announce_ports=discovery, announce_period=0.2, lockstep=True)
    with srv:
        be = ImcBackend("127.0.0.1", srv.port, srv.sim.frame, scenario.vehicle.battery, announce_ports=discovery,
                        silence_timeout=2.0, timeout=20.0, seabed_depth=srv.sim.world.seabed_depth,
                        lockstep=True, lockstep_steps=1)
        with be:
            be.wait_ready()
            yield srv, be


def rad(backend: ImcBackend, north: float, east: float) -> tuple[float, float]:
    lat, lon = backend.frame.latlon(north, east)
    return math.radians(lat), math.radians(lon)


def fly(backend: ImcBackend, limit: float, on_step: object = None) -> list[VehicleState]:
    """Step 0.1 s at a time until the maneuver is no longer RUNNING; the true poses seen."""
    poses: list[VehicleState] = []
    end = backend.time + limit
    while backend.time < end:
        backend.advance(0.1)
        pose = backend.sensor_pose()
        assert pose is not None
        poses.append(pose)
        if backend.maneuver_state().status is not ManeuverStatus.RUNNING:
            break
    return poses


def test_inspection_pass_as_one_follow_path_over_imc(lockstep: tuple[ImcSimServer, ImcBackend]) -> None:
    server, backend = lockstep
    # far enough to be down at 3 m altitude when it arrives (at 1 m/s the LAUV dives ~0.26 m/s)
    backend.execute(Goto(*rad(backend, -150.0, 40.0), 3.0, ZUnits.ALTITUDE, 1.0))
    fly(backend, 600.0)
    assert backend.maneuver_state().status is ManeuverStatus.DONE
    # A pass along a 200 m pipe: 21 points at 10 m spacing, one maneuver, 1 m/s, 3 m altitude.
    lat, lon = rad(backend, 0.0, 40.0)
    points = tuple((10.0 * i, 40.0 - 40.0, 0.0) for i in range(1, 21))
    backend.execute(FollowPath(lat, lon, 3.0, points, ZUnits.ALTITUDE, speed=1.0))
    t0, start = backend.time, backend.sensor_pose()
    assert start is not None
    poses = fly(backend, 600.0)
    assert server.node.last_plan_id.endswith("follow_path")  # the server flew it as one FollowPath
    assert backend.maneuver_state().status is ManeuverStatus.DONE
    duration = backend.time - t0
    straight = math.dist((start.north, start.east), (200.0, 40.0)) / 1.0  # at the commanded speed
    assert abs(duration - straight) <= 0.1 * straight, duration  # no slowing at the points
    along = [p for p in poses if 20.0 < p.north < 180.0]
    # the line is flown on the navigation estimate: the truth is off it by the estimate's error too
    # (the GPS fixes of the dive from the surface, gps_sigma 1.5 m)
    est = backend.estimated_state()
    assert est is not None
    nav_error = math.hypot(est.north - poses[-1].north, est.east - poses[-1].east)
    assert max(abs(p.east - 40.0) for p in along) < 1.5 + nav_error
    assert all(abs(p.altitude - 3.0) < 0.6 for p in along)
    speeds = [math.hypot(p.vn, p.ve) for p in along]
    assert min(speeds) > 0.9  # constant speed through the intermediate points
    assert server.stats.handler_errors == 0 and backend.stats.handler_errors == 0


def test_popup_over_imc_surfaces_waits_and_dives_back(lockstep: tuple[ImcSimServer, ImcBackend]) -> None:
    server, backend = lockstep
    backend.execute(Goto(*rad(backend, 60.0, 0.0), 8.0, ZUnits.DEPTH, 1.5))
    fly(backend, 300.0)
    assert backend.sensor_pose().depth > 6.0  # type: ignore[union-attr]
    flags = PopUp.FLG_CURR_POS | PopUp.FLG_WAIT_AT_SURFACE
    backend.execute(PopUp(0.0, 0.0, 8.0, ZUnits.DEPTH, 1.0, duration=20.0, radius=10.0, flags=flags))
    poses = fly(backend, 600.0)
    assert server.node.last_plan_id.endswith("popup")
    assert backend.maneuver_state().status is ManeuverStatus.DONE
    surfaced = [p for p in poses if p.depth <= 0.5]
    assert len(surfaced) * 0.1 >= 20.0  # stayed up for the duration (a GPS fix)
    assert poses[-1].depth == pytest.approx(8.0, abs=1.0)  # and went back down, like DUNE's PopUp


def test_popup_to_a_point_with_station_keeping(lockstep: tuple[ImcSimServer, ImcBackend]) -> None:
    server, backend = lockstep
    backend.execute(PopUp(*rad(backend, 120.0, -60.0), 5.0, ZUnits.DEPTH, 1.5, duration=15.0, radius=10.0,
                          flags=PopUp.FLG_STATION_KEEP))
    poses = fly(backend, 900.0)
    assert backend.maneuver_state().status is ManeuverStatus.DONE
    dived = next(i for i, p in enumerate(poses) if p.depth > 2.0)
    up = [p for p in poses[dived:] if p.depth <= 0.5]
    assert up and all(math.hypot(p.north - 120.0, p.east + 60.0) < 25.0 for p in up)  # surfaced at the point


def test_approach_goto_from_far_away(lockstep: tuple[ImcSimServer, ImcBackend]) -> None:
    server, backend = lockstep
    backend.execute(Goto(*rad(backend, 1200.0, 900.0), 5.0, ZUnits.DEPTH, 1.5))
    trip = math.hypot(1200.0, 900.0)
    t0 = backend.time
    poses = fly(backend, 3000.0)
    assert backend.maneuver_state().status is ManeuverStatus.DONE
    est = backend.estimated_state()  # the maneuver ends on the navigation estimate, as on DUNE
    assert est is not None and math.hypot(est.north - 1200.0, est.east - 900.0) < 6.0
    end = poses[-1]
    assert math.hypot(end.north - est.north, end.east - est.east) < 0.01 * trip  # dead-reckoning drift
    assert trip / 1.5 <= backend.time - t0 <= 1.1 * trip / 1.5 + 30.0  # straight there, at speed
    assert max(p.depth for p in poses[len(poses) // 2:]) == pytest.approx(5.0, abs=0.5)


def test_lockstep_link_loss_is_seen(lockstep: tuple[ImcSimServer, ImcBackend],
                                    monkeypatch: pytest.MonkeyPatch) -> None:
    server, backend = lockstep
    backend.execute(Goto(*rad(backend, 300.0, 0.0), 4.0))
    fly(backend, 5.0)
    assert not backend.link_lost
    monkeypatch.setattr(server.node, "_on_datagram", lambda *a: None)  # the link to the vehicle is cut
    backend.advance(0.1)  # unanswered: gives up after silence_timeout (wall) instead of hanging
    assert backend.link_lost
    ms = backend.maneuver_state()
    assert ms.status is ManeuverStatus.ERROR and "vehicle silent" in ms.message
    monkeypatch.undo()  # the link is back: the next step is answered
    backend.advance(0.1)
    assert not backend.link_lost and backend.maneuver_state().status is ManeuverStatus.RUNNING


@REALTIME_ONLY
def test_link_loss_while_tracking_in_real_time(backend: ImcBackend, server: ImcSimServer,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    lat, lon = rad(backend, 0.0, 0.0)
    points = tuple((20.0 * i, 0.0, 0.0) for i in range(1, 16))
    backend.execute(FollowPath(lat, lon, 3.0, points, ZUnits.DEPTH, speed=1.5))
    backend.advance(10.0)
    assert backend.maneuver_state().status is ManeuverStatus.RUNNING and not backend.link_lost
    sent: list[imcpy.Message] = []
    monkeypatch.setattr(server.node, "send_to", lambda msg, *a, **k: sent.append(msg))  # vehicle → us cut
    assert wait_until(lambda: backend.link_lost)
    ms = backend.maneuver_state()
    assert ms.status is ManeuverStatus.ERROR and "vehicle silent" in ms.message  # the mission fails safe
    assert server.sim.executor.kind == "follow_path" and server.node.plan is not None  # DUNE flies on
    t_cut = server.time
    monkeypatch.undo()
    assert wait_until(lambda: not backend.link_lost)
    assert server.time > t_cut and backend.maneuver_state().status is ManeuverStatus.RUNNING
    assert any(isinstance(m, imcpy.EstimatedState) for m in sent)  # the vehicle kept reporting meanwhile


def test_follow_path_flies_the_same_in_process_and_over_imc(lockstep: tuple[ImcSimServer, ImcBackend],
                                                            scenario: Scenario) -> None:
    """One inspection pass, both backends: the in-process Simulator and serve-imc (lockstep)."""
    from pipeinspect.sim.simulator import Simulator

    server, backend = lockstep
    local = Simulator(scenario)
    local.reset(3)  # the server's seed
    lat, lon = rad(backend, 10.0, 5.0)
    path = FollowPath(lat, lon, 4.0, tuple((15.0 * i, 3.0 * i, 0.0) for i in range(1, 11)), ZUnits.DEPTH, 1.2)
    backend.execute(path)
    local.execute(path)
    remote = fly(backend, 400.0)
    assert backend.maneuver_state().status is ManeuverStatus.DONE
    for pose in remote:
        local.step()
        t = local.truth
        assert pose.t == pytest.approx(t.t, abs=1e-9)
        # IMC carries positions as fp32 offsets: equal to that precision.
        assert math.hypot(pose.north - t.north, pose.east - t.east) < 1e-3 and abs(pose.depth - t.depth) < 1e-3
    assert local.maneuver_state().status is ManeuverStatus.DONE


@REALTIME_ONLY
def test_a_slow_client_is_seen_late_in_real_time(backend: ImcBackend) -> None:
    """At 40× a tree that takes 0.1 wall s is ≥ 4 vehicle s late: the lag shows it."""
    import time

    from pipeinspect.mission.lag import TickLag

    lag = TickLag()
    backend.advance(1.0)
    time.sleep(0.1)  # the tree's work, while the vehicle goes on
    assert lag.observe(backend) > 1.0
    assert lag.metrics()["ticks_late_over_1s"] >= 1


@REALTIME_ONLY
def test_lockstep_client_against_a_real_time_vehicle_is_a_clear_error(server: ImcSimServer, scenario: Scenario,
                                                                      discovery: list[int]) -> None:
    from pipeinspect.imc.backend import VehicleLinkError

    with pytest.raises(VehicleLinkError, match="serve-imc --lockstep"):
        ImcBackend.for_scenario(scenario, "127.0.0.1", server.port, announce_ports=discovery, lockstep=True,
                                timeout=20.0)
