"""The mission run loop: backend steps → sensors → perception → blackboard → tree → maneuvers.

One tick of the tree every ``1 / tick_rate_hz`` seconds; between ticks the backend advances in
simulation steps and the sensors sample the sensor pose. :class:`MissionRun` keeps the loop; the
run folder's streaming files are :class:`~pipeinspect.mission.outputs.RunOutputs` (all closed on
any exit), metrics.json is :func:`~pipeinspect.mission.run_metrics.run_metrics`, and the progress
bar, the report and the live view are observers. The summary files are written at the end, also
when something fails mid-run, so nothing recorded is lost.
"""

from __future__ import annotations

import json
import math
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from pipeinspect.backend import VehicleBackend
from pipeinspect.config.loader import dump_scenario
from pipeinspect.config.scenario import Scenario
from pipeinspect.guidance.maneuvers import StationKeeping, ZUnits
from pipeinspect.mission import keys
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.keys import END_HOLD, FAILSAFE_HOLD
from pipeinspect.mission.lag import TickLag
from pipeinspect.mission.metrics import ImagedPipe, PathSample, StoredPoint
from pipeinspect.mission.observers import default_observers
from pipeinspect.mission.options import RunOptions
from pipeinspect.mission.outputs import RunOutputs, write_pipeline_estimate
from pipeinspect.mission.run_metrics import run_metrics
from pipeinspect.mission.tracker import PipeTracker
from pipeinspect.mission.tree import build_mission_tree
from pipeinspect.observer import RunObserver, TickState
from pipeinspect.perception.history import StateHistory
from pipeinspect.record.trajectory import TrajectoryWriter
from pipeinspect.report import timeline
from pipeinspect.sim.simulator import Simulator
from pipeinspect.world.world import World

__all__ = ["MissionRun", "RunOptions", "Timers", "mission_run", "run_mission", "simulator_seed"]


@dataclass
class Timers:
    """Wall seconds spent per part of the loop (reported in metrics.json)."""

    backend: float = 0.0
    perception: float = 0.0
    camera: float = 0.0
    tree: float = 0.0
    recording: float = 0.0
    parts: dict[str, float] = field(default_factory=dict)


@dataclass
class LoopState:
    """Where the loop is: step and tick counts, the phase, what the last tick logged, wall clocks."""

    step: int = 0
    ticks: int = 0
    phase: str = str(keys.Phase.SEARCH)
    next_cam: float = 0.0
    last_status: dict[str, str] = field(default_factory=dict)
    last_active: set[str] = field(default_factory=set)
    last_vars: dict[str, Any] = field(default_factory=dict)
    was_lost: bool = True
    t_backend: float = 0.0  # wall s of the reference loop's parts …
    t_perc: float = 0.0
    t_cam: float = 0.0
    t_tree: float = 0.0
    fast: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # … and backend, perception, camera of the fast path


class MissionRun:
    def __init__(
        self, scenario: Scenario, options: RunOptions, base_dir: Path | None = None,
        tree_builder: Callable[[MissionContext], py_trees.behaviour.Behaviour] = build_mission_tree,
        observers: Sequence[RunObserver] = (),
    ) -> None:
        self.scenario = scenario
        self.opt = options
        self.out = options.out
        if options.record:
            from pipeinspect.mission.recording import check_recording_free

            check_recording_free(self.out, options.record, scenario, options.seed)
        self.out.mkdir(parents=True, exist_ok=True)
        dump_scenario(scenario, self.out / "config.yaml")
        seeds = np.random.SeedSequence(options.seed).spawn(4)
        self.world = World(scenario, base_dir)
        self.backend: VehicleBackend = self._make_backend(seeds[0])
        self.faults = self.backend.faults
        self.perception = self._make_perception(np.random.default_rng(seeds[1]))
        self.camera = self._make_camera()
        self.imaged = ImagedPipe()
        self.ctx = MissionContext(self.backend, scenario, detections=self.perception,
                                  namespace=f"/mission_{id(self)}")
        self.root = tree_builder(self.ctx)
        self.nodes = list(self.root.iterate())
        self._snapshot_keys = [(n.name, f"{n.name}.status", f"{n.name}.active") for n in self.nodes]
        self._var_paths = [
            (key, f"{self.ctx.namespace}/{key}")
            for key in (*keys.INPUT_KEYS, keys.PHASE, keys.STATUS, keys.FAILSAFE_FIRED, keys.REVERSED, keys.PIPE_LOST)
        ]
        self.bb = py_trees.blackboard.Client(name="run", namespace=self.ctx.namespace)
        for key in keys.ALL_KEYS:
            self.bb.register_key(key, access=py_trees.common.Access.READ)
        self.timers = Timers()
        self.monitor = self._make_monitor()
        self.lag = TickLag()
        self.outputs: RunOutputs | None = None  # opened by run(), closed when it ends
        # What the run keeps as it goes (outside the mission: the truth side is the run's, not the tree's).
        self.loop = LoopState()
        self.outcome = "time limit"  # how the loop ended: end | failsafe | time limit | link_lost | error
        self.error: str | None = None
        self.errors: list[dict[str, Any]] = []
        self.sk_since: float | None = None
        self.mission_time: float | None = None
        self.phases_seen: list[str] = []
        self.phase_timeline: list[timeline.Segment] = []  # the phases over time, pop-ups apart (metrics, report)
        self.path: list[PathSample] = []
        # Truth side of each detection (t, stored north/east, true north/east): outside the mission.
        self.truth_history = StateHistory(maxlen=6000)
        self.det_truth: dict[float, list[tuple[float, float, float, float]]] = {}
        self.lost_events: list[tuple[float, float, float]] = []  # vehicle (t, north, east) at the last detection
        self.metrics: dict[str, Any] = {}
        self.observers: list[RunObserver] = [*default_observers(self), *observers]

    # -- construction -------------------------------------------------------------------
    def _make_backend(self, seed: np.random.SeedSequence) -> VehicleBackend:
        if self.opt.backend == "imc":
            from pipeinspect.config.loader import ConfigError
            from pipeinspect.imc.backend import ImcBackend, VehicleLinkError

            if self.opt.progress:  # the wait can be long: say what it waits for
                print(f"waiting up to {self.opt.imc_timeout:g} s for the vehicle's EstimatedState from "
                      f"{self.opt.imc_host}:{self.opt.imc_port} (DUNE or `pipeinspect serve-imc`) ...",
                      file=sys.stderr, flush=True)
            try:
                return ImcBackend.for_scenario(self.scenario, self.opt.imc_host, self.opt.imc_port, world=self.world,
                                               lockstep=self.opt.imc_lockstep, timeout=self.opt.imc_timeout)
            except VehicleLinkError as err:  # no vehicle there, or not the one asked for: one error line
                raise ConfigError(str(err)) from None
        sim = Simulator(self.scenario, world=self.world)
        sim.reset(simulator_seed(seed))
        return sim

    def _make_perception(self, rng: np.random.Generator) -> Any:
        from pipeinspect.mission.perception_io import OracleDetections, SonarDetectorPerception

        if self.opt.perception == "oracle":
            return OracleDetections(self.world, self.scenario, rng, self.faults, rate_hz=self.scenario.perception.rate_hz)
        return SonarDetectorPerception(self.world, self.scenario, rng, self.faults, model=self.opt.detector_model)

    def _make_camera(self) -> Any:
        from pipeinspect.sensors.camera import DownwardCamera
        from pipeinspect.world.texture import SeabedTexture

        texture = SeabedTexture(self.scenario.seabed, self.scenario.seabed.texture_seed)
        return DownwardCamera(self.world, self.scenario.sensors.camera, texture)

    def _open_outputs(self) -> RunOutputs:
        opener = None
        if self.opt.record:
            from pipeinspect.mission.recording import open_recorder

            def opener() -> Any:
                return open_recorder(self)
        return RunOutputs(self.out, self.world.frame, opener, lambda text: self._note_error("recording", text))

    @property
    def recorder(self) -> Any:
        """The recorder while the run records (None without ``--record``, or after a write failed)."""
        return self.outputs.recorder if self.outputs is not None else None

    def _make_monitor(self) -> Any:
        from pipeinspect.mission.monitoring import mission_monitor

        return mission_monitor()

    # -- the loop -----------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Fly the mission to its end (or the time limit, a tree error, a dead link); write the run folder."""
        wall0 = time.perf_counter()
        self.outputs = outputs = self._open_outputs()
        self._notify("on_start")
        try:
            with outputs:
                self._loop(outputs)
        finally:
            metrics = self._finish(time.perf_counter() - wall0)
        return metrics

    def _loop(self, outputs: RunOutputs) -> None:
        sc, dt = self.scenario, self.scenario.time_step
        limit = self.opt.time_limit(sc)
        steps_per_tick = max(1, round(1.0 / (sc.mission.tick_rate_hz * dt)))
        cam_period = 1.0 / sc.sensors.camera.rate_hz
        loop = self.loop
        # The fast path inlines the built-in simulator's steps (same numbers); it needs no per-step observer.
        per_step = [o for o in self.observers if type(o).on_step is not RunObserver.on_step]
        fast = self.opt.fast and isinstance(self.backend, Simulator) and self.recorder is None and not per_step
        while self.backend.time < limit:
            if self._link_dead():
                break
            if fast:  # the same steps as _reference_steps, inlined (see _fast_steps)
                loop.step, loop.next_cam = self._fast_steps(steps_per_tick, loop.step, loop.next_cam, cam_period,
                                                            outputs.trajectory, loop.phase)
            else:
                self._reference_steps(steps_per_tick, dt, cam_period, outputs.trajectory)
            if self._tick(outputs):
                break

    def _reference_steps(self, n: int, dt: float, cam_period: float, traj: TrajectoryWriter) -> None:
        """``n`` backend steps with their sensors, perception, camera, trajectory, recorder and observers."""
        loop = self.loop
        for _ in range(n):
            a = time.perf_counter()
            # advance(dt) is one step of the simulator (its time step is dt); another backend lets dt pass its own way.
            self.backend.advance(dt)
            b = time.perf_counter()
            loop.t_backend += b - a
            loop.step += 1
            truth, est = self.backend.sensor_pose(), self.backend.estimated_state()
            if truth is None or est is None:
                continue
            # A remote vehicle's clock can step back when its link resumes after an extrapolated
            # silence: such a pose is no newer truth, and must not end the mission.
            if not len(self.truth_history) or truth.t >= self.truth_history.span[1]:
                self.truth_history.add(truth)
            try:
                self.perception.on_step(truth, est)
            except Exception:  # a perception fault must not end the mission
                self._note_error("perception", traceback.format_exc())
            c = time.perf_counter()
            loop.t_perc += c - b
            if self.ctx.camera_on and truth.t >= loop.next_cam:
                loop.next_cam = truth.t + cam_period
                self._camera(truth)
            loop.t_cam += time.perf_counter() - c
            if loop.step % max(1, round(1.0 / dt)) == 0:
                kind = self.backend.maneuver_state().kind
                traj.write(truth, est, self.backend.fuel_level() or 0.0, kind)
                self.path.append(PathSample(truth.t, truth.north, truth.east, est.north, est.east, kind, loop.phase,
                                            self.ctx.camera_on))
            if self.recorder is not None:
                self._record(self.recorder.step, truth, est)
            if self.observers:
                self._notify("on_step", truth, est)

    def _tick(self, outputs: RunOutputs) -> bool:
        """Hand the pending detections over, tick the tree once, log what changed; True: the loop ends."""
        loop = self.loop
        b = time.perf_counter()
        pending = list(self.perception.pending)
        if self.recorder is not None:
            self._record(self.recorder.detections, self.backend.time, pending)
        for det in pending:
            tn, te = self._true_position(det)
            outputs.detection(det, tn, te)
        try:
            # The tick generator yields exactly the nodes ticked: the model's ".active".
            active = {node.name for node in self.root.tick()}
        except Exception:
            self._note_error("tree", traceback.format_exc())
            self._emergency_stop()
            self.outcome = "error"
            return True
        loop.t_tree += time.perf_counter() - b
        self.lag.observe(self.backend)
        loop.ticks += 1
        now = self.backend.time
        statuses = {n.name: n.status.value for n in self.nodes}
        variables = self._model_vars()
        changed = {k: v for k, v in statuses.items() if loop.last_status.get(k) != v}
        entry = tick_log_entry(loop.ticks, now, changed, active, loop.last_active, variables, loop.last_vars)
        if entry is not None:
            outputs.tree_entry(entry)
        if self.monitor is not None:
            self.monitor.observe(self._snapshot(statuses, active, variables))
        if self.recorder is not None:
            self._record(self.recorder.tree, now, changed)
        loop.last_status, loop.last_active, loop.last_vars = statuses, active, variables
        phase = loop.phase = str(self.bb.get(keys.PHASE))
        lost_now = bool(variables.get(keys.PIPE_LOST))
        if lost_now and not loop.was_lost and phase == keys.Phase.TRACK:
            self._note_lost()
        loop.was_lost = lost_now
        if not self.phases_seen or self.phases_seen[-1] != phase:
            self.phases_seen.append(phase)
        timeline.extend(self.phase_timeline, now,
                        timeline.phase_label(phase, self.backend.maneuver_state().kind,
                                             bool(variables.get(keys.FAILSAFE_FIRED))))
        if self.observers:
            self._notify("on_tick", TickState(loop.ticks, now, phase, active, statuses, changed, variables, pending))
        return self._finished(active, now)

    def _finish(self, wall: float) -> dict[str, Any]:
        """After the loop (the outputs closed): metrics, summary files, observers' end, the backend closed."""
        loop = self.loop
        fb, fp, fc = loop.fast
        self.timers = Timers(loop.t_backend + fb, loop.t_perc + fp, loop.t_cam + fc, loop.t_tree)
        if self.phase_timeline:
            self.phase_timeline[-1].t1 = self.backend.time
        try:
            metrics = run_metrics(self, wall, loop.ticks)
            self._write_results(metrics)
            self._notify("on_end", metrics)
            if self.errors:  # an observer that failed at the end is on record too
                (self.out / "errors.json").write_text(json.dumps(self.errors, indent=2))
        finally:
            self.backend.close()
        return metrics

    def _fast_steps(self, n: int, step: int, next_cam: float, cam_period: float, traj: TrajectoryWriter,
                    phase: str) -> tuple[int, float]:
        """``n`` simulator steps with their sensors, as :meth:`_reference_steps` does them,
        with the per-step overhead taken out: one estimate object, attribute look-ups hoisted,
        clocks read once per call (no recorder and no per-step observer are attached). Returns the
        new step count and next camera time."""
        sim = self.backend
        assert isinstance(sim, Simulator)
        a = time.perf_counter()
        t_cam = 0.0
        truth, est = sim.truth, sim.estimate
        history_add, on_step = self.truth_history.add, self.perception.on_step
        log_every = max(1, round(1.0 / sim.dt))
        camera_on = self.ctx.camera_on
        for _ in range(n):
            sim.step_fast()
            step += 1
            history_add(truth)
            try:
                on_step(truth, est)
            except Exception:  # a perception fault must not end the mission
                self._note_error("perception", traceback.format_exc())
            if camera_on and truth.t >= next_cam:
                next_cam = truth.t + cam_period
                c = time.perf_counter()
                self._camera(truth)  # the frame feeds the inspection's cross-track correction and the report
                t_cam += time.perf_counter() - c
            if step % log_every == 0:
                kind = sim.executor.kind
                traj.write(truth, est, sim.battery.percent, kind)
                self.path.append(PathSample(truth.t, truth.north, truth.east, est.north, est.east, kind, phase,
                                            camera_on))
        # Without per-step clocks the chunk's time counts as backend (perception included), less the camera.
        self.loop.fast[0] += time.perf_counter() - a - t_cam
        self.loop.fast[2] += t_cam
        return step, next_cam

    def _snapshot(self, statuses: dict[str, str], active: set[str], variables: dict[str, Any]) -> dict[str, Any]:
        """``verification.counterexample.real_tree_snapshot``'s vocabulary, built from the statuses the
        tree log already collected, with the key strings made once (this runs every tick)."""
        snap: dict[str, Any] = dict(variables)
        for name, status_key, active_key in self._snapshot_keys:
            snap[status_key] = statuses[name]
            snap[active_key] = name in active
        return snap

    def _link_dead(self) -> bool:
        """The vehicle link is gone for good (silent past the backend's timeout and grace): the
        run ends ``link_lost`` instead of flying on an extrapolated clock until the time limit."""
        if not getattr(self.backend, "link_dead", False):
            return False
        self.outcome = "link_lost"
        silent = float(getattr(self.backend, "silent_for", 0.0))
        self.error = f"vehicle link lost: no message from the vehicle for {silent:.1f} s (wall)"
        return True

    def _finished(self, active: set[str], now: float) -> bool:
        for node, hold, outcome in (("end_station_keeping", END_HOLD, "end"),
                                    ("stationKeepingTask", FAILSAFE_HOLD, "failsafe")):
            if node in active:
                if self.sk_since is None:
                    self.sk_since = now
                    self.mission_time = now
                if now - self.sk_since >= hold:
                    self.outcome = outcome
                    return True
                return False
        self.sk_since = None
        return False

    def _note_lost(self) -> None:
        tr = self.tracker()
        if tr is None or tr.last_fresh_time is None or not self.path:
            return
        t_last = tr.last_fresh_time
        row = min(self.path, key=lambda r: abs(r.t - t_last))
        self.lost_events.append((row.t, row.north, row.east))

    def _camera(self, truth: Any) -> None:
        if self.opt.images:
            frame = self.camera.render(truth)
            along = frame.pipe_along
            if self.recorder is not None:
                self._record(self.recorder.camera, truth.t, frame)
            if self.observers:
                self._notify("on_camera", truth.t, frame)
        else:
            along = self.camera.visible_pipe(truth)
        for name, values in along.items():
            self.imaged.add(name, values)
        self._camera_sighting(truth, frame if self.opt.images else None, along)

    def _camera_sighting(self, truth: Any, frame: Any, along: dict[str, Any]) -> None:
        """Where the camera sees the pipe, for the inspection's cross-track correction."""
        from pipeinspect.perception.camera_offset import sighting_from_pixels, sighting_from_visible

        mount = self.scenario.sensors.camera.mount_forward_m
        if frame is not None:
            rows, cols, depths = frame.pipe_pixels
            sighting = sighting_from_pixels(truth.t, rows, cols, depths, frame.K, mount)
        else:
            sighting = sighting_from_visible(self.world, truth, along, mount)
        if sighting is not None:
            self.ctx.camera_sightings.append(sighting)

    def _model_vars(self) -> dict[str, Any]:
        # Read the storage directly: this is logging, outside the tree, on the hot path.
        storage = py_trees.blackboard.Blackboard.storage
        out: dict[str, Any] = {}
        for key, path in self._var_paths:
            value = storage.get(path)
            value = getattr(value, "value", value)
            out[key] = bool(value) if isinstance(value, (bool, np.bool_)) else value
        return out

    def _record(self, method: Callable[..., None], *args: Any) -> None:
        """Recording is best effort: a failing writer is noted, the mission goes on."""
        try:
            method(*args)
        except Exception:
            self._note_error("recording", traceback.format_exc())
            if self.outputs is not None:
                self.outputs.drop_recorder()

    def _notify(self, hook: str, *args: Any) -> None:
        """Call ``hook`` on every observer; one that raises is noted and dropped, the mission goes on."""
        for obs in list(self.observers):
            try:
                getattr(obs, hook)(self, *args)
            except Exception:
                self._note_error(f"observer {type(obs).__name__}", traceback.format_exc())
                self.observers.remove(obs)

    def _note_error(self, where: str, text: str) -> None:
        self.errors.append({"where": where, "t": self.backend.time, "traceback": text})
        if self.error is None:
            self.error = f"{where}: {text.strip().splitlines()[-1]}"

    def _emergency_stop(self) -> None:
        est = self.backend.estimated_state()
        if est is not None:
            lat, lon = self.world.frame.latlon(est.north, est.east)
            self.backend.execute(StationKeeping(math.radians(lat), math.radians(lon), 0.0, ZUnits.DEPTH, 20.0, 0.0))

    # -- results ------------------------------------------------------------------------
    def tracker(self) -> PipeTracker | None:
        return self.bb.get(keys.TRACKER) if self.bb.exists(keys.TRACKER) else None

    def stored_positions(self) -> np.ndarray:
        tr = self.tracker()
        pts = [tr.surveyed(p) for p in tr.survey_result()] if tr else []
        return np.array(pts, dtype=float).reshape(-1, 2)

    def _true_position(self, det: Any) -> tuple[float, float]:
        """Where a detection really was: the TRUE pose at its ping displaced by its ground range on
        its side (the mission stored it from the estimated pose). Kept by the run, not the mission."""
        try:
            pose = self.truth_history.at(float(det.t))
        except LookupError:
            return float(det.north), float(det.east)
        g = float(getattr(det, "ground_range", 0.0))
        sign = -1.0 if getattr(det, "side", "starboard") == "port" else 1.0
        tn = pose.north - sign * g * math.sin(pose.psi)
        te = pose.east + sign * g * math.cos(pose.psi)
        self.det_truth.setdefault(round(float(det.t), 3), []).append((float(det.north), float(det.east), tn, te))
        return tn, te

    def stored_points(self) -> list[StoredPoint]:
        """The survey's track (:meth:`PipeTracker.survey_result`, where the survey puts each position) with
        the true position of the detection each came from (matched by ping time, then nearest: a
        position the mission corrected afterwards still finds its detection)."""
        tr = self.tracker()
        if tr is None:
            return []
        out = []
        for p in tr.survey_result():
            sn, se = tr.surveyed(p)
            cands = self.det_truth.get(round(float(p.t), 3))
            if cands:
                _, _, tn, te = min(cands, key=lambda c: math.hypot(c[0] - p.north, c[1] - p.east))
            else:  # not from a detection (the inspection's camera): its surveyed place is all we know
                tn, te = sn, se
            out.append(StoredPoint(float(p.t), float(sn), float(se), tn, te))
        return out

    def mission_reason(self) -> str | None:
        """Why the mission says it ended early, when its tree writes one (``keys.END_REASON``)."""
        key = getattr(keys, "END_REASON", None)
        if key is None or not self.bb.exists(key):
            return None
        value = self.bb.get(key)
        return str(value) if value else None

    def _write_results(self, metrics: dict[str, Any]) -> None:
        tr = self.tracker()
        in_track = {id(p) for p in tr.survey_result()} if tr else set()
        write_pipeline_estimate(self.out / "pipeline_estimate.csv",
                                tr.surveyed_positions(self.world.frame.latlon) if tr else [],
                                [id(p) in in_track for p in tr.positions] if tr else [])
        if self.errors:
            (self.out / "errors.json").write_text(json.dumps(self.errors, indent=2))
        (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2))
        self.metrics = metrics
        if self.opt.plots:
            try:
                from pipeinspect.report.plots import write_run_plots

                write_run_plots(self)
            except Exception:  # plots are a convenience: never lose the run over them
                (self.out / "plot_error.txt").write_text(traceback.format_exc())


def tick_log_entry(tick: int, now: float, changed: dict[str, str], active: set[str], last_active: set[str],
                   variables: dict[str, Any], last_vars: dict[str, Any]) -> dict[str, Any] | None:
    """The tree log's line for one tick: the statuses, active nodes and model variables that changed
    (None when nothing did)."""
    entry: dict[str, Any] = {"tick": tick, "t": round(now, 2)}
    if changed:
        entry["status"] = changed
    if active != last_active:
        entry["active_on"] = sorted(active - last_active)
        entry["active_off"] = sorted(last_active - active)
    var_changes = {k: v for k, v in variables.items() if last_vars.get(k) != v}
    if var_changes:
        entry["vars"] = var_changes
    return entry if len(entry) > 2 else None


def simulator_seed(seed: int | np.random.SeedSequence) -> int:
    """The seed ``run --seed N`` gives its simulator (``serve-imc --seed`` this to fly the same vehicle)."""
    seq = np.random.SeedSequence(seed).spawn(4)[0] if isinstance(seed, int) else seed
    return int(seq.generate_state(1)[0])


def mission_run(scenario: Scenario, options: RunOptions, base_dir: Path | None = None,
                observers: Sequence[RunObserver] = ()) -> MissionRun:
    """The run ``options`` ask for: the adaptive tree, or the predefined plan's (``options.plan``)."""
    if options.plan == "predefined":
        from pipeinspect.mission.predefined import build_predefined_tree

        return MissionRun(scenario, options, base_dir, tree_builder=build_predefined_tree, observers=observers)
    return MissionRun(scenario, options, base_dir, observers=observers)


def run_mission(scenario: Scenario, options: RunOptions, base_dir: Path | None = None,
                observers: Sequence[RunObserver] = ()) -> dict[str, Any]:
    """Fly ``scenario`` with ``options``; ``observers`` watch it (e.g. the live view). Returns the metrics."""
    return mission_run(scenario, options, base_dir, observers).run()
