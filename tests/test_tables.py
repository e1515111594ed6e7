"""motorcap.tables.Table against pandas, the reference it stands in for: the CSV text it writes
is pandas' to the byte, the files it reads come out as pandas reads them, and its groups are
``groupby``'s."""

from __future__ import annotations

import pickle

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorcap import tables
from motorcap.compare.ranking import _min_rank
from motorcap.exceptions import TableError
from motorcap.tables import Table, numbers, read_table


def mixed() -> Table:
    return Table({"trial": np.arange(5), "robot": np.array(["puma", "a,b", 'say "hi"', None, "two\nlines"],
                                                           dtype=object),
                  "x": [0.1, np.nan, -0.0, 1e-300, np.inf], "y": [1 / 3, 2e16, -np.inf, 5e-324, 123456789.125],
                  "ok": [True, False, True, True, False], "mass_error": -0.01})


@pytest.mark.parametrize("float_format", [None, "%.17g", "%.3e"])
def test_csv_text_is_pandas_to_the_byte(float_format):
    t = mixed()
    ours = t.to_csv(float_format=float_format)
    theirs = t.to_pandas().to_csv(index=False, float_format=float_format, lineterminator="\n")
    assert ours == theirs
    assert ours.splitlines()[0] == "trial,robot,x,y,ok,mass_error"


FILES = {
    "plain": "a,b,c\n1,2.5,x\n3,4,y\n",
    "comments and blank lines": "# a header comment\n\na,b\n1,2 # trailing note\n\n3,4\n# end\n",
    "missing cells": "a,b,c,d\n1,,x,True\n2,NA,,False\n3,nan,N/A,True\n",
    "short rows are padded": "a,b,c\n1,2\n3,4,5\n",
    "quoted": 'name,v\n"a, b",1\n"say ""hi""",2\n"two\nlines",3\n"trial #3",4 # a note\n',
    "numbers": "i,f,e,s\n-1,1e-3,+2,inf\n7,.5,3.,-inf\n",
    "integer with a gap": "i\n1\n\n2\n",
    "booleans": "b,c\nTrue,true\nFALSE,false\n",
    "header only": "a,b\n",
    "bom": "\ufeffa,b\n1,2\n",
    "all missing": "a,b\n,1\n,2\n",
    "spaces": "a,b\n 1 , x \n2,y\n",
}


def _same_as_pandas(path):
    ours = read_table(path)
    theirs = pd.read_csv(path, comment="#")
    assert ours.columns == tuple(theirs.columns)
    assert len(ours) == len(theirs)
    for name in ours.columns:
        a, b = ours[name], theirs[name].to_numpy()
        if b.dtype.kind == "f":
            assert a.dtype.kind == "f", name
            np.testing.assert_array_max_ulp(a, b, maxulp=1)  # pandas' own strtod may round the last bit
        elif b.dtype.kind in "iub":
            assert a.dtype == b.dtype, name
            assert a.tolist() == b.tolist()
        else:  # text: pandas holds NaN where we hold None
            assert a.dtype == object, name
            assert [None if x != x else x for x in b.tolist()] == a.tolist()


@pytest.mark.parametrize("case", sorted(FILES))
def test_reads_files_as_pandas_does(case, tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(FILES[case], encoding="utf-8")
    _same_as_pandas(path)


@pytest.mark.parametrize("case", sorted(FILES))
def test_large_files_read_through_pandas_give_the_same_table(case, tmp_path, monkeypatch):
    path = tmp_path / "t.csv"
    path.write_text(FILES[case], encoding="utf-8")
    small = read_table(path)
    monkeypatch.setattr(tables, "OWN_READER_BYTES", 0)
    large = read_table(path)
    assert small.columns == large.columns
    for name in small.columns:
        assert small[name].dtype.kind == large[name].dtype.kind, name
        assert pd.Series(small[name]).equals(pd.Series(large[name])) or np.allclose(
            small[name].astype(float), large[name].astype(float), equal_nan=True, rtol=1e-15)


BAD = {
    "empty": ("", "empty file"),
    "only comments": ("# nothing\n\n", "empty file"),
    "repeated column": ("a,b,a\n1,2,3\n", "column 'a' appears more than once"),
    "long row": ("a,b\n1,2\n3,4,5\n", "row 2 has 3 fields, the header 2"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_are_one_clear_error(case, tmp_path):
    text, expected = BAD[case]
    path = tmp_path / "t.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TableError, match=expected):
        read_table(path)


def test_not_utf8_and_not_a_file(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"a,b\n1,\xff\n")
    with pytest.raises(TableError, match="not a readable CSV"):
        read_table(path)
    with pytest.raises(TableError, match="file not found"):
        read_table(tmp_path / "none.csv")
    with pytest.raises(TableError, match="is a directory"):
        read_table(tmp_path)


def test_too_many_rows_is_refused(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("a\n" + "1\n" * 50)
    with pytest.raises(TableError, match="more than the 10 this table may hold"):
        read_table(path, max_rows=10)


cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                  st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\r\x00#"),
                          max_size=6))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True), st.integers(-10**9, 10**9), st.booleans(),
                          st.one_of(st.none(), st.text(alphabet="ab ,\"'\n;xyz", min_size=1, max_size=5))),
                min_size=1, max_size=12))
def test_written_tables_read_back_as_pandas_reads_them(tmp_path_factory, rows):
    f, i, b, s = (list(c) for c in zip(*rows, strict=True))
    t = Table({"f": f, "i": i, "b": b, "s": np.array(s, dtype=object)})
    text = t.to_csv(float_format="%.17g")
    assert text == t.to_pandas().to_csv(index=False, float_format="%.17g", lineterminator="\n")
    path = tmp_path_factory.mktemp("t") / "t.csv"
    path.write_text(text, encoding="utf-8")
    _same_as_pandas(path)
    back = read_table(path)
    np.testing.assert_array_equal(back["f"], np.asarray(f, dtype=float))  # %.17g round-trips every float


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0.1, 0.2, np.nan, -1.0]), st.sampled_from(["b", "a", None]),
                          st.integers(0, 2)), min_size=1, max_size=20))
def test_groups_are_pandas_groupby(rows):
    x, s, k = (list(c) for c in zip(*rows, strict=True))
    t = Table({"x": x, "s": np.array(s, dtype=object), "k": k})
    ours = [(key, index.tolist()) for key, index in t.groups(["s", "x", "k"])]
    frame = t.to_pandas()
    theirs = [(key, g.index.tolist()) for key, g in frame.groupby(["s", "x", "k"], sort=True, dropna=False)]
    assert [index for _, index in ours] == [index for _, index in theirs]
    for (a, _), (b, _) in zip(ours, theirs, strict=True):
        assert all((p is None and q != q) or (p != p and q != q) or p == q for p, q in zip(a, b, strict=True))


def test_numbers_are_to_numeric_coerce():
    raw = np.array(["1", " 2.5 ", "x", None, "inf", "1_000", "", "-3e2", "nan"], dtype=object)
    np.testing.assert_array_equal(numbers(raw), pd.to_numeric(pd.Series(raw), errors="coerce").to_numpy(float))


def test_min_rank_is_pandas_rank_min():
    x = np.array([3.0, 1.0, 3.0, -np.inf, 2.0, 1.0])
    np.testing.assert_array_equal(_min_rank(x), pd.Series(x).rank(method="min").astype(int).to_numpy())


def test_a_table_is_an_immutable_value():
    t = mixed()
    with pytest.raises(ValueError):
        t["x"][0] = 2.0
    with pytest.raises(AttributeError):
        t.data = {}  # type: ignore[misc]
    u = t.with_columns({"x": np.zeros(5), "z": "new"})
    assert np.isnan(t["x"][1]) and u["x"][1] == 0.0 and u.columns == (*t.columns, "z")
    assert t.take([4, 0]).records()[1]["robot"] == "puma"
    assert Table.concat([t, t])["trial"].tolist() == [0, 1, 2, 3, 4] * 2
    back = pickle.loads(pickle.dumps(t))
    assert back.to_csv() == t.to_csv()
    with pytest.raises(ValueError, match="different lengths"):
        Table({"a": [1, 2], "b": [1, 2, 3]})
    with pytest.raises(ValueError, match="1-D"):
        Table({"a": np.zeros((2, 2))})


@settings(max_examples=150, deadline=None)
@given(st.lists(st.sampled_from([*'ab1.5e-,"#\n\r \t\x00é;', "nan", "True", "1e999"]), max_size=40).map("".join))
def test_any_text_reads_as_a_table_or_one_table_error(tmp_path_factory, text):
    """Hostile text (quotes left open, NUL bytes, lone carriage returns, comments inside quotes)
    gives a table of the header's width or a TableError, nothing else."""
    path = tmp_path_factory.mktemp("t") / "t.csv"
    path.write_text(text, encoding="utf-8")
    try:
        table = read_table(path)
    except TableError as exc:
        assert "\n" not in str(exc).strip()
        return
    assert table.columns and all(len(table[c]) == len(table) for c in table.columns)
    table.to_csv()  # and it writes back
