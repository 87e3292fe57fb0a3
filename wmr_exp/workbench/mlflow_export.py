"""A sweep in MLflow's tracking store and UI (``wmr-exp export mlflow SWEEP``; extra ``[mlflow]``).

One MLflow run per run folder, each a child of one parent run for the sweep, in the experiment
named after the sweep (made if missing):

* params: the run's resolved config, flattened (``plant.m``, ``controller.inner.beta1``, ...);
* metrics: the run's metrics from ``metrics.parquet`` (SPEC §6.1, SI units; NaN, "not
  applicable", is left out; ``inf``, "never", is logged as MLflow stores it);
* tags: ``status``, ``controller``, ``scenario``, ``run_id``, ``seed``, and ``wmr.run_folder``,
  the run folder's ``file:`` URI: its series and MCAP stay there, not copied. Its small records
  (``config.yaml``, ``metrics.json``, ``provenance.json``, read bounded) are logged as artifacts.

Only MLflow's public client (``mlflow.MlflowClient``) is used. Exporting a sweep again (same
folder, same experiment) adds to its parent run only the run folders not exported yet: a run
already there (its ``run_id`` under that parent, finished) is not written twice, one an
interrupted export left running is written again. MLflow 3 refuses a ``file:`` store unless ``MLFLOW_ALLOW_FILE_STORE=true``; a database
(``sqlite:///mlflow.db``) or a tracking server needs nothing more.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from ..names import CONFIG, METRICS, PROVENANCE
from ..untrusted import MiB, Unsafe, read_run_file
from .compare import flatten
from .sweep import Sweep, load_sweep

PARENT_TAG = "mlflow.parentRunId"   # MLflow's tag of a nested run's parent
MAX_PARAMS = 100                    # params in one log_batch call (MLflow's limit)
MAX_VALUE = 6000                    # characters of a param value (MLflow's limit)


def _params(cfg: dict) -> list:
    from mlflow.entities import Param

    return [Param(k[:250], v[:MAX_VALUE]) for k, v in sorted(flatten(cfg).items()) if k]


def _artifacts(client, run_id: str, sweep: Sweep, run_dir: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name in (CONFIG, METRICS, PROVENANCE):
            try:
                (Path(tmp) / name).write_bytes(read_run_file(sweep.root, run_dir, name, 4 * MiB))
            except Unsafe:
                continue
        client.log_artifacts(run_id, tmp)


def export_mlflow(sweep, tracking_uri: str | None = None, experiment: str | None = None) -> dict:
    """Export a sweep's runs to MLflow.

    Parameters
    ----------
    sweep : path-like or Sweep
        The sweep folder (or a loaded :class:`~.sweep.Sweep`).
    tracking_uri : str, optional
        Where to write (``file:/...``, ``sqlite:///...``, ``http://...``); MLflow's default
        (``MLFLOW_TRACKING_URI``) when None.
    experiment : str, optional
        The experiment's name; the sweep's name by default.

    Returns
    -------
    dict
        ``experiment``, ``experiment_id``, ``parent_run_id``, ``run_ids`` (one per row of
        ``sweep.metrics``, in its order), ``runs`` (their number), ``tracking_uri``.
    """
    from mlflow import MlflowClient
    from mlflow.entities import Metric, RunTag

    s = sweep if isinstance(sweep, Sweep) else load_sweep(sweep)
    client = MlflowClient(tracking_uri=tracking_uri)
    name = experiment or s.name
    found = client.get_experiment_by_name(name)
    exp_id = found.experiment_id if found else client.create_experiment(name)
    root = Path(s.root).resolve()
    pid = _parent(client, exp_id, root.as_uri())
    if pid is None:
        pid = client.create_run(exp_id, run_name=s.name, tags={
            "wmr.kind": "sweep", "wmr.sweep_folder": root.as_uri()}).info.run_id
    client.log_batch(pid, tags=[RunTag("wmr.controllers", ", ".join(s.controllers)),
                                RunTag("wmr.scenarios", ", ".join(s.scenarios)[:MAX_VALUE]),
                                RunTag("wmr.runs", str(len(s)))])
    done = _children(client, exp_id, pid)
    run_ids, reused = [], 0
    for run in s.runs():
        if run.run_id in done:
            run_ids.append(done[run.run_id])
            reused += 1
            continue
        tags = {PARENT_TAG: pid, "status": run.status, "controller": run.controller, "scenario": run.scenario,
                "run_id": run.run_id, "seed": "" if run.seed is None else str(run.seed),
                "wmr.run_folder": (root / run.run_dir).as_uri()}
        child = client.create_run(exp_id, run_name=run.run_dir[:250], tags=tags)
        rid = child.info.run_id
        metrics = [Metric(k, v, 0, 0) for k, v in run.metrics.items() if not math.isnan(v)]
        params = _params(run.config())
        client.log_batch(rid, metrics=metrics, params=params[:MAX_PARAMS])
        for i in range(MAX_PARAMS, len(params), MAX_PARAMS):
            client.log_batch(rid, params=params[i:i + MAX_PARAMS])
        _artifacts(client, rid, s, run.run_dir)
        client.set_terminated(rid, "FAILED" if run.status == "failed" else "FINISHED")
        run_ids.append(rid)
    client.log_batch(pid, tags=[RunTag("wmr.status", ", ".join(f"{k}={v}" for k, v in s.status_counts.items()))])
    client.set_terminated(pid, "FINISHED")
    return {"experiment": name, "experiment_id": exp_id, "parent_run_id": pid, "run_ids": run_ids,
            "runs": len(run_ids), "reused": reused, "tracking_uri": client.tracking_uri}


def _search(client, exp_id: str, filter_string: str):
    """Every run matching ``filter_string`` (all pages)."""
    token = None
    while True:
        page = client.search_runs([exp_id], filter_string=filter_string, max_results=1000, page_token=token)
        yield from page
        token = page.token
        if not token:
            return


def _parent(client, exp_id: str, folder_uri: str) -> str | None:
    """The parent run of an earlier export of this sweep folder, if any (the oldest)."""
    found = [r for r in _search(client, exp_id, "tags.`wmr.kind` = 'sweep'")
             if r.data.tags.get("wmr.sweep_folder") == folder_uri]
    return min(found, key=lambda r: r.info.start_time).info.run_id if found else None


def _children(client, exp_id: str, pid: str) -> dict[str, str]:
    """run_id tag -> MLflow run id of the finished children of ``pid``; unfinished ones (an interrupted
    export) are deleted, to be written again."""
    out = {}
    for r in _search(client, exp_id, f"tags.`{PARENT_TAG}` = '{pid}'"):
        if r.info.status in ("FINISHED", "FAILED") and "run_id" in r.data.tags:
            out[r.data.tags["run_id"]] = r.info.run_id
        else:
            client.delete_run(r.info.run_id)
    return out
