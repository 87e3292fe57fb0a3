"""The plain baseline for a sweep: what a user would write without Hydra's launchers.

    python benchmarks/plain_pool.py OUT_DIR [--sweep disturbance] [--processes 2] [overrides ...]

A ``multiprocessing.Pool`` maps ``wmr_exp.run(overrides, output_dir=...)`` over the sweep
file's jobs (the cartesian product of ``conf/sweep/NAME.yaml``'s ``hydra.sweeper.params``,
resolved and split by Hydra's override parser, each job with ``+sweep=NAME`` too, so that
whatever else the file sets is set here as well, and the extra overrides), one folder a run named like Hydra's (the params' ``key=value``
pairs, sorted, joined by commas). The runs are the sweep's own (same run ids). ``make bench``
times it against the same sweep through ``python -m wmr_exp`` in the same process run.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
from pathlib import Path

import wmr_exp

ROOT = Path(__file__).resolve().parent.parent


def sweep_jobs(name: str, extra: list[str]) -> list[list[str]]:
    """One override list a job: the sweep file's params (Hydra sweep syntax) x extra."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    from wmr_exp.experiment.compose import compose_config

    # the file's params with their interpolations (e.g. ${sweep.controllers}) resolved, once
    hcfg = compose_config([f"+sweep={name}"], return_hydra_config=True)
    params = OmegaConf.to_container(hcfg.hydra.sweeper.params, resolve=True)
    axes = []
    for ov in OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()]):
        values = list(ov.sweep_string_iterator()) if ov.is_sweep_override() else [ov.get_value_element_as_str()]
        axes.append([f"{ov.get_key_element()}={v}" for v in values])
    return [[*job, f"+sweep={name}", *extra] for job in itertools.product(*axes)]


def run_one(job_and_dir: tuple[list[str], str]) -> str:
    overrides, out = job_and_dir
    return wmr_exp.run(overrides, output_dir=out).status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--sweep", default="disturbance")
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    jobs = sweep_jobs(args.sweep, args.overrides)
    work = [(job, str(args.out / ",".join(sorted(o for o in job if not o.startswith("+sweep="))))) for job in jobs]
    with multiprocessing.Pool(args.processes) as pool:
        statuses = pool.map(run_one, work)
    print(f"{len(statuses)} runs: {statuses.count('ok')} ok, {statuses.count('diverged')} diverged")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
