"""wmr_exp's Hydra launchers: batches of jobs on local processes or on a Dask cluster.

``hydra/launcher=wmr_exp`` (the sweep files' default) runs batches on a pool of local
processes; ``hydra/launcher=dask`` on a ``distributed`` cluster (a local one, an existing
scheduler, or Slurm/PBS/SGE through dask-jobqueue; ``pip install 'wmr_exp[dask]'``). Both run
each batch with :func:`._batching.run_batch` (one composition by Hydra per combination of
group choices, each job set up as Hydra would); see that module.
"""

import logging
import multiprocessing
import os
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, List, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.plugins.launcher import Launcher

log = logging.getLogger(__name__)


@dataclass
class WmrExpLauncherConf:
    _target_: str = "hydra_plugins.wmr_exp_launcher.launcher.WmrExpLauncher"
    n_jobs: int = -1                   # worker processes; -1: one a CPU; 1: in this process
    batch_size: Any = "auto"           # jobs a batch; auto: about 4 batches a worker, at most 64
    start_method: Optional[str] = None  # fork (default where it exists), forkserver or spawn


@dataclass
class DaskLauncherConf:
    _target_: str = "hydra_plugins.wmr_exp_launcher.launcher.DaskLauncher"
    address: Optional[str] = None      # a running scheduler (tcp://host:8786); else `cluster`
    # a cluster to start, e.g. {_target_: dask_jobqueue.SLURMCluster, cores: 1, memory: 2GB, ...};
    # null: distributed.LocalCluster(n_workers, threads_per_worker=1)
    cluster: Optional[Any] = None
    n_workers: int = 2                 # workers to start (LocalCluster) or to scale a cluster to
    batch_size: Any = "auto"


ConfigStore.instance().store(group="hydra/launcher", name="wmr_exp", node=WmrExpLauncherConf, provider="wmr_exp")
ConfigStore.instance().store(group="hydra/launcher", name="dask", node=DaskLauncherConf, provider="wmr_exp")


class _BatchLauncher(Launcher):
    """What both launchers share: Hydra's set-up and the batching."""

    def __init__(self, batch_size: Any = "auto") -> None:
        self.batch_size = batch_size
        self.config = self.task_function = self.hydra_context = None

    def setup(self, *, hydra_context, task_function, config) -> None:
        self.hydra_context, self.task_function, self.config = hydra_context, task_function, config

    def _start(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int, workers: int, forked: bool):
        from hydra.core.utils import configure_log, setup_globals

        from ._batching import make_spec, plan_batches

        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        spec = make_spec(self.hydra_context, self.task_function, self.config, forked=forked)
        batches = plan_batches(spec, job_overrides, initial_job_idx, self.batch_size, workers)
        log.info(f"{type(self).__name__}: {len(job_overrides)} jobs in {len(batches)} batches on {workers} "
                 f"workers{'' if not spec.why_not_fast else ' (each job composed by Hydra: ' + spec.why_not_fast + ')'}"
                 f", sweep output dir: {self.config.hydra.sweep.dir}")
        return spec, batches


# --------------------------------------------------------------------------- local processes
class WmrExpLauncher(_BatchLauncher):
    """Batches of jobs on a pool of local worker processes (see the module docstring).

    A worker that dies (a crash, the OOM killer) loses no other job: the unfinished jobs
    are run again one a batch, and a job that takes a fresh worker down on its own is
    recorded as failed."""

    def __init__(self, n_jobs: int = -1, batch_size: Any = "auto", start_method: Optional[str] = None) -> None:
        super().__init__(batch_size)
        self.n_jobs, self.start_method = n_jobs, start_method

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int):
        from ._batching import job_returns, run_batch

        workers = self.n_jobs if self.n_jobs and self.n_jobs > 0 else (os.cpu_count() or 1)
        method = self.start_method or ("fork" if "fork" in multiprocessing.get_all_start_methods()
                                       and sys.platform != "darwin" else "spawn")
        spec, batches = self._start(job_overrides, initial_job_idx, workers, forked=method == "fork")
        if workers == 1:  # in this process, as Hydra's basic launcher; its logging restored after
            from hydra.core.utils import configure_log

            outcomes = [o for step, jobs in batches for o in run_batch(spec, step, jobs)]
            configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        else:
            outcomes = self._pool(spec, batches, workers, multiprocessing.get_context(method))
        return job_returns(outcomes)

    def _pool(self, spec, batches, workers: int, ctx) -> List[Any]:
        outcomes, left = [], list(batches)
        rounds = 0
        while left:
            rounds += 1
            n = min(workers, len(left)) if rounds < 3 else 1
            done, broken = self._round(spec, left, n, ctx)
            outcomes += done
            finished = {o.idx for o in done}
            rest = [(step, [j for j in jobs if j[0] not in finished]) for step, jobs in left]
            rest = [(step, [j]) for step, jobs in rest for j in jobs]  # one job a batch from here
            if broken and rounds >= 3 and rest:
                outcomes.append(self._worker_died(spec, *rest[0]))
                rest = rest[1:]
            left = rest if broken else []
        return outcomes

    def _round(self, spec, batches, workers: int, ctx):
        """Run ``batches``; return (the outcomes of the batches that finished, whether the pool broke)."""
        from ._batching import pool_init, pool_run

        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=pool_init,
                                   initargs=(spec, ctx.get_start_method() == "fork"))
        futures = []
        try:
            futures = [pool.submit(pool_run, step, jobs) for step, jobs in batches]
            pending, broken = set(futures), False
            while pending and not broken:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                broken = any(isinstance(f.exception(), BrokenProcessPool) for f in finished)
        except BaseException:  # Ctrl-C, SIGTERM: the workers stop now, not after their batches
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                proc.kill()  # SIGKILL: a worker may ignore SIGTERM; run files are written atomically
            raise
        pool.shutdown(wait=True, cancel_futures=True)
        done = [o for f in futures if f.done() and not f.cancelled() and f.exception() is None for o in f.result()]
        other = next((f.exception() for f in futures if f.done() and not f.cancelled() and f.exception() is not None
                      and not isinstance(f.exception(), BrokenProcessPool)), None)
        if other is not None:
            raise other
        return done, broken

    @staticmethod
    def _worker_died(spec, step, jobs, exc: Optional[BaseException] = None):
        """Record the job of a single-job batch that took its worker down as a failed run."""
        from hydra.core.override_parser.overrides_parser import OverridesParser

        from ._batching import composition_failed

        idx, overrides = jobs[0]
        why = "the worker process running this job died (a crash or the out-of-memory killer)"
        if exc is not None:
            why += f": {type(exc).__name__}: {exc}"
        log.error(f"job #{idx} ({' '.join(overrides)}): {why}; recorded as failed")
        parsed = OverridesParser.create().parse_overrides(list(overrides))
        return composition_failed(spec, idx, parsed, RuntimeError(why))


# --------------------------------------------------------------------------- Dask
class DaskLauncher(_BatchLauncher):
    """Batches of jobs on a Dask ``distributed`` cluster (see the module docstring).

    The run folders and the sweep journal are written by the workers: on a cluster the
    sweep folder must be on a file system they share with the launching process."""

    def __init__(self, address: Optional[str] = None, cluster: Optional[Any] = None, n_workers: int = 2,
                 batch_size: Any = "auto") -> None:
        super().__init__(batch_size)
        self.address, self.cluster, self.n_workers = address, cluster, n_workers

    def _client(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ImportError("hydra/launcher=dask needs Dask: pip install 'wmr_exp[dask]'") from None
        for name in ("distributed", "dask_jobqueue", "tornado"):  # their INFO lines drown the progress
            logging.getLogger(name).setLevel(logging.WARNING)
        if self.address:
            return Client(self.address), None
        if self.cluster:
            from hydra.utils import instantiate

            cluster = instantiate(self.cluster)
            cluster.scale(self.n_workers)
        else:
            cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        return Client(cluster), cluster

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int):
        from distributed import as_completed

        from ._batching import job_returns, run_batch

        client, cluster = self._client()
        try:
            workers = max(1, len(client.scheduler_info().get("workers", {})) or self.n_workers)
            spec, batches = self._start(job_overrides, initial_job_idx, workers, forked=False)
            shared = client.scatter(spec, broadcast=True)
            futures = {client.submit(run_batch, shared, step, jobs, pure=False): (step, jobs) for step, jobs in batches}
            outcomes = []
            queue = as_completed(list(futures))
            for f in queue:
                step, jobs = futures.pop(f)
                try:
                    outcomes += f.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: its workers kept dying
                    if len(jobs) > 1:  # again one job a batch, to find the one that kills workers
                        for job in jobs:
                            g = client.submit(run_batch, shared, step, [job], pure=False)
                            futures[g] = (step, [job])
                            queue.add(g)
                    else:
                        outcomes.append(WmrExpLauncher._worker_died(spec, step, jobs, exc))
                f.release()
            return job_returns(outcomes)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
