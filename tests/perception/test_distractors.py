"""Straight non-pipe features in training worlds: grooves are depressions, boundaries steps, none labelled."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pipeinspect.config.scenario import Seabed
from pipeinspect.training.dataset import DatasetConfig, generate
from pipeinspect.training.distractors import FeatureTexture, LinearFeature, draw_linear_features
from pipeinspect.world.texture import SeabedTexture

FLAT = Seabed(sand_ripple_height=0.0, rock_density=0.0)


def _across(texture: SeabedTexture, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relief and reflectivity on a line due east through the origin (the features run north)."""
    s = texture.sample(np.zeros_like(offsets), offsets)
    return s.relief.astype(float), s.reflectivity.astype(float)


def test_a_scar_pair_is_two_grooves_with_berms_and_no_reflectivity_change() -> None:
    scar = LinearFeature("scar_pair", 0.0, 0.0, 0.0, width=0.5, depth=0.2, separation=20.0)
    x = np.linspace(-15.0, 15.0, 3001)
    plain_relief, plain_refl = _across(SeabedTexture(FLAT, 3), x)
    relief, refl = _across(FeatureTexture(FLAT, 3, (scar,)), x)
    cut = relief - plain_relief
    assert math.isclose(cut[np.argmin(np.abs(x - 10.0))], -0.2, abs_tol=1e-3)  # a groove's axis, 10 m either side
    assert math.isclose(cut[np.argmin(np.abs(x + 10.0))], -0.2, abs_tol=1e-3)
    assert cut.max() > 0.05  # the spoil berms beside them
    assert np.allclose(cut[np.abs(x) < 8.0], 0.0)  # untouched between the grooves
    assert np.allclose(refl, plain_refl)


def test_a_boundary_is_a_reflectivity_step_without_relief() -> None:
    edge = LinearFeature("boundary", 0.0, 0.0, 0.0, width=0.5, contrast=0.4)
    x = np.linspace(-10.0, 10.0, 201)
    plain_relief, plain_refl = _across(SeabedTexture(FLAT, 3), x)
    relief, refl = _across(FeatureTexture(FLAT, 3, (edge,)), x)
    assert np.allclose(relief, plain_relief)
    ratio = refl / plain_refl
    assert math.isclose(ratio[-1], math.exp(0.4), rel_tol=1e-3) and math.isclose(ratio[0], math.exp(-0.4), rel_tol=1e-3)


def test_features_are_drawn_across_the_swath_or_not_at_all() -> None:
    rng = np.random.default_rng(0)
    drawn = [draw_linear_features(rng, 0.3, 400.0, 60.0, 0.5) for _ in range(400)]
    share = sum(bool(d) for d in drawn) / len(drawn)
    assert 0.4 < share < 0.6
    assert {f.kind for d in drawn for f in d} == {"scar_pair", "furrow", "boundary"}
    assert not any(draw_linear_features(rng, 0.3, 400.0, 60.0, 0.0) for _ in range(50))


def test_features_change_the_image_but_never_the_labels() -> None:
    cfg = DatasetConfig(tiles=16, seed=11, track_pings=384, linear_features=0.0)
    without = generate(cfg)
    with_ = generate(replace(cfg, linear_features=1.0))
    assert all(t.meta["linear_features"] for t in with_) and not any(t.meta["linear_features"] for t in without)
    for a, b in zip(without, with_, strict=True):
        assert np.array_equal(a.boxes, b.boxes)  # the same worlds, pipes and labels: only the seabed differs
    assert any(not np.array_equal(a.image, b.image) for a, b in zip(without, with_, strict=True))
