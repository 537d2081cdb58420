"""gltrack check (the gate), and seeded random systems with random limits end to end."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
from support.cli import invoke
from support.limits import paper_spec, read_setpoints
from support.paper import ROOT


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gate")
    spec = paper_spec(tmp, "pc", "{mu1: 0.5e-3, mu2: 0.5e-3}", "{velocity: 1.0, acceleration: 8.0}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp / "out"), "-q")
    assert code == 0, err
    return tmp / "out" / "pc"


def copy(folder, tmp_path):
    dst = tmp_path / "pc"
    shutil.copytree(folder, dst)
    return dst


def edit_csv(folder, row, col, value):
    path = folder / "setpoints.csv"
    lines = path.read_text().splitlines()
    parts = lines[row + 1].split(",")
    parts[col] = repr(float(value))
    lines[row + 1] = ",".join(parts)
    path.write_text("\n".join(lines) + "\n")


def test_ok(written):
    code, out, err = invoke("check", str(written))
    assert code == 0, out + err
    assert "OK: 8 limit checks (per-axis; written columns exactly, central differences" in out


def test_column_violation(written, tmp_path):
    f = copy(written, tmp_path)
    edit_csv(f, 100, 3, 1.25)  # xT_vel
    code, out, _ = invoke("check", str(f))
    assert code == 1
    assert out.strip() == f"{f}: velocity xT: column xT_vel peak 1.25 > limit 1 at k=100 (t=2 s)"


def test_finite_difference_violation(written, tmp_path):
    f = copy(written, tmp_path)
    header, data = read_setpoints(f)
    edit_csv(f, 150, 2, data[150, 2] + 0.01)  # a 1 cm step in the xT positions: huge acceleration
    code, out, _ = invoke("check", str(f))
    assert code == 1
    lines = out.strip().splitlines()
    assert any("acceleration xT: central difference of xT peak" in ln and "k=150" in ln for ln in lines)
    assert not any("column" in ln for ln in lines)


def test_tighter_limit_without_report(written, tmp_path):
    f = copy(written, tmp_path)
    (f / "report.json").unlink()
    spec = (f / "spec.yaml").read_text().replace("velocity: 1.0", "velocity: 0.3")
    (f / "spec.yaml").write_text(spec)
    code, out, _ = invoke("check", str(f))
    assert code == 1
    assert "velocity xT: column xT_vel peak" in out and "> limit 0.3" in out
    assert "velocity xT: central difference of xT peak" in out


def test_norm_mode(written, tmp_path):
    f = copy(written, tmp_path)
    (f / "report.json").unlink()
    spec = (f / "spec.yaml").read_text().replace("{velocity: 1.0, acceleration: 8.0}", "{velocity: 0.6, norm: true}")
    (f / "spec.yaml").write_text(spec)
    header, data = read_setpoints(f)
    speed = np.hypot(data[:, 3], data[:, 6])
    code, out, _ = invoke("check", str(f))
    assert (code == 1) == (speed.max() > 0.6)
    assert "velocity norm over the axes: columns *_vel peak" in out


def test_position_violation(written, tmp_path):
    f = copy(written, tmp_path)
    (f / "report.json").unlink()
    spec = (f / "spec.yaml").read_text().replace("acceleration: 8.0}", "acceleration: 8.0, position: {yT: [-1, 0.15]}}")
    (f / "spec.yaml").write_text(spec)
    code, out, _ = invoke("check", str(f))
    assert code == 1 and "position yT: position" in out and "outside [-1, 0.15]" in out


@pytest.mark.parametrize("damage, message", [
    ("rmdir", "no such output folder"),
    ("nospec", "no spec.yaml"),
    ("nocsv", "no setpoints.csv"),
    ("header", "setpoints.csv: header must be k,t then"),
    ("nan", "setpoints.csv:3: non-finite value"),
    ("text", "setpoints.csv:3: not a number"),
    ("ragged", "setpoints.csv:3: 7 fields, expected 8"),
    ("hash", "spec.yaml is not the spec report.json was computed from"),
    ("badspec", "spec.yaml is not a valid spec"),
    ("dt", "column t is not k * dt"),
])
def test_corrupt_folder_is_exit_2(written, tmp_path, damage, message):
    f = copy(written, tmp_path)
    csv = f / "setpoints.csv"
    lines = csv.read_text().splitlines()
    if damage == "rmdir":
        shutil.rmtree(f)
    elif damage == "nospec":
        (f / "spec.yaml").unlink()
    elif damage == "nocsv":
        csv.unlink()
    elif damage == "header":
        csv.write_text("\n".join(["k,t,a,b,c,d"] + lines[1:]) + "\n")
    elif damage in ("nan", "text", "ragged"):
        parts = lines[2].split(",")
        if damage == "ragged":
            parts = parts[:-1]
        else:
            parts[4] = "nan" if damage == "nan" else "x"
        lines[2] = ",".join(parts)
        csv.write_text("\n".join(lines) + "\n")
    elif damage == "hash":
        (f / "spec.yaml").write_text((f / "spec.yaml").read_text() + "# edited\n")
    elif damage == "badspec":
        (f / "report.json").unlink()
        (f / "spec.yaml").write_text("model: 3\n")
    elif damage == "dt":
        (f / "report.json").unlink()
        (f / "spec.yaml").write_text((f / "spec.yaml").read_text().replace("dt: 0.02", "dt: 0.01"))
    code, out, err = invoke("check", str(f))
    assert code == 2, out + err
    assert message in err and err.count("\n") == 1, err


def test_bad_fd_tol(written):
    code, _, err = invoke("check", str(written), "--fd-tol", "2")
    assert code == 2 and "--fd-tol must be in [0, 1)" in err


def test_gate_does_not_import_the_solver(written):
    code = ("import sys\nfrom gltrack.verify.gate import check_folder\n"
            f"r = check_folder({str(written)!r})\nassert r.ok\n"
            "bad = [m for m in ('gltrack.gls.driver', 'gltrack.gls.banded', 'gltrack.gls.sparse', "
            "'gltrack.core.diffmat', 'gltrack.compile.compiler', 'gltrack.limits.hard') "
            "if m in sys.modules]\nassert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=str(ROOT))


# ---- seeded random stable systems with random limits --------------------------------


def random_spec(rng, tmp, i, mode):
    """A random stable SISO/MIMO linear system tracking a random path, random limits."""
    p = int(rng.integers(2, 4))
    q = int(rng.integers(1, 3))
    while True:
        A = rng.normal(size=(p, p))
        ev = np.linalg.eigvals(A)
        A = A - (ev.real.max() + rng.uniform(0.3, 2.0)) * np.eye(p)  # stable
        B = rng.normal(size=(p, q))
        C = rng.normal(size=(1, p))
        if np.linalg.matrix_rank(np.block([[A, B], [C, np.zeros((1, q))]])) == p + 1:
            break
    wp = np.round(np.cumsum(rng.uniform(0.2, 1.0, size=3) * rng.choice([-1, 1], size=3)), 3)
    waypoints = [[0.0]] + [[float(w)] for w in wp]
    fmt = lambda M: "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in M) + "]"  # noqa: E731
    states = ", ".join(f"s{j}" for j in range(p))
    inputs = ", ".join(f"u{j}" for j in range(q))
    vel = float(rng.uniform(0.3, 3.0))
    acc = float(rng.uniform(1.0, 20.0))
    if mode == "hard":
        weights = "{mu1: 1.0e-3, mu2: 1.0e-3}"
        limits = f"{{velocity: {vel!r}, acceleration: {acc!r}, enforce: hard}}"
    else:
        weights = "auto"
        limits = f"{{velocity: {vel!r}, acceleration: {acc!r}}}"
    text = (f"name: rnd{i}-{mode}\nmodel:\n  type: linear\n  states: [{states}]\n  inputs: [{inputs}]\n"
            f"  A: {fmt(A)}\n  B: {fmt(B)}\n  outputs: {fmt(C)}\n"
            f"reference: {{dt: 0.02, dwell: 1.0, waypoints: {waypoints}, speeds: {float(rng.uniform(0.2, 0.6))!r}}}\n"
            f"weights: {weights}\nlimits: {limits}\n")
    path = tmp / f"rnd{i}-{mode}.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("mode", ["auto", "hard"])
def test_random_systems_meet_limits_or_say_so(tmp_path, mode):
    rng = np.random.default_rng(20240 + (mode == "hard"))
    outcomes = []
    for i in range(6):
        spec = random_spec(rng, tmp_path, i, mode)
        code, out, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
        folder = tmp_path / "out" / spec.stem
        if code == 0:
            gcode, gout, gerr = invoke("check", str(folder))
            assert gcode == 0, (spec.read_text(), gout, gerr)
        else:
            # it says it cannot: exit 1 with a one-line reason naming a limit (or exit 3: the
            # solve itself failed), and no files
            assert code in (1, 3), (spec.read_text(), err)
            reasons = ("cannot be met",) if code == 1 else ("could be solved accurately", "unreliable")
            assert any(r in err for r in reasons), err
            assert err.count("\n") == 1 and not folder.exists(), err
        outcomes.append(code)
    assert 0 in outcomes  # the sample is not vacuous


@pytest.mark.parametrize("units", ["{length: m, time: s}", "{length: mm, time: ms}", "{length: mm, time: s}"])
def test_exported_stream_on_the_controller_cycle_is_gated(tmp_path, units):
    """With an export block, setpoints.csv is the resampled stream (t = k * cycle) in the
    export's units: the gate converts to SI and checks the stream, and still catches a
    violation written in mm."""
    text = (ROOT / "specs" / "paper-crane-robot.yaml").read_text()
    text = text.replace("name: paper-crane-robot", "name: r").replace("  units: {length: m, time: s}",
                                                                       f"  units: {units}")
    spec = tmp_path / "r.yaml"
    spec.write_text(text)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    folder = tmp_path / "out" / "r"
    code, out, err = invoke("check", str(folder))
    assert code == 0, (out, err)
    tight = text.replace("limits: {velocity: 1.0, acceleration: 8.0}", "limits: {velocity: 0.6, acceleration: 8.0}")
    (folder / "spec.yaml").write_text(tight)
    (folder / "report.json").unlink()  # the hash check would (rightly) refuse the edited spec
    code, out, err = invoke("check", str(folder))
    assert code == 1 and "velocity xT" in out and "0.66" in out, (out, err)
