"""Probabilistic verification: the tree's abstract model with rates on its environment (Storm DTMC).

The explicit model (:func:`~pipeinspect.verification.model.build_model`) says what *can* happen
at each tick. Here each boolean environment input becomes a two-state Markov chain whose per-tick
probabilities depend on the mission *context* — the ``phase``, ``status`` and ``reversed``
variables after the previous tick: the pipe is detected while the survey runs, lost while it is
tracked, timers expire, maneuvers finish, fail-safes trigger. Leaves whose abstraction lists
several outcomes for one input (a maneuver reported done may be the last waypoint or not) get
weights on those outcomes.

One hidden variable is added, because the tree cannot see it and the result depends on it: when
the pipe is lost while tracking, the loss is at a *gap* (buried stretch: the pipe goes on) with
probability ``gap_fraction``, else at an *end*. During the local search the pipe is re-detected
at the gap's rate, or (almost) never after an end. A search timer that expires at a gap declares
an end that is not one: the inspection is *partial* (a latched label ``partial``).

The product (model state × hidden loss kind × partial) is a DTMC, built with numpy and checked by
Storm against PCTL properties with rewards (``time`` in seconds, ``energy`` in Wh).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml

from .lasso import CsrArrays, bfs
from .ltl import Atom, Binary, Const, Formula, PropertyError, Unary, parse
from .model import Model

T = TypeVar("T")
NONE, GAP, END = 0, 1, 2  # the hidden kind of the current loss of the pipe


@dataclass(frozen=True)
class MissionShape:
    """Where the tree keeps what the rates depend on: the context variables (``phase``,
    ``status``, ``reversed``), the input that says the pipe is lost, the one that says the search
    timer expired, and the phase value in which a loss may be a gap or an end."""

    phase: str
    status: str
    reversed: str
    lost_input: str
    expired_input: str
    track_phase: str


@dataclass(frozen=True)
class Chain:
    """One boolean input in one context: P(True next tick | False now), P(True next | True now)."""

    rise: float
    stay: float

    def __post_init__(self) -> None:
        for name in ("rise", "stay"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"chain '{name}' must be a probability in [0, 1], got {v!r}")


@dataclass
class Rates:
    """Everything random in the probabilistic model, per tick of ``tick_s`` seconds.

    ``inputs[input][context]`` is the input's chain in that context; a context is
    ``"phase/status/reversed"`` where any part may be ``*`` (the most specific match wins).
    ``outcomes[leaf][status]`` weights the outcomes of a nondeterministic leaf (uniform where
    absent). ``power_w[context]`` is the vehicle's power, for the energy reward.
    ``timers[context] = (input, value)``: in that context the input reaches ``value`` after a
    duration that is nearly deterministic (a timer, the first crossing of a pipe): Erlang with
    ``timer_stages`` stages and the chain's mean, instead of geometric (memoryless).
    """

    tick_s: float = 1.0
    inputs: dict[str, dict[str, Chain]] = field(default_factory=dict)
    outcomes: dict[str, dict[str, float]] = field(default_factory=dict)
    gap_fraction: float = 0.0
    gap_redetect: float = 0.05
    end_redetect: float = 0.0
    power_w: dict[str, float] = field(default_factory=lambda: {"*/*/*": 60.0})
    timers: dict[str, tuple[str, bool]] = field(default_factory=dict)
    timer_stages: int = 8
    source: str = "defaults"

    def chain(self, name: str, phase: str, status: str, reversed_: bool) -> Chain | None:
        return _most_specific(self.inputs.get(name, {}), phase, status, reversed_)

    def power(self, phase: str, status: str, reversed_: bool) -> float:
        w = _most_specific(self.power_w, phase, status, reversed_)
        return 0.0 if w is None else w

    def to_dict(self) -> dict[str, Any]:
        return {
            "tick_s": self.tick_s, "source": self.source,
            "gap_fraction": self.gap_fraction, "gap_redetect": self.gap_redetect, "end_redetect": self.end_redetect,
            "inputs": {k: {c: {"rise": ch.rise, "stay": ch.stay} for c, ch in v.items()} for k, v in self.inputs.items()},
            "outcomes": self.outcomes, "power_w": self.power_w,
            "timers": {c: [name, value] for c, (name, value) in self.timers.items()}, "timer_stages": self.timer_stages,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], origin: str = "<rates>") -> Rates:
        try:
            inputs = {str(k): {str(c): Chain(float(ch["rise"]), float(ch["stay"])) for c, ch in v.items()}
                      for k, v in dict(data.get("inputs", {})).items()}
            rates = cls(
                tick_s=float(data.get("tick_s", 1.0)), inputs=inputs,
                outcomes={str(k): {str(s): float(w) for s, w in v.items()} for k, v in dict(data.get("outcomes", {})).items()},
                gap_fraction=float(data.get("gap_fraction", 0.0)), gap_redetect=float(data.get("gap_redetect", 0.05)),
                end_redetect=float(data.get("end_redetect", 0.0)),
                power_w={str(k): float(v) for k, v in dict(data.get("power_w", {"*/*/*": 60.0})).items()},
                timers={str(c): (str(t[0]), bool(t[1])) for c, t in dict(data.get("timers", {})).items()},
                timer_stages=int(data.get("timer_stages", 8)),
                source=str(data.get("source", origin)),
            )
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise ValueError(f"{origin}: not a rates file (inputs.<input>.<context>: {{rise, stay}}, …): {err}") from err
        for name in ("gap_fraction", "gap_redetect", "end_redetect"):
            v = getattr(rates, name)
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"{origin}: '{name}' must be a probability in [0, 1], got {v}")
        if not (math.isfinite(rates.tick_s) and rates.tick_s > 0.0):
            raise ValueError(f"{origin}: 'tick_s' must be a positive number of seconds, got {rates.tick_s}")
        for leaf, table in rates.outcomes.items():
            bad = {s: w for s, w in table.items() if not (math.isfinite(w) and w >= 0.0)}
            if bad:
                raise ValueError(f"{origin}: outcomes.{leaf}: weights must be finite numbers >= 0, got {bad}")
        bad_power = {c: w for c, w in rates.power_w.items() if not (math.isfinite(w) and w >= 0.0)}
        if bad_power:
            raise ValueError(f"{origin}: power_w: must be finite numbers of watts >= 0, got {bad_power}")
        if not 1 <= rates.timer_stages <= MAX_TIMER_STAGES:
            raise ValueError(f"{origin}: 'timer_stages' must be an integer in [1, {MAX_TIMER_STAGES}], "
                             f"got {rates.timer_stages}")
        return rates

    def write(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def load(cls, path: str | Path) -> Rates:
        from pipeinspect.config.strict_yaml import load_yaml_file

        p = Path(path)
        data = load_yaml_file(p, "rates file")  # a ConfigError (a ValueError) names the file and line
        if not isinstance(data, dict):
            raise ValueError(f"{p}: a rates file is a mapping (tick_s, inputs, outcomes, …)")
        return cls.from_dict(data, str(p))


def _most_specific(table: Mapping[str, T], phase: str, status: str, reversed_: bool) -> T | None:
    """The value of the most specific context pattern of ``table`` that matches (None if none)."""
    best: tuple[int, T] | None = None
    for pattern, value in table.items():
        score = _match(pattern, phase, status, reversed_)
        if score is not None and (best is None or score > best[0]):
            best = (score, value)
    return None if best is None else best[1]


def _match(pattern: str, phase: str, status: str, reversed_: bool) -> int | None:
    parts = pattern.split("/")
    parts += ["*"] * (3 - len(parts))
    want = (phase, status, "1" if reversed_ else "0")
    score = 0
    for p, w in zip(parts, want, strict=True):
        if p == "*":
            continue
        if p != w:
            return None
        score += 1
    return score


# -- the product DTMC -----------------------------------------------------------------------------


@dataclass
class Dtmc:
    """The product chain as arrays (row-sorted), with labels and rewards per product state."""

    n_states: int
    rows: np.ndarray
    cols: np.ndarray
    probs: np.ndarray
    initial: list[int]
    initial_weights: np.ndarray  # P(tick 0 ends in each initial state): the leaves' choices at tick 0
    labels: dict[str, np.ndarray]
    rewards: dict[str, np.ndarray]
    model_state: np.ndarray  # product state -> model state
    seconds: float
    max_row_error: float


def _field(model: Model, name: str) -> tuple[int, tuple[Any, ...]]:
    try:
        return model.layout.observable_field(name)
    except KeyError as err:
        raise PropertyError(f"the probabilistic model needs the variable '{name}' in the tree") from err


def build_dtmc(model: Model, shape: MissionShape, rates: Rates) -> Dtmc:
    """The model with ``rates``: every transition gets a probability; unreachable states are dropped.

    Product state = (model state, hidden loss kind, partial latch, timer stage).
    """
    t0 = time.perf_counter()
    lay = model.layout
    m = model.matrix()
    n = model.n_states
    src = np.repeat(np.arange(n, dtype=np.int64), np.diff(model.offsets))
    tgt = model.targets
    f_phase, d_phase = _field(model, shape.phase)
    f_status, d_status = _field(model, shape.status)
    f_rev, d_rev = _field(model, shape.reversed)
    n_s, n_r = len(d_status), len(d_rev)
    ctx_of = (m[:, f_phase].astype(np.int64) * n_s + m[:, f_status]) * n_r + m[:, f_rev]
    contexts = [(str(a), str(b), bool(c)) for a in d_phase for b in d_status for c in d_rev]
    ctx_src, ctx_tgt = ctx_of[src], ctx_of[tgt]
    track_ctx = np.array([c[0] == shape.track_phase for c in contexts])
    env_names = [e.name for e in lay.env]
    # which input (if any) is a staged timer in each context, and its pattern (for resets)
    timer_input = np.full(len(contexts), -1)
    timer_target = np.zeros(len(contexts), dtype=bool)
    timer_key = np.full(len(contexts), -1)
    patterns = list(rates.timers)
    for c, ctx in enumerate(contexts):
        best: tuple[int, int] | None = None
        for k, pattern in enumerate(patterns):
            score = _match(pattern, *ctx)
            if score is not None and (best is None or score > best[0]):
                best = (score, k)
        if best is not None:
            name, value = rates.timers[patterns[best[1]]]
            if name in env_names:
                timer_input[c] = env_names.index(name)
                timer_target[c] = bool(value)
                timer_key[c] = best[1]
    stages = max(int(rates.timer_stages), 1)
    t_in = timer_input[ctx_src]
    prob = np.ones((3, len(src)))  # every input but the staged one, per hidden loss kind
    change_p = np.zeros((3, len(src)))  # per-tick probability of the staged input's change
    x_same = np.ones(len(src), dtype=bool)
    x_ready = np.zeros(len(src), dtype=bool)  # the staged input is not yet at its target value
    for k, env in enumerate(lay.env):
        fi = lay.var_field[env.name]
        dom = env.domain
        if tuple(dom) != (False, True):
            raise PropertyError(f"the probabilistic model handles boolean inputs only ('{env.name}': {dom})")
        allowed = np.array([[nv in env.next_values(cur) for nv in dom] for cur in dom], dtype=float)
        table = np.zeros((3, len(contexts), 2, 2))
        for c, (ph, st, rv) in enumerate(contexts):
            ch = rates.chain(env.name, ph, st, rv) or Chain(0.5, 0.5)
            for h in (NONE, GAP, END):
                stay = ch.stay
                if env.name == shape.lost_input and ph == shape.track_phase and h != NONE:
                    stay = 1.0 - (rates.gap_redetect if h == GAP else rates.end_redetect)
                row = np.array([[1.0 - ch.rise, ch.rise], [1.0 - stay, stay]]) * allowed
                sums = row.sum(axis=1, keepdims=True)
                table[h, c] = np.divide(row, sums, out=allowed / allowed.sum(axis=1, keepdims=True), where=sums > 0)
        cur, nxt = m[src, fi], m[tgt, fi]
        staged = (t_in == k) & (cur != timer_target[ctx_src])
        for h in (NONE, GAP, END):
            factor = table[h, ctx_src, cur, nxt]
            prob[h] *= np.where(staged, 1.0, factor)
            change_p[h] = np.where(staged, table[h, ctx_src, cur, 1 - cur], change_p[h])
        x_same = np.where(staged, cur == nxt, x_same)
        x_ready |= staged
        # drop what this input made impossible (most transitions: inputs that cannot change in
        # their context) before the next input is weighed; a group of leaf outcomes shares its
        # env values, so it goes as a whole
        keep = prob.max(axis=0) > 0.0
        if not keep.all():
            src, tgt, ctx_src, ctx_tgt, t_in = src[keep], tgt[keep], ctx_src[keep], ctx_tgt[keep], t_in[keep]
            prob, change_p, x_same, x_ready = prob[:, keep], change_p[:, keep], x_same[keep], x_ready[keep]
    weight = _choice_weights(model, rates, src, tgt, m, f_phase, d_phase)
    prob *= weight[None, :]
    # most transitions are impossible under the rates (inputs that cannot change in their context)
    live = (prob.max(axis=0) > 0.0) & ((change_p.max(axis=0) > 0.0) | ~x_ready | x_same)
    src, tgt, ctx_src, ctx_tgt = src[live], tgt[live], ctx_src[live], ctx_tgt[live]
    prob, change_p, x_same, x_ready = prob[:, live], change_p[:, live], x_same[live], x_ready[live]
    f_lost, _ = _field(model, shape.lost_input)
    f_exp, _ = _field(model, shape.expired_input)
    lost_s, lost_t = m[src, f_lost].astype(bool), m[tgt, f_lost].astype(bool)
    rises = track_ctx[ctx_src] & ~lost_s & lost_t
    resets = (lost_s & ~lost_t) | (~m[src, f_rev].astype(bool) & m[tgt, f_rev].astype(bool))
    expiry = ~m[src, f_exp].astype(bool) & m[tgt, f_exp].astype(bool)
    same_timer = timer_key[ctx_src] == timer_key[ctx_tgt]
    g = rates.gap_fraction
    rows_l: list[np.ndarray] = []
    cols_l: list[np.ndarray] = []
    vals_l: list[np.ndarray] = []

    def pid(state: np.ndarray | int, h: np.ndarray | int, p: np.ndarray | int, c: np.ndarray | int) -> np.ndarray:
        return ((np.asarray(state) * 3 + h) * 2 + p) * stages + c

    for h in (NONE, GAP, END):
        # the hidden loss kind after the tick: (selector, new kind, share)
        kinds = [(~rises & ~resets, h, 1.0), (resets & ~rises, NONE, 1.0)]
        kinds += [(rises, GAP, g), (rises, END, 1.0 - g)]
        q = np.minimum(change_p[h] * stages, 1.0)
        for c in range(stages):
            # the staged input: (selector, factor, next stage)
            if c < stages - 1:
                timer = [(x_ready & x_same, 1.0 - q, c), (x_ready & x_same, q, c + 1)]
            else:
                timer = [(x_ready & x_same, 1.0 - q, c), (x_ready & ~x_same, q, 0)]
            timer.append((~x_ready, np.ones(len(src)), 0))
            for p in (0, 1):
                p_new = np.maximum(p, (expiry & (h == GAP)).astype(np.int64))
                for sel_k, h2, share in kinds:
                    if share <= 0.0:
                        continue
                    for sel_t, factor, c2 in timer:
                        val = prob[h] * share * factor
                        sel = sel_k & sel_t & (val > 0)
                        if not sel.any():
                            continue
                        c_next = np.where(same_timer[sel] & x_ready[sel], c2, 0)
                        rows_l.append(pid(src[sel], h, p, c))
                        cols_l.append(pid(tgt[sel], h2, p_new[sel], c_next))
                        vals_l.append(val[sel] if np.ndim(val) else np.full(int(sel.sum()), val))
    rows = np.concatenate(rows_l)
    cols = np.concatenate(cols_l)
    vals = np.concatenate(vals_l)
    n_full = n * 6 * stages
    first = np.asarray(model.initial, dtype=np.int64)
    first_w = _choice_weights(model, rates, np.zeros(len(first), dtype=np.int64), first, m, f_phase, d_phase)
    keep_first = first_w > 0.0
    first, first_w = first[keep_first], first_w[keep_first] / first_w[keep_first].sum()
    initial_full = [int(pid(i, NONE, 0, 0)) for i in first]
    # duplicates summed, entries sorted by (row, column): a CSR graph for the reachability search
    edge, where = np.unique(rows * n_full + cols, return_inverse=True)
    vals = np.bincount(where, weights=vals)
    rows, cols = edge // n_full, edge % n_full
    dist, _, _ = bfs(CsrArrays(np.searchsorted(rows, np.arange(n_full + 1)), cols),
                      np.asarray(initial_full, dtype=np.int64))
    reach = dist >= 0
    kept = np.flatnonzero(reach)
    inside = reach[rows] & reach[cols]
    renumber = np.cumsum(reach) - 1  # increasing: the kept entries stay sorted
    rows, cols, vals = renumber[rows[inside]], renumber[cols[inside]], vals[inside]
    sums = np.bincount(rows, weights=vals, minlength=len(kept))
    max_err = float(np.max(np.abs(sums - 1.0))) if len(sums) else 0.0
    vals = vals / sums[rows]
    new_id = np.full(n_full, -1, dtype=np.int64)
    new_id[kept] = np.arange(len(kept))
    model_state = kept // (6 * stages)
    partial = ((kept // stages) % 2).astype(bool)
    tick = rates.tick_s
    power = np.array([rates.power(*c) for c in contexts])
    return Dtmc(
        n_states=len(kept), rows=rows, cols=cols, probs=vals, initial=[int(new_id[s0]) for s0 in initial_full],
        initial_weights=first_w,
        labels={"partial": partial},
        rewards={"time": np.full(len(kept), tick), "energy": power[ctx_of[model_state]] * tick / 3600.0},
        model_state=model_state, seconds=time.perf_counter() - t0, max_row_error=max_err,
    )


def _choice_weights(model: Model, rates: Rates, src: np.ndarray, tgt: np.ndarray, m: np.ndarray,
                    f_phase: int, d_phase: Sequence[Any]) -> np.ndarray:
    """Weights of the tree's own nondeterminism: several successors for the same inputs are the
    outcomes of nondeterministic leaves, weighted by ``rates.outcomes`` (uniform by default). A
    weight is keyed by the leaf's status, or by ``STATUS/phase`` (the phase after the tick) where
    two outcomes share a status; ``INPUT=0:STATUS[/phase]`` keys weigh the outcomes of a tick in
    which the boolean input had that value (they replace the leaf's plain keys there): a survey
    that is not reported done ends only when the budget is short, not as a done one does."""
    lay = model.layout
    n_env = len(lay.env)
    env_code = np.zeros(len(tgt), dtype=np.int64)
    for k in range(n_env):
        env_code |= m[tgt, k].astype(np.int64) << k
    group = src * (1 << n_env) + env_code
    _, inverse, counts = np.unique(group, return_inverse=True, return_counts=True)
    w = np.ones(len(tgt))
    if np.all(counts == 1):
        return w
    from .model import STATUS_NAMES

    for leaf, table in rates.outcomes.items():
        try:
            info = lay.node(leaf)
        except KeyError:
            continue
        active = m[tgt, info.active_field].astype(bool)
        factor = np.ones(len(tgt))
        for (name, value), sub in _qualified(table).items():
            # weight[status code, phase code]: "STATUS/phase" where given, else "STATUS" for every phase
            table2 = np.array([[sub.get(f"{st}/{ph}", sub.get(st, 0.0)) for ph in d_phase] for st in STATUS_NAMES])
            if table2.sum() <= 0.0:
                continue
            if name is None:
                here = np.ones(len(tgt), dtype=bool)
            elif name in lay.var_field:
                here = m[tgt, lay.var_field[name]] == value
            else:
                continue
            factor = np.where(here, table2[m[tgt, info.status_field], m[tgt, f_phase]], factor)
        w = np.where(active, w * factor, w)
    total = np.bincount(inverse, weights=w)
    size = counts[inverse]
    uniform = 1.0 / size
    norm = np.divide(w, total[inverse], out=uniform.copy(), where=total[inverse] > 0)
    return np.where(size > 1, norm, 1.0)


def _qualified(table: Mapping[str, float]) -> dict[tuple[str | None, int], dict[str, float]]:
    """A leaf's outcome weights split by qualifier: ``(None, 0)`` for the plain keys, then
    ``(input, value)`` for each ``input=value:`` prefix (applied after, so they win)."""
    out: dict[tuple[str | None, int], dict[str, float]] = {(None, 0): {}}
    for key, weight in table.items():
        cond, colon, rest = key.partition(":")
        if colon:
            name, eq, value = cond.partition("=")
            if not eq or value not in ("0", "1"):
                raise PropertyError(f"outcome weight key '{key}': expected 'INPUT=0:STATUS' or 'INPUT=1:STATUS'")
            out.setdefault((name, int(value)), {})[rest] = weight
        else:
            out[(None, 0)][key] = weight
    return out


# -- properties -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PctlProperty:
    name: str
    text: str  # Storm PCTL over quoted label names


@dataclass
class PctlFile:
    labels: dict[str, Formula]
    properties: list[PctlProperty]


MAX_PCTL_NESTING = 100
MAX_TIMER_STAGES = 64  # stages of a timer's phase-type chain (the model grows with them)


def parse_pctl(source: str, origin: str = "<pctl>") -> PctlFile:
    """``label NAME = <propositional formula>`` and ``NAME: <Storm PCTL>`` lines, ``#`` comments."""
    labels: dict[str, Formula] = {}
    props: list[PctlProperty] = []
    for lineno, raw in enumerate(source.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"{origin}:{lineno}"
        if line.startswith("label "):
            name, eq, expr = line[6:].partition("=")
            name = name.strip()
            if not eq or not name.isidentifier():
                raise PropertyError(f"{where}: expected 'label NAME = formula'")
            try:
                labels[name] = parse(expr.strip())
            except PropertyError as err:
                raise PropertyError(f"{where}: label '{name}': {err}") from err
            continue
        name, colon, text = line.partition(":")
        if not colon or not name.strip().isidentifier() or not text.strip():
            raise PropertyError(f"{where}: expected 'name: P=? [...]' or 'label NAME = formula'")
        depth = deepest = 0
        for ch in text:  # Storm's parser recurses per bracket: a deep nesting crashes the process
            depth += (ch in "([{") - (ch in ")]}")
            deepest = max(deepest, depth)
        if deepest > MAX_PCTL_NESTING:
            raise PropertyError(f"{where}: brackets nested {deepest} deep; at most {MAX_PCTL_NESTING}")
        props.append(PctlProperty(name.strip(), text.strip()))
    names = [p.name for p in props]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise PropertyError(f"{origin}: property names used twice: {dup}")
    return PctlFile(labels, props)


def label_masks(model: Model, dtmc: Dtmc, labels: Mapping[str, Formula]) -> dict[str, np.ndarray]:
    """Evaluate propositional label formulas on every product state (labels may use earlier labels)."""
    from .labels import atom_mask

    out = dict(dtmc.labels)

    def ev(f: Formula) -> np.ndarray:
        if isinstance(f, Const):
            return np.full(dtmc.n_states, bool(f.value))
        if isinstance(f, Atom):
            if f.value is None and f.name in out:
                mask = out[f.name]
                return ~mask if f.negated else mask
            return atom_mask(model, f)[dtmc.model_state]
        if isinstance(f, Unary) and f.op == "!":
            return ~ev(f.arg)
        if isinstance(f, Binary) and f.op in ("&", "|", "->"):
            a, b = ev(f.left), ev(f.right)
            return a & b if f.op == "&" else (a | b if f.op == "|" else ~a | b)
        raise PropertyError(f"a label is propositional (no temporal operators): {f}")

    for name, f in labels.items():
        out[name] = ev(f)
    return out


@dataclass
class PctlResult:
    name: str
    text: str
    value: float
    seconds: float


@dataclass
class ProbabilisticReport:
    states: int
    transitions: int
    model_states: int
    seconds: float
    build_seconds: float
    results: list[PctlResult]
    rates_source: str

    def value(self, name: str) -> float:
        for r in self.results:
            if r.name == name:
                return r.value
        raise KeyError(name)

    def to_json(self) -> dict[str, Any]:
        return {
            "states": self.states, "transitions": self.transitions, "model_states": self.model_states,
            "seconds": round(self.seconds, 4), "build_seconds": round(self.build_seconds, 4),
            "rates": self.rates_source,
            "properties": [{"name": r.name, "property": r.text, "value": r.value, "seconds": round(r.seconds, 4)}
                           for r in self.results],
        }


def to_storm(dtmc: Dtmc, labels: Mapping[str, np.ndarray]) -> Any:
    import stormpy.datastructures as ds
    import stormpy.models as sm

    builder = ds.SparseMatrixBuilder(rows=dtmc.n_states, columns=dtmc.n_states, entries=len(dtmc.probs),
                                     force_dimensions=False, has_custom_row_grouping=False)
    builder.add_next_values(dtmc.rows.tolist(), dtmc.cols.tolist(), dtmc.probs.tolist())
    matrix = builder.build()
    labeling = sm.StateLabeling(dtmc.n_states)
    labeling.add_label("init")
    labeling.set_states("init", ds.BitVector(dtmc.n_states, dtmc.initial))
    for name, mask in labels.items():
        labeling.add_label(name)
        labeling.set_states(name, ds.BitVector(dtmc.n_states, np.flatnonzero(mask).tolist()))
    rewards = {name: sm.SparseRewardModel(optional_state_reward_vector=vec.tolist()) for name, vec in dtmc.rewards.items()}
    components = sm.SparseModelComponents(transition_matrix=matrix, state_labeling=labeling, reward_models=rewards)
    return sm.SparseDtmc(components)


def check(model: Model, shape: MissionShape, rates: Rates, pctl: PctlFile) -> ProbabilisticReport:
    """Every PCTL property's value in the initial state of the product DTMC."""
    import stormpy

    t0 = time.perf_counter()
    dtmc = build_dtmc(model, shape, rates)
    masks = label_masks(model, dtmc, pctl.labels)
    storm_model = to_storm(dtmc, masks)
    results = []
    for p in pctl.properties:
        t1 = time.perf_counter()
        try:
            prop = stormpy.parse_properties(p.text)
        except RuntimeError as err:
            raise PropertyError(f"property '{p.name}': Storm cannot parse '{p.text}': {err}") from err
        if not prop:
            raise PropertyError(f"property '{p.name}': Storm parsed nothing from '{p.text}'")
        res = stormpy.model_checking(storm_model, prop[0], only_initial_states=True)
        value = float(sum(w * res.get_value(s) for s, w in zip(dtmc.initial, dtmc.initial_weights, strict=True)))
        results.append(PctlResult(p.name, p.text, value, time.perf_counter() - t1))
    return ProbabilisticReport(dtmc.n_states, len(dtmc.probs), model.n_states, time.perf_counter() - t0 + model.seconds,
                               dtmc.seconds, results, rates.source)


def load_pctl(path: str | Path) -> PctlFile:
    p = Path(path)
    if p.exists() and not p.is_file():  # a fifo would block the read, a folder cannot be read
        raise PropertyError(f"cannot read PCTL file {p}: not a regular file")
    try:
        pctl = parse_pctl(p.read_text(), str(p))
    except (OSError, UnicodeDecodeError) as err:
        raise PropertyError(f"cannot read PCTL file {p}: {err}") from err
    if not pctl.properties:
        raise PropertyError(f"PCTL file {p} holds no properties (expected 'name: P=? [...]' lines)")
    return pctl
