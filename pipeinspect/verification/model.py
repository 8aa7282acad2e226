"""Explicit-state model of a py_trees tree: one model step is exactly one ``root.tick_once()``.

The tree is compiled into closures that mirror py_trees 2.6 (``tick``/``stop`` of Sequence,
Selector, Parallel and the supported decorators) over a flat list of small integers:

``[env values | blackboard values | node statuses | memory (current child) | one-shot results | active]``

States are stored as ``bytes`` of that list. A state is the snapshot *after* a tick: the env
values used in that tick, the blackboard and every node's status after it, and which nodes were
ticked (``active``). Initial states are the results of tick 0, run with every variable at its
initial value; every later tick first moves each env input to one of its successors.
"""

from __future__ import annotations

import itertools
import time
from array import array
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import py_trees
from py_trees import common, composites, decorators

from .abstraction import EnvInput, LeafAbstraction, Value, Variable

INVALID, RUNNING, SUCCESS, FAILURE = 0, 1, 2, 3
STATUS_NAMES = ("INVALID", "RUNNING", "SUCCESS", "FAILURE")
STATUS_CODE = {
    common.Status.INVALID: INVALID,
    common.Status.RUNNING: RUNNING,
    common.Status.SUCCESS: SUCCESS,
    common.Status.FAILURE: FAILURE,
}

# child status -> decorator status, for the stateless decorators (index = status code)
_DECORATOR_TABLES: dict[type, tuple[int, int, int, int]] = {
    decorators.Inverter: (INVALID, RUNNING, FAILURE, SUCCESS),
    decorators.SuccessIsFailure: (INVALID, RUNNING, FAILURE, FAILURE),
    decorators.FailureIsSuccess: (INVALID, RUNNING, SUCCESS, SUCCESS),
    decorators.FailureIsRunning: (INVALID, RUNNING, SUCCESS, RUNNING),
    decorators.RunningIsFailure: (INVALID, FAILURE, SUCCESS, FAILURE),
    decorators.RunningIsSuccess: (INVALID, SUCCESS, SUCCESS, FAILURE),
    decorators.SuccessIsRunning: (INVALID, RUNNING, RUNNING, FAILURE),
    decorators.PassThrough: (INVALID, RUNNING, SUCCESS, FAILURE),
}


class ModelError(ValueError):
    """The tree or its abstraction cannot be modelled (message names the node or variable)."""


@dataclass(frozen=True)
class NodeInfo:
    """A node of the modelled tree."""

    name: str
    kind: str  # "leaf", "sequence", "selector", "parallel", "decorator", "oneshot"
    children: tuple[str, ...]
    status_field: int
    active_field: int
    memory_field: int | None = None
    oneshot_field: int | None = None


@dataclass
class Layout:
    """Field positions and domains of the state vector."""

    env: tuple[EnvInput, ...]
    blackboard: tuple[Variable, ...]
    nodes: tuple[NodeInfo, ...]
    n_fields: int
    n_rest_end: int  # fields [len(env), n_rest_end) are the tick inputs besides env
    var_field: dict[str, int] = field(default_factory=dict)
    var_domain: dict[str, tuple[Value, ...]] = field(default_factory=dict)

    @property
    def variables(self) -> tuple[Variable, ...]:
        return tuple(self.env) + tuple(self.blackboard)

    def node(self, name: str) -> NodeInfo:
        for info in self.nodes:
            if info.name == name:
                return info
        raise KeyError(name)

    def snapshot(self, state: bytes | Sequence[int]) -> dict[str, Value]:
        """The observable valuation of a state: variables, ``node.status``, ``node.active``."""
        snap: dict[str, Value] = {}
        for var in self.variables:
            snap[var.name] = var.domain[state[self.var_field[var.name]]]
        for info in self.nodes:
            snap[f"{info.name}.status"] = STATUS_NAMES[state[info.status_field]]
            snap[f"{info.name}.active"] = bool(state[info.active_field])
        return snap

    def observables(self) -> dict[str, tuple[Value, ...]]:
        """Every observable name with its domain."""
        obs: dict[str, tuple[Value, ...]] = {v.name: v.domain for v in self.variables}
        for info in self.nodes:
            obs[f"{info.name}.status"] = STATUS_NAMES
            obs[f"{info.name}.active"] = (False, True)
        return obs

    def observable_field(self, name: str) -> tuple[int, tuple[Value, ...]]:
        """(field index, domain) of an observable name."""
        if name in self.var_field:
            return self.var_field[name], self.var_domain[name]
        base, _, attr = name.rpartition(".")
        if base and attr in ("status", "active"):
            try:
                info = self.node(base)
            except KeyError:
                pass
            else:
                if attr == "status":
                    return info.status_field, STATUS_NAMES
                return info.active_field, (False, True)
        raise KeyError(name)


class _Choices:
    """Odometer over the nondeterministic choice points met during one tick."""

    __slots__ = ("choices", "arity", "pos", "oracle", "taken")

    def __init__(self) -> None:
        self.choices: list[int] = []
        self.arity: list[int] = []
        self.pos = 0
        self.oracle: Callable[[str, int], int] | None = None
        self.taken: dict[str, int] = {}

    def ask(self, leaf: str, n: int) -> int:
        """The external oracle's choice among the ``n`` outcomes listed by the leaf."""
        assert self.oracle is not None
        c = self.oracle(leaf, n)
        if not 0 <= c < n:
            raise ModelError(f"oracle chose outcome {c} of {n} for leaf '{leaf}'")
        self.taken[leaf] = c
        return c

    def choose(self, leaf: str, n: int) -> int:
        """The current path's choice among ``n`` distinct outcomes (enumeration mode)."""
        if self.pos < len(self.choices):
            c = self.choices[self.pos]
        else:
            self.choices.append(0)
            self.arity.append(n)
            c = 0
        self.pos += 1
        return c

    def advance(self) -> bool:
        """Move to the next choice path; False when all were enumerated."""
        self.pos = 0
        while self.choices:
            if self.choices[-1] + 1 < self.arity[-1]:
                self.choices[-1] += 1
                return True
            self.choices.pop()
            self.arity.pop()
        return False


Tick = Callable[[list[int]], int]
Stop = Callable[[list[int], int], None]


class CompiledTree:
    """A tree compiled to closures over the state vector."""

    def __init__(self, root: py_trees.behaviour.Behaviour, environment: Sequence[EnvInput]) -> None:
        self.ctx = _Choices()
        self._env = tuple(environment)
        self._collect(root)
        self._ticks: dict[str, Tick] = {}
        self._stops: dict[str, Stop] = {}
        self._compile(root)
        self.root_tick = self._ticks[root.name]
        self.root_name = root.name

    # -- layout -----------------------------------------------------------------------------------
    def _collect(self, root: py_trees.behaviour.Behaviour) -> None:
        nodes: list[py_trees.behaviour.Behaviour] = []
        seen: set[str] = set()
        for node in _preorder(root):
            if not node.name.isidentifier():
                raise ModelError(f"node name '{node.name}' is not an identifier")
            if node.name in seen:
                raise ModelError(f"node name '{node.name}' is not unique in the tree")
            seen.add(node.name)
            nodes.append(node)
        env_names: dict[str, EnvInput] = {}
        for env in self._env:
            if env.name in env_names:
                raise ModelError(f"environment input '{env.name}' declared twice")
            _check_variable(env, "environment input")
            env_names[env.name] = env
        bb: dict[str, Variable] = {}
        writers: dict[str, str] = {}
        self.abstractions: dict[str, LeafAbstraction] = {}
        for node in nodes:
            if _kind(node) != "leaf":
                continue
            get = getattr(node, "abstraction", None)
            if get is None:
                raise ModelError(f"leaf '{node.name}' ({type(node).__name__}) has no abstraction() method")
            abst = get()
            if not isinstance(abst, LeafAbstraction):
                raise ModelError(f"leaf '{node.name}': abstraction() must return a LeafAbstraction")
            self.abstractions[node.name] = abst
            for var in abst.writes:
                if var.name in env_names:
                    raise ModelError(f"leaf '{node.name}' writes environment input '{var.name}'")
                _check_variable(var, f"variable written by leaf '{node.name}'")
                plain = Variable(var.name, tuple(var.domain), var.initial)
                if var.name in bb and bb[var.name] != plain:
                    raise ModelError(
                        f"variable '{var.name}' is declared differently by leaves '{writers[var.name]}' "
                        f"({bb[var.name].domain}, initial {bb[var.name].initial!r}) and '{node.name}' "
                        f"({plain.domain}, initial {plain.initial!r})"
                    )
                bb[var.name] = plain
                writers.setdefault(var.name, node.name)
        for name, abst in self.abstractions.items():
            for r in abst.reads:
                if r not in env_names and r not in bb:
                    raise ModelError(f"leaf '{name}' reads '{r}', which is neither an env input nor written by a leaf")
        clash = set(bb) & {n.name for n in nodes}
        if clash:
            raise ModelError(f"variable names clash with node names: {sorted(clash)}")
        f = 0
        var_field: dict[str, int] = {}
        var_domain: dict[str, tuple[Value, ...]] = {}
        for var in list(self._env) + list(bb.values()):
            var_field[var.name] = f
            var_domain[var.name] = tuple(var.domain)
            f += 1
        status_field = {}
        for node in nodes:
            status_field[node.name] = f
            f += 1
        memory_field: dict[str, int] = {}
        for node in nodes:
            if isinstance(node, composites.Selector) or (isinstance(node, composites.Sequence) and node.memory):
                memory_field[node.name] = f
                f += 1
        oneshot_field: dict[str, int] = {}
        for node in nodes:
            if _kind(node) == "oneshot":
                oneshot_field[node.name] = f
                f += 1
        rest_end = f
        infos = []
        for node in nodes:
            infos.append(
                NodeInfo(
                    name=node.name,
                    kind=_kind(node),
                    children=tuple(c.name for c in node.children),
                    status_field=status_field[node.name],
                    active_field=f,
                    memory_field=memory_field.get(node.name),
                    oneshot_field=oneshot_field.get(node.name),
                )
            )
            f += 1
        self.layout = Layout(
            env=self._env,
            blackboard=tuple(bb.values()),
            nodes=tuple(infos),
            n_fields=f,
            n_rest_end=rest_end,
            var_field=var_field,
            var_domain=var_domain,
        )
        self._info = {i.name: i for i in infos}
        self._active_fields = [i.active_field for i in infos]
        self._no_active = [0] * len(infos)  # active fields are the last ones
        self._memory_reset = [
            (self._info[n].status_field, m) for n, m in memory_field.items()
        ]

    # -- compilation ------------------------------------------------------------------------------
    def _compile(self, node: py_trees.behaviour.Behaviour) -> None:
        for child in node.children:
            self._compile(child)
        kind = _kind(node)
        info = self._info[node.name]
        builder = {
            "leaf": self._leaf,
            "sequence": self._sequence,
            "selector": self._selector,
            "parallel": self._parallel,
            "decorator": self._decorator,
            "oneshot": self._oneshot,
        }[kind]
        tick, stop = builder(node, info)
        self._ticks[node.name] = tick
        self._stops[node.name] = stop

    def _leaf(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> tuple[Tick, Stop]:
        abst = self.abstractions[node.name]
        lay = self.layout
        read_fields = [lay.var_field[r] for r in abst.reads]
        read_domains = [lay.var_domain[r] for r in abst.reads]
        table: list[tuple[tuple[int, tuple[tuple[int, int], ...]], ...]] = []  # distinct outcomes
        full: list[tuple[tuple[int, tuple[tuple[int, int], ...]], ...]] = []  # as listed by the leaf
        origin: list[tuple[int, ...]] = []  # index in the leaf's list of each distinct outcome
        for combo in itertools.product(*read_domains):
            values = dict(zip(abst.reads, combo, strict=True))
            outs = abst.outcomes(values)
            if not outs:
                raise ModelError(f"leaf '{node.name}' has no outcome for {values}")
            encoded = []
            for status, updates in outs:
                if status not in STATUS_CODE or status == common.Status.INVALID:
                    raise ModelError(f"leaf '{node.name}' returns invalid status {status!r} for {values}")
                ups = []
                for k, v in updates.items():
                    writes = {w.name for w in abst.writes}
                    if k not in writes:
                        raise ModelError(f"leaf '{node.name}' updates '{k}', which it does not declare in writes")
                    dom = lay.var_domain[k]
                    if v not in dom or type(v) is not type(dom[dom.index(v)]):
                        raise ModelError(f"leaf '{node.name}' sets '{k}' to {v!r}, not in its domain {dom}")
                    ups.append((lay.var_field[k], dom.index(v)))
                encoded.append((STATUS_CODE[status], tuple(ups)))
            distinct = tuple(dict.fromkeys(encoded))
            table.append(distinct)
            full.append(tuple(encoded))
            origin.append(tuple(encoded.index(o) for o in distinct))
        mults = []
        m = 1
        for dom in reversed(read_domains):
            mults.append(m)
            m *= len(dom)
        mults.reverse()
        keyspec = list(zip(read_fields, mults, strict=True))
        sf, af, name, ctx = info.status_field, info.active_field, node.name, self.ctx
        # the single outcome of deterministic entries (None where there is a choice)
        det = [t[0] if len(t) == 1 and len(f) == 1 else None for t, f in zip(table, full, strict=True)]
        f0, m0 = keyspec[0] if keyspec else (0, 0)
        f1, m1 = keyspec[1] if len(keyspec) > 1 else (0, 0)
        n_reads = len(keyspec)

        def tick(st: list[int]) -> int:
            st[af] = 1
            if n_reads == 1:
                key = st[f0]
            elif n_reads == 0:
                key = 0
            elif n_reads == 2:
                key = st[f0] * m0 + st[f1]
            else:
                key = 0
                for fi, mu in keyspec:
                    key += st[fi] * mu
            o = det[key]
            if o is not None and ctx.oracle is None:
                status, ups = o
                for fi, v in ups:
                    st[fi] = v
                st[sf] = status
                return status
            if ctx.oracle is not None:
                outs = full[key]
                status, ups = outs[0] if len(outs) == 1 else outs[ctx.ask(name, len(outs))]
            else:
                outs = table[key]
                if len(outs) == 1:
                    status, ups = outs[0]
                    if len(full[key]) > 1:
                        ctx.taken[name] = 0
                else:
                    c = ctx.choose(name, len(outs))
                    status, ups = outs[c]
                    ctx.taken[name] = origin[key][c]
            for fi, v in ups:
                st[fi] = v
            st[sf] = status
            return status

        def stop(st: list[int], new: int) -> None:
            st[sf] = new

        return tick, stop

    def _children(self, node: py_trees.behaviour.Behaviour) -> tuple[list[Tick], list[Stop], list[int]]:
        names = [c.name for c in node.children]
        return (
            [self._ticks[n] for n in names],
            [self._stops[n] for n in names],
            [self._info[n].status_field for n in names],
        )

    def _composite_stop(self, info: NodeInfo, stops: list[Stop], csf: list[int]) -> Stop:
        sf = info.status_field
        pairs = list(zip(stops, csf, strict=True))

        def stop(st: list[int], new: int) -> None:
            if new == INVALID:
                for cstop, cf in pairs:
                    if st[cf] != INVALID:
                        cstop(st, INVALID)
            st[sf] = new

        return stop

    def _sequence(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> tuple[Tick, Stop]:
        ticks, stops, csf = self._children(node)
        stop = self._composite_stop(info, stops, csf)
        assert isinstance(node, composites.Sequence)
        memory = bool(node.memory)
        sf, af, mf = info.status_field, info.active_field, info.memory_field
        n = len(ticks)
        pairs = list(zip(stops, csf, strict=True))

        def tick(st: list[int]) -> int:
            st[af] = 1
            index = 0
            if st[sf] != RUNNING:
                for cstop, cf in pairs:
                    if st[cf] != INVALID:
                        cstop(st, INVALID)
            elif memory:
                index = st[mf]  # type: ignore[index]
            if n == 0:
                stop(st, SUCCESS)
                return SUCCESS
            i = index
            while i < n:
                s = ticks[i](st)
                if s != SUCCESS:
                    if not memory:
                        for cstop, cf in pairs[i + 1 :]:
                            if st[cf] != INVALID:
                                cstop(st, INVALID)
                    if s != RUNNING:
                        stop(st, s)
                    else:
                        st[sf] = RUNNING
                        if memory:
                            st[mf] = i  # type: ignore[index]
                    return s
                i += 1
            stop(st, SUCCESS)
            return SUCCESS

        return tick, stop

    def _selector(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> tuple[Tick, Stop]:
        ticks, stops, csf = self._children(node)
        stop = self._composite_stop(info, stops, csf)
        assert isinstance(node, composites.Selector)
        memory = bool(node.memory)
        sf, af = info.status_field, info.active_field
        mf: int = info.memory_field  # type: ignore[assignment]
        n = len(ticks)
        pairs = list(zip(stops, csf, strict=True))

        def tick(st: list[int]) -> int:
            st[af] = 1
            cur = st[mf] if st[sf] == RUNNING else 0
            if n == 0:
                stop(st, FAILURE)
                return FAILURE
            if memory:
                index = cur
                for cstop, cf in pairs[:index]:
                    if st[cf] != INVALID:
                        cstop(st, INVALID)
            else:
                index = 0
            previous = cur
            for i in range(index, n):
                s = ticks[i](st)
                if s == RUNNING or s == SUCCESS:
                    if previous != i:
                        for cstop, cf in pairs[i + 1 :]:
                            if st[cf] != INVALID:
                                cstop(st, INVALID)
                    if s == SUCCESS:
                        stop(st, SUCCESS)
                    else:
                        st[sf] = RUNNING
                        st[mf] = i
                    return s
            stop(st, FAILURE)
            return FAILURE

        return tick, stop

    def _parallel(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> tuple[Tick, Stop]:
        ticks, stops, csf = self._children(node)
        assert isinstance(node, composites.Parallel)
        policy = node.policy
        sync = bool(policy.synchronise)
        if isinstance(policy, common.ParallelPolicy.SuccessOnAll):
            mode, selected = "all", csf
        elif isinstance(policy, common.ParallelPolicy.SuccessOnOne):
            mode, selected = "one", csf
        elif isinstance(policy, common.ParallelPolicy.SuccessOnSelected):
            names = [c.name for c in node.children]
            missing = [c.name for c in policy.children if c.name not in names]
            if not policy.children or missing:
                raise ModelError(f"parallel '{node.name}': SuccessOnSelected selects non-children {missing}")
            mode, selected = "selected", [self._info[c.name].status_field for c in policy.children]
        else:
            raise ModelError(f"parallel '{node.name}' has an unsupported policy {type(policy).__name__}")
        sf, af = info.status_field, info.active_field
        pairs = list(zip(stops, csf, strict=True))
        comp_stop = self._composite_stop(info, stops, csf)
        tick_pairs = list(zip(ticks, csf, strict=True))

        def stop(st: list[int], new: int) -> None:
            for cstop, cf in pairs:
                if st[cf] == RUNNING:
                    cstop(st, INVALID)
            comp_stop(st, new)

        def tick(st: list[int]) -> int:
            st[af] = 1
            if st[sf] != RUNNING:
                for cstop, cf in pairs:
                    if st[cf] != INVALID:
                        cstop(st, INVALID)
            if not ticks:
                stop(st, SUCCESS)
                return SUCCESS
            for ctick, cf in tick_pairs:
                if sync and st[cf] == SUCCESS:
                    continue
                ctick(st)
            new = RUNNING
            for cf in csf:
                if st[cf] == FAILURE:
                    new = FAILURE
                    break
            else:
                if mode == "one":
                    for cf in csf:
                        if st[cf] == SUCCESS:
                            new = SUCCESS
                            break
                else:
                    new = SUCCESS
                    for cf in selected:
                        if st[cf] != SUCCESS:
                            new = RUNNING
                            break
            if new != RUNNING:
                stop(st, new)
            st[sf] = new
            return new

        return tick, stop

    def _decorator_stop(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> Stop:
        child = node.children[0].name
        cstop, cf, sf = self._stops[child], self._info[child].status_field, info.status_field

        def stop(st: list[int], new: int) -> None:
            if new == INVALID:
                cstop(st, INVALID)
            if st[cf] == RUNNING:
                cstop(st, INVALID)
            st[sf] = new

        return stop

    def _decorator(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> tuple[Tick, Stop]:
        table = _decorator_table(node)
        child = node.children[0].name
        ctick, sf, af = self._ticks[child], info.status_field, info.active_field
        stop = self._decorator_stop(node, info)

        def tick(st: list[int]) -> int:
            st[af] = 1
            new = table[ctick(st)]
            if new != RUNNING:
                stop(st, new)
            st[sf] = new
            return new

        return tick, stop

    def _oneshot(self, node: py_trees.behaviour.Behaviour, info: NodeInfo) -> tuple[Tick, Stop]:
        assert isinstance(node, decorators.OneShot)
        accept = {STATUS_CODE[s] for s in node.policy.value}
        child = node.children[0].name
        ctick, sf, af = self._ticks[child], info.status_field, info.active_field
        of: int = info.oneshot_field  # type: ignore[assignment]
        dstop = self._decorator_stop(node, info)

        def stop(st: list[int], new: int) -> None:
            if not st[of] and new in accept:
                st[of] = new
            dstop(st, new)

        def tick(st: list[int]) -> int:
            st[af] = 1
            final = st[of]
            if final:
                stop(st, final)
                st[sf] = final
                return final
            new = ctick(st)
            if new != RUNNING:
                stop(st, new)
            st[sf] = new
            return new

        return tick, stop

    # -- stepping ---------------------------------------------------------------------------------
    def tick_vector(self, st: list[int], active_clear: bool = False) -> None:
        """Tick the tree once in place (``st`` already holds this tick's env values)."""
        if not active_clear:
            st[self.layout.n_rest_end :] = self._no_active
        self.root_tick(st)
        for sf, mf in self._memory_reset:
            if st[sf] != RUNNING:
                st[mf] = 0

    def successors_of_input(self, key: bytes) -> list[bytes]:
        """All distinct results of ticking from tick input ``key`` (env + rest fields)."""
        ctx = self.ctx
        ctx.oracle = None
        ctx.choices, ctx.arity, ctx.pos = [], [], 0
        padded = key + bytes(self.layout.n_fields - len(key))
        root_tick, memory_reset = self.root_tick, self._memory_reset
        st = list(padded)
        root_tick(st)
        for sf, mf in memory_reset:
            if st[sf] != RUNNING:
                st[mf] = 0
        first = bytes(st)
        if not ctx.choices:
            return [first]
        out: dict[bytes, None] = {first: None}
        while ctx.advance():
            st = list(padded)
            root_tick(st)
            for sf, mf in memory_reset:
                if st[sf] != RUNNING:
                    st[mf] = 0
            out[bytes(st)] = None
        return list(out)

    def find_choices(self, prev: bytes, nxt: bytes, first: bool = False) -> dict[str, int]:
        """The nondeterministic leaf choices that make one tick go from ``prev`` to ``nxt``."""
        lay = self.layout
        n_env = len(lay.env)
        if first:
            key = bytes(self.initial_vector()[: lay.n_rest_end])
        else:
            key = nxt[:n_env] + prev[n_env : lay.n_rest_end]
        ctx = self.ctx
        ctx.oracle = None
        ctx.choices, ctx.arity = [], []
        pad = [0] * (lay.n_fields - len(key))
        while True:
            st = list(key)
            st.extend(pad)
            ctx.pos = 0
            ctx.taken = {}
            self.tick_vector(st)
            if bytes(st) == nxt:
                return dict(ctx.taken)
            if not ctx.advance():
                raise ModelError("no tick leads from the previous state to the next one (internal error)")

    def initial_vector(self) -> list[int]:
        """The state before tick 0: every variable at its initial value, every node INVALID."""
        lay = self.layout
        st = [0] * lay.n_fields
        for var in lay.variables:
            st[lay.var_field[var.name]] = tuple(var.domain).index(var.initial)
        return st

    def step(
        self, state: bytes | Sequence[int], env_values: Mapping[str, Value], oracle: Callable[[str, int], int]
    ) -> tuple[bytes, dict[str, int]]:
        """One tick from ``state`` with the given env values and leaf choices (for traces/replay)."""
        lay = self.layout
        st = list(state)
        for env in lay.env:
            value = env_values[env.name]
            if value not in env.domain:
                raise ModelError(f"value {value!r} is not in the domain of env input '{env.name}'")
            st[lay.var_field[env.name]] = env.domain.index(value)
        self.ctx.oracle = oracle
        self.ctx.taken = {}
        try:
            self.tick_vector(st)
        finally:
            self.ctx.oracle = None
        return bytes(st), dict(self.ctx.taken)


@dataclass
class Model:
    """The explicit state graph of a tree in its environment."""

    layout: Layout
    states: list[bytes]
    initial: list[int]
    offsets: np.ndarray  # successors of state i: targets[offsets[i]:offsets[i+1]]
    targets: np.ndarray
    seconds: float
    compiled: CompiledTree
    _matrix: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_transitions(self) -> int:
        return int(self.targets.shape[0])

    def successors(self, i: int) -> np.ndarray:
        return self.targets[self.offsets[i] : self.offsets[i + 1]]

    def matrix(self) -> np.ndarray:
        """The states as an ``(n_states, n_fields)`` uint8 array (computed once)."""
        if self._matrix is None:
            flat = np.frombuffer(b"".join(self.states), dtype=np.uint8)
            self._matrix = flat.reshape(len(self.states), self.layout.n_fields)
        return self._matrix

    def snapshot(self, i: int) -> dict[str, Value]:
        return self.layout.snapshot(self.states[i])


def build_model(
    root: py_trees.behaviour.Behaviour, environment: Sequence[EnvInput], max_states: int = 5_000_000
) -> Model:
    """Explore every reachable state of ``root`` ticked in ``environment``."""
    t0 = time.perf_counter()
    tree = CompiledTree(root, environment)
    lay = tree.layout
    n_env = len(lay.env)
    rest_end = lay.n_rest_end
    index: dict[bytes, int] = {}
    states: list[bytes] = []

    def add(b: bytes) -> int:
        i = index.get(b)
        if i is None:
            i = len(states)
            if i >= max_states:
                raise ModelError(f"more than {max_states} states; abstract the tree further")
            index[b] = i
            states.append(b)
        return i

    init_key = bytes(tree.initial_vector()[:rest_end])
    initial = sorted({add(b) for b in tree.successors_of_input(init_key)})
    env_next = _env_successor_table(lay.env)
    # A state's successors depend only on its rest fields and on which env valuations may come
    # next (the same for every valuation of the free inputs): states that differ only in the env
    # values of their own tick share their row, which is computed once.
    env_class: dict[bytes, int] = {}
    seen_succ: dict[tuple[bytes, ...], int] = {}
    for env_value, nxt in env_next.items():
        env_class[env_value] = seen_succ.setdefault(tuple(nxt), len(seen_succ))
    rows_done: dict[tuple[int, bytes], list[int]] = {}
    cache: dict[bytes, tuple[int, ...]] = {}
    caching, hits, misses = True, 0, 0
    offsets = array("q", [0])
    targets = array("q")
    i = 0
    succ_inputs = tree.successors_of_input
    while i < len(states):
        sb = states[i]
        rest = sb[n_env:rest_end]
        shared = rows_done.get((env_class[sb[:n_env]], rest))
        if shared is not None:
            targets.extend(shared)
            offsets.append(len(targets))
            i += 1
            continue
        row: set[int] = set()
        for e2 in env_next[sb[:n_env]]:
            key = e2 + rest
            succ = cache.get(key) if caching else None
            if succ is None:
                succ = tuple([add(b) for b in succ_inputs(key)])
                if caching:
                    cache[key] = succ
                    misses += 1
                    if misses == 50_000 and hits < misses // 4:
                        caching = False  # states rarely share tick inputs here: save the memory
                        cache.clear()
            else:
                hits += 1
            row.update(succ)
        ordered = sorted(row)
        rows_done[(env_class[sb[:n_env]], rest)] = ordered
        targets.extend(ordered)
        offsets.append(len(targets))
        i += 1
    seconds = time.perf_counter() - t0
    return Model(
        layout=lay,
        states=states,
        initial=initial,
        offsets=np.frombuffer(offsets, dtype=np.int64).copy(),
        targets=np.frombuffer(targets, dtype=np.int64).copy(),
        seconds=seconds,
        compiled=tree,
    )


def _env_successor_table(env: Sequence[EnvInput]) -> dict[bytes, list[bytes]]:
    """Every env valuation (as bytes of value indices) -> its possible next valuations."""
    table: dict[bytes, list[bytes]] = {}
    per_var: list[list[list[int]]] = []
    for var in env:
        nxt = []
        for value in var.domain:
            succ = var.next_values(value)
            if not succ:
                raise ModelError(f"env input '{var.name}' has no successor for {value!r}")
            bad = [s for s in succ if s not in var.domain]
            if bad:
                raise ModelError(f"env input '{var.name}': successors {bad} not in its domain {var.domain}")
            nxt.append(sorted({var.domain.index(s) for s in succ}))
        per_var.append(nxt)
    for combo in itertools.product(*[range(len(v.domain)) for v in env]):
        choices = [per_var[k][c] for k, c in enumerate(combo)]
        table[bytes(combo)] = [bytes(x) for x in itertools.product(*choices)]
    return table


def _check_variable(var: Variable, what: str) -> None:
    if not var.name.isidentifier():
        raise ModelError(f"{what} '{var.name}' is not an identifier")
    dom = tuple(var.domain)
    if not dom:
        raise ModelError(f"{what} '{var.name}' has an empty domain")
    if len(dom) > 255:
        raise ModelError(f"{what} '{var.name}' has more than 255 values")
    if len(set(map(repr, dom))) != len(dom):
        raise ModelError(f"{what} '{var.name}' has duplicate values in its domain {dom}")
    kinds = {type(v) for v in dom}
    if len(kinds) != 1 or not kinds <= {bool, int, str}:
        raise ModelError(f"{what} '{var.name}': domain must be all bool, all int or all str, got {dom}")
    if var.initial not in dom or type(var.initial) not in kinds:
        raise ModelError(f"{what} '{var.name}': initial value {var.initial!r} not in its domain {dom}")


def _preorder(node: py_trees.behaviour.Behaviour) -> Iterable[py_trees.behaviour.Behaviour]:
    yield node
    for child in node.children:
        yield from _preorder(child)


def _decorator_table(node: py_trees.behaviour.Behaviour) -> tuple[int, int, int, int]:
    for cls in type(node).__mro__:
        if cls in _DECORATOR_TABLES:
            return _DECORATOR_TABLES[cls]
    raise ModelError(f"decorator '{node.name}' ({type(node).__name__}) is not supported")


def _kind(node: py_trees.behaviour.Behaviour) -> str:
    if isinstance(node, composites.Sequence):
        return "sequence"
    if isinstance(node, composites.Selector):
        return "selector"
    if isinstance(node, composites.Parallel):
        return "parallel"
    if isinstance(node, decorators.OneShot):
        return "oneshot"
    if isinstance(node, decorators.Decorator):
        _decorator_table(node)
        return "decorator"
    if isinstance(node, composites.Composite):
        raise ModelError(f"composite '{node.name}' ({type(node).__name__}) is not supported")
    if node.children:
        raise ModelError(f"node '{node.name}' ({type(node).__name__}) has children but is not a known composite")
    return "leaf"
