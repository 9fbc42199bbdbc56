"""Sweep comparison: collects the Snakefile's result layout, compares against sieving, plots."""

from __future__ import annotations

import numpy as np
import pytest

from granuflow.analysis.gsd import GSD, gsd_rows
from granuflow.errors import GranuflowError
from granuflow.io.tables import read_csv, write_csv
from granuflow.report import comparison


def _write(path, sizes, cum, method, param):
    write_csv(path, gsd_rows(GSD(np.array(sizes, float), np.array(cum, float)), method, param, 0.5))


def test_report_of_a_results_tree(tmp_path):
    res = tmp_path / "results"
    for f, q in [(0.04, 0.12), (0.04, 0.3)]:
        pt = f"f{f:g}_L{q:g}"
        _write(res / f"sieve/{pt}/gsd.csv", [0, 1, 2, 4], [0.1, 0.3, 0.8, 1.0], "sieve", "inertial_force")
        for frame in ("final", "start"):
            _write(res / f"granules/{frame}/leiden_1/{pt}/gsd.csv", [0.5, 1.5, 3.0], [0.1, 0.5, 1.0], "leiden", "gamma=1")
            _write(res / f"granules/{frame}/component_0.6/{pt}/gsd.csv", [0.5, 9.0], [0.2, 1.0], "component", "zeta=0.6")
    from granuflow.io.tables import write_csv

    write_csv(res / "granules/final/leiden_1/f0.04_L0.12/granules.csv",
              {"granule": np.array([0, 1]), "mass": np.array([3.0, 1.0]), "spans_period": np.array([1, 0])})
    table, figs = comparison.report(res, tmp_path / "out")
    t = read_csv(table)
    assert len(t["method"]) == 2 * (1 + 2 * 2)
    row = (t["method"] == "component") & (t["frame"] == "final") & (t["liquid"] == 0.12)
    assert t["d50_mm"][row][0] == 9.0
    # component puts 80 % in one 9 mm granule; the sieve passes everything at 4 mm
    assert t["ks_vs_sieve"][row][0] == pytest.approx(0.8)
    assert np.isnan(t["ks_vs_sieve"][t["method"] == "sieve"]).all()
    leiden = (t["method"] == "leiden") & (t["frame"] == "final") & (t["liquid"] == 0.12)
    assert t["spanning_mass_fraction"][leiden][0] == 0.75
    names = {p.name for p in figs}
    assert {"methods_f0.04_L0.12.png", "leiden_1_liquid_f0.04.png", "control_leiden_1_f0.04_L0.3.png"} <= names
    assert all(p.stat().st_size > 5000 for p in figs)


def test_empty_tree_is_an_error(tmp_path):
    with pytest.raises(GranuflowError, match="no gsd.csv under"):
        comparison.collect(tmp_path)
