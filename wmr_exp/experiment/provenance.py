"""Provenance: the code version and the environment of this process, captured once, in one
place. A run records it in provenance.json and its MCAP; an archive records it in full and a
verifier compares it with its own."""

from __future__ import annotations

import functools
import hashlib
import platform
import socket
import subprocess
import sys
import zlib
from importlib import metadata
from pathlib import Path

from ..paths import REPO_DIR as REPO  # None for a wheel: no git commit to record
# packages whose version can change the numbers a run computes
NUMERIC_PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "pandas", "pyarrow")
# recorded too, for the record only
OTHER_PACKAGES = ("wmr_exp", "hydra-core", "omegaconf", "mcap", "rocrate", "matplotlib", "jinja2", "weasyprint")


def git(*args: str, timeout: float = 30) -> tuple[int, str]:
    """(return code, stdout) of ``git -C REPO args``; (1, "") where git is unavailable."""
    if REPO is None:
        return 1, ""
    try:
        out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, timeout=timeout)
        return out.returncode, out.stdout.decode("utf-8", "replace")
    except (OSError, subprocess.SubprocessError):
        return 1, ""


@functools.lru_cache(maxsize=1)
def code_version() -> dict[str, str]:
    """Git commit and dirty flag of the source tree ("unknown" outside a checkout)."""
    rc, commit = git("rev-parse", "HEAD")
    _, status = git("status", "--porcelain", "--", "wmr_exp", "conf", "pyproject.toml")
    return {"git_commit": commit.strip() if rc == 0 and commit.strip() else "unknown",
            "git_dirty": "true" if status.strip() else "false"}


def package_version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "absent"


def _cpu() -> tuple[str, str]:
    """LLVM's name and feature set of the host CPU (what Numba compiles for)."""
    try:
        import llvmlite.binding as ll

        features = ll.get_host_cpu_features().flatten()
        return ll.get_host_cpu_name(), hashlib.sha256(features.encode()).hexdigest()
    except Exception:  # noqa: BLE001 - best effort
        return platform.processor() or "unknown", "unknown"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


@functools.lru_cache(maxsize=1)
def _environment() -> dict:
    libc = " ".join(x for x in platform.libc_ver() if x) or "unknown"
    cpu, features = _cpu()
    return {
        "python": platform.python_version(),
        "python_build": sys.version,
        "implementation": platform.python_implementation(),
        "executable": sys.executable,
        "platform": platform.platform(),
        "system": platform.system(),
        "machine": platform.machine(),
        "libc": libc,
        "host": socket.gethostname(),
        "cpu": cpu,
        "cpu_features_sha256": features,
        "cpu_model": _cpu_model(),
        "zlib": zlib.ZLIB_RUNTIME_VERSION,
        "packages": {name: package_version(name) for name in (*NUMERIC_PACKAGES, *OTHER_PACKAGES)},
    }


def environment() -> dict:
    """Python, platform, CPU and package versions of this process (a fresh copy)."""
    env = dict(_environment())
    env["packages"] = dict(env["packages"])
    return env


def provenance(seed: int, overrides: list[str]) -> dict[str, str]:
    """The provenance record of one run (str -> str, as MCAP metadata wants)."""
    env = _environment()
    flat = {k: str(v) for k, v in env.items() if k != "packages"}
    flat.update({f"version_{name}": v for name, v in env["packages"].items()})
    return {**code_version(), **flat, "seed": str(seed), "overrides": " ".join(overrides),
            "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])}
