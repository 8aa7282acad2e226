"""Probabilistic verification: the mission's Markov model, its rates, calibration and the CLI."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeinspect.campaign.prediction import parse_sweep, transfer, with_field
from pipeinspect.config.loader import load_scenario
from pipeinspect.mission import keys
from pipeinspect.mission.rates import MISSION_SHAPE, calibrate, rates_from_scenario
from pipeinspect.mission.verification_model import mission_environment, mission_tree_and_environment
from pipeinspect.verification.model import build_model
from pipeinspect.verification.probabilistic import Chain, Rates, build_dtmc, check, load_pctl, parse_pctl

ROOT = Path(__file__).resolve().parents[2]
PCTL = load_pctl(ROOT / "properties" / "mission.pctl")


@pytest.fixture(scope="module")
def model():  # type: ignore[no-untyped-def]
    root, env, _ = mission_tree_and_environment()
    return build_model(root, env)


@pytest.fixture(scope="module")
def default_rates() -> Rates:
    return rates_from_scenario(load_scenario(ROOT / "scenarios" / "default.yaml"))


def test_rows_are_distributions_and_outcomes_exhaust(model, default_rates) -> None:  # type: ignore[no-untyped-def]
    dtmc = build_dtmc(model, MISSION_SHAPE, default_rates)
    assert dtmc.max_row_error < 1e-9
    sums = np.bincount(dtmc.rows, weights=dtmc.probs, minlength=dtmc.n_states)
    assert np.allclose(sums, 1.0)
    rep = check(model, MISSION_SHAPE, default_rates, PCTL)
    total = rep.value("p_completed") + rep.value("p_failsafe") + rep.value("p_no_pipeline")
    assert total == pytest.approx(1.0, abs=1e-6)  # every mission ends in exactly one of these
    assert 0.0 < rep.value("e_time_s") < default_rates.tick_s * 1e6


def _simulate(dtmc, labels, target: str, runs: int, rng: np.random.Generator, limit: int = 40_000):  # type: ignore[no-untyped-def]
    """Monte-Carlo over the DTMC's own arrays: P(F target) and E[ticks to 'stopped']."""
    starts = np.searchsorted(dtmc.rows, np.arange(dtmc.n_states + 1))
    cum = np.cumsum(dtmc.probs)
    hit, ticks = 0, []
    for _ in range(runs):
        s, t, seen = dtmc.initial[0], 0, False
        while t < limit:
            seen |= bool(labels[target][s])
            if labels["stopped"][s]:
                break
            a, b = starts[s], starts[s + 1]
            base = cum[a - 1] if a > 0 else 0.0
            k = int(np.searchsorted(cum[a:b], base + rng.random() * (cum[b - 1] - base), side="right"))
            s = int(dtmc.cols[a + min(k, b - a - 1)])
            t += 1
        hit += seen
        ticks.append(t)
    return hit / runs, float(np.mean(ticks))


def test_storm_agrees_with_monte_carlo_on_the_same_chain(model, default_rates) -> None:  # type: ignore[no-untyped-def]
    from pipeinspect.verification.probabilistic import label_masks

    # a harsher environment, so the fail-safe and partial branches carry weight
    inputs = dict(default_rates.inputs)
    inputs[keys.BATTERY_LOW_IN] = {"*/*/*": Chain(1.0 / 2000.0, 1.0)}
    rates = replace(default_rates, inputs=inputs)
    dtmc = build_dtmc(model, MISSION_SHAPE, rates)
    labels = label_masks(model, dtmc, PCTL.labels)
    rep = check(model, MISSION_SHAPE, rates, PCTL)
    p_mc, t_mc = _simulate(dtmc, labels, "failsafe", 400, np.random.default_rng(5))
    p_storm = rep.value("p_failsafe")
    assert 0.2 < p_storm < 0.9
    assert abs(p_mc - p_storm) < 4 * np.sqrt(p_storm * (1 - p_storm) / 400) + 0.01
    assert t_mc == pytest.approx(rep.value("e_time_s") / rates.tick_s, rel=0.12)


def test_a_wider_local_search_raises_success_and_time(model) -> None:  # type: ignore[no-untyped-def]
    """The ring local search ends when its pattern is flown: its reach (more rings) sets how long
    it lasts, hence how often a buried gap is taken for an end; the search timer does not."""
    base = load_scenario(ROOT / "scenarios" / "default.yaml")
    values = []
    for reach in (20.0, 110.0, 200.0):
        rep = check(model, MISSION_SHAPE, rates_from_scenario(with_field(base, "mission.local_search_reach", reach)), PCTL)
        values.append((rep.value("p_success"), rep.value("e_time_s")))
    assert values[0][0] < values[1][0] < values[2][0]
    assert values[0][1] < values[1][1] < values[2][1]
    timers = [check(model, MISSION_SHAPE, rates_from_scenario(with_field(base, "mission.search_timeout", t)), PCTL)
              for t in (40.0, 400.0)]
    assert timers[0].value("e_time_s") == pytest.approx(timers[1].value("e_time_s"))


def test_battery_fault_makes_failsafe_likely(model) -> None:  # type: ignore[no-untyped-def]
    fault = load_scenario(ROOT / "scenarios" / "battery_fault.yaml")
    clean = load_scenario(ROOT / "scenarios" / "default.yaml")
    p_fault = check(model, MISSION_SHAPE, rates_from_scenario(fault), PCTL).value("p_failsafe")
    p_clean = check(model, MISSION_SHAPE, rates_from_scenario(clean), PCTL).value("p_failsafe")
    assert p_fault > 0.5 > p_clean


def test_calibration_recovers_known_rates(tmp_path: Path, default_rates: Rates) -> None:
    """Synthetic tree logs in which the pipe is lost with probability 0.02 per tracking tick."""
    rng = np.random.default_rng(1)
    env = [e.name for e in mission_environment()]
    logs = []
    for run in range(20):
        lines = []
        lost = False
        base = {k: False for k in env} | {keys.PHASE: "track", keys.STATUS: "m_tracking", keys.REVERSED: False}
        for tick in range(1, 1001):
            if not lost and rng.random() < 0.02:
                lost = True
            elif lost and rng.random() < 0.3:
                lost = False
            vars_ = dict(base, **{keys.PIPE_LOST_IN: lost})
            lines.append(json.dumps({"tick": tick, "t": float(tick), "status": {}, "active_on": [], "active_off": [],
                                     "vars": vars_}))
        path = tmp_path / f"run{run}.jsonl"
        path.write_text("\n".join(lines) + "\n")
        logs.append(path)
    rates = calibrate(logs, default_rates, env)
    ch = rates.chain(keys.PIPE_LOST_IN, "track", "m_tracking", False)
    assert ch is not None
    assert ch.rise == pytest.approx(0.02, rel=0.15)
    assert ch.stay == pytest.approx(0.7, abs=0.05)
    assert "calibrated from 20 runs" in rates.source


def test_rates_file_round_trip_and_errors(tmp_path: Path, default_rates: Rates) -> None:
    path = tmp_path / "rates.yaml"
    default_rates.write(path)
    again = Rates.load(path)
    assert again.inputs == default_rates.inputs and again.timers == default_rates.timers
    path.write_text("inputs: {batteryLow: {'*/*/*': {rise: 2.0, stay: 1.0}}}\n")
    with pytest.raises(ValueError, match="rise"):
        Rates.load(path)
    path.write_text("- not a mapping\n")
    with pytest.raises(ValueError, match="mapping"):
        Rates.load(path)


def test_transfer_scales_measured_rates(default_rates: Rates) -> None:
    inputs = dict(default_rates.inputs)
    inputs[keys.BATTERY_LOW_IN] = {"*/*/*": Chain(0.001, 1.0)}
    a = replace(default_rates, inputs=inputs)
    inputs_b = dict(default_rates.inputs)
    inputs_b[keys.BATTERY_LOW_IN] = {"*/*/*": Chain(0.002, 1.0)}
    b = replace(default_rates, inputs=inputs_b)
    measured = replace(default_rates, inputs={keys.BATTERY_LOW_IN: {"*/*/*": Chain(0.003, 1.0)}})
    moved = transfer(measured, a, b)
    assert moved.inputs[keys.BATTERY_LOW_IN]["*/*/*"].rise == pytest.approx(0.006)


def test_pctl_file_errors() -> None:
    with pytest.raises(Exception, match="label"):
        parse_pctl("label = x\n", "f.pctl")
    with pytest.raises(Exception, match="expected"):
        parse_pctl("no colon here\n", "f.pctl")
    with pytest.raises(Exception, match="sweep"):
        parse_sweep("mission.search_timeout=600:60:30")


def test_cli_json_and_bad_sweep(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from pipeinspect.cli import main

    assert main(["verify", "--probabilistic", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    names = {p["name"]: p["value"] for p in data["properties"]}
    assert 0.0 <= names["p_success"] <= names["p_completed"] <= 1.0
    assert data["states"] > 0 and data["model_states"] > 0
    assert main(["verify", "--probabilistic", "--sweep", "mission.search_timeout=1:2"]) == 2
    assert "error: --sweep" in capsys.readouterr().err
    out = tmp_path / "sweep"
    assert main(["verify", "--probabilistic", "--sweep", "mission.search_timeout=60:180:60", "--out", str(out)]) == 0
    assert (out / "sweep.png").stat().st_size > 0
    rows = json.loads((out / "sweep.json").read_text())
    assert [r["mission.search_timeout"] for r in rows] == [60.0, 120.0, 180.0]


def test_outcome_weights_qualified_by_the_done_input(model, default_rates: Rates) -> None:  # type: ignore[no-untyped-def]
    """The survey not reported done ends only at its ``maneuverDone=0:`` weight (the budget); a
    weight there makes 'no pipeline' possible, none keeps it impossible. Tick 0's own choices are
    weighted too: the initial distribution sums to one."""
    dtmc = build_dtmc(model, MISSION_SHAPE, default_rates)
    assert dtmc.initial_weights.sum() == pytest.approx(1.0)
    assert check(model, MISSION_SHAPE, default_rates, PCTL).value("p_no_pipeline") == pytest.approx(0.0, abs=1e-9)
    outcomes = {**default_rates.outcomes,
                "RowsTask": {**default_rates.outcomes["RowsTask"], f"{keys.MANEUVER_DONE_IN}=0:FAILURE": 0.001,
                             f"{keys.MANEUVER_DONE_IN}=0:RUNNING": 0.999}}
    short = check(model, MISSION_SHAPE, replace(default_rates, outcomes=outcomes), PCTL)
    assert 0.05 < short.value("p_no_pipeline") < 0.95
    total = short.value("p_completed") + short.value("p_failsafe") + short.value("p_no_pipeline")
    assert total == pytest.approx(1.0, abs=1e-6)
    bad = {**default_rates.outcomes, "RowsTask": {"maneuverDone:FAILURE": 1.0}}
    with pytest.raises(Exception, match="INPUT=0:STATUS"):
        build_dtmc(model, MISSION_SHAPE, replace(default_rates, outcomes=bad))


def test_calibration_counts_outcomes_with_and_without_done(tmp_path: Path, default_rates: Rates) -> None:
    """Synthetic logs: the survey ends at 1 % of its not-done ticks and at 40 % of its done ones."""
    rng = np.random.default_rng(3)
    env = [e.name for e in mission_environment()]
    logs = []
    for run in range(10):
        lines = []
        for tick in range(1, 401):
            done = rng.random() < 0.1
            ends = rng.random() < (0.4 if done else 0.01)
            vars_ = {k: False for k in env} | {keys.PHASE: "search", keys.STATUS: "m_search", keys.REVERSED: False,
                                               keys.MANEUVER_DONE_IN: done}
            lines.append(json.dumps({"tick": tick, "t": float(tick), "vars": vars_, "active_on": ["RowsTask"],
                                     "active_off": [], "status": {"RowsTask": "FAILURE" if ends else "RUNNING"}}))
        path = tmp_path / f"run{run}.jsonl"
        path.write_text("\n".join(lines) + "\n")
        logs.append(path)
    rates = calibrate(logs, default_rates, env, ["RowsTask"])
    table = rates.outcomes["RowsTask"]
    assert table["FAILURE"] == pytest.approx(0.4, abs=0.08)
    assert table[f"{keys.MANEUVER_DONE_IN}=0:FAILURE"] == pytest.approx(0.01, abs=0.006)
    assert table["FAILURE"] + table["RUNNING"] == pytest.approx(1.0)


def test_calibration_keeps_outcomes_apart_by_phase(tmp_path: Path, default_rates: Rates) -> None:
    """``next_pipe`` always succeeds; whether the mission ends or goes on to another pipe is in the
    phase after the tick — the measured weights keep the prior's ``SUCCESS/phase`` keys."""
    env = [e.name for e in mission_environment()]
    lines = []
    for tick in range(1, 41):
        phase = "search" if tick % 4 == 0 else "end"  # another pipe after one inspection in four
        vars_ = {k: False for k in env} | {keys.PHASE: phase, keys.STATUS: "m_inspect", keys.REVERSED: True,
                                           keys.MANEUVER_DONE_IN: True}
        lines.append(json.dumps({"tick": tick, "t": float(tick), "vars": vars_, "active_on": ["next_pipe"],
                                 "active_off": [], "status": {"next_pipe": "SUCCESS"}}))
    path = tmp_path / "run.jsonl"
    path.write_text("\n".join(lines) + "\n")
    table = calibrate([path], default_rates, env, ["next_pipe"]).outcomes["next_pipe"]
    # the first tick has no previous one: ticks 2..40, ten of them with phase search
    assert table == {"SUCCESS/end": pytest.approx(29 / 39), "SUCCESS/search": pytest.approx(10 / 39)}


@pytest.mark.parametrize(("edit", "said"), [
    ("outcomes", "weights must be finite numbers >= 0"), ("timer_stages", "'timer_stages' must be an integer in [1, 64]"),
    ("power_w", "power_w: must be finite"),
])
def test_rates_file_nonsense_that_would_build_a_wrong_or_huge_model_is_refused(
    tmp_path: Path, default_rates: Rates, edit: str, said: str,
) -> None:
    path = tmp_path / "rates.yaml"
    default_rates.write(path)
    data = yaml.safe_load(path.read_text())
    if edit == "outcomes":
        leaf = next(iter(data["outcomes"]))
        data["outcomes"][leaf] = {s: -1.0 for s in data["outcomes"][leaf]}
    elif edit == "timer_stages":
        data["timer_stages"] = 10**7
    else:
        data["power_w"] = {"*/*/*": float("nan")}
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=re.escape(said)):
        Rates.load(path)
