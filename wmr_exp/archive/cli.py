"""``python -m wmr_exp.archive``: pack sweep folders into one archive, or verify an archive."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .guard import Limits
from .pack import ArchiveError, ArchiveWriteError, pack
from .verify import verify

_LIMITS = Limits()

USAGE = """
  python -m wmr_exp.archive DIR [DIR ...] [-o FILE] [--no-mcap | --summary-only]
  python -m wmr_exp.archive --verify FILE_OR_FOLDER [--sample N] [--seed S] [--jobs J] [--exact]
                            [--rtol R] [--atol A] [--max-size GB] [--max-ratio R] [--max-run-samples N]
                            [--max-total N] [--keep DIR] [--run-archived-code]"""


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m wmr_exp.archive", usage=USAGE,
        description="Pack sweep folders into one reproducibility archive (an RO-Crate ZIP with checksums, "
                    "configs, commands, environment, code version, data and report), or verify one: check "
                    "every checksum, re-run the runs from their configs and compare.",
        epilog="Exit status: 0 every file checked and matched (or packed); 1 a mismatch (a checksum, the ZIP "
               "container, a re-derived file, a re-run), an archive refused for its size or its cost, or an archive "
               "that cannot be written; 2 a usage error or no such file; 3 nothing failed, but some files could not "
               "be checked (each is named, with how to check it: e.g. --sample, a report rendered by other code); "
               "130/143 interrupted. An archive may come from anyone: --verify uses its own tolerances and budget, "
               "never the archive's, re-derives every file it can (metrics.parquet, the report, the generated "
               "files, each run's config from its overrides) and compares the source with the commit the runs "
               "name, reads only regular files inside the archive, bounded, and resolves no interpolation.")
    ap.add_argument("dirs", nargs="*", type=Path, metavar="DIR", help="sweep folders to pack (each holds metrics.parquet)")
    ap.add_argument("-o", "--output", type=Path, help="archive to write (default: DIR.zip beside the one sweep folder)")
    ap.add_argument("--no-mcap", action="store_true", help="leave out run.mcap and foxglove_layout.json")
    ap.add_argument("--summary-only", action="store_true",
                    help="keep only the summary: metrics.parquet, the report and each run's config, metrics and "
                         "provenance (no time series, no MCAP)")
    ap.add_argument("--verify", type=Path, metavar="FILE", help="verify this archive (a .zip or an unpacked folder)")
    ap.add_argument("--sample", type=int, metavar="N", help="re-run only N runs, picked with --seed")
    ap.add_argument("--seed", type=int, default=0, help="seed of the --sample pick (default 0)")
    ap.add_argument("--jobs", type=int, help="re-run in this many processes (default: CPU count)")
    ap.add_argument("--exact", action="store_true", help="demand identical results even if the environment differs")
    ap.add_argument("--rtol", type=float, help="relative tolerance for every comparison (default per kind: series "
                    "float32 1e-6, float64 1e-9, metrics 1e-6)")
    ap.add_argument("--atol", type=float, help="absolute tolerance for every comparison (default per kind: series "
                    "float32 1e-9, float64 1e-12, metrics 1e-9)")
    ap.add_argument("--max-size", type=float, default=_LIMITS.max_bytes / 2**30, metavar="GB",
                    help="refuse a ZIP that would unpack to more than this many GiB (default %(default)g)")
    ap.add_argument("--max-ratio", type=float, default=_LIMITS.max_ratio, metavar="R",
                    help="refuse a ZIP whose members (from 1 MiB) or whole expand more than R times "
                         "(default %(default)g)")
    ap.add_argument("--max-run-samples", type=int, default=_LIMITS.max_run_samples, metavar="N",
                    help="refuse, before re-running anything, a run of more than N samples (sim.duration / sim.dt; "
                         "default %(default)g)")
    ap.add_argument("--max-total", type=int, default=_LIMITS.max_total, metavar="N",
                    help="refuse, before re-running anything, re-runs of more than N samples in all "
                         "(default %(default)g; or re-run a --sample)")
    ap.add_argument("--keep", type=Path, metavar="DIR", help="write the re-runs here instead of a temporary folder")
    ap.add_argument("--run-archived-code", action="store_true",
                    help="also re-run runs whose loops come from outside wmr_exp, importing the archive's "
                         "code/loops/: this runs code from the archive, so only for an archive you trust "
                         "(without it such runs fail verification, unchecked)")
    return ap


def main(argv=None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    if args.verify is not None:
        if args.dirs:
            ap.error("--verify takes one archive; do not also give sweep folders")
        if args.sample is not None and args.sample < 0:
            ap.error("--sample must be >= 0")
        for flag, value in (("--rtol", args.rtol), ("--atol", args.atol)):
            if value is not None and not (value >= 0 and value < float("inf")):
                ap.error(f"{flag} must be a finite number >= 0")
        if not (args.max_size > 0 and args.max_ratio >= 1):
            ap.error("--max-size must be > 0 and --max-ratio >= 1")
        if args.max_run_samples < 1 or args.max_total < 1:
            ap.error("--max-run-samples and --max-total must be >= 1")
        limits = Limits(max_bytes=int(min(args.max_size, 1e6) * 2**30), max_ratio=args.max_ratio,
                        max_run_samples=args.max_run_samples, max_total=args.max_total)
        return verify(args.verify, sample=args.sample, seed=args.seed, jobs=args.jobs, exact=args.exact,
                      rtol=args.rtol, atol=args.atol, keep=args.keep, limits=limits,
                      trust_code=args.run_archived_code)
    if not args.dirs:
        ap.error("give sweep folders to pack, or --verify FILE")
    if args.output is None:
        if len(args.dirs) > 1:
            ap.error("-o FILE is needed when packing more than one sweep folder")
        args.output = args.dirs[0].resolve().with_suffix(".zip")
    try:
        res = pack(args.dirs, args.output, mcap=not args.no_mcap, summary_only=args.summary_only)
    except ArchiveError as exc:
        print(f"wmr_exp.archive: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, ArchiveWriteError) else 2
    print(f"wmr_exp.archive: {res['n_runs']} runs of {', '.join(res['sweeps'])}, {res['n_files']} files, "
          f"{res['bytes'] / 1e6:.1f} MB -> {res['path']} in {res['seconds']:.1f} s")
    print(f"wmr_exp.archive: sha256 {res['sha256']}")
    print(f"wmr_exp.archive: verify with: python -m wmr_exp.archive --verify {res['path']}")
    return 0
