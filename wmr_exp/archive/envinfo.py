"""The environment and code version, as an archive records them and a verifier compares them."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata
from pathlib import Path

from ..experiment.identity import code_hash
from ..experiment.provenance import (NUMERIC_PACKAGES, OTHER_PACKAGES, code_version,  # noqa: F401 - re-exported
                                     environment, git, package_version)
from ..paths import SOURCE_DIR as REPO

# environment keys that decide between exact and toleranced comparison (besides the code hash)
NUMERIC_KEYS = ("python", "implementation", "machine", "libc", "cpu", "cpu_features_sha256",
                *(f"packages.{p}" for p in NUMERIC_PACKAGES))
CODE_PATHS = ("wmr_exp", "hydra_plugins", "conf", "pyproject.toml", "report_templates")


def pip_freeze() -> str:
    """``pip freeze`` of this interpreter (falls back to the installed distributions)."""
    try:
        out = subprocess.run([sys.executable, "-m", "pip", "freeze", "--all", "--disable-pip-version-check"],
                             capture_output=True, text=True, timeout=120)
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout
    except (OSError, subprocess.SubprocessError):
        pass
    dists = sorted({f"{d.metadata['Name']}=={d.version}" for d in metadata.distributions()}, key=str.lower)
    return "# pip unavailable: installed distributions\n" + "\n".join(dists) + "\n"


def flat(env: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in env.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def differences(archived: dict, now: dict, keys=None) -> list[tuple[str, str, str]]:
    """(key, archived, now) for every key whose value differs (``keys``: only those)."""
    a, b = flat(archived), flat(now)
    keys = keys if keys is not None else sorted(set(a) | set(b))
    return [(k, str(a.get(k, "absent")), str(b.get(k, "absent"))) for k in keys
            if str(a.get(k, "absent")) != str(b.get(k, "absent"))]


def code_state() -> dict:
    """Commit, dirty flag, code hash and, when dirty, the diff and the untracked files."""
    cv = code_version()
    rc, describe = git("describe", "--always", "--dirty", "--tags")
    paths = [p for p in (*CODE_PATHS, "README.md") if (REPO / p).exists()]
    diff = untracked = ""
    _, status = git("status", "--porcelain", "--", *paths)  # every path the snapshot holds, not only the run's
    dirty = bool(status.strip()) and cv["git_commit"] != "unknown"
    if dirty:
        _, diff = git("diff", "HEAD", "--binary", "--", *paths)
    listed, tracked = git("ls-files", "-z", "--", *paths)  # what the snapshot holds beyond the commit, ignored too
    if listed == 0 and cv["git_commit"] != "unknown":
        untracked = "".join(f"{rel}\n" for rel in sorted(set(source_files()) - set(tracked.split("\0"))))
    return {"git_commit": cv["git_commit"], "git_dirty": dirty,
            "git_describe": describe.strip() if rc == 0 else "unknown",
            "code_hash": code_hash(), "package_version": package_version("wmr_exp"),
            "diff": diff, "untracked": untracked}


def source_files() -> dict[str, Path]:
    """The source tree a run depends on (package, its Hydra sweeper plugin, configs, templates,
    pyproject), by relative path."""
    files = {}
    for top in CODE_PATHS + ("README.md",):
        root = REPO / top
        if root.is_file():
            files[top] = root
        elif root.is_dir():
            for p in sorted(root.rglob("*")):
                rel = p.relative_to(REPO)
                if p.is_file() and "__pycache__" not in rel.parts and not p.name.endswith((".pyc", ".tmp")):
                    files[rel.as_posix()] = p
    return files


def snapshot_code_hash(files: dict[str, bytes]) -> str:
    """``wmr_exp.experiment.identity.code_hash`` computed over a snapshot (keys: paths like ``wmr_exp/experiment/runner.py``)."""
    from ..experiment.identity import hash_sources

    return hash_sources({r[len("wmr_exp/"):]: b for r, b in files.items() if r.startswith("wmr_exp/")})