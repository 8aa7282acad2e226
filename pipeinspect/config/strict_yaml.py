"""Read a YAML file as untrusted input: bounded size, UTF-8 only, no duplicate keys, bounded
nesting and alias expansion, no giant integers.

Every refusal is a :class:`ConfigError` naming the file (and the line where YAML says one),
so a loader never lets a ``UnicodeDecodeError``, ``RecursionError`` or ``MemoryError`` out.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from pipeinspect.config.errors import ConfigError

MAX_FILE_BYTES = 4 * 1024 * 1024  # a scenario with 10,000-point pipelines is ~0.5 MB
MAX_DEPTH = 40  # nesting of mappings/sequences (a scenario needs < 10)
MAX_NODES = 500_000  # scalars + collections after alias expansion (bounds the 'billion laughs')
MAX_INT_DIGITS = 30


class _Refused(yaml.YAMLError):
    """A YAML construct refused as hostile (carries the node's position when known)."""

    def __init__(self, problem: str, node: Node | None = None) -> None:
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = node.start_mark if node is not None else None


class StrictLoader(yaml.SafeLoader):
    """``SafeLoader`` that refuses duplicate keys, deep nesting and over-long integers."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Refused(f"nesting deeper than {MAX_DEPTH} levels", None)
            node = super().compose_node(parent, index)
            if node is None:  # (PyYAML always composes one; types-PyYAML before 2026-12-23 said it may not)
                raise _Refused("a node that composed to nothing", None)
            return node
        finally:
            self._depth -= 1

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)  # type: ignore[no-untyped-call]
            try:
                duplicate = key in seen
            except TypeError:
                raise ConstructorError(None, None, "a mapping key must be a plain value",
                                       key_node.start_mark) from None
            if duplicate:
                raise _Refused(f"duplicate key {str(key)[:60]!r}", key_node)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)  # type: ignore[no-any-return]

    def construct_yaml_int(self, node: ScalarNode) -> int:
        text = str(node.value)
        if sum(c.isdigit() for c in text) > MAX_INT_DIGITS:
            raise _Refused(f"integer with more than {MAX_INT_DIGITS} digits", node)
        return super().construct_yaml_int(node)  # type: ignore[no-any-return]


StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)  # type: ignore[type-var]
StrictLoader.add_constructor("tag:yaml.org,2002:map", StrictLoader.construct_yaml_map)  # type: ignore[type-var]


def _expanded_size(root: Node) -> int:
    """Node count with every alias expanded (memoised per node: cheap even for an alias bomb)."""
    memo: dict[int, int] = {}
    stack: list[tuple[Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in memo:
            continue
        children: list[Node] = []
        if isinstance(node, SequenceNode):
            children = list(node.value)
        elif isinstance(node, MappingNode):
            children = [n for pair in node.value for n in pair]
        if done or not children:
            memo[key] = min(1 + sum(memo.get(id(c), 1) for c in children), MAX_NODES + 1)
            continue
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in memo)
    return memo[id(root)]


def parse_yaml(text: str, source: str) -> Any:
    """YAML text → Python data, strictly; ``ConfigError`` naming ``source`` otherwise."""
    loader: StrictLoader | None = None
    try:
        loader = StrictLoader(text)
        root = loader.get_single_node()  # type: ignore[no-untyped-call]
        if root is None:
            return None
        if _expanded_size(root) > MAX_NODES:
            raise _Refused(f"more than {MAX_NODES} values once aliases are expanded (alias bomb?)", None)
        return loader.construct_document(root)  # type: ignore[no-untyped-call]
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or str(err)
        raise ConfigError(f"{source}: not valid YAML{where}: {str(problem)[:200]}") from None
    except RecursionError:
        raise ConfigError(f"{source}: not valid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def read_text(path: str | Path, what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> str:
    """A bounded read of a UTF-8 text file (``/dev/zero`` or a binary file is refused, not read)."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read {what} ({err.strerror or err})") from None
    if len(data) > max_bytes:
        raise ConfigError(f"{path}: {what} larger than {max_bytes // (1024 * 1024)} MiB")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: {what} is not UTF-8 text (byte {err.start})") from None
    if "\x00" in text:
        raise ConfigError(f"{path}: {what} is binary (contains NUL bytes), expected YAML text")
    return text


def load_yaml_file(path: str | Path, what: str = "file") -> Any:
    return parse_yaml(read_text(path, what), str(path))
