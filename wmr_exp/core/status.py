"""A run's status (SPEC §6) and what its record says about its scenario (light: no numerics)."""

OK, LOST, DIVERGED, FAILED = "ok", "lost", "diverged", "failed"
#: Every status, in the order summaries list them.
STATUSES = (OK, LOST, DIVERGED, FAILED)
#: Runs that simulated to their end or to the sample that diverged: complete, reusable.
FINISHED = (OK, LOST, DIVERGED)
#: Runs that reached the end of their horizon: their metrics are numbers.
COMPLETE = (OK, LOST)

#: What a run records about its scenario besides its metrics (SimResult.info), with the dtype
#: of its column in metrics.parquet: whether a seed changes the run, the earliest disturbance
#: onset (s), the applied disturbance's peak as a share of the control authority.
INFO_KEYS = {"stochastic": "boolean", "t_onset": "float64", "dist_frac": "float64"}
