"""The tracker with detections that say which way the pipe runs (pure logic, scripted detections)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pipeinspect.config.scenario import Mission
from pipeinspect.mission.tracker import MAX_RETURNS, PipeTracker


@dataclass(frozen=True)
class Det:
    t: float
    north: float
    east: float
    pipe_bearing: float | None = None
    score: float = 1.0
    lat: float = 0.0
    lon: float = 0.0


def test_two_agreeing_detections_of_one_crossing_confirm() -> None:
    """A pipe running north seen once on each side of a track crossing it at 90°."""
    tr = PipeTracker(Mission())
    assert not tr.add(Det(10.0, 0.0, -30.0 + 30.0, 0.02), 10.0)  # port side of the crossing
    assert tr.add(Det(10.0, 35.0, 0.3, math.pi - 0.03), 10.0)  # starboard: same line, same axis
    assert tr.frontier is not None and tr.direction is not None
    assert abs(tr.direction[1]) < 0.1  # the pipe's axis (north-south), not the track's


def test_lone_or_inconsistent_detections_do_not_confirm() -> None:
    tr = PipeTracker(Mission())
    assert not tr.add(Det(1.0, 0.0, 0.0, 0.0), 1.0)  # a lone detection
    assert not tr.add(Det(2.0, 30.0, 0.0, math.radians(60.0)), 2.0)  # on the line, direction disagrees
    assert not tr.add(Det(3.0, 30.0, 12.0, 0.0), 3.0)  # direction agrees, off the line
    assert not tr.add(Det(4.0, 1.0, 0.2, 0.02), 4.0)  # a second hit on the same spot (a rock)
    assert tr.frontier is None


def test_without_bearing_the_collinear_rule_still_confirms() -> None:
    tr = PipeTracker(Mission())
    results = [tr.add(Det(float(k), 0.0, 3.0 * k), float(k)) for k in range(4)]
    assert results == [False, False, False, True]


def test_a_search_accepts_a_continuation_at_90_degrees_and_turns() -> None:
    tr = PipeTracker(Mission())
    for k in range(20):  # tracked east along north = 0
        tr.add(Det(float(k), 0.0, 4.0 * k, math.pi / 2), float(k))
    tr.start_tracking(-18.0, 40.0, math.pi / 2)
    assert tr.direction is not None and tr.direction[1] > 0.9
    tr.surveying = False  # the local search, not the survey
    frontier = tr.frontier
    assert frontier is not None
    now = 100.0  # lost; the search finds the pipe running north from near the last detection
    assert not tr.add(Det(now, 30.0, 78.0, 0.0), now, searching=True)
    assert tr.add(Det(now + 2, 60.0, 77.0, 0.01), now + 2, searching=True)
    assert tr.direction is not None and tr.direction[0] > 0.9  # now tracking north
    assert tr.frontier is not None and math.dist(tr.frontier, (30.0, 78.0)) < 1.0
    # The part already tracked never counts as the continuation.
    assert not tr.add(Det(now + 3, 0.5, 40.0, math.pi / 2), now + 3, searching=True)


def test_a_resighting_behind_the_frontier_on_the_same_line_keeps_the_travel_sense() -> None:
    """On the pass back the pipe is picked up ahead, lost while the vehicle turns to it, and seen
    again on its own line *behind* the new frontier (m_bend80, seed 3): the track goes on from
    the frontier the same way — before, "away from where it was lost" turned it round, the
    stretch was tracked twice, an end declared at the bend and the last leg never flown."""
    tr = PipeTracker(Mission())
    for k in range(36):  # a pipe along east = 0, tracked north from 300 to 440
        tr.add(Det(float(k), 300.0 + 4.0 * k, 0.0, 0.0), float(k))
        if tr.frontier is not None and tr.side == 0.0:
            tr.start_tracking(300.0, 20.0, 0.0)
    tr.reverse(100.0)  # the first end: back south on a new pass
    assert tr.direction is not None and tr.direction[0] < -0.9
    tr.add(Det(200.0, 340.0, 0.2, math.pi), 200.0, searching=True)  # picked up again further south
    assert tr.add(Det(201.0, 352.0, -0.2, 0.01), 201.0, searching=True)
    frontier = tr.frontier
    assert frontier is not None and tr.direction[0] < -0.9
    now = 260.0  # lost again; the search sees the pipe 25-35 m behind that frontier
    tr.add(Det(now, frontier[0] + 35.0, 0.3, 0.02), now, searching=True)
    assert tr.add(Det(now + 1, frontier[0] + 25.0, -0.2, math.pi - 0.01), now + 1, searching=True)
    assert tr.direction is not None and tr.direction[0] < -0.9  # still south
    assert tr.frontier == frontier  # nothing new beyond it: resume from where it was lost


def test_a_resighting_past_a_gap_on_the_same_line_resumes_at_its_first_detection() -> None:
    tr = PipeTracker(Mission())
    for k in range(20):  # tracked north along east = 0 up to north = 76
        tr.add(Det(float(k), 4.0 * k, 0.0, 0.0), float(k))
        if tr.frontier is not None and tr.side == 0.0:
            tr.start_tracking(0.0, 20.0, 0.0)
    now = 200.0  # a buried stretch; the pipe reappears 40-60 m further on
    tr.add(Det(now, 136.0, 0.5, 0.01), now, searching=True)
    assert tr.add(Det(now + 1, 116.0, -0.3, -0.02), now + 1, searching=True)
    assert tr.direction is not None and tr.direction[0] > 0.9
    assert tr.frontier is not None and math.dist(tr.frontier, (116.0, -0.3)) < 1e-6


def test_a_search_does_not_take_a_line_far_from_where_the_pipe_was_lost() -> None:
    """grid_canyon, detector: a canyon wall seen 65 m beside the lost end, running across the
    pipe's line, confirmed as the continuation and started a phantom track through the canyon
    (imaged 0.04). A continuation's line passes near the frontier; that one does not."""
    tr = PipeTracker(Mission())
    for k in range(20):  # tracked east along north = 0
        tr.add(Det(float(k), 0.0, 4.0 * k, math.pi / 2), float(k))
    tr.start_tracking(-18.0, 40.0, math.pi / 2)
    tr.surveying = False  # the local search, not the survey
    frontier = tr.frontier
    now = 100.0  # lost; the search sees a line running north 65 m beside the end
    assert not tr.add(Det(now, 20.0, 76.0 + 65.0, 0.0), now, searching=True)
    assert not tr.add(Det(now + 2, 45.0, 76.5 + 65.0, 0.02), now + 2, searching=True)
    assert tr.frontier == frontier and tr.direction is not None and tr.direction[1] > 0.9


def test_hits_circling_one_spot_and_a_stray_do_not_make_a_line() -> None:
    """Five hits on one spot of a pipe running 23° (a search ring passing over it) and one
    return 55 m away: an SVD line always fits two clusters, but the detections' own directions
    say the stray lies 25 m off their line (m_default_current06 with the detector: the frontier
    jumped onto the stray and the track ended at the bend, imaged 0.50)."""
    tr = PipeTracker(Mission())
    b = math.radians(23.0)
    spot = [(562.2, -37.9), (562.1, -38.0), (562.1, -38.1), (561.4, -37.8), (563.4, -37.1)]
    for k, (n, e) in enumerate(spot):
        assert not tr.add(Det(760.0 + 0.1 * k, n, e, b + math.radians(k - 2)), 760.0 + 0.1 * k)
    assert not tr.add(Det(762.9, 529.4, -81.0, math.radians(38.0)), 762.9)
    assert tr.frontier is None
    # the same spot and a detection on the pipe's line 50 m down it do confirm
    assert tr.add(Det(763.5, 562.1 - 50.0 * math.cos(b), -38.0 - 50.0 * math.sin(b), b), 763.5)


@dataclass(frozen=True)
class TurningDet(Det):
    yaw_rate: float = 0.0


def test_a_search_rings_positions_leave_the_route_to_straight_runs() -> None:
    """Detections made turning at 8-12°/s lie metres off the pipe (a ping-time error × yaw × range):
    where the tracking's straight run saw the pipe nearby they do not shape the route; where
    nothing else saw it they still do."""
    tr = PipeTracker(Mission())
    ring_rate = math.radians(10.0)
    for k in range(16):  # a straight run east along north = 0 …
        tr.add(TurningDet(float(k), 0.0, 3.0 * k, math.pi / 2), float(k))
    for k in range(3):  # … a ring's hits 5 m off it, ahead …
        tr.add(TurningDet(16.0 + k, 5.0, 48.0 + 2.0 * k, math.pi / 2, yaw_rate=ring_rate), 16.0 + k)
    for k in range(16, 31):  # … the straight run over the same stretch and on …
        tr.add(TurningDet(float(k) + 3.0, 0.0, 3.0 * k + 6.0, math.pi / 2), float(k) + 3.0)
    for k in range(4):  # … and a ring's hits beyond it, where nothing else saw the pipe
        tr.add(TurningDet(40.0 + k, 0.5, 115.0 + 3.0 * k, math.pi / 2, yaw_rate=ring_rate), 40.0 + k)
    turning = [p for p in tr.positions if p.turning]
    assert len(turning) == 7 and all(p.fresh for p in turning)
    route = tr.pipe_positions()
    assert all(abs(n) < 1.0 for n, _ in route)  # the ring's positions 5 m off are out …
    assert sum(1 for _, e in route if e >= 115.0) == 4  # … the ones beyond the straight run stay


def test_on_the_passs_last_allowed_return_a_sighting_no_longer_resumes_the_tracking() -> None:
    """bend_70_left at 3 % drift: each return to the last known position met the pipe's end
    "further on" in the drifted frame, tracking resumed, lost it, returned again, for 8 h. From the
    pass's MAX_RETURNS-th return on, the return is flown to its end; the next pass starts afresh."""
    tr = PipeTracker(Mission())
    for k in range(30):  # tracked north along east = 0, to its end at north 116
        tr.add(Det(float(k), 4.0 * k, 0.0, 0.0), float(k))
        if tr.frontier is not None and tr.side == 0.0:
            tr.start_tracking(0.0, 20.0, 0.0)
    tr.surveying = False
    beyond = (140.0, 0.5)  # the end seen again 24 m on: new pipe, as far as positions tell
    for _ in range(MAX_RETURNS - 1):
        tr.returns += 1
        assert tr._is_fresh(*beyond, searching=True)
    tr.returns += 1
    assert not tr._is_fresh(*beyond, searching=True)
    assert tr._is_fresh(*beyond, searching=False)  # (while tracking, progress is progress)
    tr.reverse(500.0)
    assert tr.returns == 0
