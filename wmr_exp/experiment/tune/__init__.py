"""Tuning every controller with the same protocol (``python -m wmr_exp +tune=NAME``).

- :mod:`.space`: the search space, read from the loops' parameter dataclasses
  (``num(..., search=(low, high, scale))``), of the loops ``tune.parts`` names;
- :mod:`.protocol`: the validated ``tune`` config node (budget, sampler seed, training set,
  objective);
- :mod:`.objective`: the objective of one run and of a trial, from the run's metrics;
- :mod:`.trial`: one Optuna trial = one job of the study's multirun, which runs the training
  scenarios x seeds, each as its own run folder below the trial's folder (cached by run id);
- :mod:`.study`: ``+tune=NAME`` for any preset, and the study's check before it starts;
- :mod:`.preset`: after the study, the best gains as a preset (``outputs/tuned/NAME.yaml``)
  with the trial history, objective, budget, seeds and code version beside it.

The study itself is ``hydra_plugins/wmr_exp_tuner`` (Optuna, ask and tell, a journal file).
"""
