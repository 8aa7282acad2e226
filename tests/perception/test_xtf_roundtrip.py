"""Round trip: a short simulated run over the pipe → ``--record xtf`` → ``detector run`` → positions vs the truth.

The run flies with perfect navigation so that the error measured is that of the chain under
test (XTF writing, reading, detection, georeferencing from the pings' own navigation), not
the navigation drift the file faithfully records.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from pipeinspect.cli import main
from pipeinspect.config.loader import load_scenario
from pipeinspect.geo import LocalFrame
from pipeinspect.mission.run import MissionRun, RunOptions

ROOT = Path(__file__).resolve().parents[2]


def test_simulated_run_to_xtf_to_detections_within_a_metre(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the default site, surveyed from just south of the pipe's first bend: it is crossed within ~40 s
    sc = load_scenario(ROOT / "scenarios" / "default.yaml", {
        "survey_area": {"north": 200.0, "east": -190.0, "bearing": 0.0, "length": 300.0, "width": 120.0},
        "vehicle": {"start": [200.0, -190.0], "start_heading": 0.0,
                    "navigation": {"drift_fraction": 0.0, "random_walk": 0.0, "gps_sigma": 0.0}},
    })
    run_dir = tmp_path / "run"
    MissionRun(sc, RunOptions(seed=0, out=run_dir, images=False, record=frozenset({"xtf"}), max_time=100.0,
                              progress=False, plots=False)).run()
    xtf = run_dir / "sidescan.xtf"
    assert xtf.is_file()
    out = tmp_path / "det"
    assert main(["detector", "run", str(xtf), "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["pings"] >= 950  # 10 pings/s for 100 s
    rows = list(csv.DictReader((out / "detections.csv").open()))
    assert len(rows) >= 3 and json.loads((out / "run.json").read_text())["detections"] == len(rows)

    frame = LocalFrame(sc.origin.lat, sc.origin.lon)
    pipe = LineString([tuple(p) for p in sc.pipelines[0].points])
    dist = np.array([pipe.distance(Point(*frame.ned(float(r["lat"]), float(r["lon"])))) for r in rows])
    print(f"round trip: {len(rows)} detections, median distance to the pipe {np.median(dist):.2f} m")
    assert float(np.median(dist)) <= 1.0, dist

    # the same ping's detection is placed where the mission placed it online (same georeferencing)
    online = list(csv.DictReader((run_dir / "detections.csv").open()))
    # The file's windows start at its first ping, the mission's at its own: a crossing is boxed
    # in rows a few pings apart. Pair each file detection with the mission's nearest in time on
    # the same side; both must place the pipe at the same spot (same georeferencing).
    pairs = []
    for r in rows:
        near = [o for o in online if o["side"] == r["side"] and abs(float(r["t"]) - float(o["time"])) < 1.0]
        if near:
            pairs.append((r, min(near, key=lambda o: abs(float(r["t"]) - float(o["time"])))))
    assert pairs
    for r, o in pairs:
        a = frame.ned(float(r["lat"]), float(r["lon"]))
        b = frame.ned(float(o["lat"]), float(o["lon"]))
        assert np.hypot(a[0] - b[0], a[1] - b[1]) < 2.0  # 1 s of track at ~1.3 m/s, plus the box centre from two windows (up to ~0.7 m)
