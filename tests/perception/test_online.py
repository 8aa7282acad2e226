"""Online detection plumbing (window, stride, tile ↔ waterfall mapping) with a stub detector."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeinspect.config.scenario import SideScan
from pipeinspect.geo import LocalFrame
from pipeinspect.perception.boxes import Box
from pipeinspect.perception.history import StateHistory
from pipeinspect.perception.online import OnlineDetector
from pipeinspect.sensors.sidescan import Ping
from pipeinspect.vehicle.state import VehicleState

N = 400
SPEC = SideScan(range=40.0, samples_per_side=N)


class StubDetector:
    """Reports one box per tile where the tile is brightest (column-wise), and records its inputs."""

    input_size = (64, 64)

    def __init__(self) -> None:
        self.calls: list[list[np.ndarray]] = []

    def detect(self, tile: np.ndarray) -> list[Box]:
        return self.detect_batch([tile])[0]

    def detect_batch(self, tiles: list[np.ndarray]) -> list[list[Box]]:
        self.calls.append(tiles)
        out = []
        for t in tiles:
            col = int(np.argmax(t.mean(axis=0)))
            out.append([Box(col, 16.0, col + 1, 48.0, 0.9)] if t.max() > 100 else [])
        return out


def make_ping(k: int, bright_sample: int) -> tuple[Ping, VehicleState]:
    est = VehicleState(t=0.1 * k, north=0.15 * k, east=0.0, altitude=6.0, psi=0.0)
    port = np.full(N, 0.2, np.float32)
    star = np.full(N, 0.2, np.float32)
    star[bright_sample : bright_sample + 6] = 0.9
    return Ping(est.t, port, star, SPEC.range, N, est, est), est


def test_window_stride_and_georeferencing() -> None:
    hist = StateHistory(1000)
    stub = StubDetector()
    online = OnlineDetector(stub, SPEC, LocalFrame(41.18, -8.7), hist, window_pings=128, stride_pings=16)
    dets = []
    for k in range(160):
        ping, est = make_ping(k, 100)  # samples 100..105 → slant 10.0-10.6 m
        hist.add(est)
        online.add_ping(ping)
        got = online.poll()
        if k < 127:
            assert got == []
        dets.extend(got)
    assert len(stub.calls) == 3  # at 128, 144, 160 pings
    assert all(t.shape == (64, 64) and t.dtype == np.uint8 for call in stub.calls for t in call)
    assert {d.side for d in dets} == {"starboard"}
    d = dets[-1]
    # tile column c ↔ sample c·N/64; box rows 16..48 of 64 → window rows 32..96 → centre row 64
    assert d.ping_index == 160 - 128 + 64
    assert d.t == pytest.approx(0.1 * d.ping_index)
    assert 10.0 <= d.slant_range <= 10.7
    assert d.north == pytest.approx(0.15 * d.ping_index)
    assert d.east == pytest.approx(math.sqrt(d.slant_range**2 - 36.0))


def test_rejects_mismatched_pings() -> None:
    online = OnlineDetector(StubDetector(), SPEC, LocalFrame(0.0, 0.0), StateHistory(10))
    ping, _ = make_ping(0, 10)
    ping.port = ping.port[:-1]
    with pytest.raises(ValueError, match="samples per side"):
        online.add_ping(ping)


class AngledStub(StubDetector):
    """One box per tile with a fixed streak direction (tile pixels)."""

    def __init__(self, angle: float) -> None:
        super().__init__()
        self.angle = angle

    def detect_batch(self, tiles: list[np.ndarray]) -> list[list[Box]]:
        return [[Box(20.0, 16.0, 30.0, 48.0, 0.9, self.angle)] for _ in tiles]


@pytest.mark.parametrize(("tile_angle", "expected_deg"), [(math.pi / 2, 0.0), (0.0, 90.0)])
def test_streak_direction_becomes_the_pipe_bearing(tile_angle: float, expected_deg: float) -> None:
    # heading north: a streak along the rows is a pipe along the track (bearing 0), a streak
    # across the range is a pipe at 90° (east–west), on either side
    hist = StateHistory(1000)
    online = OnlineDetector(AngledStub(tile_angle), SPEC, LocalFrame(41.18, -8.7), hist, window_pings=128, stride_pings=16)
    dets = []
    for k in range(130):
        ping, est = make_ping(k, 100)
        hist.add(est)
        online.add_ping(ping)
        dets.extend(online.poll())
    assert {d.side for d in dets} == {"port", "starboard"}
    for d in dets:
        assert d.pipe_bearing is not None
        err = math.degrees((d.pipe_bearing - math.radians(expected_deg)) % math.pi)
        assert min(err, 180.0 - err) < 1e-6


def test_oblique_streak_bearing_follows_the_metres_per_pixel() -> None:
    # a 45° streak in a tile whose pixel is 0.625 m across (slant, far from the nadir) and
    # 0.3 m along (128 pings × 0.15 m over 64 rows): the pipe runs atan2(0.625·stretch, 0.3) off the track
    hist = StateHistory(1000)
    online = OnlineDetector(AngledStub(math.pi / 4), SPEC, LocalFrame(41.18, -8.7), hist, window_pings=128, stride_pings=16)
    dets = []
    for k in range(130):
        ping, est = make_ping(k, 100)
        hist.add(est)
        online.add_ping(ping)
        dets.extend(online.poll())
    d = next(d for d in dets if d.side == "starboard")
    stretch = d.slant_range / d.ground_range
    expected = math.atan2(0.625 * stretch, 0.15 * 128 / 64)
    assert d.pipe_bearing == pytest.approx(expected, abs=0.02)
    p = next(d for d in dets if d.side == "port")  # port: the same streak leans the other way
    assert p.pipe_bearing == pytest.approx(math.pi - expected, abs=0.02)


def test_a_window_as_tall_as_the_tile_makes_each_pings_row_once_and_the_same_tiles() -> None:
    """With as many pings in the window as the tile has rows, each ping's tile row is made once
    (not once per window it falls in); the tiles must be exactly those of resampling each window."""
    from pipeinspect.perception.tiles import make_tile

    rng = np.random.default_rng(4)
    stub = StubDetector()
    hist = StateHistory(1000)
    online = OnlineDetector(stub, SPEC, LocalFrame(41.18, -8.7), hist, window_pings=64, stride_pings=7)
    assert online._tile_rows is not None
    pings = []
    for k in range(300):
        est = VehicleState(t=0.1 * k, north=0.15 * k, east=0.0, altitude=6.0, psi=0.0)
        port, star = rng.random(N, dtype=np.float32), rng.random(N, dtype=np.float32) ** 3
        pings.append((port, star))
        hist.add(est)
        online.add_ping(Ping(est.t, port, star, SPEC.range, N, est, est))
        if rng.random() < 0.3 or k == 63:  # polled at irregular times, as a mission's blocks arrive
            before = len(stub.calls)
            online.poll()
            if len(stub.calls) > before:
                window = pings[max(0, k + 1 - 64): k + 1]
                for side, tile in enumerate(stub.calls[-1]):
                    want = make_tile(np.stack([p[side] for p in window]), (64, 64))
                    assert np.array_equal(tile, want), (k, side)
    assert len(stub.calls) > 20
