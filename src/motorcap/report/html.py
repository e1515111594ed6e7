"""``report.html``: one self-contained page (figures embedded as data URIs, no network)."""

from __future__ import annotations

import base64
import html
from typing import Any

import pandas as pd

from motorcap.units import INCH

CSS = """body{font-family:system-ui,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f3f3f3}img{max-width:100%;border:1px solid #eee;margin:.5em 0}.verdict{background:#eef7ee;
padding:.8em 1em;border-left:4px solid #2a2}code{background:#f5f5f5;padding:0 3px}"""


TITLES = {
    "fig2_quadratic": "Fig. 2: the quadratic speed-accuracy curve",
    "fig3_ranking": "Fig. 3: controllers and mass errors ranked by pI_p",
    "fig8_quadratic_coefficients": "Fig. 8: the quadratic coefficients against ρ for each mass error",
    "fig9_robot_vs_human": "Fig. 9: the robot's errors at the human's speeds against the human's target widths",
    "robot_fitts_law": "The robot's own Fitts' law beside the human's",
    "model_budget_tornado": "The model accuracy the task needs: the error at G of a small error of each parameter",
    "closed_loop_vs_quasi_static": "Closed loop against quasi-static: where the theory stops holding",
}


def figure_title(stem: str) -> str:
    """A reader's title for the figure file ``stem`` (Figs. 5–7 name their mass error)."""
    if stem in TITLES:
        return TITLES[stem]
    if "_dx_vs_speed_" in stem:
        number, _, pct = stem.partition("_dx_vs_speed_")
        return (f"Fig. {number.removeprefix('fig')}: the velocity-dependent error against speed, mass error "
                f"−{pct.removesuffix('pct')} %")
    return stem.replace("_", " ")


def _table(df: pd.DataFrame, floatfmt: str = "{:.4g}") -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    rows = []
    for _, r in df.iterrows():
        cells = []
        for v in r:
            text = floatfmt.format(v) if isinstance(v, float) else str(v)
            cells.append(f"<td>{html.escape(text)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def _chosen(par: dict[str, Any]) -> str:
    """What motorcap chose for the user (task, servo), as a list."""
    items = par.get("chosen_by_motorcap") or []
    if not items:
        return ""
    return "<p>Chosen by motorcap (not given in the study):</p><ul>" + "".join(
        f"<li>{html.escape(x)}</li>" for x in items) + "</ul>"


def _measured(s: dict[str, Any]) -> str:
    """The experiment on the real arm: what the identification says, and the measured pI_p."""
    m = s.get("measured") or {}
    if not m:
        return ""
    ident = m.get("identification")
    text = f"<p>{html.escape(ident['sentence'])}.</p>" if ident else ""
    rows = "".join(
        f"<tr><td>{p['distance_m'] / INCH:g}</td><td>{p['n']}</td><td>{p['pIp_per_m_s2']:.4g}</td>"
        f"<td>[{_num(p['pIp_low'])}, {_num(p['pIp_high'])}]</td><td>{p['analytic_pIp_per_m_s2']:.4g}</td>"
        f"<td>{100 * p['analytic_mass_error']:+.3g} %</td></tr>" for p in m["pIp"])
    table = ("<table><tr><th>D (in)</th><th>trials</th><th>measured pI<sub>p</sub> (1/(m·s²))</th><th>95 % interval"
             "</th><th>analytic pI<sub>p</sub></th><th>at mass error</th></tr>" + rows + "</table>") if rows else ""
    return (f"<h2>Measured on the arm</h2><p>{m['trials']} measured trials (the black stars in the figures).</p>"
            f"{text}{table}")


def _num(v: Any) -> str:
    return "∞" if v is None else f"{v:.4g}"


def render(summary: dict[str, Any], pngs: dict[str, bytes], tables: dict[str, pd.DataFrame]) -> str:
    """The page: method in brief, verdict, pI_p tables, figures, human and closed-loop results."""
    s = summary
    par = s["parameters"]
    written = set(s["figures"])
    figs = "".join(
        f'<h3>{html.escape(figure_title(stem))}</h3><img alt="{html.escape(stem)}" src="data:image/png;base64,'
        f'{base64.b64encode(data).decode()}"><p class="file">'
        + ", ".join(html.escape(f"{stem}.{ext}") for ext in ("png", "svg") if f"{stem}.{ext}" in written) + "</p>"
        for stem, data in pngs.items())
    cl = s["closed_loop"]
    cl_text = f"<p>Closed loop: {html.escape(cl['verdict'])}</p>" if cl else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>motorcap report: {html.escape(s['study']['name'])}</title>
<style>{CSS}</style></head><body>
<h1>Robot motor capability: {html.escape(s['study']['name'])}</h1>
<p>Robot <b>{html.escape(par['robot'])}</b> ({html.escape(par['robot_source'])}), controller
<code>{html.escape(par['controller']['kind'])}</code>, target configuration
{html.escape(str([round(x, 4) for x in par['q_goal_rad']]))} rad, distances
{html.escape(', '.join(f'{d / INCH:g}' for d in par['distances_m']))} in along
{html.escape(str(par['direction']))}; motorcap {html.escape(s['software']['motorcap'])}.</p>
{_chosen(par)}
<h2>Method in brief</h2>
<p>A controller computes its feedforward from a <i>model</i> of the robot; the <i>actual</i> robot differs (here:
every link mass and inertia scaled by 1+δ). Under a ramp reference the joint error settles to
e = K (τ<sub>actual</sub> − τ<sub>model</sub>) and the end-effector error at the target is
d = C − J K [ΔG + ΔV + Δh(θ̇)] (Lin &amp; Lee, Eq. 3). Scaling the joint velocities by ρ = 1/T<sub>mt</sub> makes the
velocity-product term quadratic: d = a' + ρ²/pI<sub>p</sub> (Eqs. 8–9). The quasi-static trials are the paper's
simulation; the closed-loop trials simulate the actual robot under a digital servo along the whole trapezoidal motion.
The human side is Fitts' (1954) tapping data; the robot is compared at the human's speeds D/MT.</p>
<h2>Verdict</h2><div class="verdict">{html.escape(s['verdicts'].get('text', ''))}</div>
{cl_text}
<h2>Pseudo index of performance</h2>
<p>Along the motion; pI<sub>p</sub> in 1/(m·s²) (multiply by 0.0254 for 1/(in·s²)); analytic from Eq. 9, fitted
from the quasi-static sweep.</p>
{_table(tables['pip'])}
{_measured(s)}
<h2>Figures</h2>{figs}
<h2>Robot against human at Fitts' speeds</h2>{_table(tables['feasibility']) if 'feasibility' in tables else ''}
<h2>Human Fitts' law</h2>{_table(tables['human']) if 'human' in tables else ''}
<h2>Ranking (Fig. 3)</h2>{_table(tables['ranking'])}
<p>Files: <code>summary.json</code> (all numbers, parameters and versions), <code>trials.csv</code>
(every trial; columns documented in <code>motorcap.trials.schema</code>), and each figure as PNG and SVG.</p>
</body></html>
"""
