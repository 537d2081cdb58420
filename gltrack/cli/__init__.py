"""The command line: the only place that knows flags, exit codes and the one-line message.

``app`` is the typer application, :func:`main` runs it and maps errors to exit codes."""

from .app import app, main, run

__all__ = ["app", "main", "run"]
