"""``python -m wmr_exp.pipeline NAME``: regenerate a study end to end from ``pipelines/NAME.yaml``.

A pipeline file names its sweeps (with overrides), its reports and its archive::

    name: paper
    steps:
      - sweep: paper                 # python -m wmr_exp +sweep=paper [overrides] hydra.sweep.dir=OUT/sweeps/paper
        overrides: []                # optional; `name: ID` puts it in OUT/sweeps/ID instead
      - sweep: disturbance
        grids: [[], [trajectory=line]]  # optional: one multirun a grid, all in its one folder (their union)
      - report: [paper, disturbance] # render each sweep's report.html/.pdf
      - archive: {sweeps: [paper, disturbance], output: archives/paper.zip, mcap: false}

Every step stores a fingerprint of its inputs in ``OUT/pipelines/NAME/state.json``; a step whose
fingerprint is unchanged and whose products are still there, unmodified (size and time), is
skipped ("reused"), so a second run starts no process and writes no file.

- sweep: the whole ``conf/`` tree, the overrides and grids, the folder, and the code that composes,
  computes and collects runs (the package without ``archive``, ``report``, ``pipeline``);
  skipped only if its ``metrics.parquet`` is there with no failed or missing run. Otherwise the
  sweep command runs, and the sweep's own cache reuses every finished run. When the pipeline has
  a report step for the sweep, the sweep runs with ``sweep.report=false`` and the step renders it.
  ``grids`` makes one folder of several grids of other shapes (Hydra's grid is one cartesian
  product): a multirun each, with the step's overrides and its own, into the same folder, whose
  ``metrics.parquet`` (and report) then covers their union.
- report: the content of the sweep's ``metrics.parquet`` and the report code and templates.
- archive: every file it would pack (path, size, time), the source tree and the environment.

Products go under ``--outputs`` (default: the repository's ``outputs/``): ``sweeps/ID/``,
``archives/``, ``pipelines/NAME/state.json``. A step that fails stops the pipeline (exit 1).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .hashing import digest_files, digest_text, tree_files
from .experiment.identity import PACKAGE_DIR, code_hash, installed_loops_hash
from .paths import CONF_DIR, PIPELINES_DIR, TEMPLATES_DIR
from .names import METRICS, SUMMARY

NOT_SWEEP_CODE = ("archive", "pipeline.py", "report", "__pycache__")  # modules that do not shape a sweep
STATE_VERSION = 1


class PipelineError(Exception):
    """A pipeline file that cannot be run; the message names the file and the step."""


@dataclass
class Step:
    kind: str                      # "sweep" | "report" | "archive"
    key: str                       # state key
    label: str                     # for progress and the summary
    sweep: str = ""                # sweep: conf/sweep/<sweep>.yaml
    sweep_id: str = ""             # sweep/report: folder name under OUT/sweeps/
    overrides: list = field(default_factory=list)
    grids: list = field(default_factory=list)    # sweep: one multirun a grid (its overrides), one folder
    sweeps: list = field(default_factory=list)   # archive
    output: str = ""               # archive
    mcap: bool = True
    summary_only: bool = False


@dataclass
class Pipeline:
    name: str
    file: Path
    description: str
    steps: list


# ---------------------------------------------------------------- loading

def pipeline_file(name: str) -> Path:
    path = PIPELINES_DIR / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in PIPELINES_DIR.glob("*.yaml"))) or "(none)"
        raise PipelineError(f"no pipeline {name!r} (pipelines/{name}.yaml); known: {known}")
    return path


def load(path: Path) -> Pipeline:
    """Read and check a pipeline file; raise PipelineError naming the step on any mistake."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise PipelineError(f"{path}: cannot read: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("steps"), list) or not doc["steps"]:
        raise PipelineError(f"{path}: needs a 'steps:' list")
    unknown = set(doc) - {"name", "description", "steps"}
    if unknown:
        raise PipelineError(f"{path}: unknown keys {sorted(unknown)}; allowed: name, description, steps")
    name = str(doc.get("name") or path.stem)
    sweep_files = sorted(p.stem for p in (CONF_DIR / "sweep").glob("*.yaml"))
    steps, sweep_ids = [], []
    for i, raw in enumerate(doc["steps"], 1):
        where = f"{path}: step {i}"
        if not isinstance(raw, dict):
            raise PipelineError(f"{where}: a step is a mapping with one of sweep, report, archive")
        kinds = [k for k in ("sweep", "report", "archive") if k in raw]
        if len(kinds) != 1:
            raise PipelineError(f"{where}: give exactly one of sweep, report, archive (got {sorted(raw)})")
        kind = kinds[0]
        if kind == "sweep":
            extra = set(raw) - {"sweep", "name", "overrides", "grids"}
            if extra:
                raise PipelineError(f"{where}: unknown keys {sorted(extra)}; a sweep step takes sweep, name, overrides, "
                                    "grids")
            sweep = str(raw["sweep"])
            if sweep not in sweep_files:
                raise PipelineError(f"{where}: no sweep {sweep!r} (conf/sweep/{sweep}.yaml); known: {', '.join(sweep_files)}")
            ov = _override_list(raw.get("overrides"), f"{where}: overrides")
            grids = raw.get("grids") or []
            if not isinstance(grids, list):
                raise PipelineError(f"{where}: grids must be a list of override lists, one a multirun")
            grids = [_override_list(g, f"{where}: grids[{i}]") for i, g in enumerate(grids)]
            sid = str(raw.get("name") or sweep)
            if sid in sweep_ids:
                raise PipelineError(f"{where}: a second sweep step named {sid!r}; give it another 'name:'")
            sweep_ids.append(sid)
            steps.append(Step("sweep", f"sweep:{sid}", f"sweep {sid}", sweep=sweep, sweep_id=sid, overrides=ov,
                              grids=grids))
        elif kind == "report":
            ids = raw["report"] if isinstance(raw["report"], list) else [raw["report"]]
            for sid in map(str, ids):
                if sid not in sweep_ids:
                    raise PipelineError(f"{where}: report of {sid!r}, which no earlier sweep step makes")
                steps.append(Step("report", f"report:{sid}", f"report {sid}", sweep_id=sid))
        else:
            spec = raw["archive"]
            if not isinstance(spec, dict):
                raise PipelineError(f"{where}: archive takes a mapping: {{sweeps: [...], output: FILE, mcap: bool}}")
            extra = set(spec) - {"sweeps", "output", "mcap", "summary_only"}
            if extra:
                raise PipelineError(f"{where}: unknown archive keys {sorted(extra)}; allowed: sweeps, output, mcap, "
                                    "summary_only")
            ids = [str(s) for s in (spec.get("sweeps") or sweep_ids)]
            for sid in ids:
                if sid not in sweep_ids:
                    raise PipelineError(f"{where}: archive of {sid!r}, which no earlier sweep step makes")
            output = str(spec.get("output") or f"archives/{name}.zip")
            steps.append(Step("archive", f"archive:{output}", f"archive {Path(output).name}", sweeps=ids,
                              output=output, mcap=bool(spec.get("mcap", True)),
                              summary_only=bool(spec.get("summary_only", False))))
    return Pipeline(name, path, str(doc.get("description", "")), steps)


def _override_list(ov, where: str) -> list[str]:
    ov = ov or []
    if not isinstance(ov, list) or not all(isinstance(o, (str, int, float)) for o in ov):
        raise PipelineError(f"{where} must be a list of key=value strings")
    ov = [str(o) for o in ov]
    if any(o.split("=", 1)[0].lstrip("+~") in ("hydra.sweep.dir", "sweep") for o in ov):
        raise PipelineError(f"{where}: the pipeline sets hydra.sweep.dir and +sweep itself; "
                            "use 'name:' to choose the folder")
    return ov


# ---------------------------------------------------------------- fingerprints

def _hash_tree(paths, base: Path) -> str:
    return digest_files(tree_files(paths, base))


def _sha(obj) -> str:
    return digest_text(json.dumps(obj, sort_keys=True, default=str))


def _stat(path: Path) -> list | None:
    try:
        st = Path(path).stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def _products_intact(products: dict) -> bool:
    return bool(products) and all(_stat(Path(p)) == s for p, s in products.items())


# ---------------------------------------------------------------- running

class Runner:
    def __init__(self, pipe: Pipeline, outputs: Path, force: bool = False, dry_run: bool = False, out=None):
        self.pipe, self.outputs = pipe, Path(outputs).resolve()
        self.force, self.dry_run = force, dry_run
        self.out = out or sys.stdout
        self.state_path = self.outputs / "pipelines" / pipe.name / "state.json"
        try:
            self.state = json.loads(self.state_path.read_text())
            if self.state.get("version") != STATE_VERSION:
                self.state = {}
        except (OSError, ValueError):
            self.state = {}
        self.state.setdefault("version", STATE_VERSION)
        self.state.setdefault("pipeline", pipe.name)
        self.state.setdefault("steps", {})
        self._loaded = json.dumps(self.state, sort_keys=True)
        self.reported = {s.sweep_id for s in pipe.steps if s.kind == "report"}
        self._conf = self._sweep_code = self._report_code = None

    def say(self, msg: str) -> None:
        print(msg, file=self.out, flush=True)

    def sweep_dir(self, sid: str) -> Path:
        return self.outputs / "sweeps" / sid

    def archive_path(self, output: str) -> Path:
        p = Path(output)
        return p if p.is_absolute() else self.outputs / p

    # -------------------------------------------- fingerprints of each kind
    def sweep_fingerprint(self, step: Step) -> str:
        if self._conf is None:
            self._conf = _hash_tree([CONF_DIR], CONF_DIR.parent)
            self._sweep_code = _hash_tree(sorted(p for p in PACKAGE_DIR.iterdir() if p.name not in NOT_SWEEP_CODE),
                                          PACKAGE_DIR)
        return _sha({"kind": "sweep", "sweep": step.sweep, "overrides": step.overrides, "grids": step.grids,
                     "dir": str(self.sweep_dir(step.sweep_id)), "conf": self._conf, "run_code": code_hash(),
                     "loops_code": installed_loops_hash(), "sweep_code": self._sweep_code})

    def report_fingerprint(self, step: Step) -> str:
        if self._report_code is None:
            self._report_code = _hash_tree([PACKAGE_DIR / "report", TEMPLATES_DIR], PACKAGE_DIR.parent)
        summary = self.sweep_dir(step.sweep_id) / SUMMARY
        summary_hash = digest_files([(SUMMARY, summary)]) if summary.is_file() else "missing"
        return _sha({"kind": "report", "summary": summary_hash, "code": self._report_code})

    def archive_fingerprint(self, step: Step) -> str:
        from .archive import fingerprint

        try:
            return fingerprint([self.sweep_dir(s) for s in step.sweeps], mcap=step.mcap,
                               summary_only=step.summary_only, exclude=(self.archive_path(step.output),))
        except Exception as exc:  # noqa: BLE001 - e.g. a sweep folder missing: the step must run (and fail)
            return f"unavailable: {exc}"

    # -------------------------------------------- one step
    def reusable(self, step: Step, fp: str) -> bool:
        prev = self.state["steps"].get(step.key)
        if self.force or not prev or prev.get("fingerprint") != fp or not _products_intact(prev.get("products", {})):
            return False
        if step.kind == "sweep":
            d = self.sweep_dir(step.sweep_id)
            return prev.get("complete", False) and all((d / r / METRICS).is_file() for r in prev.get("runs", []))
        return True

    def record(self, step: Step, fp: str, products: list, **extra) -> None:
        self.state["steps"][step.key] = {"fingerprint": fp, "products": {str(p): _stat(p) for p in products},
                                         **extra}

    def run_sweep(self, step: Step) -> tuple[str, str]:
        d = self.sweep_dir(step.sweep_id)
        fp = self.sweep_fingerprint(step)
        prev = self.state["steps"].get(step.key, {})
        if self.reusable(step, fp):
            return "reused", f"{d} ({prev.get('n_runs', '?')} runs)"
        # one multirun a grid, all into the one folder: its metrics.parquet and report cover their union
        cmds = [[sys.executable, "-m", "wmr_exp", f"+sweep={step.sweep}", *step.overrides, *grid, f"hydra.sweep.dir={d}"]
                for grid in (step.grids or [[]])]
        for i, cmd in enumerate(cmds):
            if step.sweep_id in self.reported or i < len(cmds) - 1:
                cmd.insert(4, "sweep.report=false")  # the pipeline's report step (or the last grid) renders it
        if self.dry_run:
            return "would run", " && ".join(shlex.join(["python", *cmd[1:]]) for cmd in cmds)
        for cmd in cmds:
            self.say(f"    $ {shlex.join(['python', *cmd[1:]])}")
            proc = subprocess.run(cmd)  # in this folder, like every command's outputs/
            if proc.returncode != 0:
                raise StepFailed(f"the sweep command exited with status {proc.returncode}")
        import pandas as pd

        from .experiment.sweep.plan import plan_jobs

        try:
            df = pd.read_parquet(d / SUMMARY)
        except Exception as exc:  # noqa: BLE001
            raise StepFailed(f"no readable {d / SUMMARY} after the sweep: {exc}") from None
        try:
            expected = sum(len(plan_jobs(cmd[3:])[0]) for cmd in cmds)
        except Exception:  # noqa: BLE001 - the sweep ran, so its plan is valid; be safe anyway
            expected = 0
        counts = df["status"].value_counts().to_dict()
        failed = int(counts.get("failed", 0))
        complete = failed == 0 and len(df) >= expected
        self.record(step, fp, [d / SUMMARY], runs=sorted(df["run_dir"].astype(str)), n_runs=len(df),
                    complete=complete, statuses={str(k): int(v) for k, v in counts.items()})
        detail = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
        if failed:
            raise StepFailed(f"{failed} of {len(df)} runs failed ({d / SUMMARY})")
        if len(df) < expected:
            raise StepFailed(f"{len(df)} of {expected} runs finished ({d / SUMMARY})")
        return "ran", f"{d} ({len(df)} runs: {detail})"

    def run_report(self, step: Step) -> tuple[str, str]:
        d = self.sweep_dir(step.sweep_id)
        fp = self.report_fingerprint(step)
        prev = self.state["steps"].get(step.key, {})
        if self.reusable(step, fp):
            return "reused", ", ".join(prev.get("products", {})) or str(d)
        if self.dry_run:
            return "would run", str(d)
        try:
            from .report import render_report
        except ImportError as exc:
            return "unavailable", f"wmr_exp.report cannot be imported ({exc})"
        try:
            res = render_report(d)
        except Exception as exc:  # noqa: BLE001 - say what failed, keep the runs
            raise StepFailed(f"render_report failed: {type(exc).__name__}: {exc}") from None
        products = [Path(p) for p in (res.get("html"), res.get("pdf")) if p]
        self.record(step, fp, products)
        return "ran", ", ".join(map(str, products))

    def run_archive(self, step: Step) -> tuple[str, str]:
        from .archive import ArchiveError, pack

        target = self.archive_path(step.output)
        fp = self.archive_fingerprint(step)
        if self.reusable(step, fp):
            return "reused", str(target)
        if self.dry_run:
            return "would run", str(target)
        try:
            res = pack([self.sweep_dir(s) for s in step.sweeps], target, mcap=step.mcap,
                       summary_only=step.summary_only, log=lambda m: None)
        except (ArchiveError, ValueError, OSError) as exc:
            raise StepFailed(str(exc)) from None
        self.record(step, self.archive_fingerprint(step), [target], sha256=res["sha256"])
        return "ran", f"{target} ({res['bytes'] / 1e6:.1f} MB, {res['n_runs']} runs, sha256 {res['sha256'][:16]})"

    # -------------------------------------------- all steps
    def run(self) -> int:
        t0 = time.perf_counter()
        n = len(self.pipe.steps)
        self.say(f"pipeline {self.pipe.name} ({self.pipe.file}): {n} steps, outputs in {self.outputs}"
                 + (" [dry run]" if self.dry_run else "") + (" [--force]" if self.force else ""))
        rows, failed = [], False
        for i, step in enumerate(self.pipe.steps, 1):
            if failed:
                rows.append((step.label, "skipped", 0.0, "(an earlier step failed)"))
                continue
            s0 = time.perf_counter()
            self.say(f"[{i}/{n}] {step.label} ...")
            try:
                result, products = getattr(self, f"run_{step.kind}")(step)
            except StepFailed as exc:
                result, products, failed = "FAILED", str(exc), True
            dt = time.perf_counter() - s0
            self.say(f"[{i}/{n}] {step.label}: {result} ({dt:.1f} s) -> {products}")
            rows.append((step.label, result, dt, products))
            if not self.dry_run:
                self.save()
        self.summary(rows, time.perf_counter() - t0)
        return 1 if failed else 0

    def save(self) -> None:
        text = json.dumps(self.state, sort_keys=True)
        if text == self._loaded:
            return  # nothing changed: leave the file (and its mtime) alone
        self.state_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.state_path.with_name(self.state_path.name + ".tmp")
        tmp.write_text(json.dumps(self.state, indent=2, sort_keys=True) + "\n")
        os.replace(tmp, self.state_path)
        self._loaded = text

    def summary(self, rows, total: float) -> None:
        w = max(len(r[0]) for r in rows)
        self.say("")
        self.say(f"{'step'.ljust(w)}  {'result':<11}  {'seconds':>7}  products")
        self.say(f"{'-' * w}  {'-' * 11}  {'-' * 7}  {'-' * 8}")
        for label, result, dt, products in rows:
            self.say(f"{label.ljust(w)}  {result:<11}  {dt:7.1f}  {products}")
        counts = {k: sum(1 for r in rows if r[1] == k) for k in ("ran", "reused", "FAILED", "unavailable", "would run")}
        parts = [f"{v} {k.lower()}" for k, v in counts.items() if v]
        self.say(f"\npipeline {self.pipe.name}: {', '.join(parts)} in {total:.1f} s; state: {self.state_path}")


class StepFailed(Exception):
    pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m wmr_exp.pipeline",
        description="Run a study end to end from pipelines/NAME.yaml (its sweeps, reports and archive), "
                    "skipping every step whose inputs are unchanged; see pipelines/README.md.",
        epilog="Exit status: 0 every step ran or was reused; 1 a step failed; 2 a bad pipeline file.")
    ap.add_argument("name", nargs="?", help="pipelines/NAME.yaml (e.g. paper, full)")
    ap.add_argument("--file", type=Path, help="a pipeline file anywhere, instead of NAME")
    ap.add_argument("--outputs", type=Path, default=None,
                    help="root of every product: sweeps/, archives/, pipelines/ (default: the repository's outputs/)")
    ap.add_argument("--force", action="store_true", help="ignore the stored fingerprints: run every step "
                                                          "(the sweep cache still reuses finished runs)")
    ap.add_argument("--dry-run", action="store_true", help="say what would run and what would be reused, from the "
                                                            "stored fingerprints (steps after one that runs may "
                                                            "run too); writes nothing")
    ap.add_argument("--list", action="store_true", help="list the pipelines in pipelines/")
    args = ap.parse_args(argv)
    if args.list:
        for p in sorted(PIPELINES_DIR.glob("*.yaml")):
            try:
                pipe = load(p)
                print(f"{p.stem:12s} {len(pipe.steps):2d} steps  {pipe.description}")
            except PipelineError as exc:
                print(f"{p.stem:12s} invalid: {exc}")
        return 0
    if bool(args.name) == bool(args.file):
        ap.error("give a pipeline NAME or --file PATH")
    try:
        pipe = load(args.file if args.file else pipeline_file(args.name))
    except PipelineError as exc:
        print(f"wmr_exp.pipeline: {exc}", file=sys.stderr)
        return 2
    outputs = args.outputs if args.outputs is not None else Path("outputs")
    return Runner(pipe, outputs, force=args.force, dry_run=args.dry_run).run()


if __name__ == "__main__":
    sys.exit(main())
