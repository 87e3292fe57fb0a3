"""A job's ``.hydra/`` files (``config.yaml``, ``hydra.yaml``, ``overrides.yaml``) with the bytes
Hydra's ``run_job`` writes (``OmegaConf.to_yaml``), from plain containers, fast.

``OmegaConf.to_yaml`` of the whole hydra node costs ~7 ms, of the task config ~4 ms: about a
20 s simulation for every run. In a block mapping the lines of one key do not depend on its
siblings, and a key's lines depend only on its value and its depth. So a document is the
concatenation of its keys' blocks, each block is kept under its value's ``repr``, and a job
emits only the blocks its overrides changed (its value overrides, its id, number, folder and
override lines): all of a document's in one ``OmegaConf.to_yaml`` call of those keys nested
at their depths, whose text is cut back into the keys' blocks.
tests/test_launcher.py compares every job of every sweep file with Hydra's files byte for byte.
"""

from __future__ import annotations

from omegaconf import OmegaConf

MAX_DEPTH = 3  # a changed mapping this deep or deeper is emitted whole


class YamlBlocks:
    """``OmegaConf.to_yaml`` of plain containers, block by block, with a cache."""

    def __init__(self, size: int = 4096):
        self._blocks: dict[tuple, str] = {}
        self._plain_keys: dict = {}
        self.size = size

    def _plain(self, key) -> bool:
        """Whether ``key`` is written as itself (``key: ...``: not quoted, not on two lines)."""
        found = self._plain_keys.get(key)
        if found is None:
            found = self._plain_keys[key] = isinstance(key, str) and ":" not in key and \
                OmegaConf.to_yaml({key: 0}) == f"{key}: 0\n"
        return found

    def _split(self, path: tuple, value) -> bool:
        return isinstance(value, dict) and bool(value) and len(path) < MAX_DEPTH and all(map(self._plain, value))

    def dump(self, node) -> str:
        """The text ``OmegaConf.to_yaml(node)`` gives for a plain mapping ``node``."""
        if not isinstance(node, dict) or not node or not all(map(self._plain, node)):
            return OmegaConf.to_yaml(node)
        if len(self._blocks) >= self.size:
            self._blocks.clear()
        missing: dict[tuple, tuple] = {}
        self._walk(node, (), missing)
        if missing:
            self._emit(missing)
        return "".join(self._text((k,), v) for k, v in node.items())

    def _walk(self, node: dict, prefix: tuple, missing: dict) -> None:
        for k, v in node.items():
            path = (*prefix, k)
            if self._split(path, v):
                self._walk(v, path, missing)
            elif (path, repr(v)) not in self._blocks:
                missing[path] = (repr(v), v)

    def _emit(self, missing: dict) -> None:
        """Every missing leaf block from one ``to_yaml`` call, cut at its keys' lines."""
        doc: dict = {}
        for path, (_, value) in missing.items():
            node = doc
            for part in path[:-1]:
                node = node.setdefault(part, {})
            node[path[-1]] = value
        lines = OmegaConf.to_yaml(doc).splitlines(keepends=True)
        path: tuple = ()
        i = 0
        while i < len(lines):  # every line here is a key's (a leaf's lines are taken with it)
            indent = _indent(lines[i])
            path = (*path[:indent // 2], lines[i][indent:].split(":", 1)[0])
            j = i + 1
            if path in missing:
                while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) > indent
                                          or lines[j].startswith(" " * indent + "- ")):
                    j += 1
                self._blocks[(path, missing[path][0])] = "".join(lines[i:j])
            i = j

    def _text(self, path: tuple, value) -> str:
        if self._split(path, value):
            return "  " * (len(path) - 1) + f"{path[-1]}:\n" + "".join(
                self._text((*path, k), v) for k, v in value.items())
        return self._blocks[(path, repr(value))]


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def hydra_files(blocks: YamlBlocks, task: dict, hydra: dict, task_lines: list[str]) -> dict[str, bytes]:
    """The three files of ``.hydra/`` by name: the unresolved task config, the hydra node and
    the task override lines, as Hydra's ``run_job`` saves them."""
    return {"config.yaml": blocks.dump(task).encode(), "hydra.yaml": blocks.dump({"hydra": hydra}).encode(),
            "overrides.yaml": OmegaConf.to_yaml(list(task_lines)).encode()}
