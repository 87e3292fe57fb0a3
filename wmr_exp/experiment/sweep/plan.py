"""A multirun's jobs: the basic sweeper's grid, the jobs checked up front, their batches and
folder names (Hydra's ``override_dirname``)."""

from __future__ import annotations

import itertools
import math
import re
from collections import OrderedDict
from pathlib import Path

from hydra.errors import HydraException
from omegaconf import OmegaConf, open_dict, read_write

from ...names import is_non_run_key
from ..compose import Composer, Parser, conf_composer
from ..config import ConfigError, compile_check, shorten, validate
from ..values import InterpolationError

NAME_MAX = 255  # bytes of one file name (Linux, macOS, Windows)
VALIDATE_ALL = 64  # a sweep of up to this many jobs has each of them checked up front


def axis_length(o, key: str) -> int:
    """How many jobs a sweep override makes, counted without making them (a range is not
    expanded); ConfigError for a range that is empty or whose step is 0."""
    from hydra.core.override_parser.types import ChoiceSweep, RangeSweep

    v, text = o.value(), o.input_line.split("=", 1)[-1]
    if isinstance(v, ChoiceSweep):
        return len(v.list)
    if isinstance(v, RangeSweep):
        if v.step == 0:
            raise ConfigError(key, text, "range(start, stop, step) needs a step other than 0")
        n = max(0, math.ceil((v.stop - v.start) / v.step))
        if n == 0:
            raise ConfigError(key, text, "an empty range: no job (range(start, stop) counts from start up to "
                                         "stop - 1; give start < stop, or a negative step to count down)")
        return n
    try:
        return len(list(o.sweep_string_iterator()))  # glob(): the group's options
    except HydraException as exc:
        raise ConfigError(key, text, f"cannot list the options ({shorten(exc, 100)})") from None


def axes(params: dict, arguments: list[str], parse: Parser, max_jobs: int | None = None) -> list[list[str]]:
    """One list of job lines per key, in the order of Hydra's ``BasicSweeper.split_arguments``:
    the sweeper's ``params`` then the command line (a key given twice keeps its first place and
    its last value; a non-sweep keeps one line). ConfigError, before any list is made, when
    the grid would have more than ``max_jobs`` jobs."""
    lines = [f"{k}={v}" for k, v in (params or {}).items()] + list(arguments)
    final: OrderedDict[str, object] = OrderedDict()
    for o in parse(lines):
        key = o.get_key_element()
        if not o.is_sweep_override():
            final[key] = [f"{key}={o.get_value_element_as_str()}"]
        elif o.is_discrete_sweep():
            final[key] = o
        else:
            raise ConfigError(key, o.input_line.split("=", 1)[-1],
                              "the basic sweeper sweeps discrete values only (a list, range() or glob())")
    sizes = {k: (axis_length(v, k) if not isinstance(v, list) else 1) for k, v in final.items()}
    total = math.prod(sizes.values())
    if max_jobs is not None and total > max_jobs:
        shown = " x ".join(f"{k} {n}" for k, n in sizes.items() if n > 1)
        raise ConfigError("limits.max_jobs", max_jobs, f"this multirun has {total:,} jobs ({shown}); "
                                                       "sweep fewer values or raise limits.max_jobs")
    return [v if isinstance(v, list) else [f"{k}={x}" for x in v.sweep_string_iterator()] for k, v in final.items()]


def expand(params: dict, arguments: list[str], parse: Parser, max_jobs: int | None = None) -> list[list[str]]:
    """Every job's override lines: the cartesian product of :func:`axes`."""
    return [list(job) for job in itertools.product(*axes(params, arguments, parse, max_jobs))]


def sweep_params(hcfg) -> dict:
    params = hcfg.hydra.sweeper.get("params")
    return OmegaConf.to_container(params, resolve=True) if params is not None else {}


def plan_jobs(overrides: list[str], composer: Composer | None = None) -> tuple[list[list[str]], object]:
    """(one override list per job, the composed config of the command without its sweeps)."""
    composer = composer or conf_composer()
    parsed = composer.parse(overrides)
    hcfg = composer.compose([o.input_line for o in parsed if not o.is_sweep_override()])
    with read_write(hcfg.hydra), open_dict(hcfg.hydra):  # as Hydra's launcher sees them (the sweep folder's name)
        hcfg.hydra.overrides.task = [o.input_line for o in parsed if not o.is_hydra_override()]
    max_jobs = (hcfg.get("limits") or {}).get("max_jobs")
    return expand(sweep_params(hcfg), overrides, composer.parse, max_jobs if isinstance(max_jobs, int) else None), hcfg


def validation_jobs(jobs: list[list[str]], limit: int = VALIDATE_ALL) -> list[list[str]]:
    """The jobs to check up front: all of them up to ``limit``; beyond, jobs in which every
    override line appears: for a grid (the cartesian product of its axes) its diagonal,
    ``max(len(axis))`` jobs whose i-th takes value ``i mod len`` of every axis; for any other
    list each job that is the first to use one of its lines. A job that still fails its
    validation is recorded as a failed run with the same message."""
    if len(jobs) <= limit:
        return [list(job) for job in jobs]
    width = len(jobs[0])
    if all(len(job) == width for job in jobs):
        cols = [list(dict.fromkeys(job[p] for job in jobs)) for p in range(width)]
        if math.prod(len(a) for a in cols) == len(jobs) and all(
                list(job) == list(want) for job, want in zip(jobs, itertools.product(*cols))):
            return [[a[i % len(a)] for a in cols] for i in range(max(len(a) for a in cols))]
    seen: set[str] = set()
    out = []
    for job in jobs:
        if not seen.issuperset(job):
            seen.update(job)
            out.append(list(job))
    return out


def job_config_overrides(job: list[str]) -> list[str]:
    """A job's overrides without the hydra.* ones, which do not change its config, but for
    hydra.searchpath, which says where its config groups are found (e.g. a loop of one's own)."""
    return [o for o in job if not o.lstrip("+~").startswith("hydra") or o.lstrip("+~").startswith("hydra.searchpath")]


def check_jobs(jobs: list[list[str]], composer: Composer | None = None, tolerate_interpolation: bool = False,
               compile_loops: bool = False) -> None:
    """Compose and validate each job's config (jobs that differ only in keys that do not change
    a run, once); raise ConfigError naming the first mistake. ``tolerate_interpolation``: a job
    whose interpolation cannot be resolved here is left to run (it may resolve where it runs).
    ``compile_loops``: compile (or load) each job's engine, so that a loop Numba cannot compile
    stops the command before any run."""
    composer = composer or conf_composer()
    seen, names, reference = set(), set(), None
    for job in jobs:
        values = tuple(o for o in job if not is_non_run_key(o.partition("=")[0]))
        if values in seen:
            continue
        seen.add(values)
        try:
            plain = composer.plain(job_config_overrides(job))
            run_cfg, _ = validate(plain)
        except InterpolationError:
            if not tolerate_interpolation:
                raise
            continue
        names.add(run_cfg.controller.name)
        reference = (plain.get("report") or {}).get("reference")
        if compile_loops:
            compile_check(run_cfg)
    if reference is not None and names and str(reference).split(" [")[0] not in names:
        raise ConfigError("report.reference", reference, f"not a controller of this sweep; allowed: "
                                                         f"{', '.join(sorted(names))}")


def override_dirname(parsed, exclude_keys, item_sep: str = ",", kv_sep: str = "=") -> str:
    """``hydra.job.override_dirname`` of a job (Hydra's ``get_overrides_dirname``): its task
    override lines whose key is not excluded, sorted, joined by ``item_sep``, ``=`` -> ``kv_sep``."""
    lines = sorted(o.input_line for o in parsed if not o.is_hydra_override() and o.key_or_group not in exclude_keys)
    return re.sub("[=]", kv_sep, item_sep.join(lines))


def group_batches(jobs: list[tuple[int, list[str]]], choices_of, size: int) -> list[tuple[tuple, list]]:
    """``(group choices, [(index, overrides), ...])`` batches: jobs sharing their choices
    (``choices_of(overrides)``) together, at most ``size`` a batch, in the order of each
    combination's first job."""
    combos: OrderedDict[tuple, list] = OrderedDict()
    for idx, ov in jobs:
        combos.setdefault(choices_of(ov), []).append((idx, ov))
    return [(c, members[i:i + size]) for c, members in combos.items() for i in range(0, len(members), size)]


def split_tail(batches: list[tuple[tuple, list]], workers: int) -> list[tuple[tuple, list]]:
    """The same batches, the last ``workers`` of them cut into pieces of about a quarter of a
    batch: workers taking batches as they come free then end within about one piece of each
    other, not one whole batch (49 equal batches on 2 workers: 25 against 24)."""
    if workers < 2 or len(batches) < workers:
        return list(batches)
    head, tail = list(batches[:-workers]), batches[-workers:]
    for choices, jobs in tail:
        piece = max(1, -(-len(jobs) // (2 * workers)))
        head += [(choices, jobs[i:i + piece]) for i in range(0, len(jobs), piece)]
    return head


def check_job_folders(jobs: list[list[str]], hcfg, parse: Parser) -> None:
    """Every job's run folder must be a real folder inside the sweep folder: no value with a
    ``..`` part and no folder name longer than a file system allows. ConfigError otherwise."""
    od = hcfg.hydra.job.config.override_dirname
    exclude = list(od.exclude_keys)
    sweep = OmegaConf.to_container(hcfg.hydra.sweep, resolve=False)
    sweep_dir = Path(str(hcfg.hydra.sweep.dir)) if sweep.get("subdir") == "${hydra.job.override_dirname}" else None
    seen = set()
    for job in jobs:
        for line in job:
            if line not in seen:
                seen.add(line)
                key, _, value = line.partition("=")
                if ".." in re.split(r"[/\\]", value):
                    raise ConfigError(key, value, "a '..' in a swept value would put its run folder outside the sweep "
                                                  "folder; give an absolute path instead")
        name = override_dirname(parse(job), exclude, od.item_sep, od.kv_sep)
        longest = max(name.split("/"), key=lambda part: len(part.encode()))
        if len(longest.encode()) > NAME_MAX:
            raise ConfigError("overrides", " ".join(job), f"the run folder's name would be {len(longest.encode())} "
                                                         f"bytes, more than a file system allows ({NAME_MAX}): "
                                                         "shorten the values")
        if sweep_dir is not None:
            check_run_folder(sweep_dir / name, "overrides", " ".join(job))


def check_run_folder(folder: Path, key: str, value: str) -> None:
    """A run's folder must be a folder where something already is: ConfigError naming ``key``
    (and ``value``, what set it) otherwise. Hydra itself would raise FileExistsError."""
    if folder.exists() and not folder.is_dir():
        which = "it" if value == str(folder) else f"its run folder {folder}"
        raise ConfigError(key, value, f"{which} exists and is not a folder: move it away or run somewhere else")
