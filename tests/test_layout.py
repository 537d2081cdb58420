"""The code's shape is checked, not hoped for: the import-linter contracts of pyproject.toml
(the layers, no cycles) and ruff (tests, benchmarks and scripts included) both pass."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from support.paper import ROOT

BIN = Path(sys.executable).parent  # the virtual environment's bin, where pip put the tools


def run_tool(name: str, *args: str) -> subprocess.CompletedProcess:
    exe = BIN / name
    if not exe.exists():
        pytest.fail(f"{exe} is missing: install the test extra (pip install -e '.[test]')")
    return subprocess.run([str(exe), *args], cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                          capture_output=True, text=True, timeout=300)


def test_import_contracts_hold():
    r = run_tool("lint-imports", "--no-cache")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout, r.stdout


def test_ruff_is_clean():
    r = run_tool("ruff", "check", "--no-cache", "gltrack", "tests", "bench", "scripts")
    assert r.returncode == 0, r.stdout + r.stderr
