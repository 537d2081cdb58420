"""What the CLI writes to the terminal besides tables: the one-line error message."""

from __future__ import annotations

import os
import sys
import threading
import time

__all__ = ["error_line", "warning_line", "describe_error", "failure_status", "StageLine", "PROGRESS_AFTER_S"]

#: a compile shows its stage on a terminal once it has run this long (seconds;
#: ``GLTRACK_PROGRESS_AFTER`` overrides it, for tests)
PROGRESS_AFTER_S = 2.0


def _one_line(msg: object) -> str:
    # always one line: a message quoting input (or a library's text) may hold line breaks
    return " ".join(str(msg).splitlines())


def describe_error(exc) -> str:
    """The message of a library error as the command line shows it: an argument error
    (:class:`gltrack.errors.OptionError`) names its flag."""
    from ..constants import COMMAND_LINE
    from ..errors import OptionError

    if isinstance(exc, OptionError):
        return f"{COMMAND_LINE}: --{exc.option.replace('_', '-')}: {exc.message}"
    return str(exc)


def failure_status(exc: BaseException, traceback: bool) -> int:
    """The exit status of an error that ended a command, after its one line on stderr: a
    library error's own status, 130 for an interrupt, 3 for anything else (an internal
    error).  With ``traceback`` (``--traceback``) the error is raised again instead."""
    from ..errors import ExitStatus, GltrackError

    if isinstance(exc, KeyboardInterrupt):
        error_line("interrupted")
        return 130
    if traceback:
        raise exc
    if isinstance(exc, GltrackError):
        error_line(describe_error(exc))
        return int(exc.exit_status)
    error_line(f"internal error: {type(exc).__name__}: {exc} (run with --traceback for details)")
    return int(ExitStatus.SOLVE_FAILED)


def error_line(msg: object, write: bool = True) -> str:
    """``gltrack: error: <msg>`` as one line on stderr (returned, and written unless ``write``)."""
    line = f"gltrack: error: {_one_line(msg)}\n"
    if write:
        sys.stderr.write(line)
    return line


def warning_line(msg: object) -> None:
    """``gltrack: warning: <msg>`` as one line on stderr."""
    sys.stderr.write(f"gltrack: warning: {_one_line(msg)}\n")


class StageLine:
    """One status line on stderr (a terminal) for a long compile: the spec, its stage
    (reading, solve, error estimate, limits, writing) and the time so far, redrawn in place
    by a background thread from ``after`` seconds on and erased when the compile ends.
    ``stage`` is the callback :func:`gltrack.compile.batch.compile_one` calls."""

    def __init__(self, label: str, stream=None, after: float | None = None, period: float = 0.25):
        self.label = label
        self.stream = stream or sys.stderr
        env = os.environ.get("GLTRACK_PROGRESS_AFTER")
        self.after = after if after is not None else (float(env) if env else PROGRESS_AFTER_S)
        self.period = period
        self.current = "starting"
        self.shown = False
        self._t0 = time.perf_counter()
        self._done = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="gltrack-progress", daemon=True)

    def __enter__(self) -> StageLine:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._done.set()
        self._thread.join()
        with self._lock:
            if self.shown:
                self.stream.write("\r\x1b[K")
                self.stream.flush()

    def stage(self, name: str) -> None:
        with self._lock:
            self.current = name
        if self.shown:
            self._draw()

    def _draw(self) -> None:
        with self._lock:
            if self._done.is_set():
                return
            t = time.perf_counter() - self._t0
            self.stream.write(f"\r\x1b[Kgltrack: {_one_line(self.label)}: {self.current} ({t:.1f} s)")
            self.stream.flush()
            self.shown = True

    def _run(self) -> None:
        if self._done.wait(self.after):
            return
        while not self._done.is_set():
            self._draw()
            self._done.wait(self.period)
