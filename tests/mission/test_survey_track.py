"""The pipe track the survey delivers: GPS fixes averaged, false alarms and re-measured positions
left out, a track without a pipe dropped, a sharp bend's vertex kept (pure logic on the tracker)."""

from __future__ import annotations

import math

import numpy as np

from pipeinspect.config.scenario import Mission
from pipeinspect.mission.tracker import PipeTracker, StoredPosition, _chain


def _stored(t: float, n: float, e: float, pass_index: int = 0) -> StoredPosition:
    return StoredPosition(t, n, e, 0.0, 0.0, 1.0, pass_index, True)


def test_a_fix_places_positions_by_the_mean_reading_not_the_last() -> None:
    """Positions stored on a pipe at north = 0; the fix's last GPS reading is 1.5 m off, the mean of
    the readings at the surface is right: the survey places them on the pipe."""
    tr = PipeTracker(Mission())
    tr.odometry = [(0.0, 0.0), (100.0, 100.0)]
    tr.positions = [_stored(float(t), 0.0, float(t)) for t in range(1, 100)]
    last_reading_error = (1.5, 0.0)
    tr.apply_fix(0.0, 100.0, jump=last_reading_error, frame_error=last_reading_error)
    placed = np.array([tr.surveyed(p) for p in tr.positions])
    # The navigation frame (what routes are planned in) moved with the last reading …
    assert tr.positions[-1].north > 1.4
    # … the survey's positions did not: each is corrected by its share of the frame errors.
    assert np.abs(placed[:, 0]).max() < 1e-9


def test_isolated_and_remeasured_positions_leave_the_track() -> None:
    tr = PipeTracker(Mission())
    tracking = [_stored(float(k), 0.0, 2.0 * k) for k in range(50)]  # a pipe along north = 0, east 0–98
    false_alarm = _stored(60.0, 50.0, 40.0)
    inspected = [StoredPosition(100.0 + k, 0.1, 2.0 * k, 0.0, 0.0, 1.0, 1, True, inspected=True) for k in range(25)]
    tr.positions = [*tracking, false_alarm, *inspected]
    track = tr.survey_result()
    assert false_alarm not in track
    assert all(p in track for p in inspected)
    kept_tracking = [p for p in track if not p.inspected]
    assert kept_tracking and min(p.east for p in kept_tracking) > 48.0  # only where the inspection saw nothing


def test_a_track_of_two_false_alarms_is_no_pipe_and_is_dropped() -> None:
    tr = PipeTracker(Mission())
    tr.positions = [_stored(1.0, 0.0, 0.0), _stored(2.0, 0.0, 5.0)]
    assert not tr.track_is_pipe()
    tr.drop_track()
    assert not any(p.fresh for p in tr.positions)
    assert tr.pipe_first_pass == 2 and tr.frontier is None
    tr.positions += [_stored(float(k), 100.0, 2.0 * k, tr.pass_index) for k in range(10, 30)]
    assert tr.track_is_pipe()


def test_the_vertex_of_a_sharp_bend_stays_on_the_route() -> None:
    """An 80° bend: one line through both legs' neighbours would call the corner clusters strays."""
    corner = np.array([250.0, 0.0])
    leg2 = np.array([math.cos(math.radians(-80.0)), math.sin(math.radians(-80.0))])
    pts = [(float(s), 0.0) for s in np.arange(0.0, 250.0, 1.0)]
    pts += [(float(corner[0] + s * leg2[0]), float(corner[1] + s * leg2[1])) for s in np.arange(1.0, 200.0, 1.0)]
    route = np.array(_chain(pts, 10.0))
    seg_a, seg_b = route[:-1], route[1:]
    d = seg_b - seg_a
    t = np.clip(np.einsum("ij,ij->i", corner - seg_a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    nearest = np.min(np.hypot(*(seg_a + t[:, None] * d - corner).T))
    assert nearest < 1.5  # the camera's footprint is ±2.8 m at 4 m altitude
