"""Plots for ``gltrack verify`` and ``gltrack evaluate`` (matplotlib, Agg, no display).

matplotlib is imported inside the functions only, so the math modules and the CLI start-up
never load it.  Every figure is returned as ``{stem.png: bytes, stem.svg: bytes}``; the SVG
is written without a date and with a fixed hash salt, so the same data give the same file.
"""

from __future__ import annotations

import io

import numpy as np

__all__ = ["verify_plots", "evaluate_plots"]

_COLORS = {"reference": "black", "prediction": "tab:blue", "trolley": "0.55", "linear": "tab:cyan",
           "spherical": "tab:red", "mujoco": "tab:green", "measured": "tab:purple"}
#: a baseline command has its own colour (the GLS run keeps the simulator colours above)
_BASE_COLORS = {"zv": "tab:orange", "zvd": "tab:olive"}
_BASE_STYLES = {"zv": (0, (4, 2)), "zvd": (0, (1, 1.5))}
#: a baseline's simulator is told by its marker-less line style: linear thin, others normal
_SIM_WIDTH = {"linear": 0.8, "spherical": 1.1, "mujoco": 1.1}
#: units of the crane parameters (sweeps)
_PARAM_UNITS = {"length": "m", "mass": "kg", "damping": "kg/s", "gravity": "m/s²"}


def _corners(waypoints, max_corners: int = 6) -> list[np.ndarray]:
    """The distinct waypoints of the path (where everything happens), in the order visited."""
    out: list[np.ndarray] = []
    for p in np.asarray(waypoints, dtype=float):
        if all(np.linalg.norm(p - q) > 1e-9 for q in out):
            out.append(p)
    return out[:max_corners]


def _mpl():
    import matplotlib  # noqa: PLC0415 (loaded only when drawing)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 (loaded only when drawing)

    matplotlib.rcParams["svg.hashsalt"] = "gltrack"
    matplotlib.rcParams["svg.fonttype"] = "path"
    return plt


def _save(plt, fig, stem: str) -> dict[str, bytes]:
    out = {}
    for ext, kw in (("png", {"dpi": 110}), ("svg", {"metadata": {"Date": None}})):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, bbox_inches="tight", **kw)
        out[f"{stem}.{ext}"] = buf.getvalue()
    plt.close(fig)
    return out


def _limit(report: dict, quantity: str, axis: str):
    for c in report.get("limits", []):
        if c.get("quantity") == quantity and c.get("axis") == axis:
            return c.get("limit")
    return None


def verify_plots(result) -> dict[str, bytes]:
    plt = _mpl()
    out = result.out
    model = out.model
    crane = model.kind == "crane2d"
    gls = result.gls
    n = len(out.t)
    files: dict[str, bytes] = {}

    # 1. the path: in the plane for two tracked outputs, else each output over time
    if model.r == 2:
        corners = _corners(out.compiled.spec.reference.waypoints)
        nc = len(corners)
        fig = plt.figure(figsize=(12, 9.5))
        gs = fig.add_gridspec(2, max(nc, 1), height_ratios=[2.0, 1.15], hspace=0.25, wspace=0.25)
        ax = fig.add_subplot(gs[0, :])
        zooms = [fig.add_subplot(gs[1, i]) for i in range(nc)]
        pred = out.predicted_outputs
        # the zoom: a few times the GLS deviation from the reference, at least 5 mm
        dev = [float(np.abs(pred - out.ref).max())] + [float(np.abs(res.y[:n] - out.ref).max())
                                                        for res in gls.sims.values()]
        half = max(2.5 * max(dev), 0.005)
        curves = [(out.ref[:, 0], out.ref[:, 1], dict(color=_COLORS["reference"], ls="--", lw=1.2), "reference"),
                  (pred[:, 0], pred[:, 1], dict(color=_COLORS["prediction"], lw=2.2, alpha=0.45),
                   "predicted load (GLS)")]
        if crane:
            curves.append((out.pos[:, 0], out.pos[:, 1], dict(color=_COLORS["trolley"], lw=0.9), "trolley (setpoints)"))
        for s_, res in gls.sims.items():
            curves.append((res.y[:n, 0], res.y[:n, 1], dict(color=_COLORS.get(s_), lw=_SIM_WIDTH.get(s_, 1.0)),
                           f"GLS simulated: {s_}"))
        for k, rs in result.baselines.items():
            for s_, res in rs.sims.items():
                m = len(rs.t)
                curves.append((res.y[:m, 0], res.y[:m, 1], dict(color=_BASE_COLORS.get(k, "tab:brown"),
                                                                 ls=_BASE_STYLES.get(k), lw=_SIM_WIDTH.get(s_, 1.0)),
                               f"{k.upper()} baseline simulated: {s_}"))
        for x, y, style, label in curves:
            ax.plot(x, y, label=label, **style)
            for z in zooms:
                z.plot(x, y, **style)
        unit = " [m]" if crane else ""
        for i, (c, z) in enumerate(zip(corners, zooms)):
            tag = chr(ord("A") + i)
            z.set_xlim(c[0] - half, c[0] + half)
            z.set_ylim(c[1] - half, c[1] + half)
            z.set_aspect("equal", adjustable="box")
            z.grid(alpha=0.3)
            z.tick_params(labelsize=7)
            z.set_title(f"{tag}: ({c[0]:.3g}, {c[1]:.3g})", fontsize=9)
            ax.add_patch(plt.Rectangle((c[0] - half, c[1] - half), 2 * half, 2 * half, fill=False, lw=0.8,
                                       color="0.3"))
            ax.annotate(tag, (c[0] + half, c[1] + half), fontsize=9, color="0.2")
        ax.set_xlabel(f"{model.outputs[0]}{unit}")
        ax.set_ylabel(f"{model.outputs[1]}{unit}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        zoom = f"±{1e3 * half:.3g} mm" if crane else f"±{half:.3g}"
        ax.set_title(f"{out.name}: path in the plane; below, each waypoint zoomed ({zoom}, boxes A-{chr(ord('A') + nc - 1)})")
    else:
        fig, axes = plt.subplots(model.r, 1, figsize=(8, 2.6 * model.r), sharex=True, squeeze=False)
        for j, ax in enumerate(axes[:, 0]):
            ax.plot(gls.t_sim, gls.ref[:, j], color=_COLORS["reference"], ls="--", lw=1.2, label="reference")
            ax.plot(out.t, out.predicted_outputs[:, j], color=_COLORS["prediction"], lw=1.2, label="prediction")
            for s, res in gls.sims.items():
                ax.plot(res.t, res.y[:, j], color=_COLORS.get(s), lw=0.9, label=f"simulated: {s}")
            ax.set_ylabel(model.outputs[j])
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        axes[0, 0].set_title(f"{out.name}: tracked outputs")
    files.update(_save(plt, fig, "verify-path"))

    # 2. setpoints over time with the limit lines
    q = model.q
    fig, axes = plt.subplots(3, q, figsize=(5.5 * q, 7.5), sharex=True, squeeze=False)
    unit = "m" if crane else ""
    for j, axis in enumerate(out.axes):
        for row, (vals, quantity, lab) in enumerate(((out.pos[:, j], None, "position"),
                                                     (out.vel[:, j], "velocity", "velocity"),
                                                     (out.acc[:, j], "acceleration", "acceleration"))):
            ax = axes[row, j]
            ax.plot(out.t, vals, color="tab:orange", lw=1.0, label=f"{axis} setpoint")
            if row == 0 and crane:
                ax.plot(out.t, out.ref[:, j], color=_COLORS["reference"], ls="--", lw=1.0, label="reference")
                if "spherical" in gls.sims:
                    ax.plot(out.t, gls.sims["spherical"].y[:n, j], color=_COLORS["spherical"], lw=0.9,
                            label="load (spherical)")
            if quantity:
                lim = _limit(out.report, quantity, axis)
                if lim:
                    for sgn in (1, -1):
                        ax.axhline(sgn * lim, color="tab:red", ls=":", lw=1.0,
                                   label="limit" if sgn == 1 else None)
            suffix = {"position": unit, "velocity": f"{unit}/s", "acceleration": f"{unit}/s²"}[lab] if unit else ""
            ax.set_ylabel(f"{lab} [{suffix}]" if suffix else lab)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(axis)
            ax.legend(fontsize=7, loc="best")
        axes[-1, j].set_xlabel("t [s]")
    fig.suptitle(f"{out.name}: setpoints (interpolation: {result.options.interp})")
    files.update(_save(plt, fig, "verify-setpoints"))

    # 3. deviation over time (from the reference, from the prediction), and tilt for cranes; the
    # deviation is scaled to the GLS run (baselines that leave the scale say their peak)
    rows = 3 if crane else 2
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.8 * rows), sharex=True)
    t_end = float(out.t[-1])
    gls_peak = 0.0
    for s_, res in gls.sims.items():
        e_ref = np.linalg.norm(res.y - gls.ref, axis=1)
        e_pred = np.linalg.norm(res.y - gls.pred, axis=1)
        gls_peak = max(gls_peak, float(e_ref.max()))
        axes[0].plot(res.t, e_ref, color=_COLORS.get(s_), lw=_SIM_WIDTH.get(s_, 1.0), label=f"GLS: {s_}")
        axes[1].semilogy(res.t[:n], np.maximum(e_pred[:n], 1e-12), color=_COLORS.get(s_), lw=0.9, label=f"GLS: {s_}")
        if crane and res.tilt_deg is not None:
            axes[2].plot(res.t, res.tilt_deg, color=_COLORS.get(s_), lw=_SIM_WIDTH.get(s_, 1.0), label=f"GLS: {s_}")
    top = 1.25 * gls_peak if gls_peak > 0 else None
    for k, rs in result.baselines.items():
        for s_, res in rs.sims.items():
            if s_ != "spherical" and "spherical" in rs.sims:
                continue
            e_ref = np.linalg.norm(res.y - rs.ref, axis=1)
            peak = float(e_ref.max())
            label = f"{k.upper()}: {s_}" + (f" (peak {peak:.3g} m, off scale)" if top and peak > top else "")
            axes[0].plot(res.t, e_ref, color=_BASE_COLORS.get(k, "tab:brown"), ls=_BASE_STYLES.get(k), lw=0.9,
                         label=label)
            if crane and res.tilt_deg is not None:
                axes[2].plot(res.t, res.tilt_deg, color=_BASE_COLORS.get(k, "tab:brown"), ls=_BASE_STYLES.get(k),
                             lw=0.9, label=f"{k.upper()}: {s_}")
    if top:
        axes[0].set_ylim(0, top)
    axes[0].set_ylabel("|load − reference| [m]" if crane else "|y − reference|")
    axes[1].set_ylabel("|load − prediction| [m]" if crane else "|y − prediction|")
    if crane:
        axes[2].axhline(result.options.tilt_bound, color="0.3", ls=":", lw=1.0,
                        label=f"small-angle bound {result.options.tilt_bound:g}°")
        if result.options.tol_sway is not None:
            axes[2].axhline(result.options.tol_sway, color="tab:red", ls="-.", lw=0.8,
                            label=f"residual-sway tolerance {result.options.tol_sway:g}° (after the motion)")
        axes[2].set_ylabel("tilt [deg]")
    for ax in axes:
        ax.axvspan(t_end, float(gls.t_sim[-1]), color="0.92", lw=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[-1].set_xlabel("t [s]  (shaded: after the last setpoint, trolley at rest)")
    axes[0].set_title(f"{out.name}: deviation and tilt (scaled to the GLS run)")
    files.update(_save(plt, fig, "verify-deviation"))

    # 4. sensitivity: one legend below both panels (never over a curve), units on the parameter
    for sw in result.sweeps:
        unit = _PARAM_UNITS.get(sw["param"], "") if crane else ""
        nominal = f"{sw['nominal']:g} {unit}".strip()
        x = np.asarray(sw["relative"]) * 100 if sw["relative"] is not None else np.asarray(sw["values"])
        xlabel = f"{sw['param']} mismatch [%] (nominal {nominal})" if sw["relative"] is not None \
            else f"{sw['param']}{f' [{unit}]' if unit else ''} (nominal {nominal})"
        key2 = "residual_sway_deg" if crane else "residual_dev"
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
        for label, per in [("GLS", sw["gls"])] + [(k.upper(), v) for k, v in sw["baselines"].items()]:
            for s_, rows_ in per.items():
                if label == "GLS":
                    color, ls = _COLORS.get(s_), "-"
                else:
                    color, ls = _BASE_COLORS.get(label.lower(), "tab:brown"), _BASE_STYLES.get(label.lower())
                mk = "o" if s_ == "spherical" else "s"
                axes[0].plot(x, [r["max_dev_reference"] for r in rows_], marker=mk, ms=3, ls=ls, color=color,
                             label=f"{label}: {s_}")
                axes[1].plot(x, [r[key2] for r in rows_], marker=mk, ms=3, ls=ls, color=color)
        if crane and result.options.tol_sway is not None:
            axes[1].axhline(result.options.tol_sway, color="tab:red", ls=":", lw=1.0)
            axes[1].annotate(f"tolerance {result.options.tol_sway:g}°", (x.min(), result.options.tol_sway),
                             xytext=(2, 3), textcoords="offset points", fontsize=7, color="tab:red")
        axes[0].set_ylabel("max |load − reference| [m]" if crane else "max |y − reference|")
        axes[1].set_ylabel("residual sway [deg]" if crane else "residual deviation")
        for ax in axes:
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 3), fontsize=8, frameon=False,
                   bbox_to_anchor=(0.5, -0.01))
        fig.subplots_adjust(bottom=0.28, wspace=0.28)
        fig.suptitle(f"{out.name}: sensitivity to {sw['param']} (setpoints for the nominal model)")
        files.update(_save(plt, fig, f"verify-sweep-{sw['param']}"))
    return files


def evaluate_plots(ev) -> dict[str, bytes]:
    """Figures of :func:`gltrack.evaluate.evaluate`: the path in the plane (as the paper's
    Fig. 6) and each output over time with the errors (as Fig. 7)."""
    plt = _mpl()
    out = ev.out
    model = out.model
    files: dict[str, bytes] = {}
    t_m = ev.t_aligned
    Y = ev.measured
    crane = model.kind == "crane2d"
    if model.r == 2:
        fig, ax = plt.subplots(figsize=(7, 5.5))
        ax.plot(out.ref[:, 0], out.ref[:, 1], color=_COLORS["reference"], ls="--", lw=1.2, label="reference")
        ax.plot(out.predicted_outputs[:, 0], out.predicted_outputs[:, 1], color=_COLORS["prediction"], lw=1.2,
                label="prediction")
        ax.plot(Y[:, 0], Y[:, 1], color=_COLORS["measured"], lw=0.9, marker=".", ms=2, label="measured")
        ax.set_xlabel(model.outputs[0] + (" [m]" if crane else ""))
        ax.set_ylabel(model.outputs[1] + (" [m]" if crane else ""))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"{out.name}: measured vs reference and prediction")
        files.update(_save(plt, fig, "evaluate-path"))
    r = model.r
    fig, axes = plt.subplots(r + 1, 1, figsize=(8, 2.5 * (r + 1)), sharex=True)
    for j in range(r):
        ax = axes[j]
        ax.plot(out.t, out.ref[:, j], color=_COLORS["reference"], ls="--", lw=1.1, label="reference")
        ax.plot(out.t, out.predicted_outputs[:, j], color=_COLORS["prediction"], lw=1.1, label="prediction")
        ax.plot(t_m, Y[:, j], color=_COLORS["measured"], lw=0.8, marker=".", ms=2, label="measured")
        ax.set_ylabel(model.outputs[j] + (" [m]" if crane else ""))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax = axes[-1]
    ax.plot(ev.t_eval, ev.err_reference, color=_COLORS["reference"], lw=0.9, label="|measured − reference|")
    ax.plot(ev.t_eval, ev.err_prediction, color=_COLORS["prediction"], lw=0.9, label="|measured − prediction|")
    ax.set_ylabel("error" + (" [m]" if crane else ""))
    ax.set_xlabel(f"t [s]  (measured shifted by {ev.offset:+.4g} s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    axes[0].set_title(f"{out.name}: measured outputs over time")
    files.update(_save(plt, fig, "evaluate-time"))
    return files
