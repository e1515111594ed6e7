"""Views of the model-accuracy budget (:func:`motorcap.compare.budget.model_budget`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from motorcap.units import INCH

if TYPE_CHECKING:
    import pandas as pd


def _amount(value: float, kind: str, unit: str) -> str:
    if not np.isfinite(value):
        return "any (does not act)"
    if kind == "relative":  # a mass cannot fall below zero: past -100 % only the increase bounds it
        return f"±{100 * value:.3g} %" if value < 1 else f"-100 % .. +{100 * value:.3g} %"
    if kind == "factor":
        return "no effect" if value == 0 else f"down to {100 * value:.3g} %"
    return f"±{value:.3g} {unit}"


def budget_verdict(table: pd.DataFrame) -> str:
    """The verdict's line: the uniform mass budget of the tightest condition the arm can run."""
    ok = table[(table["parameter"] == "all link masses and inertias") & (table["binding_limit"] == "")]
    if ok.empty:
        return "no condition is within the robot's limits: no model accuracy makes it feasible"
    row = ok.iloc[int(np.argmin(ok["budget_paper"].to_numpy()))]
    paper, strict = (_amount(row[f"budget_{c}"], "relative", "1") for c in ("paper", "strict"))
    return (f"feasible while the model's masses are within {paper} (strict convention {strict}), set by "
            f"D = {row['distance_m'] / INCH:.3g} in, W = {row['width_m'] / INCH:.3g} in, MT = {row['mt_s']:.3g} s")


def _short(parameter: str) -> str:
    """The part or joint a parameter names ("mass of link3" -> "link3")."""
    return parameter.split(" of ")[-1].split(" before ")[-1]


def format_budget(table: pd.DataFrame, header: str, top: int = 3, random: pd.DataFrame | None = None) -> str:
    """Per condition: the uniform mass budget, the most sensitive links, friction, kinematics, gains."""
    lines = [header, "budget: the largest model error that keeps |d| <= W (paper convention; the strict 2|d| <= W "
             "in --json/--csv); masses and friction exact (d is linear in them), lengths and offsets solved "
             "exactly"]
    groups: dict[tuple[float, float, float], list[dict[Any, Any]]] = {}
    for row in table.to_dict(orient="records"):
        groups.setdefault((float(row["distance_m"]), float(row["width_m"]), float(row["mt_s"])), []).append(row)
    for (D, W, MT), rows in groups.items():
        head = f"D = {D / INCH:g} in, W = {W / INCH:g} in, MT = {MT:g} s"
        if rows[0]["binding_limit"]:
            lines.append(f"{head}: cannot whatever the model ({rows[0]['binding_limit']})")
            continue
        mass = next(r for r in rows if r["parameter"] == "all link masses and inertias")
        lines.append(f"{head}: masses {_amount(mass['budget_paper'], 'relative', '1')}")
        if random is not None and len(random):
            r = random[(random["distance_m"] == D) & (random["width_m"] == W) & (random["mt_s"] == MT)]
            if len(r):
                sd95 = 100 * r["sd_for_95"].iloc[0]
                text = f"  random per-link errors: 95 % within W while each link's SD <= {sd95:.3g} %"
                if "probability_paper" in r:
                    text += (f"; P(feasible) {r['probability_paper'].iloc[0]:.3f} (strict "
                             f"{r['probability_strict'].iloc[0]:.3f}) at the given SD")
                lines.append(text)
        for label, prefix in (("links", "mass of"), ("inertias", "inertia tensor"), ("viscous", "viscous"),
                              ("Coulomb", "Coulomb"), ("lengths", "length"), ("offsets", "offset")):
            part = sorted((r for r in rows if str(r["parameter"]).startswith(prefix)
                           and np.isfinite(r["budget_paper"])), key=lambda r: r["budget_paper"])[:top]
            if part:
                lines.append(f"  {label}: " + "; ".join(
                    f"{_short(r['parameter'])} {_amount(r['budget_paper'], r['kind'], r['unit'])}" for r in part))
        kp = next(r for r in rows if str(r["parameter"]).startswith("Kp"))
        lines.append(f"  Kp: {_amount(kp['budget_paper'], 'factor', '1')}"
                     if np.isfinite(kp["budget_paper"]) else "  Kp: already beyond the width at these gains")
    lines.append(f"verdict: {budget_verdict(table)}")
    return "\n".join(lines)


def budget_summary(table: pd.DataFrame, robot: str, mass_error: float,
                   random: pd.DataFrame | None = None) -> dict[str, Any]:
    return {"robot": robot, "mass_error_for_gains": mass_error, "verdict": budget_verdict(table),
            "random_per_link_mass_errors": None if random is None else
            random.replace({np.inf: None}).to_dict(orient="records"),
            "conventions": {"paper": "|d| <= W", "strict": "2 |d| <= W"},
            "rows": table.replace({np.inf: None, np.nan: None}).to_dict(orient="records")}
