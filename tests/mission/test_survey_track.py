"""The pipe track the survey delivers: GPS fixes averaged, false alarms and re-measured positions
left out, a track without a pipe dropped, a sharp bend's vertex kept (pure logic on the tracker)."""

from __future__ import annotations

import math

import numpy as np

from pipeinspect.config.scenario import Mission
from pipeinspect.mission.tracker import END_OVERSHOOT, PipeTracker, StoredPosition, _chain, _untangle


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


def _route_to(route: np.ndarray, point: np.ndarray) -> float:
    seg_a, seg_b = route[:-1], route[1:]
    d = seg_b - seg_a
    t = np.clip(np.einsum("ij,ij->i", point - seg_a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    return float(np.min(np.hypot(*(seg_a + t[:, None] * d - point).T)))


def test_a_bend_whose_second_leg_was_picked_up_late_keeps_its_vertex() -> None:
    """The search picks the second leg up 20-40 m past the bend: the route from the first leg's
    last cluster straight to the second leg's first cut the corner by ~5 m (8.3 m at worst over
    these 20 draws) — the vertex is put back where the two legs' lines meet."""
    rng = np.random.default_rng(3)
    corner = np.array([400.0, 0.0])
    u = np.array([math.cos(math.radians(80.0)), math.sin(math.radians(80.0))])
    for _ in range(20):
        pts = [(n + rng.normal(0, 0.5), rng.normal(0, 0.7)) for n in np.arange(150.0, 398.0, 1.3)]
        pts += [tuple(corner + s * u + rng.normal(0, 0.6, 2)) for s in np.arange(rng.uniform(20, 40), 250.0, 1.3)]
        route = np.array(_chain([pts[i] for i in rng.permutation(len(pts))], 10.0))
        assert _route_to(route, corner) < 2.8  # inside the camera footprint (±2.8 m at 4 m altitude)


def test_the_chain_does_not_double_back_across_a_gap() -> None:
    """m_bend80r, seed 1: across the gap at a bend the greedy chain took a cluster 4 m down the
    first leg before the one at its end, then turned back — the corner was cut by 5.4 m and the
    turn about at 4 m altitude left 36 m of pipe unseen (imaged 0.947). Those clusters, in the
    greedy order: the tangle is undone."""
    clusters = np.array([(409.7, 53.2), (406.2, 35.1), (394.6, 0.9), (398.5, -0.5), (383.2, 0.2), (368.7, 0.2)])
    assert _untangle(clusters, [0, 1, 2, 3, 4, 5]) == [0, 1, 3, 2, 4, 5]
    assert _untangle(clusters, [0, 1, 3, 2, 4, 5]) == [0, 1, 3, 2, 4, 5]  # nothing to undo


def _route_off_pipe(route: np.ndarray, pipe_north: float = 0.0) -> float:
    """Largest distance of a route along north = ``pipe_north`` from it, sampled every 0.5 m."""
    dense = np.vstack([np.linspace(a, b, max(2, int(math.dist(a, b) / 0.5))) for a, b in zip(route[:-1], route[1:], strict=True)])
    return float(np.abs(dense[:, 0] - pipe_north).max())


def test_a_burst_of_misplaced_detections_does_not_bend_the_route() -> None:
    """cross_45 with the detector, seed 1: one window of pings gave five positions 4.5 m beside a
    straight pipe; their cluster kinked the route out of the camera's ±2.8 m footprint (imaged
    0.924). On a straight stretch such a cluster is put back on the line of its neighbours."""
    rng = np.random.default_rng(7)
    pts = [(rng.normal(0.0, 0.6), e) for e in np.arange(0.0, 600.0, 2.5)]
    for at, side in ((120.0, 4.5), (300.0, -4.0), (455.0, 4.6)):
        pts += [(side + rng.normal(0.0, 0.2), at + rng.normal(0.0, 1.0)) for _ in range(5)]
    route = np.array(_chain([pts[i] for i in rng.permutation(len(pts))], 10.0))
    assert _route_off_pipe(route) < 1.5


def test_clutter_beyond_an_end_is_neither_route_nor_track() -> None:
    """deep_100 with the detector: six false positions confirmed 130 m beyond the pipe's end
    headed the route, and the track's RMS was 13.5 m."""
    tr = PipeTracker(Mission())
    tr.positions = [_stored(float(k), 0.0, 2.0 * k) for k in range(200)]  # the pipe: east 0–398
    clutter = [_stored(300.0 + k, 50.0 + 0.5 * k, 520.0 + k) for k in range(6)]
    tr.positions += clutter
    route = np.array(tr.inspection_waypoints(10.0))
    assert route[:, 1].max() < 400.0 + END_OVERSHOOT and _route_off_pipe(route) < 1.0
    track = tr.survey_result()
    assert not any(p in track for p in clutter) and len(track) == 200
    tr.routes[2] = []  # a later track whose route held nothing: no crash, nothing more dropped
    assert len(tr.survey_result()) == 200


def test_the_route_does_not_fold_back_at_its_first_clusters() -> None:
    """deep_100 with the detector, seed 1: the chain's end ran 43 → 7 → 28 m along the pipe (the
    2-opt could not move a path's first cluster, and it had arranged the end towards two clutter
    clusters 500 m away before they were dropped). The inspection turned about at the end and
    flew the whole pipe back 5-12 m beside it: imaged 0.05."""
    assert _untangle(np.array([(0.0, 26.0), (0.0, 6.0), (0.0, 42.0), (0.0, 55.0), (0.0, 70.0)]), [0, 1, 2, 3, 4]) == [1, 0, 2, 3, 4]
    rng = np.random.default_rng(5)
    pts = [(rng.normal(0.0, 0.5), e) for e in np.arange(0.0, 400.0, 2.0)]
    pts += [(480.0 + rng.normal(0.0, 1.0), -300.0 + rng.normal(0.0, 1.0)) for _ in range(6)]  # clutter far beyond east = 0
    route = np.array(_chain(pts, 10.0))
    east = route[:, 1] if route[0, 1] < route[-1, 1] else route[::-1, 1]
    assert np.all(np.diff(east) > 0.0) and _route_off_pipe(route) < 1.5


def test_a_pipe_that_bends_back_on_itself_is_chained_from_its_end() -> None:
    """A random hard site (detector, seed 1): legs east-north-east, then back south, then west
    48-100 m beside the first. The cluster farthest from the first one was the second corner,
    not an end: the chain grown from there ran down the first leg and jumped 185 m to the
    middle of the third, and 150 m of it went unimaged (0.69, partial)."""
    rng = np.random.default_rng(11)
    vertices = np.array([(0.0, 0.0), (96.9, 269.4), (2.3, 302.6), (-0.1, 134.0)])
    pts: list[tuple[float, float]] = []
    for a, b in zip(vertices[:-1], vertices[1:], strict=True):
        n = int(math.dist(a, b) / 1.5)
        pts += [tuple(a + (b - a) * s + rng.normal(0.0, 0.5, 2)) for s in np.linspace(0.0, 1.0, n, endpoint=False)]
    pts = pts[3:] + pts[:3]  # the first position stored a few metres along the first leg
    route = np.array(_chain(pts, 10.0))
    steps = np.hypot(*np.diff(route, axis=0).T)
    assert steps.max() < 25.0, steps.max()  # no jump between legs
    for end in (vertices[0], vertices[-1]):
        assert min(math.dist(end, route[0]), math.dist(end, route[-1])) < 6.0, (route[0], route[-1])
    for v in vertices[1:3]:
        assert _route_to(route, v) < 2.8


def test_a_few_positions_on_no_line_still_give_a_route() -> None:
    # The six positions a mission held when the tracking of a second, false sighting ended (random
    # hard site 700 + 14, oracle, seed 1): every cluster lies off its neighbours' lines, so the
    # stray filter dropped them all and the tree raised an IndexError mid-mission.
    pts = [(371.67, -49.25), (366.33, -43.05), (363.10, -49.90), (361.32, -48.31), (361.79, -48.64), (358.01, -44.20)]
    route = _chain(pts, 10.0)
    assert len(route) >= 2
    lo, hi = np.min(pts, axis=0), np.max(pts, axis=0)
    assert all(lo[0] <= n <= hi[0] and lo[1] <= e <= hi[1] for n, e in route)


def test_a_pipe_whose_ends_lie_close_is_chained_from_where_the_tracking_ended() -> None:
    """Random hard site 800 + 6 (oracle, seed 1): a Z whose two ends lie 37 m apart, the stored
    positions a gap wider than that at a corner (the local search's). The clusters closed into a
    loop, the chain started at the corner's gap and the route jumped from one end to the other:
    the middle leg was flown the wrong way round, turnabouts spent the restarts, imaged 0.76."""
    rng = np.random.default_rng(3)
    vertices = np.array([(0.0, 0.0), (-327.5, 5.1), (-293.0, -104.1), (19.7, 30.7)])
    pts: list[tuple[float, float]] = []
    for k, (a, b) in enumerate(zip(vertices[:-1], vertices[1:], strict=True)):
        n = int(math.dist(a, b) / 1.5)
        arcs = np.linspace(0.0, 1.0, n, endpoint=False)
        if k == 2:
            arcs = arcs[arcs * math.dist(a, b) > 45.0]  # 45 m of the last leg unseen past the corner
        pts += [tuple(a + (b - a) * s + rng.normal(0.0, 0.5, 2)) for s in arcs]
    pts.append(tuple(vertices[-1]))
    loose = np.array(_chain(pts, 10.0))
    assert np.hypot(*np.diff(loose, axis=0).T).max() < 40.0 and min(
        math.dist(vertices[2], loose[0]), math.dist(vertices[2], loose[-1])) < 50.0  # the geometry alone: the corner
    route = np.array(_chain(pts, 10.0, ends=[tuple(vertices[0] + (1.0, 1.0)), tuple(vertices[-1])]))
    for end in (vertices[0], vertices[-1]):
        assert min(math.dist(end, route[0]), math.dist(end, route[-1])) < 6.0, (route[0], route[-1])
    assert _route_to(route, vertices[1]) < 2.8 and _route_to(route, vertices[2]) < 6.0  # (its gap cuts the second corner)
    # ends far from every cluster, or only one of them, leave the chain to the geometry
    assert np.allclose(np.array(_chain(pts, 10.0, ends=[(900.0, 900.0), (-900.0, 900.0)])), loose)
    assert np.allclose(np.array(_chain(pts, 10.0, ends=[tuple(vertices[0])])), loose)
