"""Running a multirun's jobs as Hydra's launchers run them, each combination of group choices
composed once: what wmr_exp's launcher plugins (``hydra_plugins/wmr_exp_launcher``) call.

Hydra's launchers compose every job (``load_sweep_config``, ~0.1 s for conf/) and run it with
``run_job``, which copies the config twice, writes three YAML files and configures logging:
several times a 20 s simulation. A :class:`Launch` groups the jobs that share their group
choices into batches; a worker composes a batch's choices with ``load_sweep_config`` once and,
for each job whose task function is a :class:`PlainTask`, applies the value overrides to a
plain copy (:mod:`.values`), sets the keys Hydra sets for a job (``hydra.overrides.task``,
``hydra.job.override_dirname``, ``id``, ``num``, ``hydra.runtime.output_dir``), makes its
``.hydra/`` files (:mod:`.hydra_record`), opens its job logging and calls
:meth:`PlainTask.run_plain`. Every other job, and every case where that could differ from
Hydra (callbacks with job hooks, ``hydra.job.chdir``, ``env_set``, a typed config, an
interpolation only the job can resolve, a sweep folder named after a key the job sets, a
logging config that is not the standard library's), goes Hydra's own way (``run_job``).
tests/test_launcher.py compares both with Hydra's for every job of every sweep file.
"""

from __future__ import annotations

import functools
import logging.config
import os
import pickle
import re
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol, runtime_checkable

from hydra.core.utils import JobReturn, JobStatus
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from .compose import Composer, LaunchSource, Parser
from .config import ConfigError
from .hydra_record import YamlBlocks, hydra_files
from .sweep.plan import group_batches, override_dirname, split_tail
from .values import apply_values, copy_tree, depends_on_job, resolve_values

SUBDIR_OF_DIRNAME = "${hydra.job.override_dirname}"
_LOG_REFS = {"${hydra.runtime.output_dir}", "${hydra.job.name}"}
_REF = re.compile(r"\$\{\s*([A-Za-z_][\w.]*)\s*\}")


@dataclass
class PlainJob:
    """One job as a :class:`PlainTask` gets it from wmr_exp's launchers."""

    cfg: dict | None          # the resolved task config; None when it could not be made (``error``)
    out_dir: Path
    sweep_dir: Path
    overrides: list[str]      # the task override lines (``hydra.overrides.task``)
    hydra_files: dict[str, bytes] = field(default_factory=dict)  # ``.hydra/``'s files by name
    error: str = ""


@runtime_checkable
class PlainTask(Protocol):
    """A Hydra task function that can also run a job from its plain config."""

    def __call__(self, cfg: DictConfig) -> Any: ...

    def run_plain(self, job: PlainJob) -> Any: ...


def _stdlib_logging(conf: Any) -> bool:
    """Whether a logging dict config names only classes of the logging module (no ``()``
    factories) and reads only the job's folder and name from Hydra."""
    if isinstance(conf, dict):
        return "()" not in conf and str(conf.get("class", "logging.")).startswith("logging.") and \
            all(_stdlib_logging(v) for v in conf.values())
    if isinstance(conf, list):
        return all(_stdlib_logging(v) for v in conf)
    return not isinstance(conf, str) or all(m in _LOG_REFS for m in re.findall(r"\$\{[^}]*\}", conf))


def _fill(node: Any, values: dict[str, str]) -> Any:
    if isinstance(node, dict):
        return {k: _fill(v, values) for k, v in node.items()}
    if isinstance(node, list):
        return [_fill(v, values) for v in node]
    if isinstance(node, str):
        for ref, value in values.items():
            node = node.replace(ref, value)
    return node


@dataclass
class Base:
    """A combination of group choices as ``load_sweep_config`` composed it, as plain data."""

    task: dict | None         # the task config, unresolved; None: typed (Hydra's way)
    hydra: dict               # the hydra node, unresolved (enums by name)
    sweep_dir: str            # hydra.sweep.dir, resolved
    dirname: dict             # hydra.job.config.override_dirname, resolved (exclude_keys, item_sep, kv_sep)
    why_not: str = ""         # why its jobs go Hydra's way ("": they need not)


def _job_hooks(config: DictConfig) -> list[str]:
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


class Launch:
    """One launch of a multirun's jobs (picklable: a Dask worker gets it whole; a forked local
    worker inherits it). Its caches (compositions, YAML blocks, parsed lines) are per process."""

    def __init__(self, hydra_context, task_function: Callable, master: DictConfig):
        self.hydra_context, self.task_function, self.master = hydra_context, task_function, master
        self.why_not = ""
        if not isinstance(task_function, PlainTask):
            self.why_not = "the task function is not a PlainTask"
        elif _job_hooks(master):
            self.why_not = f"callbacks with job hooks: {', '.join(_job_hooks(master))}"
        self._reset()

    def _reset(self) -> None:
        self.parse = Parser(self.hydra_context.config_loader)
        self.composer = Composer(LaunchSource(self.hydra_context.config_loader, self.master), size=8,
                                 parser=self.parse)
        self.blocks = YamlBlocks()
        self.base = functools.lru_cache(maxsize=8)(self._base)  # per process, not pickled

    def __getstate__(self) -> dict:
        from hydra.core.singleton import Singleton

        # Hydra's singletons (the config store, ...) too: a worker that did not fork from here has none
        return {**{k: self.__dict__[k] for k in ("hydra_context", "task_function", "master", "why_not")},
                "singletons": Singleton.get_state()}

    def __setstate__(self, state: dict) -> None:
        from hydra.core.singleton import Singleton

        Singleton.set_state(state.pop("singletons"))
        self.__dict__.update(state)
        self._reset()

    # ----------------------------------------------------------------- the launching side
    def batches(self, job_overrides, initial_job_idx: int, batch_size: Any, workers: int) -> list[tuple]:
        """``(choices, [(index, overrides), ...])`` batches: jobs sharing their group choices,
        ``batch_size`` a batch (``auto``: about four batches a worker, at most 64 jobs, the
        last round cut finer: :func:`.sweep.plan.split_tail`)."""
        jobs = [(initial_job_idx + i, list(ov)) for i, ov in enumerate(job_overrides)]
        auto = batch_size in (None, "auto")
        size = max(1, min(64, -(-len(jobs) // (4 * max(1, workers))))) if auto else int(batch_size)
        batches = group_batches(jobs, lambda ov: self.composer.choices(self.parse(ov)), size)
        return split_tail(batches, workers) if auto else batches

    # ----------------------------------------------------------------- a worker's side
    def _base(self, choices: tuple) -> Base | Exception:
        try:
            return self._compose(choices)
        except Exception as exc:  # noqa: BLE001 - each job of it meets the error
            return exc

    def _compose(self, choices: tuple) -> Base:
        comb = self.composer.combination(choices)
        h = comb.cfg.hydra
        hydra = OmegaConf.to_container(h, resolve=False, enum_to_str=True)
        why = ("hydra.job.chdir" if h.job.chdir else "hydra.job.env_set" if h.job.env_set
               else "a typed (structured) config" if comb.task is None
               else "its job logging" if h.verbose or not _stdlib_logging(hydra.get("job_logging"))
               or not isinstance(hydra.get("job_logging"), dict) else "")
        od = OmegaConf.to_container(h.job.config.override_dirname, resolve=True)
        return Base(comb.task, hydra, str(h.sweep.dir), od, why)

    def run_batch(self, choices: tuple, jobs: list[tuple[int, list[str]]]) -> list[JobReturn]:
        """Run jobs that share their group ``choices``, one after the other."""
        base = self.base(tuple(choices))
        out = []
        for idx, overrides in jobs:
            try:
                job = self.prepare(base, idx, overrides) if isinstance(base, Base) else None
                out.append(self._run_plain(job, overrides) if job is not None else self._run_hydra(idx, overrides))
            except (HydraException, OmegaConfBaseException, ConfigError) as exc:
                out.append(self.failed(idx, overrides, exc))
            except Exception as exc:  # noqa: BLE001 - the job failed outside the task: Hydra's FAILED
                out.append(self._returned(overrides, JobStatus.FAILED, exc))
        return out

    def prepare(self, base: Base, idx: int, overrides: list[str]) -> PlainJob | None:
        """The plain way's set-up of one job, or None where it could differ from Hydra's."""
        if self.why_not or base.why_not:
            return None
        parsed = self.parse(overrides)
        task_ovs = [o for o in parsed if not o.is_hydra_override()]
        values = [o for o in parsed if not self.composer.is_choice(o)]
        refs = _REF.findall(str(base.hydra["sweep"]["dir"]))
        if any(r == o.key_or_group or r.startswith(o.key_or_group + ".") or o.key_or_group.startswith(r + ".")
               for o in values for r in refs):
            return None  # the sweep folder's name reads a key this job sets
        od = base.dirname
        dirname = override_dirname(task_ovs, od["exclude_keys"], od["item_sep"], od["kv_sep"])
        subdir = str(base.hydra["sweep"]["subdir"])
        if subdir == SUBDIR_OF_DIRNAME:
            subdir = dirname
        elif "${" in subdir:
            return None
        out_dir = os.path.join(base.sweep_dir, subdir)
        if not os.path.realpath(out_dir).startswith(os.path.realpath(base.sweep_dir) + os.sep):
            return None  # Hydra's way says why it does not run
        lines = [o.input_line for o in task_ovs]
        try:
            raw = apply_values(copy_tree(base.task), values)
        except ConfigError as exc:
            return PlainJob(None, Path(out_dir), Path(base.sweep_dir), lines, error=str(exc))
        if raw is None or depends_on_job(raw):
            return None
        cfg = resolve_values(raw)
        hydra = copy_tree(base.hydra)
        hydra["overrides"]["task"] = lines
        hydra["job"].update(override_dirname=dirname, id=f"{hydra['job']['name']}_{idx}", num=idx)
        hydra["runtime"]["output_dir"] = os.path.abspath(out_dir)
        if hydra["job_logging"].get("root") is not None:  # as Hydra's configure_log
            logging.config.dictConfig(_fill(hydra["job_logging"], {"${hydra.runtime.output_dir}": hydra["runtime"]["output_dir"],
                                                                   "${hydra.job.name}": hydra["job"]["name"]}))
        return PlainJob(cfg, Path(out_dir), Path(base.sweep_dir), lines, hydra_files(self.blocks, raw, hydra, lines))

    def _run_plain(self, job: PlainJob, overrides: list[str]) -> JobReturn:
        return self._returned(job.overrides, JobStatus.COMPLETED, self.task_function.run_plain(job))

    def _run_hydra(self, idx: int, overrides: list[str]) -> JobReturn:
        """One job the way Hydra's basic and joblib launchers run it."""
        from hydra.core.hydra_config import HydraConfig
        from hydra.core.utils import run_job

        cfg = self.hydra_context.config_loader.load_sweep_config(self.master, list(overrides))
        with open_dict(cfg):
            cfg.hydra.job.id = f"{cfg.hydra.job.name}_{idx}"
            cfg.hydra.job.num = idx
        HydraConfig.instance().set_config(cfg)
        ret = run_job(hydra_context=self.hydra_context, task_function=self.task_function, config=cfg,
                      job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")
        value = _safe_value(ret)
        out = self._returned(list(ret.overrides or overrides), ret.status, value)
        out.working_dir, out.task_name = ret.working_dir, ret.task_name
        return out

    def failed(self, idx: int, overrides: list[str], exc: BaseException) -> JobReturn:
        """A job whose config cannot be composed (or whose worker died): for a PlainTask, a
        failed run recorded in the folder Hydra would have given it (the sweep goes on); else
        Hydra's FAILED."""
        parsed = self.parse(overrides)
        lines = [o.input_line for o in parsed if not o.is_hydra_override()]
        h = self.master.hydra
        if self.why_not or str(OmegaConf.to_container(h.sweep, resolve=False)["subdir"]) != SUBDIR_OF_DIRNAME:
            return self._returned(lines, JobStatus.FAILED, _picklable(exc))
        od = h.job.config.override_dirname
        out_dir = Path(str(h.sweep.dir), override_dirname(parsed, list(od.exclude_keys), str(od.item_sep), str(od.kv_sep)))
        if isinstance(exc, (HydraException, OmegaConfBaseException)):
            exc = self.composer.explain(exc, lines)
        value = self.task_function.run_plain(PlainJob(None, out_dir, Path(str(h.sweep.dir)), lines, error=str(exc)))
        return self._returned(lines, JobStatus.COMPLETED, value)

    def _returned(self, overrides, status: JobStatus, value) -> JobReturn:
        ret = JobReturn(overrides=list(overrides), working_dir=os.getcwd(), task_name=str(self.master.hydra.job.name),
                        status=status)
        ret.return_value = value
        return ret


def _safe_value(ret: JobReturn) -> Any:
    """A JobReturn's value, or the exception of a failed job, picklable (to cross processes)."""
    if ret.status == JobStatus.COMPLETED:
        return ret.return_value
    try:
        ret.return_value  # raises the job's exception
    except Exception as exc:  # noqa: BLE001
        return _picklable(exc)
    return None


def _picklable(exc: BaseException) -> BaseException:
    try:
        pickle.dumps(exc)
        return exc
    except Exception:  # noqa: BLE001
        return RuntimeError(f"{type(exc).__name__}: {exc}\n{''.join(traceback.format_exception(exc))}")
