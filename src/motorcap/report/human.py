"""Views of the human-side results: Fitts analysis, feasibility, robot ranking."""

from __future__ import annotations

from typing import Any

from motorcap.human.fitts import FittsAnalysis
from motorcap.tables import Table
from motorcap.units import INCH


def fitts_summary(analysis: FittsAnalysis, source: str) -> dict[str, Any]:
    c = analysis.conditions
    out: dict[str, Any] = {"source": source, "conditions": c.records(), "regressions": {}}
    for form, f in analysis.fits.items():
        out["regressions"][form] = {"a_s": f.a_s, "b_s_per_bit": f.b_s_per_bit, "r2": f.r2,
                                    "mean_ip_bits_per_s": f.mean_ip_bits_per_s,
                                    "inverse_b_bits_per_s": f.inverse_b_bits_per_s,
                                    "id_bits": f.ids_bits.tolist(), "ip_bits_per_s": f.ip_bits_per_s.tolist()}
    if analysis.speed_accuracy is not None:
        s = analysis.speed_accuracy
        out["speed_accuracy_eq7"] = {"model": "We = a + b * D/MT", "a_m": s.a_m, "b_s": s.b_s, "r2": s.r2}
    return out


def format_fitts(analysis: FittsAnalysis) -> str:
    """The regressions of each form, then every condition's ID and I_p (Fitts' form)."""
    lines = [f"{'form':10s} {'a ms':>8s} {'b ms/bit':>9s} {'r²':>7s} {'mean Ip bit/s':>14s} {'1/b bit/s':>10s}"]
    for form, f in analysis.fits.items():
        lines.append(f"{form:10s} {f.a_s * 1e3:8.1f} {f.b_s_per_bit * 1e3:9.1f} {f.r2:7.4f} "
                     f"{f.mean_ip_bits_per_s:14.2f} {f.inverse_b_bits_per_s:10.2f}")
    if analysis.speed_accuracy is not None:
        s = analysis.speed_accuracy
        lines.append(f"Eq. 7: We = {s.a_m / INCH:.4f} in + {s.b_s:.4f} s · D/MT   (r² {s.r2:.3f})")
    fitts = analysis.fits.get("fitts")
    if fitts is not None:
        c = analysis.conditions
        lines += ["", f"{'W in':>6s} {'D in':>6s} {'MT s':>7s} {'ID bits':>8s} {'Ip bit/s':>9s}"]
        for r, idb, ip in zip(c.records(), fitts.ids_bits, fitts.ip_bits_per_s, strict=True):
            lines.append(f"{r['width_m'] / INCH:6.3g} {r['distance_m'] / INCH:6.3g} {r['mt_s']:7.3f} {idb:8.3f} "
                         f"{ip:9.2f}")
    return "\n".join(lines)


def feasibility_summary(table: Table, robot: str, mass_error: float, mode: str) -> dict[str, Any]:
    return {"robot": robot, "mass_error": mass_error, "mode": mode,
            "conventions": {"paper": "robot |d| <= W", "strict": "2 |d| <= W"},
            "all_feasible_paper": bool(table["feasible_paper"].all()),
            "all_feasible_strict": bool(table["feasible_strict"].all()),
            "conditions": table.records()}


def format_feasibility(table: Table, header: str = "") -> str:
    """One line per human condition; ``header`` (what was used: robot, mass error, controller) first."""
    columns = (f"{'W in':>5s} {'D in':>5s} {'MT s':>6s} {'D/MT in/s':>9s} {'robot |d| in':>12s} "
               f"{'Ip human':>9s} {'Ip robot':>9s}  {'paper':8s} {'strict':8s} limit")
    lines = [*([header] if header else []), columns]
    for r in table.records():
        lines.append(f"{r['width_m'] / INCH:5.2f} {r['distance_m'] / INCH:5.3g} {r['mt_s']:6.3f} "
                     f"{r['speed_m_per_s'] / INCH:9.2f} {r['robot_error_m'] / INCH:12.3e} "
                     f"{r['human_ip_bits_per_s']:9.2f} {r['robot_ip_bits_per_s']:9.2f}  "
                     f"{r['verdict_paper'][:8]:8s} {r['verdict_strict'][:8]:8s} {r['binding_limit']}")
    n = len(table)
    lines.append(f"feasible (paper convention |d| <= W): {int(table['feasible_paper'].sum())} of {n}; "
                 f"(strict 2|d| <= W): {int(table['feasible_strict'].sum())} of {n}")
    return "\n".join(lines)


def format_ranking(table: Table) -> str:
    w = max(30, *(len(str(x)) for x in table["label"]))  # labels are never cut
    lines = [f"{'rank':>4s} {'entry':{w}s} {'pI_p 1/(m·s²)':>14s} {'c m·s²':>12s} {'intercept m':>12s} "
             f"{'rank w/ a':>9s}"]
    for r in table.records():
        lines.append(f"{r['rank_by_pIp']:4d} {r['label']:{w}s} {r['pIp_per_m_s2']:14.5g} {r['c_m_s2']:12.4e} "
                     f"{r['a_m']:12.4e} {r['rank_with_intercept']:9d}")
    return "\n".join(lines)
