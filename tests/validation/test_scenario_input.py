"""Hostile scenario files: each is refused with one readable error naming the field, or runs.

The parametrised cases are the nonsense a new user (or a fuzzer) feeds ``pipeinspect run``;
the Hypothesis tests mutate the shipped default scenario at random and require that the
loader either accepts a scenario whose every number is finite or raises ``ConfigError``.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeinspect.cli import main
from pipeinspect.config import ConfigError, load_scenario, scenario_from_dict
from pipeinspect.config.errors import MAX_MESSAGE
from pipeinspect.config.strict_yaml import parse_yaml

ROOT = Path(__file__).resolve().parents[2]
DEFAULT: dict[str, Any] = yaml.safe_load((ROOT / "scenarios" / "default.yaml").read_text())


def mutate(path: str, value: Any) -> dict[str, Any]:
    """The default scenario with the value at dotted ``path`` (list indices as numbers) replaced."""
    data = copy.deepcopy(DEFAULT)
    node: Any = data
    keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
    for k in keys[:-1]:
        node = node[k] if isinstance(k, int) else node.setdefault(k, {})
    node[keys[-1]] = value
    return data


def refused(data: Any, field: str, mission: bool = True) -> str:
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(data, "s.yaml", mission=mission)
    msg = str(err.value)
    assert field in msg, msg
    assert len(msg) < 4000
    return msg


NAN, INF = float("nan"), float("inf")

CASES: list[tuple[str, Any, str]] = [
    ("pipelines.0.points", [[NAN, 0.0], [10.0, 0.0]], "pipelines[0].points[0][0]"),
    ("pipelines.0.points", [[1e300, 0.0], [10.0, 0.0]], "pipelines[0].points[0][0]"),
    ("pipelines.0.points", [[INF, 0.0], [10.0, 0.0]], "pipelines[0].points[0][0]"),
    ("pipelines.0.points", [[250.0, -175.0], [250.0, -175.0]], "pipelines[0].points[1]"),
    ("pipelines.0.diameter", INF, "pipelines[0].diameter"),
    ("pipelines.0.diameter", 0.0, "pipelines[0].diameter"),
    ("pipelines.0.name", "x" * 5_000_000, "pipelines[0].name"),
    ("pipelines.0.buried", [{"start": 280.0, "end": 5000.0}], "pipelines[0].buried[0]"),
    ("pipelines.0.buried", [{"start": 100.0, "end": 200.0}, {"start": 150.0, "end": 250.0}],
     "pipelines[0].buried[1]"),
    ("pipelines", [], "pipelines"),
    ("pipelines.0.points", [[5000.0, 5000.0], [5100.0, 5000.0]], "pipelines[0]"),
    ("pipelines.0.points_latlon", [[95.0, 0.0], [41.0, -8.0]], "pipelines[0].points_latlon"),
    ("restricted_zones.0.polygon", [[NAN, 1100.0], [1500.0, 1100.0], [1500.0, 1300.0]], "restricted_zones[0]"),
    ("restricted_zones.0.polygon", [[0.0, 0.0], [10.0, 10.0], [20.0, 20.0]], "restricted_zones[0]"),
    ("restricted_zones.0.polygon", [[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [0.0, 10.0]], "restricted_zones[0]"),
    ("restricted_zones.0.polygon", [[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]], "restricted_zones[0]"),
    ("restricted_zones.0.polygon", [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]],
     "vehicle.start"),
    ("vehicle.start", [1e6, 0.0], "vehicle.start"),
    ("vehicle.start", [-30000.0, 0.0], "vehicle.start"),
    ("vehicle.start_depth", 100.0, "vehicle.start_depth"),
    ("vehicle.start_heading", NAN, "vehicle.start_heading"),
    ("vehicle.cruise_speed", 2.0, "cruise_speed"),  # above the default max_speed 1.8
    ("vehicle.cruise_speed", True, "vehicle.cruise_speed"),
    ("vehicle.battery.low_percent", 100.0, "low_percent"),
    ("vehicle.battery.capacity_wh", INF, "vehicle.battery.capacity_wh"),
    ("seabed.depth", INF, "seabed.depth"),
    ("seabed.depth", "yes", "seabed.depth"),
    ("seabed.depth", True, "seabed.depth"),
    ("seabed.slope_north", NAN, "seabed.slope_north"),
    ("seabed.slope_north", -0.5, "seabed"),  # the seabed would cross the surface in the area
    ("survey_area.width", INF, "survey_area.width"),
    ("survey_area.width", 1e12, "survey_area.width"),
    ("survey_area.length", 1e-6, "survey_area.length"),
    ("survey_area.north", NAN, "survey_area.north"),
    ("mission.survey_hstep", INF, "mission.survey_hstep"),
    ("mission.survey_hstep", 1e-3, "mission.survey_hstep"),
    ("current.north", NAN, "current.north"),
    ("current.east", 1e9, "current.east"),
    ("origin.lat", 90.0, "origin.lat"),
    ("time_step", 1e-6, "time_step"),
    ("time_step", 1e-3, "time_step"),  # 28,800 s / 1 ms = 2.9e7 steps
    ("faults", [{"kind": "battery_drop", "time": NAN, "level": 5.0}], "faults[0].time"),
    ("faults", [{"kind": "sonar_dropout", "time": 10.0, "end": INF}], "faults[0].end"),
    ("name", 12, "name"),
    ("mission.tick_rate_hz", 1e-6, "mission.tick_rate_hz"),  # one tick = 10^7 steps, past any time limit
]


@pytest.mark.parametrize(("path", "value", "field"), CASES, ids=[f"{p}={str(v)[:20]}" for p, v, _ in CASES])
def test_nonsense_is_refused_naming_the_field(path: str, value: Any, field: str) -> None:
    refused(mutate(path, value), field)


def test_yaml_read_strictly(tmp_path: Path) -> None:
    def load(text: str | bytes) -> str:
        p = tmp_path / "s.yaml"
        p.write_bytes(text.encode() if isinstance(text, str) else text)
        msg = str(pytest.raises(ConfigError, load_scenario, p).value)
        assert len(msg) < 2000
        return msg

    base = (ROOT / "scenarios" / "default.yaml").read_text()
    assert "duplicate key 'name'" in load(base + "\nname: again\n")
    assert "not UTF-8" in load(base.encode("utf-16"))
    assert "not UTF-8" in load(b"\xff\xfe\x00garbage")
    assert "deeper than" in load("a: " + "[" * 5000 + "]" * 5000)
    assert "digits" in load(base + "\nx: " + "9" * 5000 + "\n")
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    assert "alias" in load(bomb)
    assert "cannot read" in load_dir(tmp_path)


def load_dir(tmp_path: Path) -> str:
    return str(pytest.raises(ConfigError, load_scenario, tmp_path).value)


def test_dev_zero_is_refused_without_reading_it() -> None:
    msg = str(pytest.raises(ConfigError, load_scenario, "/dev/zero").value)
    assert "larger than" in msg or "binary" in msg


def test_cli_rejections_are_one_error_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scen = str(ROOT / "scenarios" / "default.yaml")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for argv in (["run", scen, "--seed", "-1"], ["run", scen, "--out", str(a_file)],
                 ["run", scen, "--max-time", "-5"], ["run", scen, "--max-time", "nan"],
                 ["run", scen, "--out", "/proc/pipeinspect-out"],
                 ["serve-imc", scen, "--port", "99999"], ["serve-imc", scen, "--speedup", "0"],
                 ["serve-imc", scen, "--speedup", "nan"], ["serve-imc", scen, "--host", "0.0.0.0"],
                 ["campaign", str(ROOT / "campaigns" / "smoke.yaml"), "--seed", "-1", "--out", str(tmp_path / "c")]):
        try:
            code = main(argv)
        except SystemExit as exit_:  # argparse's own error path
            code = int(exit_.code or 0)
        err = capsys.readouterr().err
        assert code == 2, (argv, err)
        assert "Traceback" not in err and "error:" in err, (argv, err)


# -- property-based -----------------------------------------------------------------------------

def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    if isinstance(node, dict):
        return [prefix] + [p for k, v in node.items() for p in _paths(v, (*prefix, k))]
    if isinstance(node, list):
        return [prefix] + [p for i, v in enumerate(node) for p in _paths(v, (*prefix, i))]
    return [prefix]


PATHS = [p for p in _paths(DEFAULT) if p]
# Cheap to draw (a fixed menu plus any float): the time goes into validating, not generating.
HOSTILE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([True, False, None, "yes", "no", "on", ".inf", "-.nan", "1e999", "", "~", 0, -1, 10**30,
                     1e-300, -1e300, [], {}, [0.0], [[0.0, 0.0]] * 3, [[1e9, 1e9], [-1e9, -1e9]], {"a": 1.0},
                     "x" * 10_000, [float("nan")] * 2]),
)


def _set(data: Any, path: tuple[Any, ...], value: Any) -> None:
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def _all_finite(node: Any) -> bool:
    if isinstance(node, dict):
        return all(_all_finite(v) for v in node.values())
    if isinstance(node, (list, tuple)):
        return all(_all_finite(v) for v in node)
    return not isinstance(node, float) or math.isfinite(node)


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(PATHS), HOSTILE), min_size=1, max_size=2))
def test_mutated_default_scenario_is_valid_or_refused(mutations: list[tuple[tuple[Any, ...], Any]]) -> None:
    data = copy.deepcopy(DEFAULT)
    for path, value in mutations:
        try:
            _set(data, path, value)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation replaced the parent
    try:
        s = scenario_from_dict(data, "mutant.yaml", mission=True)
    except ConfigError as err:
        assert len(str(err)) <= 2 * MAX_MESSAGE
        return
    assert _all_finite(s.model_dump())
    assert s.mission.max_mission_time / s.time_step <= 5e6


@settings(max_examples=2000, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_yaml_text_parses_or_is_refused(text: str) -> None:
    try:
        data = parse_yaml(text, "fuzz.yaml")
    except ConfigError as err:
        assert str(err).startswith("fuzz.yaml: ")
        return
    try:
        scenario_from_dict(data, "fuzz.yaml")
    except ConfigError:
        pass


def test_an_inspection_flown_beyond_the_cameras_visibility_is_refused_saying_how_low_to_fly() -> None:
    """In 3 m of visibility the default's 4 m inspection altitude puts the camera 3.3 m above the
    pipe's crown: the pass imaged nothing and the run ended partial. Refused before it flies; a
    3.5 m inspection altitude, the crown 2.8 m below the camera, is accepted."""
    murky = mutate("sensors.camera.visibility_m", 3.0)
    msg = refused(murky, "mission.inspection_altitude")
    assert "sensors.camera.visibility_m (3 m)" in msg and "at most 3.68 m" in msg, msg
    murky["mission"]["inspection_altitude"] = 3.5
    scenario_from_dict(murky, "s.yaml", mission=True)
    scenario_from_dict(mutate("sensors.camera.visibility_m", 3.0), "s.yaml")  # a scenario, not a mission: no camera pass
