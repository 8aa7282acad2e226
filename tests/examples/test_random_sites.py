"""``scripts/random_sites.py`` writes sites the scenario loader accepts, the same ones for the same index."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from pipeinspect.config.loader import load_scenario

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "random_sites.py"


def test_random_sites_load_and_repeat(tmp_path: Path) -> None:
    for profile in ("normal", "hard"):
        for out in (tmp_path / "a", tmp_path / "b"):
            subprocess.run([sys.executable, str(SCRIPT), str(out), "--count", "4", "--profile", profile],
                           check=True, capture_output=True)
    files = sorted((tmp_path / "a").glob("*.yaml"))
    assert len(files) == 8
    for f in files:
        sc = load_scenario(f, mission=True)
        assert len(sc.pipelines) == 1 and 2 <= len(sc.pipelines[0].points or []) <= 4
        assert f.read_text() == (tmp_path / "b" / f.name).read_text()


def test_drift_overrides_only_the_navigation_drift(tmp_path: Path) -> None:
    for out, extra in ((tmp_path / "own", []), (tmp_path / "nodvl", ["--drift", "0.03"])):
        subprocess.run([sys.executable, str(SCRIPT), str(out), "--count", "2", "--profile", "hard", *extra],
                       check=True, capture_output=True)
    for own in sorted((tmp_path / "own").glob("*.yaml")):
        nodvl = tmp_path / "nodvl" / f"{own.stem}_drift0.03.yaml"
        a, b = load_scenario(own, mission=True), load_scenario(nodvl, mission=True)
        assert b.vehicle.navigation.drift_fraction == 0.03 != a.vehicle.navigation.drift_fraction
        assert b.pipelines == a.pipelines and b.survey_area == a.survey_area and b.current == a.current
