"""Adapter from the run loop to :class:`pipeinspect.record.Recorder` (``--record mimir,rosbag``).

The run loop hands over simulator states, sonar pings, camera frames, detections and tree
statuses; this turns them into the recorder's plain-data calls and adds the IMU and
altimeter, sampled at the simulation step (the fastest rate the simulator resolves).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeinspect.config.errors import ConfigError
from pipeinspect.config.scenario import Scenario
from pipeinspect.record import CameraInfo, Recorder
from pipeinspect.record.sinks import existing_recording
from pipeinspect.sensors.altimeter import Altimeter
from pipeinspect.sensors.camera import LABELS
from pipeinspect.sensors.imu import Imu
from pipeinspect.vehicle.state import VehicleState

if TYPE_CHECKING:
    from pipeinspect.mission.run import MissionRun


def recording_names(scenario: Scenario, seed: int) -> dict[str, str]:
    """The MIMIR dataset / sequence / track / vehicle names of a run's recording."""
    return {"dataset": "pipeinspect", "sequence": scenario.name, "track": f"seed{seed}", "vehicle": "lauv"}


def check_recording_free(out: Path, formats: frozenset[str], scenario: Scenario, seed: int) -> None:
    """Refuse, before the run writes anything, to record over an earlier recording in ``out``."""
    why = existing_recording(out, formats, **recording_names(scenario, seed))
    if why is not None:
        raise ConfigError(f"--record: {why} (an earlier recording in {out}); use a fresh --out, or remove it")


class RunRecorder:
    def __init__(self, run: MissionRun) -> None:
        sc = run.scenario
        self.frame = run.world.frame
        self.origin = (sc.origin.lat, sc.origin.lon)
        self.dt = sc.time_step
        rng = np.random.default_rng(np.random.SeedSequence([run.opt.seed, 0x5EC]).generate_state(1)[0])
        self.imu = Imu(sc.sensors, rng)
        self.altimeter = Altimeter(sc.sensors.altimeter_sigma, rng)
        self.prev: VehicleState | None = None
        cam = run.camera
        step_rate = 1.0 / self.dt
        info = CameraInfo(sc.sensors.camera.width, sc.sensors.camera.height, np.asarray(cam.K), np.asarray(cam.T_BS),
                          sc.sensors.camera.rate_hz)
        names = recording_names(sc, run.opt.seed)
        self.rec = Recorder.open(
            run.out, set(run.opt.record), dataset=names["dataset"], sequence=names["sequence"], track=names["track"],
            vehicle=names["vehicle"], camera=info, imu_noise=self.imu.noise.sensor_yaml() if hasattr(self.imu, "noise") else {},
            sss_info={"range_m": sc.sensors.sidescan.range, "samples_per_side": sc.sensors.sidescan.samples_per_side,
                      "frequency_khz": sc.sensors.sidescan.frequency_khz},
            rates={"camera": sc.sensors.camera.rate_hz, "imu": step_rate, "pose": step_rate, "altimeter": step_rate,
                   "sss": sc.sensors.sidescan.ping_rate_hz, "tree": sc.mission.tick_rate_hz, "detections": 1.0},
            config=sc.model_dump(mode="json"), segmentation_labels=dict(LABELS),
        )
        listeners = getattr(run.perception, "ping_listeners", None)
        if listeners is not None:
            listeners.append(self.ping)

    def step(self, truth: VehicleState, est: VehicleState) -> None:
        t = truth.t
        if self.prev is not None:
            s = self.imu.sample(self.prev, truth, t - self.prev.t)
            self.rec.imu(t, s.accel, s.gyro)
        self.prev = truth.copy()
        a = self.altimeter.measure(truth)
        if math.isfinite(a.altitude):
            self.rec.altimeter(t, a.altitude, truth.depth)
        lat, lon = self.frame.latlon(truth.north, truth.east)
        self.rec.pose(t, truth, est, lat, lon, *self.origin)

    def ping(self, ping: Any) -> None:
        self.rec.sss(ping.t, ping.port, ping.starboard, ping.slant_range_max)

    def camera(self, t: float, frame: Any) -> None:
        self.rec.camera(t, frame.rgb, frame.segmentation, frame.depth)

    def detections(self, t: float, dets: list[Any]) -> None:
        if not dets:
            return
        out = []
        for d in dets:
            box = getattr(d, "box", None)
            out.append({"side": getattr(d, "side", ""), "slant_range": getattr(d, "slant_range", 0.0),
                        "ground_range": getattr(d, "ground_range", 0.0), "lat": d.lat, "lon": d.lon, "score": d.score,
                        "box": (box.x0, box.y0, box.x1, box.y1) if box is not None else (0.0, 0.0, 0.0, 0.0),
                        "ping_t": d.t})
        self.rec.detections(t, out)

    def tree(self, t: float, statuses: dict[str, str]) -> None:
        if statuses:
            self.rec.tree(t, statuses)

    def close(self) -> None:
        self.rec.close()


def open_recorder(run: MissionRun) -> RunRecorder:
    return RunRecorder(run)
