"""gsd.csv files that are empty, of another kind, truncated or with a broken record: `granuflow
compare` and `granuflow report` give one-line errors naming the file (and line or column)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from granuflow.analysis.gsd import GSD, read_gsd_csv, write_gsd
from granuflow.cli import main
from granuflow.errors import GranuflowError, TableError
from granuflow.io.tables import read_csv, write_csv

SERIES = [0.0, 1.0, 2.0, 4.0]


def gsd_file(path, method="leiden", param="gamma=1", fill=0.1, liquid=0.12):
    record = {"frame": "final", "point": {"fill": fill, "liquid": liquid}, "sieve_series_mm": SERIES, "run": "r"}
    return write_gsd(path, GSD(np.array([0.5, 1.5, 3.0]), np.array([0.1, 0.5, 1.0])), method, param, 0.5, record)


def one_line_error(capsys, argv) -> str:
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc != 0, err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    return err.strip()


# ---------------------------------------------------------------- read_csv
def test_read_csv_names_file_line_and_column(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("")
    with pytest.raises(TableError, match=re.escape(f"{path}: empty file; expected a header line")):
        read_csv(path)
    path.write_text("a,b\n1,2\n3\n4,5\n")
    with pytest.raises(TableError, match=re.escape(f"{path}, line 3: 1 value(s), the header (line 1) names 2")):
        read_csv(path)
    path.write_text("a,a\n1,2\n")
    with pytest.raises(TableError, match=re.escape(f"{path}, line 1: column 'a' appears twice")):
        read_csv(path)
    with pytest.raises(TableError, match=re.escape(f"{tmp_path / 'missing.csv'}: cannot read (")):
        read_csv(tmp_path / "missing.csv")
    path.write_bytes(b"a,b\n\xff\xfe,1\n")
    with pytest.raises(TableError, match=re.escape(f"{path}: not a text CSV")):
        read_csv(path)
    # what stays as it was: numeric columns are floats, others text, a header-only file has empty columns
    path.write_text("a,b\n1,x\n2.5,y\n")
    t = read_csv(path)
    assert t["a"].dtype == float and list(t["b"]) == ["x", "y"]
    path.write_text("a,b\n")
    assert {k: len(v) for k, v in read_csv(path).items()} == {"a": 0, "b": 0}


# ---------------------------------------------------------------- compare
def test_compare_with_empty_or_wrong_csv_is_a_one_line_error(tmp_path, capsys):
    good = gsd_file(tmp_path / "good" / "gsd.csv")
    bad = tmp_path / "bad.csv"
    cases = {
        "": f"{bad}: empty file; expected a header line",  # ValueError today
        "method,param,size_mm,s_over_df,cum_mass_fraction\n": f"{bad}: no rows; a gsd.csv holds one row per size",
        "id_i,id_j,gap\n1,2,0.1\n": f"{bad}: not a gsd.csv: no column method, param, size_mm, s_over_df, "
                                    "cum_mass_fraction (columns: id_i, id_j, gap)",  # KeyError today
        "method,param,size_mm,s_over_df,cum_mass_fraction\nleiden,gamma=1,0.5\n":
            f"{bad}, line 2: 3 value(s), the header (line 1) names 5",  # IndexError today
        "method,param,size_mm,s_over_df,cum_mass_fraction\nleiden,gamma=1,abc,1,1\n":
            f"{bad}, line 2, column size_mm: 'abc' is not a number",
        "method,param,size_mm,s_over_df,cum_mass_fraction\nleiden,gamma=1,1,2,0.5\nleiden,gamma=1,0.5,1,1\n":
            f"{bad}: leiden gamma=1: sizes are not ascending at line 3 (0.5 mm after 1 mm)",
    }
    for text, message in cases.items():
        bad.write_text(text)
        err = one_line_error(capsys, ["compare", good, bad])
        assert err == f"error: {message}", err
        err = one_line_error(capsys, ["compare", bad, good])
        assert err == f"error: {message}", err


def test_compare_rejects_more_picks_than_files(tmp_path, capsys):
    a, b = gsd_file(tmp_path / "a" / "gsd.csv"), gsd_file(tmp_path / "b" / "gsd.csv")
    # a usage error, as click reports every bad option (was: the third silently ignored)
    assert main(["compare", str(a), str(b), "--method", "leiden", "--method", "leiden", "--method", "x"]) == 2
    assert "Invalid value for --method: --method is given 3 times; at most once per file (2)" in capsys.readouterr().err
    assert main(["compare", str(a), str(b), "--method", "leiden"]) == 0


# ---------------------------------------------------------------- report
def test_report_on_a_truncated_gsd_csv_names_the_file(tmp_path, capsys):
    files = [gsd_file(tmp_path / "res" / f"p{k}" / "gsd.csv", liquid=q) for k, q in enumerate((0.12, 0.3))]
    text = files[1].read_text()
    files[1].write_text(text[: len(text) - 5])  # cut in the last row (IndexError today, file not named)
    err = one_line_error(capsys, ["report", tmp_path / "res", "--out", tmp_path / "out"])
    assert err == f"error: {files[1]}, line 4: 3 value(s), the header (line 1) names 5", err
    # cut at a line end: every row is whole, but the distribution no longer ends at 1
    files[1].write_text("".join(text.splitlines(keepends=True)[:-1]))
    err = one_line_error(capsys, ["report", tmp_path / "res", "--out", tmp_path / "out"])
    assert err == (f"error: {files[1]}: leiden gamma=1: cum_mass_fraction ends at 0.5, not 1 (line 3); "
                   "is the file truncated?"), err
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_report_on_a_broken_record_names_it(tmp_path, capsys):
    f = gsd_file(tmp_path / "res" / "gsd.csv")
    rec_path = f.with_suffix(".json")
    rec = json.loads(rec_path.read_text())
    rec["point"] = {"fill": 0.1}  # KeyError today
    rec_path.write_text(json.dumps(rec))
    err = one_line_error(capsys, ["report", tmp_path / "res", "--out", tmp_path / "out"])
    assert err == f"error: {rec_path}: point has no liquid; re-run the step that wrote it", err
    rec["point"] = {"fill": "a lot", "liquid": 0.1}
    rec_path.write_text(json.dumps(rec))
    err = one_line_error(capsys, ["report", tmp_path / "res", "--out", tmp_path / "out"])
    assert err == f"error: {rec_path}: point.fill = 'a lot' is not a number; re-run the step that wrote it", err
    rec_path.write_text("[1, 2]")
    err = one_line_error(capsys, ["report", tmp_path / "res", "--out", tmp_path / "out"])
    assert err == f"error: {rec_path}: not a record (a JSON object); re-run the step that wrote it", err


def test_read_gsd_csv_of_a_written_gsd_is_unchanged(tmp_path):
    f = gsd_file(tmp_path / "gsd.csv")
    label, gsd, d_f = read_gsd_csv(f)
    assert label == "leiden gamma=1" and d_f == pytest.approx(0.5)
    np.testing.assert_array_equal(gsd.cum_mass_fraction, [0.1, 0.5, 1.0])
    # the pan (size 0) row of a sieve GSD is kept
    write_csv(f, {"method": np.array(["sieve"] * 3), "param": np.array(["mm"] * 3), "size_mm": np.array([0.0, 1, 2]),
                  "s_over_df": np.array([0.0, 2, 4]), "cum_mass_fraction": np.array([0.0, 0.4, 1.0])})
    label, gsd, d_f = read_gsd_csv(f)
    assert label == "sieve mm" and d_f == 0.5 and len(gsd.size_mm) == 3
    with pytest.raises(GranuflowError, match="holds 0 GSDs"):
        read_gsd_csv(f, "leiden")
