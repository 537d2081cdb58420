"""The spec format (version 1) as strict pydantic models; ``gltrack schema`` is their JSON Schema.

Unknown keys are errors and numbers must be numbers (a quoted "1.5" is a string).  The
``export:`` block's models are here too: what depends on the model (which inputs are the
Cartesian axes, how many joints) is checked once the model is built
(:func:`gltrack.spec.build.validate_export`).
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from ..constants import DEFAULT_SUPPORT, DEFAULT_TAU_RANGE, EXPORT_FORMATS, MAX_SUPPORT, SOLVERS
from .located import Entry, NonNeg, Num, PerAxis, PosNum, Strict

__all__ = ["Spec", "CraneModel", "CraneParams", "Crane3dModel", "Crane3dParams", "LinearModelSpec",
           "ReferenceSpec", "WeightsSpec", "AutoWeightsSpec", "LimitsSpec", "RobustSpec",
           "REL_RE", "ExportSpec", "UnitsSpec", "FrameSpec", "TableOptions", "CamOptions",
           "Ros2Options", "URScriptOptions", "NAME_RE", "IDENT_RE", "derivative_order", "stencil_support", "start_weights",
           "json_schema"]

NAME_RE = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9._-]*$")
IDENT_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: a relative bound of a ``robust.params`` range: ``-20%``, ``+5.5%``
REL_RE = re.compile(r"^\s*([-+]?[0-9]+(?:\.[0-9]*)?)\s*%\s*$")


# -- the export block ----------------------------------------------------------------------

class UnitsSpec(Strict):
    """Units of a table format: lengths in m or mm, time in s or ms (velocities are
    length/time, accelerations length/time²)."""

    length: Literal["m", "mm"] = "m"
    time: Literal["s", "ms"] = "s"


class FrameSpec(Strict):
    """Path coordinates -> robot base frame (Cartesian formats)."""

    axes: list[str] | None = Field(
        None, description="the inputs that are the path's x, y (and z) coordinates, in that order "
                          "(default: all inputs, when there are 2 or 3)")
    offset: Annotated[list[Num], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="base-frame position of the path origin (m)")
    rotation_deg: Num = Field(0.0, description="rotation of the path frame about the base z axis (degrees)")
    height: Num | None = Field(None, description="z of the path plane in the path frame (m), 2 axes only")
    orientation: Annotated[list[Num], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        description="fixed tool orientation in the base frame, rotation vector [rx, ry, rz] (rad)")


class TableOptions(Strict):
    units: UnitsSpec | None = Field(None, description="default: export.units")


class CamOptions(Strict):
    units: UnitsSpec | None = Field(None, description="default: export.units")
    delimiter: Literal[",", ";", "tab"] = ","
    header: bool = Field(True, description="first row names the columns")
    decimals: int | None = Field(
        9, description="fixed decimals for every number (default 9); null: shortest exact form")

    @field_validator("decimals")
    @classmethod
    def _decimals(cls, v: int | None) -> int | None:
        if v is not None and not 0 <= v <= 17:
            raise ValueError("decimals must be between 0 and 17 (or null)")
        return v


_ROS_NAME = r"^[A-Za-z_][A-Za-z0-9_/]*$"


class Ros2Options(Strict):
    joint_names: list[Annotated[str, Field(pattern=_ROS_NAME)]] | None = Field(
        None, description="JointTrajectory joint names, one per input (default: the input names)")
    frame_id: Annotated[str, Field(pattern=_ROS_NAME)] = Field(
        "base_link", description="header.frame_id of the MultiDOFJointTrajectory")
    cartesian_joint: Annotated[str, Field(pattern=_ROS_NAME)] = Field(
        "tool", description="the one joint name of the MultiDOFJointTrajectory")


class URScriptOptions(Strict):
    controller: Literal["e-series", "cb3"] = Field(
        "e-series", description="e-series (2 ms cycle) or cb3 (8 ms); the cycle must be a multiple")
    lookahead_time: Num = Field(0.1, description="servoj lookahead_time (s), 0.03..0.2")
    gain: Num = Field(300.0, description="servoj gain, 100..2000")
    start_speed: PosNum = Field(0.5, description="joint speed of the movej to the start pose (rad/s)")
    start_acceleration: PosNum = Field(1.0, description="joint acceleration of that movej (rad/s^2)")
    max_samples: int = Field(20_000, description="refuse programs with more servoj samples than this")

    @field_validator("lookahead_time")
    @classmethod
    def _lookahead(cls, v: float) -> float:
        if not 0.03 <= v <= 0.2:
            raise ValueError(f"must be between 0.03 and 0.2 s (URScript servoj), got {v!r}")
        return v

    @field_validator("gain")
    @classmethod
    def _gain(cls, v: float) -> float:
        if not 100 <= v <= 2000:
            raise ValueError(f"must be between 100 and 2000 (URScript servoj), got {v!r}")
        return v

    @field_validator("max_samples")
    @classmethod
    def _max(cls, v: int) -> int:
        if not 1 <= v <= 1_000_000:
            raise ValueError(f"must be between 1 and 1000000, got {v!r}")
        return v


class ExportSpec(Strict):
    """Controller-ready outputs: cycle, frame, units, formats."""

    cycle: PosNum | None = Field(None, description="controller cycle (s); default: reference.dt (no resampling)")
    formats: list[Literal[EXPORT_FORMATS]] = Field(
        default_factory=lambda: ["csv", "json"],
        description="formats to write; csv (setpoints.csv) and json (setpoints.json) are always written")
    frame: FrameSpec | None = None
    units: UnitsSpec = Field(default_factory=UnitsSpec, description="units of csv, json and cam")
    csv: TableOptions | None = None
    json_: TableOptions | None = Field(None, alias="json")
    cam: CamOptions | None = None
    ros2: Ros2Options | None = None
    urscript: URScriptOptions | None = None

    @field_validator("formats")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError("formats must not repeat")
        return v


# -- the spec ------------------------------------------------------------------------------

class CraneModel(Strict):
    """The paper's overhead crane (eq. 5): states xL, vxL, yL, vyL; inputs xT, yT."""

    type: Literal["crane2d"]
    params: "CraneParams"


class CraneParams(Strict):
    length: PosNum = Field(description="rope length l (m)")
    mass: PosNum = Field(description="load mass m (kg)")
    damping: NonNeg = Field(0.0, description="viscous damping b (kg/s)")
    gravity: PosNum = Field(9.81, description="g (m/s^2)")


class Crane3dModel(Strict):
    """A crane hoisting while it travels: inputs xT, yT (trolley) and l (rope length, the
    hoist); states xL, vxL, yL, vyL; tracked outputs xL, yL and zL = height - l."""

    type: Literal["crane3d"]
    params: "Crane3dParams"


class Crane3dParams(Strict):
    height: PosNum = Field(description="height of the rope's suspension point above the floor (m)")
    mass: PosNum = Field(description="load mass m (kg)")
    damping: NonNeg = Field(0.0, description="viscous damping b (kg/s)")
    gravity: PosNum = Field(9.81, description="g (m/s^2)")
    blend: PosNum = Field(0.5, description="half-width of the hoist's corner blends (s); widened where the "
                          "hoist's acceleration or jerk limit (axis l) needs it")


class LinearModelSpec(Strict):
    """A general linear model x' = A x + B u; entries are numbers or expressions over params."""

    type: Literal["linear"]
    params: dict[str, Num] = Field(default_factory=dict)
    states: list[str] = Field(min_length=1)
    inputs: list[str] = Field(min_length=1)
    A: list[list[Entry]]
    B: list[list[Entry]]
    outputs: Union[list[str], list[list[Entry]]] = Field(
        description="tracked states by name, or a matrix C (one row per tracked output)")
    output_names: list[str] | None = Field(None, description="names of the rows of a matrix C")

    @field_validator("params")
    @classmethod
    def _param_names(cls, v: dict[str, float]) -> dict[str, float]:
        for k in v:
            if not IDENT_RE.match(k):
                raise ValueError(f"parameter name {k!r} is not an identifier")
        return v

    @field_validator("states", "inputs", "output_names")
    @classmethod
    def _names(cls, v: list[str] | None) -> list[str] | None:
        if v is None:
            return v
        for k in v:
            if not IDENT_RE.match(k):
                raise ValueError(f"signal name {k!r} must be an identifier ([A-Za-z_][A-Za-z0-9_]*)")
        if len(set(v)) != len(v):
            raise ValueError("names must be unique")
        return v


class ReferenceSpec(Strict):
    dt: PosNum = Field(description="sample time (s)")
    dwell: Union[NonNeg, Annotated[list[NonNeg], Field(min_length=2, max_length=2)]] = Field(
        description="seconds at rest at the first and at the last waypoint")
    waypoints: list[list[Num]] = Field(description="one row per waypoint, one column per tracked output")
    speeds: Union[PosNum, list[PosNum]] = Field(description="m/s along each segment, or one for all")


class WeightsSpec(Strict):
    mu1: NonNeg = Field(description="weight of the input velocity")
    mu2: NonNeg = Field(description="weight of the input acceleration")
    mu3: NonNeg | None = Field(None, description="weight of the input jerk (optional)")


class AutoWeightsSpec(Strict):
    """``weights: auto``: the smallest time constant tau (s) meeting every limit, with
    mu1 = ratio * tau (s) and mu2 = tau**2 (s**2)."""

    mode: Literal["auto"]
    ratio: PosNum = Field(1.0, description="dimensionless: mu1 = ratio * tau (s), mu2 = tau**2 (s**2)")
    range: Annotated[list[PosNum], Field(min_length=2, max_length=2)] = Field(
        list(DEFAULT_TAU_RANGE), description="searched range of tau [lo, hi] (s)")
    tolerance: PosNum | None = Field(
        None, description="largest acceptable max tracking error (output units, m for the crane); "
                          "default 5 % of the largest waypoint extent")

    @field_validator("range")
    @classmethod
    def _range(cls, v: list[float]) -> list[float]:
        if not v[0] < v[1]:
            raise ValueError(f"must be [lo, hi] with lo < hi, got {v}")
        return v


def _weights_kind(v: Any) -> str | None:
    if isinstance(v, dict):
        return "auto-weights" if "mode" in v else "fixed-weights"
    return None


Weights = Annotated[
    Union[Annotated[WeightsSpec, Tag("fixed-weights")], Annotated[AutoWeightsSpec, Tag("auto-weights")]],
    Discriminator(_weights_kind, custom_error_type="weights_form",
                  custom_error_message="must be 'auto', {mode: auto, ratio: R, range: [lo, hi], tolerance: E} "
                                       "or a mapping with mu1, mu2 (and optional mu3)"),
]


Bounds = Annotated[list[Num], Field(min_length=2, max_length=2)]


class LimitsSpec(Strict):
    velocity: PerAxis | None = None
    acceleration: PerAxis | None = None
    jerk: PerAxis | None = None
    position: dict[str, Bounds] | None = Field(None, description="per input axis: [lo, hi] (the rails)")
    norm: bool = Field(False, description="rate limits bound the vector norm over the input axes")
    enforce: Literal["check", "hard"] = Field(
        "check", description="check: report violations; hard: minimum-error trajectory within the limits")

    @field_validator("position")
    @classmethod
    def _bounds(cls, v: dict[str, list[float]] | None) -> dict[str, list[float]] | None:
        for ax, (lo, hi) in (v or {}).items():
            if not lo < hi:
                raise ValueError(f"{ax}: must be [lo, hi] with lo < hi, got {[lo, hi]}")
        return v

    @model_validator(mode="after")
    def _norm_scalar(self) -> "LimitsSpec":
        if self.norm:
            for key in ("velocity", "acceleration", "jerk"):
                if isinstance(getattr(self, key), dict):
                    raise ValueError(f"with norm: true, {key} must be one number (a limit on the "
                                     "vector norm over the input axes), not per axis")
        return self


RangeEnd = Union[Annotated[float, Field(strict=True, allow_inf_nan=False)], str]


class RobustSpec(Strict):
    """``robust:``: one input for a family of models (:mod:`gltrack.limits.robust`)."""

    params: dict[str, Annotated[list[RangeEnd], Field(min_length=2, max_length=2)]] = Field(
        min_length=1, description="model parameter -> [lo, hi]: numbers, or percentages of the nominal value "
                                  "('-20%', '+20%'); crane params or a linear model's params")
    scenarios: int = Field(5, ge=1, le=101, description="models spread evenly over each range (a grid for "
                                                         "several parameters); 1: the middle of the range")
    objective: Literal["mean", "worst"] = Field("mean", description="mean or worst of the scenarios' tracking costs")
    residual: PosNum | None = Field(None, description="bound on the residual motion after the end of every model "
                                                      "of the ranges (the scenarios and between them): "
                                                      "the distance of the tracked outputs from the final waypoint "
                                                      "(output units, m)")
    hold: NonNeg | None = Field(None, description="bound on each input's excursion from its rest position "
                                                  "during the dwells (input units, m; 0: held)")

    @field_validator("params")
    @classmethod
    def _ends(cls, v: dict[str, list]) -> dict[str, list]:
        for name, ends in v.items():
            for e in ends:
                if isinstance(e, str) and not REL_RE.match(e):
                    raise ValueError(f"{name}: {e!r} is neither a number nor a percentage such as '-20%'")
        return v


class Spec(Strict):
    """A gltrack spec, version 1."""

    version: Literal[1] = 1
    name: str | None = Field(None, description="output folder name; default: the file stem")
    model: Union[CraneModel, Crane3dModel, LinearModelSpec] = Field(discriminator="type")
    reference: ReferenceSpec
    weights: Weights | None = Field(
        None, description="default: auto when limits are given (required otherwise)")
    limits: LimitsSpec = Field(default_factory=LimitsSpec)
    solver: Literal[SOLVERS] | None = Field(None, description=f"linear solver (default: {SOLVERS[0]})")
    support: int | None = Field(None, description=f"stencil support length of D (odd, >= 2*m+1); default "
                                f"{DEFAULT_SUPPORT}, with a jerk weight (mu3) {DEFAULT_SUPPORT + 2}")
    error_estimate: bool | None = Field(None, description="estimate the discretisation error by a second solve "
                                        "with a longer stencil, and refuse unreliable setpoints (exit 3); "
                                        "default: on up to 200 000 samples")
    export: ExportSpec | None = Field(None, description="controller cycle, frame, units and formats")
    robust: RobustSpec | None = Field(None, description="one input for a range of model parameters "
                                      "(rope lengths, loads): scenario models sharing the input")

    @field_validator("name")
    @classmethod
    def _name(cls, v: str | None) -> str | None:
        if v is not None and (not NAME_RE.match(v) or v in (".", "..")):
            raise ValueError("name may contain only letters, digits, '.', '_' and '-', and may not start with '.'")
        return v

    @field_validator("support")
    @classmethod
    def _support(cls, v: int | None) -> int | None:
        if v is not None and (v < 3 or v % 2 == 0 or v > MAX_SUPPORT):
            raise ValueError(f"support must be an odd integer between 3 and {MAX_SUPPORT}")
        return v

    @field_validator("weights", mode="before")
    @classmethod
    def _auto(cls, v: Any) -> Any:
        return {"mode": "auto"} if v == "auto" else v

    @model_validator(mode="after")
    def _default_weights(self) -> "Spec":
        # limits and no weights: the smallest tau meeting them (weights: auto); neither is an
        # error in build (no fixed weight suits every machine: mu scales with it)
        if self.weights is None and _has_limits(self.limits):
            self.weights = AutoWeightsSpec(mode="auto")
        return self

    @model_validator(mode="after")
    def _weights_vs_support(self) -> "Spec":
        m = derivative_order(self.weights)
        if self.support is not None and self.support < 2 * m + 1:
            raise ValueError(f"support {self.support} is too short for derivative weights up to "
                             f"order {m}: needs >= {2 * m + 1}")
        return self


CraneModel.model_rebuild()
Crane3dModel.model_rebuild()


def stencil_support(spec: Spec) -> int:
    """The stencil support of ``spec``: as given, else the default for its derivative order
    (the 6th-derivative stencil of a jerk weight needs two more points for the same order of
    accuracy: 7 points make it second order, 9 fourth order)."""
    if spec.support is not None:
        return spec.support
    return DEFAULT_SUPPORT if derivative_order(spec.weights) <= 2 else DEFAULT_SUPPORT + 2


def _has_limits(lim: LimitsSpec) -> bool:
    return any(getattr(lim, k) is not None for k in ("velocity", "acceleration", "jerk", "position"))


def derivative_order(weights) -> int:
    """Highest penalised input derivative m of a weights spec (3 with a jerk weight)."""
    return 3 if getattr(weights, "mu3", None) else 2


def start_weights(weights) -> tuple[float, ...]:
    """The weights of the problem: the given ones, or for ``auto`` those at the bottom of the
    searched range (the search replaces them)."""
    if isinstance(weights, AutoWeightsSpec):
        tau = weights.range[0]
        return (weights.ratio * tau, tau * tau)
    return (weights.mu1, weights.mu2, weights.mu3) if weights.mu3 else (weights.mu1, weights.mu2)


def json_schema() -> dict:
    schema = Spec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "gltrack spec (version 1)"
    # the documented short form `weights: auto` (the parser turns it into {mode: auto})
    auto = {"const": "auto", "description": "automatic weights: the smallest time constant tau "
                                            "(mu1 = tau, mu2 = tau^2) meeting every limit"}
    w = schema["properties"]["weights"]
    forms = w["oneOf"] if "oneOf" in w else next(a["oneOf"] for a in w["anyOf"] if "oneOf" in a)
    forms.append(auto)
    return schema
