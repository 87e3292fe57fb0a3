"""wmr_exp's Hydra launchers: batches of jobs on local processes or on a Dask cluster.

``hydra/launcher=wmr_exp`` (the sweep files' default) runs batches on a pool of local
processes; ``hydra/launcher=dask`` on a ``distributed`` cluster (a local one, an existing
scheduler, or Slurm/PBS/SGE through dask-jobqueue; ``pip install 'wmr_exp[dask]'``). Both run
each batch with :meth:`wmr_exp.experiment.launch.Launch.run_batch` (one composition by Hydra
per combination of group choices, each job set up as Hydra would); see that module.
"""

import logging
import multiprocessing
import os
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.core.utils import configure_log, setup_globals
from hydra.plugins.launcher import Launcher

log = logging.getLogger(__name__)
WORKER_DIED = "the worker process running this job died (a crash or the out-of-memory killer)"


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
    """What both launchers share: Hydra's set-up and the batches."""

    def __init__(self, batch_size: Any = "auto") -> None:
        self.batch_size = batch_size
        self.config = self.task_function = self.hydra_context = None

    def setup(self, *, hydra_context, task_function, config) -> None:
        self.hydra_context, self.task_function, self.config = hydra_context, task_function, config

    def _start(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int, workers: int):
        from wmr_exp.experiment.launch import Launch

        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        launch = Launch(self.hydra_context, self.task_function, self.config)
        batches = launch.batches(job_overrides, initial_job_idx, self.batch_size, workers)
        log.info(f"{type(self).__name__}: {len(job_overrides)} jobs in {len(batches)} batches on {workers} workers"
                 f"{' (each job the way of Hydra: ' + launch.why_not + ')' if launch.why_not else ''}"
                 f", sweep output dir: {self.config.hydra.sweep.dir}")
        return launch, batches


def _in_order(returns: list, jobs: Sequence) -> list:
    """One JobReturn a job, in job order."""
    by_idx = dict(returns)
    return [by_idx[i] for i, _ in jobs]


# --------------------------------------------------------------------------- local processes
_LAUNCH = None  # the launch this worker process serves (set by _worker_init, in the worker only)


def _worker_init(launch, forked: bool) -> None:
    """A local pool worker's start: it ends with the launching process (even a SIGKILLed one),
    takes fresh standard streams after a fork (the launching process's progress thread may
    hold theirs mid-write) and keeps the launch it serves."""
    from wmr_exp.experiment.lifecycle import die_with_parent

    global _LAUNCH
    die_with_parent()
    if forked:
        sys.stdout = open(1, "w", buffering=1, closefd=False)
        sys.stderr = open(2, "w", buffering=1, closefd=False)
    _LAUNCH = launch


def _worker_batch(choices, jobs) -> list:
    return list(zip((i for i, _ in jobs), _LAUNCH.run_batch(choices, jobs)))


class WmrExpLauncher(_BatchLauncher):
    """Batches of jobs on a pool of local worker processes (see the module docstring).

    A worker that dies (a crash, the OOM killer) loses no other job: the unfinished jobs run
    again one a batch, and a job that takes a fresh worker down on its own is recorded as failed."""

    def __init__(self, n_jobs: int = -1, batch_size: Any = "auto", start_method: Optional[str] = None) -> None:
        super().__init__(batch_size)
        self.n_jobs, self.start_method = n_jobs, start_method

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int):
        workers = self.n_jobs if self.n_jobs and self.n_jobs > 0 else (os.cpu_count() or 1)
        method = self.start_method or ("fork" if "fork" in multiprocessing.get_all_start_methods()
                                       and sys.platform != "darwin" else "spawn")
        launch, batches = self._start(job_overrides, initial_job_idx, workers)
        jobs = [j for _, b in batches for j in b]
        if workers == 1:  # in this process, as Hydra's basic launcher; its logging restored after
            done = [r for choices, b in batches for r in zip((i for i, _ in b), launch.run_batch(choices, b))]
            configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        else:
            done = self.pool(launch, batches, workers, multiprocessing.get_context(method))
        return _in_order(done, sorted(jobs))

    def pool(self, launch, batches, workers: int, ctx) -> list:
        """Run ``batches`` on ``workers`` processes; (index, JobReturn) of every job. After a
        worker died, what is left runs again one job a batch, on one worker from the third round."""
        done, left, rounds = [], list(batches), 0
        while left:
            rounds += 1
            finished, broken = self._round(launch, left, min(workers, len(left)) if rounds < 3 else 1, ctx)
            done += finished
            ran = {i for i, _ in finished}
            rest = [(c, [j]) for c, jobs in left for j in jobs if j[0] not in ran]
            if broken and rounds >= 3 and rest:
                (_, [(idx, overrides)]), rest = rest[0], rest[1:]
                log.error(f"job #{idx} ({' '.join(overrides)}): {WORKER_DIED}; recorded as failed")
                done.append((idx, launch.failed(idx, overrides, RuntimeError(WORKER_DIED))))
            left = rest if broken else []
        return done

    @staticmethod
    def _round(launch, batches, workers: int, ctx) -> tuple[list, bool]:
        """Run ``batches``; (the results of the batches that finished, whether the pool broke)."""
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                   initargs=(launch, ctx.get_start_method() == "fork"))
        futures = []
        try:
            futures = [pool.submit(_worker_batch, choices, jobs) for choices, jobs in batches]
            pending, broken = set(futures), False
            while pending and not broken:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                broken = any(isinstance(f.exception(), BrokenProcessPool) for f in finished)
        except BaseException:  # Ctrl-C, SIGTERM: the workers stop now, not after their batches
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in multiprocessing.active_children():  # the pool's workers
                proc.kill()  # SIGKILL: a worker may ignore SIGTERM; run files are written atomically
            raise
        pool.shutdown(wait=True, cancel_futures=True)
        ok = [f for f in futures if f.done() and not f.cancelled()]
        other = next((f.exception() for f in ok if f.exception() is not None
                      and not isinstance(f.exception(), BrokenProcessPool)), None)
        if other is not None:
            raise other
        return [r for f in ok if f.exception() is None for r in f.result()], broken


# --------------------------------------------------------------------------- Dask
def _dask_batch(launch, choices, jobs) -> list:
    return list(zip((i for i, _ in jobs), launch.run_batch(choices, jobs)))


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

        client, cluster = self._client()
        try:
            workers = max(1, len(client.scheduler_info().get("workers", {})) or self.n_workers)
            launch, batches = self._start(job_overrides, initial_job_idx, workers)
            shared = client.scatter(launch, broadcast=True)
            futures = {client.submit(_dask_batch, shared, c, b, pure=False): (c, b) for c, b in batches}
            done, queue = [], as_completed(list(futures))
            for f in queue:
                choices, jobs = futures.pop(f)
                try:
                    done += f.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: its workers kept dying
                    if len(jobs) > 1:  # again one job a batch, to find the one that kills workers
                        for job in jobs:
                            g = client.submit(_dask_batch, shared, choices, [job], pure=False)
                            futures[g] = (choices, [job])
                            queue.add(g)
                    else:
                        idx, overrides = jobs[0]
                        log.error(f"job #{idx} ({' '.join(overrides)}): {exc}; recorded as failed")
                        done.append((idx, launch.failed(idx, overrides, RuntimeError(f"{WORKER_DIED}: {exc}"))))
                f.release()
            return _in_order(done, sorted(j for _, b in batches for j in b))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
