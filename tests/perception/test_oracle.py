"""Oracle perception: ground-truth geometry, exposure, swath limits, navigation drift, noise, misses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeinspect.config.scenario import Scenario
from pipeinspect.perception.georef import NADIR_ZONE, in_nadir_zone
from pipeinspect.perception.oracle import OraclePerception
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.world import World


def world() -> World:
    sc = Scenario.model_validate({
        "origin": {"lat": 41.18, "lon": -8.70},
        "survey_area": {"north": -100, "east": -100, "length": 200, "width": 200},
        "pipelines": [{"points": [[-500, 20], [500, 20]], "diameter": 0.5,
                       "buried": [{"start": 600, "end": 700, "burial": 1.0}]}],
    })
    return World(sc)


def oracle(**kw: float) -> OraclePerception:
    w = world()
    return OraclePerception(w, w.scenario.sensors.sidescan, w.frame, np.random.default_rng(0), pipe_radius=0.25, **kw)


def pose(north: float = 0.0, east: float = 0.0, psi_deg: float = 0.0, altitude: float = 8.0) -> VehicleState:
    return VehicleState(t=5.0, north=north, east=east, altitude=altitude, psi=math.radians(psi_deg))


def test_exposed_pipe_is_found_exactly_on_the_right_side() -> None:
    o = oracle()
    (d,) = o.observe(pose(), pose(), 5.0)
    assert d.side == "starboard" and d.t == 5.0
    assert d.slant_range == pytest.approx(math.hypot(20.0, 7.75))
    assert (d.north, d.east) == pytest.approx((0.0, 20.0), abs=1e-9)
    assert (d.lat, d.lon) == pytest.approx(o.georef.frame.latlon(0.0, 20.0), abs=1e-10)
    (d,) = o.observe(pose(psi_deg=180.0), pose(psi_deg=180.0), 5.0)
    assert d.side == "port" and (d.north, d.east) == pytest.approx((0.0, 20.0), abs=1e-9)
    (d,) = o.observe(pose(psi_deg=30.0), pose(psi_deg=30.0), 5.0)  # oblique crossing: 20 / cos 30°
    assert d.ground_range == pytest.approx(20.0 / math.cos(math.radians(30.0)))
    assert d.east == pytest.approx(20.0, abs=1e-9)


def test_navigation_drift_moves_the_detection() -> None:
    (d,) = oracle().observe(pose(), pose(north=3.0, east=-2.0), 5.0)
    assert (d.north, d.east) == pytest.approx((3.0, 18.0), abs=1e-9)


def test_buried_out_of_swath_and_nadir_are_not_seen() -> None:
    o = oracle()
    assert o.observe(pose(north=150.0), pose(north=150.0), 1.0) == []  # along 650: fully buried
    assert o.observe(pose(east=-40.0), pose(east=-40.0), 1.0) == []  # 60 m ground range > 50 m range
    assert o.observe(pose(east=19.9), pose(east=19.9), 1.0) == []  # under the vehicle: nadir gap
    assert len(o.observe(pose(east=-25.0), pose(east=-25.0), 1.0)) == 1  # 45 m: inside the swath


def test_the_oracle_is_blind_where_the_mission_drops_a_detectors_boxes() -> None:
    # At 8 m altitude the first bottom return's zone (slant < 1.15 x altitude) reaches ~4.5 m to
    # either side; a detection there would be rejected by the mission, so the oracle sees nothing.
    edge = math.sqrt((NADIR_ZONE * 8.0) ** 2 - (8.0 - 0.25) ** 2)  # the axis is a radius above the seabed
    o = oracle()
    assert o.observe(pose(east=20.0 - (edge - 0.05)), pose(east=20.0 - (edge - 0.05)), 1.0) == []
    (d,) = o.observe(pose(east=20.0 - (edge + 0.05)), pose(east=20.0 - (edge + 0.05)), 1.0)
    assert not in_nadir_zone(d.slant_range, d.ground_range)


def test_miss_and_false_alarm_rates() -> None:
    assert all(oracle(miss_rate=1.0).observe(pose(), pose(), 1.0) == [] for _ in range(20))
    o = oracle(false_alarm_rate=1.0)
    dets = [d for _ in range(200) for d in o.observe(pose(east=-200.0), pose(east=-200.0), 1.0)]
    assert len(dets) == 200
    assert all(8.0 <= d.slant_range <= 50.0 for d in dets)
    assert {d.side for d in dets} == {"port", "starboard"}
    o = oracle(miss_rate=0.3)
    seen = sum(len(o.observe(pose(), pose(), 1.0)) for _ in range(2000))
    assert 0.65 < seen / 2000 < 0.75


def test_position_noise_has_the_configured_spread() -> None:
    o = oracle(position_noise=0.5)
    dets = [o.observe(pose(), pose(), 1.0)[0] for _ in range(3000)]
    north = np.array([d.north for d in dets])
    east = np.array([d.east for d in dets])
    assert np.std(north) == pytest.approx(0.5, rel=0.1)  # along-track
    assert np.std(east) == pytest.approx(0.5 * math.hypot(20, 7.75) / 20, rel=0.1)  # slant → ground
    assert abs(np.mean(east) - 20.0) < 0.05


def test_bad_rates_are_rejected() -> None:
    with pytest.raises(ValueError, match="miss_rate"):
        oracle(miss_rate=1.5)
