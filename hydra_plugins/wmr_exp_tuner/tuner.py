"""wmr_exp's tuning sweeper (``hydra/sweeper=wmr_exp_tune``): an Optuna study, ask and tell.

A study of ``n_trials`` trials, ``n_jobs`` asked at once: each asked trial is one job of
Hydra's launcher (wmr_exp's, so the batch runs in parallel worker processes) with its
sampled gains as overrides and ``tune.trial=N``; the job runs the protocol's training runs
(``wmr_exp.experiment.tune.trial``) and returns the objective, which is told to the study.
The study lives in an Optuna ``JournalStorage`` file in the study folder (``study.log``): an
interrupted study resumes from Optuna's own record (the trials it left running are failed
and asked again with the same gains), and ``optuna-dashboard`` opens the file. Optuna is
imported only when a study runs (``pip install 'wmr_exp[tune]'``).
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from hydra.plugins.sweeper import Sweeper

STORAGE = "study.log"


@dataclass
class TunerConf:
    _target_: str = "hydra_plugins.wmr_exp_tuner.tuner.Tuner"
    study_name: str = "study"
    n_trials: int = 100
    n_jobs: int = 2                  # trials asked and launched at once
    seed: int = 0                    # the TPE sampler's seed
    storage: str = STORAGE           # the journal file, in hydra.sweep.dir
    params: Optional[Any] = None     # a study has no grid: the sampler proposes the gains


ConfigStore.instance().store(group="hydra/sweeper", name="wmr_exp_tune", node=TunerConf, provider="wmr_exp")


def open_study(path: Path, name: str, seed: int):
    """The study ``name`` in the journal file ``path`` (made if new), minimising, seeded TPE."""
    try:
        import optuna
    except ImportError:
        raise ImportError("tuning needs Optuna: pip install 'wmr_exp[tune]'") from None
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(path)))
    return optuna.create_study(study_name=name, storage=storage, sampler=optuna.samplers.TPESampler(seed=seed),
                               direction="minimize", load_if_exists=True)


class Tuner(Sweeper):
    """An Optuna study on Hydra's Sweeper interface (see the module docstring)."""

    def __init__(self, study_name: str = "study", n_trials: int = 100, n_jobs: int = 2, seed: int = 0,
                 storage: str = STORAGE, params: Optional[Any] = None) -> None:
        super().__init__()
        self.study_name, self.n_trials, self.n_jobs, self.seed, self.storage = study_name, n_trials, n_jobs, seed, storage
        self.hydra_context = self.config = self.launcher = None

    def setup(self, *, hydra_context, task_function, config) -> None:
        from hydra.core.plugins import Plugins

        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    def sweep(self, arguments: List[str]) -> Any:
        from omegaconf import OmegaConf
        from optuna.distributions import FloatDistribution
        from optuna.trial import TrialState

        from wmr_exp.experiment.tune.space import search_space
        from wmr_exp.names import MULTIRUN

        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / MULTIRUN)
        cfg = {k: OmegaConf.to_container(self.config[k], resolve=True) for k in ("controller", "tune")}
        space = {k: FloatDistribution(g.low, g.high, log=g.scale == "log") for k, g in search_space(cfg).items()}
        study = open_study(sweep_dir / self.storage, self.study_name, self.seed)
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
            if t.state == TrialState.RUNNING:  # left by an interrupted run: asked again, same gains
                study.enqueue_trial(t.params, skip_if_exists=False)
                study.tell(t.number, state=TrialState.FAIL)
        returns = []
        while True:
            done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
            if done >= self.n_trials:
                return returns
            batch = [study.ask(space) for _ in range(min(self.n_jobs, self.n_trials - done))]
            jobs = [[*arguments, *(f"{k}={v!r}" for k, v in t.params.items()), f"tune.trial={t.number}"] for t in batch]
            results = self.launcher.launch(jobs, initial_job_idx=batch[0].number)
            for t, r in zip(batch, results):
                try:
                    study.tell(t, float(r.return_value))
                except BaseException:
                    study.tell(t, state=TrialState.FAIL)
                    raise
            returns.append(results)
