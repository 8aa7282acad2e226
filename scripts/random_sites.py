"""Write random single-pipe sites: the mission measured on ground nobody tuned it on.

Each site draws, from its own seed: a pipe of 1-3 straight legs with bends between them, an
optional fully buried stretch, the survey rows at any angle to the pipe, the water depth, the
current, the navigation drift and the place on Earth. ``--profile hard`` has sharper bends
(30-120 degrees instead of 10-95), shorter legs, more drift and current, and more burial.

    .venv/bin/python scripts/random_sites.py OUT_DIR [--count 28] [--first 0] [--profile normal|hard] [--drift 0.03]
    .venv/bin/pipeinspect evaluate OUT_DIR --seeds 1 --no-baseline --out RUN_DIR
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml


@dataclass(frozen=True)
class Profile:
    bend_deg: tuple[float, float]
    leg_m: tuple[float, float]
    drifts: tuple[float, ...]
    current_max: float
    buried_p: float
    seed_base: int


PROFILES = {
    "normal": Profile((10.0, 95.0), (150.0, 400.0), (0.001, 0.003, 0.005, 0.008), 0.3, 0.4, 1000),
    "hard": Profile((30.0, 120.0), (100.0, 350.0), (0.003, 0.006, 0.01), 0.5, 0.6, 5000),
}
MARGIN = 120.0  # m of survey area around the pipe


def site(k: int, profile: Profile) -> dict[str, Any]:
    rng = np.random.default_rng(profile.seed_base + k)
    legs = int(rng.integers(1, 4))
    heading = math.radians(rng.uniform(0.0, 360.0))
    point = np.zeros(2)
    points = [point.copy()]
    for leg in range(legs):
        if leg:
            heading += math.radians(float(rng.choice([-1.0, 1.0])) * rng.uniform(*profile.bend_deg))
        point = point + rng.uniform(*profile.leg_m) * np.array([math.cos(heading), math.sin(heading)])
        points.append(point.copy())
    pts = np.array(points)
    rows = rng.uniform(0.0, 180.0)
    b = math.radians(rows)
    along, right = np.array([math.cos(b), math.sin(b)]), np.array([-math.sin(b), math.cos(b)])
    u, v = pts @ along, pts @ right
    corner = (u.min() - MARGIN) * along + (v.min() - MARGIN) * right
    start = corner - 60.0 * along
    depth = float(rng.uniform(15.0, 60.0))
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    buried = []
    if rng.random() < profile.buried_p:
        s0 = float(rng.uniform(0.2, 0.7) * length)
        buried = [{"start": round(s0, 1), "end": round(s0 + float(rng.uniform(10.0, 40.0)), 1), "burial": 1.0}]
    current, current_dir = rng.uniform(0.0, profile.current_max), rng.uniform(0.0, 2.0 * math.pi)
    drift = float(rng.choice(profile.drifts))
    return {
        "name": f"random-{k}",
        "origin": {"lat": float(rng.uniform(-60.0, 60.0)), "lon": float(rng.uniform(-170.0, 170.0))},
        "seabed": {"kind": "constant", "depth": round(depth, 1)},
        "pipelines": [{"name": "pipe", "points": [[round(float(n), 1), round(float(e), 1)] for n, e in pts],
                       "diameter": round(float(rng.uniform(0.3, 1.0)), 2), "buried": buried}],
        "survey_area": {"north": round(float(corner[0]), 1), "east": round(float(corner[1]), 1),
                        "bearing": round(float(rows), 1), "length": round(float(u.max() - u.min() + 2 * MARGIN), 1),
                        "width": round(float(v.max() - v.min() + 2 * MARGIN), 1)},
        "current": {"north": round(float(current * math.cos(current_dir)), 3),
                    "east": round(float(current * math.sin(current_dir)), 3)},
        "vehicle": {"start": [round(float(start[0]), 1), round(float(start[1]), 1)], "start_heading": round(float(rows), 1),
                    "navigation": {"drift_fraction": drift, "random_walk": 0.01, "gps_sigma": 1.0}},
        "mission": {"survey_hstep": 80.0, "max_mission_time": 30000.0},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--count", type=int, default=28)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--profile", choices=sorted(PROFILES), default="normal")
    ap.add_argument("--pipelines", choices=["first", "all"], default=None,
                    help="write mission.pipelines (default: left out, so the mission's default, all)")
    ap.add_argument("--drift", type=float, default=None,
                    help="every site's navigation drift fraction instead of the profile's draw (an INS without "
                         "DVL: 0.02-0.05); the rest of each site is the same as without it")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for k in range(args.first, args.first + args.count):
        sc = site(k, PROFILES[args.profile])
        if args.pipelines is not None:
            sc["mission"]["pipelines"] = args.pipelines
        tag = ""
        if args.drift is not None:
            sc["vehicle"]["navigation"]["drift_fraction"] = args.drift
            tag = f"_drift{args.drift:g}"
        (args.out / f"{args.profile}_{k:02d}{tag}.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
    print(f"{args.count} {args.profile} sites in {args.out}")


if __name__ == "__main__":
    main()
