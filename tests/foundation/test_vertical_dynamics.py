"""The built-in LAUV holds depth through pitch, as DUNE's LAUV does."""

from __future__ import annotations

import math

import pytest

from pipeinspect.vehicle.dynamics import LauvDynamics, VehicleCommand
from pipeinspect.vehicle.state import VehicleState
from tests.conftest import make_scenario


def climb(u: float, seconds: float = 30.0) -> tuple[float, float]:
    """From 25 m towards the surface at speed ``u``: (steady climb rate m/s, max |pitch| deg)."""
    dyn = LauvDynamics(make_scenario().vehicle, (0.0, 0.0))
    s = VehicleState(depth=25.0, u=u)
    cmd = VehicleCommand(0.0, u, 0.0)
    max_pitch = 0.0
    for _ in range(int(seconds / 0.1)):
        dyn.step(s, cmd, 40.0, 0.1)
        max_pitch = max(max_pitch, abs(math.degrees(s.theta)))
    return -s.w, max_pitch


def test_pitch_is_limited_and_nose_up_when_climbing() -> None:
    rate, pitch = climb(1.5)
    assert pitch == pytest.approx(15.0, abs=0.5)  # DUNE's Maximum Pitch Reference
    # DUNE's LAUV climbs along its pitch, no hull lift: u·sin(pitch), within max_vertical_speed.
    assert rate == pytest.approx(1.5 * math.sin(math.radians(15.0)), abs=0.01)
    assert rate == pytest.approx(make_scenario().vehicle.climb_rate(1.5), abs=0.01)


@pytest.mark.parametrize(("speed", "dune_rate"), [(1.5, 0.425), (1.0, 0.27)])
def test_climb_rate_is_dune_lauv_simulator(speed: float, dune_rate: float) -> None:
    # lauv-simulator-1 (DUNE f8080c0f7bfc), 0 -> 10 -> 0 m legs: dive / climb 0.42 / 0.43 m/s at
    # 1.5 m/s commanded (it flies 1.6-1.7), 0.25 / 0.29 at 1.0 m/s (docs/imc.md). Before the fit
    # the built-in climbed at 0.50 at both speeds (hull_lift 1, capped).
    rate, _ = climb(speed)
    assert rate == pytest.approx(dune_rate, rel=0.12)


def test_a_slow_vehicle_climbs_slowly() -> None:
    slow, _ = climb(0.5)
    fast, _ = climb(1.5)
    # u sin(15 deg) = 0.13 m/s at 0.5 m/s: the fins need flow to pitch the hull.
    assert slow == pytest.approx(0.5 * math.sin(math.radians(15.0)), abs=0.02)
    assert slow < 0.6 * fast


def test_hull_lift_and_the_vertical_speed_bound_still_apply() -> None:
    spec = make_scenario().vehicle.model_copy(update={"hull_lift": 1.0})
    dyn = LauvDynamics(spec, (0.0, 0.0))
    s = VehicleState(depth=25.0, u=1.5)
    for _ in range(300):
        dyn.step(s, VehicleCommand(0.0, 1.5, 0.0), 40.0, 0.1)
    assert -s.w == pytest.approx(spec.max_vertical_speed, abs=0.01) == spec.climb_rate(1.5)


def test_depth_is_reached_without_overshoot() -> None:
    dyn = LauvDynamics(make_scenario().vehicle, (0.0, 0.0))
    s = VehicleState(depth=0.0, u=1.5)
    deepest = 0.0
    for _ in range(1200):
        dyn.step(s, VehicleCommand(0.0, 1.5, 12.0), 40.0, 0.1)
        deepest = max(deepest, s.depth)
    assert s.depth == pytest.approx(12.0, abs=0.05) and deepest < 12.3
    assert abs(s.theta) < math.radians(0.5)  # level once there
