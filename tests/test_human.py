"""Fitts' law analysis against hand computation, feasibility, the robot's Fitts law, ranking."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import motorcap
from motorcap.cli import main
from motorcap.compare.ranking import RankEntry, rank_robots
from motorcap.compare.transfer import feasibility, max_speed_for_tolerance, robot_fitts
from motorcap.control.controller import default_controller
from motorcap.human.datasets import load_dataset
from motorcap.human.fitts import analyse_fitts, read_human
from motorcap.task import reaching_task
from motorcap.units import INCH
from tests.conftest import file_error


@pytest.fixture(scope="module")
def fitts():
    raw = load_dataset("fitts1954-1oz").to_pandas()  # a DataFrame in, as a user might give
    return raw, analyse_fitts(read_human(raw[["width_in", "amplitude_in", "mt_ms", "error_pct"]]))


def test_dataset_holds_fitts_published_values(fitts):
    """Fitts (1954), 1-oz stylus: W = 0.25 in at A = 2, 4, 8, 16 in took 392, 484, 580, 731 ms."""
    raw, _ = fitts
    assert len(raw) == 16
    narrow = raw[raw["width_in"] == 0.25].sort_values("amplitude_in")
    assert narrow["amplitude_in"].tolist() == [2, 4, 8, 16]
    assert narrow["mt_ms"].tolist() == [392, 484, 580, 731]


def test_regressions_match_hand_computation(fitts):
    raw, analysis = fitts
    W, A, MT, err = (raw[c].to_numpy(dtype=float) for c in ("width_in", "amplitude_in", "mt_ms", "error_pct"))
    MT = MT / 1000
    p = np.maximum(err / 100, 0.000049)
    We = W * 2.066 / stats.norm.ppf(1 - p / 2)
    ids = {"fitts": np.log2(2 * A / W), "shannon": np.log2(A / W + 1), "effective": np.log2(A / We + 1)}
    for form, x in ids.items():
        b, a = np.polyfit(x, MT, 1)
        r2 = np.corrcoef(x, MT)[0, 1] ** 2
        f = analysis.fits[form]
        assert f.a_s == pytest.approx(a, rel=1e-10, abs=1e-12) and f.b_s_per_bit == pytest.approx(b, rel=1e-10)
        assert f.r2 == pytest.approx(r2, rel=1e-10)
        np.testing.assert_allclose(f.ip_bits_per_s, x / MT, rtol=1e-12)
        assert f.inverse_b_bits_per_s == pytest.approx(1 / b)
    # the published figures for this table: MT = 12.8 + 94.7 ID ms, mean IP ≈ 10.1 bit/s
    assert analysis.fits["fitts"].a_s * 1e3 == pytest.approx(12.8, abs=0.05)
    assert analysis.fits["fitts"].b_s_per_bit * 1e3 == pytest.approx(94.7, abs=0.05)
    assert analysis.fits["fitts"].mean_ip_bits_per_s == pytest.approx(10.10, abs=0.01)
    # Eq. 7 on the same data
    b7, a7 = np.polyfit(A * INCH / MT, We * INCH, 1)
    assert analysis.speed_accuracy.b_s == pytest.approx(b7) and analysis.speed_accuracy.a_m == pytest.approx(a7)


def test_effective_width_from_endpoints():
    rng = np.random.default_rng(0)
    rows = []
    for D, W, sd in ((4.0, 0.5, 0.1), (8.0, 0.5, 0.12), (8.0, 1.0, 0.2)):
        e = rng.normal(0.02, sd, 40)
        for x in e:
            rows.append({"distance_in": D, "width_in": W, "mt_ms": 400 + 50 * D, "endpoint_in": x})
    table = pd.DataFrame(rows)
    cond = read_human(table).to_pandas()
    for (D, W), g in table.groupby(["distance_in", "width_in"]):
        c = cond[np.isclose(cond["distance_m"], D * INCH) & np.isclose(cond["width_m"], W * INCH)].iloc[0]
        assert c["we_m"] == pytest.approx(4.133 * np.std(g["endpoint_in"], ddof=1) * INCH, rel=1e-12)
        assert c["de_m"] == pytest.approx((D + g["endpoint_in"].mean()) * INCH, rel=1e-12)
    assert "effective" in analyse_fitts(cond).fits


def test_feasibility_reproduces_the_paper(puma):
    raw = load_dataset("fitts1954-1oz")
    cond = read_human(raw.select(["width_in", "amplitude_in", "mt_ms", "error_pct"]))
    table = feasibility(puma, cond).to_pandas()
    assert table["feasible_paper"].all() and table["feasible_strict"].all()
    assert (table["robot_ip_bits_per_s"] > table["human_ip_bits_per_s"]).all()
    assert (table["robot_error_m"] < 0.1 * table["width_m"]).all()
    np.testing.assert_allclose(table["human_ip_bits_per_s"], np.log2(2 * table["distance_m"] / table["width_m"])
                               / table["mt_s"])


def test_feasibility_names_binding_limit(puma):
    import dataclasses

    weak = puma.replace(joints=tuple(dataclasses.replace(j, velocity_limit=0.5) for j in puma.joints))
    cond = pd.DataFrame({"distance_m": [16 * INCH], "width_m": [0.25 * INCH], "mt_s": [0.4]})
    table = feasibility(weak, cond).to_pandas()
    assert table["verdict_paper"].iloc[0] == "cannot" and "velocity of j2" in table["binding_limit"].iloc[0]


def test_speed_band():
    from motorcap.compare.transfer import speed_band_for_tolerance

    lo, hi = speed_band_for_tolerance(-5.0, 2.0, 1.0)  # -5 + 2ρ² in [-1, 1]: ρ² in [2, 3]
    assert lo == pytest.approx(np.sqrt(2)) and hi == pytest.approx(np.sqrt(3))
    assert np.isnan(speed_band_for_tolerance(5.0, 2.0, 1.0)[0])


def test_max_speed_for_tolerance():
    assert max_speed_for_tolerance(1.0, 2.0, 9.0) == pytest.approx(2.0)  # 1 + 2ρ² = 9
    assert max_speed_for_tolerance(-1.0, 2.0, 3.0) == pytest.approx(np.sqrt(2.0))  # -1 + 2ρ² = 3
    assert max_speed_for_tolerance(1.0, -2.0, 3.0) == pytest.approx(np.sqrt(2.0))  # 1 - 2ρ² = -3
    assert np.isnan(max_speed_for_tolerance(5.0, 2.0, 3.0))
    assert np.isinf(max_speed_for_tolerance(1.0, 0.0, 3.0))


def test_robot_fitts_law(puma):
    task = reaching_task(puma, puma.configuration("qg"))
    table = robot_fitts(puma, task, [0.25 * INCH, 2 * INCH])
    assert (table["t_min_s"] > 0).all() and np.isfinite(table["t_min_s"]).all()
    # errors are tiny, so torque limits bind; longer distances take longer
    assert table["binding"].str.contains("torque").all()
    t = table.groupby("distance_m")["t_min_s"].first().to_numpy()
    assert np.all(np.diff(t) > 0)
    # 1 µm: the intercept (~30 µm) exceeds it; the error crosses zero only far beyond the torque limit
    tiny = robot_fitts(puma, task, [1e-6], convention="strict")
    assert np.isinf(tiny["t_min_s"]).all()
    assert tiny["binding"].str.startswith("within tolerance only faster than").all()


def test_ranking(puma):
    q = puma.configuration("qg")
    task = reaching_task(puma, q, [2 * INCH])
    ctrl = default_controller(puma, q)
    entries = [RankEntry(f"d{d}", puma, puma.with_mass_error(d), ctrl, q, task.theta_diff[0])
               for d in (-0.01, -0.002, -0.006)]
    table = rank_robots(entries).to_pandas()
    assert table["label"].tolist() == ["d-0.002", "d-0.006", "d-0.01"]
    assert table["pIp_per_m_s2"].iloc[0] == pytest.approx(5 * table["pIp_per_m_s2"].iloc[2])


def test_cli_fitts_feasibility_compare(capsys):
    assert main(["fitts", "--dataset", "fitts1954-1oz", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["regressions"]) == {"fitts", "shannon", "effective"}
    assert main(["feasibility", "puma560", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["all_feasible_paper"] is True and len(out["conditions"]) == 16
    assert main(["compare", "puma560", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["ranking"]) == 3


BAD = {
    "missing": ("width_in,mt_ms\n1,300\n", "missing column distance_m"),
    "w_zero": ("distance_in,width_in,mt_ms\n4,0,300\n8,1,400\n", "width must be > 0"),
    "d_neg": ("distance_in,width_in,mt_ms\n-4,1,300\n8,1,400\n", "distance must be > 0"),
    "mt_zero": ("distance_in,width_in,mt_ms\n4,1,0\n8,1,400\n", "movement time must be > 0"),
    "one_id": ("distance_in,width_in,mt_ms\n4,1,300\n4,1,310\n", "fewer than two distinct"),
    "mixed": ("distance_in,distance_m,width_in,mt_ms\n4,0.1,1,300\n", "mixed units"),
    "mixed_mt": ("distance_in,width_in,mt_ms,mt_s\n4,1,300,0.3\n", "mixed units"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_human_csv(case, tmp_path, capsys):
    text, expected = BAD[case]
    file_error(capsys, tmp_path, "h.csv", text, ["fitts", "{file}"], expected)


def test_unknown_dataset(capsys):
    assert main(["fitts", "--dataset", "fitts2000"]) == 2
    assert "valid: fitts1954-1oz" in capsys.readouterr().err
    with pytest.raises(motorcap.UnknownNameError):
        load_dataset("x")


def test_feasibility_closed_loop_mode(puma):
    raw = load_dataset("fitts1954-1oz")
    cond = read_human(raw.select(["width_in", "amplitude_in", "mt_ms", "error_pct"])).take(np.arange(4))
    qs = feasibility(puma, cond)
    cl = feasibility(puma, cond, mode="closed-loop")
    assert cl["feasible_paper"].all()
    # the servo lags at these speeds: the errors differ from quasi-static, but are the same order
    ratio = cl["robot_error_m"] / qs["robot_error_m"]
    assert ((ratio > 0.5) & (ratio < 1.5)).all() and not np.allclose(ratio, 1.0, rtol=1e-6)
    with pytest.raises(motorcap.InvalidParameterError, match="mode"):
        feasibility(puma, cond, mode="hardware")


@pytest.mark.parametrize("header", ["width_in,amplitude_in,mt_ms,error_pct", "distance_in,width_in,mt_ms,endpoint_in"])
def test_a_human_file_without_rows_is_one_line(header, tmp_path, capsys):
    from motorcap.cli import main

    path = tmp_path / "h.csv"
    path.write_text(header + "\n")
    assert main(["fitts", str(path)]) == 2
    err = capsys.readouterr().err
    assert "no rows" in err and len(err.strip().splitlines()) == 1
