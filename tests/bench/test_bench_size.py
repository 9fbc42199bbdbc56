"""bench size: every method's GSD per system size, wall time per run, a finite d50 slope."""

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from granuflow.bench.planted import STANDARD_BEDS
from granuflow.bench.size import COLUMNS, METHODS, run_benchmark, scaled, slope, verdict
from granuflow.cli import _register, cli


def test_tiny_grid_has_every_column_a_wall_time_and_a_finite_slope(tmp_path):
    text = run_benchmark((2000, 4000), (0,), out=tmp_path / "t.md", csv=tmp_path / "runs.csv")
    assert (tmp_path / "t.md").read_text() == text
    with open(tmp_path / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 2 * len(METHODS)
    assert {r["method"] for r in rows} == {m[0] for m in METHODS}
    for r in rows:
        assert float(r["wall_s"]) > 0 and 0 < float(r["largest_fraction"]) <= 1
        assert float(r["d10_mm"]) <= float(r["d50_mm"]) <= float(r["d90_mm"])
    for label, _, _ in METHODS:
        mine = [r for r in rows if r["method"] == label]
        b, _ = slope([float(r["particles"]) for r in mine], [float(r["d50_mm"]) for r in mine])
        assert np.isfinite(b)
        assert f"### {label}" in text
    assert text.count("d ln d50 / d ln N") == len(METHODS)


def test_slope_of_a_power_law_and_the_verdicts():
    n = np.repeat([1e4, 1e5, 1e6], 2)
    b, se = slope(n, 3.0 * n ** 0.25)
    assert b == pytest.approx(0.25) and se == pytest.approx(0.0, abs=1e-12)
    assert verdict(0.01, 0.02).startswith("size-independent") and verdict(0.2, 0.02).startswith("grows")
    assert verdict(0.2, float("nan")).startswith("undetermined")


def test_scaled_bed_keeps_clusters_per_area():
    s = STANDARD_BEDS["seeds-0.30"]
    big = scaled(s, 2)
    assert big.n_clusters == 4 * s.n_clusters and big.box_side == pytest.approx(2 * s.box_side)
    assert big.name == "seeds-0.30-x4" and scaled(s, 1) is s


def test_cli_refuses_a_bad_size_list():
    _register()
    result = CliRunner().invoke(cli, ["bench", "size", "--particles", "2000,x"])
    assert result.exit_code != 0 and "comma-separated numbers" in result.output
