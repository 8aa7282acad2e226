"""``pipeinspect verify``: model-check a tree against LTL properties (Storm or NuSMV)."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from pipeinspect import resources

from .code_check import check_code
from .ltl import PropertyError
from .model import ModelError, build_model
from .properties import Property, load_properties, make_property, parse_properties, resolve_absent_nodes

MISSION = "pipeinspect.mission.verification_model:mission_tree_and_environment"
PROBABILISTIC = "pipeinspect.campaign.prediction"  # the --probabilistic mode (rates come from scenarios and campaigns)


def add_parser(subparsers: Any) -> None:
    """Register the ``verify`` sub-command."""
    p = subparsers.add_parser("verify", help="model-check the mission tree against LTL properties")
    configure(p)
    p.set_defaults(func=run)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=["storm", "nusmv"], default="storm",
                   help="model checker: storm (stormpy, default) or nusmv (NuSMV 2.5.4 on PATH or in .venv)")
    p.add_argument("--encoding", choices=["symbolic", "explicit"], default="symbolic",
                   help="NuSMV input: the tick as DEFINEs over the blackboard (symbolic, default) or the "
                        "enumerated state graph (explicit)")
    p.add_argument("--properties", action="append", default=[], metavar="FILE",
                   help="property file ('name: formula' per line); repeatable")
    p.add_argument("--property", action="append", default=[], metavar="FORMULA",
                   help="a property ('name: formula' or just a formula); repeatable")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", help="write counterexamples (JSON + table) here")
    p.add_argument("--tree", default=None, metavar="MODULE:FUNCTION",
                   help=f"function returning (root, environment[, make_tree]); default {MISSION}")
    p.add_argument("--toy", action="store_true", help="use the built-in toy mission")
    p.add_argument("--no-replay", action="store_true", help="do not replay counterexamples on the real tree")
    p.add_argument("--code-ticks", type=int, default=2000, metavar="N",
                   help="random ticks per leaf for the leaves-against-abstractions check and observations for the "
                        "inputs-against-meanings check (default 2000; 0 = model checking only)")
    p.add_argument("--no-flights", action="store_true",
                   help="skip the acceptance flights (the tree flown in the simulator on short scenarios)")
    p.add_argument("--export-behaverify", metavar="FILE.tree",
                   help="write the tree, its leaf abstractions and the properties as a BehaVerify .tree file")
    importlib.import_module(PROBABILISTIC + "_options").configure(p)


def _tree_module(spec: str) -> ModuleType:
    module_name = spec.partition(":")[0]
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        raise ModelError(f"cannot import '{module_name}' for the tree ({err}); use --toy or --tree MODULE:FUNCTION") from err


def _load_tree(spec: str) -> tuple[Any, Any, Callable[[], Any] | None]:
    module_name, _, func = spec.partition(":")
    module = _tree_module(spec)
    name = func or "mission_tree_and_environment"
    fn = getattr(module, name, None)
    if fn is None:
        raise ModelError(f"module '{module_name}' has no function '{name}'")
    if not callable(fn):
        raise ModelError(f"--tree {spec}: '{name}' is a {type(fn).__name__}, not a function returning "
                         "(root, environment[, make_tree])")
    got = fn()
    if not isinstance(got, tuple) or len(got) not in (2, 3):
        raise ModelError(f"--tree {spec}: '{name}()' returned {type(got).__name__}, expected a tuple "
                         "(root, environment[, make_tree])")
    if len(got) == 2:
        return got[0], got[1], None
    return got[0], got[1], got[2]


def _properties(args: argparse.Namespace) -> list[Property]:
    props: list[Property] = []
    for path in args.properties:
        props.extend(load_properties(path))
    for k, text in enumerate(args.property, start=1):
        if ":" in text and text.split(":", 1)[0].strip().isidentifier():
            props.extend(parse_properties(text, "--property"))
        else:
            props.append(make_property(f"property{k}", text))
    if not props:
        if args.toy:
            from .toy import TOY_PROPERTIES

            props = parse_properties(TOY_PROPERTIES, "toy")
        else:
            props = load_properties(resources.properties_file("mission.ltl"))
    names = [p.name for p in props]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise PropertyError(f"property names used twice: {sorted(dup)}")
    return props


def run(args: argparse.Namespace) -> int:
    """Run the checks; 0 = all hold, 1 = some property is violated or the code does not match
    the model (a leaf against its abstraction, an input against its meaning), 2 = error."""
    if getattr(args, "probabilistic", False):
        return int(importlib.import_module(PROBABILISTIC).run(args))
    try:
        if args.code_ticks < 0:
            raise PropertyError(f"--code-ticks: expected a count >= 0, got {args.code_ticks}")
        props = _properties(args)
        root, environment, make_tree = _load_tree(_tree_spec(args))
        if args.export_behaverify:
            return _export_behaverify(args, root, environment, props)
        model = build_model(root, environment)
        props, notes = resolve_absent_nodes(props, model.layout.observables())
        report = _check(args, model, root, environment, props)
        code = None if args.code_ticks == 0 else check_code(_tree_module(_tree_spec(args)), args.code_ticks,
                                                                 flights=not args.no_flights)
    except (PropertyError, ModelError, RuntimeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    replays = _replay_counterexamples(args, report, make_tree)
    if args.json:
        data = report.to_json()
        for p in data["properties"]:
            if p["name"] in replays:
                p["replay"] = replays[p["name"]]
        data["notes"] = notes
        if code is not None:
            data["code"] = code.to_json()
        print(json.dumps(data, indent=2))
    else:
        _print_table(report, replays, args.out)
        for line in code.lines() if code is not None else []:
            print(line)
    return 0 if report.all_hold and (code is None or code.ok) else 1


def _tree_spec(args: argparse.Namespace) -> str:
    return "pipeinspect.verification.toy:toy_tree_and_environment" if args.toy else (args.tree or MISSION)


def _check(args: argparse.Namespace, model: Any, root: Any, environment: Any, props: list[Property]) -> Any:
    """The chosen backend's report (one entry per property, counterexamples for the violated)."""
    if args.backend == "storm":
        from . import storm

        return storm.check(model, props)
    from . import nusmv

    if args.encoding == "explicit":
        return nusmv.check(model, props)
    from . import smv_symbolic

    return smv_symbolic.check(root, environment, props, model=model)


def _replay_counterexamples(args: argparse.Namespace, report: Any, make_tree: Callable[[], Any] | None) -> dict[str, str]:
    """Write the counterexamples (``--out``) and replay each on a fresh real tree.

    A counterexample that does not replay is a model/tree mismatch: the leaves' abstractions
    and the real leaves disagree somewhere on that run (the conformance test names the leaf).
    """
    replays: dict[str, str] = {}
    for r in report.properties:
        if r.counterexample is None:
            continue
        if args.out:
            r.counterexample.write(Path(args.out))
        if make_tree is not None and not args.no_replay:
            from .counterexample import replay

            res = replay(r.counterexample, make_tree)
            replays[r.name] = "reproduced" if res.reproduced else (
                "MISMATCH (model/tree): " + "; ".join(res.mismatches[:3]) if res.mismatches
                else "MISMATCH (model/tree): the real run does not violate the property")
    return replays


def _export_behaverify(args: argparse.Namespace, root: Any, environment: Any, props: list[Property]) -> int:
    from .behaverify import export_tree

    path = Path(args.export_behaverify)
    if path.suffix != ".tree":
        raise PropertyError(f"--export-behaverify: expected a FILE.tree path, got '{path}'")
    path.write_text(export_tree(root, environment, props))
    print(f"wrote {path} ({len(props)} specifications)")
    return 0


def _print_table(report: Any, replays: dict[str, str], out: str | None) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"verification ({report.backend}): {report.states} states, "
                        f"{report.transitions} transitions, {report.seconds:.3f} s")
    for col in ("property", "verdict", "states", "transitions", "seconds", "replay"):
        table.add_column(col)
    for r in report.properties:
        table.add_row(r.name, "holds" if r.holds else "VIOLATED", str(report.states), str(report.transitions),
                      f"{r.seconds:.3f}", replays.get(r.name, ""))
    console = Console(width=160)
    console.print(table)
    for r in report.properties:
        if r.counterexample is not None:
            console.print(f"[bold]{r.name}[/bold]: {r.formula}", markup=True, highlight=False)
            console.print(r.counterexample.table(), markup=False, highlight=False)
    if out:
        console.print(f"counterexamples written to {out}", highlight=False)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeinspect.verification",
                                     description="Model-check a tree against LTL properties (Storm or NuSMV).")
    configure(parser)
    return run(parser.parse_args(argv))
