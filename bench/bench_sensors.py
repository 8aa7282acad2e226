"""Sensor throughput on one core: side-scan ms/ping (2 × 1000 samples) and camera ms/frame.

Run: .venv/bin/python bench/bench_sensors.py  — prints figures; never asserted in tests.
Each figure is the best of a few repeats, as wall time and as this process's CPU time (BLAS
pinned to one thread): on a shared machine the CPU time is the fairer one-core figure.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import math  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

from pipeinspect.config.scenario import Scenario  # noqa: E402
from pipeinspect.vehicle.state import VehicleState  # noqa: E402
from pipeinspect.world.texture import SeabedTexture  # noqa: E402
from pipeinspect.world.world import World  # noqa: E402


def scenario(samples: int) -> Scenario:
    return Scenario.model_validate({
        "origin": {"lat": 41.185, "lon": -8.7062},
        "seabed": {"kind": "slope", "depth": 30.0, "slope_north": 0.002},
        "pipelines": [{"name": "p", "points": [[0.0, 0.0], [300.0, 20.0], [600.0, 0.0]],
                       "buried": [{"start": 100.0, "end": 140.0}]}],
        "survey_area": {"north": 0.0, "east": -100.0, "length": 600.0, "width": 200.0},
        "sensors": {"sidescan": {"samples_per_side": samples, "range": 50.0}},
    })


def track(n: int, speed: float = 1.5, rate: float = 10.0, alt: float = 8.0) -> list[VehicleState]:
    out = []
    for i in range(n):
        t = i / rate
        out.append(VehicleState(t=t, north=20.0 + speed * t, east=18.0, depth=30.0 + 0.002 * (20 + speed * t) - alt,
                                altitude=alt, psi=0.0, u=speed))
    return out


def best_of(fn: Callable[[], object], repeats: int = 5) -> tuple[float, float]:
    """(best wall seconds, best process-CPU seconds) over ``repeats`` calls."""
    wall = cpu = math.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def fmt(pair: tuple[float, float], n: int, unit: str) -> str:
    return f"{pair[0] / n * 1e3:7.3f} ms/{unit} wall, {pair[1] / n * 1e3:7.3f} ms/{unit} cpu"


def bench_sonar() -> None:
    from pipeinspect.sensors.sidescan import SideScanSonar

    for samples in (500, 1000):
        sc = scenario(samples)
        world = World(sc)
        tex = SeabedTexture(sc.seabed, 7)
        sss = SideScanSonar(world, sc.sensors.sidescan, tex, np.random.default_rng(0))
        poses = track(256)
        sss.pings(poses[:32])
        block = best_of(lambda s=sss, ps=poses: s.pings(ps), 3)
        single = best_of(lambda s=sss, ps=poses: [s.ping(p) for p in ps[:64]], 3)
        print(f"side-scan 2 x {samples:4d} samples: blocks of pings {fmt(block, len(poses), 'ping')}; "
              f"one at a time {fmt(single, 64, 'ping')}")


def bench_camera() -> None:
    try:
        from pipeinspect.sensors.camera import DownwardCamera
    except ImportError:
        return
    sc = scenario(1000)
    world = World(sc)
    tex = SeabedTexture(sc.seabed, 7)
    cam = DownwardCamera(world, sc.sensors.camera, tex, rng=np.random.default_rng(0))
    poses = [VehicleState(t=i * 0.5, north=20.0 + 0.5 * i, east=1.4, depth=27.0, altitude=3.0, psi=0.07)
             for i in range(20)]
    _ = cam.render(poses[0]).rgb  # warm-up (the colour is shaded when read)
    frame = best_of(lambda: [cam.render(p).rgb for p in poses], 3)  # the colour is shaded when read
    unread = best_of(lambda: [cam.render(p) for p in poses], 3)
    vis = best_of(lambda: [cam.visible_pipe(p) for p in poses], 3)
    w, h = sc.sensors.camera.width, sc.sensors.camera.height
    print(f"camera {w}x{h} rgb+segmentation+depth: {fmt(frame, len(poses), 'frame')}")
    print(f"camera, rgb never read (the mission's own use): {fmt(unread, len(poses), 'frame')}")
    print(f"camera visible_pipe (no images):      {fmt(vis, len(poses), 'call')}")


if __name__ == "__main__":
    bench_sonar()
    bench_camera()
