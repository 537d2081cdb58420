"""Batches and pipelines: --jobs, --keep-going, exit codes, determinism, make programs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.cli import invoke
from support.export import axis_spec, crane_spec, write
from support.paper import ROOT

from gltrack.cli import app, main

ROBOT = ROOT / "specs" / "paper-crane-robot.yaml"


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_outputs_are_byte_identical_across_runs_and_processes(tmp_path):
    plain = write(tmp_path, crane_spec(name="plain"), "plain.yaml")
    assert invoke("compile", ROBOT, plain, "--out", tmp_path / "a", "--quiet").code == 0
    assert invoke("compile", ROBOT, plain, "--out", tmp_path / "b", "--quiet", "--jobs", "2").code == 0
    a, b = _tree(tmp_path / "a"), _tree(tmp_path / "b")
    assert set(a) == {f"{d}/{f}" for d in ("paper-crane-robot",) for f in (
        "setpoints.csv", "setpoints.json", "cam.csv", "joint_trajectory.yaml", "multi_dof_trajectory.yaml",
        "program.script", "report.json", "trajectory.csv", "spec.yaml")} | {
        f"plain/{f}" for f in ("setpoints.csv", "setpoints.json", "report.json", "trajectory.csv", "spec.yaml")}
    assert a == b
    # no machine paths, timestamps or run times in the files
    for name, data in a.items():
        text = data.decode()
        assert str(tmp_path) not in text and str(ROOT) not in text, name
        assert "elapsed" not in text and "timestamp" not in text, name


def _specs(tmp_path: Path) -> list[Path]:
    good1 = write(tmp_path, axis_spec(name="good1"), "good1.yaml")
    bad = write(tmp_path, axis_spec(name="bad") + "bogus: 1\n", "bad.yaml")
    viol = write(tmp_path, crane_spec(name="viol", limits="{velocity: 0.1}"), "viol.yaml")
    good2 = write(tmp_path, axis_spec(name="good2"), "good2.yaml")
    bad2 = write(tmp_path, "model: {type: crane2d}\n", "bad2.yaml")
    return [good1, bad, viol, good2, bad2]


@pytest.mark.parametrize("jobs", ["1", "3"])
def test_keep_going_reports_everything_in_input_order(tmp_path, monkeypatch, jobs):
    monkeypatch.chdir(tmp_path)  # short relative paths: the table does not wrap them
    specs = [p.relative_to(tmp_path) for p in _specs(tmp_path)]
    out = tmp_path / "out"
    captured = invoke("compile", *specs, "--out", out, "--keep-going", "--jobs", jobs)
    code = captured.code
    assert code == 2  # the worst: invalid input beats a limit violation
    assert sorted(p.name for p in out.iterdir()) == ["good1", "good2", "viol"]
    lines = [ln for ln in captured.stderr.splitlines() if ln.startswith("gltrack: error:")]
    assert "bad.yaml" in lines[0] and "unknown key" in lines[0]
    assert "viol.yaml: limit violated" in lines[1]
    assert "bad2.yaml" in lines[-1]
    table = captured.stdout
    order = [table.index(s) for s in ("good1", "bad.yaml", "viol", "good2", "bad2.yaml")]
    assert order == sorted(order)


def test_without_keep_going_the_batch_stops_at_the_first_bad_spec(tmp_path):
    specs = _specs(tmp_path)
    out = tmp_path / "out"
    assert invoke("compile", *specs, "--out", out, "--quiet").code == 2
    assert sorted(p.name for p in out.iterdir()) == ["good1"]
    # a violation alone: exit 1, files written, the batch goes on
    assert invoke("compile", specs[2], specs[3], "--out", out, "--quiet").code == 1
    assert (out / "viol" / "setpoints.csv").exists() and (out / "good2").exists()


def test_jobs_validation_and_progress_bar_on_a_terminal(tmp_path, capsys, monkeypatch):
    r = invoke("compile", ROBOT, "--jobs", "-1", "--out", tmp_path)
    assert r.code == 2 and "--jobs must be >= 0" in r.stderr
    specs = [write(tmp_path, axis_spec(name=f"s{i}"), f"s{i}.yaml") for i in range(4)]
    # non-terminal: no progress output at all
    r = invoke("compile", *specs, "--out", tmp_path / "o1", "--quiet")
    assert r.code == 0 and r.stderr == ""
    # a terminal: the bar runs on stderr and the results are unchanged (main itself, not invoke:
    # the fake terminal is capsys's sys.stderr, which invoke would replace)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main(["compile", *map(str, specs), "--out", str(tmp_path / "o2"), "--jobs", "2"]) == 0
    out = capsys.readouterr().out
    assert all(f"s{i}" in out for i in range(4))
    assert _tree(tmp_path / "o1") == _tree(tmp_path / "o2")


# --------------------------------------------------------------------------------------------
def _has_check() -> bool:
    return any(c.name == "check" for c in app.registered_commands)


@pytest.fixture
def fake_venv(tmp_path):
    """A .venv stand-in whose gltrack runs this checkout (no install, no network)."""
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    os.symlink(sys.executable, venv / "bin" / "python")
    shim = venv / "bin" / "gltrack"
    shim.write_text(f'#!/bin/sh\nPYTHONPATH="{ROOT}" exec "{sys.executable}" -c '
                    f'"from gltrack.cli import run; run()" "$@"\n')
    shim.chmod(0o755)
    (venv / ".installed").touch()
    stamp = (ROOT / "pyproject.toml").stat().st_mtime + 1  # newer than pyproject.toml, not in the future
    os.utime(venv / ".installed", (stamp, stamp))
    return venv


def _make(venv, specdir, out, *extra):
    cmd = ["make", "-C", str(ROOT), "programs", f"VENV={venv}", f"SPECDIR={specdir}", f"OUT={out}", *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_programs_rebuilds_only_changed_specs(tmp_path, fake_venv):
    specdir = tmp_path / "specs"
    specdir.mkdir()
    past = time.time() - 100
    for nm in ("a1", "a2", "a3"):
        os.utime(write(specdir, axis_spec(name=nm), f"{nm}.yaml"), (past, past))
    out = tmp_path / "out"
    check = [] if _has_check() else ["CHECK=echo CHECKED"]
    r = _make(fake_venv, specdir, out, "-j3", *check)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("gltrack compile") == 3
    for nm in ("a1", "a2", "a3"):
        assert (out / nm / "report.json").exists()
    if check:
        assert all(f"CHECKED {out}/{nm}" in r.stdout for nm in ("a1", "a2", "a3"))
    # nothing changed: nothing compiled, the gate still runs
    r = _make(fake_venv, specdir, out, "-j3", *check)
    assert r.returncode == 0 and "gltrack compile" not in r.stdout
    # one spec changed: only it is rebuilt
    time.sleep(0.05)
    os.utime(specdir / "a2.yaml")  # now: newer than its outputs
    before = {nm: (out / nm / "report.json").stat().st_mtime_ns for nm in ("a1", "a3")}
    r = _make(fake_venv, specdir, out, "-j3", *check)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("gltrack compile") == 1 and "a2.yaml" in r.stdout
    assert before == {nm: (out / nm / "report.json").stat().st_mtime_ns for nm in ("a1", "a3")}


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_programs_gates_and_refuses_a_misnamed_spec(tmp_path, fake_venv):
    specdir = tmp_path / "specs"
    specdir.mkdir()
    write(specdir, crane_spec(name="viol", limits="{velocity: 0.1}"), "viol.yaml")
    out = tmp_path / "out"
    # a limit violation writes the folder; the check step decides
    r = _make(fake_venv, specdir, out, "CHECK=false")
    assert (out / "viol" / "report.json").exists()
    assert r.returncode != 0 and f"gltrack check {out}/viol" in r.stdout
    write(specdir, axis_spec(name="other"), "misnamed.yaml")
    r = _make(fake_venv, specdir, out, "CHECK=true")
    assert r.returncode != 0 and "needs the spec's name: to equal its file name" in r.stderr
    # an invalid spec fails the build
    (specdir / "misnamed.yaml").write_text("model: 1\n")
    r = _make(fake_venv, specdir, out, "CHECK=true")
    assert r.returncode != 0 and "misnamed.yaml" in r.stderr
