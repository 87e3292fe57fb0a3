"""YAML as ``OmegaConf.to_yaml`` writes it, for the ``.hydra`` files of many similar jobs.

The jobs of a batch share one composition: their ``config.yaml`` and ``hydra.yaml`` differ
only at the keys each job sets (its value overrides; its id, number, folder and override
lines). In a block mapping the lines of one key do not depend on the other keys, so
:class:`Blocks` dumps the lines of every key no job changes once and only the changed keys
for each job; the bytes are those of :func:`to_yaml` of the whole tree (tests/test_launcher.py
compares them with Hydra's for every job of every shipped sweep file).
"""

import functools
from typing import Any, Dict, Iterable, List, Tuple

import yaml

_SENTINEL = "wmr_exp_yaml_block_sentinel"


@functools.lru_cache(maxsize=1)
def _dumper():
    from omegaconf._utils import OmegaConfDumper

    base = getattr(yaml, "CDumper", yaml.Dumper)

    class Dumper(base):  # OmegaConf's representer of strings with the C emitter
        pass

    Dumper.add_representer(str, OmegaConfDumper.str_representer)
    return Dumper


def to_yaml(container: Any) -> bytes:
    """``OmegaConf.to_yaml`` of a plain container (same representer, C emitter)."""
    return yaml.dump(container, default_flow_style=False, allow_unicode=True, sort_keys=False,
                     Dumper=_dumper()).encode("utf-8")


class _NotABlock(Exception):
    """A key's lines are not where a block mapping puts them: dump the whole tree."""


def _nest(prefix: Tuple[str, ...], node: Any) -> Any:
    for key in reversed(prefix):
        node = {key: node}
    return node


class Blocks:
    """:func:`to_yaml` of trees that are one base tree with a few paths changed.

    ``dump(tree, changed)``: ``changed`` holds every path (a tuple of keys, as strings) whose
    value may differ from the base's; the lines of every other key are dumped once, the first
    time, and reused."""

    def __init__(self) -> None:
        self._blocks: Dict[Tuple[Any, ...], bytes] = {}  # by path of the tree's own keys
        self._heads: Dict[Tuple[Any, ...], bytes] = {(): b""}

    def dump(self, tree: dict, changed: Iterable[Tuple[str, ...]]) -> bytes:
        if not isinstance(tree, dict) or not tree:
            return to_yaml(tree)
        out: List[bytes] = []
        try:
            self._emit((), tree, [tuple(str(k) for k in c) for c in changed], out)
        except _NotABlock:
            return to_yaml(tree)
        return b"".join(out)

    def _head(self, prefix: Tuple[Any, ...]) -> bytes:
        """The lines that open the mapping at ``prefix`` (its keys' lines start after them)."""
        head = self._heads.get(prefix)
        if head is None:
            text = to_yaml(_nest(prefix, {_SENTINEL: 0}))
            head = text[:text.rindex(b"\n", 0, text.index(_SENTINEL.encode())) + 1]
            self._heads[prefix] = head
        return head

    def _block(self, prefix: Tuple[Any, ...], key: Any, value: Any) -> bytes:
        text, head = to_yaml(_nest(prefix, {key: value})), self._head(prefix)
        if not text.startswith(head):
            raise _NotABlock
        return text[len(head):]

    def _emit(self, prefix: Tuple[Any, ...], node: dict, changed: List[Tuple[str, ...]], out: List[bytes]) -> None:
        depth = len(prefix)
        for key, value in node.items():
            path, name = prefix + (key,), str(key)
            below = [c for c in changed if len(c) > depth and c[depth] == name]
            if not below:
                block = self._blocks.get(path)
                if block is None:
                    block = self._blocks[path] = self._block(prefix, key, value)
                out.append(block)
            elif any(len(c) == depth + 1 for c in below) or not isinstance(value, dict) or not value:
                out.append(self._block(prefix, key, value))
            else:
                out.append(self._head(path)[len(self._head(prefix)):])
                self._emit(path, value, below, out)
