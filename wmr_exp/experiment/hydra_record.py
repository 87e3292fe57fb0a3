"""A job's ``.hydra/`` files (``config.yaml``, ``hydra.yaml``, ``overrides.yaml``) with the bytes
Hydra's ``run_job`` writes (``OmegaConf.to_yaml``), from plain containers, fast.

``OmegaConf.to_yaml`` of the whole hydra node costs ~7 ms, of the task config ~4 ms: about a
20 s simulation for every run. In a block mapping the lines of one key do not depend on its
siblings, and a key's lines depend only on its value and its depth. So a document is the
concatenation of its keys' blocks, each block is emitted by ``OmegaConf.to_yaml`` nested at
its depth and kept under its value's ``repr``, and a job emits only the blocks its overrides
changed (its value overrides, its id, number, folder and override lines).
tests/test_launcher.py compares every job of every sweep file with Hydra's files byte for byte.
"""

from __future__ import annotations

from omegaconf import OmegaConf

MAX_DEPTH = 3        # a changed mapping this deep or deeper is emitted whole
MAX_KEY_CHARS = 100  # a longer key may take more than one line: not cut into blocks


class YamlBlocks:
    """``OmegaConf.to_yaml`` of plain containers, block by block, with a cache."""

    def __init__(self, size: int = 4096):
        self._blocks: dict[tuple, str] = {}
        self.size = size

    def dump(self, node) -> str:
        """The text ``OmegaConf.to_yaml(node)`` gives for a plain mapping ``node``."""
        if not isinstance(node, dict) or not node or not self._splittable(node):
            return OmegaConf.to_yaml(node)
        return "".join(self._block((k,), v) for k, v in node.items())

    @staticmethod
    def _splittable(node: dict) -> bool:
        return all(isinstance(k, str) and k.isprintable() and len(k) <= MAX_KEY_CHARS for k in node)

    def _block(self, path: tuple, value) -> str:
        key = (path, repr(value))
        found = self._blocks.get(key)
        if found is not None:
            return found
        if isinstance(value, dict) and value and len(path) < MAX_DEPTH and self._splittable(value):
            head = "  " * (len(path) - 1) + self._key_line(path[-1])
            text = head + "".join(self._block((*path, k), v) for k, v in value.items())
        else:
            nested = value
            for part in reversed(path):
                nested = {part: nested}
            text = OmegaConf.to_yaml(nested).split("\n", len(path) - 1)[-1]
        if len(self._blocks) >= self.size:
            self._blocks.clear()
        self._blocks[key] = text
        return text

    def _key_line(self, key: str) -> str:
        found = self._blocks.get(("key", key))
        if found is None:
            found = self._blocks[("key", key)] = OmegaConf.to_yaml({key: {"x": 0}}).split("\n", 1)[0] + "\n"
        return found


def hydra_files(blocks: YamlBlocks, task: dict, hydra: dict, task_lines: list[str]) -> dict[str, bytes]:
    """The three files of ``.hydra/`` by name: the unresolved task config, the hydra node and
    the task override lines, as Hydra's ``run_job`` saves them."""
    return {"config.yaml": blocks.dump(task).encode(), "hydra.yaml": blocks.dump({"hydra": hydra}).encode(),
            "overrides.yaml": OmegaConf.to_yaml(list(task_lines)).encode()}
