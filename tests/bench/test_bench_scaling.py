"""Scaling benchmark: rates from LIGGGHTS's loop time, the fitted model, the study projection (real engine)."""

from __future__ import annotations

import pytest
from conftest import SMOKE

from granuflow.bench.scaling import fit, rate, run_benchmark, table_markdown
from granuflow.io.tables import read_csv


def test_fit_recovers_a_power_law_and_the_rank_efficiency():
    rows = [{"fill": f, "particles": n, "np": 1, "rate": 2e6 * (n / 1e4) ** -0.1} for f, n in ((1, 1e4), (2, 4e4))]
    rows += [{"fill": 1, "particles": 1e4, "np": 2, "rate": 2 * 0.8 * 2e6}]
    m = fit(rows)
    assert m["a"] == pytest.approx(-0.1) and m["efficiency"] == {1: pytest.approx(1.0), 2: pytest.approx(0.8)}
    assert rate(m, 1e4, 2) == pytest.approx(3.2e6)


def test_scaling_bench_on_the_smoke_bed(tmp_path):
    res = run_benchmark(SMOKE, [0.1], [1], 300, tmp_path / "w", tmp_path / "s.csv")
    t = read_csv(tmp_path / "s.csv")
    assert list(t["steps"]) == [300] and t["rate"][0] > 0 and t["particles"][0] > 100
    assert res["projection"][1]["total_hours"] > 0
    assert "particle-steps/s" in table_markdown(res)
