"""Counterexample search on the explicit model, vectorised: product with a Büchi automaton, fair SCCs.

The verdict always comes from a model checker; this module builds the witness lasso
``prefix (loop)^ω`` for a property reported violated. The negated property is put in negation
normal form and split into its top-level conjuncts:

* fairness conjuncts over propositional ``p``/``q`` are handled on the model directly, without
  automaton states: ``G F p`` (Büchi: the loop visits ``p``), ``F G p`` (co-Büchi: the loop stays
  in ``p``), ``F G p | G F q`` (Streett: a loop visiting ``!p`` visits ``q``);
* the rest goes through the GPVW tableau (``buchi.to_automaton``), which stays small once the
  fairness part is taken out (the 5-conjunct ``mission_ends`` gives 3,564 automaton states
  whole, 2 without its fairness conjuncts).

The product graph is a ``scipy.sparse`` matrix built from numpy masks; reachability and
shortest paths are level-synchronous BFS on it, SCCs come from ``scipy.sparse.csgraph`` (imported
only for this search), and
Streett pairs are resolved by Emerson–Lei refinement (drop the ``!p`` states of an SCC that
misses ``q``, split again). The prefix is a shortest path to the nearest fair SCC; the loop
visits each acceptance set by shortest paths inside that SCC.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .buchi import to_automaton
from .labels import atom_mask
from .ltl import Atom, Binary, Const, Formula, Unary, nnf
from .model import Model

if TYPE_CHECKING:
    from scipy import sparse


def prop_mask(model: Model, f: Formula, cache: dict[Atom, np.ndarray] | None = None) -> np.ndarray | None:
    """Boolean array over the model's states for a propositional ``f``; None if ``f`` is temporal."""
    cache = {} if cache is None else cache
    if isinstance(f, Const):
        return np.full(model.n_states, f.value, dtype=bool)
    if isinstance(f, Atom):
        if f not in cache:
            cache[f] = atom_mask(model, f)
        return cache[f]
    if isinstance(f, Unary):
        if f.op != "!":
            return None
        m = prop_mask(model, f.arg, cache)
        return None if m is None else ~m
    assert isinstance(f, Binary)
    if f.op not in ("&", "|", "->"):
        return None
    a, b = prop_mask(model, f.left, cache), prop_mask(model, f.right, cache)
    if a is None or b is None:
        return None
    return a & b if f.op == "&" else (a | b if f.op == "|" else ~a | b)


def _conjuncts(f: Formula) -> list[Formula]:
    if isinstance(f, Binary) and f.op == "&":
        return _conjuncts(f.left) + _conjuncts(f.right)
    return [f]


def _gf(f: Formula) -> Formula | None:
    if isinstance(f, Unary) and f.op == "G" and isinstance(f.arg, Unary) and f.arg.op == "F":
        return f.arg.arg
    return None


def _fg(f: Formula) -> Formula | None:
    if isinstance(f, Unary) and f.op == "F" and isinstance(f.arg, Unary) and f.arg.op == "G":
        return f.arg.arg
    return None


@dataclass
class _Fairness:
    buchi: list[np.ndarray]  # the loop visits each
    cobuchi: np.ndarray  # the loop stays inside
    streett: list[tuple[np.ndarray, np.ndarray]]  # (c, d): a loop visiting c visits d
    residual: Formula


def split_fairness(model: Model, negated: Formula) -> _Fairness:
    """Take the model-level fairness conjuncts out of ``negated`` (see the module docstring)."""
    cache: dict[Atom, np.ndarray] = {}
    buchi: list[np.ndarray] = []
    cob = np.ones(model.n_states, dtype=bool)
    streett: list[tuple[np.ndarray, np.ndarray]] = []
    rest: list[Formula] = []
    for c in _conjuncts(nnf(negated)):
        p = _gf(c)
        if p is not None and (m := prop_mask(model, p, cache)) is not None:
            buchi.append(m)
            continue
        p = _fg(c)
        if p is not None and (m := prop_mask(model, p, cache)) is not None:
            cob &= m
            continue
        if isinstance(c, Binary) and c.op == "|":
            pair = None
            for left, right in ((c.left, c.right), (c.right, c.left)):
                p, q = _fg(left), _gf(right)
                if p is not None and q is not None:
                    mp, mq = prop_mask(model, p, cache), prop_mask(model, q, cache)
                    if mp is not None and mq is not None:
                        pair = (~mp, mq)
                        break
            if pair is not None:
                streett.append(pair)
                continue
        rest.append(c)
    residual: Formula = Const(True)
    for r in rest:
        residual = r if residual == Const(True) else Binary("&", residual, r)
    return _Fairness(buchi, cob, streett, residual)


def bfs(graph: Any, sources: np.ndarray, within: np.ndarray | None = None,
         goal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """Level-synchronous BFS: (distance, predecessor, first goal node reached or -1).

    ``graph`` is anything with CSR ``indptr``/``indices`` and a ``shape`` (a scipy matrix, or the
    model's own successor arrays: :class:`CsrArrays`).

    ``within`` (bool per node) restricts the nodes entered; ``goal`` (bool per node) stops at
    the first level that reaches it (sources themselves are not goals).
    """
    n = graph.shape[0]
    dist = np.full(n, -1, dtype=np.int64)
    pred = np.full(n, -1, dtype=np.int64)
    frontier = np.unique(sources)
    dist[frontier] = 0
    level = 0
    indptr, indices = graph.indptr, graph.indices
    while frontier.size:
        level += 1
        starts, ends = indptr[frontier], indptr[frontier + 1]
        counts = ends - starts
        if not counts.sum():
            break
        rows = np.repeat(frontier, counts)
        offs = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        cols = indices[np.repeat(starts, counts) + offs]
        fresh = dist[cols] < 0
        if within is not None:
            fresh &= within[cols]
        cols, rows = cols[fresh], rows[fresh]
        cols, first = np.unique(cols, return_index=True)
        rows = rows[first]
        dist[cols] = level
        pred[cols] = rows
        if goal is not None:
            hit = cols[goal[cols]]
            if hit.size:
                return dist, pred, int(hit[0])
        frontier = cols
    return dist, pred, -1


def _path(pred: np.ndarray, node: int) -> list[int]:
    out = [node]
    while pred[out[-1]] >= 0:
        out.append(int(pred[out[-1]]))
    return out[::-1]


@dataclass(frozen=True)
class CsrArrays:
    """The model's successor arrays read as a CSR graph (they already are one): no scipy needed."""

    indptr: np.ndarray
    indices: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.indptr) - 1, len(self.indptr) - 1)


def invariant_lasso(model: Model, bad: np.ndarray) -> tuple[list[int], int] | None:
    """A lasso reaching a ``bad`` state (the negation of an invariant ``G p``): a shortest path to
    the nearest bad state, then a shortest cycle through it — or, where that state is on no
    cycle, through the first state on one along its first successors. None if no bad state is
    reachable. No product automaton (and no scipy) is needed."""
    graph = CsrArrays(model.offsets, model.targets)
    initial = np.asarray(model.initial, dtype=np.int64)
    hit_initial = initial[bad[initial]]
    if hit_initial.size:
        hit, pred = int(hit_initial[0]), np.full(model.n_states, -1, dtype=np.int64)
    else:
        _, pred, hit = bfs(graph, initial, goal=bad)
        if hit < 0:
            return None
    prefix = _path(pred, hit)
    entry = hit
    for _ in range(model.n_states):  # an infinite walk of a finite graph meets a cycle within n steps
        succ = graph.indices[graph.indptr[entry]:graph.indptr[entry + 1]]
        if entry in succ:
            return [int(k) for k in prefix], len(prefix) - 1  # a self-loop
        back = np.zeros(model.n_states, dtype=bool)
        back[entry] = True
        _, pred2, found = bfs(graph, succ, goal=back)
        if found >= 0:  # the shortest cycle through the entry
            cycle = _path(pred2, entry)[:-1]
            return [int(k) for k in prefix + cycle], len(prefix) - 1
        entry = int(succ[0])  # on no cycle: one step on
        prefix.append(entry)
    raise RuntimeError("internal error: no cycle after the violating state")


def find_lasso(model: Model, negated: Formula, fast_invariants: bool = True) -> tuple[list[int], int] | None:
    """A lasso of model states satisfying ``negated`` (states, loop start), or None if none exists.

    ``negated`` = ``F !p`` (a violated invariant) goes to :func:`invariant_lasso` unless
    ``fast_invariants`` is False (then through the product like any other formula).
    """
    eventually = nnf(negated)
    if fast_invariants and isinstance(eventually, Unary) and eventually.op == "F":
        bad = prop_mask(model, eventually.arg)
        if bad is not None:  # !G p: reach a !p state
            return invariant_lasso(model, bad)
    from scipy import sparse

    fair = split_fairness(model, negated)
    aut = to_automaton(fair.residual)
    n, nq = model.n_states, len(aut.labels)
    cache: dict[Atom, np.ndarray] = {}
    ok = []
    for lab in aut.labels:
        mask = np.ones(n, dtype=bool)
        for lit in lab:
            m = prop_mask(model, lit, cache)
            assert m is not None
            mask &= m
        ok.append(mask)
    src = np.repeat(np.arange(n, dtype=np.int64), np.diff(model.offsets))
    dst = model.targets
    rows, cols = [], []
    for q in range(nq):
        ok_src = ok[q][src]
        for q2 in aut.successors[q]:
            keep = ok_src & ok[q2][dst]
            rows.append(q * n + src[keep])
            cols.append(q2 * n + dst[keep])
    size = nq * n + 1  # the last node is a virtual source before the initial states
    source = size - 1
    init = [q * n + s for q in aut.initial for s in model.initial if ok[q][s]]
    rows.append(np.full(len(init), source, dtype=np.int64))
    cols.append(np.asarray(init, dtype=np.int64))
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = sparse.csr_matrix((np.ones(r.size, dtype=np.int8), (r, c)), shape=(size, size))
    graph.sum_duplicates()
    dist, pred, _ = bfs(graph, np.array([source]))
    reach = dist >= 0
    reach[source] = False
    state_of = np.arange(size) % n
    loop_ok = reach & fair.cobuchi[state_of]
    loop_ok[source] = False
    accept = [np.isin(np.arange(size) // n, sorted(a)) & (np.arange(size) < source) for a in aut.accepting]
    accept += [b[state_of] for b in fair.buchi]
    streett = [(cm[state_of], dm[state_of]) for cm, dm in fair.streett]
    members = _fair_scc(graph, np.flatnonzero(loop_ok), accept, streett, dist)
    if members is None:
        return None
    inside = np.zeros(size, dtype=bool)
    inside[members] = True
    entry = int(members[np.argmin(dist[members])])
    prefix = _path(pred, entry)[1:]  # drop the virtual source
    loop = [entry]
    targets = list(accept) + [d for cm, d in streett if cm[members].any()]
    for t in targets:
        if t[loop[-1]]:
            continue
        _, p, hit = bfs(graph, np.array([loop[-1]]), inside, t & inside)
        loop.extend(_path(p, hit)[1:])
    back = np.zeros(size, dtype=bool)
    back[entry] = True
    cur = loop[-1]
    if cur != entry:
        _, p, hit = bfs(graph, np.array([cur]), inside, back)
        loop.extend(_path(p, hit)[1:-1])
    else:  # back from the entry itself: a self-loop, or the shortest cycle through it
        succ = graph.indices[graph.indptr[entry]:graph.indptr[entry + 1]]
        succ = succ[inside[succ]]
        if entry not in succ:
            _, p, hit = bfs(graph, succ, inside, back)
            loop.extend(_path(p, hit)[:-1])
    run = prefix[:-1] + loop
    return [int(state_of[k]) for k in run], len(prefix) - 1


def _fair_scc(graph: sparse.csr_matrix, candidates: np.ndarray, accept: list[np.ndarray],
              streett: list[tuple[np.ndarray, np.ndarray]], dist: np.ndarray) -> np.ndarray | None:
    """Members of a non-trivial SCC (within ``candidates``) meeting every acceptance set and
    Streett pair, the nearest to the source; None if there is none."""
    from scipy.sparse import csgraph

    cand = candidates
    while cand.size:
        sub = graph[cand][:, cand]
        ncomp, label = csgraph.connected_components(sub, directed=True, connection="strong")
        size = np.bincount(label, minlength=ncomp)
        loops = np.zeros(ncomp, dtype=bool)
        diag = sub.diagonal() != 0
        loops[label[diag]] = True
        good = (size > 1) | loops
        for a in accept:
            good &= np.bincount(label[a[cand]], minlength=ncomp) > 0
        drop = np.zeros(cand.size, dtype=bool)
        fine = good.copy()
        for cm, dm in streett:
            visits_c = np.bincount(label[cm[cand]], minlength=ncomp) > 0
            visits_d = np.bincount(label[dm[cand]], minlength=ncomp) > 0
            bad = good & visits_c & ~visits_d
            fine &= ~bad
            drop |= bad[label] & cm[cand]
        if fine.any():
            comps = np.flatnonzero(fine)
            best = comps[np.argmin([dist[cand[label == k]].min() for k in comps])] if comps.size < 64 else None
            if best is None:  # many candidates: the nearest member decides
                fine_nodes = fine[label]
                k = label[fine_nodes][np.argmin(dist[cand[fine_nodes]])]
                best = k
            return cand[label == best]
        # refine the SCCs that failed only a Streett pair; the others cannot contain a fair cycle
        keep = (good[label]) & ~drop
        if not drop.any():
            return None
        cand = cand[keep]
    return None
