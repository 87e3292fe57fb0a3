"""Provenance of a run: code version, environment and invocation (captured once per process)."""

from __future__ import annotations

import functools
import platform
import socket
import subprocess
import sys
from importlib import metadata
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("wmr_exp", "numpy", "scipy", "numba", "pandas", "pyarrow", "hydra-core", "omegaconf", "mcap")


def _git(*args: str) -> str:
    try:
        out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=10)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


@functools.lru_cache(maxsize=1)
def code_version() -> dict[str, str]:
    """Git commit and dirty flag of the source tree ("unknown" outside a checkout)."""
    commit = _git("rev-parse", "HEAD") or "unknown"
    status = _git("status", "--porcelain", "--", "wmr_exp", "conf", "pyproject.toml")
    return {"git_commit": commit, "git_dirty": "true" if status else "false"}


@functools.lru_cache(maxsize=1)
def environment() -> dict[str, str]:
    """Python, platform, host and the versions of the packages that shape the numbers."""
    env = {"python": sys.version.split()[0], "platform": platform.platform(), "host": socket.gethostname()}
    for name in PACKAGES:
        try:
            env[f"version_{name}"] = metadata.version(name)
        except metadata.PackageNotFoundError:
            env[f"version_{name}"] = "absent"
    return env


def provenance(seed: int, overrides: list[str]) -> dict[str, str]:
    """The provenance record of one run (str -> str, as MCAP metadata wants)."""
    return {**code_version(), **environment(), "seed": str(seed),
            "overrides": " ".join(overrides), "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])}
