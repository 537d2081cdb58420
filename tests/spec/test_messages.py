"""First contact: a spec error names the key as written, the likely key and the accepted
forms, on the line of the mistake (issue 12, section 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from gltrack.errors import SpecError
from gltrack.spec.build import parse_spec

ROOT = Path(__file__).resolve().parents[2]
PAPER = (ROOT / "specs" / "paper-crane.yaml").read_text()
ROBOT = (ROOT / "specs" / "paper-crane-robot.yaml").read_text()


def error(text: str) -> str:
    with pytest.raises(SpecError) as ei:
        parse_spec(text, "s.yaml")
    return str(ei.value)


def line_of(text: str, needle: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), start=1) if needle in ln)


@pytest.mark.parametrize("text, wrong, right", [
    (PAPER, "waypoints:", "waypionts:"),
    (PAPER, "  speeds:", "  sped:"),
    (PAPER, "limits:", "limts:"),
    (PAPER, "  params:", "  parms:"),
    (ROBOT, "  cycle: 0.004", "  cyle: 0.004"),
    (ROBOT, "    rotation_deg: 90", "    rotaton_deg: 90"),
])
def test_misspelt_key_names_itself_and_the_likely_key(text, wrong, right):
    bad = text.replace(wrong, right, 1)
    key = right.strip().rstrip(":").split(":")[0]
    good = wrong.strip().rstrip(":").split(":")[0]
    msg = error(bad)
    assert msg.startswith(f"s.yaml:{line_of(bad, right)}: "), msg
    assert msg.endswith(f"unknown key {key!r} (did you mean {good!r}?)"), msg
    assert "required key is missing" not in msg


def test_unknown_key_without_a_likely_one_lists_the_keys():
    msg = error(PAPER.replace("  dt: 0.01", "  dt: 0.01\n  colour: red"))
    assert msg.endswith("reference.colour: unknown key 'colour' (allowed here: dt, dwell, waypoints, speeds)"), msg


@pytest.mark.parametrize("old, new, forms", [
    ("dwell: [1.5, 1.5]", "dwell: [2]", "reference.dwell: must be one number (s at rest at both ends) or a list of "
                                          "two [first, last], got [2]"),
    ("speeds: [0.25, 0.2, 0.25, 0.2]", "speeds: {a: 1}", "reference.speeds: must be one number (m/s on every "
                                                         "segment) or a list of numbers, one per segment, got {'a': 1}"),
    ("limits: {velocity: 1.0, acceleration: 8.0}", "limits: {velocity: [1], acceleration: 8.0}",
     "limits.velocity: must be a number (every axis) or a mapping {axis: number}, got [1]"),
])
def test_union_lists_the_accepted_forms(old, new, forms):
    bad = PAPER.replace(old, new)
    assert old in PAPER
    msg = error(bad)
    assert msg == f"s.yaml:{line_of(bad, new.split(':')[0] + ':')}: {forms}", msg


def test_unknown_model_type_is_on_its_own_line():
    bad = PAPER.replace("type: crane2d", "type: crane")
    msg = error(bad)
    assert msg == f"s.yaml:{line_of(bad, 'type: crane')}: model.type: unknown model type 'crane' " \
                  "(expected 'crane2d', 'crane3d' or 'linear')", msg
    assert line_of(bad, "type: crane") != line_of(bad, "model:")
