"""Downward camera: pipe silhouette where the geometry says, depth = altitude, visibility limit."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeinspect.sensors.camera import LABELS, DownwardCamera, labels_json
from pipeinspect.world.texture import SeabedTexture
from pipeinspect.world.world import World

from .conftest import make_scenario, pose


def camera(noise: bool = False, **kw: object) -> DownwardCamera:
    sc = make_scenario(**kw)  # type: ignore[arg-type]
    rng = np.random.default_rng(0) if noise else None
    return DownwardCamera(World(sc), sc.sensors.camera, SeabedTexture(sc.seabed, 3), rng=rng)


@pytest.mark.parametrize("offset", [0.0, 0.4])
def test_pipe_below_is_labelled_where_geometry_says(offset: float) -> None:
    cam = camera(pipe_east=offset)
    alt = 3.0
    frame = cam.render(pose(altitude=alt))
    row = frame.segmentation[cam.spec.height // 2]
    cols = np.nonzero(row == LABELS["pipe"])[0]
    # Tangent rays from the lens to the pipe's circle (centre ρ above the seabed) bound the silhouette.
    rho = 0.3
    h_cam = alt - cam.spec.mount_down_m - rho  # lens above the pipe axis
    dist = math.hypot(offset, h_cam)
    centre, half = math.atan2(offset, h_cam), math.asin(rho / dist)
    u = lambda a: cam.K[0, 2] + cam.K[0, 0] * math.tan(a)  # noqa: E731  image x = starboard = east
    assert abs(cols.min() - u(centre - half)) <= 1.0 and abs(cols.max() + 1 - u(centre + half)) <= 1.0
    assert cols.size == cols.max() - cols.min() + 1
    # Crown depth under the lens.
    if offset == 0.0:
        assert frame.depth[cam.spec.height // 2, cam.spec.width // 2] == pytest.approx(h_cam - rho, abs=2e-3)
    assert "p1" in frame.pipe_along and frame.pipe_along["p1"].size > 10


def test_depth_at_centre_equals_altitude() -> None:
    cam = camera(pipe_east=None, ripples=0.05)
    for alt in (2.0, 3.5, 6.0):
        p = pose(altitude=alt, north=3.3, east=-1.7)
        frame = cam.render(p)
        h, w = frame.depth.shape
        c, _ = cam.pose_of(p)
        relief = float(cam.texture.relief(c[0], c[1]))
        want = alt - cam.spec.mount_down_m - relief
        assert frame.depth[h // 2 - 1 : h // 2 + 1, w // 2 - 1 : w // 2 + 1].mean() == pytest.approx(want, abs=3e-3)
    assert frame.rgb.shape == (h, w, 3) and frame.rgb.dtype == np.uint8 and frame.depth.dtype == np.float32


def test_pipe_fades_beyond_visibility() -> None:
    near = camera(pipe_east=0.0, visibility_m=5.0)
    far_alt = 5.0 + 1.5
    f = near.render(pose(altitude=far_alt))
    assert not (f.segmentation == LABELS["pipe"]).any() and f.pipe_along == {}
    assert near.visible_pipe(pose(altitude=far_alt)) == {}
    # No contrast left in the RGB between where the pipe is and the seabed beside it.
    ref = camera(pipe_east=None, visibility_m=5.0).render(pose(altitude=far_alt))
    assert np.abs(f.rgb.astype(int) - ref.rgb.astype(int)).max() <= 1
    # Within visibility it is seen, in the images and by the cheap query alike.
    f3 = near.render(pose(altitude=3.0))
    vis = near.visible_pipe(pose(altitude=3.0))
    assert (f3.segmentation == LABELS["pipe"]).any()
    a, b = f3.pipe_along["p1"], vis["p1"]
    assert abs(a.min() - b.min()) < 0.3 and abs(a.max() - b.max()) < 0.3
    diff = np.abs(f3.rgb.astype(int) - near.render(pose(altitude=3.0)).rgb.astype(int)).max()
    assert diff == 0  # without a noise generator the render is deterministic


def test_fully_buried_pipe_is_invisible() -> None:
    f = camera(pipe_east=0.0, burial=1.0).render(pose(altitude=3.0))
    assert not (f.segmentation == LABELS["pipe"]).any()
    assert camera(pipe_east=0.0, burial=1.0).visible_pipe(pose(altitude=3.0)) == {}


def test_intrinsics_extrinsics_and_labels() -> None:
    cam = camera()
    f = cam.render(pose(altitude=3.0, psi=0.3))
    fx = (cam.spec.width / 2) / math.tan(math.radians(cam.spec.hfov_deg) / 2)
    assert f.K[0, 0] == pytest.approx(fx) and f.K[1, 1] == pytest.approx(fx)
    lens = np.append(cam.t_B, 1.0)
    assert f.T_BS @ lens == pytest.approx([0, 0, 0, 1])
    below = f.T_BS @ np.array([cam.t_B[0], 0.0, cam.t_B[2] + 2.0, 1.0])  # 2 m below the lens
    forward = f.T_BS @ np.array([cam.t_B[0] + 1.0, 0.0, cam.t_B[2], 1.0])  # ahead → image up
    assert below[:3] == pytest.approx([0, 0, 2]) and forward[:3] == pytest.approx([0, -1, 0])
    assert json.loads(labels_json())["labels"] == LABELS
    assert set(np.unique(f.segmentation)) <= set(LABELS.values())


def test_pipe_seen_is_render_pipe_along_without_the_image():
    """The geometry-only path gives the very arrays a rendered frame reports (same occlusion)."""
    from pipeinspect.config import load_scenario
    from pipeinspect.vehicle.state import VehicleState

    root = Path(__file__).resolve().parents[2]
    sc = load_scenario(root / "scenarios" / "default.yaml")
    world = World(sc)
    cam = DownwardCamera(world, sc.sensors.camera, SeabedTexture(sc.seabed, sc.seabed.texture_seed))
    seen_any = 0
    for k, along in enumerate((5.0, 120.0, 290.0, 300.5, 330.0, 451.0)):  # 280-320 m is buried
        p = world.pipelines[0]
        n, e = (float(v) for v in p.point_at(along)[:2])
        depth = world.seabed_depth(n, e) - 3.5
        pose = VehicleState(t=float(k), north=n + 0.3 * k, east=e - 0.2, depth=depth, psi=0.42 + 0.1 * k, phi=0.02, theta=-0.03)
        frame = cam.render(pose).pipe_along
        fast = cam.pipe_seen(pose)
        assert frame.keys() == fast.keys()
        for name in frame:
            assert np.array_equal(frame[name], fast[name])
        seen_any += bool(frame)
    assert seen_any >= 3


def test_the_pipe_pixels_known_at_render_are_the_segmentations_and_give_the_same_sighting() -> None:
    """A frame finds its pipe pixels without computing the seabed under every pixel; computed
    later, the segmentation and depth hold exactly those pixels as pipe, at those depths."""
    from pipeinspect.perception.camera_offset import sighting_from_pixels, sighting_from_segmentation

    cam = camera(pipe_east=0.4, ripples=0.05, visibility_m=4.0)
    found = 0
    for alt in (2.5, 3.6, 4.1):  # the last: part of the pipe lies beyond the visibility
        frame = cam.render(pose(altitude=alt, phi=0.15))
        rows, cols, depths = frame.pipe_pixels
        v, u = np.nonzero(frame.segmentation == LABELS["pipe"])
        assert np.array_equal(rows, v) and np.array_equal(cols, u)
        assert np.array_equal(depths, frame.depth[v, u])
        a = sighting_from_pixels(1.0, rows, cols, depths, frame.K, 0.5)
        assert a == sighting_from_segmentation(1.0, frame.segmentation, frame.depth, frame.K, 0.5)
        found += a is not None
    assert found >= 2


def test_skipping_the_pixel_blocks_far_from_the_pipe_finds_the_very_same_hits() -> None:
    """The blocks a pipe cannot be seen in are skipped; every pixel of the others is tested. Over
    random poses (rolled, pitched, turned, the pipe anywhere in or out of the frame) the hits
    must be those of testing every pixel."""
    cam = camera(pipe_east=0.0, ripples=0.05)
    pipe = cam.world.pipelines[0]
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(60):
        p = pose(altitude=float(rng.uniform(1.5, 6.0)), north=float(rng.uniform(-5, 5)), east=float(rng.uniform(-4, 4)),
                 psi=float(rng.uniform(-np.pi, np.pi)), phi=float(rng.uniform(-0.3, 0.3)))
        p.theta = float(rng.uniform(-0.3, 0.3))
        c, r_ns = cam.pose_of(p)
        d = cam._rays_c @ r_ns.T.astype(np.float32)
        d0, gn, ge = cam._plane(c)
        denom = d[..., 2] - np.float32(gn) * d[..., 0] - np.float32(ge) * d[..., 1]
        assert (denom > 1e-6).all()
        t = np.float32(d0 - c[2]) / denom
        pn, pe = c[0] + (t * d[..., 0]).astype(np.float64), c[1] + (t * d[..., 1]).astype(np.float64)
        every, blocks = cam._pipe_hits(pipe, c, d, pn, pe, False), cam._pipe_hits(pipe, c, d, pn, pe, True)
        assert (every is None) == (blocks is None)
        if every is not None and blocks is not None:
            hits += 1
            for a, b in zip(every, blocks, strict=True):
                assert np.array_equal(a, b)
    assert hits >= 15


def test_on_a_grid_seabed_the_pipe_is_seen_where_its_segments_chord_runs_metres_off_the_seabed() -> None:
    """grid_canyon's pipe crosses a canyon on two 320-335 m segments; their chords run up to 5 m
    above and below the seabed. The pipe lies on the seabed: flown 3 m over it, the camera sees it
    there as everywhere (it used to render it buried or floating, and a whole inspection with
    images imaged 0.33 of it)."""
    from pipeinspect.config import load_scenario
    from pipeinspect.vehicle.state import VehicleState

    path = Path(__file__).resolve().parents[2] / "scenarios" / "suite" / "grid_canyon.yaml"
    sc = load_scenario(path)
    world = World(sc, path.parent)
    assert not world.bathymetry.planar
    cam = DownwardCamera(world, sc.sensors.camera, SeabedTexture(sc.seabed, sc.seabed.texture_seed))
    pipe, bathy = world.pipelines[0], world.bathymetry
    off_chord = 0
    for along in np.arange(20.0, pipe.length - 20.0, 25.0):
        i = min(int(np.searchsorted(pipe.cum, along, side="right")) - 1, len(pipe.seg_len) - 1)
        n, e, psi = pipe.point_at(float(along))
        frac = (along - pipe.cum[i]) / pipe.seg_len[i]
        chord = (1 - frac) * bathy.depth_at(*pipe.points[i]) + frac * bathy.depth_at(*pipe.points[i + 1])
        off_chord += abs(chord - bathy.depth_at(n, e)) > 1.0
        pose = VehicleState(t=0.0, north=n, east=e, depth=bathy.depth_at(n, e) - 3.0, psi=psi)
        frame = cam.render(pose)
        assert len(frame.pipe_pixels[0]) > 500 and pipe.name in frame.pipe_along, along
    assert off_chord >= 8
