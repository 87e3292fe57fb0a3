"""The Dask launcher (``hydra/launcher=dask``) on a real local cluster: a sweep through
``distributed.LocalCluster`` worker processes, every run folder checked. Needs the ``dask``
extra (``pip install 'wmr_exp[dask]'``, which ``make test`` installs)."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import yaml

pytest.importorskip("distributed", reason="needs the dask extra: pip install 'wmr_exp[dask]'")

from sweep_util import cli, metrics_files, read_json  # noqa: E402


@pytest.mark.slow
def test_a_sweep_on_a_local_dask_cluster_writes_every_run(tmp_path):
    d = tmp_path / "s"
    jobs = {f"controller={c},disturbance={x},seed={s},sim.duration=1"
            for c in ("paper", "kanayama_only") for x in ("none", "step") for s in (0, 1)}
    proc = cli("-m", "controller=paper,kanayama_only", "disturbance=none,step", "seed=0,1", "sim.duration=1",
               f"hydra.sweep.dir={d}", "hydra/launcher=dask", "hydra.launcher.n_workers=2", "sweep.report=false",
               check=True, timeout=600)
    assert set(metrics_files(d)) == jobs
    for run in jobs:
        rd = d / run
        rec = read_json(rd / "metrics.json")
        assert rec["status"] == "ok" and rec["run_id"] == read_json(rd / "provenance.json")["run_id"]
        assert len(pd.read_parquet(rd / "timeseries.parquet")) == 1000
        assert (rd / "run.mcap").stat().st_size > 0
        overrides = yaml.safe_load((rd / ".hydra" / "overrides.yaml").read_text())
        assert ",".join(sorted(o for o in overrides if not o.startswith("sweep."))) == run
        hydra = yaml.safe_load((rd / ".hydra" / "hydra.yaml").read_text())["hydra"]
        assert hydra["runtime"]["output_dir"] == str(rd.resolve()) and hydra["job"]["override_dirname"] == run
        assert yaml.safe_load((rd / ".hydra" / "config.yaml").read_text())["seed"] == int(run.split("seed=")[1][0])
    df = pd.read_parquet(d / "metrics.parquet")
    assert len(df) == 8 and set(df["status"]) == {"ok"} and set(df["run_dir"]) == jobs
    # progress counted every run once, from the workers' journal lines
    lines = [ln for ln in proc.stderr.splitlines() if "] [" in ln and "/8]" in ln]
    assert [ln.split("] [")[1].split("]")[0] for ln in lines] == [f"{i}/8" for i in range(1, 9)]
    journal = [json.loads(ln) for p in (d / ".journal").glob("*.jsonl") for ln in p.read_text().splitlines()]
    assert {e["run"] for e in journal} == jobs
    # re-running reuses all of them
    again = cli("-m", "controller=paper,kanayama_only", "disturbance=none,step", "seed=0,1", "sim.duration=1",
                f"hydra.sweep.dir={d}", "hydra/launcher=dask", "sweep.report=false", check=True, timeout=600)
    assert "8 reused" in again.stdout


def test_the_slurm_recipe_renders_a_slurm_job(tmp_path):
    """conf/hydra/launcher/dask_slurm.yaml builds a dask-jobqueue SLURMCluster (not submitted)."""
    pytest.importorskip("dask_jobqueue", reason="needs the dask extra: pip install 'wmr_exp[dask]'")
    from hydra.utils import instantiate

    from wmr_exp.experiment.compose import compose_config

    cfg = compose_config(["hydra/launcher=dask_slurm", "hydra.launcher.cluster.queue=short",
                          "hydra.launcher.cluster.account=lab"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("DaskLauncher") and cfg.hydra.launcher.n_workers == 16
    cluster = instantiate(cfg.hydra.launcher.cluster, scheduler_options={"dashboard_address": None})
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in ("#SBATCH -p short", "#SBATCH -A lab", "#SBATCH -n 1", "#SBATCH -t 01:00:00"):
        assert line in script, script
    assert "--nthreads 1" in script or "--nworkers 1" in script
