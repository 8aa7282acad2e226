"""Known-answer georeferencing: column → side/slant, row → ping time → past estimated state → lat/lon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeinspect.geo import LocalFrame
from pipeinspect.perception.georef import WaterfallMeta, column_to_side, georeference, ground_range
from pipeinspect.perception.history import StateHistory
from pipeinspect.vehicle.state import VehicleState

FRAME = LocalFrame(41.18, -8.70)
N, RANGE = 500, 50.0  # 0.1 m per sample


def straight_history(psi: float, altitude: float = 6.0) -> StateHistory:
    """1 m/s along ``psi`` from (100, 200), states every second t = 0..20."""
    h = StateHistory(100)
    for t in range(21):
        h.add(VehicleState(t=float(t), north=100.0 + t * math.cos(psi), east=200.0 + t * math.sin(psi),
                           altitude=altitude, psi=psi))
    return h


META = WaterfallMeta([float(t) for t in range(21)], RANGE, N, first_index=40)


@pytest.mark.parametrize(
    ("heading_deg", "side", "expected_dn", "expected_de"),
    [
        (0.0, "starboard", 0.0, 8.0),
        (0.0, "port", 0.0, -8.0),
        (90.0, "starboard", -8.0, 0.0),
        (90.0, "port", 8.0, 0.0),
        (180.0, "starboard", 0.0, -8.0),
        (180.0, "port", 0.0, 8.0),
        (-45.0, "starboard", 8.0 / math.sqrt(2), 8.0 / math.sqrt(2)),
        (-45.0, "port", -8.0 / math.sqrt(2), -8.0 / math.sqrt(2)),
    ],
)
def test_known_answer_both_sides_several_headings(heading_deg: float, side: str, expected_dn: float, expected_de: float) -> None:
    psi = math.radians(heading_deg)
    hist = straight_history(psi)
    # slant 10 m = 100 samples from nadir; altitude 6 → ground range 8 (6-8-10 triangle)
    col = N + 100.0 if side == "starboard" else N - 100.0
    det = georeference(col, 3.5, side, META, hist, FRAME)  # type: ignore[arg-type]
    assert det.side == side
    assert det.t == 3.0 and det.ping_index == 43
    assert det.slant_range == pytest.approx(10.0, abs=1e-12)
    assert det.ground_range == pytest.approx(8.0, abs=1e-12)
    vn, ve = 100.0 + 3.0 * math.cos(psi), 200.0 + 3.0 * math.sin(psi)
    assert det.north == pytest.approx(vn + expected_dn, abs=1e-9)
    assert det.east == pytest.approx(ve + expected_de, abs=1e-9)
    lat, lon = FRAME.latlon(det.north, det.east)
    assert det.lat == pytest.approx(lat, abs=1e-10) and det.lon == pytest.approx(lon, abs=1e-10)


def test_exact_latlon_for_starboard_heading_north() -> None:
    det = georeference(N + 100.0, 0.5, None, META, straight_history(0.0), FRAME)
    assert (det.north, det.east) == pytest.approx((100.0, 208.0), abs=1e-12)
    assert det.lat == pytest.approx(41.1809004036, abs=1e-9)
    assert det.lon == pytest.approx(-8.6975209980, abs=1e-9)


def test_pipe_radius_reduces_the_height() -> None:
    # altitude 6, pipe axis 1 m above the seabed → 5-12-13 triangle
    det = georeference(N + 130.0, 2.0, "starboard", META, straight_history(0.0), FRAME, pipe_radius=1.0)
    assert det.ground_range == pytest.approx(12.0, abs=1e-12)
    assert det.east == pytest.approx(212.0, abs=1e-9)


def test_uses_the_state_at_the_ping_time_not_the_latest() -> None:
    hist = straight_history(0.0)
    early = georeference(N + 100.0, 2.2, "starboard", META, hist, FRAME)
    late = georeference(N + 100.0, 15.9, "starboard", META, hist, FRAME)
    assert early.north == pytest.approx(102.0) and late.north == pytest.approx(115.0)


def test_accepts_the_pings_themselves() -> None:
    from pipeinspect.sensors.sidescan import Ping

    hist = straight_history(0.0)
    pings = [Ping(float(t), np.zeros(N, np.float32), np.zeros(N, np.float32), RANGE, N, VehicleState(), None)
             for t in range(21)]
    det = georeference(N - 100.0, 7.2, None, pings, hist, FRAME)
    assert det.side == "port" and det.t == 7.0
    assert (det.north, det.east) == pytest.approx((107.0, 192.0), abs=1e-9)


def test_column_mapping_and_errors() -> None:
    assert column_to_side(N - 0.5, N) == ("port", 0.5)  # centre of the nearest port sample
    assert column_to_side(N + 0.5, N) == ("starboard", 0.5)
    with pytest.raises(ValueError, match="starboard side, not port"):
        georeference(N + 10.0, 1.0, "port", META, straight_history(0.0), FRAME)
    with pytest.raises(ValueError, match="outside"):
        column_to_side(2 * N + 1.0, N)
    assert ground_range(3.0, 6.0) == 0.0  # inside the nadir: no negative root


def test_history_interpolates_angles_on_the_short_arc() -> None:
    h = StateHistory(10)
    h.add(VehicleState(t=0.0, north=0.0, psi=math.radians(350.0), altitude=5.0))
    h.add(VehicleState(t=2.0, north=4.0, psi=math.radians(10.0), altitude=7.0))
    s = h.at(1.0)
    assert s.north == pytest.approx(2.0) and s.altitude == pytest.approx(6.0)
    assert math.degrees(s.psi) == pytest.approx(0.0, abs=1e-9)
    assert math.degrees(h.at(1.5).psi) == pytest.approx(5.0, abs=1e-9)
    assert h.at(-5.0).north == 0.0 and h.at(9.0).north == 4.0  # clamped at the ends
    with pytest.raises(ValueError, match="before the last"):
        h.add(VehicleState(t=1.0))


def test_history_keeps_only_maxlen() -> None:
    h = StateHistory(5)
    for t in range(50):
        h.add(VehicleState(t=float(t), north=float(t)))
    assert h.span == (45.0, 49.0)
    assert h.at(10.0).north == 45.0
    with pytest.raises(LookupError):
        StateHistory(3).at(0.0)


def test_axis_bearing_and_box_scaling_of_the_angle() -> None:
    from pipeinspect.perception.boxes import Box
    from pipeinspect.perception.georef import axis_bearing

    # along the rows: parallel to the track whatever the heading
    assert axis_bearing(math.pi / 2, "starboard", 30.0, 6.0, 0.1, 0.15, 0.3) == pytest.approx(0.3)
    # across the samples: perpendicular to the track
    assert axis_bearing(0.0, "port", 30.0, 6.0, 0.1, 0.15, 0.0) == pytest.approx(math.pi / 2)
    # 1 sample = 0.1 m slant = 0.1·30/√(900−36) m ground, 1 row = 0.15 m: starboard leans right of the heading
    g = 0.1 * 30.0 / math.sqrt(900.0 - 36.0)
    assert axis_bearing(math.pi / 4, "starboard", 30.0, 6.0, 0.1, 0.15, 0.0) == pytest.approx(math.atan2(g, 0.15))
    b = Box(0.0, 0.0, 10.0, 10.0, 0.9, math.pi / 4).scaled(2.0, 1.0)
    assert b.angle == pytest.approx(math.atan2(1.0, 2.0))
    assert Box(0.0, 0.0, 1.0, 1.0).scaled(2.0, 2.0).angle is None


def _streak_in_a_turn(r: float, side: str, pipe_bearing: float, dt: float = 0.1, u: float = 1.5, h: float = 8.0,
                      sample_size: float = 0.1) -> tuple[float, float, float]:
    """A vehicle turning at ``r`` rad/s over a straight pipe: the streak's angle in (sample, row)
    coordinates where the beam meets the pipe, that slant, and the heading there."""
    sign = 1.0 if side == "starboard" else -1.0
    radius = u / r if r else math.inf
    # the pipe passes 20 m abeam of the vehicle at t = 0 (heading north), at pipe_bearing
    p0 = (0.0, sign * 20.0)
    d = (math.cos(pipe_bearing), math.sin(pipe_bearing))

    def pose(t: float) -> tuple[float, float, float]:
        if r == 0.0:
            return u * t, 0.0, 0.0
        psi = r * t
        return radius * math.sin(psi), radius * (1.0 - math.cos(psi)), psi

    def sample(t: float) -> float:
        n, e, psi = pose(t)
        beam = (-math.sin(psi) * sign, math.cos(psi) * sign)  # the beam, abeam on that side
        # n + g·beam = p0 + s·d  →  solve for g
        det = beam[0] * -d[1] - beam[1] * -d[0]
        g = ((p0[0] - n) * -d[1] - (p0[1] - e) * -d[0]) / det
        return math.hypot(g, h) / sample_size

    ds = (sample(dt) - sample(-dt)) / 2.0  # samples per row
    return math.atan2(1.0, ds), sample(0.0) * sample_size, pose(0.0)[2]


@pytest.mark.parametrize("side", ["port", "starboard"])
@pytest.mark.parametrize("pipe_deg", [30.0, 75.0, 120.0])
def test_axis_bearing_in_a_turn(side: str, pipe_deg: float) -> None:
    """A search ring turns at up to 12 deg/s: 20 m abeam the swath moves up to 4 m/s along, against
    1.5 m/s of the vehicle. Ignoring the turn gave directions tens of degrees off (a re-sighting at
    a wrong bearing sent the tracking of bend_30 back the way it came)."""
    from pipeinspect.perception.georef import axis_bearing

    r, dt, u = math.radians(2.0 if side == "starboard" else 6.0), 0.1, 1.5  # inside the turn: 43 m radius
    angle, slant, psi = _streak_in_a_turn(r, side, math.radians(pipe_deg), dt, u)
    got = axis_bearing(angle, side, slant, 8.0, 0.1, u * dt, psi, r * dt)  # type: ignore[arg-type]
    assert got is not None
    err = (got - math.radians(pipe_deg)) % math.pi
    assert math.degrees(min(err, math.pi - err)) < 2.0
    # straight: the same construction, no yaw
    angle0, slant0, _ = _streak_in_a_turn(0.0, side, math.radians(pipe_deg), dt, u)
    got0 = axis_bearing(angle0, side, slant0, 8.0, 0.1, u * dt, 0.0)  # type: ignore[arg-type]
    assert got0 is not None and abs(math.degrees(got0) - pipe_deg) < 1.0


def test_axis_bearing_gives_none_where_the_swath_stands_still() -> None:
    from pipeinspect.perception.georef import axis_bearing

    # starboard, at the turn's centre (g·yaw_per_row = m_per_row): the footprint does not move
    g = math.sqrt(30.0**2 - 8.0**2)
    assert axis_bearing(1.0, "starboard", 30.0, 8.0, 0.1, 0.15, 0.0, 0.15 / g) is None
    assert axis_bearing(1.0, "port", 30.0, 8.0, 0.1, 0.15, 0.0, 0.15 / g) is not None
