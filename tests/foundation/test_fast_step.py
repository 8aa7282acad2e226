"""``Simulator.step_fast`` (estimate in place, block-drawn normals) equals ``step`` bit for bit."""

from __future__ import annotations

import math

from pipeinspect.guidance import Goto, ZUnits
from pipeinspect.sim import Simulator
from pipeinspect.vehicle.state import VehicleState
from tests.conftest import make_scenario


def _fly(fast: bool) -> list[tuple[VehicleState, VehicleState, float]]:
    """Dive, run, surface (GPS fixes) and dive again, with a navigation jump and a battery drop."""
    sc = make_scenario(faults=[{"kind": "navigation_jump", "time": 40.0, "offset": [2.0, -1.0]},
                               {"kind": "battery_drop", "time": 90.0, "level": 50.0}])
    sim = Simulator(sc)
    sim.reset(7)
    out = []
    legs = [(200.0, 0.0, 10.0), (250.0, 60.0, 0.0), (300.0, 150.0, 8.0)]
    for n, e, depth in legs:
        lat, lon = sim.frame.latlon(n, e)
        sim.execute(Goto(math.radians(lat), math.radians(lon), depth, ZUnits.DEPTH, 1.5))
        for _ in range(700):
            sim.step_fast() if fast else sim.step()
            out.append((sim.truth.copy(), sim.estimate.copy(), sim.battery.percent))
    return out


def test_step_fast_matches_step_bit_for_bit():
    ref, fast = _fly(False), _fly(True)
    depths = [t.depth for t, _, _ in ref]
    assert max(depths) > 5.0 and min(depths[800:1400]) < 0.5  # it dived and surfaced between dives
    assert fast == ref


def test_grid_depth_at_is_the_interpolators_value_bit_for_bit(tmp_path):
    """The per-step scalar lookup on a gridded seabed gives what the vectorised one gives
    (scipy's bilinear interpolation, the edge value outside the grid), to the last bit."""
    import numpy as np

    from pipeinspect.config.scenario import Seabed
    from pipeinspect.world.bathymetry import Bathymetry

    rng = np.random.default_rng(3)
    north = np.cumsum(rng.uniform(5.0, 40.0, 30)) - 300.0  # uneven spacing
    east = np.cumsum(rng.uniform(5.0, 40.0, 25)) - 200.0
    depth = rng.uniform(10.0, 80.0, (30, 25))
    np.savez(tmp_path / "grid.npz", north=north, east=east, depth=depth)
    bathy = Bathymetry(Seabed(kind="grid", grid_file=str(tmp_path / "grid.npz")))
    pts = [(float(n), float(e)) for n, e in zip(rng.uniform(north[0] - 80, north[-1] + 80, 3000),
                                                rng.uniform(east[0] - 80, east[-1] + 80, 3000), strict=True)]
    pts += [(float(n), float(e)) for n in (north[0], north[7], north[-1]) for e in (east[0], east[11], east[-1])]
    vector = bathy.depth(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    scalar = [bathy.depth_at(n, e) for n, e in pts]
    assert scalar == vector.tolist()
    assert min(scalar) >= depth.min() and max(scalar) <= depth.max()  # no extrapolation past the edges
