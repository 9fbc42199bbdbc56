"""Timestep benchmark: a stable reference with its scatter, and a blow-up the runner catches."""

from __future__ import annotations

from conftest import SMOKE, SMOKE_FILL, SMOKE_LIQUID

from granuflow.bench.timestep import run_benchmark
from granuflow.io.tables import read_csv


def test_timestep_bench_finds_the_unstable_step(tmp_path):
    text = run_benchmark(SMOKE, SMOKE_FILL, SMOKE_LIQUID, [2.5, 0.16], tmp_path / "w", tmp_path / "t.csv")
    t = read_csv(tmp_path / "t.csv")
    assert list(t["status"]) == ["ok", "ok", "unstable"]
    assert list(t["fraction"]) == ["0.16", "0.16 (np 2)", "2.5"]
    assert "ERROR" in t["why"][2]
    assert t["ks"][1] < 0.5  # another decomposition: scatter, not a different bed
    assert "| dt / T_R |" in text
