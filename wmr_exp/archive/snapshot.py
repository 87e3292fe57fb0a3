"""The archived source ``code/src/``, checked file by file, and ``code/version.json`` re-derived.

Every file of the snapshot (the package, ``hydra_plugins/``, ``conf/``, ``report_templates/``,
``pyproject.toml``, ``README.md``) is compared with what the runs say they were made with:

1. the run code (``RUN_CODE``) is hashed here and must be each run's ``code_hash`` (its
   ``provenance.json``; its ``run_id`` is checked against it by the re-run);
2. every file against the commit ``code/version.json`` names, when this checkout's repository
   holds it: ``git read-tree`` of that commit into a temporary index, ``code/diff.patch``
   applied to it (``git apply --cached``; new objects go to a temporary folder, the repository
   is not written) and each file's git blob id compared; a file of the commit left out fails;
3. otherwise, or for a file the commit does not hold (untracked when packed), against this
   checkout's file: the same bytes are checked (the verifier runs that code), others are named
   as not verified.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import tempfile
import tomllib
from collections import Counter
from pathlib import Path

from ..experiment.identity import is_run_code
from ..paths import SOURCE_DIR as REPO
from ..hashing import digest
from . import envinfo
from .guard import Limits, Unsafe, read_inside, shown
from .index import RunView, walk_files
from .ledger import Ledger

SRC = "code/src"
VERSION = "code/version.json"
PATCH, UNTRACKED = "code/diff.patch", "code/untracked.txt"
LOOPS = "code/loops"
MAX_SOURCE = 256 * 2**20  # bytes of the whole snapshot read
NOTE = ("git_* and code_hash describe the tree at packing time; each run's own code hash and commit are "
        "in its provenance.json. code/src/ is a copy of the tree at packing time.")


def read_snapshot(root: Path, limits: Limits, ledger: Ledger) -> dict[str, bytes]:
    """The files of ``code/src/`` (relative path -> bytes), bounded; odd files fail."""
    try:
        files, odd = walk_files(root / SRC) if (root / SRC).is_dir() and not (root / SRC).is_symlink() else ({}, {})
    except OSError:
        files, odd = {}, {}
    for rel, why in odd.items():
        ledger.fail(f"{SRC}/{rel}", why)
    out, total = {}, 0
    for rel in sorted(files):
        try:
            out[rel] = read_inside(root, f"{SRC}/{rel}", limits.max_text)
        except Unsafe as exc:
            ledger.fail(f"{SRC}/{rel}", str(exc))
            continue
        total += len(out[rel])
        if total > MAX_SOURCE:
            ledger.fail(SRC, f"more than {MAX_SOURCE >> 20} MiB of source: not read further")
            break
    return out


def _git(*args, env=None, data: bytes | None = None) -> tuple[int, bytes]:
    try:
        out = subprocess.run(["git", "-C", str(REPO), *args], input=data, capture_output=True, timeout=60,
                             env={**os.environ, "GIT_CONFIG_NOSYSTEM": "1", **(env or {})})
        return out.returncode, out.stdout
    except (OSError, subprocess.SubprocessError):
        return 1, b""


def blob_id(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def commit_tree(commit: str, patch: bytes | None) -> tuple[dict[str, str] | None, str]:
    """(path -> git blob id of every file of ``commit`` under the snapshot's paths, with
    ``patch`` applied; "") or (None, why not)."""
    if not re.fullmatch(r"[0-9a-f]{40}", commit or ""):
        return None, f"no commit named (git_commit {shown(repr(commit), 50)})"
    if _git("cat-file", "-e", f"{commit}^{{commit}}")[0] != 0:
        return None, f"commit {commit[:12]} is not in this checkout's repository"
    rc, objects = _git("rev-parse", "--path-format=absolute", "--git-path", "objects")
    if rc != 0:
        return None, "this checkout's repository cannot be read"
    with tempfile.TemporaryDirectory(prefix="wmr_exp_verify_git_") as tmp:
        env = {"GIT_INDEX_FILE": str(Path(tmp) / "index"), "GIT_OBJECT_DIRECTORY": str(Path(tmp) / "objects"),
               "GIT_ALTERNATE_OBJECT_DIRECTORIES": objects.decode().strip()}
        (Path(tmp) / "objects").mkdir()
        if _git("read-tree", commit, env=env)[0] != 0:
            return None, f"commit {commit[:12]} cannot be read"
        if patch is not None:
            (Path(tmp) / "diff.patch").write_bytes(patch)
            if _git("apply", "--cached", "--whitespace=nowarn", str(Path(tmp) / "diff.patch"), env=env)[0] != 0:
                return {}, f"{PATCH} does not apply to commit {commit[:12]}"
        rc, listing = _git("ls-files", "-s", "-z", "--", *envinfo.CODE_PATHS, "README.md", env=env)
    if rc != 0:
        return None, f"commit {commit[:12]} cannot be listed"
    tree = {}
    for entry in listing.split(b"\0"):
        if entry:
            meta, path = entry.split(b"\t", 1)
            if meta.startswith(b"120000"):  # a symbolic link (wmr_exp/conf -> ../conf): its files are listed
                continue
            tree[path.decode("utf-8", "replace")] = meta.split()[1].decode()
    return tree, ""


def _ours(rel: str) -> bytes | None:
    path = REPO / rel
    try:
        return path.read_bytes() if path.is_file() and not path.is_symlink() else None
    except OSError:
        return None


def check_files(src: dict[str, bytes], version: dict, root: Path, limits: Limits, code_ok: bool,
                ledger: Ledger) -> str:
    """Each snapshot file against the commit (with the patch) or this checkout; returns one line
    saying what the snapshot was compared with."""
    commit = str(version.get("git_commit", ""))
    patch = None
    if version.get("git_dirty") is True:
        try:
            patch = read_inside(root, PATCH, limits.max_text)
        except Unsafe as exc:
            ledger.fail(PATCH, f"git_dirty is true, but {exc}")
    tree, why = commit_tree(commit, patch)
    if tree == {}:
        ledger.fail(PATCH, why)
        tree = None
    untracked = set()
    try:
        untracked = set(read_inside(root, UNTRACKED, limits.max_text).decode("utf-8", "replace").splitlines())
    except Unsafe:
        pass
    counts = Counter()
    for rel, data in sorted(src.items()):
        name = f"{SRC}/{rel}"
        if tree is not None and rel in tree:
            if blob_id(data) == tree[rel]:
                ledger.ok(name, f"as in commit {commit[:12]}" + (" with code/diff.patch" if patch else ""))
                counts["commit"] += 1
            else:
                ledger.fail(name, f"differs from commit {commit[:12]}" + (" with code/diff.patch" if patch else ""))
                counts["differ"] += 1
        elif tree is not None and rel not in untracked:
            ledger.fail(name, f"not in commit {commit[:12]}, nor in {UNTRACKED} (the files the packing tree held "
                              "beyond it)")
            counts["added"] += 1
        elif _ours(rel) == data:
            ledger.ok(name, "the same as this checkout's" + (" (untracked when packed)" if rel in untracked else ""))
            counts["checkout"] += 1
        elif rel.startswith("wmr_exp/") and is_run_code(rel[len("wmr_exp/"):]) and code_ok:
            ledger.ok(name, "run code: its hash is every run's code hash")
            counts["run code"] += 1
        else:
            where = f"not in commit {commit[:12]}" if tree is not None else why
            ledger.skip(name, f"{where}, and not the same as this checkout's: check out the commit the runs name "
                              "and verify from there")
            counts["not verified"] += 1
    if tree is not None:
        for rel in sorted(set(tree) - set(src))[:200]:
            ledger.fail(f"{SRC}/{rel}", f"in commit {commit[:12]}, left out of the archive")
            counts["left out"] += 1
        for name in (PATCH, UNTRACKED):
            ledger.ok(name, f"applied to commit {commit[:12]}" if name == PATCH
                      else "names the files not in the commit")
    elif patch is not None:
        ledger.skip(PATCH, f"{why}: not applied")
    against = f"commit {commit[:12]}" + (" + code/diff.patch" if patch else "") if tree is not None else \
        f"this checkout ({why})"
    return f"{len(src)} files against {against}: " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))


def loop_hashes(root: Path, limits: Limits, ledger: Ledger) -> dict[str, str]:
    """sha256 (as ``registry.loop_source_hash``) of each top-level package in ``code/loops/``."""
    if not (root / LOOPS).is_dir() or (root / LOOPS).is_symlink():
        return {}
    files, odd = walk_files(root / LOOPS)
    for rel, why in odd.items():
        ledger.fail(f"{LOOPS}/{rel}", why)
    groups: dict[str, list] = {}
    for rel in sorted(files):
        try:
            groups.setdefault(rel.split("/")[0].removesuffix(".py"), []).append(
                (rel, read_inside(root, f"{LOOPS}/{rel}", limits.max_text)))
        except Unsafe as exc:
            ledger.fail(f"{LOOPS}/{rel}", str(exc))
    return {top: digest(parts) for top, parts in groups.items()}


def snapshot_version(src: dict[str, bytes]) -> str | None:
    """The package version the snapshot states: its pyproject.toml's, or, for the source of a
    wheel (no pyproject.toml), the ``__version__ = "..."`` line of its wmr_exp/__init__.py (read,
    never run)."""
    if "pyproject.toml" not in src:
        m = re.search(rb'^__version__ = "([^"\n]{1,40})"$', src.get("wmr_exp/__init__.py", b""), re.M)
        return m.group(1).decode("utf-8", "replace") if m else None
    try:
        return tomllib.loads(src["pyproject.toml"].decode("utf-8", "replace")).get("project", {}).get("version")
    except tomllib.TOMLDecodeError:
        return None


def check_version(version: dict, src: dict[str, bytes], snap: str, runs: dict[str, RunView], loops: dict[str, str],
                  ledger: Ledger) -> None:
    """``code/version.json`` field by field against what the archive holds."""
    problems = []
    provs = [v.prov or {} for v in runs.values()]
    hashes = Counter(p.get("code_hash", "") or "unknown" for p in provs)
    package = snapshot_version(src)
    expect = {"snapshot_code_hash": snap, "code_hash": snap, "package_version": package,
              "snapshot_is_the_code_of_every_run": set(hashes) == {snap},
              "runs": {"code_hashes": dict(hashes),
                       "git_commits": dict(Counter(p.get("git_commit", "") or "unknown" for p in provs))},
              "git_dirty": PATCH in ledger.files, "note": NOTE}
    for key, want in expect.items():
        if version.get(key) != want:
            problems.append(f"{key} is {shown(repr(version.get(key)), 60)}, the archive gives {shown(repr(want), 60)}")
    stated = version.get("loops") if isinstance(version.get("loops"), dict) else {}
    for module, info in stated.items():
        h = loops.get(str(module).partition(".")[0])
        if not isinstance(info, dict) or info.get("sha256") != h:
            problems.append(f"loops: {shown(module, 40)}'s sha256 is not that of its sources in {LOOPS}/")
    for v in runs.values():
        for part in ("loop_outer", "loop_inner"):
            text = str((v.prov or {}).get(part, ""))
            m = re.search(r"\(([\w.]+), sha256 ([0-9a-f]*)\)", text)
            if text and (not m or loops.get(m.group(1).partition(".")[0]) != m.group(2)):
                problems.append(f"{shown(v.path, 60)}: its {part} sources are not the ones in {LOOPS}/")
    for p in problems:
        ledger.fail(VERSION, p)
    for name in ledger.files:
        if name.startswith(LOOPS + "/"):
            ledger.ok(name, "hashes to the loop sources the runs' provenance names")
    ledger.ok(VERSION, "every field re-derived from the snapshot and the runs' provenance (git_describe: the "
                       "packing tree's description, a record)")
