"""`motorcap reproduce` and `motorcap study`: the report, its numbers, determinism, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from motorcap.cli import main
from motorcap.report.figures import all_figures
from motorcap.study.spec import load_study
from tests.conftest import file_error

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

EXAMPLES = Path(__file__).parents[1] / "examples"
FIGURES = ["fig2_quadratic", "fig3_ranking", "fig5_dx_vs_speed_1pct", "fig6_dx_vs_speed_0.6pct",
           "fig7_dx_vs_speed_0.2pct", "fig8_quadratic_coefficients", "fig9_robot_vs_human", "model_budget_tornado",
           "robot_fitts_law",
           "closed_loop_vs_quasi_static"]


@pytest.fixture(scope="module")
def report(quick_report):
    return quick_report


def test_report_files(report):
    for stem in FIGURES:
        for ext, least in (("png", 10_000), ("svg", 4_000)):  # SVG: text as text
            f = report / f"{stem}.{ext}"
            assert f.is_file() and f.stat().st_size > least, f
    assert (report / "trials.csv").stat().st_size > 0
    html = (report / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(FIGURES)
    assert "http://" not in html and "https://" not in html  # self-contained
    # headings a reader understands, not file names; table columns with units, not raw keys
    assert "<h3>Fig. 9: the robot" in html and "<h3>fig9_" not in html
    assert "<h3>Fig. 5: the velocity-dependent error against speed, mass error −1 %</h3>" in html
    assert "pIp_per_m_s2</th>" not in html and "pI_p 1/(m·s²)</th>" in html
    assert not list(report.parent.glob(".*part"))  # no temporary folders left


def test_figures_show_data(quick_result):
    """Every panel of every figure has points or a line with finite values (the tornado: bars)."""
    from motorcap.report.plot import Bars, Line, Points

    for stem, build in all_figures(quick_result).items():
        panels = [p for p in build().panels if p is not None]
        assert panels, stem
        for ax in panels:
            n = sum(int(np.isfinite(np.asarray(m.y, dtype=float)).sum())
                    for m in ax.marks if isinstance(m, Line | Points))
            n += sum(len(m.at) for m in ax.marks if isinstance(m, Bars))
            assert n > 0, f"{stem}: empty panel {ax.title}"


def test_trials_csv_is_what_pandas_writes_of_the_studys_trials(report, quick_result):
    """``trials.csv`` (written by motorcap's own CSV writer) is pandas' ``to_csv`` of the same
    study's trials, byte for byte, and reads back to the same numbers."""
    import pandas as pd

    text = (report / "trials.csv").read_text()
    assert text == quick_result.trials.to_csv(index=False, float_format="%.17g")
    back = pd.read_csv(report / "trials.csv")
    np.testing.assert_array_equal(back["d_along_m"].to_numpy(), quick_result.trials["d_along_m"].to_numpy())


def test_summary_keys_and_paper_results(report):
    s = json.loads((report / "summary.json").read_text())
    for key in ("pIp", "ip_robot_vs_human", "verdicts", "software", "study", "parameters", "closed_loop"):
        assert key in s
    assert s["software"]["motorcap"] and s["parameters"]["controller"]["kind"] == "pd-feedforward"
    pip = [p for p in s["pIp"] if p["axis"] == "along"]
    # d_x quadratic in rho (quasi-static), and the fit equals the analytic pI_p
    assert all(p["r2"] >= 0.999 for p in pip)
    assert all(abs(p["pIp_rel_diff"]) < 1e-8 for p in pip)
    for D in {p["distance_m"] for p in pip}:
        by = {p["mass_error"]: p["pIp_per_m_s2"] for p in pip if p["distance_m"] == D}
        assert by[-0.002] > by[-0.006] > by[-0.01]
    # the Fig. 9 verdict: the robot's errors are smaller than the human's at the same D/MT
    assert s["verdicts"]["paper"]["all"] is True and s["verdicts"]["paper"]["of"] == 16
    assert all(r["robot_ip_bits_per_s"] > r["human_ip_bits_per_s"] for r in s["ip_robot_vs_human"])


def test_existing_output_is_not_mixed(report, tmp_path, capsys):
    """A study never writes into an existing folder without --force; `reproduce` run again (the
    README's first line, twice) replaces the report an earlier `reproduce` wrote, whole, with the
    same bytes (two runs, identical summary and figures)."""
    before = sorted(p.name for p in report.iterdir())
    study = tmp_path / "s.toml"
    study.write_text('[study]\nrobot = "puma560"\n')
    assert main(["study", str(study), "--quick", "--out", str(report)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert sorted(p.name for p in report.iterdir()) == before
    again = tmp_path / "again"
    shutil.copytree(report, again)
    (again / "stale.png").write_bytes(b"an old figure")
    assert main(["reproduce", "--quick", "--out", str(again)]) == 0
    assert "replacing the report that an earlier `motorcap reproduce` wrote" in capsys.readouterr().err
    after = {p.name for p in again.iterdir()}
    assert "stale.png" not in after and after <= set(before)  # replaced whole: nothing old kept
    assert {"summary.json", "report.html", "trials.csv", ".motorcap-output"} <= after
    first, second = (json.loads((d / "summary.json").read_text()) for d in (report, again))
    assert second.pop("figures") == [f for f in first.pop("figures") if f.endswith(".png")]
    assert second == first
    assert (again / "fig2_quadratic.png").read_bytes() == (report / "fig2_quadratic.png").read_bytes()
    assert not any(p.suffix == ".svg" for p in again.iterdir())  # SVG only when asked for (--svg)
    assert "fig2_quadratic.png</p>" in (again / "report.html").read_text()


def test_the_servo_warmup_starts_before_the_command_and_ends_with_its_failure(report, monkeypatch, capsys):
    """`reproduce` starts compiling the servo loop before its code loads (a child process); a
    command that then fails leaves no child behind."""
    import subprocess
    import sys

    from motorcap.trials import warmup

    children = []

    def start():
        children.append(subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]))
        return children[-1]

    monkeypatch.setattr(warmup, "start", start)
    foreign = report.parent / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("not motorcap's")
    assert main(["reproduce", "--quick", "--out", str(foreign)]) == 2  # the folder exists: fails
    assert "already exists" in capsys.readouterr().err
    assert len(children) == 1 and children[0].poll() is not None  # started, then ended


def test_force_replaces_only_a_folder_motorcap_wrote(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    assert main(["reproduce", "--quick", "--out", str(out), "--force"]) == 2  # not ours: kept
    assert "not written by motorcap" in capsys.readouterr().err and (out / "stale.txt").exists()
    (out / ".motorcap-output").write_text("")
    assert main(["reproduce", "--quick", "--out", str(out), "--force"]) == 0
    assert not (out / "stale.txt").exists() and (out / "summary.json").exists()
    assert (out / ".motorcap-output").is_file()


@pytest.mark.parametrize("name", ["puma560_computed_torque.toml", "arm6_urdf.toml"])
def test_example_studies_run(name, tmp_path, capsys):
    study = load_study(EXAMPLES / name)
    out = tmp_path / "s"
    assert main(["study", str(EXAMPLES / name), "--quick", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["study"]["name"].startswith(study.name) and s["pIp"]
    robots = {study.robot.split("/")[-1].removesuffix(".urdf").removesuffix(".toml"),
              *(r.split("/")[-1] for r in study.compare_robots)}
    for line in capsys.readouterr().err.splitlines():  # every note names the robot it is about
        if line.startswith("motorcap: "):
            assert line.split(": ")[1] in robots | {s["parameters"]["robot"]}, line


BAD_STUDIES = {
    "unknown_key": ('[study]\nrobott = "puma560"\n', "study.robott: unknown key"),
    "wrong_type": ('[study]\nmass_errors = "big"\n', "study.mass_errors: must be a list"),
    "impossible_mass": ("[study]\nmass_errors = [-1.5]\n", "study.mass_errors: must be > -1"),
    "negative_distance": ("[study]\ndistances_in = [2, -4]\n", "study.distances_in: distances must be > 0"),
    "bad_tmt": ("[study]\ntmt_s = [1.0, 0.2, 0.1]\n", "study.tmt_s"),
    "controller": ('[study]\ncontroller = "pid"\n', "study.controller"),
    "servo": ("[closed_loop]\nservo_rate_hz = -3\n", "closed_loop.servo_rate_hz: must be > 0"),
    "section": ('[studyy]\nname = "x"\n', "studyy: unknown key"),
    "syntax": ("[study\n", "invalid TOML"),
    "unknown_robot": ('[study]\nrobot = "puma999"\n', "unknown robot 'puma999'"),
    "unknown_dataset": ('[human]\ndataset = "fitts2000"\n', "valid: fitts1954-1oz"),
}


@pytest.mark.parametrize("case", sorted(BAD_STUDIES))
def test_bad_study_files(case, tmp_path, capsys):
    text, expected = BAD_STUDIES[case]
    out = tmp_path / "out"
    file_error(capsys, tmp_path, "s.toml", text, ["study", "{file}", "--out", str(out)], expected)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_quick_study_values_match_api(quick_result):
    from motorcap.constraint.error import pseudo_index

    r = quick_result
    p = r.fit.params.to_pandas()
    row = p[(p["axis"] == "x") & (p["mass_error"] == -0.01) & (p["mode"] == "quasi-static")].iloc[0]
    pi = pseudo_index(r.robot, r.robot.with_mass_error(-0.01), r.controller, r.task.q_goal, r.task.theta_diff[0])
    assert row["analytic_pIp_per_m_s2"] == pytest.approx(pi.pIp[0], rel=1e-14)
    assert np.isfinite(r.condition_number) and r.condition_number < 5


def test_interrupted_report_leaves_nothing(quick_result, tmp_path, monkeypatch):
    import motorcap.report.write as W

    result = quick_result
    real = W.atomic_write_bytes
    calls = {"n": 0}

    def dying(path, data):
        calls["n"] += 1
        if calls["n"] == 3:  # Ctrl-C while the second figure is written
            raise KeyboardInterrupt
        return real(path, data)

    monkeypatch.setattr(W, "atomic_write_bytes", dying)
    write_report = W.write_report
    with pytest.raises(KeyboardInterrupt):
        write_report(result, tmp_path / "r")
    assert list(tmp_path.iterdir()) == []  # no report, no staging folder


def test_figures_drawn_in_another_process_are_the_same_bytes_and_svg_only_when_asked(quick_result, monkeypatch):
    """The figures drawn in a forked process (beside an idle core, each process taking the next
    one not yet drawn) are the bytes this one draws, each once; SVG only when asked for."""
    import motorcap.report.figures as F

    figures = dict(list(F.all_figures(quick_result).items())[:5])
    from motorcap.dynamics import threads

    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 2)
    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)
    assert threads._may_fork()
    forked = list(F.render_figures(figures))
    monkeypatch.setattr(threads, "_may_fork", lambda: False)
    here = list(F.render_figures(figures))
    assert sorted(stem for stem, _ in forked) == sorted(figures) and dict(forked) == dict(here)
    assert [stem for stem, _ in here] == list(figures)  # on one core: in report order
    assert all(set(files) == {"png"} for _, files in here)  # SVG only when asked for
    both = dict(F.render_figures(figures, ("png", "svg")))
    assert all(set(files) == {"png", "svg"} for files in both.values())
    assert all(both[k]["png"] == dict(here)[k]["png"] and both[k]["svg"].startswith(b"<svg ") for k in both)


def test_the_verdict_names_the_model_accuracy_it_needs(report):
    """The study's verdict carries the budget's line; the number is the uniform mass budget of the
    tightest condition, which a direct evaluation at it confirms (tests/test_budget.py)."""
    summary = json.loads((report / "summary.json").read_text())
    line = summary["verdicts"]["model_budget"]
    assert line.startswith("feasible while the model's masses are within ")
    assert line in summary["verdicts"]["text"]


def test_the_budget_computed_beside_the_closed_loop_is_the_one_computed_here(quick_result, monkeypatch):
    """The study's budget from its forked worker (beside an idle core) equals, to the bit, the
    budget computed in this process."""
    import pandas as pd

    from motorcap.dynamics import threads
    from motorcap.study.pipeline import run_study
    from motorcap.study.spec import paper_study

    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 2)
    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)
    calls = []
    real = threads.aside
    import motorcap.study.pipeline as pipeline

    monkeypatch.setattr(pipeline, "aside", lambda c: calls.append(1) or real(c))
    forked = run_study(paper_study(quick=True)).budget
    assert calls == [1]  # the budget went to the worker
    monkeypatch.setattr(threads, "_may_fork", lambda: False)
    here = run_study(paper_study(quick=True)).budget
    pd.testing.assert_frame_equal(forked, here, check_exact=True)
    pd.testing.assert_frame_equal(here, quick_result.budget, check_exact=True)


def test_the_early_budget_is_taken_when_it_fits_and_computed_again_when_not(quick_result, monkeypatch):
    """The CLI's early worker (:func:`motorcap.study.setup.budget_aside`, forked before the
    study's code loads) gives the budget computed here, to the bit, and the pipeline computes no
    budget of its own then; a worker's budget computed on another set-up, or a worker that died,
    is not taken: the budget is computed here instead."""
    import pandas as pd

    import motorcap.study.pipeline as pipeline
    import motorcap.study.setup as setup
    from motorcap.dynamics import threads
    from motorcap.study.spec import paper_study

    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 2)
    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)
    study = paper_study(quick=True)
    early = setup.budget_aside(study)
    assert early is not None
    here = []
    real = pipeline.study_budget
    monkeypatch.setattr(pipeline, "study_budget", lambda s: here.append(1) or real(s))
    taken = pipeline.run_study(study, budget=early).budget
    assert here == []  # the early worker's
    pd.testing.assert_frame_equal(taken, quick_result.budget, check_exact=True)

    class Other:
        def __init__(self, result=None, fails=None):
            self._result, self._fails = result, fails

        def result(self):
            if self._fails:
                raise self._fails
            return self._result

        def close(self):
            pass

    _, rows = real(setup.setup(study))
    for wrong in (Other(("another set-up", rows[:3])), Other(fails=ChildProcessError("killed"))):
        again = pipeline.run_study(study, budget=wrong).budget
        pd.testing.assert_frame_equal(again, quick_result.budget, check_exact=True)
    assert len(here) == 2  # computed here each time


def test_the_study_set_up_loads_no_pandas():
    """What the CLI imports to start a study's budget early is pandas-free: the worker computes
    while the command imports pandas (0.3 s), not after."""
    import subprocess
    import sys

    code = ("import sys; import motorcap.study.setup, motorcap.cli.early; "
            "print(sorted({'pandas', 'scipy', 'matplotlib'} & {m.split('.')[0] for m in sys.modules}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
