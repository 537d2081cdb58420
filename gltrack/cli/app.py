"""Command-line interface: a thin layer over the library.

``main()`` turns library errors into one-line messages and exit codes
(:class:`gltrack.errors.ExitStatus`); commands do no error handling of their own.  The
library behind each command (numpy, scipy, pydantic) is imported inside that command, so
``gltrack --help`` and ``gltrack schema`` start without the numerics.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from typer.core import TyperCommand, TyperGroup

from .._version import __version__
from ..constants import COMMAND_LINE, SOLVERS
from ..errors import ExitStatus, GateError, GltrackError, SpecError
from .console import describe_error, error_line, failure_status
from .verify_cmds import register as register_verify
from .verify_cmds import verify_after_compile


class _FlagsShowNoValue:
    """Flags (``--help``, ``--version``, ``--quiet`` ...) take no value: show none (typer's
    rich help would show them as taking a ``<bool>``)."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        for p in params:
            if getattr(p, "is_flag", False) and getattr(p, "metavar", None) is None:
                p.metavar = ""
        return params


class GltrackGroup(_FlagsShowNoValue, TyperGroup):
    pass


class GltrackCommand(_FlagsShowNoValue, TyperCommand):
    pass


app = typer.Typer(
    name="gltrack",
    help="Batch trajectory compiler for optimal path tracking (Global Least Squares).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain text: brackets in help texts ('gltrack[mujoco]') are not markup, and a docstring's
    # line breaks are joined into paragraphs instead of breaking lines mid-sentence
    rich_markup_mode=None,
    context_settings={"max_content_width": 1000},  # wrap at the terminal's width, not at 80
    cls=GltrackGroup,
)
_command = app.command


def _gltrack_command(*args, **kwargs):
    kwargs.setdefault("cls", GltrackCommand)
    return _command(*args, **kwargs)


app.command = _gltrack_command  # every command, here and in verify_cmds, shows flags as flags

_state = {"traceback": False}


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gltrack {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[Optional[bool], typer.Option("--version", callback=_version, is_eager=True,
                                                    help="Print the version and exit.")] = None,
    traceback: Annotated[bool, typer.Option("--traceback", help="Show the Python traceback on errors.")] = False,
) -> None:
    _state["traceback"] = traceback


@app.command("compile")
def compile_cmd(
    specs: Annotated[list[Path], typer.Argument(help="Spec files (YAML).", show_default=False, metavar="SPEC")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("out"),
    solver: Annotated[Optional[str], typer.Option("--solver", help=f"{' or '.join(SOLVERS)} (default {SOLVERS[0]}).")] = None,
    keep_going: Annotated[bool, typer.Option("--keep-going", "-k",
                                             help="Compile the other specs after a bad one.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary table.")] = False,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes (0: one per CPU).")] = 1,
    verify: Annotated[bool, typer.Option("--verify", help="Then run `gltrack verify` (default options) on each "
                                         "folder written; a broken tolerance exits 1.")] = False,
    memory_budget: Annotated[Optional[str], typer.Option(
        "--memory-budget", help="Refuse a spec whose solve would need more memory than this, before "
        "allocating (e.g. 2GiB, 512MiB; default $GLTRACK_MEMORY_BUDGET or 8GiB).")] = None,
) -> None:
    """Compile each SPEC into OUT/<name>/: setpoints, predicted trajectory and limit report.

    Exit 0: all compiled within limits; 1: compiled, but a limit is violated; 2: invalid
    input or output folder; 3: the numerical solve failed.  With several specs the exit
    status is the worst of them.
    """
    from .batch import compile_specs  # the library, only when a command runs

    outcomes, worst = compile_specs(specs, out, solver, keep_going=keep_going, quiet=quiet, jobs=jobs,
                                    memory_budget=memory_budget, traceback=_state["traceback"])
    if verify:
        for o in outcomes:
            if o.data is not None:
                o.status = max(o.status, int(verify_after_compile(Path(out) / o.data[0].name, quiet)))
                worst = max(worst, o.status)
    if not quiet:
        _summary([o.row for o in outcomes])
    raise typer.Exit(int(worst))


def _peak_limit(checks) -> str:
    """``peak/limit`` of the worst axis (the largest peak / limit), ``peak`` when unlimited."""
    if not checks:
        return "-"
    worst = max(checks, key=lambda c: c.peak / c.limit if c.limit else 0.0)
    peak = max(c.peak for c in checks)
    return f"{worst.peak:.3g}/{worst.limit:.3g}" if worst.limit else f"{peak:.3g}"


def summary_table(rows, width: int | None = None):
    """The compile summary: fits 80 columns (names never cut, numbers never cut), with units;
    ``samples`` counts the setpoint stream written (the export's cycle when resampled)."""
    from rich import box
    from rich.table import Table

    table = Table(title="gltrack compile", box=box.SIMPLE_HEAD, pad_edge=False, padding=(0, 1), collapse_padding=True,
                  width=width,
                  caption="samples: rows of setpoints.csv (on the export cycle when resampled); err: tracking "
                          "error rms/max in mm; vel, acc: peak/limit of the worst axis in m/s, m/s² (the model's "
                          "units for type: linear)", caption_justify="left")
    table.add_column("spec", justify="left", overflow="fold")  # a long name wraps, never cut
    for col in ("samples", "err mm", "vel m/s", "acc m/s²", "time s"):
        table.add_column(col, justify="right", no_wrap=True)
    table.add_column("status", justify="left", no_wrap=True)
    for path, data, status in rows:
        if data is None:
            table.add_row(path, "-", "-", "-", "-", "-", "[red]ERROR[/red]")
            continue
        compiled, result, elapsed = data
        rep = result.report
        cells = [_peak_limit([c for c in result.limits if c.quantity == q]) for q in ("velocity", "acceleration")]
        m = result.metrics
        err = f"{1e3 * m['rms_error']:.3g}/{1e3 * m['max_error']:.3g}"
        table.add_row(compiled.name, str(rep.get("samples", rep["n"])), err, cells[0], cells[1], f"{elapsed:.2f}",
                      "[green]OK[/green]" if status == ExitStatus.OK else "[red]FAIL[/red]")
    return table


def _summary(rows) -> None:
    from rich.console import Console

    con = Console(stderr=False, highlight=False, width=None if sys.stdout.isatty() else 100)
    con.print(summary_table(rows))
    for line in robust_lines(rows):
        con.print(line, markup=False)


def robust_lines(rows) -> list[str]:
    """One line per robust program under the summary: its err is the nominal model's, and
    what the residual bound gives over the range."""
    out = []
    for _path, data, _status in rows:
        rb = data[1].report.get("robust") if data is not None else None
        if rb is None:
            continue
        names = ", ".join(rb["params"])
        line = (f"{data[0].name}: robust over {names} ({rb['scenario_count']} scenarios, objective {rb['objective']}); "
                "err is the nominal model's")
        rng = rb.get("worst_residual_range")
        if rng is not None:
            at = ", ".join(f"{k} = {v:.4g}" for k, v in rng["params"].items())
            line += (f"; residual <= {1e3 * rb['residual_limit']:.3g} mm over the range: worst {1e3 * rng['residual']:.3g}"
                     f" mm at {at} ({rng['points']} models checked, {_count(rng['exchange_rounds'], 'exchange round')})")
        out.append(line)
    return out


@app.command("schema")
def schema_cmd() -> None:
    """Print the JSON Schema of the spec format (for editors)."""
    import json

    from ..spec.schema import json_schema

    typer.echo(json.dumps(json_schema(), indent=2))


@app.command("check")
def check_cmd(
    folders: Annotated[list[Path], typer.Argument(help="Output folders OUT/<name>.", show_default=False, metavar="OUT/NAME")],
    fd_tol: Annotated[float, typer.Option("--fd-tol", help="Relative excess over a limit allowed for the "
                                          "central differences of the positions.")] = 0.01,
) -> None:
    """Deployment gate: re-check every file a controller plays against the spec in the folder.

    Independent of the solver.  The manifest in report.json (size and sha256 of every
    file), then each stream (setpoints.csv, setpoints.json, cam.csv, the ROS 2 and UR
    files) re-read in its own units and frame: a complete uniform grid on its cycle, the
    limits (the written columns, and central differences of the positions), rest at the
    first and last waypoint, agreement with setpoints.csv.

    One line per problem, naming the file and the sample.  Exit 0: everything holds; 1: a
    limit, rest or agreement violation (stdout); 2: a folder or file is missing, unreadable,
    incomplete or changed since it was compiled (stderr).
    """
    from ..verify.gate import check_folder

    if not (0 <= fd_tol < 1):
        raise SpecError(f"--fd-tol must be in [0, 1), got {fd_tol!r}", file=COMMAND_LINE)
    worst = ExitStatus.OK
    for folder in folders:
        try:
            rep = check_folder(folder, fd_tol=fd_tol)
        except GateError as exc:
            error_line(exc)
            worst = max(worst, ExitStatus.INVALID_INPUT)
            continue
        if rep.ok:
            typer.echo(rep.summary())
            continue
        for code, line in rep.lines():
            if code >= 2:
                error_line(line)
            else:
                typer.echo(line)
        worst = max(worst, ExitStatus(rep.exit_code))
    raise typer.Exit(int(worst))


register_verify(app, _state, describe_error)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, map errors to exit codes, never show a traceback for a
    user mistake (unless --traceback)."""
    try:
        rv = app(args=argv, standalone_mode=False)
        return int(rv) if isinstance(rv, int) else 0
    except SystemExit as exc:  # typer.Exit in standalone_mode=False returns; keep for safety
        return int(exc.code or 0)
    except (GltrackError, KeyboardInterrupt) as exc:
        return failure_status(exc, bool(_state["traceback"]))
    except Exception as exc:  # noqa: BLE001 - click usage errors and friends; anything else: one line
        # typer >= 0.2x vendors click (typer._click) and may come without click itself, so
        # usage errors are recognised by their interface, not their class
        if callable(getattr(exc, "show", None)) and isinstance(getattr(exc, "exit_code", None), int):
            exc.show()
            return int(exc.exit_code)
        if type(exc).__name__ == "Abort":
            error_line("aborted")
            return 130
        return failure_status(exc, bool(_state["traceback"]))


def run() -> None:
    code = main()
    sys.exit(code)


def _count(k: int, noun: str) -> str:
    """``1 exchange round``, ``2 exchange rounds``."""
    return f"{k} {noun}" if k == 1 else f"{k} {noun}s"
