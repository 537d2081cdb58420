"""Tampering with compiled output folders, for the gate's tests (tests/verify/test_tamper.py)
and the tamper matrix (``python -m support.gate, from tests/``).

Every tampering is applied in two ways: *raw* (the file edited, ``report.json`` untouched:
the manifest must catch it) and *resealed* (the manifest rewritten to match the edited
file, as a careless tool would: the content checks alone must catch it).
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STREAMS = ("setpoints.csv", "setpoints.json", "cam.csv", "joint_trajectory.yaml",
           "multi_dof_trajectory.yaml", "program.script")
TAMPERINGS = ("truncated", "edited", "dropped", "swapped", "other-spec")


def robot_spec(tmp: Path, name: str = "r", *, other: bool = False) -> Path:
    """``specs/paper-crane-robot.yaml`` (every export format); ``other``: a different path
    of the same length (a stream from another spec)."""
    text = (ROOT / "specs" / "paper-crane-robot.yaml").read_text().replace("name: paper-crane-robot", f"name: {name}")
    if other:
        text = text.replace("[0.32, 0.16], [0.02, 0.16]", "[0.32, 0.14], [0.02, 0.14]")
    path = tmp / f"{name}.yaml"
    path.write_text(text)
    return path


def reseal(folder: Path) -> None:
    """Rewrite report.json's manifest (and spec hash) to match the files as they are now;
    an edited spec.yaml's hash replaces the old one in every file that names it."""
    rep = json.loads((folder / "report.json").read_text())
    new = hashlib.sha256((folder / "spec.yaml").read_bytes()).hexdigest()
    old = rep["spec_sha256"]
    if new != old:
        for p in folder.iterdir():
            if p.suffix in (".json", ".yaml", ".script") and p.name != "spec.yaml":
                p.write_text(p.read_text().replace(old, new))
        rep = json.loads((folder / "report.json").read_text())
    man = {}
    for p in sorted(folder.iterdir()):
        if p.name == "report.json" or p.name.startswith(("verify", "evaluate")) or p.name == "report.html":
            continue
        data = p.read_bytes()
        entry = dict(rep["manifest"].get(p.name, {}))
        entry.update(bytes=len(data), sha256=hashlib.sha256(data).hexdigest())
        man[p.name] = entry
    rep["manifest"] = man
    rep["spec_sha256"] = hashlib.sha256((folder / "spec.yaml").read_bytes()).hexdigest()
    (folder / "report.json").write_text(json.dumps(rep, indent=2) + "\n")


# ---- per-format edits ----------------------------------------------------------------


def _lines(path: Path) -> list[str]:
    return path.read_text().split("\n")[:-1]


def _write(path: Path, lines: list[str]) -> None:
    path.write_text("\n".join(lines) + "\n")


def _sep(name: str) -> str:
    return ","


def _bump(v: str, delta: float, decimals: int | None = None) -> str:
    x = float(v) + delta
    return f"{x:.{decimals}f}" if decimals is not None else repr(x)


def _decimals(v: str) -> int | None:
    return len(v.split(".")[1]) if "." in v and "e" not in v.lower() else None


def truncate(path: Path, keep: int = 99) -> None:
    """Keep the first ``keep`` samples' worth of text (cut at a line)."""
    lines = _lines(path)
    name = path.name
    if name.endswith(".csv"):
        _write(path, lines[:1 + keep])
    elif name == "setpoints.json":
        text = path.read_text()
        path.write_text(text[: len(text) * keep // 1000])
    elif name.endswith(".yaml"):
        per = 5 if name.startswith("joint") else 10
        head = next(i for i, ln in enumerate(lines) if ln == "points:") + 1
        _write(path, lines[: head + per * keep])
    else:  # program.script: cut mid-program (a UR controller would run what it got)
        start = next(i for i, ln in enumerate(lines) if "movej" in ln) + 1
        _write(path, lines[: start + 2 * keep])


def edit(path: Path, k: int = 700, delta: float = 0.001, axis: int = 0) -> None:
    """Move the position of axis ``axis`` at sample ``k`` by ``delta`` m (in the file's units)."""
    name = path.name
    lines = _lines(path)
    if name in ("setpoints.csv", "cam.csv"):
        header = lines[0].split(",")
        col = 2 + 3 * axis if name == "setpoints.csv" else 1 + 3 * axis
        scale = 1000.0 if "_mm" in header[col] else 1.0
        parts = lines[1 + k].split(",")
        parts[col] = _bump(parts[col], delta * scale, _decimals(parts[col]) if name == "cam.csv" else None)
        lines[1 + k] = ",".join(parts)
        _write(path, lines)
    elif name == "setpoints.json":
        doc = json.loads(path.read_text())
        ax = doc["axes"][axis]
        scale = 1000.0 if doc["units"]["position"] == "mm" else 1.0
        doc["setpoints"][ax]["position"][k] += delta * scale
        path.write_text(json.dumps(doc, indent=2) + "\n")
    elif name == "joint_trajectory.yaml":
        i = [j for j, ln in enumerate(lines) if ln.startswith("- positions: ")][k]
        vals = lines[i][len("- positions: ["):-1].split(", ")
        vals[axis] = _bump(vals[axis], delta)
        lines[i] = "- positions: [" + ", ".join(vals) + "]"
        _write(path, lines)
    elif name == "multi_dof_trajectory.yaml":
        i = [j for j, ln in enumerate(lines) if ln.startswith("  - translation: ")][k]
        key = "xyz"[axis]
        lines[i] = re.sub(rf"{key}: ([-0-9.e+]+)", lambda m: f"{key}: {_bump(m.group(1), delta)}", lines[i], count=1)
        _write(path, lines)
    else:
        i = [j for j, ln in enumerate(lines) if "get_inverse_kin(p[" in ln][k]
        m = re.search(r"p\[([^\]]*)\]", lines[i])
        vals = m.group(1).split(", ")
        vals[axis] = _bump(vals[axis], delta, 7)
        lines[i] = lines[i][:m.start(1)] + ", ".join(vals) + lines[i][m.end(1):]
        _write(path, lines)


def drop(path: Path, k: int = 500) -> None:
    """Remove sample ``k``."""
    name = path.name
    lines = _lines(path)
    if name.endswith(".csv"):
        del lines[1 + k]
        _write(path, lines)
    elif name == "setpoints.json":
        doc = json.loads(path.read_text())
        del doc["t"][k]
        for ax in doc["axes"]:
            for q in doc["setpoints"][ax].values():
                del q[k]
        path.write_text(json.dumps(doc, indent=2) + "\n")
    elif name.endswith(".yaml"):
        per = 5 if name.startswith("joint") else 10
        head = next(i for i, ln in enumerate(lines) if ln == "points:") + 1
        del lines[head + per * k: head + per * (k + 1)]
        _write(path, lines)
    else:
        i = [j for j, ln in enumerate(lines) if "qnear=q" in ln][k - 1]
        del lines[i:i + 2]
        _write(path, lines)


def swap(path: Path) -> None:
    """Swap the first two axes' positions (x and y of the Cartesian formats), header kept."""
    name = path.name
    lines = _lines(path)
    if name in ("setpoints.csv", "cam.csv"):
        a, b = (2, 5) if name == "setpoints.csv" else (1, 4)
        for i in range(1, len(lines)):
            p = lines[i].split(",")
            p[a], p[b] = p[b], p[a]
            lines[i] = ",".join(p)
        _write(path, lines)
    elif name == "setpoints.json":
        doc = json.loads(path.read_text())
        x, y = doc["axes"][:2]
        sx, sy = doc["setpoints"][x], doc["setpoints"][y]
        sx["position"], sy["position"] = sy["position"], sx["position"]
        path.write_text(json.dumps(doc, indent=2) + "\n")
    elif name == "joint_trajectory.yaml":
        for i, ln in enumerate(lines):
            if ln.startswith("- positions: "):
                v = ln[len("- positions: ["):-1].split(", ")
                v[0], v[1] = v[1], v[0]
                lines[i] = "- positions: [" + ", ".join(v) + "]"
        _write(path, lines)
    elif name == "multi_dof_trajectory.yaml":
        for i, ln in enumerate(lines):
            if ln.startswith("  - translation: "):
                m = re.fullmatch(r"  - translation: \{x: (\S+), y: (\S+), z: (\S+)\}", ln)
                lines[i] = f"  - translation: {{x: {m.group(2)}, y: {m.group(1)}, z: {m.group(3)}}}"
        _write(path, lines)
    else:
        for i, ln in enumerate(lines):
            m = re.search(r"p\[([^\]]*)\]", ln)
            if m:
                v = m.group(1).split(", ")
                v[0], v[1] = v[1], v[0]
                lines[i] = ln[:m.start(1)] + ", ".join(v) + ln[m.end(1):]
        _write(path, lines)


def tamper(folder: Path, name: str, how: str, other: Path | None = None) -> None:
    path = folder / name
    if how == "truncated":
        truncate(path)
    elif how == "edited":
        edit(path)
    elif how == "dropped":
        drop(path)
    elif how == "swapped":
        swap(path)
    elif how == "other-spec":
        shutil.copyfile(other / name, path)
    else:
        raise ValueError(how)


def compile_pair(tmp: Path) -> tuple[Path, Path]:
    """The robot spec and a different one, compiled: (folder, other folder)."""
    from support.cli import run_cli

    for name, other in (("r", False), ("o", True)):
        code, _, err = run_cli("compile", str(robot_spec(tmp, name, other=other)), "--out", str(tmp / "out"), "-q")
        assert code == 0, err
    return tmp / "out" / "r", tmp / "out" / "o"


def matrix(tmp: Path) -> list[tuple[str, str, str, int, str]]:
    """``(file, tampering, mode, exit code, first line)`` for every format, tampering and mode."""
    from support.cli import run_cli

    base, other = compile_pair(tmp)
    rows = []
    for name in STREAMS:
        for how in TAMPERINGS:
            for mode in ("raw", "resealed"):
                f = tmp / f"t-{name}-{how}-{mode}" / "r"
                shutil.copytree(base, f)
                tamper(f, name, how, other)
                if mode == "resealed":
                    reseal(f)
                code, out, err = run_cli("check", str(f))
                lines = [ln.replace(str(f) + ": ", "").removeprefix("gltrack: error: ").replace(str(f) + ": ", "")
                         for ln in (err + out).splitlines()]
                rows.append((name, how, mode, code, " | ".join(lines)))
                shutil.rmtree(f.parent)
    return rows


if __name__ == "__main__":  # run from tests/:  python -m support.gate
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        for name, how, mode, code, line in matrix(Path(d)):
            print(f"| `{name}` | {how} | {mode} | {code} | {line[:400]} |")
