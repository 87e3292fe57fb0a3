"""``python -m wmr_exp.report DIR [--out OUT] [--no-pdf]``: render a sweep's report.

Exit status 0 on success, 2 with one line on stderr for bad input (a missing, empty or
corrupt file, named), 1 with one line for an output that cannot be written, 1 for anything else.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import ReportInputError, render_report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m wmr_exp.report",
                                 description="Render report.html and report.pdf for a sweep folder.")
    ap.add_argument("sweep_dir", type=Path, help="the sweep folder (holds metrics.parquet)")
    ap.add_argument("--out", type=Path, default=None, help="write there instead of the sweep folder")
    ap.add_argument("--no-pdf", action="store_true", help="write the HTML only")
    ap.add_argument("--reference", default=None, metavar="NAME",
                    help="the controller to centre the report on (report.reference; default: as the sweep recorded)")
    ap.add_argument("--claims", default=None, choices=("auto", "on", "off"),
                    help="the paper's claims section (report.claims; default: as the sweep recorded)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        out = render_report(args.sweep_dir, args.out, pdf=not args.no_pdf, reference=args.reference,
                            claims=args.claims)
    except ReportInputError as exc:
        print(f"wmr_exp.report: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:  # the templates (report_templates/) are not where they should be
        print(f"wmr_exp.report: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the output cannot be written (read-only, full): nothing half-written is left
        print(f"wmr_exp.report: cannot write the report ({type(exc).__name__}: {exc})", file=sys.stderr)
        return 1
    for p in out["problems"]:
        print(f"wmr_exp.report: warning: {p['file']}: {p['reason']} (shown in the report)", file=sys.stderr)
    print(f"wmr_exp.report: {out['html']}" + (f" and {out['pdf']}" if out["pdf"] else "")
          + f" ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
