"""The command line: the only place that knows flags, exit codes and the one-line message.

:func:`main` runs a command line and returns its exit status (a plain ``compile`` is parsed
without building the typer application, :mod:`gltrack.cli.entry`); ``app`` is the typer
application (:mod:`gltrack.cli.app`), loaded on first use."""

from typing import Any

from .entry import app_module, main, run

__all__ = ["app", "main", "run"]


def __getattr__(name: str) -> Any:
    if name == "app":
        return app_module().app
    raise AttributeError(f"module 'gltrack.cli' has no attribute {name!r}")
