"""``summary.json`` of a study run: pI_p per mass error, distance and axis, I_p^r against I_p,
the verdicts, closed-loop validity, software versions and the exact parameters used."""

from __future__ import annotations

import dataclasses
import platform
from importlib import metadata
from typing import Any

import numpy as np

from motorcap.report.budget import budget_verdict
from motorcap.study.pipeline import StudyResult
from motorcap.trials.agreement import agreement_counts, agreement_sentence

PACKAGES = ("numpy", "scipy", "pandas", "numba", "pillow", "matplotlib")  # the figures: Pillow, matplotlib's font


def versions() -> dict[str, str]:
    out = {"motorcap": metadata.version("motorcap"), "python": platform.python_version()}
    for name in PACKAGES:
        out[name] = metadata.version(name)
    return out


def _records(df: Any, columns: list[str]) -> list[dict[str, Any]]:
    return [{k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}
            for row in df[columns].to_dict(orient="records")]


def conclusion(r: StudyResult) -> dict[str, Any]:
    """The Fig. 9 verdict in words, under both tolerance conventions."""
    f = r.feasibility
    if f is None:
        return {"text": "no human data given: no verdict"}
    out: dict[str, Any] = {}
    for conv, rule in (("paper", "|d| <= W"), ("strict", "2|d| <= W")):
        n_ok = int(f[f"feasible_{conv}"].sum())
        out[conv] = {"rule": rule, "feasible": n_ok, "of": len(f), "all": bool(n_ok == len(f))}
    limits = sorted(set(f["binding_limit"]) - {""})
    if out["paper"]["all"]:
        text = (f"{r.robot.name} can reproduce all {len(f)} human conditions at the human's speed: its errors are "
                f"smaller than the target widths (paper's convention |d| <= W; strict 2|d| <= W: "
                f"{out['strict']['feasible']} of {len(f)}), so I_p^r > I_p at every condition"
                + (" (the paper's conclusion)." if r.robot.name == "puma560" else "."))
    else:
        text = (f"{r.robot.name} reproduces {out['paper']['feasible']} of {len(f)} conditions under the paper's "
                f"convention" + (f"; binding limits: {'; '.join(limits)}" if limits else "") + ".")
    if r.budget is not None and not r.budget.empty:
        out["model_budget"] = budget_verdict(r.budget)
        text += f" It is {out['model_budget']}."
    out["text"] = text
    return out


def summary(r: StudyResult, figures: list[str]) -> dict[str, Any]:
    p = r.fit.params.to_pandas()
    qs = p[p["mode"] == "quasi-static"]
    pip = _records(qs, ["mass_error", "distance_m", "axis", "pIp_per_m_s2", "analytic_pIp_per_m_s2", "pIp_rel_diff",
                        "c_m_s2", "analytic_c_m_s2", "a_m", "analytic_a_m", "r2", "n"])
    cl = r.trials[r.trials["mode"] == "closed-loop"]
    closed: dict[str, Any] = {}
    if not cl.empty:
        closed = agreement_counts(cl)
        closed["verdict"] = agreement_sentence(closed)
    human: dict[str, Any] = {}
    if r.human is not None:
        human = {form: {"a_s": f.a_s, "b_s_per_bit": f.b_s_per_bit, "r2": f.r2,
                        "mean_ip_bits_per_s": f.mean_ip_bits_per_s, "inverse_b_bits_per_s": f.inverse_b_bits_per_s}
                 for form, f in r.human.fits.items()}
    study = dataclasses.asdict(r.study)
    return {
        "software": versions(),
        "study": study,
        "parameters": {
            "robot": r.robot.name, "robot_source": r.robot.source, "q_goal_rad": r.task.q_goal.tolist(),
            "direction": r.task.direction.tolist(), "distances_m": r.task.distances_m.tolist(),
            "q_start_rad": r.task.q_start.tolist(), "theta_diff_rad": r.task.theta_diff.tolist(),
            "controller": {"kind": r.controller.kind, "kp": r.controller.kp.tolist(), "kv": r.controller.kv.tolist()},
            "position_jacobian_condition_number": r.condition_number,
            "units": {"pIp_per_m_s2": "1/(m·s²), rho = 1/T_mt in 1/s", "c_m_s2": "m·s²", "a_m": "m"},
            **({"chosen_by_motorcap": list(r.choices)} if r.choices else {}),
        },
        "pIp": pip,
        "ip_robot_vs_human": [] if r.feasibility is None else _records(
            r.feasibility, ["width_m", "distance_m", "mt_s", "robot_error_m", "robot_ip_bits_per_s",
                            "human_ip_bits_per_s", "verdict_paper", "verdict_strict", "binding_limit"]),
        "verdicts": conclusion(r),
        "closed_loop": closed,
        "human_fitts": human,
        "robot_fitts_law": [] if r.robot_fitts is None else _records(
            r.robot_fitts, ["distance_m", "width_m", "id_bits", "t_min_s", "binding"]),
        "ranking": _records(r.ranking, ["label", "pIp_per_m_s2", "c_m_s2", "a_m", "rank_by_pIp",
                                        "rank_with_intercept"]),
        "measured": _measured(r),
        "figures": figures,
    }


def _measured(r: StudyResult) -> dict[str, Any]:
    """The experiment on the real arm: its trials' count, the identified model error, and the
    measured pI_p per distance beside the analytic one."""
    m = r.measured
    if m is None:
        return {}
    out: dict[str, Any] = {"trials": len(m.trials), "pIp": _records(m.pip, list(m.pip.columns))}
    if m.identification is not None:
        out["identification"] = m.identification.to_json()
    return out
