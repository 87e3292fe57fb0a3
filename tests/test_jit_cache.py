"""The compiled engine's disk cache: reused when nothing changed, invalidated by an edit to
any source file of the core (Numba alone only watches the engine's own file)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUN = ("from wmr_exp.experiment.config import validate; from wmr_exp.core.simulate import simulate;"
       "r = validate({'controller': {'outer': {'kind': 'paper'}, 'inner': {'kind': 'asmc'}},"
       " 'trajectory': {'kind': 'circle'}, 'sim': {'duration': 0.5}});"
       "print(repr(float(simulate(*r).series['x'][-1])))")


def final_x(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "src"), "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "NUMBA_DEBUG_CACHE": "1"}
    proc = subprocess.run([sys.executable, "-c", RUN], env=env, cwd=tmp_path, capture_output=True, text=True,
                          check=True)
    lines = proc.stdout.splitlines()
    loaded = any("data loaded" in ln and "simulate_kernel" in ln for ln in lines)
    return float(lines[-1]), loaded


@pytest.mark.slow
def test_engine_cache_reused_and_invalidated_by_an_edit_elsewhere_in_the_core(tmp_path):
    shutil.copytree(ROOT / "wmr_exp", tmp_path / "src" / "wmr_exp", ignore=shutil.ignore_patterns("__pycache__"))
    x_cold, loaded_cold = final_x(tmp_path)
    x_warm, loaded_warm = final_x(tmp_path)
    assert (loaded_cold, loaded_warm) == (False, True)
    assert x_warm == x_cold
    # halve the plant's forward speed in (4), in model.py (the engine lives in engine.py)
    model = tmp_path / "src" / "wmr_exp" / "core" / "model.py"
    text = model.read_text()
    assert text.count("return v * cos(theta), v * sin(theta), w,") == 1
    model.write_text(text.replace("return v * cos(theta), v * sin(theta), w,",
                                  "return 0.5 * v * cos(theta), 0.5 * v * sin(theta), w,"))
    x_edited, loaded_edited = final_x(tmp_path)
    assert not loaded_edited
    assert abs(x_edited - x_cold) > 1e-3
