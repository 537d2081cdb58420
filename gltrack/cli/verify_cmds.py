"""CLI commands ``gltrack verify`` and ``gltrack evaluate`` (registered on the app by
:mod:`gltrack.cli.app`).  The library behind them is imported inside the commands."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Callable, Optional

import typer

from ..constants import COMMAND_LINE, SHAPERS
from ..errors import ExitStatus, GltrackError, SpecError
from .console import error_line as _err
from .console import warning_line as _warn

__all__ = ["register", "run_verify", "verify_after_compile"]


def _baselines(values: list[str] | None) -> tuple[str, ...]:
    out: list[str] = []
    for v in values or []:
        for part in v.split(","):
            part = part.strip().lower()
            if not part:
                continue
            if part not in SHAPERS:
                raise SpecError(f"--baseline must be one of {', '.join(SHAPERS)}, got {part!r}", file=COMMAND_LINE)
            if part not in out:
                out.append(part)
    return tuple(out)


def _positive(name: str, v: float | None, allow_none: bool = True) -> None:
    import math

    if v is None and allow_none:
        return
    if v is None or not (math.isfinite(v) and v > 0):
        raise SpecError(f"{name} must be a positive number, got {v!r}", file=COMMAND_LINE)


def run_verify(folder: Path, *, interp: str = "quintic", mujoco: bool = False, settle: float = 5.0,
               tol_prediction: float = 1e-3, tol_model: float = 1e-2, tol_reference: float | None = None,
               tol_sway: float | None = 1.0, tilt_bound: float = 10.0, baselines: tuple[str, ...] = (),
               sweeps: tuple[str, ...] = (), plots: bool = True, quiet: bool = False) -> int:
    """Verify one output folder, write its files, print the summary; return the exit status."""
    from ..io.outdir import load_output, update_output  # the library, only when a command runs
    from ..report.html import build_report
    from ..verify.run import VerifyOptions, model_params, owned_by_verify, parse_sweep, verify_files, verify_output

    for name, v in (("--tol-prediction", tol_prediction), ("--tol-model", tol_model),
                    ("--tol-reference", tol_reference), ("--tol-sway", tol_sway), ("--tilt-bound", tilt_bound),
                    ("--settle", settle)):
        _positive(name, v)
    out = load_output(folder)
    params = model_params(out.model)
    sims = ("linear", "spherical") + (("mujoco",) if mujoco else ())
    opts = VerifyOptions(interp=interp, simulators=sims, settle=settle, tol_prediction=tol_prediction,
                         tol_model=tol_model, tol_reference=tol_reference, tol_sway=tol_sway, tilt_bound=tilt_bound,
                         baselines=baselines, sweeps=tuple(parse_sweep(s, params) for s in sweeps))
    result = verify_output(out, opts)
    files = verify_files(result, plots=plots)

    def derive(all_files):
        return {"report.html": build_report(all_files)}

    update_output(out.folder, files, drop=owned_by_verify, derive=derive)
    doc = result.doc
    for w in doc["warnings"]:
        _warn(f"{out.folder}: {w}")
    for s, why in doc["skipped"].items():
        if not quiet:
            _warn(f"{out.folder}: {s} skipped: {why}")
    for f in doc["failures"]:
        _err(f"{out.folder}: verification failed: {f}")
    if not quiet:
        _print_verify(result)
    return int(ExitStatus.OK if result.ok else ExitStatus.LIMIT_VIOLATED)


def _console():
    from rich.console import Console

    return Console(stderr=False, highlight=False, width=None if sys.stdout.isatty() else 150)


def _f(v, fmt="{:.3e}"):
    return "-" if v is None else fmt.format(v)


def _own_label(doc: dict) -> str:
    """The verified program's name in the tables: "robust GLS" beside its nominal program."""
    nominal = any(b.get("shaper", {}).get("kind") == "nominal" for b in doc.get("baselines", {}).values())
    return "robust GLS" if nominal else "GLS"


def _print_verify(result) -> None:
    from rich.table import Table

    doc = result.doc
    t = Table(title=f"gltrack verify {doc['spec']} ({doc['interpolation']} interpolation)")
    for col in ("command", "simulator", "max dev ref", "rms dev ref", "max dev pred", "max path dev",
                "max tilt", "resid. sway", "status"):
        t.add_column(col, justify="left" if col in ("command", "simulator", "status") else "right")

    def row(cmd, s, m, status):
        t.add_row(cmd, s, _f(m["max_dev_reference"]), _f(m["rms_dev_reference"]), _f(m["max_dev_prediction"]),
                  _f(m["max_contour_dev"]), _f(m["max_tilt_deg"], "{:.3f}°"),
                  _f(m["residual_sway_deg"], "{:.4f}°") if m["residual_sway_deg"] is not None
                  else _f(m["residual_dev"], "{:.2e} (dev)"),
                  status)

    me = _own_label(doc)
    for s, m in doc["simulators"].items():
        row(me, s, m, "[green]OK[/green]" if m["ok"] else "[red]FAIL[/red]")
    for k, b in doc.get("baselines", {}).items():
        for s, m in b["simulators"].items():
            label = ("nominal GLS" if k == "nominal" else
                     f"fixed l = {b['length_m']:.3g} m" if "length_m" in b else
                     f"{k.upper()} (+{b['shaper']['delay_s']:.3g} s)")
            row(label, s, m, "(baseline)")
    con = _console()
    con.print(t)
    for sw in doc.get("sweeps", []):
        st = Table(title=f"sensitivity to {sw['param']} (nominal {sw['nominal']:g}): max dev ref / residual sway; last "
                           "row: the worst residual distance from the final waypoint")
        st.add_column(sw["param"], justify="right")
        if sw["relative"] is not None:
            st.add_column("mismatch", justify="right")
        cols = [(me, s, rows) for s, rows in sw["gls"].items()]
        cols += [("nominal GLS" if k == "nominal" else k.upper(), s, rows) for k, per in sw["baselines"].items()
                 for s, rows in per.items()]
        for lab, s, _ in cols:
            st.add_column(f"{lab} {s}", justify="right")
        for i, v in enumerate(sw["values"]):
            cells = [f"{v:.6g}"] + ([f"{sw['relative'][i] * 100:+.1f}%"] if sw["relative"] is not None else [])
            for _, _, rows in cols:
                r = rows[i]
                sway = r["residual_sway_deg"]
                cells.append(f"{r['max_dev_reference']:.3e} / " + (f"{sway:.3f}°" if sway is not None
                                                                   else f"{r['residual_dev']:.2e}"))
            st.add_row(*cells)
        # the residual as a distance (m: the unit of robust.residual), the worst over the sweep
        worst = [max(r["residual_dev"] for r in rows) for _, _, rows in cols]
        st.add_row(*(["worst", "resid. [m]"] if sw["relative"] is not None else ["worst resid. [m]"]),
                   *[f"{w:.3e}" for w in worst], end_section=False)
        con.print(st)


def verify_after_compile(folder: Path, quiet: bool) -> int:
    """``gltrack compile --verify``: the default verification of a folder just written."""
    return run_verify(folder, quiet=quiet)


def register(app: typer.Typer, state: dict, describe_error: Callable[[GltrackError], str]) -> None:
    """Add ``verify`` and ``evaluate`` to the CLI app."""

    @app.command("verify")
    def verify_cmd(
        folders: Annotated[list[Path], typer.Argument(help="Output folders OUT/<name> written by gltrack compile.",
                                                      metavar="OUT/NAME",
                                                      show_default=False)],
        interp: Annotated[str, typer.Option("--interp", help="How the controller interpolates the setpoints: "
                                            "linear, cubic (pos/vel) or quintic (pos/vel/acc).")] = "quintic",
        mujoco: Annotated[bool, typer.Option("--mujoco", help="Also simulate the MuJoCo multibody crane "
                                             "(pip install 'gltrack[mujoco]').")] = False,
        baseline: Annotated[Optional[list[str]], typer.Option("--baseline", help="zv and/or zvd: the reference "
                                                              "input-shaped, as trolley command, for comparison.")] = None,
        sweep: Annotated[Optional[list[str]], typer.Option("--sweep", help="NAME=LO:HI:N, e.g. length=-10%:+10%:9: "
                                                           "simulate the nominal setpoints on perturbed models.")] = None,
        settle: Annotated[float, typer.Option("--settle", help="Seconds simulated after the last sample.")] = 5.0,
        tol_prediction: Annotated[float, typer.Option("--tol-prediction", help="Max deviation (m) of the linear-model "
                                                      "simulation from the prediction.")] = 1e-3,
        tol_model: Annotated[float, typer.Option("--tol-model", help="Max deviation (m) of the nonlinear/multibody "
                                                 "simulation from the prediction.")] = 1e-2,
        tol_reference: Annotated[Optional[float], typer.Option("--tol-reference", help="Max deviation (m) of any "
                                                               "simulation from the reference (default: none).")] = None,
        tol_sway: Annotated[Optional[float], typer.Option("--tol-sway", help="Max residual sway (deg) after the "
                                                          "motion.")] = 1.0,
        tilt_bound: Annotated[float, typer.Option("--tilt-bound", help="Small-angle bound (deg): warn above.")] = 10.0,
        no_plots: Annotated[bool, typer.Option("--no-plots", help="No plots (report.html without images).")] = False,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary tables.")] = False,
    ) -> None:
        """Simulate the written setpoints of each OUT/<name> (linear model, nonlinear spherical pendulum,
        optionally MuJoCo) and write verify.json, plots and report.html into it.

        Exit 0: all within tolerance; 1: a tolerance is broken; 2: a missing or corrupt folder or a bad
        option; 3: a simulation failed.
        """
        worst = ExitStatus.OK
        base = _baselines(baseline)
        for folder in folders:
            try:
                code = run_verify(folder, interp=interp, mujoco=mujoco, settle=settle, tol_prediction=tol_prediction,
                                  tol_model=tol_model, tol_reference=tol_reference, tol_sway=tol_sway,
                                  tilt_bound=tilt_bound, baselines=base, sweeps=tuple(sweep or ()),
                                  plots=not no_plots, quiet=quiet)
            except GltrackError as exc:
                if state.get("traceback"):
                    raise
                _err(describe_error(exc))
                code = int(exc.exit_status)
            worst = max(worst, ExitStatus(code))
        raise typer.Exit(int(worst))

    @app.command("evaluate")
    def evaluate_cmd(
        folder: Annotated[Path, typer.Argument(help="Output folder OUT/<name> written by gltrack compile.",
                                               metavar="OUT/NAME", show_default=False)],
        measured: Annotated[Path, typer.Argument(help="CSV of measured outputs: t and one column per tracked "
                                                 "output (e.g. t,xL,yL).", metavar="MEASURED.CSV",
                                                 show_default=False)],
        offset: Annotated[str, typer.Option("--offset", help="Time offset (s) subtracted from the measured t: "
                                            "auto (cross-correlation), none, or seconds.")] = "auto",
        max_offset: Annotated[float, typer.Option("--max-offset", help="Largest offset (s) auto searches.")] = 2.0,
        tol_reference: Annotated[Optional[float], typer.Option("--tol-reference", help="Max error (m) vs the "
                                                               "reference (default: none).")] = None,
        tol_prediction: Annotated[Optional[float], typer.Option("--tol-prediction", help="Max error (m) vs the "
                                                                "prediction (default: none).")] = None,
        no_plots: Annotated[bool, typer.Option("--no-plots", help="No plots (report.html without images).")] = False,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary table.")] = False,
    ) -> None:
        """Compare outputs measured on the machine with the reference and the prediction of OUT/<name>
        (time-aligned); write evaluate.json, evaluate-aligned.csv, plots and report.html into it.

        Exit 0: OK; 1: a tolerance is broken; 2: a missing or corrupt folder or CSV, or a bad option.
        """
        from ..io.outdir import load_output, update_output  # the library, only when a command runs
        from ..report.html import build_report
        from ..verify.evaluate import evaluate, evaluate_files, owned_by_evaluate

        _positive("--tol-reference", tol_reference)
        _positive("--tol-prediction", tol_prediction)
        out = load_output(folder)
        ev = evaluate(out, measured, offset=offset, max_offset=max_offset, tol_reference=tol_reference,
                      tol_prediction=tol_prediction)
        files = evaluate_files(ev, plots=not no_plots)

        def derive(all_files):
            return {"report.html": build_report(all_files)}

        update_output(out.folder, files, drop=owned_by_evaluate, derive=derive)
        for f in ev.doc["failures"]:
            _err(f"{out.folder}: {f}")
        if not quiet:
            from rich.table import Table

            d = ev.doc
            t = Table(title=f"gltrack evaluate {d['spec']}: {d['measured_file']} ({d['compared_samples']} samples, "
                            f"offset {d['offset_s']:+.4f} s, {d['offset_method']})")
            for col in ("vs", "rms", "max", "max at t"):
                t.add_column(col, justify="left" if col == "vs" else "right")
            for key in ("reference", "prediction"):
                m = d[key]
                t.add_row(key, f"{m['rms']:.3e}", f"{m['max']:.3e}", f"{m['max_t']:.3f} s")
            _console().print(t)
        raise typer.Exit(int(ExitStatus.OK if ev.ok else ExitStatus.LIMIT_VIOLATED))
