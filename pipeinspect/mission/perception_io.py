"""Where the mission's detections come from in a run: sonar + detector, or the ground-truth oracle.

Both are fed every simulation step with the sensor pose (ground truth in simulation) and the
navigation estimate, and both georeference through the *estimated* state, so navigation
drift shows in the stored positions exactly as it would on a vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeinspect.backend import FaultSchedule
from pipeinspect.config.scenario import Scenario
from pipeinspect.mission.tracker import Detection
from pipeinspect.perception.georef import in_nadir_zone
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.world import World

PING_BLOCK = 32  # pings simulated together: the sonar is vectorised over blocks (side-scan data lags anyway)


@dataclass
class SonarDetectorPerception:
    """Side-scan pings at the ping rate → waterfall → ONNX detector → georeferenced detections."""

    world: World
    scenario: Scenario
    rng: np.random.Generator
    faults: FaultSchedule | None = None
    model: Path | None = None  # None: the packaged default
    keep_pings: int = 1200
    pending: list[Detection] = field(default_factory=list)
    all_detections: list[Any] = field(default_factory=list)
    ping_listeners: list[Callable[[Any], None]] = field(default_factory=list)

    def __post_init__(self) -> None:
        from pipeinspect.perception.detector import OnnxDetector
        from pipeinspect.perception.history import StateHistory
        from pipeinspect.perception.online import OnlineDetector
        from pipeinspect.sensors.sidescan import SideScanSonar, Waterfall
        from pipeinspect.world.texture import SeabedTexture

        spec = self.scenario.sensors.sidescan
        texture = SeabedTexture(self.scenario.seabed, self.scenario.seabed.texture_seed)
        self.sonar = SideScanSonar(self.world, spec, texture, self.rng)
        self.history = StateHistory(maxlen=4000)
        self.online = OnlineDetector(OnnxDetector(self.model, threads=1), spec, self.world.frame, self.history)
        self.period = 1.0 / min(spec.ping_rate_hz, self.sonar.max_ping_rate)
        self.next_ping = 0.0
        self.poses: list[tuple[VehicleState, VehicleState]] = []
        self.waterfall = Waterfall(max_pings=self.keep_pings)
        self.excerpt: tuple[Any, list[tuple[float, float, float, float, float]], str] | None = None
        self._excerpt_at = -(10**9)
        self.pings = 0

    def on_step(self, truth: VehicleState, est: VehicleState) -> None:
        self.history.add(est)
        if truth.t + 1e-9 < self.next_ping:
            return
        self.next_ping += self.period
        if self.faults is not None and not self.faults.sonar_available(truth.t):
            return
        self.poses.append((truth.copy(), est.copy()))
        if len(self.poses) >= PING_BLOCK:
            self.flush()

    def flush(self) -> None:
        if not self.poses:
            return
        pings = self.sonar.pings([p for p, _ in self.poses], [e for _, e in self.poses], copy=False)  # on_step's snapshots
        self.poses.clear()
        for ping in pings:
            for listener in self.ping_listeners:
                listener(ping)
            self.online.add_ping(ping)
            self.waterfall.append(ping)
            self.pings += 1
        new = [d for d in self.online.poll() if not in_nadir_zone(d.slant_range, d.ground_range)]
        self.pending.extend(new)
        self.all_detections.extend(new)
        if new and self.pings - self._excerpt_at >= self.keep_pings // 2:
            self._maybe_excerpt()

    def _maybe_excerpt(self) -> None:
        """Keep the waterfall window showing the most detector boxes, for the run's waterfall.png."""
        first = self.pings - len(self.waterfall)
        n = self.scenario.sensors.sidescan.samples_per_side
        boxes = []
        for d in self.all_detections[-200:]:
            box = getattr(d, "box", None)
            if box is None:
                continue
            r0, r1 = d.ping_index - (box.cy - box.y0) - first, d.ping_index + (box.y1 - box.cy) - first
            if r0 < 0 or r1 > len(self.waterfall):
                continue
            c0, c1 = (n - box.x1, n - box.x0) if d.side == "port" else (n + box.x0, n + box.x1)
            boxes.append((c0, r0, c1, r1, d.score))
        if self.excerpt is None or len(boxes) > len(self.excerpt[1]):
            self._excerpt_at = self.pings
            self.excerpt = (self.waterfall.image(np.float32), boxes,
                            f"pings {first}-{self.pings} (t {self.waterfall.pings[0].t:.0f}-{self.waterfall.pings[-1].t:.0f} s)")

    def poll(self) -> Sequence[Detection]:
        out, self.pending = self.pending, []
        return out


@dataclass
class OracleDetections:
    """Detections from ground truth with configured noise, misses and false alarms (fast campaigns)."""

    world: World
    scenario: Scenario
    rng: np.random.Generator
    faults: FaultSchedule | None = None
    rate_hz: float = 1.0
    pending: list[Detection] = field(default_factory=list)
    all_detections: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        from pipeinspect.perception.oracle import OraclePerception

        o = self.scenario.perception
        self.oracle = OraclePerception(self.world, self.scenario.sensors.sidescan, self.world.frame, self.rng,
                                       miss_rate=o.miss_rate, false_alarm_rate=o.false_alarm_rate,
                                       position_noise=o.position_noise,
                                       bearing_noise=math.radians(o.bearing_noise_deg))
        self.next_t = 0.0
        self.excerpt = None
        self.pings = 0

    def on_step(self, truth: VehicleState, est: VehicleState) -> None:
        if truth.t + 1e-9 < self.next_t:
            return
        self.next_t += 1.0 / self.rate_hz
        if self.faults is not None and not self.faults.sonar_available(truth.t):
            return
        new = list(self.oracle.observe(truth, est, truth.t))
        self.pending.extend(new)
        self.all_detections.extend(new)

    def flush(self) -> None:
        return

    def poll(self) -> Sequence[Detection]:
        out, self.pending = self.pending, []
        return out
