"""Detector, online-detection and oracle costs (one onnxruntime thread). Prints figures, asserts nothing.

    .venv/bin/python bench/bench_detector.py [--model PATH] [--repeats 300]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from pipeinspect.config.scenario import Scenario, SideScan
from pipeinspect.perception.detector import OnnxDetector
from pipeinspect.perception.history import StateHistory
from pipeinspect.perception.online import OnlineDetector
from pipeinspect.perception.oracle import OraclePerception
from pipeinspect.perception.tiles import normalise_tile
from pipeinspect.sensors.sidescan import Ping
from pipeinspect.training.dataset import DatasetConfig, generate
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.world import World


def timed(fn, repeats: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    for _ in range(min(20, repeats)):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--model", default=None)
    ap.add_argument("--repeats", type=int, default=300)
    args = ap.parse_args()
    det = OnnxDetector(args.model, threads=1)
    tiles = [t.image for t in generate(DatasetConfig(tiles=6, seed=77, split="test", track_pings=384))]
    i = iter(range(10**9))
    ms = timed(lambda: det.detect(tiles[next(i) % len(tiles)]), args.repeats)
    print(f"detect 256x256 tile, 1 thread: p50 {np.median(ms):.2f} ms  p90 {np.percentile(ms, 90):.2f} ms")
    both = OnnxDetector(args.model, threads=1, flip_average=True)
    ms_f = timed(lambda: both.detect(tiles[next(i) % len(tiles)]), args.repeats)
    print(f"detect with the flip average (`detector eval` / `detector run`): p50 {np.median(ms_f):.2f} ms  "
          f"p90 {np.percentile(ms_f, 90):.2f} ms ({np.median(ms_f) / np.median(ms):.2f}x the single pass)")
    ms2 = timed(lambda: det.detect_batch(tiles[:2]), args.repeats)
    print(f"detect_batch 2 tiles (one window, both sides): p50 {np.median(ms2):.2f} ms")
    ms_n = timed(lambda: normalise_tile(tiles[next(i) % len(tiles)]), args.repeats)
    print(f"  of which robust input normalisation: p50 {np.median(ms_n):.3f} ms per tile "
          f"({np.median(ms_n) / np.median(ms):.0%} of detect)")

    spec = SideScan(range=50.0, samples_per_side=500)
    hist = StateHistory(4000)
    online = OnlineDetector(det, spec, World(_scenario()).frame, hist, window_pings=256, stride_pings=20)
    rng = np.random.default_rng(0)
    pings = []
    for k in range(256 + 400):
        s = VehicleState(t=0.1 * k, north=0.15 * k, altitude=8.0)
        pings.append((Ping(s.t, rng.random(500, dtype=np.float32), rng.random(500, dtype=np.float32), 50.0, 500, s, s), s))
    t0 = time.perf_counter()
    for ping, s in pings:
        hist.add(s)
        online.add_ping(ping)
        online.poll()
    per_ping = (time.perf_counter() - t0) / len(pings) * 1e3
    print(f"online detector (window 256, stride 20): {per_ping:.3f} ms per ping = {per_ping * 10:.2f} ms per "
          f"simulated second at 10 pings/s ({1000 / (per_ping * 10):.0f}x real time for perception alone)")

    w = World(_scenario())
    oracle = OraclePerception(w, w.scenario.sensors.sidescan, w.frame, np.random.default_rng(1), 0.1, 0.01, 0.3)
    poses = [VehicleState(t=0.1 * k, north=0.15 * k, east=0.0, altitude=8.0, psi=math.radians(5.0)) for k in range(2000)]
    j = iter(range(10**9))
    ms_o = timed(lambda: oracle.observe(poses[(k := next(j) % 2000)], poses[k], poses[k].t), 2000)
    print(f"oracle observe: p50 {np.median(ms_o) * 1e3:.1f} us  p99 {np.percentile(ms_o, 99) * 1e3:.1f} us per call")


def _scenario() -> Scenario:
    return Scenario.model_validate({
        "origin": {"lat": 41.18, "lon": -8.70},
        "survey_area": {"north": 0, "east": 0, "length": 100, "width": 100},
        "pipelines": [{"points": [[-100, 18], [400, 30]], "diameter": 0.5}],
    })


if __name__ == "__main__":
    main()
