"""What the fuzz suite (tests/cli/test_fuzz.py) found, pinned as plain examples."""

import os

import pytest
from support.cli import invoke
from support.fuzz import assert_nothing_written, assert_one_error_line
from support.paper import ROOT

PAPER = (ROOT / "specs" / "paper-crane.yaml").read_text()


def compile_text(tmp_path, text):
    spec = tmp_path / "s.yaml"
    spec.write_bytes(text.encode() if isinstance(text, str) else text)
    code, _, err = invoke("compile", spec, "--out", tmp_path / "out", "-q")
    assert_one_error_line(err, spec)
    assert_nothing_written(tmp_path / "out")
    return code, err


@pytest.mark.parametrize("old,new", [("dt: 0.01", "dt: 5.0e-324"), ("dwell: [1.5, 1.5]", "dwell: 1.7e308"),
                                     ("speeds: [0.25, 0.2, 0.25, 0.2]", "speeds: 5.0e-324"),
                                     ("[0.30, 0]", "[1.0e308, 0]")])
def test_overflowing_grid_is_refused_with_a_short_figure(tmp_path, old, new):
    # was: internal error OverflowError (exit 3), or a 300-digit sample count in the message
    code, err = compile_text(tmp_path, PAPER.replace(old, new))
    assert code == 2 and "reference.dt: the grid would have" in err and "memory budget" in err, err
    assert len(err) < 400, err


@pytest.mark.parametrize("tagged", ["reference: !!python/object:os.system", "reference: !custom",
                                    "limits: !!set"])
def test_tags_on_mappings_are_refused(tmp_path, tagged):
    # was: silently ignored, the spec compiled
    key = tagged.split(":")[0]
    text = PAPER.replace(f"{key}:", tagged, 1) if key != "limits" else PAPER.replace(
        "limits: {velocity: 1.0, acceleration: 8.0}", "limits: !!set {velocity, acceleration}")
    code, err = compile_text(tmp_path, text)
    assert code == 2 and "unsupported YAML tag" in err, err


def test_nul_character_is_one_line(tmp_path):
    # was: the YAML reader's message spanned three lines
    code, err = compile_text(tmp_path, PAPER.replace("model", "mo\x00del", 1))
    assert code == 2 and "special characters are not allowed (character #x0000 at position" in err, err


def test_fifo_as_spec_is_refused_not_read(tmp_path):
    # was: blocked forever reading the pipe
    fifo = tmp_path / "s.yaml"
    os.mkfifo(fifo)
    code, _, err = invoke("compile", fifo, "--out", tmp_path / "out", "-q")
    assert code == 2 and err == f"gltrack: error: {fifo}: is not a regular file\n"
