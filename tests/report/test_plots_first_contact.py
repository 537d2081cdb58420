"""Each verify plot answers its question at a glance (issue 12, section 2): the figures are
captured as matplotlib objects and inspected (corners zoomed, colours distinct per command,
deviation scaled to the GLS run, the sweep legend off the curves, units)."""

from __future__ import annotations

import numpy as np
import pytest
from support.cli import run_cli
from support.limits import paper_spec

from gltrack.io.outdir import load_output
from gltrack.report import plots
from gltrack.verify.run import VerifyOptions, parse_sweep, verify_output


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plots")
    spec = paper_spec(tmp, "pc", "{mu1: 0.5e-3, mu2: 0.5e-3}", "{velocity: 1.0, acceleration: 8.0}", dt=0.02)
    code, _, err = run_cli("compile", str(spec), "--out", str(tmp / "out"), "-q")
    assert code == 0, err
    out = load_output(tmp / "out" / "pc")
    opts = VerifyOptions(baselines=("zv", "zvd"), settle=2.0, sweeps=(parse_sweep("length=-10%:+10%:3", {"length": 1.316}),),
                         sweep_simulators=("linear",))
    result = verify_output(out, opts)
    captured = {}
    mp = pytest.MonkeyPatch()
    orig = plots._save

    def keep(plt, fig, stem):
        captured[stem] = fig
        return orig(plt, fig, stem)

    mp.setattr(plots, "_save", keep)
    try:
        files = plots.verify_plots(result)
    finally:
        mp.undo()
    assert "verify-path.png" in files
    return captured, result, out


def test_every_waypoint_has_a_readable_zoom(figures):
    captured, result, out = figures
    fig = captured["verify-path"]
    main, *zooms = fig.axes
    wps = np.asarray(out.compiled.spec.reference.waypoints, dtype=float)
    distinct = {tuple(w) for w in wps}
    assert len(zooms) == len(distinct) == 4
    gls_dev = float(np.abs(out.predicted_outputs - out.ref).max())
    for z in zooms:
        (x0, x1), (y0, y1) = z.get_xlim(), z.get_ylim()
        assert any(x0 < w[0] < x1 and y0 < w[1] < y1 for w in distinct)
        # a zoom is a few GLS deviations wide: the deviation fills a good part of it
        assert gls_dev < (x1 - x0) < 20 * max(gls_dev, 0.005)


def test_commands_have_distinct_colours(figures):
    captured, _, _ = figures
    main = captured["verify-path"].axes[0]
    colour = {ln.get_label(): ln.get_color() for ln in main.get_lines()}
    gls = {c for lab, c in colour.items() if lab.startswith("GLS simulated") or lab.startswith("predicted")}
    for k in ("ZV", "ZVD"):
        base = {c for lab, c in colour.items() if lab.startswith(f"{k} baseline")}
        assert base and not base & gls, colour
    zv = {c for lab, c in colour.items() if lab.startswith("ZV baseline")}
    zvd = {c for lab, c in colour.items() if lab.startswith("ZVD baseline")}
    assert not zv & zvd


def test_deviation_is_scaled_to_the_gls_run(figures):
    captured, result, _ = figures
    ax = captured["verify-deviation"].axes[0]
    gls_peak = max(float(np.linalg.norm(r.y - result.gls.ref, axis=1).max()) for r in result.gls.sims.values())
    top = ax.get_ylim()[1]
    assert gls_peak <= top <= 1.5 * gls_peak
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert any("off scale" in lab for lab in labels), labels  # the baselines say their peak


def test_sweep_legend_is_off_the_axes_and_has_units(figures):
    captured, _, _ = figures
    fig = captured["verify-sweep-length"]
    assert all(ax.get_legend() is None for ax in fig.axes)
    assert fig.legends, "one figure legend, below the panels"
    assert all("nominal 1.316 m" in ax.get_xlabel() for ax in fig.axes)
    tol = [ln for ln in fig.axes[1].get_lines() if ln.get_linestyle() == ":" and len(set(ln.get_ydata())) == 1]
    assert tol and tol[0].get_ydata()[0] == 1.0  # the sway tolerance drawn
