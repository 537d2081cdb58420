"""make programs / make test on first contact (issue 12, section 2)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")

SPEC = """name: {name}
model:
  type: crane2d
  params: {{length: 1.316, mass: 0.419}}
reference: {{dt: 0.02, dwell: 1.0, waypoints: [[0, 0], [0.3, 0]], speeds: 0.5}}
weights: auto
limits: {{velocity: {vel}}}
"""


def fake_venv(tmp_path: Path) -> Path:
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    os.symlink(sys.executable, venv / "bin" / "python")
    shim = venv / "bin" / "gltrack"
    shim.write_text(f'#!/bin/sh\nPYTHONPATH="{ROOT}" exec "{sys.executable}" -c '
                    f'"from gltrack.cli import run; run()" "$@"\n')
    shim.chmod(0o755)
    stamp = (ROOT / "pyproject.toml").stat().st_mtime + 1
    for f in (".installed", ".installed-test"):
        (venv / f).touch()
        os.utime(venv / f, (stamp, stamp))
    return venv


def make(venv, *args, specdir=None, out=None):
    cmd = ["make", "-C", str(ROOT), *args, f"VENV={venv}"]
    if specdir:
        cmd += [f"SPECDIR={specdir}", f"OUT={out}", "CHECK=true"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_a_failed_compile_is_not_blamed_on_the_name(tmp_path):
    """weights: auto with a velocity limit below the path's speed: exit 1, nothing written;
    make says so, not that the name differs from the file name (it does not)."""
    venv = fake_venv(tmp_path)
    specdir = tmp_path / "specs"
    specdir.mkdir()
    (specdir / "slow.yaml").write_text(SPEC.format(name="slow", vel=0.1))
    r = make(venv, "programs", specdir=specdir, out=tmp_path / "out")
    assert r.returncode != 0
    assert "needs the spec's name" not in r.stderr, r.stderr
    assert "slow.yaml: gltrack compile exited 1 and wrote nothing: the limits cannot be met" in r.stderr, r.stderr
    assert "cannot be met" in r.stderr.splitlines()[0], r.stderr
    # a real name mismatch still says so
    (specdir / "slow.yaml").write_text(SPEC.format(name="fast", vel=1.0))
    r = make(venv, "programs", specdir=specdir, out=tmp_path / "out")
    assert r.returncode != 0 and "make programs needs the spec's name: to equal its file name (slow)" in r.stderr


def test_make_test_never_touches_the_install_stamp_of_the_programs(tmp_path):
    """The recipe of .venv/.installed-test (dry run, forced) creates .installed only when it
    is missing: an unconditional touch would make every program out of date."""
    venv = fake_venv(tmp_path)
    r = make(venv, "-n", "-B", f"{venv}/.installed-test")
    assert r.returncode == 0, r.stderr
    touches = [ln for ln in r.stdout.splitlines() if ln.startswith("touch") or " touch " in ln]
    assert touches, r.stdout
    for ln in touches:
        assert f"{venv}/.installed " not in ln + " " or ln.startswith("test -f"), ln
