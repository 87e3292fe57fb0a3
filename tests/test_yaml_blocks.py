"""The launcher's .hydra YAML made of cached blocks is byte for byte what OmegaConf writes."""

import copy
import random

import pytest
from omegaconf import OmegaConf

from hydra_plugins.wmr_exp_launcher._yaml import Blocks, to_yaml

LEAVES = [0, 1, -3, 2.5, 1e-7, True, None, "", "plain", "two words", "a: colon", "${sim.dt}", "'quoted'",
          "line one\nline two", "ünïcødé", "x" * 150, "- dash", "null", "yes", "0755", [], {}, [1, "a", None],
          ["step", "random"], [{"a": 1}, {"b": [2, 3]}]]
KEYS = ["a", "b", "controller", "seed", "with space", "k" * 90, "x.y", "0", 7, "ü"]


def tree(rng: random.Random, depth: int = 0) -> dict:
    out = {}
    for key in rng.sample(KEYS, rng.randint(1, 5)):
        out[key] = tree(rng, depth + 1) if depth < 3 and rng.random() < 0.4 else copy.deepcopy(rng.choice(LEAVES))
    return out


def paths(node: dict, prefix=()):
    for k, v in node.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from paths(v, prefix + (k,))


def change(rng: random.Random, base: dict, where: list[tuple]) -> dict:
    new = copy.deepcopy(base)
    for path in sorted(where, key=len):
        node = new
        for k in path[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node[path[-1]] = copy.deepcopy(rng.choice(LEAVES)) if rng.random() < 0.7 else tree(rng, 2)
    return new


@pytest.mark.parametrize("seed", range(40))
def test_jobs_dumped_from_shared_blocks_are_what_omegaconf_writes(seed):
    rng = random.Random(seed)
    base = tree(rng)
    all_paths = list(paths(base))
    blocks = Blocks()
    for _ in range(6):  # the jobs of one batch: each changes a few paths of the same base
        where = rng.sample(all_paths, min(len(all_paths), rng.randint(0, 3)))
        job = change(rng, base, where)
        mine = blocks.dump(job, where)
        assert mine == to_yaml(job)
        assert mine == OmegaConf.to_yaml(OmegaConf.create(job)).encode()


def test_a_changed_path_not_declared_is_what_the_blocks_cache_would_hide():
    # the contract: every changed path is declared; an undeclared change keeps the first job's lines
    blocks = Blocks()
    first, second = {"seed": 1, "sim": {"dt": 0.001}}, {"seed": 2, "sim": {"dt": 0.002}}
    assert blocks.dump(first, [("seed",)]) == to_yaml(first)
    assert blocks.dump(second, [("seed",)]) != to_yaml(second)
    assert blocks.dump(second, [("seed",), ("sim", "dt")]) == to_yaml(second)


def test_an_empty_tree_and_an_emptied_mapping():
    blocks = Blocks()
    assert blocks.dump({}, []) == to_yaml({}) == b"{}\n"
    base = {"hydra": {"job": {"id": "x_0", "num": 0}, "run": {"dir": "d"}}}
    blocks.dump(base, [("hydra", "job", "id")])
    emptied = {"hydra": {"job": {}, "run": {"dir": "d"}}}
    assert blocks.dump(emptied, [("hydra", "job", "id"), ("hydra", "job", "num")]) == to_yaml(emptied)
