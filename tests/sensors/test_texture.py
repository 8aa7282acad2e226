"""Seabed texture: seamless (blocks agree), continuous, seeded, with the configured statistics."""

from __future__ import annotations

import numpy as np

from pipeinspect.config.scenario import Seabed
from pipeinspect.world.texture import LABEL_ROCK, SeabedTexture, lattice_table, value_noise


def test_adjacent_blocks_evaluated_separately_agree() -> None:
    tex = SeabedTexture(Seabed(rock_density=0.02), seed=4)
    n, e = np.meshgrid(np.linspace(-37.0, 83.0, 241), np.linspace(511.0, 631.0, 241), indexing="ij")
    whole = tex.sample(n, e)
    top, bottom = tex.sample(n[:120], e[:120]), tex.sample(n[120:], e[120:])
    for field in ("relief", "reflectivity", "label"):
        joined = np.concatenate([getattr(top, field), getattr(bottom, field)])
        assert np.array_equal(joined, getattr(whole, field))
    # The fast line sampler used by the sensors agrees with the exact one.
    lines = tex.sample_lines(n, e)
    assert np.abs(lines.relief - whole.relief).max() < 2e-3
    assert np.abs(lines.reflectivity - whole.reflectivity).max() < 2e-3


def test_continuous_across_lattice_cells() -> None:
    tex = SeabedTexture(Seabed(rock_density=0.0, sand_ripple_height=0.03), seed=9)
    x = np.arange(0.0, 200.0, 0.002)  # crosses every noise lattice line
    s = tex.sample(x, 0.37 * x)
    assert np.abs(np.diff(s.relief)).max() < 0.03 * 2 * np.pi / 1.2 * 0.002 * 3
    assert np.abs(np.diff(s.reflectivity)).max() < 2e-3
    assert 0.004 < float(np.std(s.relief)) < 0.012  # crest-to-trough 3 cm where fully developed
    assert 0.5 < float(s.reflectivity.min()) and float(s.reflectivity.max()) < 1.7


def test_seeded_and_rocks_follow_density() -> None:
    a, b = SeabedTexture(Seabed(), 1), SeabedTexture(Seabed(), 2)
    n, e = np.meshgrid(np.arange(0.0, 300.0, 0.5), np.arange(0.0, 300.0, 0.5), indexing="ij")
    sa = a.sample(n, e)
    assert np.array_equal(sa.relief, SeabedTexture(Seabed(), 1).relief(n, e))
    assert not np.array_equal(sa.relief, b.relief(n, e))
    rocks = SeabedTexture(Seabed(rock_density=0.01), 3).label(n, e)
    frac = float(np.mean(rocks == LABEL_ROCK))  # ≈ density × mean rock area (~1.4 m²)
    assert 0.003 < frac < 0.03
    assert not (SeabedTexture(Seabed(rock_density=0.0), 3).label(n, e) == LABEL_ROCK).any()
    assert isinstance(float(a.relief(1.0, 2.0)), float)


def test_a_compact_block_hashed_once_per_cell_is_the_same_seabed_as_point_by_point() -> None:
    """Points packed in few lattice cells (a ping block, a camera footprint) hash each cell once
    and gather; fewer than 64 points hash every point. Both must give the same numbers, bit for bit."""
    tex = SeabedTexture(Seabed(rock_density=0.03), seed=12)
    rng = np.random.default_rng(5)
    n, e = 200.0 + rng.uniform(0.0, 30.0, (40, 500)), -60.0 + rng.uniform(0.0, 30.0, (40, 500))
    assert lattice_table(np.floor(n / 6.0).astype(np.int64), np.floor(e / 6.0).astype(np.int64), 0) is not None
    block = tex.sample(n, e)
    assert (block.label == LABEL_ROCK).any()
    by_point = [tex.sample(n.ravel()[i : i + 50], e.ravel()[i : i + 50]) for i in range(0, n.size, 50)]
    for field in ("relief", "reflectivity", "label"):
        assert np.array_equal(np.concatenate([getattr(s, field) for s in by_point]), getattr(block, field).ravel())
    for scale in (0.07, 9.0):
        noise = value_noise(n, e, scale, 77)
        assert np.array_equal(np.concatenate([value_noise(n.ravel()[i : i + 50], e.ravel()[i : i + 50], scale, 77)
                                              for i in range(0, n.size, 50)]), noise.ravel())


def test_the_lines_sampled_at_some_points_are_those_points_of_the_whole_lines() -> None:
    """A camera frame asks for the seabed under a few pixels first (where the pipe may show):
    ``sample_lines_at`` must give exactly what ``sample_lines`` gives there."""
    tex = SeabedTexture(Seabed(rock_density=0.03), seed=5)
    rng = np.random.default_rng(1)
    for shape, span in (((240, 320), 3.0), ((64, 1000), 50.0)):  # a camera footprint, a ping block
        r, c = np.arange(shape[0])[:, None] * 0.01, np.linspace(0.0, span, shape[1])[None, :]
        n, e = 100.0 + r + 0.3 * c, 40.0 + c + 0.2 * r
        whole = tex.sample_lines(n, e)
        for k in (1, 10, 500, 5000):
            at = np.sort(rng.choice(n.size, k, replace=False))
            some = tex.sample_lines_at(n, e, at)
            for field in ("relief", "reflectivity", "label"):
                assert np.array_equal(getattr(whole, field).ravel()[at], getattr(some, field))
