"""A multirun's jobs: expanding sweeps as Hydra's basic sweeper does, choosing the jobs to
validate up front, grouping jobs that share their config-group choices, and naming a job's
folder as Hydra does (``override_dirname``)."""

from __future__ import annotations

import itertools
import json
import math
import re
from collections import OrderedDict
from pathlib import Path

from omegaconf import ListConfig, OmegaConf, open_dict, read_write

from ...hashing import digest_text
from ...names import is_non_run_key
from ..compose import _PARSER, compose_config, compose_plain, parse_overrides, steps_ahead
from ..config import validate

ADHOC_NAME_CHARS = 80  # readable part of a default sweep folder's name


class Parsed:
    """Hydra's override parser with a memo: each distinct ``key=value`` line is parsed once
    (a sweep of N jobs has few distinct lines; parsing costs ~0.4 ms a line)."""

    def __init__(self, parser=None):
        self.parser = parser or _PARSER
        self._memo: dict[str, object] = {}

    def __call__(self, lines) -> list:
        memo, out, todo = self._memo, [], [ln for ln in lines if ln not in self._memo]
        if todo:
            for line, o in zip(todo, self.parser.parse_overrides(todo)):
                memo[line] = o
        for line in lines:
            out.append(memo[line])
        return out


def axes(params: dict, arguments: list[str], parse: Parsed | None = None) -> list[list[str]]:
    """One list of job lines per key, in Hydra's order: ``BasicSweeper.split_arguments``
    on the sweeper's ``params`` then the command line (a key given twice keeps its first
    place and its last value; a non-sweep keeps one line)."""
    parse = parse or Parsed()
    lines = [f"{k}={v}" for k, v in (params or {}).items()] + list(arguments)
    final: OrderedDict[str, list[str]] = OrderedDict()
    for o in parse(lines):
        key = o.get_key_element()
        if o.is_sweep_override():
            if not o.is_discrete_sweep():
                raise ValueError(f"{o.input_line}: the basic sweeper sweeps discrete values only "
                                 f"(a list, range() or glob())")
            final[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
        else:
            final[key] = [f"{key}={o.get_value_element_as_str()}"]
    return list(final.values())


def expand(params: dict, arguments: list[str], parse: Parsed | None = None) -> list[list[str]]:
    """Every job's override lines: the cartesian product of :func:`axes`."""
    return [list(job) for job in itertools.product(*axes(params, arguments, parse))]


def sweep_params(hcfg) -> dict:
    from omegaconf import OmegaConf

    params = hcfg.hydra.sweeper.get("params")
    return OmegaConf.to_container(params, resolve=True) if params is not None else {}


def plan_jobs(overrides: list[str]) -> tuple[list[list[str]], object]:
    """Return (one override list per job, composed hydra config of the base)."""
    parsed = parse_overrides(overrides)
    base = [o.input_line for o in parsed if not o.is_sweep_override()]
    hcfg = compose_config(base, return_hydra_config=True)
    with read_write(hcfg.hydra), open_dict(hcfg.hydra):  # as Hydra's launcher sees them (the sweep folder's name)
        hcfg.hydra.overrides.task = [o.input_line for o in parsed if not o.is_hydra_override()]
    return expand(sweep_params(hcfg), overrides), hcfg


def as_lines(overrides) -> list[str]:
    """Hydra's recorded overrides (``hydra.overrides.task``) as plain strings: a ``${...}`` in a
    value is kept as written, not resolved (it may not resolve here)."""
    if isinstance(overrides, ListConfig):
        overrides = OmegaConf.to_container(overrides, resolve=False)
    return [str(o) for o in overrides]


def adhoc_sweep_name(task_overrides) -> str:
    """The folder name of a sweep that sets no ``hydra.sweep.dir``: its run overrides, sorted,
    made safe for a file name and cut to ADHOC_NAME_CHARS, then 8 hex digits of their hash.
    The same command (in any order of its overrides) resumes the same folder."""
    runs = sorted(o for o in as_lines(task_overrides) if not is_non_run_key(o.partition("=")[0]))
    readable = re.sub(r"[^A-Za-z0-9._,=+\-\[\]]+", "~", "_".join(runs)).strip("._~")[:ADHOC_NAME_CHARS]
    return f"{readable or 'default'}-{digest_text(json.dumps(runs))[:8]}"


def validation_jobs(jobs: list[list[str]], limit: int = 64) -> list[list[str]]:
    """The jobs to validate up front: all of them up to ``limit``; beyond, a set of jobs in
    which every override line appears: for a grid (the cartesian product of its axes, as
    :func:`expand` makes it) its diagonal, ``max(len(axis))`` jobs whose i-th takes value
    ``i mod len`` of every axis, so each group choice is composed as few times as possible;
    for any other list, each job that is the first to use one of its lines. A job that still
    fails its validation is recorded as a failed run with the same message."""
    if len(jobs) <= limit:
        return [list(job) for job in jobs]
    diagonal = _grid_diagonal(jobs)
    if diagonal is not None:
        return diagonal
    seen: set[str] = set()
    out = []
    for job in jobs:
        if not seen.issuperset(job):
            seen.update(job)
            out.append(list(job))
    return out


def _grid_diagonal(jobs: list[list[str]]) -> list[list[str]] | None:
    """The diagonal of ``jobs`` when they are exactly ``itertools.product`` of per-position
    axes (None otherwise)."""
    width = len(jobs[0])
    if any(len(job) != width for job in jobs):
        return None
    axes = [list(dict.fromkeys(job[p] for job in jobs)) for p in range(width)]
    if math.prod(len(a) for a in axes) != len(jobs):
        return None
    if any(list(job) != list(want) for job, want in zip(jobs, itertools.product(*axes))):
        return None
    return [[a[i % len(a)] for a in axes] for i in range(max(len(a) for a in axes))]


def check_jobs(jobs: list[list[str]], hydra_overrides=(), parse: "Parsed | None" = None,
               tolerate_interpolation: bool = False, compile_loops: bool = False, ahead=()) -> None:
    """Compose and validate each job's config (jobs that differ only in keys that do not
    change a run, once); raise ConfigError naming the first mistake.

    ``hydra_overrides`` (the multirun's ``hydra.overrides.hydra``) go first, as Hydra's
    launchers compose a job, so that the compositions made here are the ones the jobs reuse.
    ``tolerate_interpolation``: a job whose interpolation cannot be resolved here is left to
    run (it may resolve where the job runs; if not, that run is recorded as failed).
    ``compile_loops``: compile (or load) each job's engine too, so that a loop Numba cannot
    compile stops the command before any run."""
    from ..compose import InterpolationError
    from ..config import compile_check

    parse = parse or Parsed()
    todo, seen = [], set()
    for job in jobs:
        values = tuple(o for o in job if not is_non_run_key(o.partition("=")[0]))
        if values not in seen:
            seen.add(values)
            todo.append([*hydra_overrides, *job_config_overrides(job)])
    more = [[*hydra_overrides, *job_config_overrides(job)] for job in ahead]
    with steps_ahead([*todo, *more], parse):  # two processes at once where they fork
        for overrides in todo:
            try:
                run_cfg, _ = validate(compose_plain(overrides, parse))
            except InterpolationError:
                if not tolerate_interpolation:
                    raise
                continue
            if compile_loops:
                compile_check(run_cfg)


def hydra_overrides_of(overrides: list[str], hcfg, multirun_flag: bool) -> list[str]:
    """A command's ``hydra.overrides.hydra`` as Hydra records it: its hydra.* overrides in
    order, then ``hydra.mode=MULTIRUN`` when ``-m`` starts a multirun the config does not."""
    lines = [o for o in overrides if o.lstrip("+~").startswith("hydra")]
    if multirun_flag and hcfg.hydra.get("mode") is None:
        lines.append("hydra.mode=MULTIRUN")
    return lines


def job_config_overrides(job: list[str]) -> list[str]:
    """A job's overrides without the hydra.* ones, which do not change its config, but for
    hydra.searchpath, which says where its config groups are found (e.g. a loop of one's own)."""
    return [o for o in job if not o.lstrip("+~").startswith("hydra") or o.lstrip("+~").startswith("hydra.searchpath")]


def override_dirname(parsed_task_overrides, exclude_keys, item_sep: str = ",", kv_sep: str = "=") -> str:
    """``hydra.job.override_dirname`` of a job (Hydra's ``get_overrides_dirname``): its task
    override lines whose key is not excluded, sorted, joined by ``item_sep``, ``=`` -> ``kv_sep``."""
    lines = sorted(o.input_line for o in parsed_task_overrides if o.key_or_group not in exclude_keys)
    return re.sub("[=]", kv_sep, item_sep.join(lines))


def group_batches(jobs: list[tuple[int, list[str]]], step_of, size: int) -> list[tuple[tuple, list]]:
    """``(config-step lines, [(index, overrides), ...])`` batches: jobs sharing their
    config-step lines (``step_of(overrides)``) together, at most ``size`` a batch, in the
    order of each combination's first job."""
    combos: OrderedDict[tuple, list] = OrderedDict()
    for idx, ov in jobs:
        combos.setdefault(step_of(ov), []).append((idx, ov))
    return [(step, members[i:i + size]) for step, members in combos.items()
            for i in range(0, len(members), size)]


def split_tail(batches: list[tuple[tuple, list]], workers: int) -> list[tuple[tuple, list]]:
    """The same batches, the last ``workers`` of them cut into pieces of about a quarter of a
    batch each: workers taking batches as they come free then end within about one piece of
    each other, not one whole batch (e.g. 49 equal batches on 2 workers: 25 against 24). A
    piece run by a worker that has not composed its combination yet costs one composition."""
    if workers < 2 or len(batches) < workers:
        return list(batches)
    head, tail = list(batches[:-workers]), batches[-workers:]
    for step, jobs in tail:
        piece = max(1, -(-len(jobs) // (2 * workers)))
        head += [(step, jobs[i:i + piece]) for i in range(0, len(jobs), piece)]
    return head


NAME_MAX = 255  # bytes of one file name (Linux, macOS, Windows)


def check_job_folders(jobs: list[list[str]], hcfg) -> None:
    """Every job's run folder must be a real folder inside the sweep folder: no value with a
    ``..`` part (``a=../../x`` would put its run outside) and no folder name longer than a file
    system allows. Raise ConfigError for the first job that breaks either."""
    from ..config import ConfigError

    sep = hcfg.hydra.job.config.override_dirname
    exclude = list(sep.exclude_keys)
    sweep = OmegaConf.to_container(hcfg.hydra.sweep, resolve=False)
    sweep_dir = Path(str(hcfg.hydra.sweep.dir)) if sweep.get("subdir") == "${hydra.job.override_dirname}" else None
    seen = set()
    for job in jobs:
        for line in job:
            if line in seen:
                continue
            seen.add(line)
            key, _, value = line.partition("=")
            if ".." in re.split(r"[/\\]", value):
                raise ConfigError(key, value, "a '..' in a swept value would put its run folder outside the sweep "
                                              "folder; give an absolute path instead")
        # Hydra's override_dirname (config_loader_impl.get_overrides_dirname), without parsing each job again
        keys = [(line.partition("=")[0].lstrip("+~"), line) for line in job]
        lines = sorted(line for k, line in keys if k not in exclude and k != "hydra"
                       and not k.startswith(("hydra.", "hydra/")))
        name = sep.item_sep.join(lines).replace("=", sep.kv_sep)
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
    from ..config import ConfigError

    if folder.exists() and not folder.is_dir():
        which = "it" if value == str(folder) else f"its run folder {folder}"
        raise ConfigError(key, value, f"{which} exists and is not a folder: move it away or run somewhere else")
