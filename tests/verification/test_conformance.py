"""Every mission leaf's real ``update()`` against its abstraction (``model_outcomes``).

Each leaf is driven exhaustively over the variables it declares it reads (fresh and after one
tick), then through at least 10,000 random ticks over every model variable with random
preemptions; the concretisation is ``MissionHarness``'s (see its docstring for what is set how).
"""

from __future__ import annotations

import signal

import py_trees
import pytest

from pipeinspect.mission import keys
from pipeinspect.mission.mutants import _blind
from pipeinspect.mission.verification_model import build_for_model, conformance_subject
from pipeinspect.verification.conformance import check_tree
from pipeinspect.verification.mutants import find, patch_leaf

LEAVES = [n.name for n in build_for_model("/conformance_names")[0].iterate() if not n.children]


@pytest.mark.parametrize("leaf", LEAVES)
def test_leaf_conforms_to_its_abstraction(leaf: str) -> None:
    root, env, harness = conformance_subject()
    report = check_tree(root, env, harness, n_random=10_000, seed=1, only=[leaf])
    [r] = report.leaves
    assert r.ticks >= 10_000 and r.exhaustive >= 2
    assert not r.mismatches, "\n".join(map(str, r.mismatches[:3]))


def test_a_bug_in_update_only_is_caught() -> None:
    """The battery condition ignored in ``update()`` (abstraction unchanged): the model is the
    same, the conformance test is what fails — and it names the leaf and the valuation."""
    root, env, harness = conformance_subject()
    failsafe = next(n for n in root.iterate() if type(n).__name__ == "FailsafeNeeded")
    patch_leaf(failsafe.name, _blind(keys.BATTERY_LOW_IN))(root)
    report = check_tree(root, env, harness, n_random=200, only=[failsafe.name])
    assert not report.ok
    text = str(report.first_mismatches(1)[0])
    assert failsafe.name in text and "batteryLow=1" in text and "real update() gave FAILURE" in text


def test_an_undeclared_read_is_caught() -> None:
    """A leaf whose update() depends on a model variable its abstraction does not read."""
    root, env, harness = conformance_subject()
    leaf = find(root, LEAVES[-1])

    def update(self):  # type: ignore[no-untyped-def]
        storage = py_trees.blackboard.Blackboard.storage  # a read past the leaf's declared keys
        reversed_ = storage.get(f"{self.ctx.namespace}/{keys.REVERSED}", False)
        return py_trees.common.Status.FAILURE if reversed_ else type(self).update(self)

    patch_leaf(leaf.name, update)(root)
    report = check_tree(root, env, harness, n_random=300, only=[leaf.name])
    assert not report.ok and "reversed=1" in str(report.first_mismatches(1)[0])


def test_a_leaf_that_raises_is_a_finding_that_names_the_exception_and_the_line() -> None:
    """A leaf's code raising mid-check (a slip in a branch only some inputs reach) is reported as that leaf's
    mismatch, with the exception and where it was raised, and the check goes on with the other leaves."""
    root, env, harness = conformance_subject()
    failsafe = next(n for n in root.iterate() if type(n).__name__ == "FailsafeNeeded")

    def update(self):  # type: ignore[no-untyped-def]
        if self.get(keys.BATTERY_LOW_IN, False):
            return {}["no such key"]
        return type(self).update(self)

    patch_leaf(failsafe.name, update)(root)
    surface = next(n for n in root.iterate() if type(n).__name__ == "Surface")
    report = check_tree(root, env, harness, n_random=200, only=[failsafe.name, surface.name])
    [bad] = [r for r in report.leaves if r.mismatches]
    assert bad.leaf == failsafe.name and len(bad.mismatches) == 1
    text = str(bad.mismatches[0])
    assert "batteryLow=1" in text and "it raised KeyError: 'no such key' (test_conformance.py:" in text, text
    assert next(r for r in report.leaves if r.leaf == surface.name).ticks >= 200


def test_verify_reports_a_raising_input_leaf_as_a_finding_not_an_internal_error(monkeypatch: pytest.MonkeyPatch,
                                                                              capsys: pytest.CaptureFixture[str]) -> None:
    from pipeinspect.mission.behaviours.topics import Zones2BB
    from pipeinspect.verification.cli import main

    def read(self):  # type: ignore[no-untyped-def]
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(Zones2BB, "read", read)
    assert main(["--code-ticks", "50"]) == 1
    out = capsys.readouterr().out
    assert "the topics2bb leaves raised at tick 0: ZeroDivisionError: float division by zero (test_conformance.py:" in out
    assert "internal error" not in out


def test_a_leaf_that_never_returns_is_a_finding(monkeypatch: pytest.MonkeyPatch) -> None:
    """An endless loop in a leaf's code (a ring spacing of 0 m in a while loop) ends that leaf's check, named,
    instead of hanging verify; an alarm set outside (pytest-timeout's) is put back."""
    from pipeinspect.verification import conformance

    monkeypatch.setattr(conformance, "CHECK_DEADLINE", 0.3)
    root, env, harness = conformance_subject()
    failsafe = next(n for n in root.iterate() if type(n).__name__ == "FailsafeNeeded")

    def update(self):  # type: ignore[no-untyped-def]
        radius = 0.0
        while radius < 100.0:
            radius += 0.0
        return type(self).update(self)

    patch_leaf(failsafe.name, update)(root)
    report = check_tree(root, env, harness, n_random=50, only=[failsafe.name])
    [m] = report.leaves[0].mismatches
    assert "it raised TickOverran: no return within 0.3 s (test_conformance.py:" in str(m) and "in update)" in str(m)
    outer = signal.setitimer(signal.ITIMER_REAL, 0.0)  # what pytest-timeout had set, if it runs by SIGALRM
    signal.setitimer(signal.ITIMER_REAL, *outer)
    assert outer[0] == 0.0 or outer[0] > 100.0, outer
