"""The property language: LTL over tree snapshots, in the paper's notation.

Grammar (loosest first; ``->`` is right-associative, ``U`` binds tighter than ``&``)::

    formula  := or ('->' formula)?
    or       := and ('|' and)*
    and      := until ('&' until)*
    until    := unary ('U' until)?
    unary    := ('!' | 'G' | 'F' | 'X') unary | primary
    primary  := '(' formula ')' | 'true' | 'false' | atom
    atom     := NAME ('.' NAME)* (('=' | '!=') value)?
    value    := NAME | INT | 'true' | 'false'

Atoms: ``node.active``, ``node.status = RUNNING``, ``var`` (a boolean variable), ``var = value``.
For a boolean variable ``= 1``/``= 0`` are accepted for ``true``/``false`` (the paper's style).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass

from .abstraction import Value

MAX_DIGITS = 18  # a value compared in a property: no blackboard value needs more


class PropertyError(ValueError):
    """A syntax or name error in a property, with its position."""

    def __init__(self, message: str, text: str | None = None, position: int = 0, expected: str = "") -> None:
        self.text = text
        self.position = position
        self.expected = expected
        where = f" at column {position + 1}" if text is not None else ""
        pointer = f"\n  {text}\n  {' ' * position}^" if text else ""
        super().__init__(f"{message}{where}{pointer}")


@dataclass(frozen=True)
class Formula:
    """Base class of formula nodes."""

    def children(self) -> tuple[Formula, ...]:
        return ()

    def __str__(self) -> str:
        return to_text(self)


@dataclass(frozen=True)
class Const(Formula):
    value: bool


@dataclass(frozen=True)
class Atom(Formula):
    """``name`` (boolean) or ``name = value`` / ``name != value``."""

    name: str
    value: Value | None = None
    negated: bool = False

    def holds(self, snapshot: Mapping[str, Value]) -> bool:
        try:
            actual = snapshot[self.name]
        except KeyError as err:
            raise PropertyError(f"unknown name '{self.name}' in snapshot") from err
        if self.value is None:
            result = actual is True
        else:
            result = _same(actual, self.value)
        return result != self.negated


@dataclass(frozen=True)
class Unary(Formula):
    op: str  # "!", "G", "F", "X"
    arg: Formula

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)


@dataclass(frozen=True)
class Binary(Formula):
    op: str  # "&", "|", "->", "U" ("R" only in negation normal form)
    left: Formula
    right: Formula

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)


def _same(actual: Value, expected: Value) -> bool:
    if isinstance(actual, bool) and not isinstance(expected, bool):
        return expected in (1, 0) and actual == bool(expected)
    return bool(actual == expected and type(actual) is type(expected))


# -- lexer ------------------------------------------------------------------------------------------
_TOKEN = re.compile(
    r"\s*(?:(?P<num>-?\d+)|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>->|!=|==|[!&|()=.]))"
)
_KEYWORDS = {"G", "F", "X", "U", "true", "false"}


@dataclass(frozen=True)
class _Tok:
    kind: str  # "num", "name", "op", "end"
    text: str
    pos: int


def _lex(text: str) -> list[_Tok]:
    toks: list[_Tok] = []
    pos = 0
    while True:
        while pos < len(text) and text[pos].isspace():
            pos += 1
        if pos >= len(text):
            break
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise PropertyError(f"unexpected character {text[pos]!r}", text, pos, "a name, value or operator")
        kind = m.lastgroup or "op"
        toks.append(_Tok(kind, m.group(kind), m.start(kind)))
        pos = m.end()
    toks.append(_Tok("end", "", len(text)))
    return toks


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.toks = _lex(text)
        self.i = 0

    @property
    def tok(self) -> _Tok:
        return self.toks[self.i]

    def fail(self, expected: str) -> PropertyError:
        found = "end of input" if self.tok.kind == "end" else repr(self.tok.text)
        return PropertyError(f"expected {expected} but found {found}", self.text, self.tok.pos, expected)

    def accept(self, text: str) -> bool:
        if self.tok.kind in ("op", "name") and self.tok.text == text:
            self.i += 1
            return True
        return False

    def parse(self) -> Formula:
        if self.tok.kind == "end":
            raise self.fail("a formula")
        f = self.formula()
        if self.tok.kind != "end":
            raise self.fail("an operator ('->', '|', '&', 'U') or end of input")
        return f

    def formula(self) -> Formula:
        left = self.disj()
        if self.accept("->"):
            return Binary("->", left, self.formula())
        return left

    def disj(self) -> Formula:
        left = self.conj()
        while self.accept("|"):
            left = Binary("|", left, self.conj())
        return left

    def conj(self) -> Formula:
        left = self.until()
        while self.accept("&"):
            left = Binary("&", left, self.until())
        return left

    def until(self) -> Formula:
        left = self.unary()
        if self.accept("U"):
            return Binary("U", left, self.until())
        return left

    def unary(self) -> Formula:
        for op in ("!", "G", "F", "X"):
            if self.accept(op):
                return Unary(op, self.unary())
        return self.primary()

    def primary(self) -> Formula:
        if self.accept("("):
            f = self.formula()
            if not self.accept(")"):
                raise self.fail("')'")
            return f
        if self.accept("true"):
            return Const(True)
        if self.accept("false"):
            return Const(False)
        if self.tok.kind != "name" or self.tok.text in _KEYWORDS:
            raise self.fail("'(', '!', 'G', 'F', 'X', 'true', 'false' or a name")
        parts = [self.tok.text]
        self.i += 1
        while self.accept("."):
            if self.tok.kind != "name":
                raise self.fail("a name after '.'")
            parts.append(self.tok.text)
            self.i += 1
        name = ".".join(parts)
        if self.accept("=") or self.accept("=="):
            return Atom(name, self.value())
        if self.accept("!="):
            return Atom(name, self.value(), negated=True)
        return Atom(name)

    def value(self) -> Value:
        tok = self.tok
        if tok.kind == "num":
            if len(tok.text) > MAX_DIGITS:
                raise self.fail(f"a number of at most {MAX_DIGITS} digits")
            self.i += 1
            return int(tok.text)
        if tok.kind == "name" and tok.text in ("true", "false"):
            self.i += 1
            return tok.text == "true"
        if tok.kind == "name" and tok.text not in _KEYWORDS:
            self.i += 1
            return tok.text
        raise self.fail("a value (a name, an integer, true or false)")


def parse(text: str) -> Formula:
    """Parse a property; raises ``PropertyError`` with the position and the expected token."""
    return _Parser(text).parse()


# -- printing ----------------------------------------------------------------------------------------
def to_text(f: Formula) -> str:
    """Fully parenthesised text in the property language."""
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Atom):
        if f.value is None:
            return f.name
        v = ("true" if f.value else "false") if isinstance(f.value, bool) else str(f.value)
        return f"{f.name} {'!=' if f.negated else '='} {v}"
    if isinstance(f, Unary):
        return f"{f.op}{'' if f.op == '!' else ' '}({to_text(f.arg)})"
    assert isinstance(f, Binary)
    return f"({to_text(f.left)}) {f.op} ({to_text(f.right)})"


def atoms(f: Formula) -> list[Atom]:
    """Distinct atoms in order of appearance."""
    out: dict[Atom, None] = {}
    for node in walk(f):
        if isinstance(node, Atom):
            out[node] = None
    return list(out)


def walk(f: Formula) -> Iterator[Formula]:
    yield f
    for c in f.children():
        yield from walk(c)


def check_names(f: Formula, observables: Mapping[str, tuple[Value, ...]]) -> None:
    """Every atom names an observable, with a value of its domain (clear error otherwise)."""
    for a in atoms(f):
        if a.name not in observables:
            close = [n for n in observables if n.lower() == a.name.lower() or n.split(".")[0] == a.name]
            hint = f" (did you mean {', '.join(sorted(close)[:3])}?)" if close else ""
            raise PropertyError(f"unknown name '{a.name}' in property '{to_text(f)}'{hint}")
        dom = observables[a.name]
        if a.value is None:
            if not all(isinstance(v, bool) for v in dom):
                raise PropertyError(f"'{a.name}' is not boolean; compare it with a value of {dom}")
        elif not any(_same(v, a.value) for v in dom):
            raise PropertyError(f"value {a.value!r} is not in the domain of '{a.name}': {dom}")


# -- semantics on lassos and finite traces ------------------------------------------------------------
# The three semantics below differ only in the positions they evaluate and in their temporal
# operators; the boolean structure is one dispatch, :func:`_evaluate`.
Temporal = Callable[[str, list[bool], list[bool] | None], list[bool]]


def _evaluate(f: Formula, width: int, atom: Callable[[Atom], list[bool]], temporal: Temporal) -> list[bool]:
    """Truth of ``f`` at each of ``width`` positions: booleans here, ``X F G U R`` by ``temporal(op, a, b)``."""

    def ev(g: Formula) -> list[bool]:
        if isinstance(g, Const):
            return [g.value] * width
        if isinstance(g, Atom):
            return atom(g)
        if isinstance(g, Unary):
            a = ev(g.arg)
            return _not(a) if g.op == "!" else temporal(g.op, a, None)
        assert isinstance(g, Binary)
        a, b = ev(g.left), ev(g.right)
        if g.op == "&":
            return [x and y for x, y in zip(a, b, strict=True)]
        if g.op == "|":
            return [x or y for x, y in zip(a, b, strict=True)]
        if g.op == "->":
            return [(not x) or y for x, y in zip(a, b, strict=True)]
        return temporal(g.op, a, b)

    return ev(f)


def _not(a: list[bool]) -> list[bool]:
    return [not x for x in a]


def _atom_table(f: Formula, trace: Sequence[Mapping[str, Value]],
                column: Callable[[Atom], list[bool]] | None = None) -> dict[Atom, list[bool]]:
    if column is not None:
        return {a: column(a) for a in atoms(f)}
    return {a: [a.holds(s) for s in trace] for a in atoms(f)}


def evaluate_lasso(f: Formula, trace: Sequence[Mapping[str, Value]], loop_start: int) -> bool:
    """Exact LTL truth of ``f`` at position 0 of the infinite word ``trace[:loop_start] (trace[loop_start:])^ω``."""
    n = len(trace)
    if not 0 <= loop_start < n:
        raise ValueError("loop_start must index the trace")
    table = _atom_table(f, trace)

    def nxt(i: int) -> int:
        return i + 1 if i + 1 < n else loop_start

    def temporal(op: str, a: list[bool], b: list[bool] | None) -> list[bool]:
        if op == "X":
            return [a[nxt(i)] for i in range(n)]
        if op == "F":
            return _until([True] * n, a, nxt, n)
        if op == "G":
            return _not(_until([True] * n, _not(a), nxt, n))
        assert b is not None
        if op == "R":
            return _not(_until(_not(a), _not(b), nxt, n))
        return _until(a, b, nxt, n)

    return _evaluate(f, n, table.__getitem__, temporal)[0]


def _until(a: list[bool], b: list[bool], nxt: Callable[[int], int], n: int) -> list[bool]:
    """Least fixpoint of ``u = b | (a & X u)`` on the lasso."""
    u = list(b)
    changed = True
    while changed:
        changed = False
        for i in range(n - 1, -1, -1):
            if not u[i] and a[i] and u[nxt(i)]:
                u[i] = True
                changed = True
    return u


def _backward(n: int, last: bool, step: Callable[[int, bool], bool]) -> list[bool]:
    """``out[i] = step(i, out[i + 1])`` from the end, ``out[n] = last`` (returned without it)."""
    out = [False] * n
    acc = last
    for i in range(n - 1, -1, -1):
        acc = step(i, acc)
        out[i] = acc
    return out


def evaluate_finite(f: Formula, trace: Sequence[Mapping[str, Value]], strong_next: bool = True) -> bool:
    """LTLf truth of ``f`` at position 0 of a finite, non-empty trace.

    ``X g`` is the strong next (false at the last position), ``G g`` means g at every remaining
    position, ``F g`` at some remaining position, ``a U b``: b at some remaining position, a before.
    """
    n = len(trace)
    if n == 0:
        raise ValueError("empty trace")
    table = _atom_table(f, trace)

    def temporal(op: str, a: list[bool], b: list[bool] | None) -> list[bool]:
        if op == "X":
            return a[1:] + [not strong_next]
        if op == "G":
            return _backward(n, True, lambda i, acc: acc and a[i])
        if op == "F":
            return _backward(n, False, lambda i, acc: acc or a[i])
        assert b is not None
        if op == "R":
            return _backward(n, True, lambda i, acc: b[i] and (a[i] or acc))
        return _backward(n, False, lambda i, acc: b[i] or (a[i] and acc))

    return _evaluate(f, n, table.__getitem__, temporal)[0]


# -- negation normal form and 3-valued prefix semantics ------------------------------------------------
def nnf(f: Formula, negate: bool = False) -> Formula:
    """Negation normal form: negations only on atoms; adds ``R`` (release) and ``->`` is expanded."""
    if isinstance(f, Const):
        return Const(f.value != negate)
    if isinstance(f, Atom):
        return Atom(f.name, f.value, f.negated != negate) if negate else f
    if isinstance(f, Unary):
        if f.op == "!":
            return nnf(f.arg, not negate)
        if f.op == "X":
            return Unary("X", nnf(f.arg, negate))
        op = {"G": "F", "F": "G"}[f.op] if negate else f.op
        return Unary(op, nnf(f.arg, negate))
    assert isinstance(f, Binary)
    if f.op == "->":
        return nnf(Binary("|", Unary("!", f.left), f.right), negate)
    if f.op in ("&", "|"):
        op = {"&": "|", "|": "&"}[f.op] if negate else f.op
        return Binary(op, nnf(f.left, negate), nnf(f.right, negate))
    if f.op in ("U", "R"):
        op = {"U": "R", "R": "U"}[f.op] if negate else f.op
        return Binary(op, nnf(f.left, negate), nnf(f.right, negate))
    raise ValueError(f"unknown operator {f.op}")


def evaluate_prefix(f: Formula, trace: Sequence[Mapping[str, Value]], beyond: bool,
                    column: Callable[[Atom], list[bool]] | None = None) -> bool:
    """Truth of ``f`` on a finite prefix whose unknown continuation makes every subformula ``beyond``.

    On the negation normal form this bounds every infinite continuation: ``beyond=True`` gives an
    upper bound (False = every continuation violates ``f``: a bad prefix), ``beyond=False`` a lower
    bound (True = every continuation satisfies ``f``: a good prefix). ``column(atom)``, when
    given, is the atom's truth at each position of ``trace`` (a caller evaluating many
    formulas on one trace computes each atom once).
    """
    g0 = nnf(f)
    n = len(trace)
    table = _atom_table(g0, trace, column)

    # Positions 0..n, where n stands for "beyond the end".
    def temporal(op: str, a: list[bool], b: list[bool] | None) -> list[bool]:
        if op == "X":
            return a[1:] + [beyond]
        if op == "G":
            return _backward(n, beyond, lambda i, acc: a[i] and acc) + [beyond]
        if op == "F":
            return _backward(n, beyond, lambda i, acc: a[i] or acc) + [beyond]
        assert b is not None
        if op == "U":
            return _backward(n, beyond, lambda i, acc: b[i] or (a[i] and acc)) + [beyond]
        return _backward(n, beyond, lambda i, acc: b[i] and (a[i] or acc)) + [beyond]  # R

    return _evaluate(g0, n + 1, lambda atom: table[atom] + [beyond], temporal)[0]


def prefix_verdict(f: Formula, trace: Sequence[Mapping[str, Value]]) -> str:
    """``"violated"`` (bad prefix), ``"satisfied"`` (good prefix) or ``"pending"``."""
    if not evaluate_prefix(f, trace, beyond=True):
        return "violated"
    if evaluate_prefix(f, trace, beyond=False):
        return "satisfied"
    return "pending"
