"""Packing sweep folders into one deterministic, self-describing ZIP (see ``wmr_exp.archive``)."""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import sys
import time
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

from ..core.controllers.registry import loop_source_hash, loop_sources
from ..experiment.io.run_files import run_dirs
from ..names import (CONFIG, HYDRA_DIR, INPUT_KEYS, LAYOUT, MCAP, METRICS, MULTIRUN, JOURNAL, PROVENANCE, RUN_LOCK,
                     SUMMARY, TIMESERIES, TMP_SUFFIX)
from . import envinfo, zipio
from .loop_packages import package_entries
from ..untrusted import Unsafe, load_yaml_bounded, read_bounded, read_json
from .guard import TOLERANCES

FORMAT, FORMAT_VERSION = "wmr_exp-archive", 2  # 2: sizes of the data files, runs' inputs/
MANIFEST, INDEX, README, CITATION, CRATE = "MANIFEST.sha256", "archive.json", "README.md", "CITATION.cff", \
    "ro-crate-metadata.json"
SKIP_NAMES = {RUN_LOCK, ".write-probe"}
HYDRA_CONFIG = f"{HYDRA_DIR}/config.yaml"
LOOPS_DIR = "code/loops"  # the sources of loops from outside wmr_exp that the runs used
MCAP_FILES = {MCAP, LAYOUT}
SERIES_FILES = {TIMESERIES}




class ArchiveError(Exception):
    """A sweep folder or an option that cannot be packed; the message says why."""


class ArchiveWriteError(ArchiveError):
    """The archive cannot be written (a full disk, a read-only folder); the message says why."""


def _inputs(run_dir: Path, entries: dict) -> dict[str, str]:
    """The run's input files (:data:`wmr_exp.names.INPUT_KEYS`), carried as ``inputs/HASH/NAME``
    so that a re-run reads them from the archive. Only a file that reads as what its key
    expects (a waypoint CSV) is carried: a config cannot make the archive pick up any file."""
    from ..core.trajectories.csv_waypoints import CsvWaypoints

    try:
        cfg = _read_yaml(run_dir / CONFIG)
    except Unsafe:
        return {}
    out = {}
    for key in INPUT_KEYS:
        node = cfg
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, str) or not Path(node).is_file():
            continue
        try:
            CsvWaypoints(node)  # bounded read (MAX_BYTES); raises on anything that is not waypoints
            data = Path(node).read_bytes()
        except (ValueError, OSError):
            continue
        name = f"inputs/{sha256_bytes(data)[:16]}/{Path(node).name}"
        entries.setdefault(name, data)
        out[key] = name
    return out


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path, chunk: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def sweep_files(sweep_dir: Path, mcap: bool = True, summary_only: bool = False,
                exclude: tuple[Path, ...] = (), skipped: list | None = None) -> dict[str, Path]:
    """The files of a sweep folder an archive holds (relative POSIX path -> file). Symbolic links
    are never followed nor packed (a link could point anywhere: a secret would end up in the
    archive); they are added to ``skipped``."""
    sweep_dir = Path(sweep_dir)
    runs = set(run_dirs(sweep_dir))
    excluded = {p.resolve() for p in exclude}
    files = {}
    for folder, dirs, names in os.walk(sweep_dir):
        base = Path(folder)
        for d in sorted(dirs):
            if (base / d).is_symlink() or d in ("__pycache__", JOURNAL):  # the journal: progress, not results
                dirs.remove(d)
                if d not in ("__pycache__", JOURNAL) and skipped is not None:
                    skipped.append((base / d).relative_to(sweep_dir).as_posix())
        for name in sorted(names):
            p = base / name
            rel = p.relative_to(sweep_dir)
            if p.is_symlink() or not p.is_file():
                if skipped is not None:
                    skipped.append(rel.as_posix())
                continue
            if name in SKIP_NAMES or name.endswith(TMP_SUFFIX) or p.resolve() in excluded:
                continue
            if base in runs:
                if summary_only and name in SERIES_FILES | MCAP_FILES:
                    continue
                if not mcap and name in MCAP_FILES:
                    continue
            files[rel.as_posix()] = p
    return dict(sorted(files.items()))


def command_of(multirun) -> str:
    """The command that made a sweep, from its multirun.yaml (as loaded)."""
    try:
        ov = multirun["hydra"].get("overrides", {})
        return shlex.join(["python", "-m", "wmr_exp", "-m", *map(str, ov.get("hydra", [])),
                           *map(str, ov.get("task", []))])
    except (KeyError, TypeError, AttributeError):
        return "(unknown: no multirun.yaml)"


def sweep_command(sweep_dir: Path) -> str:
    """The command that made the sweep, from Hydra's multirun.yaml."""
    try:
        return command_of(_read_yaml(Path(sweep_dir) / MULTIRUN, 16 * 2**20))
    except Unsafe:
        return "(unknown: no multirun.yaml)"


def _read_json(path: Path) -> dict:
    """A run's small JSON file, bounded (:mod:`wmr_exp.untrusted`); {} when it cannot be read."""
    try:
        doc = read_json(path, 16 * 2**20)
    except Unsafe:
        return {}
    return doc if isinstance(doc, dict) else {}


def _read_yaml(path: Path, cap: int = 2**20):
    """A run's YAML file, bounded (size, depth, aliases; no tags); Unsafe when it cannot be read."""
    return load_yaml_bounded(read_bounded(path, cap), path.name)


def _created(paths) -> datetime:
    """SOURCE_DATE_EPOCH if set, else the newest input file's time: the same inputs give the same bytes."""
    if os.environ.get("SOURCE_DATE_EPOCH", "").isdigit():
        return datetime.fromtimestamp(int(os.environ["SOURCE_DATE_EPOCH"]), tz=timezone.utc)
    newest = max((p.stat().st_mtime for p in paths), default=0.0)
    return datetime.fromtimestamp(int(newest), tz=timezone.utc)


def plan(sweep_dirs, mcap: bool = True, summary_only: bool = False, exclude=(),
         skipped: list | None = None) -> list[tuple[str, Path, dict]]:
    """(name, folder, files) for each sweep folder; raise ArchiveError on anything that is not a sweep."""
    out, seen = [], set()
    for d in sweep_dirs:
        d = Path(d)
        if not d.is_dir():
            raise ArchiveError(f"{d}: no such folder")
        if not (d / SUMMARY).is_file():
            raise ArchiveError(f"{d}: not a sweep folder (no {SUMMARY}; python -m wmr_exp.experiment.sweep.collect {d} makes it)")
        name = d.resolve().name
        if name in seen:
            raise ArchiveError(f"two sweep folders are named {name!r}; an archive keeps them as sweeps/NAME/")
        seen.add(name)
        out.append((name, d, sweep_files(d, mcap=mcap, summary_only=summary_only, exclude=exclude, skipped=skipped)))
    if not out:
        raise ArchiveError("no sweep folder given")
    return out


def fingerprint(sweep_dirs, mcap: bool = True, summary_only: bool = False, exclude=()) -> str:
    """A cheap hash of what ``pack`` would read (paths, sizes, modification times) and of the code,
    configs and environment: unchanged means packing again would write the same archive."""
    h = hashlib.sha256()
    for name, _, files in plan(sweep_dirs, mcap, summary_only, exclude):
        for rel, p in files.items():
            st = p.stat()
            h.update(f"{name}/{rel}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    for rel, p in envinfo.source_files().items():
        st = p.stat()
        h.update(f"src/{rel}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    env = envinfo.environment()
    h.update(json.dumps({"mcap": mcap, "summary_only": summary_only, "python": env["python"],
                         "packages": env["packages"], "format": FORMAT_VERSION}, sort_keys=True).encode())
    return h.hexdigest()


def pack(sweep_dirs, output: Path, mcap: bool = True, summary_only: bool = False, log=None) -> dict:
    """Pack sweep folders into the ZIP ``output``. Returns what was written (path, sha256, sizes)."""
    from . import meta  # rocrate is slow to import; fingerprint() does not need it

    t0 = time.perf_counter()
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    output = Path(output)
    skipped: list[str] = []
    sweeps = plan(sweep_dirs, mcap=mcap, summary_only=summary_only, exclude=(output,), skipped=skipped)
    if skipped:
        log(f"wmr_exp.archive: left out {len(skipped)} symbolic links and special files (never followed): "
            f"{', '.join(skipped[:5])}{' ...' if len(skipped) > 5 else ''}")
    entries: dict[str, object] = {}
    sweep_info, runs = [], []
    loops = {}  # the loops from outside wmr_exp the runs used: module -> Loop
    plain_hashes = Counter()  # code hashes of the runs that use wmr_exp's own loops only
    for name, d, files in sweeps:
        prefix = f"sweeps/{name}"
        for rel, p in files.items():
            entries[f"{prefix}/{rel}"] = p
        statuses = Counter()
        for rd in run_dirs(d):
            rel = rd.relative_to(d).as_posix()
            if f"{rel}/{METRICS}" not in files:
                continue  # a run folder reached through a link, or its record is a link: not packed
            rec, prov = _read_json(rd / METRICS), _read_json(rd / PROVENANCE)
            try:
                overrides = [str(o) for o in _read_yaml(rd / HYDRA_DIR / "overrides.yaml") or []]
            except (Unsafe, TypeError):
                overrides = []
            status = str(rec.get("status", "unknown"))
            statuses[status] += 1
            cfg = _run_config(rd)
            if any(k.startswith("loop_") for k in prov):
                loops.update((lp.module, lp) for lp in _external_loops(cfg))
            else:
                plain_hashes[prov.get("code_hash", "") or "unknown"] += 1
            runs.append({
                "sweep": name, "run_dir": rel, "path": f"{prefix}/{rel}", "run_id": str(rec.get("run_id", "")),
                "status": status, "error": str(rec.get("error", "") or ""), "overrides": overrides,
                "command": prov.get("command", ""), "code_hash": prov.get("code_hash", ""),
                "git_commit": prov.get("git_commit", ""), "controller": controller_of(cfg),
                "config": f"{prefix}/{rel}/{CONFIG if (rd / CONFIG).exists() or not (rd / HYDRA_CONFIG).exists() else HYDRA_CONFIG}",
                "files": sorted(f"{prefix}/{r}" for r in files if r.startswith(rel + "/")),
                "inputs": _inputs(rd, entries),
            })
        sweep_info.append({"name": name, "path": prefix, "n_runs": sum(statuses.values()),
                           "statuses": dict(sorted(statuses.items())), "command": sweep_command(d),
                           "source": str(d.resolve())})
    created = _created(p for _, _, files in sweeps for p in files.values())
    created_iso = created.isoformat()

    env = envinfo.environment()
    code = envinfo.code_state()
    src = {rel: p.read_bytes() for rel, p in envinfo.source_files().items()}
    for rel, data in src.items():
        entries[f"code/src/{rel}"] = data
    loop_hashes = {}
    for module, lp in sorted(loops.items()):
        for rel, path in loop_sources(lp).items():
            entries[f"{LOOPS_DIR}/{rel}"] = path  # --verify --run-archived-code puts this folder on sys.path
        loop_hashes[module] = loop_source_hash(lp)
    try:  # their installable packages: sources, presets and a pyproject.toml (code/packages/)
        package_files, packages = package_entries(loops.values())
    except ValueError as exc:
        raise ArchiveError(str(exc)) from None
    entries.update(package_files)
    run_hashes = Counter(r["code_hash"] or "unknown" for r in runs)
    snapshot_hash = envinfo.snapshot_code_hash(src)
    version = {
        "git_commit": code["git_commit"], "git_dirty": code["git_dirty"], "git_describe": code["git_describe"],
        "package_version": code["package_version"], "code_hash": code["code_hash"],
        "snapshot_code_hash": snapshot_hash,
        "snapshot_is_the_code_of_every_run": set(run_hashes) == {snapshot_hash},
        "loops": {m: {"sha256": h, "path": LOOPS_DIR} for m, h in loop_hashes.items()},
        "packages": packages,
        "runs": {"code_hashes": dict(run_hashes), "git_commits": dict(Counter(r["git_commit"] or "unknown"
                                                                             for r in runs))},
        "note": ("git_* and code_hash describe the tree at packing time; each run's own code hash and commit are "
                 "in its provenance.json. code/src/ is a copy of the tree at packing time."),
    }
    entries["code/version.json"] = json.dumps(version, indent=2, sort_keys=True).encode() + b"\n"
    if code["git_dirty"]:
        entries["code/diff.patch"] = code["diff"].encode()
    if code["untracked"]:  # the files of code/src/ the commit does not hold (untracked or ignored)
        entries["code/untracked.txt"] = code["untracked"].encode()
    entries["environment/environment.json"] = json.dumps(env, indent=2, sort_keys=True).encode() + b"\n"
    entries["environment/pip-freeze.txt"] = envinfo.pip_freeze().encode()

    if set(plain_hashes) - {snapshot_hash}:
        other = sum(n for h, n in plain_hashes.items() if h != snapshot_hash)
        log(f"wmr_exp.archive: warning: {other} of {len(runs)} runs were made with other code than this checkout's "
            f"(code hash {snapshot_hash[:16]}): --verify will fail them, since the archive cannot hold their code; "
            "re-run the sweep with this code first")
    options = {"mcap": bool(mcap and not summary_only), "summary_only": bool(summary_only)}
    sizes = {name: (len(src_) if isinstance(src_, bytes) else Path(src_).stat().st_size)
             for name, src_ in entries.items()}
    index = {"format": FORMAT, "format_version": FORMAT_VERSION, "created": created_iso,
             "options": options, "zip": {"zlib": zipio.ZLIB_VERSION, "level": zipio.LEVEL},
             "tolerances": TOLERANCES, "numeric_keys": list(envinfo.NUMERIC_KEYS),
             "sweeps": sweep_info, "runs": runs, "n_runs": len(runs), "sizes": dict(sorted(sizes.items()))}
    entries[INDEX] = json.dumps(index, indent=2, sort_keys=True).encode() + b"\n"
    entries["commands.txt"] = commands_text(sweep_info, runs, code).encode()
    entries[CITATION] = meta.citation_cff(code["package_version"], code["git_commit"], created.date().isoformat(),
                                          runs=runs, packages=packages).encode()
    entries[README] = meta.readme({**index, "code": {**code, "packages": packages}, "n_runs": len(runs)}).encode()

    sizes = {name: (len(src_) if isinstance(src_, bytes) else Path(src_).stat().st_size)
             for name, src_ in entries.items()}
    sizes[MANIFEST] = None
    entries[CRATE] = meta.crate_json(sizes, runs, sweep_info, code, env, created_iso, options)

    log(f"wmr_exp.archive: hashing {len(entries)} files ...")
    digests = {name: (sha256_bytes(s) if isinstance(s, bytes) else sha256_file(s)) for name, s in entries.items()}
    entries[MANIFEST] = "".join(f"{digests[n]}  {n}\n" for n in sorted(digests)).encode()

    def check(name: str, data: bytes) -> None:
        if name != MANIFEST and sha256_bytes(data) != digests[name]:
            raise ArchiveError(f"{name} changed while packing; pack again when the sweep is not running")

    log(f"wmr_exp.archive: writing {output} ...")
    try:
        size = zipio.write_zip(output, entries, on_entry=check)
    except OSError as exc:
        raise ArchiveWriteError(f"{output}: cannot write ({type(exc).__name__}: {exc.strerror or exc}); "
                                "nothing was left behind") from None
    except ValueError as exc:
        raise ArchiveError(str(exc)) from None
    digest = sha256_file(output)
    return {"path": str(output), "sha256": digest, "bytes": size, "n_files": len(entries), "n_runs": len(runs),
            "sweeps": [s["name"] for s in sweep_info], "seconds": time.perf_counter() - t0}


def _run_config(run_dir: Path) -> dict:
    """A run's resolved config (``{}`` when unreadable)."""
    cfg_path = run_dir / CONFIG if (run_dir / CONFIG).exists() else run_dir / HYDRA_CONFIG
    try:
        cfg = _read_yaml(cfg_path)
    except Unsafe:
        return {}
    return cfg if isinstance(cfg, dict) else {}


def _external_loops(cfg: dict) -> list:
    """The loops from outside wmr_exp a run's config selects (their modules must import now)."""
    from ..experiment.identity import external_loops

    return external_loops(cfg) if cfg else []


def controller_of(cfg: dict) -> dict:
    """What archive.json says of a run's controller, from its config: its name and each loop's
    kind and module (``""`` for a built-in loop's)."""
    c = cfg.get("controller") if isinstance(cfg.get("controller"), dict) else {}
    out = {"name": str(c.get("name", ""))}
    for part in ("outer", "inner"):
        node = c.get(part) if isinstance(c.get(part), dict) else {}
        out[part] = {"kind": str(node.get("kind", "")), "module": str(node.get("module", "") or "")}
    return out


def commands_text(sweeps: list[dict], runs: list[dict], code: dict) -> str:
    lines = ["# The commands that made the sweeps of this archive (as Hydra recorded them in each sweep's",
             f"# multirun.yaml), to run from the repository root at commit {code['git_commit']}"
             f"{' plus code/diff.patch' if code['git_dirty'] else ''}.", ""]
    for s in sweeps:
        lines += [f"# sweep {s['name']}: {s['n_runs']} runs", s["command"], ""]
    lines += ["# One run from its resolved config (what python -m wmr_exp.archive --verify does):",
              "#   python -c 'import sys, yaml; from wmr_exp.experiment.runner import execute; "
              "print(execute(yaml.safe_load(open(sys.argv[1])))[1].metrics)' sweeps/SWEEP/RUN/config.yaml",
              "", "# Each run's command line and overrides, as its provenance.json recorded them:"]
    for r in runs:
        lines.append(f"# {r['path']}: {r['command'] or '?'}  [{' '.join(r['overrides'])}]")
    return "\n".join(lines) + "\n"
