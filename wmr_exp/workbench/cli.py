"""``wmr-exp runs``, ``wmr-exp compare A B``, ``wmr-exp export mlflow SWEEP`` (also ``python -m wmr_exp ...``).

Every other command line of ``wmr-exp`` is Hydra's (overrides, ``-m``, ``--cfg``, ``-sc``):
these words are never an override (an override has ``=``), so the two cannot be confused.
Bad input is one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import json
import sys

#: the first words that start a workbench command
COMMANDS = ("runs", "compare", "export")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wmr-exp", description="Results across sweeps (wmr_exp.workbench).")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("runs", help="list every sweep and tuning study under a folder (outputs/ by default)")
    r.add_argument("root", nargs="?", default="outputs", help="the folder to search (default: outputs)")
    r.add_argument("--name", help="shell pattern of the name or path, e.g. 'dist*'")
    r.add_argument("--controller", help="only those with this controller (a shell pattern)")
    r.add_argument("--scenario", help="only those with this scenario (a shell pattern)")
    r.add_argument("--kind", choices=("sweep", "study"))
    r.add_argument("--status", help="only those with a run of this status (ok, diverged, lost, failed)")
    r.add_argument("--since", help="only those written at or after this ISO date, e.g. 2026-12-01")
    r.add_argument("--json", action="store_true", help="one JSON object per line instead of a table")
    c = sub.add_parser("compare", help="what changed between two sweeps: config, code, metrics with paired tests")
    c.add_argument("a", help="sweep folder A (the reference)")
    c.add_argument("b", help="sweep folder B")
    c.add_argument("--csv", help="also write the metric table (one row per controller, scenario, metric) here")
    e = sub.add_parser("export", help="export a sweep to another tool")
    e.add_argument("target", choices=("mlflow",))
    e.add_argument("sweep", help="the sweep folder")
    e.add_argument("--tracking-uri", help="MLflow tracking URI (default: MLflow's own, e.g. $MLFLOW_TRACKING_URI)")
    e.add_argument("--experiment", help="MLflow experiment name (default: the sweep's name)")
    return p


def _runs(args) -> int:
    from .catalog import catalog, table

    try:
        entries = catalog(args.root, name=args.name, controller=args.controller, scenario=args.scenario,
                          kind=args.kind, status=args.status, since=args.since)
    except ValueError as exc:  # a --since that is not a date
        print(f"wmr-exp runs: --since = {args.since}: not an ISO date ({exc})", file=sys.stderr)
        return 2
    if args.json:
        for e in entries:
            print(json.dumps(e.as_dict()))
    else:
        print(table(entries) if entries else f"no sweep or study under {args.root} matches")
    return 0


def _compare(args) -> int:
    from .compare import compare, text

    cmp = compare(args.a, args.b)
    print(text(cmp))
    if args.csv:
        cmp.frame().to_csv(args.csv, index=False)
    return 0


def _export(args) -> int:
    from .mlflow_export import export_mlflow

    out = export_mlflow(args.sweep, tracking_uri=args.tracking_uri, experiment=args.experiment)
    again = f", {out['reused']} of them exported before" if out["reused"] else ""
    print(f"wmr-exp export mlflow: {out['runs']} runs{again} under parent run {out['parent_run_id']} in experiment "
          f"{out['experiment']} ({out['tracking_uri']})")
    return 0


def main(argv: list[str]) -> int:
    """Run a workbench command; return its exit status."""
    from ..report.errors import ReportInputError

    args = parser().parse_args(argv)
    try:
        return {"runs": _runs, "compare": _compare, "export": _export}[args.command](args)
    except ReportInputError as exc:
        print(f"wmr-exp {args.command}: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        print(f"wmr-exp {args.command}: {exc.name or exc} is not installed (pip install 'wmr_exp[mlflow]')",
              file=sys.stderr)
        return 2
