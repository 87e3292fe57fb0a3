"""wmr_exp's sweeper: the basic sweeper's grid, checked without composing every job twice.

The grid is Hydra's ``BasicSweeper``'s (``hydra.sweeper.params`` then the command line, the
cartesian product, batches of ``max_batch_size``). Why not that sweeper itself: before each
launch it composes every job of the batch with ``load_sweep_config`` (~0.1 s a job for conf/:
70 s for the 686 jobs of the default sweep, on top of the launch). This one checks a batch
with :func:`wmr_exp.experiment.sweep.plan.check_jobs` (each job of a batch of up to 64, else
every value of every axis; types, ranges and options, stricter than Hydra's check), one
composition per combination of group choices, shared with ``python -m wmr_exp``'s own check.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from hydra.plugins.sweeper import Sweeper


@dataclass
class WmrExpSweeperConf:
    _target_: str = "hydra_plugins.wmr_exp_sweeper.sweeper.WmrExpSweeper"
    max_batch_size: Optional[int] = None
    params: Optional[Any] = None


ConfigStore.instance().store(group="hydra/sweeper", name="wmr_exp", node=WmrExpSweeperConf, provider="wmr_exp")


class WmrExpSweeper(Sweeper):
    """The basic sweeper's grid, checked by wmr_exp (see the module docstring)."""

    def __init__(self, max_batch_size: Optional[int] = None, params: Optional[dict] = None) -> None:
        super().__init__()
        self.max_batch_size, self.params = max_batch_size, dict(params or {})
        self.hydra_context = self.config = self.launcher = None

    def setup(self, *, hydra_context, task_function, config) -> None:
        from hydra.core.plugins import Plugins

        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    def batches(self, arguments: List[str]) -> List[List[List[str]]]:
        """Every job's overrides, in batches of ``max_batch_size`` (all in one when None)."""
        from wmr_exp.experiment.compose import Parser
        from wmr_exp.experiment.sweep.plan import expand

        jobs = expand(self.params, arguments, Parser(self.hydra_context.config_loader))
        size = self.max_batch_size if self.max_batch_size not in (None, -1) else max(1, len(jobs))
        return [jobs[i:i + size] for i in range(0, len(jobs), size)]

    def validate_batch_is_legal(self, batch) -> None:
        from wmr_exp.experiment.sweep.plan import check_jobs, validation_jobs

        check_jobs(validation_jobs([list(job) for job in batch]), tolerate_interpolation=True)

    def sweep(self, arguments: List[str]) -> Any:
        from omegaconf import OmegaConf

        from wmr_exp.names import MULTIRUN

        batches = self.batches(arguments)
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / MULTIRUN)
        returns, first = [], 0
        for batch in batches:
            self.validate_batch_is_legal(batch)
            results = self.launcher.launch(batch, initial_job_idx=first)
            for r in results:
                _ = r.return_value  # as Hydra's sweepers do: a job that raised raises here
            first += len(batch)
            returns.append(results)
        return returns
