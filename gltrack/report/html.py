"""``OUT/<name>/report.html``: one self-contained page per spec.

Built from the files of the output folder (``report.json``, and ``verify.json`` /
``evaluate.json`` with their PNG plots where present): the images are embedded as base64
``data:`` URIs and the style is inline, so the page opens in a browser with no network and
can be mailed or archived as one file.  No scripts, no external references.
"""

from __future__ import annotations

import base64
import html
import json

__all__ = ["build_report"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;max-width:1100px;
color:#222;padding:0 1em}
h1{font-size:1.6em}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}
.ok{color:#176d17;font-weight:bold}.fail{color:#b00;font-weight:bold}.warn{color:#a65e00}
img{max-width:100%;border:1px solid #eee;margin:.5em 0}
code{background:#f6f6f6;padding:0 .2em}
"""


def _e(v) -> str:
    return html.escape(str(v), quote=True)


def _num(v, fmt="{:.4g}") -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return fmt.format(v)
    return _e(v)


def _status(ok) -> str:
    return '<span class="ok">OK</span>' if ok else '<span class="fail">FAIL</span>'


def _table(header: list[str], rows: list[list[str]], left: int = 1) -> str:
    th = "".join(f'<th class="l">{_e(h)}</th>' if i < left else f"<th>{_e(h)}</th>" for i, h in enumerate(header))
    body = "".join("<tr>" + "".join(f'<td class="l">{c}</td>' if i < left else f"<td>{c}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _img(files: dict, name: str, alt: str) -> str:
    data = files.get(name)
    if not data:
        return ""
    b64 = base64.b64encode(data).decode("ascii")
    return f'<figure><img alt="{_e(alt)}" src="data:image/png;base64,{b64}"></figure>'


def _json(files: dict, name: str):
    data = files.get(name)
    if data is None:
        return None
    if isinstance(data, bytes):
        data = data.decode("utf-8")
    return json.loads(data)


_SIM_COLS = [("max_dev_reference", "max dev ref [m]"), ("rms_dev_reference", "rms dev ref [m]"),
             ("max_dev_prediction", "max dev pred [m]"), ("max_contour_dev", "max path dev [m]"),
             ("max_tilt_deg", "max tilt [°]"), ("residual_sway_deg", "residual sway [°]"),
             ("residual_dev", "residual dev [m]")]


_UNITS = {"velocity": "m/s", "acceleration": "m/s²", "jerk": "m/s³", "position": "m"}


def _weights_text(w: dict) -> str:
    """The weights in words (never a raw dict): ``mu1 = 0.0016, mu2 = 0.0016 (automatic:
    ratio 1, 10 solves; binding: acceleration of xT at t = 3.11 s, peak 2.987 against 3 m/s²)``."""
    if not isinstance(w, dict):
        return _e(w)
    mus = ", ".join(f"{k} = {_num(w[k])}" for k in ("mu1", "mu2", "mu3") if k in w)
    if w.get("mode") != "auto":
        return mus
    extra = [f"ratio mu1/mu2 = {_num(w.get('ratio'))}", f"{_e(w.get('solves'))} solves"]
    b = w.get("binding")
    if isinstance(b, dict):
        unit = _UNITS.get(b.get("quantity"), "")
        extra.append(f"binding limit: {_e(b.get('quantity'))} of {_e(b.get('axis'))} at t = {_num(b.get('t'))} s, "
                     f"peak {_num(b.get('peak'))} against {_num(b.get('limit'))} {unit}")
    return f"{mus} (automatic, the smallest meeting every limit: {'; '.join(extra)})"


def _peak_limit(peak, limit, unit: str = "") -> str:
    """``peak / limit unit``, as the compile table writes it; over the limit in red with the factor."""
    if limit is None:
        return f"{_num(peak)} / – {unit}".rstrip()
    text = f"{_num(peak)} / {_num(limit)} {unit}".rstrip()
    if limit and peak > limit * (1 + 1e-9):
        return f'<span class="fail">{text} (exceeds the limit {peak / limit:.3g}×)</span>'
    return text


def build_report(files: dict[str, bytes | str]) -> str:
    """The HTML text for the output folder whose files (name -> content) are ``files``."""
    rep = _json(files, "report.json") or {}
    ver = _json(files, "verify.json")
    ev = _json(files, "evaluate.json")
    name = rep.get("spec", "?")
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>gltrack: {_e(name)}</title>",
             f"<style>{_CSS}</style></head><body>",
             f"<h1>gltrack report: {_e(name)}</h1>",
             f"<p>spec <code>{_e(rep.get('spec_file', ''))}</code>, sha256 <code>{_e(rep.get('spec_sha256', ''))}</code>, "
             f"gltrack {_e(rep.get('gltrack_version', ''))}; model <code>{_e(rep.get('model', ''))}</code>, "
             f"{_e(rep.get('n', ''))} samples at dt = {_num(rep.get('dt'))} s "
             f"({_num(rep.get('duration'))} s).</p>"]

    # compile
    m = rep.get("metrics", {})
    parts.append(f"<h2>Compile {_status(rep.get('ok'))}</h2>")
    w = rep.get("weights", {})
    parts.append("<p>weights: " + _weights_text(w) + "; predicted tracking "
                 f"error rms {_num(m.get('rms_error'))}, max {_num(m.get('max_error'))}"
                 + (f"; max tilt {_num(m.get('max_tilt_deg'))}°" if m.get("max_tilt_deg") is not None else "")
                 + ".</p>")
    ex = rep.get("export") or {}

    def where(c: dict) -> str:
        if c.get("stream") == "cycle":
            return f"controller stream ({_num(c.get('cycle', ex.get('cycle')))} s cycle)"
        return f"solve grid ({_num(rep.get('dt'))} s)"

    rows = [[_e(c["axis"]), _e(c["quantity"]), where(c), _peak_limit(c["peak"], c["limit"], _UNITS.get(c["quantity"], "")),
             _num(c["t"]), _status(c["ok"]) if c["limit"] is not None else "–"] for c in rep.get("limits", [])]
    if any(c.get("stream") == "cycle" for c in rep.get("limits", [])):
        parts.append("<p>Each limit is checked twice: on the solve grid, and on the stream resampled to the "
                     "controller cycle (between grid samples its peaks can be slightly higher).</p>")
    parts.append(_table(["axis", "quantity", "checked on", "peak / limit", "at t [s]", "status"], rows, left=3))

    if ver:
        parts.append(f"<h2>Verification {_status(ver.get('ok'))}</h2>")
        tol = ver.get("tolerances", {})
        parts.append(f"<p>setpoints interpolated <b>{_e(ver.get('interpolation'))}</b>, simulated "
                     f"{_num(ver.get('settle_s'))} s past the last sample with the trolley at rest. Tolerances: "
                     f"linear model vs prediction {_num(tol.get('prediction_m'))} m, nonlinear vs prediction "
                     f"{_num(tol.get('model_m'))} m, vs reference {_num(tol.get('reference_m'))} m, residual sway "
                     f"{_num(tol.get('sway_deg'))}°, small-angle bound {_num(tol.get('tilt_bound_deg'))}°.</p>")
        rows = []
        for s, met in ver.get("simulators", {}).items():
            rows.append([_e(s)] + [_num(met.get(k)) for k, _ in _SIM_COLS] + [_status(met.get("ok"))])
        parts.append(_table(["simulator"] + [h for _, h in _SIM_COLS] + ["status"], rows))
        for f in ver.get("failures", []):
            parts.append(f'<p class="fail">{_e(f)}</p>')
        for wmsg in ver.get("warnings", []):
            parts.append(f'<p class="warn">warning: {_e(wmsg)}</p>')
        for s, why in ver.get("skipped", {}).items():
            parts.append(f"<p>{_e(s)}: skipped: {_e(why)}</p>")
        base = ver.get("baselines")
        # beside its nominal program (the spec without robust:) the program is the robust one
        me = "robust GLS" if any(b.get("shaper", {}).get("kind") == "nominal" for b in (base or {}).values()) \
            else "GLS"
        if base:
            parts.append("<h2>GLS against input shaping</h2><p>The baselines send the reference path, shaped with a "
                         "ZV or ZVD shaper tuned to the nominal pendulum, directly as trolley command. Peaks are of the "
                         "sampled command's derivatives (the same differentiation as the GLS setpoints).</p>")
            def worst(checks: list[dict], q: str) -> str:
                cs = [c for c in checks if c["quantity"] == q]
                if not cs:
                    return "–"
                c = max(cs, key=lambda c: c["peak"] / c["limit"] if c["limit"] else 0.0)
                return _peak_limit(c["peak"], c["limit"], _UNITS[q])

            grid = [c for c in rep.get("limits", []) if c.get("stream") != "cycle"]
            rows = []
            for s, met in ver.get("simulators", {}).items():
                rows.append([f"{me} ({_e(s)})"] + [_num(met.get(k)) for k, _ in _SIM_COLS[:2]]
                            + [_num(met.get(k)) for k, _ in _SIM_COLS[3:6]] + ["0", worst(grid, "velocity"),
                                                                                worst(grid, "acceleration")])
            broken = []
            for k, b in base.items():
                if not b.get("within_limits", True):
                    broken.append(k.upper())
                for s, met in b["simulators"].items():
                    name = "nominal GLS" if k == "nominal" else k.upper()
                    rows.append([f"{_e(name)} ({_e(s)})"] + [_num(met.get(c)) for c, _ in _SIM_COLS[:2]]
                                + [_num(met.get(c)) for c, _ in _SIM_COLS[3:6]]
                                + [_num(b["shaper"]["delay_s"]), worst(b["limits"], "velocity"),
                                   worst(b["limits"], "acceleration")])
            parts.append(_table(["command (simulator)"] + [h for _, h in _SIM_COLS[:2]] + [h for _, h in _SIM_COLS[3:6]]
                                + ["shaper delay [s]", "peak vel / limit", "peak acc / limit"], rows))
            if broken:
                parts.append(f'<p class="fail">{_e(" and ".join(broken))}: the shaped command breaks the machine '
                             "limits (marked above): it could not be played as it is.</p>")
        for png in ver.get("plots", []):
            parts.append(_img(files, png, png))
        for sw in ver.get("sweeps", []):
            unit = {"length": " m", "mass": " kg", "damping": " kg/s", "gravity": " m/s²"}.get(sw["param"], "")
            parts.append(f"<h2>Sensitivity: {_e(sw['param'])} (nominal {_num(sw['nominal'])}{unit})</h2>")
            header = [f"{sw['param']} [{unit.strip()}]" if unit else sw["param"]] + \
                (["mismatch"] if sw.get("relative") is not None else [])
            cols = []
            for label, per in [(me, sw["gls"])] + [("nominal GLS" if k == "nominal" else k.upper(), v)
                                                    for k, v in sw.get("baselines", {}).items()]:
                for s, rws in per.items():
                    cols.append((f"{label} {s}", rws))
            for lab, _ in cols:
                header += [f"{lab}: max dev ref [m]", f"{lab}: residual sway [°]"]
            sway_tol = tol.get("sway_deg")
            rows = []
            over = []
            for i, v in enumerate(sw["values"]):
                mismatch = f"{sw['relative'][i] * 100:+.1f}%" if sw.get("relative") is not None else None
                row = [_num(v)] + ([mismatch] if mismatch is not None else [])
                for lab, rws in cols:
                    sway = rws[i]["residual_sway_deg"]
                    cell = _num(sway)
                    if sway_tol is not None and sway is not None and sway > sway_tol:
                        cell = f'<span class="fail">{cell}</span>'
                        if lab.startswith(me):
                            over.append(f"{lab} {sway:.3g}° at {sw['param']} = {v:.4g}"
                                        + (f" ({mismatch})" if mismatch else ""))
                    row += [_num(rws[i]["max_dev_reference"]), cell]
                rows.append(row)
            parts.append(_table(header, rows))
            if over:
                parts.append(f'<p class="fail">The GLS residual sway exceeds the {_num(sway_tol)}° tolerance: '
                             f"{_e('; '.join(over))}.</p>")

    if ev:
        parts.append(f"<h2>Measured data {_status(ev.get('ok'))}</h2>")
        parts.append(f"<p>file <code>{_e(ev.get('measured_file'))}</code>, {_e(ev.get('samples'))} samples; time "
                     f"offset {_num(ev.get('offset_s'))} s ({_e(ev.get('offset_method'))}); compared on "
                     f"{_e(ev.get('compared_samples'))} samples in [{_num(ev.get('t_from'))}, {_num(ev.get('t_to'))}] s.</p>")
        rows = []
        for key, lab in (("reference", "vs reference"), ("prediction", "vs prediction")):
            mm = ev.get(key, {})
            rows.append([lab, _num(mm.get("rms")), _num(mm.get("max")), _num(mm.get("max_t"))]
                        + [_num(mm.get("per_output", {}).get(o, {}).get("rms")) for o in ev.get("outputs", [])])
        parts.append(_table(["error", "rms", "max", "max at t [s]"] + [f"rms {o}" for o in ev.get("outputs", [])], rows))
        for png in ev.get("plots", []):
            parts.append(_img(files, png, png))
    parts.append("</body></html>\n")
    return "\n".join(parts)
