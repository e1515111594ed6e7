"""How closely the closed loop agrees with the quasi-static prediction, trial by trial, and why
it does not where it does not (docs/method.md §14).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd

FloatArray = NDArray[np.float64]


def agreement(table: pd.DataFrame, tolerance: float = 0.05, min_time_constants: float = 5.0,
                  max_settle_ratio: float = 0.05) -> pd.DataFrame:
    """Per closed-loop trial, the closed loop against quasi-static theory.

    ``joint_error_rel_diff``: the relative difference of the *model-error part* of the joint
    error at G (the trial minus its δ = 0 twin) from the quasi-static ``K Δτ``; ``holds`` when it
    is within ``tolerance``.  ``total_rel_diff`` / ``total_holds``: the same for the whole
    closed-loop error, the servo's own error included.  ``reason`` says why the closed-loop
    error is not the quasi-static one: ``diverged``, ``torque saturation``, ``short cruise``,
    ``unsettled servo``, ``servo lag`` when the model-error part is off; ``servo's own error``
    when the model-error part holds but the whole error does not; ``""`` when both hold.
    """
    ecols = sorted((c for c in table.columns if c.startswith("e") and c.endswith("_rad") and c[1:-4].isdigit()),
                   key=lambda c: int(c[1:-4]))
    e = table[ecols].to_numpy()
    e_qs = table[["qs_" + c for c in ecols]].to_numpy()
    e_mp = table[["model_part_" + c for c in ecols]].to_numpy() if f"model_part_{ecols[0]}" in table else e
    norm = np.linalg.norm(e_qs, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.linalg.norm(e_mp - e_qs, axis=-1) / norm
        rel_total = np.linalg.norm(e - e_qs, axis=-1) / norm
    out = table[["trial", "mass_error", "distance_m", "t_mt_s", "rho_per_s"]].copy()
    out["d_along_m"] = table["d_along_m"]
    out["qs_d_along_m"] = table["qs_d_along_m"]
    out["joint_error_rel_diff"] = rel
    out["total_rel_diff"] = rel_total
    out["holds"] = rel <= tolerance
    out["total_holds"] = rel_total <= tolerance
    diverged = table["diverged"].to_numpy(dtype=bool) if "diverged" in table else np.zeros(len(table), dtype=bool)
    reason = np.where(diverged, "diverged", np.where(table["saturated"], "torque saturation",
                      np.where(table["cruise_time_constants"] < min_time_constants, "short cruise",
                               np.where(table["settle_ratio"] > max_settle_ratio, "unsettled servo", "servo lag"))))
    out["reason"] = np.where(out["holds"], np.where(out["total_holds"], "", "servo's own error"), reason)
    return out


def with_agreement(table: pd.DataFrame, **kw: float) -> pd.DataFrame:
    """``table`` with the columns of :func:`agreement`: ``joint_error_rel_diff`` and
    ``qs_holds`` (model-error part), ``total_rel_diff`` and ``total_holds`` (whole error),
    ``qs_breaks_because``."""
    cmp = agreement(table, **kw)
    return table.assign(joint_error_rel_diff=cmp["joint_error_rel_diff"], qs_holds=cmp["holds"],
                        total_rel_diff=cmp["total_rel_diff"], total_holds=cmp["total_holds"],
                        qs_breaks_because=cmp["reason"])


def agreement_counts(table: pd.DataFrame) -> dict[str, object]:
    """Counts of a table from :func:`with_agreement`: trials, where the model-error part and
    the whole error match quasi-static theory (within 5 %), the reasons elsewhere."""
    reasons = table.loc[table["qs_breaks_because"] != "", "qs_breaks_because"].value_counts()
    return {"trials": len(table),
            "model_part_within_5pct_of_quasi_static": int(table["qs_holds"].astype(bool).sum()),
            "total_within_5pct_of_quasi_static": int(table["total_holds"].astype(bool).sum()),
            "reasons": {str(k): int(v) for k, v in sorted(reasons.items())},
            "saturated_trials": int(table["saturated"].astype(bool).sum()),
            "diverged_trials": int(table["diverged"].astype(bool).sum())}


def agreement_sentence(counts: dict[str, object]) -> str:
    """The closed-loop verdict in words, from :func:`agreement_counts`."""
    reasons = counts["reasons"]
    assert isinstance(reasons, dict)
    why = ", ".join(f"{k} ({v})" for k, v in reasons.items()) or "none"
    return (f"The model-error part of the closed-loop error (each trial minus the same trial with no model error) "
            f"is within 5 % of the quasi-static prediction in {counts['model_part_within_5pct_of_quasi_static']} of "
            f"{counts['trials']} trials; the whole closed-loop error, the digital servo's own error included, in "
            f"{counts['total_within_5pct_of_quasi_static']}. Where they differ: {why}.")
