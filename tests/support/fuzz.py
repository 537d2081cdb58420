"""Spec mutations for the fuzz suite, and the properties every compile must have.

Each mutation returns ``(content, expect)``: ``content`` the spec file (str or bytes),
``expect`` either ``"invalid"`` (it must be exit 2) or ``"any"`` (a valid-looking change,
which may compile: 0/1, or be refused: 2/3; the output-folder properties still hold).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
from pathlib import Path

import yaml
from hypothesis import strategies as st

from gltrack.spec.yamlio import load_yaml

from .paper import SPECS

BASES = {p.stem: load_yaml(p.read_bytes())[0] for p in SPECS}
NAMES = sorted(BASES)
FAST = [n for n in NAMES if n not in ("paper-crane-limited", "paper-crane-hard")]  # for compiles that run

#: hypothesis examples per fuzz test in `make test`; `make fuzz` sets GLTRACK_FUZZ_EXAMPLES higher
EXAMPLES = int(os.environ.get("GLTRACK_FUZZ_EXAMPLES", "0") or 0)


def examples(default: int, share: float = 1.0) -> int:
    """``default`` in `make test`; ``share`` of GLTRACK_FUZZ_EXAMPLES when set (slow properties)."""
    return max(default, int(EXAMPLES * share)) if EXAMPLES else default


def dump(d) -> str:
    return yaml.safe_dump(d, sort_keys=False, default_flow_style=None, allow_unicode=True, width=10**6)


def get(d, path):
    for k in path:
        d = d[k]
    return d


def put(d, path, value):
    get(d, path[:-1])[path[-1]] = value


def numeric_paths(d, prefix=()):
    """Key paths of every number in ``d`` (not bools)."""
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out += numeric_paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += numeric_paths(v, prefix + (i,))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        out.append(prefix)
    return out


def mapping_paths(d, prefix=()):
    out = []
    if isinstance(d, dict):
        out.append(prefix)
        for k, v in d.items():
            out += mapping_paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += mapping_paths(v, prefix + (i,))
    return out


def _strict_mappings(d):
    """Mappings whose keys are fixed by the format (an extra key there is an error).

    Not ``model.params`` of a linear model (parameter names are free) and not per-axis
    limit mappings (an unknown axis is an error too, but checked later): every other one.
    """
    out = []
    for p in mapping_paths(d):
        if p and p[-1] == "params" and d["model"]["type"] == "linear":
            continue
        out.append(p)
    return out


# (path, why) of numbers whose zero or negative value is invalid, per spec kind
POSITIVE = [("reference", "dt"), ("reference", "speeds"), ("weights", "mu2"), ("limits", "velocity"),
            ("limits", "acceleration"), ("model", "params", "length"), ("model", "params", "mass"),
            ("model", "params", "gravity"), ("export", "cycle")]
NONNEG = [("reference", "dwell"), ("weights", "mu1"), ("model", "params", "damping")]


def _exists(d, path):
    try:
        get(d, path)
        return True
    except (KeyError, IndexError, TypeError):
        return False


def _targets(d, paths):
    """Existing number paths under ``paths`` (lists expand to their elements, dicts to values)."""
    out = []
    for p in paths:
        if not _exists(d, p):
            continue
        v = get(d, p)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append(p)
        elif isinstance(v, list):
            out += [p + (i,) for i, x in enumerate(v) if isinstance(x, (int, float))]
        elif isinstance(v, dict):
            out += [p + (k,) for k, x in v.items() if isinstance(x, (int, float)) and not isinstance(x, bool)]
    return out


@st.composite
def invalid_spec(draw):
    """A shipped spec broken in a known way: (name of the base, content, kind of mutation)."""
    base = draw(st.sampled_from(NAMES))
    d = copy.deepcopy(BASES[base])
    kind = draw(st.sampled_from(MUTATION_KINDS))
    content = MUTATIONS[kind](draw, d)
    return base, content, kind


def _wrong_type(draw, d):
    # a number, list or mapping the format requires, replaced by something of another type
    paths = [p for p in numeric_paths(d) if not (p[:2] == ("model", "A") or p[:2] == ("model", "B")
                                                 or p[:2] == ("model", "outputs"))]
    path = draw(st.sampled_from(paths))
    value = draw(st.sampled_from(["1.5", "fast", [], {"x": 1}, True, [[1]]]))
    if value == [] and len(path) >= 2 and path[-2] in ("dwell",):
        value = "x"
    put(d, path, value)
    return dump(d)


def _missing_key(draw, d):
    req = [("model",), ("reference",), ("model", "type"), ("reference", "dt"),
           ("reference", "dwell"), ("reference", "waypoints"), ("reference", "speeds")]
    lim = d.get("limits") or {}
    if not any(k in lim for k in ("velocity", "acceleration", "jerk", "position")):
        req.append(("weights",))  # with limits, no weights means weights: auto (valid)
    if d["model"]["type"] == "crane2d":
        req += [("model", "params"), ("model", "params", "length"), ("model", "params", "mass")]
    else:
        req += [("model", "states"), ("model", "inputs"), ("model", "A"), ("model", "B"), ("model", "outputs")]
    if isinstance(d["weights"], dict):
        req += [("weights", "mu1"), ("weights", "mu2")]
    path = draw(st.sampled_from(req))
    del get(d, path[:-1])[path[-1]]
    return dump(d)


def _unknown_key(draw, d):
    path = draw(st.sampled_from(_strict_mappings(d)))
    key = draw(st.sampled_from(["zz_unknown", "Dt", "speed", "mu", "velocty", "1", "λ"]))
    target = get(d, path)
    if key in target:
        key += "_x"
    target[key] = draw(st.sampled_from([1, 0.5, "x", [1, 2], {"a": 1}]))
    return dump(d)


def _non_finite(draw, d):
    paths = [p for p in numeric_paths(d) if p[:2] not in (("model", "A"), ("model", "B"), ("model", "outputs"))]
    put(d, draw(st.sampled_from(paths)), draw(st.sampled_from([math.nan, math.inf, -math.inf])))
    return dump(d)


def _non_positive(draw, d):
    targets = _targets(d, POSITIVE)
    path = draw(st.sampled_from(targets))
    put(d, path, draw(st.sampled_from([0, 0.0, -1, -0.01, -1e-300, -1e300])))
    return dump(d)


def _negative(draw, d):
    targets = _targets(d, NONNEG) or _targets(d, POSITIVE)
    put(d, draw(st.sampled_from(targets)), draw(st.sampled_from([-1, -0.001, -1e-300])))
    return dump(d)


def _waypoints(draw, d):
    wp = d["reference"]["waypoints"]
    how = draw(st.sampled_from(["empty", "single", "repeat", "short-row", "long-row", "not-rows", "speeds"]))
    if how == "empty":
        d["reference"]["waypoints"] = []
    elif how == "single":
        d["reference"]["waypoints"] = [wp[draw(st.integers(0, len(wp) - 1))]]
    elif how == "repeat":
        i = draw(st.integers(0, len(wp) - 1))
        wp.insert(i, list(wp[i]))
        if isinstance(d["reference"]["speeds"], list):
            d["reference"]["speeds"].insert(i, 0.1)
    elif how == "short-row":
        wp[draw(st.integers(0, len(wp) - 1))] = []
    elif how == "long-row":
        wp[draw(st.integers(0, len(wp) - 1))].append(0.1)
    elif how == "not-rows":
        d["reference"]["waypoints"] = [x[0] for x in wp]
    else:  # speeds: one per segment, or one number
        sp = d["reference"]["speeds"]
        d["reference"]["speeds"] = (sp + [0.1]) if isinstance(sp, list) else [sp] * (len(wp) + 1)
    return dump(d)


def _matrix_shape(draw, d):
    if d["model"]["type"] != "linear":
        # a crane has no matrices: give it the linear model's keys it does not accept
        d["model"]["A"] = [[0, 1], [0, 0]]
        return dump(d)
    key = draw(st.sampled_from(["A", "B"] + (["outputs"] if isinstance(d["model"]["outputs"][0], list) else [])))
    M = d["model"][key]
    how = draw(st.sampled_from(["drop-row", "add-row", "drop-entry", "add-entry", "flat"]))
    if how == "drop-row":
        M.pop(draw(st.integers(0, len(M) - 1)))
    elif how == "add-row":
        M.append(list(M[0]))
    elif how == "drop-entry":
        M[draw(st.integers(0, len(M) - 1))].pop()
    elif how == "add-entry":
        M[draw(st.integers(0, len(M) - 1))].append(0)
    else:
        d["model"][key] = [x for row in M for x in row]
    return dump(d)


BAD_EXPRESSIONS = ["1/0", "g/(l-l)", "nope*2", "9**9**9", "10**400", "exp(1000)", "sqrt(-1)", "log(0)",
                   "(-8)**(1/3)", "__import__('os')", "().__class__", "[1, 2]", "lambda: 1", "1 if 1 else 2",
                   "x.y", "'a'", "1e999", "open('x')", "f(" * 60 + "1" + ")" * 60, "1+" * 300 + "1",
                   "atan2(1)", "min()", "acos(2)", "foo(1)", "", "   ", "2 ** 10000", "1 / (1e-320 * 1e-10)"]


def _expression(draw, d):
    if d["model"]["type"] != "linear":
        d["model"]["params"]["length"] = draw(st.sampled_from(BAD_EXPRESSIONS))  # expressions: linear only
        return dump(d)
    key = draw(st.sampled_from(["A", "B"]))
    M = d["model"][key]
    i = draw(st.integers(0, len(M) - 1))
    j = draw(st.integers(0, len(M[i]) - 1))
    M[i][j] = draw(st.sampled_from(BAD_EXPRESSIONS))
    return dump(d)


def _huge(draw, d):
    # exponents that overflow or underflow the grid: refused, never an internal error
    how = draw(st.sampled_from(["dt-tiny", "dt-huge", "speed-tiny", "waypoint-huge", "dwell-huge", "yaml-inf"]))
    r = d["reference"]
    if how == "dt-tiny":
        r["dt"] = draw(st.sampled_from([1e-9, 1e-12, 5e-324, 1e-300]))
    elif how == "dt-huge":
        r["dt"] = draw(st.sampled_from([1e6, 1e300, 1.7e308]))
    elif how == "speed-tiny":
        r["speeds"] = draw(st.sampled_from([1e-300, 5e-324, 1e-12]))
    elif how == "waypoint-huge":
        r["waypoints"][-1][0] = draw(st.sampled_from([1e300, -1e308, 1.7e308, 1e30]))
    elif how == "dwell-huge":
        r["dwell"] = draw(st.sampled_from([1e300, 1e12, 1.7e308]))
    else:
        return dump(d).replace(f"dt: {r['dt']}", "dt: 1e999", 1)
    return dump(d)


def _deep_nesting(draw, d):
    depth = draw(st.sampled_from([65, 100, 1000, 5000, 20000]))
    where = draw(st.sampled_from(["list", "map"]))
    text = dump(d)
    if where == "list":
        return text + "extra: " + "[" * depth + "1" + "]" * depth + "\n"
    return text + "extra: " + "{a: " * depth + "1" + "}" * depth + "\n"


def _alias_bomb(draw, d):
    width = draw(st.integers(5, 12))
    levels = draw(st.integers(5, 9))
    bomb = "lol0: &a0 [" + ", ".join(["lol"] * width) + "]\n"
    for i in range(1, levels):
        bomb += f"lol{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]\n"
    text = dump(d)
    if draw(st.booleans()):
        return bomb + text  # the bomb first: refused while building, before validation
    return text + bomb


def _bad_bytes(draw, d):
    raw = dump(d).encode("utf-8")
    pos = draw(st.integers(0, len(raw)))
    junk = draw(st.binary(min_size=1, max_size=4)).replace(b"\n", b"") + b"\xff"
    return raw[:pos] + junk + raw[pos:]


def _not_yaml(draw, d):
    text = dump(d)
    how = draw(st.sampled_from(["tab", "unclosed", "two-docs", "empty", "scalar", "list", "tag", "merge",
                                "dup", "null-byte", "colon"]))
    if how == "tab":
        return text.replace("  ", "\t", 1)
    if how == "unclosed":
        return text.replace("]", "", 1)
    if how == "two-docs":
        return text + "---\n" + text
    if how == "empty":
        return draw(st.sampled_from(["", "   \n", "# only a comment\n"]))
    if how == "scalar":
        return "42\n"
    if how == "list":
        return "- " + text.replace("\n", "\n  ")
    if how == "tag":
        return text.replace("reference:", "reference: !!python/object:os.system", 1)
    if how == "merge":
        return "base: &b {dt: 0.01}\n" + text.replace("reference:\n", "reference:\n  <<: *b\n", 1)
    if how == "dup":
        return text + "reference: {}\n"
    if how == "null-byte":
        return text.replace("model", "mo\x00del", 1)
    return text.replace("reference:", "reference: : :", 1)


def _bad_name(draw, d):
    d["name"] = draw(st.sampled_from(["../evil", "/etc/passwd", "a/b", "..", ".", ".hidden", "", "a b",
                                      "x\x00y", "x\ny", "C:\\x", "~root", "é", "a" * 0 + "*", "$(id)", 5, None,
                                      [1]]))
    if d["name"] is None:
        d["name"] = "a/../b"
    return dump(d)


def _bad_limits(draw, d):
    lim = d.setdefault("limits", {})
    how = draw(st.sampled_from(["axis", "position", "enforce", "norm-dict", "support", "solver", "version"]))
    if how == "axis":
        lim["velocity"] = {"no_such_axis": 1.0}
    elif how == "position":
        lim["position"] = {"xT": [1.0, -1.0]} if d["model"]["type"] == "crane2d" else {"zz": [0, 1]}
    elif how == "enforce":
        lim["enforce"] = "soft"
    elif how == "norm-dict":
        lim["norm"] = True
        lim["acceleration"] = {d["model"].get("inputs", ["xT"])[0]: 1.0}
    elif how == "support":
        d["support"] = draw(st.sampled_from([0, 1, 2, 4, 6, 17, -7, 7.0, 3]))
        if d["support"] == 3:
            d["support"] = 4
    elif how == "solver":
        d["solver"] = draw(st.sampled_from(["fast", "", "dense"]))
    else:
        d["version"] = draw(st.sampled_from([0, 2, "1", 1.5]))
    return dump(d)


MUTATIONS = {
    "wrong-type": _wrong_type, "missing-key": _missing_key, "unknown-key": _unknown_key,
    "non-finite": _non_finite, "non-positive": _non_positive, "negative": _negative,
    "waypoints": _waypoints, "matrix-shape": _matrix_shape, "expression": _expression,
    "huge": _huge, "deep-nesting": _deep_nesting, "alias-bomb": _alias_bomb, "bad-bytes": _bad_bytes,
    "not-yaml": _not_yaml, "bad-name": _bad_name, "bad-limits": _bad_limits,
}
MUTATION_KINDS = sorted(MUTATIONS)


@st.composite
def valid_ish_spec(draw):
    """A fast shipped spec with one number scaled within a plausible range: may compile."""
    base = draw(st.sampled_from(FAST))
    d = copy.deepcopy(BASES[base])
    paths = _targets(d, [("reference", "dt"), ("reference", "speeds"), ("reference", "dwell"),
                         ("weights", "mu1"), ("weights", "mu2"), ("limits", "velocity"),
                         ("limits", "acceleration"), ("model", "params")])
    path = draw(st.sampled_from(paths))
    f = draw(st.sampled_from([0.5, 0.8, 1.25, 2.0, 4.0]))
    v = get(d, path)
    if path[:2] == ("reference", "dt"):
        f = min(f, 2.0)  # keep the grid fast: 5-20 ms
    put(d, path, v * f if v else f * 0.1)
    return base, dump(d)


# ---- running and the properties ---------------------------------------------------------


def write_spec(folder: Path, content, fname="spec.yaml") -> Path:
    p = folder / fname
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_bytes(content.encode("utf-8", "surrogateescape"))
    return p


def assert_one_error_line(err: str, spec: Path) -> None:
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"expected one error line, got {err!r}"
    assert lines[0].startswith(f"gltrack: error: {spec}"), lines[0]
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(lines[0]) < 600, lines[0]


def assert_nothing_written(out: Path) -> None:
    if out.exists():
        left = sorted(p.name for p in out.iterdir())
        assert left == [], f"files written for a refused spec: {left}"


def check_folder_consistent(folder: Path) -> dict:
    """Every file of a compiled set present, parseable and consistent with report.json."""
    for f in ("setpoints.csv", "trajectory.csv", "setpoints.json", "report.json", "spec.yaml"):
        assert (folder / f).is_file(), f"{folder}: {f} missing"
    rep = json.loads((folder / "report.json").read_text())
    sp = json.loads((folder / "setpoints.json").read_text())
    spec_bytes = (folder / "spec.yaml").read_bytes()
    sha = hashlib.sha256(spec_bytes).hexdigest()
    assert rep["spec_sha256"] == sp["spec_sha256"] == sha, folder
    rows = (folder / "setpoints.csv").read_text().splitlines()
    # with an export block setpoints.csv/json are the controller stream (report export.samples)
    n_stream = rep["export"]["samples"] if "export" in rep else rep["n"]
    assert len(rows) - 1 == n_stream == sp["n"] == len(sp["t"]), (folder, len(rows), n_stream, sp["n"])
    for f in rep.get("export", {}).get("files", []) or []:
        name = f if isinstance(f, str) else f.get("file", f.get("name", ""))
        assert not name or (folder / name).is_file(), f"{folder}: {name} missing"
    ncol = len(rows[0].split(","))
    assert all(len(r.split(",")) == ncol for r in rows[1:]), folder
    float(rows[-1].split(",")[-1])
    traj = (folder / "trajectory.csv").read_text().splitlines()
    assert len(traj) - 1 == rep["n"], folder
    assert "residuals" in rep and "condition_estimate" in rep["residuals"], folder
    return rep
