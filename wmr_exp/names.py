"""Names every layer shares: the files a run and a sweep write, and the config keys that say
how to run rather than what a run computes. Defined here once; everything else imports them.
"""

from __future__ import annotations

# one run's folder (SPEC §7)
TIMESERIES = "timeseries.parquet"
METRICS = "metrics.json"          # written last: its presence marks the run complete
PROVENANCE = "provenance.json"
MCAP = "run.mcap"
LAYOUT = "foxglove_layout.json"
CONFIG = "config.yaml"            # the resolved config
ERROR = "error.txt"               # the traceback of a failed run
HYDRA_DIR = ".hydra"
RUN_LOCK = ".lock"                # held (flock) while a process computes or writes the run
TMP_SUFFIX = ".tmp"               # files being written end in this until they are renamed

# a sweep's folder
SUMMARY = "metrics.parquet"       # one row a run
REPORT_HTML = "report.html"
REPORT_PDF = "report.pdf"
JOURNAL = ".journal"            # one JSON line per finished job (progress, metrics.parquet rows), a file per process
MULTIRUN = "multirun.yaml"        # Hydra's

# tuning (wmr_exp.experiment.tune): a trial's record in its folder, the tuned presets' folder
# (on Hydra's search path as controller=tuned/NAME: conf/config.yaml, hydra.searchpath)
TRIAL = "trial.json"
TUNED_DIR = "outputs/tuned"
TUNING_DIR = "tuning"             # in a sweep's folder: the records of the tuned presets it ran

# config nodes that do not change what a run computes (not in its identity, its folder name or
# metrics.parquet's columns); Hydra's own node is one too
NON_RUN_NODES = ("sweep", "cache", "tune", "limits", "report")
NON_RUN_PREFIXES = ("hydra", "controllers", *NON_RUN_NODES)  # controllers=NAME only sets sweep.controllers


def is_non_run_key(key: str) -> bool:
    """Whether an override key (``+``/``~`` prefixes allowed) belongs to a non-run node."""
    key = key.lstrip("+~")
    return any(key == node or key.startswith(node + ".") or key.startswith(node + "/")
               for node in NON_RUN_PREFIXES)


def non_run_override_keys() -> list[str]:
    """Hydra's ``override_dirname.exclude_keys`` (conf/config.yaml reads it via a resolver)."""
    return ["sweep", "sweep.report", "sweep.name", "cache.force", "limits.run_memory_gb", "limits.max_jobs",
            "hydra.sweep.dir", "controllers", "report.reference", "report.claims", "report.verdict_runs"]


# config keys whose values name input files (an archive carries a copy of each)
INPUT_KEYS = ("trajectory.path",)
