"""The environment and code version, as an archive records them and a verifier compares them."""

from __future__ import annotations

import hashlib
import platform
import socket
import subprocess
import sys
import zlib
from importlib import metadata
from pathlib import Path

from ..experiment.identity import code_hash
from ..experiment.provenance import REPO, code_version

# packages whose version can change the numbers a run computes
NUMERIC_PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "pandas", "pyarrow")
# recorded too, for the record only
OTHER_PACKAGES = ("wmr_exp", "hydra-core", "omegaconf", "mcap", "rocrate", "matplotlib", "jinja2", "weasyprint")
# environment keys that decide between exact and toleranced comparison (besides the code hash)
NUMERIC_KEYS = ("python", "implementation", "machine", "libc", "cpu", "cpu_features_sha256",
                *(f"packages.{p}" for p in NUMERIC_PACKAGES))
CODE_PATHS = ("wmr_exp", "hydra_plugins", "conf", "pyproject.toml", "report_templates")


def _version(name: str) -> str:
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


def environment() -> dict:
    """Python, platform, CPU and package versions of this process."""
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
        "packages": {name: _version(name) for name in (*NUMERIC_PACKAGES, *OTHER_PACKAGES)},
    }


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


def _git(*args: str) -> tuple[int, str]:
    try:
        out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, timeout=30)
        return out.returncode, out.stdout.decode("utf-8", "replace")
    except (OSError, subprocess.SubprocessError):
        return 1, ""


def code_state() -> dict:
    """Commit, dirty flag, code hash and, when dirty, the diff and the untracked files."""
    cv = code_version()
    rc, describe = _git("describe", "--always", "--dirty", "--tags")
    paths = [p for p in CODE_PATHS if (REPO / p).exists()]
    diff = untracked = ""
    if cv["git_dirty"] == "true":
        _, diff = _git("diff", "HEAD", "--binary", "--", *paths)
        _, untracked = _git("ls-files", "--others", "--exclude-standard", "--", *paths)
    return {"git_commit": cv["git_commit"], "git_dirty": cv["git_dirty"] == "true",
            "git_describe": describe.strip() if rc == 0 else "unknown",
            "code_hash": code_hash(), "package_version": _version("wmr_exp"),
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