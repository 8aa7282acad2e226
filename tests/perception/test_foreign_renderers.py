"""The two independent renderers of bench/bench_foreign_imagery.py write datasets the evaluation reads.

They exist to measure the detector on imagery it was never trained on, so nothing here looks at
how they render: only that their output is a valid labelled dataset in pipeinspect's layout,
with the per-box conditions the evaluation bins by.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeinspect.training.dataset import read_dataset

BENCH = Path(__file__).resolve().parents[2] / "bench"


@pytest.mark.parametrize(("script", "flag", "look", "two_sided"), [
    ("foreign_sidescan.py", "--style", "klein", False),
    ("foreign_sidescan.py", "--style", "twosided", True),
    ("foreign_sidescan_b.py", "--look", "hires", False),
    ("foreign_sidescan_b.py", "--look", "fullwidth", True),
])
def test_a_renderer_writes_a_labelled_dataset(tmp_path: Path, script: str, flag: str, look: str,
                                              two_sided: bool) -> None:
    out = tmp_path / look
    subprocess.run([sys.executable, str(BENCH / script), "--tiles", "3", "--seed", "5", flag, look, "--out", str(out)],
                   check=True, capture_output=True, timeout=300)
    tiles = read_dataset(out)
    assert len(tiles) == 3
    assert sum(len(t.boxes) for t in tiles) > 0
    for t in tiles:
        assert t.image.shape == (256, 256) and t.image.dtype == np.uint8
        assert t.meta["two_sided"] is two_sided
        for key in ("box_crossing_deg", "box_burial", "box_ground_range"):
            assert len(t.meta[key]) == len(t.boxes)
        assert all(0.0 <= c <= 90.0 for c in t.meta["box_crossing_deg"])
        if len(t.boxes):
            assert np.all(t.boxes >= -1e-3) and np.all(t.boxes <= 256.0 + 1e-3)  # YOLO text: 6 decimals
