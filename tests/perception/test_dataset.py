"""Synthetic tiles from the sonar simulator: labels, formats, determinism, held-out textures."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeinspect.config.scenario import Scenario
from pipeinspect.perception.boxes import Box
from pipeinspect.perception.tiles import make_tile, normalise_tile
from pipeinspect.training.dataset import (
    BOX_KEYS,
    VISIBLE_BURIAL,
    DatasetConfig,
    TrackParams,
    generate,
    read_dataset,
    track_tiles,
    write_dataset,
)
from pipeinspect.training.display import apply_display, draw_display
from pipeinspect.training.evaluate import centre_metres, evaluate, ground_axis
from pipeinspect.training.labels import LabeledTile

CFG = DatasetConfig(tiles=12, seed=5, track_pings=384, window_pings=256, window_stride=128)


def test_tiles_labels_and_round_trip(tmp_path: Path) -> None:
    tiles = generate(CFG)
    assert len(tiles) == 12
    assert all(t.image.shape == (256, 256) and t.image.dtype == np.uint8 for t in tiles)
    boxed = [t for t in tiles if len(t.boxes)]
    assert boxed, "a dozen tiles with 0-2 pipes per track must contain pipes"
    for t in boxed:
        b = t.boxes
        assert np.all(b[:, 0] < b[:, 2]) and np.all(b[:, 1] < b[:, 3])
        assert np.all(b >= 0.0) and np.all(b[:, [0, 2]] <= 256.0) and np.all(b[:, [1, 3]] <= 256.0)
        # the pipe's bright near face is inside its box: the box is brighter than the tile
        x0, y0, x1, y1 = (int(v) for v in b[0])
        assert t.image[y0:y1, x0 : max(x1, x0 + 1)].max() > np.median(t.image)
    write_dataset(tiles, tmp_path)
    coco = json.loads((tmp_path / "annotations.json").read_text())
    assert len(coco["images"]) == 12 and len(coco["annotations"]) == sum(len(t.boxes) for t in tiles)
    back = {t.name: t for t in read_dataset(tmp_path)}
    for t in tiles:
        assert np.array_equal(back[t.name].image, t.image)
        assert np.allclose(back[t.name].boxes, t.boxes, atol=1e-3)
        assert back[t.name].meta["range"] == t.meta["range"]


def test_deterministic_by_seed_and_test_textures_are_disjoint() -> None:
    a, b = generate(CFG), generate(CFG)
    assert all(np.array_equal(x.image, y.image) and np.array_equal(x.boxes, y.boxes) for x, y in zip(a, b, strict=True))
    test = generate(DatasetConfig(tiles=6, seed=5, split="test", track_pings=384))
    assert {t.meta["texture_seed"] for t in a}.isdisjoint({t.meta["texture_seed"] for t in test})
    assert max(t.meta["texture_seed"] for t in a) < 2**30 <= min(t.meta["texture_seed"] for t in test)


def test_centre_metres_uses_the_sonar_geometry() -> None:
    meta = {"range": 50.0, "samples_per_side": 500, "altitude": 6.0, "window_pings": 256, "m_per_ping": 0.15}
    # tile column 51.2 of 256 → sample 100 → slant 10 m → ground 8 m; row 128 → 19.2 m along
    g, along = centre_metres(meta, (256, 256), 51.2, 128.0)
    assert abs(g - 8.0) < 1e-9 and abs(along - 19.2) < 1e-9


def test_randomised_tiles_carry_per_box_conditions() -> None:
    tiles = generate(DatasetConfig(tiles=24, seed=11, track_pings=256))
    assert {t.meta["two_sided"] for t in tiles} == {False, True}
    assert len({t.meta["range"] for t in tiles}) > 3 and len({t.meta["window_pings"] for t in tiles}) > 1
    boxed = [t for t in tiles if len(t.boxes)]
    assert boxed
    for t in tiles:
        for key in BOX_KEYS:
            assert len(t.meta[key]) == len(t.boxes), key
        assert all(0.0 <= c <= 90.0 for c in t.meta["box_crossing_deg"])
        assert all(0.0 <= b < VISIBLE_BURIAL for b in t.meta["box_burial"])
        assert all(0.0 <= a < math.pi for a in t.meta["box_theta"])
        w = t.image.shape[1]
        assert np.all(t.boxes[:, [0, 2]] <= w)


def test_label_direction_matches_the_pipe_on_the_ground() -> None:
    # the streak direction of each label, taken through the tile geometry, is the pipe's true direction
    tiles = generate(DatasetConfig(tiles=24, seed=12, track_pings=256))
    errs = []
    for t in tiles:
        for k, b in enumerate(t.boxes):
            rel = ground_axis(t.meta, (256, 256), Box(*b, 1.0, t.meta["box_theta"][k]))
            assert rel is not None
            d = math.degrees((rel - t.meta["box_rel_bearing"][k]) % math.pi)
            errs.append(min(d, 180.0 - d))
    assert len(errs) >= 10 and float(np.median(errs)) < 4.0


def perpendicular_track(two_sided: float) -> list:  # type: ignore[type-arg]
    """Heading north at 1.5 m/s over a pipe running east–west 30 m ahead: a 90° crossing."""
    sc = Scenario.model_validate({
        "origin": {"lat": 41.18, "lon": -8.70}, "seabed": {"depth": 30.0, "texture_seed": 2**30 + 5},
        "survey_area": {"north": 0, "east": 0, "length": 100, "width": 100},
        "sensors": {"sidescan": {"range": 50.0, "samples_per_side": 500}},
        "pipelines": [{"points": [[30.0, -300.0], [30.0, 300.0]], "diameter": 0.6}],
    })
    params = TrackParams(sc, 2**30 + 5, 8.0, 1.5, 0.0, (0.0, 30.0, 0.0, 0.0), None, 256)
    cfg = DatasetConfig(tiles=4, track_pings=256, two_sided_fraction=two_sided)
    return list(track_tiles(params, cfg, np.random.default_rng(0), 0))


def test_a_perpendicular_crossing_is_a_short_streak_across_the_range() -> None:
    tiles = perpendicular_track(0.0)
    assert [t.meta["side"] for t in tiles] == ["port", "starboard"]
    for t in tiles:
        assert len(t.boxes) == 1
        x0, y0, x1, y1 = t.boxes[0]
        assert x1 - x0 > 200 and y1 - y0 < 20  # across the whole range, a few pings
        assert 200 * 256 / 256 - 20 < (y0 + y1) / 2 < 200 + 20  # 30 m at 0.15 m per ping = ping 200
        th = t.meta["box_theta"][0]
        assert min(th, math.pi - th) < math.radians(5)
        assert t.meta["box_crossing_deg"][0] == pytest.approx(90.0, abs=1e-6)
    both = perpendicular_track(1.0)
    assert [t.meta["side"] for t in both] == ["both"]
    assert len(both[0].boxes) == 2  # one per side of the nadir
    assert sorted(both[0].meta["box_side"]) == ["port", "starboard"]


def test_display_chains_and_normalisation() -> None:
    rng = np.random.default_rng(3)
    amp = np.clip(rng.gamma(4.0, 0.42 / 4.0, (64, 200)), 0, 0.99).astype(np.float32)
    alt = np.full(64, 6.0)
    for mapping in ("linear", "sqrt", "log"):
        for nadir in ("black", "noisy", "bright"):
            chain = replace(draw_display(rng), mapping=mapping, nadir=nadir, first_return=None)
            out = apply_display(amp, alt, 40.0, chain, rng)
            assert out.shape == amp.shape and 0.0 <= out.min() and out.max() <= 1.0
            if nadir == "black":
                assert np.all(out[:, :29] == 0.0)  # 6 m altitude at 0.2 m per sample
    tile = make_tile(amp)
    a, b = normalise_tile(tile), normalise_tile(make_tile(amp * 0.4))
    assert np.median(np.abs(a - b)) < 0.1  # a gain ×0.4 hardly changes the detector's input


def test_the_cross_pipe_error_counts_only_the_offset_across_the_pipe() -> None:
    """A pipe running along the track (starboard, 8 m out): a box whose centre is 3 m further along it
    is 3 m off in centre but on the pipe; one shifted across by a metre is a metre off the pipe."""
    meta = {"range": 50.0, "samples_per_side": 500, "altitude": 6.0, "window_pings": 256, "m_per_ping": 0.15,
            "side": "starboard", "box_rel_bearing": [0.0]}
    tile = LabeledTile("t", np.zeros((256, 256), np.uint8), np.array([[49.2, 0.0, 53.2, 256.0]]), meta)
    along = Box(49.2, 20.0, 53.2, 256.0, score=0.9)  # its centre 10 rows (1.5 m) further along
    res = evaluate(_Fixed([[along]]), [tile])
    assert res.center_error_m_median == pytest.approx(1.5, abs=1e-3)
    assert res.cross_error_m_median == pytest.approx(0.0, abs=1e-3)
    # Along-track rows for a pipe crossing at 90° (rel_bearing π/2): the offset along the track is across it.
    tile90 = LabeledTile("t", tile.image, np.array([[20.0, 100.0, 200.0, 110.0]]), meta | {"box_rel_bearing": [math.pi / 2]})
    res90 = evaluate(_Fixed([[Box(20.0, 102.0, 200.0, 112.0, score=0.9)]]), [tile90])  # 2 rows later
    assert res90.cross_error_m_median == pytest.approx(res90.center_error_m_median, abs=1e-3)
    assert res90.cross_error_m_median == pytest.approx(0.3, abs=1e-3)


class _Fixed:
    """A detector that returns the given boxes, tile by tile."""

    def __init__(self, boxes: list[list[Box]]) -> None:
        self._boxes = iter(boxes)

    def detect(self, image: np.ndarray) -> list[Box]:
        return next(self._boxes)
