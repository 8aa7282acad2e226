"""Source mutants of the leaves' code (``bench/bench_source_mutants.py`` measures what verify catches of them)."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

import pipeinspect
from pipeinspect.verification.source_mutants import source_mutants, verify_mutant

PACKAGE = Path(pipeinspect.__file__).parent
LEAVES = sorted((PACKAGE / "mission" / "behaviours").glob("*.py"))

SOURCE = textwrap.dedent('''
    def f(x, y):
        """Docstring: left alone, 1 < 2."""
        name = "é"  # a non-ASCII character before the code on a line moves ast's byte columns
        if x < 1 and not y:
            return Status.SUCCESS
        return x * 2.0
''')


def test_each_kind_of_edit_is_made_once_and_only_the_node_changes() -> None:
    mutants = {m.what: m for m in source_mutants(SOURCE)}
    expected = {"compare Lt -> LtE": "if (x <= 1) and not y:", "flip Lt -> Gt": "if (x > 1) and not y:",
                "and -> or": "if (x < 1 or not y):", "not dropped": "if x < 1 and (y):",
                "Status.SUCCESS -> Status.FAILURE": "return Status.FAILURE", "Mult -> Div": "return (x / 2.0)",
                "2.0 -> 4.0": "return x * 4.0", "2.0 -> 1.0": "return x * 1.0", "2.0 -> 0.0": "return x * 0.0",
                "1 -> 2": "if x < 2 and not y:", "1 -> 0": "if x < 0 and not y:"}
    for what, line in expected.items():
        mutated = mutants[what].apply(SOURCE)
        assert line in mutated, (what, mutated)
        assert mutated.count("\n") == SOURCE.count("\n") and '"""Docstring: left alone, 1 < 2."""' in mutated
    assert mutants['deleted: name = \'é\''].apply(SOURCE).count("    pass  # a non-ASCII") == 1
    assert not any("Docstring" in m.what for m in source_mutants(SOURCE))


@pytest.mark.parametrize("module", [pytest.param(m, marks=pytest.mark.slow) if m.name == "actions.py" else m for m in LEAVES],
                         ids=lambda p: p.name)  # actions.py's 1,500 mutants: 7-9 s
def test_every_mutant_of_the_leaves_code_is_valid_python(module: Path) -> None:
    """Each replacement parses on its own; the whole file, mutated, for every 20th (a parse of actions.py is ~20 ms)."""
    source = module.read_text()
    mutants = source_mutants(source)
    assert mutants or module.name == "__init__.py"
    for k, m in enumerate(mutants):
        ast.parse(m.text, mode="exec" if m.text == "pass" else "eval")
        if k % 20 == 0:
            ast.parse(m.apply(source))


@pytest.mark.slow
def test_verify_passes_the_copy_and_fails_a_battery_threshold_flipped_in_the_source(tmp_path: Path) -> None:
    """The whole path the bench takes: a copy of the package, one file rewritten, ``pipeinspect verify``."""
    rel = "mission/behaviours/topics.py"
    flipped = next(m for m in source_mutants((PACKAGE / rel).read_text())
                   if m.where.startswith("read:") and m.what == "flip LtE -> GtE"
                   and "low_percent" in m.apply((PACKAGE / rel).read_text())[m.start - 40:m.start + 60])
    assert verify_mutant(PACKAGE, rel, None, tmp_path / "none", 300.0)["verdict"] == "survived"
    result = verify_mutant(PACKAGE, rel, flipped, tmp_path / "flipped", 300.0)
    assert result["verdict"] == "killed" and "batteryLow" in str(result["why"]), result
    assert not (tmp_path / "flipped").joinpath("pipeinspect", rel).samefile(PACKAGE / rel)
