"""Hydra's basic sweeper, without composing every job a second time when wmr_exp has
already checked the jobs.

Hydra's ``BasicSweeper`` composes every job of a batch to catch a bad override before the
launch, and the launcher then composes each job again: two full compositions per run, each
several times the cost of a 20 s simulation. ``python -m wmr_exp`` validates the jobs before
Hydra starts (:func:`wmr_exp.cli.prevalidate`: every job of a sweep of up to 64, else every
value of every axis; types, ranges and options, stricter than Hydra's check), so this
sweeper skips Hydra's check inside that command. Anywhere else it is ``BasicSweeper``.
"""

from dataclasses import dataclass
from typing import Any, Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.config_store import ConfigStore


@dataclass
class WmrExpSweeperConf:
    _target_: str = "hydra_plugins.wmr_exp_sweeper.sweeper.WmrExpSweeper"
    max_batch_size: Optional[int] = None
    params: Optional[Any] = None


ConfigStore.instance().store(group="hydra/sweeper", name="wmr_exp", node=WmrExpSweeperConf, provider="wmr_exp")


class WmrExpSweeper(BasicSweeper):
    """``BasicSweeper`` that trusts wmr_exp's up-front validation (see the module docstring)."""

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        from wmr_exp import cli

        if not cli.PREVALIDATED:
            super().validate_batch_is_legal(batch)
