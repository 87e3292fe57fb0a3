"""The manual builds with ``mkdocs build --strict`` (what ``make docs`` runs): every link and
anchor resolves, and the reference tables generated from the code are on their pages."""

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from wmr_exp.core.metrics import METRICS
from wmr_exp.core.controllers.registry import all_loops

ROOT = Path(__file__).resolve().parent.parent


def test_the_manual_builds_strictly_with_the_generated_reference(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", tmp_path / "site"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    site = tmp_path / "site"
    metrics = (site / "reference" / "metrics" / "index.html").read_text()
    for m in METRICS.values():  # every registered metric, with its unit
        assert re.search(rf"<code>{m.name}</code></td>\s*<td>[^<]*</td>\s*<td>{re.escape(m.unit)}</td>", metrics), m.name
    config = (site / "reference" / "config" / "index.html").read_text()
    for loop in all_loops():  # every loop with parameters has its table; each is an option
        assert f"<code>{loop.name}</code>" in config, loop.name
        if dataclasses.fields(loop.params):
            assert f"controller/{loop.part}={loop.name}" in config, loop.name
    assert "<!-- generated:" not in config + metrics
    contract = (site / "reference" / "loop-contract" / "index.html").read_text()
    assert "u.omega_e" in contract and "u.dt" in contract
    assert (site / "guide" / "pipelines" / "index.html").is_file()  # from pipelines/README.md
