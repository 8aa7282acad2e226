"""The acceptance flights ``pipeinspect verify`` flies: the real mission passes them, and a leaf
that flies badly (every property still true, every leaf still conforming) fails them."""

from __future__ import annotations

import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import pipeinspect
from pipeinspect.mission import acceptance
from pipeinspect.mission.behaviours import actions
from pipeinspect.verification.code_check import check_code
from pipeinspect.verification.source_mutants import source_mutants, verify_mutant

PACKAGE = Path(pipeinspect.__file__).parent
ACTIONS = "mission/behaviours/actions.py"


def _turnabout_mutant() -> Any:
    """A one-token bug the bench found that only the flights catch: the route flown up to a
    turnabout's corner is the stretch *past* it (``a < …`` read as ``a > …``)."""
    source = (PACKAGE / ACTIONS).read_text()
    return next(m for m in source_mutants(source) if m.where.startswith("_until_turnabout:")
                and m.what == "flip Lt -> Gt" and "CORNER_SKIP" in m.text)


def _mutated(name: str) -> Callable[..., Any]:
    """Module function ``name`` of the leaves' module with :func:`_turnabout_mutant` applied."""
    module = types.ModuleType("mutated_actions")
    exec(compile(_turnabout_mutant().apply((PACKAGE / ACTIONS).read_text()), "mutated_actions", "exec"), module.__dict__)
    return getattr(module, name)  # type: ignore[no-any-return]


def test_the_mission_passes_every_acceptance_flight() -> None:
    flights = acceptance.acceptance_flights()
    assert [f.name for f in flights] == ["straight_drift", "sharp_bend", "battery_low"]
    for f in flights:
        assert f.ok, (f.name, f.problems)
    summary = {f.name: f.summary for f in flights}
    assert summary["straight_drift"]["outcome"] == summary["sharp_bend"]["outcome"] == "completed"
    assert min(summary[n]["target_imaged_min_fraction"] for n in ("straight_drift", "sharp_bend")) >= 0.99
    assert summary["battery_low"]["outcome"] == "failsafe"


def test_a_turnabout_that_flies_the_wrong_stretch_fails_the_bend_flight(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(actions, "_until_turnabout", _mutated("_until_turnabout"))
    result = acceptance.fly("sharp_bend")
    assert not result.ok
    assert any("imaged" in p or "outcome" in p for p in result.problems), result.problems
    assert acceptance.fly("straight_drift").ok  # no turnabout there


def test_a_failed_flight_fails_the_code_check(monkeypatch: pytest.MonkeyPatch) -> None:
    import pipeinspect.mission.verification_model as vm

    monkeypatch.setattr(actions, "_until_turnabout", _mutated("_until_turnabout"))
    monkeypatch.setattr(acceptance, "FLIGHTS", {"sharp_bend": acceptance.FLIGHTS["sharp_bend"]})
    report = check_code(vm, ticks=20)
    assert report.leaves is not None and report.leaves.ok and report.inputs is not None and report.inputs.ok
    assert report.flights is not None and not report.ok
    assert any(line.startswith("acceptance flights: 1 flown: FAILED: sharp_bend") for line in report.lines())
    assert report.to_json()["flights"][0]["ok"] is False
    assert check_code(vm, ticks=20, flights=False).flights is None


@pytest.mark.slow
def test_verify_exits_1_on_the_mutant_only_the_flights_catch(tmp_path: Path) -> None:
    """The bench's path: a copy of the package with the one token changed, ``pipeinspect verify --json``."""
    result = verify_mutant(PACKAGE, ACTIONS, _turnabout_mutant(), tmp_path / "m", 300.0)
    assert result["verdict"] == "killed" and result["by"] == ["flights"], result
    assert "sharp_bend" in str(result["why"])


def test_flights_that_raise_are_a_finding_not_a_crash() -> None:
    module = types.ModuleType("broken_flights")

    def acceptance_flights() -> list[Any]:
        raise ZeroDivisionError("division by zero")

    module.acceptance_flights = acceptance_flights  # type: ignore[attr-defined]
    report = check_code(module, ticks=10)
    assert not report.ok and report.flights is not None
    assert "raised ZeroDivisionError" in report.lines()[0] + " ".join(report.lines())
