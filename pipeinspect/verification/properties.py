"""Named properties and property files (``name: formula`` per line, ``#`` comments)."""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .abstraction import Value
from .ltl import Atom, Binary, Const, Formula, PropertyError, Unary, _same, parse

_NAME = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_\-]*)\s*:(?!=)\s*(.*)$")


@dataclass(frozen=True)
class Property:
    """A named LTL property."""

    name: str
    text: str
    formula: Formula


def checked_text(p: Property) -> str:
    """The text of the formula actually checked (differs from ``p.text`` once rewritten)."""
    try:
        same = parse(p.text) == p.formula
    except PropertyError:
        same = False
    return p.text if same else str(p.formula)


def make_property(name: str, text: str) -> Property:
    return Property(name, text.strip(), parse(text))


def parse_properties(source: str, origin: str = "<properties>") -> list[Property]:
    """Parse a property file's text; errors name the file, line and column."""
    props: list[Property] = []
    seen: set[str] = set()
    for lineno, raw in enumerate(source.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        m = _NAME.match(line)
        if m is None:
            raise PropertyError(f"{origin}:{lineno}: expected 'name: formula'")
        name, text = m.group(1), m.group(2)
        if name in seen:
            raise PropertyError(f"{origin}:{lineno}: property '{name}' defined twice")
        seen.add(name)
        try:
            props.append(make_property(name, text))
        except PropertyError as err:
            raise PropertyError(f"{origin}:{lineno}: property '{name}': {err}") from err
    return props


def load_properties(path: str | Path) -> list[Property]:
    p = Path(path)
    if p.exists() and not p.is_file():  # a fifo would block the read, a folder cannot be read
        raise PropertyError(f"cannot read property file {p}: not a regular file")
    try:
        source = p.read_text()
    except OSError as err:
        raise PropertyError(f"cannot read property file {p}: {err.strerror}") from err
    except UnicodeDecodeError as err:
        raise PropertyError(f"cannot read property file {p}: not UTF-8 text ({err.reason} at byte {err.start})") from None
    props = parse_properties(source, str(p))
    if not props:
        raise PropertyError(f"property file {p} holds no properties (expected 'name: formula' lines)")
    return props


def _replace_atoms(f: Formula, fn: Callable[[Atom], Formula]) -> Formula:
    if isinstance(f, Atom):
        return fn(f)
    if isinstance(f, Unary):
        return Unary(f.op, _replace_atoms(f.arg, fn))
    if isinstance(f, Binary):
        return Binary(f.op, _replace_atoms(f.left, fn), _replace_atoms(f.right, fn))
    return f


def resolve_absent_nodes(
    properties: Sequence[Property], observables: Mapping[str, tuple[Value, ...]],
    initial_values: Mapping[str, Value] | None = None,
) -> tuple[list[Property], list[str]]:
    """Read ``node.active``/``node.status`` of nodes the tree does not have as "never ticked".

    A property written for the full tree stays meaningful on a tree without that node (a
    mutant, a smaller plan): the node is never active and its status is always INVALID. Returns
    the rewritten properties and one note per property that names such nodes. A variable of
    ``initial_values`` (e.g. the variables of the unmutated tree) that this tree no longer
    writes keeps its initial value. Any other unknown name is left in place (and is an error
    for the backends).
    """
    initial_values = initial_values or {}
    nodes = {name.rpartition(".")[0] for name in observables if name.endswith((".active", ".status"))}
    out: list[Property] = []
    notes: list[str] = []
    for p in properties:
        absent: dict[str, None] = {}

        def absent_atom(a: Atom, absent: dict[str, None] = absent) -> Formula:
            base, _, attr = a.name.rpartition(".")
            if a.name not in observables and a.name in initial_values:
                absent[a.name] = None
                v = initial_values[a.name]
                return Const((v is True if a.value is None else _same(v, a.value)) != a.negated)
            if a.name in observables or attr not in ("active", "status") or not base or base in nodes:
                return a
            absent[base] = None
            if attr == "active":
                holds = a.value is not None and not a.value  # `n.active` is false, `n.active = false` true
            else:
                holds = str(a.value) == "INVALID"
            return Const(holds != a.negated)

        formula = simplify(_replace_atoms(p.formula, absent_atom))
        if absent:
            notes.append(f"property '{p.name}' names what the tree does not have: {', '.join(absent)} "
                         "(a node reads as never ticked, status INVALID; a variable as its initial value)")
            out.append(Property(p.name, p.text, formula))
        else:
            out.append(p)
    return out, notes


def simplify(f: Formula) -> Formula:
    """Fold the constants ``true``/``false`` out of ``f`` (after names were replaced by constants)."""
    if isinstance(f, Unary):
        a = simplify(f.arg)
        if isinstance(a, Const):
            return Const(not a.value) if f.op == "!" else a
        return Unary(f.op, a)
    if isinstance(f, Binary):
        a, b = simplify(f.left), simplify(f.right)
        op = f.op
        if op == "->":
            if isinstance(a, Const):
                return b if a.value else Const(True)
            if isinstance(b, Const):
                return Const(True) if b.value else simplify(Unary("!", a))
        elif op in ("&", "|"):
            absorbing = op == "|"
            for x, y in ((a, b), (b, a)):
                if isinstance(x, Const):
                    return Const(absorbing) if x.value == absorbing else y
        elif op in ("U", "R") and isinstance(b, Const):
            return b
        elif op == "U" and isinstance(a, Const) and not a.value:
            return b
        return Binary(op, a, b)
    return f
