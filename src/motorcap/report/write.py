"""Writing a study's report directory atomically.

Everything is written into a hidden sibling folder, which is renamed into place at the
end: a killed run leaves no half-written report, and an existing report is replaced only
when asked (``force``), never mixed with new files.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from motorcap._io import atomic_write_bytes, atomic_write_text, staged_folder
from motorcap.report import figures as F
from motorcap.report.html import render
from motorcap.report.summary import summary
from motorcap.study.pipeline import StudyResult
from motorcap.tables import Table
from motorcap.units import INCH


def _tables(r: StudyResult) -> dict[str, pd.DataFrame]:
    p = r.fit.params.to_pandas()
    p = p[(p["axis"] == "along") & (p["mode"] == "quasi-static")]
    tables = {"pip": pd.DataFrame({
        "δ": p["mass_error"].map(lambda x: f"{x:+.1%}"), "D in": p["distance_m"] / INCH,
        "pI_p analytic": p["analytic_pIp_per_m_s2"], "pI_p fitted": p["pIp_per_m_s2"],
        "rel diff": p["pIp_rel_diff"].map(lambda x: f"{x:.1e}"), "a' in": p["a_m"] / INCH, "R²": p["r2"]})}
    if r.feasibility is not None:
        f = r.feasibility
        tables["feasibility"] = pd.DataFrame({
            "W in": f["width_m"] / INCH, "D in": f["distance_m"] / INCH, "MT s": f["mt_s"],
            "robot |d| in": f["robot_error_m"] / INCH, "I_p human": f["human_ip_bits_per_s"],
            "I_p^r robot": f["robot_ip_bits_per_s"], "paper": f["verdict_paper"], "strict": f["verdict_strict"],
            "limit": f["binding_limit"]})
    if r.human is not None:
        tables["human"] = pd.DataFrame([{"ID form": k, "a ms": v.a_s * 1e3, "b ms/bit": v.b_s_per_bit * 1e3,
                                         "r²": v.r2, "mean I_p bit/s": v.mean_ip_bits_per_s,
                                         "1/b bit/s": v.inverse_b_bits_per_s} for k, v in r.human.fits.items()])
    tables["ranking"] = r.ranking[["rank_by_pIp", "label", "pIp_per_m_s2", "c_m_s2", "a_m",
                                   "rank_with_intercept"]].rename(columns={
        "rank_by_pIp": "rank by pI_p", "label": "controller, mass error", "pIp_per_m_s2": "pI_p 1/(m·s²)",
        "c_m_s2": "c m·s²", "a_m": "a' m", "rank_with_intercept": "rank with a'"})
    return tables


def write_report(result: StudyResult, out: str | Path, *, force: bool = False,
                 progress: Callable[[str], Any] = lambda step: None, by: str = "", svg: bool = False) -> dict[str, Any]:
    """Write figures (PNG, and SVG with ``svg``), ``trials.csv``, ``summary.json`` and
    ``report.html`` into ``out``.

    ``out`` is claimed for the run (a concurrent run to it is refused), built in a hidden
    staging folder and renamed into place; an existing ``out`` is replaced only with ``force``
    and only if motorcap wrote it.  Staging folders of dead runs beside it are removed.  ``by``
    names the command in the folder's marker.
    """
    with staged_folder(out, force, by) as tmp:
        figures = F.all_figures(result)
        drawn: dict[str, dict[str, bytes]] = {}
        for stem, files in F.render_figures(figures, ("png", "svg") if svg else ("png",)):
            for ext, data in files.items():
                atomic_write_bytes(tmp / f"{stem}.{ext}", data)
            drawn[stem] = files
            progress(f"figure {stem}")
        names = [f"{stem}.{ext}" for stem in figures for ext in drawn[stem]]  # in report order
        pngs = {stem: drawn[stem]["png"] for stem in figures}
        # pandas' own bytes in a third of its time (motorcap.tables, tested against pandas)
        atomic_write_text(tmp / "trials.csv", Table.from_pandas(result.trials).to_csv(float_format="%.17g"))
        s = summary(result, names)
        atomic_write_text(tmp / "summary.json", json.dumps(s, indent=2, sort_keys=True, allow_nan=False,
                                                           default=_json_default) + "\n")
        atomic_write_text(tmp / "report.html", render(s, pngs, _tables(result)))
        progress("report")
    return s


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
