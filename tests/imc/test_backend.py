"""ImcBackend ↔ ImcSimServer over loopback: maneuvers flown through IMC, failures surfaced."""

from __future__ import annotations

import math

import pytest

from pipeinspect.config import Scenario
from pipeinspect.guidance.maneuvers import (
    FollowReference,
    Goto,
    ManeuverStatus,
    Reference,
    Rows,
    StationKeeping,
    ZUnits,
)
from pipeinspect.imc.backend import ImcBackend, VehicleLinkError
from pipeinspect.imc.server import ImcSimServer
from tests.imc.conftest import REALTIME_ONLY, SPEEDUP, Peer, free_udp_ports, wait_until


def rad_latlon(backend: ImcBackend, north: float, east: float) -> tuple[float, float]:
    lat, lon = backend.frame.latlon(north, east)
    return math.radians(lat), math.radians(lon)


def fly(backend: ImcBackend, limit: float = 600.0, step: float = 2.0) -> ManeuverStatus:
    """Advance until the maneuver is no longer RUNNING (or ``limit`` vehicle seconds)."""
    end = backend.time + limit
    while backend.time < end:
        backend.advance(step)
        status = backend.maneuver_state().status
        if status is not ManeuverStatus.RUNNING:
            return status
    return backend.maneuver_state().status


def test_goto_through_imc(backend: ImcBackend, server: ImcSimServer) -> None:
    assert backend.vehicle_id == server.imc_id
    start = backend.estimated_state()
    assert start is not None and backend.fuel_level() == pytest.approx(100.0, abs=0.1)
    lat, lon = rad_latlon(backend, 60.0, 20.0)
    backend.execute(Goto(lat, lon, 3.0, ZUnits.DEPTH, 1.5))
    t0 = backend.time
    assert backend.maneuver_state().status is ManeuverStatus.RUNNING
    assert fly(backend) is ManeuverStatus.DONE
    s = backend.estimated_state()
    assert s is not None and math.hypot(s.north - 60.0, s.east - 20.0) < 6.0
    assert s.depth == pytest.approx(3.0, abs=0.5)
    assert backend.time - t0 > 60.0 / 1.5 * 0.8  # the vehicle clock, learned from stamps, ran the trip
    assert backend.lockstep or backend.speedup > 1.0  # in real time the clock runs SPEEDUP x the wall
    pose = backend.sensor_pose()
    assert pose is not None and pose.altitude == pytest.approx(30.0 - pose.depth, abs=0.2)
    fuel = backend.fuel_level()
    assert fuel is not None and fuel < 100.0  # the BatteryModel runs on the reported speed
    assert backend.stats.echoes >= 1  # the START came back as a REQUEST and was not taken for a reply
    assert backend.stats.handler_errors == 0 and server.stats.handler_errors == 0


def test_follow_reference_stream(backend: ImcBackend) -> None:
    backend.execute(FollowReference(timeout=5.0))
    target = rad_latlon(backend, 40.0, 30.0)
    near_seen = False
    for _ in range(200):
        backend.send_reference(Reference(*target, z=2.0, speed=1.5))
        backend.advance(1.0)
        ms = backend.maneuver_state()
        assert ms.status is ManeuverStatus.RUNNING, ms.message
        if ms.near_xy:
            near_seen = True
            break
    assert near_seen
    s = backend.estimated_state()
    assert s is not None and math.hypot(s.north - 40.0, s.east - 30.0) < 8.0
    backend.send_reference(Reference(*target, z=2.0, speed=1.5, done=True))
    assert fly(backend, limit=30.0) is ManeuverStatus.DONE


def test_reference_timeout_is_an_error_with_the_vehicle_message(backend: ImcBackend) -> None:
    backend.execute(FollowReference(timeout=3.0))
    backend.send_reference(Reference(*rad_latlon(backend, 50.0, 0.0), z=1.0))
    assert fly(backend, limit=60.0) is ManeuverStatus.ERROR
    assert "no Reference" in backend.maneuver_state().message


def test_stop_is_not_an_error_and_the_next_maneuver_flies(backend: ImcBackend, server: ImcSimServer) -> None:
    backend.execute(Goto(*rad_latlon(backend, 500.0, 0.0), 2.0))
    backend.advance(5.0)
    assert wait_until(lambda: server.sim.executor.kind == "goto")
    backend.stop()
    assert wait_until(lambda: server.sim.executor.kind == "none")
    backend.advance(3.0)  # PlanControlState READY + last_outcome FAILURE arrives meanwhile
    assert backend.maneuver_state().status is ManeuverStatus.IDLE
    backend.execute(StationKeeping(*rad_latlon(backend, 0.0, 0.0), z=0.0, radius=5.0, duration=10.0))
    assert fly(backend, limit=300.0) is ManeuverStatus.DONE  # radius raised to DUNE's 10 m minimum


def test_rows_through_imc(backend: ImcBackend) -> None:
    lat, lon = rad_latlon(backend, 10.0, 0.0)
    backend.execute(Rows(lat, lon, bearing=0.0, width=20.0, length=40.0, hstep=20.0, z=5.0,
                         z_units=ZUnits.ALTITUDE, speed=1.5))
    assert fly(backend) is ManeuverStatus.DONE
    s = backend.estimated_state()
    assert s is not None and s.altitude == pytest.approx(5.0, abs=1.0)


def test_failure_reply_is_surfaced(backend: ImcBackend) -> None:
    backend.execute(Goto(*rad_latlon(backend, 20.0, 0.0), 2.0, ZUnits.NONE))
    assert fly(backend, limit=30.0) is ManeuverStatus.ERROR
    assert "z_units" in backend.maneuver_state().message


@REALTIME_ONLY
def test_vehicle_silent_is_reported(backend: ImcBackend, server: ImcSimServer) -> None:
    backend.execute(Goto(*rad_latlon(backend, 300.0, 0.0), 2.0))
    backend.advance(2.0)
    assert not backend.link_lost
    server.close()  # DUNE gone (crash, cable, radio)
    assert wait_until(lambda: backend.link_lost)
    ms = backend.maneuver_state()
    assert ms.status is ManeuverStatus.ERROR and "vehicle silent" in ms.message
    t = backend.time
    backend.advance(1.0)  # the clock keeps running for the fail-safe's timers
    assert backend.time >= t + 1.0


def test_garbage_to_the_backend_is_counted(backend: ImcBackend, peer: Peer) -> None:
    for data in (b"", b"\xfe\x54" + b"\x00" * 30, b"x" * 100):
        peer.send_raw(data, backend.node.port)
    assert wait_until(lambda: backend.stats.malformed == 3)
    t = backend.time
    backend.advance(1.0)
    assert backend.time > t and not backend.link_lost


def test_no_vehicle_raises_a_clear_error(scenario: Scenario) -> None:
    from pipeinspect.geo import LocalFrame

    port, *disc = free_udp_ports(3)
    frame = LocalFrame(scenario.origin.lat, scenario.origin.lon)
    with ImcBackend("127.0.0.1", port, frame, scenario.vehicle.battery, announce_ports=disc) as be:
        with pytest.raises(VehicleLinkError, match="no EstimatedState"):
            be.wait_ready(timeout=0.5)
        assert be.estimated_state() is None and be.fuel_level() is None
        assert be.maneuver_state().status is ManeuverStatus.IDLE and not be.link_lost


def test_poses_are_dead_reckoned_between_reports(backend: ImcBackend) -> None:
    backend.execute(Goto(*rad_latlon(backend, 200.0, 0.0), 2.0, ZUnits.DEPTH, 1.5))
    backend.advance(10.0)
    poses = []
    for _ in range(20):  # the run loop's 0.1 s steps; reports come every 0.5 s
        backend.advance(0.1)
        pose = backend.sensor_pose()
        assert pose is not None and 0.0 <= backend.time - pose.t <= backend.max_extrapolation
        poses.append(pose)
    assert len({round(p.t, 3) for p in poses}) >= 15
    assert all(b.north >= a.north for a, b in zip(poses, poses[1:], strict=False))


def test_sensor_pose_is_the_simulated_truth(discovery: list[int]) -> None:
    from tests.conftest import make_scenario

    # the jump comes once the vehicle is under (near the surface a GPS fix would undo it at once)
    sc = make_scenario(faults=[{"kind": "navigation_jump", "time": 25.0, "offset": [20.0, 0.0]}])
    with ImcSimServer(sc, port=0, speedup=SPEEDUP, announce_ports=discovery, announce_period=0.2) as srv, \
            ImcBackend("127.0.0.1", srv.port, srv.sim.frame, sc.vehicle.battery, announce_ports=discovery,
                       world=srv.sim.world) as be:
        be.wait_ready()
        be.execute(Goto(*rad_latlon(be, 100.0, 0.0), 5.0, ZUnits.DEPTH, 1.5))
        be.advance(40.0)  # the estimate jumped 20 m at t=25; the truth did not
        pose, est = be.sensor_pose(), be.estimated_state()
        truth = srv.sim.truth
        assert pose is not None and est is not None
        assert math.hypot(pose.north - truth.north, pose.east - truth.east) < 3.0
        assert math.hypot(est.north - pose.north, est.east - pose.east) > 15.0
        assert pose.altitude == pytest.approx(30.0 - pose.depth, abs=0.2)
