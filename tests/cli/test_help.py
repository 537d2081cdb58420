"""--help reads as written (issue 12, section 2): no markup swallowing brackets, paragraphs
not broken mid-sentence, flags shown as flags."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = ["", "compile", "schema", "check", "verify", "evaluate"]


def help_text(command: str, columns: int = 200) -> str:
    env = dict(os.environ, COLUMNS=str(columns), PYTHONPATH=str(ROOT), TERM="dumb")
    args = [sys.executable, "-m", "gltrack", *([command] if command else []), "--help"]
    r = subprocess.run(args, capture_output=True, text=True, env=env, cwd=str(ROOT), timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("command", COMMANDS)
def test_flags_take_no_value(command):
    text = help_text(command)
    assert "<bool>" not in text, text
    for line in text.splitlines():
        if line.strip().startswith(("--help", "--version", "--quiet", "-q,", "--mujoco", "--traceback")):
            assert "<" not in line.split("  ")[0], line


def test_brackets_survive():
    text = help_text("verify")
    assert "pip install 'gltrack[mujoco]'" in " ".join(text.split()), text


@pytest.mark.parametrize("command", ["compile", "check", "verify"])
def test_paragraphs_are_not_broken_mid_sentence(command):
    """On a wide terminal every paragraph of the docstring is one line: the docstring's own
    line breaks (at 100 columns of source) do not show."""
    from gltrack.cli.app import app

    cmd = next(c for c in app.registered_commands if c.name == command)
    doc = cmd.callback.__doc__
    paragraphs = [" ".join(p.split()) for p in doc.strip().split("\n\n")]
    lines = [" ".join(ln.split()) for ln in help_text(command, 400).splitlines()]
    for p in paragraphs:
        assert p in lines, (p, lines)


def test_version_is_a_flag():
    r = subprocess.run([sys.executable, "-m", "gltrack", "--version"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=str(ROOT), timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("gltrack "), r
