"""Exceptions and exit codes.

Errors subclass built-ins so library callers can catch either; the CLI maps each class to
one exit code and a one-line message.
"""

from __future__ import annotations

import enum

__all__ = [
    "ExitStatus",
    "GltrackError",
    "SpecError",
    "OptionError",
    "IllPosedError",
    "SolveError",
    "LimitUnattainable",
    "OutputError",
    "GateError",
    "ExprError",
    "YamlError",
]


class ExitStatus(enum.IntEnum):
    OK = 0
    LIMIT_VIOLATED = 1
    INVALID_INPUT = 2
    SOLVE_FAILED = 3


class GltrackError(Exception):
    """Base class: ``exit_status`` says how the CLI ends."""

    exit_status = ExitStatus.INVALID_INPUT


class SpecError(GltrackError, ValueError):
    """A spec file is invalid.  ``str()`` names file, key path and (where known) line."""

    exit_status = ExitStatus.INVALID_INPUT

    def __init__(self, message: str, *, file: str | None = None, path: str | None = None,
                 line: int | None = None):
        self.message = message
        self.file = file
        self.path = path
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = self.file or "<spec>"
        if self.line is not None:
            where += f":{self.line}"
        if self.path:
            where += f": {self.path}"
        return f"{where}: {self.message}"


class OptionError(GltrackError, ValueError):
    """A library argument (a command-line option, for the CLI) is invalid.

    ``option`` is the argument's name in the library (``sweep``, ``settle``); the CLI shows
    it as its flag.  ``str()`` is ``"<option>: <message>"``.
    """

    exit_status = ExitStatus.INVALID_INPUT

    def __init__(self, option: str, message: str):
        self.option = option
        self.message = message
        super().__init__(f"{option}: {message}")


class IllPosedError(GltrackError, ValueError):
    """The optimisation problem has no unique solution (a modelling mistake)."""

    exit_status = ExitStatus.SOLVE_FAILED


class SolveError(GltrackError, ArithmeticError):
    """The numerical solve failed or its result did not pass the accuracy checks."""

    exit_status = ExitStatus.SOLVE_FAILED


class LimitUnattainable(GltrackError, ValueError):
    """No trajectory of the requested kind meets the limits (exit 1, nothing written)."""

    exit_status = ExitStatus.LIMIT_VIOLATED


class OutputError(GltrackError, OSError):
    """The output folder cannot be written."""

    exit_status = ExitStatus.INVALID_INPUT


class GateError(GltrackError, ValueError):
    """An output folder cannot be checked (missing or corrupt files): exit 2."""

    exit_status = ExitStatus.INVALID_INPUT


class ExprError(ValueError):
    """A matrix-entry expression is not valid; the message says why (the spec layer adds
    the file, key and line)."""


class YamlError(ValueError):
    """A spec is not acceptable YAML; ``line`` is 1-based where known."""

    def __init__(self, message: str, line: int | None = None):
        self.message = message
        self.line = line
        super().__init__(message)
