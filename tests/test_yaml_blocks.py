"""The .hydra YAML made of cached blocks (wmr_exp.experiment.hydra_record) is byte for byte what
OmegaConf writes, whatever changed between two jobs."""

import copy
import random

import pytest
from omegaconf import OmegaConf

from wmr_exp.experiment.hydra_record import YamlBlocks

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


@pytest.mark.parametrize("seed", range(60))
def test_jobs_dumped_from_shared_blocks_are_what_omegaconf_writes(seed):
    rng = random.Random(seed)
    base = tree(rng)
    all_paths = list(paths(base))
    blocks = YamlBlocks()
    for _ in range(6):  # the jobs of one batch: each changes a few paths of the same base
        where = rng.sample(all_paths, min(len(all_paths), rng.randint(0, 3)))
        job = change(rng, base, where)
        assert blocks.dump(job) == OmegaConf.to_yaml(OmegaConf.create(job))
        assert blocks.dump({"hydra": job}) == OmegaConf.to_yaml(OmegaConf.create({"hydra": job}))


def test_the_cache_is_used_and_sees_every_change():
    blocks = YamlBlocks()
    first, second = {"seed": 1, "sim": {"dt": 0.001, "n": [1, 2]}}, {"seed": 1, "sim": {"dt": 0.002, "n": [1, 2]}}
    assert blocks.dump(first) == OmegaConf.to_yaml(first)
    cached = len(blocks._blocks)
    assert blocks.dump(first) == OmegaConf.to_yaml(first) and len(blocks._blocks) == cached  # all from the cache
    assert blocks.dump(second) == OmegaConf.to_yaml(second)  # a changed leaf is emitted again


def test_an_empty_tree_and_an_emptied_mapping():
    blocks = YamlBlocks()
    assert blocks.dump({}) == OmegaConf.to_yaml({}) == "{}\n"
    base = {"hydra": {"job": {"id": "x_0", "num": 0}, "run": {"dir": "d"}}}
    assert blocks.dump(base) == OmegaConf.to_yaml(base)
    emptied = {"hydra": {"job": {}, "run": {"dir": "d"}}}
    assert blocks.dump(emptied) == OmegaConf.to_yaml(emptied)
