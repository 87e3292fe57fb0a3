"""Tuning every controller with the same protocol (``python -m wmr_exp +tune=NAME``).

- :mod:`.space`: the search space, read from the loops' parameter dataclasses
  (``num(..., search=(low, high, scale))``), as Hydra's Optuna sweeper wants it;
- :mod:`.protocol`: the validated ``tune`` config node (budget, sampler seed, training set,
  objective);
- :mod:`.objective`: the objective of one run and of a trial, from the run's metrics;
- :mod:`.trial`: one Optuna trial = one Hydra job that runs the training scenarios x seeds,
  each as its own run folder below the trial's folder (cached by run id);
- :mod:`.preset`: after the study, the best gains as a preset (``outputs/tuned/NAME.yaml``)
  with the trial history, objective, budget, seeds and code version beside it.
"""
