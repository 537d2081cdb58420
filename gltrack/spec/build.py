"""Spec files: YAML -> validated :class:`~gltrack.spec.schema.Spec` -> :class:`CompiledSpec`
holding the :class:`~gltrack.gls.problem.TrackingProblem`.

Validation is strict: unknown keys are errors, numbers must be numbers (a quoted "1.5"
is a string), and every error names the file, the key path and the YAML line.
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import math
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..constants import (
    BANDED_STORE_ENV,
    CARTESIAN_FORMATS,
    DEFAULT_MEMORY_BUDGET,
    MAX_GRID_REFINEMENT,
    MAX_STREAM_SAMPLES,
    MEMORY_BUDGET_ENV,
    ROBUST_CHECK_REFINE,
    ROBUST_DENSE_MAX,
    ROBUST_DENSE_PER_INTERVAL,
    SOLVERS,
    UR_PERIOD,
)
from ..core.hoist import blend_plan
from ..core.model import LinearModel, crane2d, crane3d, crane3d_view, grid_refinement
from ..core.reference import Reference, path_duration, sample_path, whole_ns
from ..errors import ExprError, GltrackError, OptionError, SpecError, YamlError
from ..gls.problem import TrackingProblem
from .expr import evaluate
from .located import format_loc, line_for, located_error
from .schema import (
    NAME_RE,
    REL_RE,
    AutoWeightsSpec,
    Crane3dModel,
    CraneModel,
    Spec,
    URScriptOptions,
    start_weights,
    stencil_support,
)
from .yamlio import load_yaml

__all__ = ["CompiledSpec", "RobustSetup", "robust_setup", "build_model",
           "load_spec", "parse_spec", "compile_spec", "validate_export", "parse_memory_budget",
           "resolve_memory_budget", "estimate_memory"]

_SIZE_RE = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?)\s*([KMGT]i?B?|B)?\s*$", re.IGNORECASE)
_UNITS = {"": 1, "b": 1, "k": 1000, "kb": 1000, "kib": 1024, "m": 1000**2, "mb": 1000**2, "mib": 1024**2,
          "g": 1000**3, "gb": 1000**3, "gib": 1024**3, "t": 1000**4, "tb": 1000**4, "tib": 1024**4}


def parse_memory_budget(text: str | int | float, source: str | None = None) -> int:
    """Bytes of a size such as ``2GiB``, ``512MiB``, ``1.5GB`` or ``1e9``; refused if not > 0.

    ``source`` names where the text came from (an environment variable); None: the
    ``memory_budget`` argument (:class:`~gltrack.errors.OptionError`)."""

    def bad(message: str) -> GltrackError:
        return OptionError("memory_budget", message) if source is None else SpecError(message, file=source)

    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value, unit = float(text), ""
    else:
        m = _SIZE_RE.match(str(text))
        if not m:
            raise bad(f"memory budget must be a size such as 2GiB, 512MiB or 1e9 (bytes), got {text!r}")
        value, unit = float(m.group(1)), (m.group(2) or "").lower()
        if unit not in _UNITS:
            unit = unit + "b" if unit + "b" in _UNITS else unit
    nbytes = value * _UNITS.get(unit, 1)
    if not (math.isfinite(nbytes) and nbytes >= 1):
        raise bad(f"memory budget must be at least 1 byte, got {text!r}")
    return int(nbytes)


def resolve_memory_budget(value: str | int | None = None) -> int:
    """The budget in bytes: ``value`` (the command line), else ``$GLTRACK_MEMORY_BUDGET``, else 8 GiB."""
    if value is not None:
        return parse_memory_budget(value)
    env = os.environ.get(MEMORY_BUDGET_ENV)
    if env is not None and env.strip():
        return parse_memory_budget(env, source=MEMORY_BUDGET_ENV)
    return DEFAULT_MEMORY_BUDGET


@dataclass
class CompiledSpec:
    """A validated spec turned into arrays, with what the writers need."""

    spec: Spec
    name: str
    source: str  # path as given
    sha256: str
    problem: TrackingProblem
    solver: str
    raw: bytes = b""  # the spec file's bytes (copied to OUT/<name>/spec.yaml)
    #: the scenario models of a ``robust:`` block (None without one)
    robust: RobustSetup | None = None


@dataclass
class RobustSetup:
    """The scenarios of a ``robust:`` block: one model per point of the parameter grid."""

    names: tuple[str, ...]  # the varied parameters
    nominal: dict[str, float]  # their values in the spec's model
    values: list[dict[str, float]]  # per scenario: name -> value
    models: list[LinearModel]
    #: with ``residual``: the models between neighbouring scenarios (the midpoints of the
    #: grid), where the residual bound is imposed as well (they carry no tracking cost)
    check_values: list[dict[str, float]]
    check_models: list[LinearModel]
    objective: str
    residual: float | None
    hold: float | None
    #: with ``residual``: a dense grid over the ranges (``dense_shape``, C order) where the
    #: solve verifies the residual bound and adds violators as constraints (exchange rounds)
    dense_values: list[dict[str, float]] = field(default_factory=list)
    dense_models: list[LinearModel] = field(default_factory=list)
    dense_shape: tuple[int, ...] = ()
    #: parameter values -> the model there (for points between the dense grid's)
    model_at: Any = None


def robust_setup(spec: Spec, lines: dict | None = None, source: str = "<spec>") -> RobustSetup | None:
    """Resolve and check the ``robust:`` block (ranges relative to the nominal values, the
    scenario grid, each scenario's model); None without one."""
    rb = spec.robust
    if rb is None:
        return None
    lines = lines or {}
    mdl = spec.model
    known = mdl.params.model_dump() if isinstance(mdl, CraneModel) else dict(mdl.params)
    axes: list[np.ndarray] = []
    ranges: list[tuple[float, float]] = []
    nominal: dict[str, float] = {}
    for name, ends in rb.params.items():
        loc = ("robust", "params", name)
        if name not in known:
            raise located_error(source, lines, loc, f"unknown model parameter {name!r} (parameters: "
                                f"{', '.join(known) or 'none'})")
        nom = float(known[name])
        vals = []
        for e in ends:
            if isinstance(e, str):
                mm = REL_RE.match(e)
                if mm is None:
                    raise located_error(source, lines, loc, f"{e!r} is neither a number nor a percentage")
                vals.append(nom * (1.0 + float(mm.group(1)) / 100.0))
            else:
                vals.append(float(e))
        lo, hi = vals
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise located_error(source, lines, loc, f"must be [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
        nominal[name] = nom
        ranges.append((lo, hi))
        k = rb.scenarios
        axes.append(np.array([0.5 * (lo + hi)]) if k == 1 else np.linspace(lo, hi, k))
    names = tuple(rb.params)
    grids = np.meshgrid(*axes, indexing="ij")
    points = np.column_stack([g.ravel() for g in grids])
    if len(points) > 1000:
        raise located_error(source, lines, ("robust", "scenarios"),
                            f"{len(points)} scenarios ({rb.scenarios} per parameter, {len(axes)} parameters): "
                            "at most 1000")
    values = [dict(zip(names, map(float, pt))) for pt in points]
    models = [_scenario_model(spec, lines, source, names, val) for val in values]
    check_values: list[dict[str, float]] = []
    if rb.residual is not None and rb.scenarios > 1:
        # the residual between the scenarios, from the start: the new points of the grid refined
        # ROBUST_CHECK_REFINE times (quarters; halves where that is too many), so that the
        # exchange over the whole range (solve_robust) needs fewer rounds (each is a solve)
        # (worst: halves, its active-set solves take 40-50 iterations, and more cones cost more
        # there than the round they save: 9.5 s against 7.9 s on the example; mean: 4.1 s against 4.9 s)
        for f in ((ROBUST_CHECK_REFINE, 2) if rb.objective == "mean" else (2,)):
            fine = [np.linspace(a[0], a[-1], f * (len(a) - 1) + 1) for a in axes]
            if np.prod([len(x) for x in fine]) > 4 * len(points) + 50:
                continue
            idx = np.meshgrid(*[np.arange(len(x)) for x in fine], indexing="ij")
            new = ~np.all([i % f == 0 for i in idx], axis=0)  # not a scenario
            fg = np.meshgrid(*fine, indexing="ij")
            fpts = np.column_stack([g[new].ravel() for g in fg])
            check_values = [dict(zip(names, map(float, pt))) for pt in fpts]
            break
    check_models = [_scenario_model(spec, lines, source, names, val) for val in check_values]
    dense_values: list[dict[str, float]] = []
    dense_shape: tuple[int, ...] = ()
    if rb.residual is not None:
        dense = _dense_axes(axes, ranges)
        dense_shape = tuple(len(a) for a in dense)
        dg = np.meshgrid(*dense, indexing="ij")
        dense_values = [dict(zip(names, map(float, pt))) for pt in np.column_stack([g.ravel() for g in dg])]
    dense_models = [_scenario_model(spec, lines, source, names, val) for val in dense_values]
    return RobustSetup(names, nominal, values, models, check_values, check_models, rb.objective, rb.residual,
                       rb.hold, dense_values, dense_models, dense_shape,
                       functools.partial(_scenario_model, spec, lines, source, names))


def _dense_axes(axes: list[np.ndarray], ranges: list[tuple[float, float]]) -> list[np.ndarray]:
    """Per parameter, the dense grid where the residual bound is verified: each interval
    between neighbouring scenarios cut in :data:`~gltrack.constants.ROBUST_DENSE_PER_INTERVAL`
    (fewer for several parameters, the grid product at most
    :data:`~gltrack.constants.ROBUST_DENSE_MAX` points); the whole range, also with one
    scenario (the bound is promised over the range)."""
    intervals = [max(len(a) - 1, 1) for a in axes]
    per = ROBUST_DENSE_PER_INTERVAL
    while per > 1 and np.prod([k * per + 1 for k in intervals]) > ROBUST_DENSE_MAX:
        per -= 1
    out = []
    for a, k, (lo, hi) in zip(axes, intervals, ranges):
        out.append(np.array([lo]) if hi == lo else np.linspace(lo, hi, k * per + 1))
    return out


def _scenario_model(spec: Spec, lines: dict, source: str, names: tuple[str, ...], val: dict[str, float]) -> LinearModel:
    if isinstance(spec.model, CraneModel):
        bad = [nm for nm in names if val[nm] <= 0 and nm != "damping"] + \
              [nm for nm in names if val[nm] < 0 and nm == "damping"]
        if bad:
            raise located_error(source, lines, ("robust", "params", bad[0]),
                                f"the range reaches {bad[0]} = {val[bad[0]]:g}, not a valid crane")
    try:
        model = build_model(spec, lines, source, val)
    except SpecError as exc:
        raise located_error(source, lines, ("robust", "params"),
                            f"a scenario {val} gives an invalid model: {exc.message}") from None
    if not np.all(np.isfinite(model.A)) or not np.all(np.isfinite(model.B)):
        raise located_error(source, lines, ("robust", "params"),
                            f"the scenario {val} gives a model with non-finite entries")
    return model


_UNION_TAGS = {"crane2d", "crane3d", "linear", "function-after[_names(), list[str]]", "fixed-weights", "auto-weights"}


def _clean_loc(loc: tuple) -> tuple:
    """Drop pydantic's union/discriminator branch labels from an error location."""
    out = []
    for part in loc:
        if isinstance(part, str) and (part in _UNION_TAGS or "[" in part or part.startswith("function-")
                                      or part.startswith("constrained-")
                                      or part in ("int", "float", "str", "list[str]", "list[list[union[float,str]]]")):
            continue
        out.append(part)
    return tuple(out)


def _message(err: dict) -> str:
    typ = err.get("type", "")
    inp = err.get("input")
    if typ == "extra_forbidden":
        return "unknown key"
    if typ == "missing":
        return "required key is missing"
    if typ in ("float_type", "int_type", "float_parsing"):
        return f"must be a number, got {_show(inp)}"
    if typ == "finite_number":
        return "must be a finite number"
    if typ in ("greater_than", "greater_than_equal"):
        bound = err.get("ctx", {})
        op = ">" if typ == "greater_than" else ">="
        val = bound.get("gt", bound.get("ge"))
        val = f"{val:g}" if isinstance(val, (int, float)) else val
        return f"must be {op} {val}, got {_show(inp)}"
    if typ == "literal_error":
        return f"must be one of {err.get('ctx', {}).get('expected')}, got {_show(inp)}"
    if typ == "union_tag_invalid":
        return f"unknown model type {_show(err.get('ctx', {}).get('tag'))} (expected 'crane2d', 'crane3d' or 'linear')"
    if typ == "union_tag_not_found":
        return "model needs a 'type' key ('crane2d', 'crane3d' or 'linear')"
    msg = err.get("msg", "invalid value")
    return msg.removeprefix("Value error, ")


#: the accepted forms of the keys that take more than one (a number or a list, ...)
_FORMS = {
    ("reference", "dwell"): "one number (s at rest at both ends) or a list of two [first, last]",
    ("reference", "speeds"): "one number (m/s on every segment) or a list of numbers, one per segment",
    ("limits", "velocity"): "a number (every axis) or a mapping {axis: number}",
    ("limits", "acceleration"): "a number (every axis) or a mapping {axis: number}",
    ("limits", "jerk"): "a number (every axis) or a mapping {axis: number}",
}
_FORM_OF = {"float_type": "a number", "float_parsing": "a number", "int_type": "an integer",
            "list_type": "a list", "dict_type": "a mapping", "string_type": "a string"}


def _forms(loc: tuple, branches: list[dict]) -> str:
    got = _show(branches[0].get("input"))
    if loc in _FORMS:
        return f"must be {_FORMS[loc]}, got {got}"
    forms = []
    for e in branches:
        typ = e.get("type", "")
        ctx = e.get("ctx") or {}
        if typ in ("too_short", "too_long"):
            n = ctx.get("min_length", ctx.get("max_length"))
            forms.append(f"a list of {'at least' if typ == 'too_short' else 'at most'} {n}")
        else:
            forms.append(_FORM_OF.get(typ, _message(e)))
    return f"must be {' or '.join(dict.fromkeys(forms))}, got {got}"


@functools.cache
def _spec_schema() -> dict:
    return Spec.model_json_schema(by_alias=True)


def _keys_at(loc: tuple) -> list[str]:
    """The keys the spec format allows in the mapping at ``loc`` (from its JSON Schema)."""
    schema = _spec_schema()
    defs = schema.get("$defs", {})

    def resolve(node):
        while isinstance(node, dict) and "$ref" in node:
            node = defs.get(node["$ref"].split("/")[-1], {})
        return node

    nodes = [schema]
    for part in loc:
        nxt = []
        for node in nodes:
            node = resolve(node)
            for alt in [node] + node.get("anyOf", []) + node.get("oneOf", []) + node.get("allOf", []):
                alt = resolve(alt)
                if isinstance(part, str) and part in alt.get("properties", {}):
                    nxt.append(alt["properties"][part])
                elif isinstance(part, str) and isinstance(alt.get("additionalProperties"), dict):
                    nxt.append(alt["additionalProperties"])
                elif isinstance(part, int) and "items" in alt:
                    nxt.append(alt["items"])
        nodes = nxt
    keys: list[str] = []
    for node in nodes:
        node = resolve(node)
        for alt in [node] + node.get("anyOf", []) + node.get("oneOf", []):
            keys += list(resolve(alt).get("properties", {}))
    return list(dict.fromkeys(keys))


def _unknown_key(loc: tuple, errs: list[dict]) -> str:
    """``unknown key 'waypionts' (did you mean 'waypoints'?)``."""
    key = str(loc[-1])
    parent = loc[:-1]
    missing = [str(_clean_loc(e["loc"])[-1]) for e in errs
               if e.get("type") == "missing" and _clean_loc(e["loc"])[:-1] == parent]
    allowed = missing + [k for k in _keys_at(parent) if k not in missing]
    close = difflib.get_close_matches(key, missing, n=1, cutoff=0.6) or \
        difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    if close:
        return f"unknown key {key!r} (did you mean {close[0]!r}?)"
    if allowed:
        return f"unknown key {key!r} (allowed here: {', '.join(allowed)})"
    return f"unknown key {key!r}"


def _show(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def parse_spec(text: str | bytes, source: str = "<spec>") -> tuple[Spec, dict[tuple, int]]:
    """Validate YAML text; raise :class:`SpecError` naming file, key path and line."""
    try:
        data, lines = load_yaml(text)
    except YamlError as exc:
        raise SpecError(exc.message, file=source, line=exc.line) from None
    if not isinstance(data, dict):
        raise SpecError("the spec must be a YAML mapping", file=source, line=1)
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        errs = exc.errors()
        # the most specific error: within a union, the branch that matched the input's shape
        # reports the deepest location (speeds: [0.25, 0] -> speeds[1], not "not a number")
        depth = max(len(_clean_loc(e["loc"])) for e in errs)
        deepest = [e for e in errs if len(_clean_loc(e["loc"])) == depth]
        # a misspelt key is reported as itself (with the likely key), not as the key it lacks
        err = next((e for e in deepest if e.get("type") == "extra_forbidden"), deepest[0])
        loc = _clean_loc(err["loc"])
        msg = _message(err)
        if err.get("type") == "extra_forbidden":
            msg = _unknown_key(loc, errs)
        elif err.get("type") == "union_tag_invalid":
            loc = loc + ("type",)  # on the line of the type, not of the model
        else:
            branches = [e for e in deepest if _clean_loc(e["loc"]) == loc]
            if len(branches) > 1:  # a union (a number or a list): list the accepted forms
                msg = _forms(loc, branches)
        raise SpecError(msg, file=source, path=format_loc(loc) or None,
                        line=line_for(lines, loc)) from None
    except RecursionError:
        raise SpecError("spec nested too deeply", file=source) from None
    return spec, lines


def load_spec(path: str | Path, *, solver: str | None = None,
              memory_budget: int | str | None = None) -> CompiledSpec:
    """Read, validate and compile one spec file.  ``memory_budget``: bytes (or a size text);
    None: ``$GLTRACK_MEMORY_BUDGET`` or :data:`DEFAULT_MEMORY_BUDGET`."""
    memory_budget = resolve_memory_budget(memory_budget)
    path = Path(path)
    source = str(path)
    try:
        st = path.stat()
        if stat.S_ISDIR(st.st_mode):
            raise IsADirectoryError
        if not stat.S_ISREG(st.st_mode):  # a FIFO or device would block or never end
            raise SpecError("is not a regular file", file=source)
        if st.st_size > 5 * 1024 * 1024:
            raise SpecError("file is larger than 5 MiB", file=source)
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SpecError("no such file", file=source) from None
    except IsADirectoryError:
        raise SpecError("is a directory, not a spec file", file=source) from None
    except OSError as exc:
        raise SpecError(f"cannot read: {exc.strerror}", file=source) from None
    spec, lines = parse_spec(raw, source)
    default_name = path.stem if NAME_RE.match(path.stem) and path.stem not in (".", "..") else None
    name = spec.name or default_name
    if name is None:
        raise SpecError("the file name is not a valid output name; give a 'name' key", file=source)
    solver = solver or spec.solver or SOLVERS[0]
    if solver not in SOLVERS:
        raise SpecError(f"solver {solver!r} is not available (available: {', '.join(SOLVERS)})",
                        file=source, path="solver", line=lines.get(("solver",)))
    problem = compile_spec(spec, lines, source, memory_budget=memory_budget, solver=solver)
    robust = robust_setup(spec, lines, source)
    return CompiledSpec(spec, name, source, hashlib.sha256(raw).hexdigest(), problem, solver, raw, robust)


def _matrix(rows: list[list[Any]], params: dict[str, float], shape: tuple[int, int], key: str,
            source: str, lines: dict) -> np.ndarray:
    loc = ("model", key)
    if len(rows) != shape[0]:
        raise located_error(source, lines, loc, f"must have {shape[0]} rows, got {len(rows)}")
    out = np.zeros(shape)
    for i, row in enumerate(rows):
        if len(row) != shape[1]:
            raise located_error(source, lines, loc + (i,), f"must have {shape[1]} entries, got {len(row)}")
        for j, v in enumerate(row):
            if isinstance(v, str):
                try:
                    out[i, j] = evaluate(v, params)
                except ExprError as exc:
                    raise located_error(source, lines, loc + (i, j), str(exc)) from None
            else:
                out[i, j] = float(v)
    return out


def estimate_memory(n: int, width: int, support: int, solver: str, time_varying: bool = False) -> float:
    """Bytes a solve on ``n`` samples needs, roughly (measured with ``make bench``).  A
    time-varying model adds its per-sample blocks (the banded method keeps every sample's row
    band, its window and its block: ``2 bw + 1 + 2 support width`` doubles per unknown)."""
    if time_varying:
        extra = n * width * (2 * (support // 2) * width + 1 + 2 * support * width) * 8.0
        return estimate_memory(n, width, support, solver) + extra
    if solver == "sparse":
        # augmented KKT system: ~2 * support * width nonzeros per row, SuperLU fill on top
        return n * width * (support * width * 6 + 100) * 8.0
    # banded: LU factors (3 half-bands of (support//2)*width per unknown), kept only up to the
    # store budget (then checkpointed), plus the per-sample vectors (measured: 1.3 GB at n = 1e6)
    factors = n * width * (3 * (support // 2) * width + 1) * 8.0
    store = float(os.environ.get(BANDED_STORE_ENV, 1024)) * 1024**2
    return min(factors, store) + n * width * 16 * 8.0


def _size(nbytes: float) -> str:
    for unit, f in (("TiB", 1024**4), ("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if nbytes >= f:
            return f"{nbytes / f:.3g} {unit}"
    return f"{nbytes:.0f} B"


def build_model(spec: Spec, lines: dict | None = None, source: str = "<spec>",
                values: dict[str, float] | None = None) -> LinearModel:
    """The spec's model, with the parameters of ``values`` (name -> value) replacing the
    spec's (a robust scenario: the A/B/C expressions are evaluated again)."""
    lines = lines or {}
    mdl = spec.model
    values = values or {}
    if isinstance(mdl, CraneModel):
        pr = mdl.params.model_dump()
        pr.update(values)
        model = crane2d(pr["length"], pr["mass"], pr["damping"], pr["gravity"])
        return model
    if isinstance(mdl, Crane3dModel):  # the writers' view; the time-varying model after sampling
        pr = mdl.params
        zs = [row[2] for row in spec.reference.waypoints if len(row) == 3]
        for i, row in enumerate(spec.reference.waypoints):
            if len(row) == 3 and not row[2] < pr.height:
                raise located_error(source, lines, ("reference", "waypoints", i, 2),
                                    f"z = {row[2]:g} is not below the rope's suspension point (height "
                                    f"{pr.height:g} m): the rope length height - z must be > 0")
        return crane3d_view(pr.height - (min(zs) if zs else 0.0), pr.height, pr.mass, pr.damping, pr.gravity)
    params = {**mdl.params, **values}
    p, q = len(mdl.states), len(mdl.inputs)
    A = _matrix(mdl.A, params, (p, p), "A", source, lines)
    B = _matrix(mdl.B, params, (p, q), "B", source, lines)
    if mdl.outputs and isinstance(mdl.outputs[0], str):
        names = list(mdl.outputs)
        for i, nm in enumerate(names):
            if nm not in mdl.states:
                raise located_error(source, lines, ("model", "outputs", i),
                           f"{nm!r} is not a state (states: {', '.join(mdl.states)})")
        if len(set(names)) != len(names):
            raise located_error(source, lines, ("model", "outputs"), "tracked states must be unique")
        C = np.zeros((len(names), p))
        for i, nm in enumerate(names):
            C[i, mdl.states.index(nm)] = 1.0
        if mdl.output_names is not None:
            raise located_error(source, lines, ("model", "output_names"),
                       "only for a matrix C: tracked states are named already")
    else:
        rows = mdl.outputs
        if not rows:
            raise located_error(source, lines, ("model", "outputs"), "must name at least one tracked state")
        C = _matrix(rows, params, (len(rows), p), "outputs", source, lines)
        names = mdl.output_names or [f"y{i + 1}" for i in range(len(rows))]
        if len(names) != len(rows):
            raise located_error(source, lines, ("model", "output_names"),
                       f"must have {len(rows)} names, one per row of the output matrix")
        if not np.any(C):
            raise located_error(source, lines, ("model", "outputs"), "the output matrix is zero")
    model = LinearModel(A, B, C, tuple(mdl.states), tuple(mdl.inputs), tuple(names), "linear",
                        dict(params))
    return model


def compile_spec(spec: Spec, lines: dict | None = None, source: str = "<spec>", *,
                 memory_budget: int = DEFAULT_MEMORY_BUDGET, solver: str = SOLVERS[0]) -> TrackingProblem:
    """Turn a validated spec into a :class:`~gltrack.gls.problem.TrackingProblem`."""
    lines = lines or {}
    model = build_model(spec, lines, source)
    ref = spec.reference
    r = model.r
    wp = ref.waypoints
    if len(wp) < 2:
        raise located_error(source, lines, ("reference", "waypoints"), f"needs at least 2 waypoints, got {len(wp)}")
    for i, row in enumerate(wp):
        if len(row) != r:
            raise located_error(source, lines, ("reference", "waypoints", i),
                       f"needs {r} coordinates (one per tracked output: {', '.join(model.outputs)}), got {len(row)}")
    W = np.array(wp, dtype=float)
    for i in range(1, len(W)):
        if np.array_equal(W[i], W[i - 1]):
            raise located_error(source, lines, ("reference", "waypoints", i),
                       "repeats the previous waypoint (a zero-length segment has no duration; use dwell)")
    nseg = len(W) - 1
    speeds = ref.speeds
    if isinstance(speeds, list):
        if len(speeds) != nseg:
            raise located_error(source, lines, ("reference", "speeds"),
                       f"needs {nseg} speeds (one per segment) or one number, got {len(speeds)}")
        V = np.array(speeds, dtype=float)
    else:
        V = np.full(nseg, float(speeds))
    dwell = ref.dwell if isinstance(ref.dwell, list) else [ref.dwell, ref.dwell]
    with np.errstate(over="ignore"):  # an overflowing duration is refused below, with its figure
        duration = path_duration(W, V, dwell)
    support = stencil_support(spec)
    ratio = duration / ref.dt if math.isfinite(duration) else math.inf
    # float until known to be small: 1e300 s at 1e-9 s, or an infinite duration, is no int
    n_est = int(math.ceil(ratio)) + 1 if ratio < 1e15 else ratio
    width = 2 * model.p + model.q
    lim = spec.limits
    if spec.weights is None:  # and no limits (with limits the schema made it auto)
        raise located_error(source, lines, ("weights",),
                   "missing: give weights {mu1, mu2} (s, s^2 for position inputs), or limits (then "
                   "weights: auto finds the smallest time constant meeting them)")
    if isinstance(spec.weights, AutoWeightsSpec) and not any(
            getattr(lim, k) is not None for k in ("velocity", "acceleration", "jerk", "position")):
        raise located_error(source, lines, ("weights",),
                   "weights: auto searches the smallest time constant meeting the limits, and there are "
                   "none: give limits or fixed weights {mu1, mu2}")
    mus = start_weights(spec.weights)
    # a grid too coarse for the optimal motion is refined inside the solve (gltrack.gls.driver.solve)
    refine = 1
    if not isinstance(spec.weights, AutoWeightsSpec) and mus[-1] > 0 and np.all(np.isfinite(model.A)):
        refine = min(grid_refinement(model.A, model.B, model.C, mus, ref.dt), MAX_GRID_REFINEMENT)
    need = estimate_memory(n_est * refine, width, support, solver, model.kind == "crane3d")
    if not math.isfinite(need) or need > memory_budget:
        count = f"{n_est:,}" if isinstance(n_est, int) else f"{n_est:.3g}"
        raise located_error(source, lines, ("reference", "dt"),
                   f"the grid would have {count} samples ({duration:.6g} s at dt = {ref.dt:g} s), "
                   f"needing about {_size(need)}, over the {_size(memory_budget)} memory budget "
                   f"(--memory-budget or ${MEMORY_BUDGET_ENV})")
    if n_est < support:
        raise located_error(source, lines, ("reference", "dt"),
                   f"the path has only {n_est} samples, fewer than the stencil support {support}")
    reference = sample_path(W, V, dwell, ref.dt)
    if mus[-1] <= 0:
        raise located_error(source, lines, ("weights", "mu2"),
                   "must be > 0: with no penalty on the input acceleration the optimal input is not unique "
                   "(the problem is ill-posed)")
    if lim.enforce == "hard" and isinstance(spec.weights, AutoWeightsSpec):
        raise located_error(source, lines, ("limits", "enforce"),
                   "enforce: hard minimises the tracking error with the given weights; it cannot be "
                   "combined with weights: auto (give mu1, mu2)")
    for key in ("velocity", "acceleration", "jerk", "position"):
        val = getattr(lim, key)
        if isinstance(val, dict):
            for ax in val:
                if ax not in model.inputs:
                    raise located_error(source, lines, ("limits", key, ax),
                               f"unknown input axis {ax!r} (inputs: {', '.join(model.inputs)})")
    if spec.export is not None:
        validate_export(spec, model, reference, source, lines)
    if model.kind == "crane3d":
        return _crane3d_problem(spec, reference, mus, support, source, lines)
    return TrackingProblem(model, reference, mus, support)


def _crane3d_problem(spec: Spec, reference: Reference, mus: tuple[float, ...], support: int, source: str,
                     lines: dict) -> TrackingProblem:
    """The hoist plan from the z column (``l = height - z``, corner blends sized by the limits of
    axis ``l``), and the horizontal motion's time-varying problem on the xL, yL columns."""
    pr = spec.model.params
    if spec.limits.enforce == "hard":
        raise located_error(source, lines, ("limits", "enforce"),
                            "enforce: hard is not available for crane3d (a time-varying model); use check")
    if isinstance(spec.weights, AutoWeightsSpec):
        raise located_error(source, lines, ("weights",),
                            "weights: auto is not available for crane3d yet; give fixed weights {mu1, mu2}")

    def axis_limit(key: str) -> float | None:
        val = getattr(spec.limits, key)
        if isinstance(val, dict):
            val = val.get("l")
        return None if val is None else float(val)

    horizon = float(reference.t[-1])
    jumps = -reference.kink_jumps[:, 2]  # l = height - z
    plan = blend_plan(reference.kink_times, jumps, pr.height - float(reference.xi[0, 2]), horizon, pr.blend,
                      axis_limit("acceleration"), axis_limit("jerk"))
    model = crane3d(plan, horizon, pr.height, pr.mass, pr.damping, pr.gravity)
    horizontal = Reference(reference.t, reference.xi[:, :2].copy(), reference.dt, reference.waypoint_times,
                           reference.kink_times, reference.kink_jumps[:, :2].copy())
    return TrackingProblem(model, horizontal, mus, support, hoist=plan, reference3=reference)


def validate_export(spec: Spec, model: LinearModel, reference: Reference, source: str = "<spec>",
                    lines: dict | None = None) -> None:
    """Checks of the export block that need the model and the grid (raise SpecError)."""
    ex = spec.export
    if ex is None:
        return
    dt = reference.dt
    cycle = ex.cycle if ex.cycle is not None else dt
    cyc_loc = ("export", "cycle") if ex.cycle is not None else ("reference", "dt")
    horizon = (reference.n - 1) * dt
    n_stream = int(math.ceil(horizon / cycle - 1e-7)) + 1
    if n_stream > MAX_STREAM_SAMPLES:
        raise located_error(source, lines, cyc_loc, f"the {horizon:.6g} s path at a {cycle:g} s cycle has "
                       f"{n_stream:,} samples, more than the {MAX_STREAM_SAMPLES:,} allowed")
    q = model.q
    fr = ex.frame
    if fr is not None and fr.axes is not None:
        for i, ax in enumerate(fr.axes):
            if ax not in model.inputs:
                raise located_error(source, lines, ("export", "frame", "axes", i),
                               f"{ax!r} is not an input (inputs: {', '.join(model.inputs)})")
        if len(set(fr.axes)) != len(fr.axes) or len(fr.axes) not in (2, 3):
            raise located_error(source, lines, ("export", "frame", "axes"),
                           "must name 2 or 3 different inputs (x, y[, z] of the path)")
    naxes = len(fr.axes) if fr is not None and fr.axes is not None else (q if q in (2, 3) else None)
    if fr is not None and fr.height is not None and naxes == 3:
        raise located_error(source, lines, ("export", "frame", "height"),
                       "only for 2 position axes: with 3 the third axis is the height")
    for i, fmt in enumerate(ex.formats):
        if fmt in CARTESIAN_FORMATS and naxes is None:
            raise located_error(source, lines, ("export", "formats", i),
                           f"{fmt!r} needs 2 or 3 position axes (x, y[, z]); the model has {q} input(s) "
                           f"({', '.join(model.inputs)}); name them in export.frame.axes")
    if fr is not None and naxes is None:
        raise located_error(source, lines, ("export", "frame"),
                       f"a frame needs 2 or 3 position axes; the model has {q} input(s) "
                       f"({', '.join(model.inputs)})")
    if "ros2" in ex.formats or ex.ros2 is not None:
        if whole_ns(cycle) is None:
            raise located_error(source, lines, cyc_loc,
                           f"ros2 needs a cycle of a whole number of nanoseconds, got {cycle!r}")
        if ex.ros2 is not None and ex.ros2.joint_names is not None:
            names = ex.ros2.joint_names
            if len(names) != q or len(set(names)) != q:
                raise located_error(source, lines, ("export", "ros2", "joint_names"),
                               f"needs {q} different names, one per input ({', '.join(model.inputs)})")
    if "urscript" in ex.formats:
        ur = ex.urscript or URScriptOptions()
        base = UR_PERIOD[ur.controller]
        mult = cycle / base
        if cycle < base * (1 - 1e-9) or abs(mult - round(mult)) > 1e-6:
            raise located_error(source, lines, cyc_loc,
                           f"urscript on a {ur.controller} controller needs a cycle that is a multiple of "
                           f"{base:g} s, got {cycle:g} s")
        if n_stream > ur.max_samples:
            loc = ("export", "urscript", "max_samples") if ex.urscript is not None else ("export", "formats")
            raise located_error(source, lines, loc,
                           f"the program would have {n_stream:,} servoj samples, more than max_samples = "
                           f"{ur.max_samples:,} (a UR controller loads the whole script; stream long paths "
                           f"over RTDE instead, or raise max_samples)")
    unused = [k for k, key in (("cam", "cam"), ("ros2", "ros2"), ("urscript", "urscript"))
              if getattr(ex, key) is not None and k not in ex.formats]
    if unused:
        raise located_error(source, lines, ("export", unused[0]),
                       f"options for {unused[0]!r}, which is not in export.formats")
