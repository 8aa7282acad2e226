"""BehaVerify export accepted by the real behaverify CLI; the verify CLI; abstraction errors."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import py_trees
import pytest

from pipeinspect.verification import cli
from pipeinspect.verification.abstraction import LeafAbstraction, Variable
from pipeinspect.verification.behaverify import export_tree
from pipeinspect.verification.model import ModelError, build_model
from pipeinspect.verification.properties import parse_properties
from pipeinspect.verification.toy import TOY_PROPERTIES, toy_environment, toy_tree

BEHAVERIFY = Path(sys.executable).parent / "behaverify"


def test_behaverify_accepts_the_export(tmp_path: Path) -> None:
    tree_file = tmp_path / "toy.tree"
    tree_file.write_text(export_tree(toy_tree(), toy_environment(), parse_properties(TOY_PROPERTIES)))
    proc = subprocess.run([str(BEHAVERIFY), "nuxmv", str(tree_file), str(tmp_path / "out"), "--generate"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    smv = list((tmp_path / "out").rglob("*.smv"))
    assert smv, proc.stdout[-2000:]
    text = smv[0].read_text()
    assert text.count("LTLSPEC") == len(parse_properties(TOY_PROPERTIES))
    assert "stationKeepingTask" in text


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    cli.configure(p)
    return p.parse_args(list(argv))


def test_cli_table_json_and_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.run(_args("--toy", "--out", str(tmp_path))) == 1
    out = capsys.readouterr().out
    assert "battery_station" in out and "VIOLATED" in out and "reproduced" in out
    assert (tmp_path / "battery_station.counterexample.json").is_file()
    assert "stationKeepingTask" in (tmp_path / "battery_station.counterexample.txt").read_text()
    for backend in ("storm", "nusmv"):
        code = cli.run(_args("--toy", "--json", "--backend", backend, "--property", "ok: G(batteryLow -> G batteryLow)"))
        assert code == 0
        data = json.loads(capsys.readouterr().out)
        assert set(data) == {"backend", "states", "transitions", "seconds", "properties", "notes", "code"}
        # the toy offers no harness for its leaves and inputs, and no acceptance flights: nothing is
        # checked, and it says so
        assert data["code"]["ok"] and "leaves" not in data["code"] and "flights" not in data["code"]
        assert len(data["code"]["notes"]) == 3 and "acceptance_flights" in data["code"]["notes"][2]
        assert data["backend"] == backend and data["states"] > 0
        assert data["properties"][0]["holds"] is True and data["properties"][0]["counterexample"] is None
    assert cli.run(_args("--toy", "--property", "G(batteryLow ->")) == 2
    assert "expected" in capsys.readouterr().err
    assert cli.run(_args("--toy", "--property", "G nosuchVariable")) == 2
    assert "unknown name 'nosuchVariable'" in capsys.readouterr().err
    # a node the tree does not have (a removed node, a mutant) is a verdict, not an error
    assert cli.run(_args("--toy", "--property", "G !nosuchNode.active")) == 0
    assert "names what the tree does not have: nosuchNode" in capsys.readouterr().err
    assert cli.run(_args("--toy", "--property", "F nosuchNode.active")) == 1


def test_cli_module_entry_point() -> None:
    proc = subprocess.run([sys.executable, "-m", "pipeinspect.verification", "--toy", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert {p["name"]: p["holds"] for p in json.loads(proc.stdout)["properties"]}["battery_station"] is False


class _Bare(py_trees.behaviour.Behaviour):
    def update(self) -> py_trees.common.Status:
        return py_trees.common.Status.SUCCESS


class _Writer(_Bare):
    def __init__(self, name: str, var: Variable) -> None:
        super().__init__(name)
        self.var = var

    def abstraction(self) -> LeafAbstraction:
        return LeafAbstraction((), (self.var,), lambda _v: [(py_trees.common.Status.SUCCESS, {})])


def test_model_errors_name_the_culprit() -> None:
    root = py_trees.composites.Sequence("root", memory=False, children=[_Bare("noAbstraction")])
    with pytest.raises(ModelError, match="leaf 'noAbstraction'.*no abstraction"):
        build_model(root, ())
    dup = py_trees.composites.Sequence("root", memory=False, children=[_Writer("a", Variable("x", (0, 1), 0)),
                                                                       _Writer("a", Variable("x", (0, 1), 0))])
    with pytest.raises(ModelError, match="'a' is not unique"):
        build_model(dup, ())
    clash = py_trees.composites.Sequence("root", memory=False, children=[_Writer("a", Variable("x", (0, 1), 0)),
                                                                         _Writer("b", Variable("x", (0, 1, 2), 0))])
    with pytest.raises(ModelError, match="'x' is declared differently by leaves 'a'.*and 'b'"):
        build_model(clash, ())


def test_model_follows_the_tree() -> None:
    """Changing the tree changes the model (it is derived, not kept by hand)."""
    before = build_model(toy_tree(), toy_environment())
    root = toy_tree()
    failsafe = root.children[0]
    failsafe.children[1], failsafe.children[2] = failsafe.children[2], failsafe.children[1]
    after = build_model(root, toy_environment())
    assert [n.name for n in after.layout.nodes] != [n.name for n in before.layout.nodes]
    snaps_before = {tuple(sorted(before.snapshot(i).items())) for i in range(before.n_states)}
    snaps_after = {tuple(sorted(after.snapshot(i).items())) for i in range(after.n_states)}
    assert snaps_before != snaps_after
