import math

import numpy as np

from pipeinspect.guidance import Goto, ManeuverStatus, Rows, StationKeeping, ZUnits, rows_waypoints
from pipeinspect.sim import Simulator
from tests.conftest import make_scenario


def rad_latlon(sim: Simulator, n: float, e: float) -> tuple[float, float]:
    lat, lon = sim.frame.latlon(n, e)
    return math.radians(lat), math.radians(lon)


def fly(sim: Simulator, maneuver, limit: float) -> None:
    sim.execute(maneuver)
    while sim.maneuver_running and sim.time < limit:
        sim.step()


def test_goto_arrives_within_radius_at_depth():
    # a perfect navigation (GPS too: the dive from the surface takes fixes that are metres off)
    sim = Simulator(make_scenario(vehicle={"navigation": {"drift_fraction": 0.0, "random_walk": 0.0, "gps_sigma": 0.0}}))
    sim.reset(3)
    fly(sim, Goto(*rad_latlon(sim, 300.0, 200.0), z=10.0, z_units=ZUnits.DEPTH, speed=1.5), 1000.0)
    assert sim.executor.status is ManeuverStatus.DONE
    assert math.hypot(sim.truth.north - 300.0, sim.truth.east - 200.0) < 4.0
    assert abs(sim.truth.depth - 10.0) < 0.5


def test_goto_in_altitude_mode_follows_the_slope():
    sc = make_scenario(seabed={"kind": "slope", "depth": 30.0, "slope_north": 0.02},
                       vehicle={"navigation": {"drift_fraction": 0.0, "random_walk": 0.0}})
    sim = Simulator(sc)
    sim.reset(1)
    fly(sim, Goto(*rad_latlon(sim, 400.0, 0.0), z=5.0, z_units=ZUnits.ALTITUDE), 1000.0)
    assert sim.executor.status is ManeuverStatus.DONE
    assert abs(sim.truth.altitude - 5.0) < 0.5
    assert abs(sim.truth.depth - (30.0 + 0.02 * sim.truth.north - 5.0)) < 0.5


def test_rows_flies_the_lawnmower_its_fields_describe():
    sim = Simulator(make_scenario(vehicle={"navigation": {"drift_fraction": 0.0, "random_walk": 0.0}}))
    sim.reset(2)
    bearing = math.radians(30.0)
    m = Rows(*rad_latlon(sim, 0.0, 0.0), bearing=bearing, width=100.0, length=200.0, hstep=25.0,
             z=5.0, z_units=ZUnits.DEPTH, flags=Rows.FLG_CURVE_RIGHT)
    wps = np.array(rows_waypoints(m, sim.frame))
    assert len(wps) == 2 * 5  # 100 m / 25 m → 5 rows, two ends each
    along = np.array([math.cos(bearing), math.sin(bearing)])
    right = np.array([-math.sin(bearing), math.cos(bearing)])
    for row in range(5):
        a, b = wps[2 * row], wps[2 * row + 1]
        assert abs(abs((b - a) @ along) - 200.0) < 1e-6 + (0 if row == 0 else 0)
        assert abs(a @ right - 25.0 * row) < 1e-6 and abs(b @ right - 25.0 * row) < 1e-6
    track = []
    sim.execute(m)
    while sim.maneuver_running and sim.time < 3000.0:
        sim.step()
        if sim.steps % 10 == 0:
            track.append((sim.truth.north, sim.truth.east))
    assert sim.executor.status is ManeuverStatus.DONE
    pts = np.array(track)
    cross = pts @ right
    # The vehicle spends its time on the row lines, 25 m apart, and reaches both ends.
    on_rows = np.min(np.abs(cross[:, None] - 25.0 * np.arange(5)[None, :]), axis=1) < 3.0
    assert on_rows.mean() > 0.8
    assert (pts @ along).max() > 195.0 and cross.max() > 97.0


def test_station_keeping_holds_radius_under_current():
    sc = make_scenario(current={"north": 0.2, "east": -0.1},
                       vehicle={"navigation": {"drift_fraction": 0.0, "random_walk": 0.0, "gps_sigma": 0.0}})
    sim = Simulator(sc)
    sim.reset(4)
    sim.execute(StationKeeping(*rad_latlon(sim, 20.0, 20.0), z=0.0, radius=15.0, duration=0.0))
    dists = []
    while sim.time < 900.0:
        sim.step()
        if sim.time > 120.0:
            dists.append(math.hypot(sim.truth.north - 20.0, sim.truth.east - 20.0))
    assert max(dists) <= 15.0
    assert sim.maneuver_running  # duration 0: until stopped


def test_navigation_error_grows_submerged_and_collapses_at_surface():
    sim = Simulator(make_scenario(vehicle={"navigation": {"drift_fraction": 0.01, "gps_sigma": 0.5}}))
    sim.reset(5)
    fly(sim, Goto(*rad_latlon(sim, 1500.0, 0.0), z=10.0), 2000.0)
    submerged_error = sim.navigation.error
    assert submerged_error > 8.0  # ~1 % of 1.5 km
    fly(sim, Goto(*rad_latlon(sim, 1500.0, 50.0), z=0.0), sim.time + 300.0)
    sim.advance(20.0)
    assert sim.truth.depth < 0.5
    assert sim.navigation.error < 3.0


def test_battery_drains_as_modelled_and_low_threshold_fires():
    sc = make_scenario(vehicle={"battery": {"capacity_wh": 100.0, "hotel_w": 20.0, "propulsion_w_per_ms3": 10.0,
                                            "low_percent": 50.0}})
    sim = Simulator(sc)
    sim.reset(6)
    sim.execute(Goto(*rad_latlon(sim, 5000.0, 0.0), z=5.0, speed=1.5))
    sim.advance(600.0)
    expected = sum(20.0 + 10.0 * u**3 for u in [sim.truth.u]) * 600.0 / 3600.0  # steady-state estimate
    assert abs(sim.battery.used_wh - expected) / expected < 0.05
    assert not sim.battery.low
    while not sim.battery.low and sim.time < 7200.0:
        sim.step()
    assert sim.battery.low and abs(sim.battery.percent - 50.0) < 0.1


def test_battery_drop_fault_applies_at_its_time():
    sim = Simulator(make_scenario(faults=[{"kind": "battery_drop", "time": 30.0, "level": 12.0}]))
    sim.reset(0)
    sim.advance(29.0)
    assert sim.fuel_level() > 99.0
    sim.advance(2.0)
    assert abs(sim.fuel_level() - 12.0) < 0.1


def test_same_scenario_and_seed_give_identical_trajectories(default_scenario):
    def trace(seed: int) -> list[tuple[float, ...]]:
        sim = Simulator(default_scenario)
        sim.reset(seed)
        sim.execute(Goto(*rad_latlon(sim, 300.0, 100.0), z=8.0, z_units=ZUnits.ALTITUDE))
        out = []
        for _ in range(3000):
            sim.step()
            out.append((sim.truth.north, sim.truth.east, sim.estimate.north, sim.estimate.east, sim.battery.energy_wh))
        return out

    assert trace(7) == trace(7)
    assert trace(7) != trace(8)
