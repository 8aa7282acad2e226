"""Source-level mutants of a module: small edits of its code, as a programmer's slip would make them.

The hand-written mutants (:mod:`pipeinspect.mission.mutants`) are bugs someone thought of; these are
the ones nobody chose: every comparison, boolean operator, ``not``, arithmetic operator, constant,
``Status`` member and statement inside a function body, changed one at a time. ``bench/bench_source_mutants.py``
samples them from the leaves' code and runs ``pipeinspect verify`` on each, to measure what the
verification catches of bugs it was not written for.

Each mutant is a replacement of one source span (the node's own text), so the rest of the file,
its comments and layout stay as written.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

_COMPARE_SWAP: dict[type[ast.cmpop], type[ast.cmpop]] = {
    ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq, ast.NotEq: ast.Eq,
    ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn, ast.NotIn: ast.In}
_COMPARE_FLIP: dict[type[ast.cmpop], type[ast.cmpop]] = {ast.Lt: ast.Gt, ast.LtE: ast.GtE, ast.Gt: ast.Lt, ast.GtE: ast.LtE}
_ARITHMETIC_SWAP: dict[type[ast.operator], type[ast.operator]] = {
    ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult}
_STATUS_OTHERS = {"SUCCESS": ("FAILURE", "RUNNING"), "FAILURE": ("SUCCESS", "RUNNING"), "RUNNING": ("SUCCESS", "FAILURE")}


@dataclass(frozen=True)
class SourceMutant:
    """Replace ``source[start:end]`` with ``text``; ``where`` is ``function:line``, ``what`` the edit."""

    start: int
    end: int
    text: str
    where: str
    what: str

    @property
    def name(self) -> str:
        return f"{self.where} {self.what}"

    def apply(self, source: str) -> str:
        return source[:self.start] + self.text + source[self.end:]


def source_mutants(source: str) -> list[SourceMutant]:
    """Every mutant of the code inside ``source``'s function bodies (docstrings left alone), in source order."""
    tree = ast.parse(source)
    starts = _line_starts(source)
    out: list[SourceMutant] = []
    for fn, node in _body_nodes(tree):
        line, col, end_line, end_col = node.lineno, node.col_offset, node.end_lineno, node.end_col_offset
        assert end_line is not None and end_col is not None
        for text, what in _edits(node):
            start = starts[line - 1] + _col(source, starts, line, col)
            end = starts[end_line - 1] + _col(source, starts, end_line, end_col)
            out.append(SourceMutant(start, end, text, f"{fn.name}:{line}", what))
    out.sort(key=lambda m: (m.start, m.end, m.what))
    return out


def _edits(node: ast.AST) -> Iterator[tuple[str, str]]:
    """(replacement text, description) for each edit of ``node`` itself."""
    if isinstance(node, ast.Compare) and len(node.ops) == 1:
        op = type(node.ops[0])
        for table, label in ((_COMPARE_SWAP, "compare"), (_COMPARE_FLIP, "flip")):
            if op in table:
                new = ast.Compare(left=node.left, ops=[table[op]()], comparators=node.comparators)
                yield f"({ast.unparse(new)})", f"{label} {op.__name__} -> {table[op].__name__}"
    elif isinstance(node, ast.BoolOp):
        other = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        yield f"({ast.unparse(ast.BoolOp(op=other, values=node.values))})", f"{type(node.op).__name__.lower()} -> {type(other).__name__.lower()}"
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        yield f"({ast.unparse(node.operand)})", "not dropped"
    elif isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC_SWAP:
        other_op = _ARITHMETIC_SWAP[type(node.op)]
        yield (f"({ast.unparse(ast.BinOp(left=node.left, op=other_op(), right=node.right))})",
               f"{type(node.op).__name__} -> {other_op.__name__}")
    elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
        yield str(not node.value), f"{node.value} -> {not node.value}"
    elif isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        v = node.value
        for new_value in sorted({v + 1, 0} if isinstance(v, int) else {v * 2.0, v / 2.0, 0.0}):
            if new_value != v:
                yield repr(new_value), f"{v!r} -> {new_value!r}"
    elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "Status"
          and node.attr in _STATUS_OTHERS):
        for other_status in _STATUS_OTHERS[node.attr]:
            yield f"Status.{other_status}", f"Status.{node.attr} -> Status.{other_status}"
    if isinstance(node, ast.Expr | ast.Assign | ast.AugAssign | ast.AnnAssign) and not (
            isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)):
        yield "pass", f"deleted: {ast.unparse(node).splitlines()[0][:60]}"


def _body_nodes(tree: ast.AST) -> Iterator[tuple[ast.FunctionDef | ast.AsyncFunctionDef, ast.expr | ast.stmt]]:
    """Each node inside a function body once, with the innermost function it belongs to."""
    owner: dict[int, ast.FunctionDef | ast.AsyncFunctionDef] = {}
    order: list[ast.expr | ast.stmt] = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        body = fn.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]  # the docstring
        for stmt in body:
            for node in ast.walk(stmt):
                if not isinstance(node, ast.expr | ast.stmt):
                    continue  # operators, contexts, arguments: no position of their own
                if id(node) not in owner:
                    order.append(node)
                owner[id(node)] = fn  # ast.walk is breadth-first: inner functions come later and win
    for node in order:
        yield owner[id(node)], node


def _line_starts(source: str) -> list[int]:
    starts, pos = [], 0
    for line in source.splitlines(keepends=True):
        starts.append(pos)
        pos += len(line)
    return starts + [pos]


def _col(source: str, starts: list[int], lineno: int, col_utf8: int) -> int:
    """ast's column (UTF-8 bytes) as a character offset in the line."""
    line = source[starts[lineno - 1]:starts[lineno]]
    return len(line.encode("utf-8")[:col_utf8].decode("utf-8", errors="ignore"))


def verify_mutant(package: Path, rel: str, mutant: SourceMutant | None, scratch: Path, timeout: float) -> dict[str, object]:
    """``pipeinspect verify --json`` on a copy of ``package`` (hard links) in ``scratch``, with ``mutant`` applied
    to its module ``rel``; ``verdict`` is killed (verify failed), hangs (past ``timeout`` s) or survived."""
    name = mutant.name if mutant is not None else "none"
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    copy = scratch / "pipeinspect"
    shutil.copytree(package, copy, copy_function=os.link, ignore=shutil.ignore_patterns("__pycache__"))
    target = copy / rel
    source = target.read_text()
    target.unlink()  # a hard link: write a new file, not through the link into the repository
    target.write_text(mutant.apply(source) if mutant is not None else source)
    env = {**os.environ, "PYTHONPATH": str(scratch)}
    try:
        proc = subprocess.run([sys.executable, "-m", "pipeinspect", "verify", "--json"], cwd=scratch, env=env,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"module": rel, "mutant": name, "verdict": "hangs"}
    verdict = "survived" if proc.returncode == 0 else "killed"
    why, by = "", []
    if proc.returncode != 0:
        try:
            report = json.loads(proc.stdout)
            failed = [p["name"] for p in report.get("properties", []) if not p.get("holds")]
            code = report.get("code") or {}
            first = (code.get("leaves") or {}).get("mismatches") or (code.get("inputs") or {}).get("mismatches") or []
            flights = [f"flight {f['name']}: {f['problems'][0]}" for f in code.get("flights") or [] if f["problems"]]
            why = f"properties {failed}" if failed else (first[0] if first else (flights[0] if flights else ""))
            by = [part for part, bad in (("properties", failed), ("leaves", not (code.get("leaves") or {}).get("ok", True)),
                                         ("inputs", not (code.get("inputs") or {}).get("ok", True)), ("flights", flights))
                  if bad]
        except (json.JSONDecodeError, AttributeError):
            lines = proc.stderr.strip().splitlines()
            why, by = (lines[-1] if lines else f"exit {proc.returncode}"), ["error"]
    # ``by``: which checks failed (properties, leaves, inputs, flights; error: verify itself did not finish)
    return {"module": rel, "mutant": name, "verdict": verdict, "why": why[:300], "by": by}
