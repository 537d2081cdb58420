"""gltrack check covers every file a controller plays (issue 12, section 1).

Each exported format is tampered with (truncated, one value edited, a row dropped, columns
swapped, the file of another spec copied in) and the gate must fail naming the file: with
report.json untouched the manifest says the file changed (exit 2); with the manifest
resealed to match (as a careless tool would) the content checks alone must find it.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support.cli import run_cli
from support.gate import STREAMS, compile_pair, edit, reseal, tamper, truncate

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return compile_pair(tmp_path_factory.mktemp("tamper"))


def fresh(pair, tmp_path) -> Path:
    dst = tmp_path / "r"
    shutil.copytree(pair[0], dst)
    return dst


def check(folder: Path) -> tuple[int, list[str], list[str]]:
    code, out, err = run_cli("check", str(folder))
    strip = f"{folder}: "
    return (code, [ln.replace(strip, "", 1) for ln in out.splitlines()],
            [ln.removeprefix("gltrack: error: ").replace(strip, "", 1) for ln in err.splitlines()])


def test_untouched_folder_passes(pair):
    code, out, err = check(pair[0])
    assert code == 0 and not err, err
    assert out[0].startswith("OK: manifest, 6 streams (setpoints.csv, setpoints.json, cam.csv, "
                             "joint_trajectory.yaml, multi_dof_trajectory.yaml, program.script)"), out


def test_manifest_lists_every_other_file(pair):
    """Size, sha256 and (streams) sample count, first and last time, computed here from the
    files and the spec (1756 samples of 4 ms: the 7.02 s path)."""
    folder = pair[0]
    rep = json.loads((folder / "report.json").read_text())
    man = rep["manifest"]
    assert sorted(man) == sorted(p.name for p in folder.iterdir() if p.name != "report.json")
    for name, entry in man.items():
        data = (folder / name).read_bytes()
        assert entry["bytes"] == len(data) and entry["sha256"] == hashlib.sha256(data).hexdigest(), name
    for name in STREAMS:
        assert (man[name]["samples"], man[name]["t_first"], man[name]["t_last"]) == (1756, 0.0, 7.02), name
    n = len((folder / "trajectory.csv").read_text().splitlines()) - 1
    assert (man["trajectory.csv"]["samples"], man["trajectory.csv"]["t_last"]) == (n, round((n - 1) * 0.01, 12))
    assert "spec.yaml" in man and "samples" not in man["spec.yaml"]


# what the content checks alone say (manifest resealed): exit code and a fragment of the line
# naming the file
RESEALED = {
    "truncated": (2, {"setpoints.json": "not valid JSON", "program.script": "does not end with 'end'"},
                  "99 samples (t = 0 .. 0.392 s), expected 1756 (t = 0 .. 7.02 s on the 0.004 s cycle)"),
    "edited": (1, {}, "k=700 (t=2.8 s)"),
    "dropped": (2, {"setpoints.csv": "line 502: column k reads 501 where 500 follows 499",
                    "program.script": "textmsg says 1756 samples, the program has 1755"},
                "sample k=500 (t=2.004 s"),
    "swapped": (1, {}, "disagree"),
    "other-spec": (2, {"setpoints.csv": "1706 samples", "cam.csv": "1706 samples"}, "generated from another spec"),
}


@pytest.mark.parametrize("how", list(RESEALED))
@pytest.mark.parametrize("name", STREAMS)
def test_tampering_found_by_the_content_checks(pair, tmp_path, name, how):
    f = fresh(pair, tmp_path)
    tamper(f, name, how, pair[1])
    reseal(f)
    code, out, err = check(f)
    want, special, default = RESEALED[how]
    fragment = special.get(name, default)
    assert code == want, (out, err)
    lines = err + out
    if name == "setpoints.csv" and how == "swapped":
        # setpoints.csv is the reference: every other stream disagrees with it, naming both
        assert any(ln.startswith("setpoints.json: ") and "setpoints.csv has" in ln for ln in lines), lines
    else:
        assert any(ln.startswith(f"{name}: ") and fragment in ln for ln in lines), lines
    assert all(": " in ln and ln.split(": ")[0] in STREAMS for ln in lines), lines
    if how == "edited":  # the 1 mm step is an acceleration no controller can follow
        assert any(ln.startswith(f"{name}: acceleration ") and "central difference" in ln and "k=700" in ln
                   for ln in lines), lines


@pytest.mark.parametrize("name", STREAMS)
@pytest.mark.parametrize("how", ["edited", "dropped"])
def test_tampering_found_by_the_manifest(pair, tmp_path, name, how):
    f = fresh(pair, tmp_path)
    tamper(f, name, how, pair[1])
    code, out, err = check(f)
    assert code == 2
    assert err[0].startswith(f"{name}: changed since it was compiled: sha256 differs from report.json's manifest"), err


def test_missing_and_extra_exports(pair, tmp_path):
    f = fresh(pair, tmp_path)
    (f / "cam.csv").unlink()
    (f / "program-copy.script").write_text((f / "program.script").read_text())
    (f / "verify.json").write_text("{}\n")  # results of gltrack verify are not in the manifest
    code, out, err = check(f)
    assert code == 2
    assert err == ["cam.csv: missing (listed in report.json's manifest)",
                   "program-copy.script: not written by gltrack compile (an extra file, not in report.json's manifest)"]
    reseal(f)  # dropping it from the manifest does not help: the spec asks for it
    code, out, err = check(f)
    assert code == 2 and err[0] == "cam.csv: missing: spec.yaml asks for it and report.json's manifest lacks it", err


# ---- the three cases of the issue ----------------------------------------------------


@pytest.mark.parametrize("sealed", [False, True])
def test_setpoints_csv_cut_to_99_rows(pair, tmp_path, sealed):
    f = fresh(pair, tmp_path)
    truncate(f / "setpoints.csv", 99)
    if sealed:
        reseal(f)
    code, out, err = check(f)
    assert code == 2
    assert ("setpoints.csv: 99 samples (t = 0 .. 0.392 s), expected 1756 (t = 0 .. 7.02 s on the 0.004 s cycle): "
            "truncated: the path does not end") in err, err
    # and it does not end at rest at the last waypoint
    assert any(ln.startswith("setpoints.csv: sample k=98 (t=0.392 s, line 100): xT is") and "not at rest" in ln
               for ln in out), out


@pytest.mark.parametrize("sealed", [False, True])
def test_program_pose_moved_by_0_6_m(pair, tmp_path, sealed):
    f = fresh(pair, tmp_path)
    edit(f / "program.script", k=900, delta=0.6, axis=1)
    if sealed:
        reseal(f)
    code, out, err = check(f)
    assert code == (1 if sealed else 2), (out, err)
    lines = err + out
    assert any(ln.startswith("program.script: sample k=900 (t=3.6 s, line 1807): position of xT is") and
               "by 0.6 m at k=900" in ln for ln in lines), lines
    assert any(ln.startswith("program.script: velocity xT: central difference of xT peak") for ln in lines), lines


@pytest.mark.parametrize("sealed", [False, True])
def test_velocity_5_in_setpoints_json(pair, tmp_path, sealed):
    f = fresh(pair, tmp_path)
    path = f / "setpoints.json"
    doc = json.loads(path.read_text())
    doc["setpoints"]["yT"]["velocity"][1000] = 5.0
    path.write_text(json.dumps(doc) + "\n")
    if sealed:
        reseal(f)
    code, out, err = check(f)
    assert code == (1 if sealed else 2), (out, err)
    assert "setpoints.json: velocity yT: the written velocity of yT peak 5 > limit 1 at k=1000 (t=4 s)" in out, out
    assert any(ln.startswith("setpoints.json: sample k=1000 (t=4 s): velocity of yT is 5 m/s, setpoints.csv has")
               for ln in out), out


def test_rest_input_of_a_linear_model(tmp_path):
    """A non-crane model: the rest input solves [A B; C 0][x; u] = [0; y] (here the static
    gain of the flexible axis is 1, so u = y); a program moved off its final rest fails."""
    text = (ROOT / "specs" / "flexible-axis.yaml").read_text().replace("B: [[1/tau], [0], [0]]", "B: [[2/tau], [0], [0]]")
    spec = tmp_path / "flexible-axis.yaml"
    spec.write_text(text)
    code, _, err = run_cli("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    f = tmp_path / "out" / "flexible-axis"
    code, out, err = check(f)
    assert code == 0, (out, err)
    lines = (f / "setpoints.csv").read_text().split("\n")
    last = lines[-2].split(",")
    assert float(last[2]) == pytest.approx(0.25 / 2, abs=1e-9)  # u = y / 2 with B doubled
    for i in range(len(lines) - 30, len(lines) - 1):  # the final dwell moved to u = y
        p = lines[i].split(",")
        p[2] = repr(0.25)
        lines[i] = ",".join(p)
    (f / "setpoints.csv").write_text("\n".join(lines))
    (f / "setpoints.json").unlink()
    reseal(f)
    code, out, err = check(f)
    assert any(ln.startswith("setpoints.csv: sample k=") and "not at rest at the last waypoint [0.25]" in ln and
               "(u = 0.125)" in ln for ln in out), out


def test_gate_imports_no_solver_on_every_format(pair):
    code = ("import sys\nfrom gltrack.verify.gate import check_folder\n"
            f"r = check_folder({str(pair[0])!r})\nassert r.ok, r.lines()\nassert len(r.files) == 6\n"
            "bad = [m for m in ('gltrack.gls.driver', 'gltrack.gls.banded', 'gltrack.gls.sparse', "
            "'gltrack.core.diffmat', 'gltrack.compile.compiler', 'gltrack.limits.hard') "
            "if m in sys.modules]\nassert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=str(ROOT))
