"""What the CLI writes to the terminal besides tables: the one-line error message."""

from __future__ import annotations

import sys

__all__ = ["error_line", "warning_line"]


def _one_line(msg: object) -> str:
    # always one line: a message quoting input (or a library's text) may hold line breaks
    return " ".join(str(msg).splitlines())


def error_line(msg: object, write: bool = True) -> str:
    """``gltrack: error: <msg>`` as one line on stderr (returned, and written unless ``write``)."""
    line = f"gltrack: error: {_one_line(msg)}\n"
    if write:
        sys.stderr.write(line)
    return line


def warning_line(msg: object) -> None:
    """``gltrack: warning: <msg>`` as one line on stderr."""
    sys.stderr.write(f"gltrack: warning: {_one_line(msg)}\n")
