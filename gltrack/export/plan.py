"""The resolved ``export:`` block of a spec: controller cycle, formats, units, frame and the
options of each format (what the pipeline and the writers read).

The block itself is validated with the rest of the spec (:mod:`gltrack.spec.schema`,
:func:`gltrack.spec.build.validate_export`); :func:`plan_export` resolves its defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..core.frames import Frame
from ..core.model import LinearModel
from ..spec.schema import CamOptions, FrameSpec, Ros2Options, Spec, UnitsSpec, URScriptOptions

__all__ = ["ExportPlan", "plan_export"]


@dataclass
class ExportPlan:
    """The resolved export settings of one spec (what the writers read)."""

    cycle: float
    formats: tuple[str, ...]
    units: dict[str, UnitsSpec]  # per table format
    cartesian_axes: tuple[int, ...] | None  # indices of the inputs that are x, y(, z)
    frame: Frame | None
    ros2: Ros2Options = field(default_factory=Ros2Options)
    urscript: URScriptOptions = field(default_factory=URScriptOptions)
    cam: CamOptions = field(default_factory=CamOptions)
    explicit: bool = True  # False: no export block (the legacy outputs)


def plan_export(spec: Spec, model: LinearModel, dt: float) -> ExportPlan:
    """Resolve the export block (validated already) into an :class:`ExportPlan`."""
    ex = spec.export
    if ex is None:
        return ExportPlan(dt, ("csv", "json"), {"csv": UnitsSpec(), "json": UnitsSpec(), "cam": UnitsSpec()},
                          None, None, explicit=False)
    formats = ["csv", "json"] + [f for f in ex.formats if f not in ("csv", "json")]
    units = {"csv": (ex.csv.units if ex.csv and ex.csv.units else ex.units),
             "json": (ex.json_.units if ex.json_ and ex.json_.units else ex.units),
             "cam": (ex.cam.units if ex.cam and ex.cam.units else ex.units)}
    fr = ex.frame
    if fr is not None and fr.axes is not None:
        axes = tuple(model.inputs.index(a) for a in fr.axes)
    elif model.q in (2, 3):
        axes = tuple(range(model.q))
    else:
        axes = None
    frame = None
    if axes is not None:
        fs = fr or FrameSpec()
        frame = Frame(tuple(fs.offset), fs.rotation_deg, fs.height or 0.0, tuple(fs.orientation))
    return ExportPlan(ex.cycle if ex.cycle is not None else dt, tuple(formats), units, axes, frame,
                      ex.ros2 or Ros2Options(), ex.urscript or URScriptOptions(), ex.cam or CamOptions(), True)
