"""A mission run's options, typed: what the core takes (the CLI turns its flags into these)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pipeinspect.config.scenario import Scenario


@dataclass
class RunOptions:
    """How to fly a scenario; (scenario, seed) determine the run, the rest say where and how it is watched."""

    seed: int = 0
    out: Path = Path("runs/latest")
    perception: str = "detector"  # or "oracle"
    images: bool = True
    backend: str = "sim"  # or "imc"
    imc_host: str = "127.0.0.1"
    imc_port: int = 6002
    imc_lockstep: bool = False
    imc_timeout: float = 60.0  # s to wait for the vehicle's first EstimatedState
    record: frozenset[str] = frozenset()
    plan: str = "adaptive"  # or "predefined"
    max_time: float | None = None
    progress: bool = True
    plots: bool = True
    report: bool = True  # report.html in the run folder
    live: bool = False  # serve the run over the Foxglove WebSocket protocol
    live_port: int = 8765
    realtime: bool = False  # hold simulated time to wall time
    # The simulator's steps inlined (same results bit for bit); False keeps the reference loop.
    # Only for the built-in simulator without recording; anything else runs the reference loop.
    fast: bool = True
    detector_model: Path | None = None  # --perception detector: the ONNX model (None: the packaged default)

    def time_limit(self, scenario: Scenario) -> float:
        """The simulated-time limit (s): ``max_time`` when given, else the scenario's mission limit."""
        return self.max_time if self.max_time is not None else scenario.mission.max_mission_time
