"""Located errors and the strict pydantic base: a service for every part of the spec.

Every error in a spec names the file, the key path (``reference.waypoints[2]``) and, where
YAML gives it, the line; :func:`located_error` builds one from a pydantic-style location.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import BaseModel, ConfigDict, Field

from ..errors import SpecError

__all__ = ["Strict", "Num", "PosNum", "NonNeg", "Entry", "PerAxis", "format_loc", "line_for", "located_error"]

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PosNum = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNeg = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Entry = Union[Annotated[float, Field(strict=True, allow_inf_nan=False)], str]
PerAxis = Union[PosNum, dict[str, PosNum]]


class Strict(BaseModel):
    """Base of every spec model: unknown keys are errors, numbers must be numbers."""

    model_config = ConfigDict(extra="forbid", strict=True)


def format_loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def line_for(lines: dict[tuple, int], loc: tuple) -> int | None:
    loc = tuple(loc)
    while loc:
        if loc in lines:
            return lines[loc]
        loc = loc[:-1]
    return lines.get(())


def located_error(source: str, lines: dict[tuple, int] | None, loc: tuple, message: str) -> SpecError:
    """A :class:`SpecError` for the key at ``loc`` of the spec file ``source``."""
    lines = lines or {}
    return SpecError(message, file=source, path=format_loc(loc), line=line_for(lines, loc))
