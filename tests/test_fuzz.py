"""Fuzzing the readers and the numeric options: whatever the input, the CLI exits 0, or exits 2
with one line on stderr; never a traceback, never a file or a staging folder left behind."""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from motorcap.cli import main  # noqa: E402
from tests.conftest import DATA  # noqa: E402

pytestmark = pytest.mark.slow
FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10**30, max_value=10**30),
    st.sampled_from(["0", "-0", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "", " ", "1,", ",", "a", "1e9999",
                     "0x10", "1_000", "--", "-", "٣"]),
).map(str)
NUMBERS = st.lists(NUMBER, min_size=0, max_size=8).map(",".join)


def run(argv: list[str]) -> tuple[int, str]:
    """main(argv) in-process: (exit status, stderr); argparse's own exits are caught."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = int(exc.code or 0)
    return code, err.getvalue()


def check(argv: list[str], folder: Path, out: Path | None = None) -> None:
    code, err = run(argv)
    assert "Traceback" not in err and "unexpected" not in err, (argv, err)
    assert code in (0, 2), (argv, code, err)
    if code == 2:
        assert err.count("\n") == 1, (argv, err)
        if out is not None:
            assert not out.exists(), (argv, "output left behind")
    left = [p.name for p in folder.iterdir() if p.name.endswith((".part", ".lock"))]
    assert not left, (argv, left)


OPTIONS = [  # (argv prefix, option): the option gets the fuzzed value
    (["trials", "puma560", "--tmt", "0.5:1.0:0.5"], "--distances-in"),
    (["trials", "puma560", "--tmt", "0.5:1.0:0.5"], "--mass-errors"),
    (["trials", "puma560", "--tmt", "0.5:1.0:0.5"], "--direction"),
    (["trials", "puma560", "--tmt", "0.5:1.0:0.5"], "--q"),
    (["trials", "puma560", "--tmt", "0.5:1.0:0.5"], "--kp"),
    (["trials", "puma560"], "--tmt"),
    (["pip", "puma560", "--q", "qg"], "--qdot0"),
    (["pip", "puma560", "--qdot0=0.1,0.2,0.3,0,0.1,0"], "--mass-error"),
    (["feasibility", "puma560"], "--mass-error"),
]


@FUZZ
@given(which=st.integers(0, len(OPTIONS) - 1), value=NUMBERS, colon=st.booleans())
def test_numeric_options(which, value, colon):
    prefix, option = OPTIONS[which]
    if option == "--tmt" and colon:
        value = value.replace(",", ":")
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        out = folder / "t.csv"
        argv = [*prefix, f"{option}={value}"]
        if prefix[0] == "trials":
            argv += ["--out", str(out)]
        check(argv, folder, out)


URDF = (DATA / "planar2.urdf").read_text()
SLOTS = [m.span(1) for m in re.finditer(r'="([^"]*)"', URDF)]


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(0, len(SLOTS) - 1), st.one_of(NUMBER, st.text(max_size=12))),
                      min_size=1, max_size=4))
def test_urdf_reader(edits):
    text = URDF
    for slot, value in sorted(edits, key=lambda e: -SLOTS[e[0]][0]):  # from the end: spans stay valid
        a, b = SLOTS[slot]
        text = text[:a] + value.replace('"', "&quot;").replace("<", "&lt;").replace("&", "&amp;") + text[b:]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "arm.urdf"
        path.write_text(text)
        check(["info", str(path)], Path(d))
        check(["trials", str(path), "--tmt", "0.5:1.0:0.5", "--out", str(Path(d) / "t.csv")], Path(d),
              Path(d) / "t.csv")


DH = """[robot]
name = "fuzz"
[[joints]]
d_m = {0}
a_m = {1}
alpha_deg = {2}
mass_kg = {3}
com_m = [{4}, 0, 0]
inertia_kgm2 = [{5}, 0.01, 0.01, 0, 0, 0]
limits_deg = [{6}, 170]
[[joints]]
a_m = 0.4
mass_kg = 2
com_m = [0.2, 0, 0]
inertia_kgm2 = [0.01, 0.01, 0.01, 0, 0, 0]
"""


@FUZZ
@given(values=st.lists(st.one_of(NUMBER, st.just('"x"'), st.just("[1, 2]"), st.just("true")), min_size=7,
                       max_size=7))
def test_dh_reader(values):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "arm.toml"
        path.write_text(DH.format(*values))
        check(["info", str(path)], Path(d))


STUDY = """[study]
robot = "puma560"
distances_in = [{0}]
mass_errors = [{1}]
tmt_s = [{2}]
target = {3}
[closed_loop]
enabled = false
"""


@FUZZ
@given(a=NUMBERS, b=NUMBERS, c=NUMBERS, target=st.one_of(st.just('"qg"'), st.just('"nope"'), NUMBERS.map(
    lambda x: f"[{x}]")))
def test_study_reader(a, b, c, target):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "s.toml"
        path.write_text(STUDY.format(a, b, c, target))
        out = Path(d) / "report"
        check(["study", str(path), "--quick", "--out", str(out)], Path(d), out)


@FUZZ
@given(rows=st.lists(st.lists(NUMBER, min_size=5, max_size=5), min_size=0, max_size=6),
       header=st.sampled_from(["distance_m,rho_per_s,dx_m,dy_m,dz_m", "distance_in,t_mt_s,dx_mm,dy_mm,dz_mm",
                               "distance_m,mt_ms,dx_m,dy_in,dz_m", "a,b,c,d,e", "distance_m,t_mt_s,dx_m,dx_m,dz_m"]))
def test_csv_reader(rows, header):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "t.csv"
        path.write_text(header + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
        check(["fit", str(path)], Path(d))
        check(["fitts", str(path)], Path(d))
