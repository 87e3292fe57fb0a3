"""Running a multirun's jobs in batches, each job set up as Hydra's launchers set it up.

A Hydra launcher composes every job from scratch (``load_sweep_config``: ~65 ms for conf/,
several times a 20 s simulation) and builds its DictConfig, Hydra config and logging before
calling the task function. Here jobs that share their config-group choices go out together
in a batch; a worker composes the batch's choices with Hydra once (``load_sweep_config`` with
the group, hydra and ``@package`` overrides only) and then, for each job:

* applies its value overrides and resolves the config as Hydra would
  (:mod:`wmr_exp.experiment.overrides`);
* computes ``hydra.job.override_dirname``, the output folder, ``hydra.job.id``/``num`` and
  ``hydra.runtime.output_dir``;
* writes ``.hydra/config.yaml``, ``hydra.yaml`` and ``overrides.yaml`` (the bytes
  ``OmegaConf.to_yaml`` writes) and sets up ``hydra.job_logging`` (``<job name>.log``);
* calls the task function's ``plain_job(cfg, out_dir, overrides, sweep_dir)`` with the
  plain resolved config.

A job goes through Hydra's own path instead (``load_sweep_config`` + ``run_job``, as the
joblib launcher does) wherever that could differ: a task function without ``plain_job``, a
callback with job hooks, ``hydra.job.chdir``, ``env_set``, a typed (structured) config, an
output folder whose name reads other keys, a logging config with targets outside ``logging``,
and every case :mod:`wmr_exp.experiment.overrides` declines. tests/test_launcher.py checks the
config, the three ``.hydra`` files and the folder against Hydra's for every job of every
shipped sweep file.
"""

import logging
import logging.config
import os
import re
import sys
import traceback
import uuid
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from omegaconf import DictConfig, OmegaConf, open_dict

from ._yaml import Blocks, to_yaml

SUBDIR_OF_DIRNAME = "${hydra.job.override_dirname}"
JOB_PATHS = (("hydra", "overrides", "task"), ("hydra", "job", "override_dirname"), ("hydra", "job", "id"),
             ("hydra", "job", "num"), ("hydra", "runtime", "output_dir"))  # the hydra node's keys a job sets
_REF = re.compile(r"\$\{\s*([A-Za-z_][\w.]*)\s*\}")
_LOG_REFS = {"${hydra.runtime.output_dir}", "${hydra.job.name}"}


# --------------------------------------------------------------------------- what workers get
@dataclass
class Spec:
    """Everything a worker needs for the jobs of one launch (picklable)."""

    master: DictConfig              # the multirun's config, as Hydra composed it
    hydra_context: Any              # Hydra's HydraContext (config loader, callbacks)
    task_function: Callable
    groups: frozenset               # every config group of the config loader
    why_not_fast: str = ""          # why no job may take the plain path ("" = they may)
    own_conf: bool = False          # the app composes from wmr_exp's conf/ as compose_step does
    state: Any = None               # Hydra's singletons, for workers that did not fork from here
    families: Any = None            # compose.families(): what workers that did not fork derive
    token: str = field(default_factory=lambda: uuid.uuid4().hex)

    @property
    def plain_job(self) -> Optional[Callable]:
        return getattr(self.task_function, "plain_job", None)


def _job_hooks(config: DictConfig) -> List[str]:
    """Callbacks of ``hydra.callbacks`` that define ``on_job_start``/``on_job_end``."""
    from hydra.experimental.callback import Callback
    from hydra.utils import get_class

    found = []
    for name, node in (config.hydra.get("callbacks") or {}).items():
        try:
            cls = get_class(node._target_)
        except Exception:  # noqa: BLE001 - unknown: assume it has hooks
            found.append(str(name))
            continue
        if cls.on_job_start is not Callback.on_job_start or cls.on_job_end is not Callback.on_job_end:
            found.append(str(name))
    return found


def make_spec(hydra_context, task_function, config: DictConfig, forked: bool) -> Spec:
    from hydra.core.singleton import Singleton

    from wmr_exp.experiment.compose import all_groups, config_search_path

    why = ""
    if getattr(task_function, "plain_job", None) is None:
        why = "the task function has no plain_job"
    elif _job_hooks(config):
        why = f"callbacks with job hooks: {', '.join(_job_hooks(config))}"
    loader = hydra_context.config_loader
    own = (config.hydra.job.config_name == "config"
           and [(e.provider, e.path) for e in loader.get_search_path().get_path()] == config_search_path())
    from wmr_exp.experiment.compose import families

    return Spec(master=config, hydra_context=hydra_context, task_function=task_function,
                groups=all_groups(loader), why_not_fast=why, own_conf=own,
                state=None if forked else Singleton.get_state(),
                families=None if forked or not own else families())


# --------------------------------------------------------------------------- one combination
@dataclass
class Base:
    """A combination of config-step overrides composed by Hydra once, as plain data."""

    task: Optional[dict]            # unresolved task config; None when typed
    hydra: dict                     # the hydra node, unresolved (enums by name)
    sweep_dir: str                  # hydra.sweep.dir, resolved
    dir_refs: Tuple[str, ...]       # keys that hydra.sweep.dir's interpolations read
    subdir: str                     # hydra.sweep.subdir, unresolved
    exclude_keys: Tuple[str, ...]
    item_sep: str
    kv_sep: str
    job_name: str
    output_subdir: Optional[str]
    logging: Optional[dict]         # hydra.job_logging to fill in per job, None: Hydra's configure_log
    why_not_fast: str = ""
    config_yaml: Blocks = field(default_factory=Blocks)  # .hydra/config.yaml, the keys no job sets dumped once
    hydra_yaml: Blocks = field(default_factory=Blocks)   # .hydra/hydra.yaml, likewise


def _stdlib_logging(conf: Any) -> bool:
    """Whether a logging dict config only names classes of the logging module (no ``()``
    factories) and reads only the job's folder and name from Hydra."""
    if isinstance(conf, dict):
        if "()" in conf or not str(conf.get("class", "logging.")).startswith("logging."):
            return False
        return all(_stdlib_logging(v) for v in conf.values())
    if isinstance(conf, list):
        return all(_stdlib_logging(v) for v in conf)
    return not isinstance(conf, str) or all(m in _LOG_REFS for m in re.findall(r"\$\{[^}]*\}", conf))


def compose_step(spec: Spec, step: Sequence[str]) -> DictConfig:
    """``load_sweep_config(master, step)``; for wmr_exp's own conf/, the same composition
    through :func:`wmr_exp.experiment.compose.compose_step`, whose cache holds the
    compositions the up-front check made (a forked worker inherits them)."""
    if not spec.own_conf:
        return spec.hydra_context.config_loader.load_sweep_config(spec.master, list(step))
    from wmr_exp.experiment.compose import compose_step as compose_cached

    cfg = compose_cached(tuple(OmegaConf.to_container(spec.master.hydra.overrides.hydra)) + tuple(step))
    OmegaConf.copy_cache(from_config=spec.master, to_config=cfg)  # as load_sweep_config does
    return cfg


def compose_base(spec: Spec, step: Sequence[str]) -> Base:
    from wmr_exp.experiment.compose import is_untyped

    cfg = compose_step(spec, step)
    h = cfg.hydra
    hydra = OmegaConf.to_container(h, resolve=False, enum_to_str=True)
    task_node = OmegaConf.masked_copy(cfg, [k for k in cfg.keys() if k != "hydra"])
    task = OmegaConf.to_container(task_node, resolve=False) if is_untyped(task_node) else None
    why = ""
    if h.job.chdir:
        why = "hydra.job.chdir"
    elif h.job.env_set:
        why = "hydra.job.env_set"
    elif task is None:
        why = "a typed (structured) config"
    log_raw = hydra.get("job_logging")
    log = log_raw if (log_raw is not None and not h.verbose and _stdlib_logging(log_raw)) else None  # else Hydra's
    od = h.job.config.override_dirname
    return Base(task=task, hydra=hydra, sweep_dir=str(h.sweep.dir),
                dir_refs=tuple(_REF.findall(str(hydra["sweep"]["dir"]))), subdir=str(hydra["sweep"]["subdir"]),
                exclude_keys=tuple(od.exclude_keys), item_sep=str(od.item_sep), kv_sep=str(od.kv_sep),
                job_name=str(h.job.name), output_subdir=h.output_subdir,
                logging=log, why_not_fast=why)


# --------------------------------------------------------------------------- one job, the plain way
@dataclass
class Prepared:
    """A job ready for ``plain_job``: its config, folder, lines, the ``.hydra`` files Hydra
    makes for it (by name; written to ``hydra.output_subdir`` when that is set, and handed to
    ``plain_job``, which writes them under the run's lock) and its logging."""

    cfg: Optional[dict]
    out_dir: str
    lines: List[str]
    files: Dict[str, bytes]
    logging: Optional[dict]
    output_subdir: Optional[str] = None
    error: str = ""


def _touches(key: str, refs: Sequence[str]) -> bool:
    return any(r == key or r.startswith(key + ".") or key.startswith(r + ".") for r in refs)


def _fill(node: Any, values: Dict[str, str]) -> Any:
    if isinstance(node, dict):
        return {k: _fill(v, values) for k, v in node.items()}
    if isinstance(node, list):
        return [_fill(v, values) for v in node]
    if isinstance(node, str) and "${" in node:
        for ref, value in values.items():
            node = node.replace(ref, value)
    return node


def prepare(spec: Spec, base: Base, idx: int, parsed: list) -> Optional[Prepared]:
    """The plain path's set-up of one job, or None where it could differ from Hydra's."""
    from wmr_exp.experiment.config import ConfigError
    from wmr_exp.experiment.overrides import apply_values, copy_tree, is_config_step, resolve
    from wmr_exp.experiment.sweep.plan import override_dirname

    if spec.why_not_fast or base.why_not_fast or base.logging is None:
        return None
    task_ovs = [o for o in parsed if not o.is_hydra_override()]
    values = [o for o in parsed if not is_config_step(o, spec.groups)]
    if any(_touches(o.key_or_group, base.dir_refs) for o in values):
        return None  # the sweep folder's name reads a key this job sets
    dirname = override_dirname(task_ovs, base.exclude_keys, base.item_sep, base.kv_sep)
    if base.subdir == SUBDIR_OF_DIRNAME:
        subdir = dirname
    elif "${" not in base.subdir:
        subdir = base.subdir
    else:
        return None
    out_dir = os.path.join(base.sweep_dir, subdir)
    lines = [o.input_line for o in task_ovs]
    try:
        raw = apply_values(copy_tree(base.task), values)
    except ConfigError as exc:
        return Prepared(None, out_dir, lines, {}, None, error=str(exc))
    if not os.path.realpath(out_dir).startswith(os.path.realpath(base.sweep_dir) + os.sep):
        return None  # Hydra's path says why it does not run
    cfg = resolve(raw) if raw is not None else None
    if cfg is None:
        return None
    hydra = copy_tree(base.hydra)  # what it sets here is JOB_PATHS
    abs_out = os.path.abspath(out_dir)
    hydra["overrides"]["task"] = lines
    hydra["job"]["override_dirname"] = dirname
    hydra["job"]["id"] = f"{base.job_name}_{idx}"
    hydra["job"]["num"] = idx
    hydra["runtime"]["output_dir"] = abs_out
    files = {"config.yaml": base.config_yaml.dump(raw, [(o.key_or_group.split(".")[0],) for o in values]),
             "hydra.yaml": base.hydra_yaml.dump({"hydra": hydra}, JOB_PATHS),
             "overrides.yaml": to_yaml(lines)}
    log = _fill(base.logging, {"${hydra.runtime.output_dir}": abs_out, "${hydra.job.name}": base.job_name})
    subdir = None if base.output_subdir is None else str(base.output_subdir)
    return Prepared(cfg, out_dir, lines, files, log or None, subdir)


def _configure_logging(conf: Optional[dict]) -> None:
    if conf and conf.get("root") is not None:
        logging.config.dictConfig(conf)


# --------------------------------------------------------------------------- a batch, in a worker
@dataclass
class Outcome:
    """What a job gives back to the launching process (picklable)."""

    idx: int
    overrides: List[str]
    completed: bool
    value: Any
    working_dir: str
    task_name: str
    plain: bool


class _Worker:
    """A worker process's memo for the current launch: Hydra's singletons applied once, each
    override line parsed once, the last few compositions (one a combination of group
    choices). A new launch (token) starts it afresh."""

    def __init__(self) -> None:
        self.token, self.parse, self.bases = None, None, OrderedDict()
        self.spec: Optional[Spec] = None  # a local pool worker's launch (pool_init)

    def enter(self, spec: Spec) -> None:
        if self.token == spec.token:
            return
        from hydra.core.override_parser.overrides_parser import OverridesParser
        from hydra.core.singleton import Singleton

        from wmr_exp.experiment.sweep.plan import Parsed

        if spec.state is not None:
            Singleton.set_state(spec.state)
        if spec.families is not None:
            from wmr_exp.experiment.compose import adopt_families

            adopt_families(spec.families)
        self.token, self.parse, self.bases = spec.token, Parsed(OverridesParser.create()), OrderedDict()

    def base(self, spec: Spec, step: Tuple[str, ...], size: int = 8):
        if step in self.bases:
            self.bases.move_to_end(step)
            return self.bases[step]
        try:
            base = compose_base(spec, step)
        except Exception as exc:  # noqa: BLE001 - each job of it meets the error
            base = exc
        self.bases[step] = base
        while len(self.bases) > size:
            self.bases.popitem(last=False)
        return base


WORKER = _Worker()  # the state of this process as a worker (this module is not one Hydra's
# plugin scan re-executes: its name starts with "_")


def pool_init(spec: Spec, forked: bool) -> None:
    """A local pool worker's start: it ends with the launching process, takes fresh standard
    streams after a fork (the launching process's progress thread may hold theirs mid-write)
    and keeps the launch it serves."""
    from wmr_exp.experiment.lifecycle import die_with_parent

    die_with_parent()  # a worker does not outlive the launching process, even a SIGKILLed one
    if forked:
        sys.stdout = open(1, "w", buffering=1, closefd=False)
        sys.stderr = open(2, "w", buffering=1, closefd=False)
    WORKER.spec = spec


def pool_run(step, jobs):
    return run_batch(WORKER.spec, step, jobs)


def _task_name() -> str:
    from hydra.core.utils import JobRuntime

    try:
        return str(JobRuntime.instance().get("name"))
    except KeyError:
        return ""


def _hydra_job(spec: Spec, idx: int, overrides: List[str]) -> Outcome:
    """One job on Hydra's own path (what the joblib launcher does in its workers)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import JobStatus, run_job

    sweep_config = spec.hydra_context.config_loader.load_sweep_config(spec.master, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    HydraConfig.instance().set_config(sweep_config)
    ret = run_job(hydra_context=spec.hydra_context, task_function=spec.task_function, config=sweep_config,
                  job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")
    return Outcome(idx, list(ret.overrides or overrides), ret.status == JobStatus.COMPLETED,
                   ret._return_value, str(ret.working_dir), str(ret.task_name), False)


def _write(out_dir: str, files: Dict[str, bytes]) -> None:
    from wmr_exp.experiment.io.run_files import atomic_write_bytes

    os.makedirs(out_dir, exist_ok=True)
    made = set()
    for rel, data in files.items():
        path = Path(out_dir, rel)
        if path.parent not in made:
            path.parent.mkdir(parents=True, exist_ok=True)
            made.add(path.parent)
        atomic_write_bytes(path, data)


def _plain_job(spec: Spec, base: Base, idx: int, job: Prepared) -> Outcome:
    if job.output_subdir is not None:  # what Hydra's run_job writes
        _write(job.out_dir, {os.path.join(job.output_subdir, k): v for k, v in job.files.items()})
    _configure_logging(job.logging)
    value = spec.plain_job(job.cfg, Path(job.out_dir), job.lines, Path(base.sweep_dir), hydra_record=job.files,
                           error=job.error)
    return Outcome(idx, job.lines, True, value, os.getcwd(), _task_name(), True)


def composition_failed(spec: Spec, idx: int, parsed: list, exc: BaseException) -> Outcome:
    """A job whose config Hydra cannot compose (or whose worker died): with ``plain_job``, a
    failed run recorded in the folder Hydra would have given it (the sweep goes on); else
    Hydra's FAILED."""
    from wmr_exp.experiment.compose import explain
    from wmr_exp.experiment.sweep.plan import override_dirname

    lines = [o.input_line for o in parsed if not o.is_hydra_override()]
    h = spec.master.hydra
    od = h.job.config.override_dirname
    if spec.plain_job is None or str(OmegaConf.to_container(h.sweep, resolve=False)["subdir"]) != SUBDIR_OF_DIRNAME:
        return Outcome(idx, lines, False, _picklable(exc), os.getcwd(), _task_name(), False)
    out_dir = os.path.join(str(h.sweep.dir), override_dirname(
        [o for o in parsed if not o.is_hydra_override()], list(od.exclude_keys), str(od.item_sep), str(od.kv_sep)))
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    composing = isinstance(exc, (HydraException, OmegaConfBaseException))
    message = str(explain(exc, lines)) if composing else str(exc)
    value = spec.plain_job(None, Path(out_dir), lines, Path(str(h.sweep.dir)), error=message)
    return Outcome(idx, lines, True, value, os.getcwd(), _task_name(), True)


def run_batch(spec: Spec, step: Tuple[str, ...], jobs: Sequence[Tuple[int, List[str]]]) -> List[Outcome]:
    """Run jobs that share their config-step overrides ``step``, one after the other."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    WORKER.enter(spec)
    base = WORKER.base(spec, tuple(step))
    out = []
    for idx, overrides in jobs:
        parsed = WORKER.parse(list(overrides))
        try:
            job = prepare(spec, base, idx, parsed) if isinstance(base, Base) else None
            out.append(_plain_job(spec, base, idx, job) if job is not None else _hydra_job(spec, idx, overrides))
        except (HydraException, OmegaConfBaseException) as exc:
            out.append(composition_failed(spec, idx, parsed, exc))
        except Exception as exc:  # noqa: BLE001 - the job failed outside the task: Hydra's FAILED
            out.append(Outcome(idx, list(overrides), False, _picklable(exc), os.getcwd(), _task_name(), False))
    return out


def _picklable(exc: BaseException) -> BaseException:
    import pickle

    try:
        pickle.dumps(exc)
        return exc
    except Exception:  # noqa: BLE001
        return RuntimeError(f"{type(exc).__name__}: {exc}\n{''.join(traceback.format_exception(exc))}")


def job_returns(outcomes: Sequence[Outcome]) -> list:
    """Hydra ``JobReturn`` objects, in job order (``cfg``/``hydra_cfg`` left empty: the
    job's config is in its folder's ``.hydra/``)."""
    from hydra.core.utils import JobReturn, JobStatus

    rets = []
    for o in sorted(outcomes, key=lambda o: o.idx):
        r = JobReturn(overrides=o.overrides, working_dir=o.working_dir, task_name=o.task_name)
        r.status = JobStatus.COMPLETED if o.completed else JobStatus.FAILED
        r.return_value = o.value
        rets.append(r)
    return rets


# --------------------------------------------------------------------------- the launching side
def plan_batches(spec: Spec, job_overrides: Sequence[Sequence[str]], initial_job_idx: int,
                 batch_size: Any, workers: int) -> List[Tuple[Tuple[str, ...], list]]:
    """Jobs grouped by their config-step overrides, in batches of ``batch_size`` (``auto``:
    about four batches a worker, at most 64 jobs a batch, the last round cut finer:
    :func:`wmr_exp.experiment.sweep.plan.split_tail`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from wmr_exp.experiment.overrides import is_config_step
    from wmr_exp.experiment.sweep.plan import Parsed, group_batches, split_tail

    jobs = [(initial_job_idx + i, list(ov)) for i, ov in enumerate(job_overrides)]
    if batch_size in (None, "auto"):
        size = max(1, min(64, -(-len(jobs) // (4 * max(1, workers)))))
    else:
        size = max(1, int(batch_size))
    parse = Parsed(OverridesParser.create(config_loader=spec.hydra_context.config_loader))

    def step_of(ov):
        return tuple(o.input_line for o in parse(ov) if is_config_step(o, spec.groups))

    batches = group_batches(jobs, step_of, size)
    return split_tail(batches, workers) if batch_size in (None, "auto") else batches
