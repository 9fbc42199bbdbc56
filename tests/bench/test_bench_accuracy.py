"""Accuracy benchmark: one choice at a time against the reference and its scatter (real engine, tiny)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SMOKE, SMOKE_FILL, SMOKE_LIQUID

from granuflow.bench.accuracy import Variant, apply, needs_own_fill, run_benchmark, table_markdown
from granuflow.config import load
from granuflow.errors import ConfigError
from granuflow.io.tables import read_csv


def test_variants_parse_validate_and_know_their_fill():
    v = Variant.parse("liquid.max_separation_ratio=1.5; drum.rotation=moving_mesh")
    assert v.overrides == {"liquid.max_separation_ratio": 1.5, "drum.rotation": "moving_mesh"}
    assert not needs_own_fill(v.overrides)
    assert needs_own_fill({"drum.thickness": 0.01})
    with pytest.raises(ConfigError, match="key=value"):
        Variant.parse("liquid.max_separation_ratio")
    study = load(SMOKE)
    with pytest.raises(ConfigError, match="not a config key"):
        apply(study, {"liquid.no_such_key": 1}, None)
    with pytest.raises(ConfigError, match="liquid.max_separation_ratio"):
        apply(study, {"liquid.max_separation_ratio": -3}, None)  # the schema's range, named
    assert apply(study, {"seed": 8}, 0.02)["drum"]["revolutions"] == 0.02


def test_accuracy_bench_compares_every_method_with_reference_and_scatter(tmp_path):
    variants = [Variant.parse("liquid.max_separation_ratio=1.5"), Variant.parse("drum.thickness=0.006")]
    res = run_benchmark(SMOKE, SMOKE_FILL, SMOKE_LIQUID, variants, tmp_path / "w", tmp_path / "t.csv",
                        revolutions=0.02)
    t = read_csv(tmp_path / "t.csv")
    labels = ["reference", "scatter (np)", "liquid.max_separation_ratio=1.5", "drum.thickness=0.006"]
    assert sorted(set(t["variant"])) == sorted(labels)
    assert set(t["method"]) == {"component zeta 0.6", "leiden gamma 1", "cpm 0.01"}
    assert np.all(t["wall_s"] > 0) and np.all(t["rate"] > 0)
    assert (tmp_path / "w" / "fill_v1").is_dir() and not (tmp_path / "w" / "fill_v0").exists()
    runs = res["runs"]
    # a thicker slab is a bigger bed; a longer bridge cut-off keeps more bridges
    assert runs["drum.thickness=0.006"]["particles"] > runs["reference"]["particles"]
    assert runs["liquid.max_separation_ratio=1.5"]["bridges"] > runs["reference"]["bridges"]
    assert np.all(np.isfinite(t["w1_log"][t["variant"] != "reference"]))
    assert "| variant |" in table_markdown(res)


TABLE = """intro

| variant | np | wall_s | rate | bridges | method | d10_mm | d50_mm | d90_mm | wrapping | singlets | ks | w1_log | w1_over_scatter |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
| reference | 1 | 100.0 | 1e6 | 10 | leiden gamma 1 | 0.5 | 6 | 8 | 0.8 | 0.2 |  |  |  |
| scatter (seed) | 1 | 90.0 | 1e6 | 10 | leiden gamma 1 | 0.5 | 6 | 8 | 0.8 | 0.2 | 0.1 | 0.03 |  |
| seed=7 | 1 | 95.0 | 1e6 | 10 | leiden gamma 1 | 0.5 | 6 | 8 | 0.8 | 0.2 | 0.1 | 0.04 | 1.3 |
| liquid.max_separation_ratio=1.5 | 1 | 170.0 | 1e6 | 15 | leiden gamma 1 | 0.5 | 6 | 9 | 0.8 | 0.1 | 0.2 | 0.2 | 6.7 |

| method | other table |
|---|---|
"""


def test_accuracy_tables_pool_their_seed_pairs_into_one_scatter_and_a_figure(tmp_path):
    from granuflow.bench.accuracy import plot_cost_vs_change, pooled_scatter, read_table

    a, b = tmp_path / "a.md", tmp_path / "b.md"
    a.write_text(TABLE)
    b.write_text(TABLE.replace("| seed=7 |", "| seed=8 |").replace("| 0.04 | 1.3 |", "| 0.05 | 1.7 |"))
    rows = read_table(a)
    assert len(rows) == 4 and rows[3]["w1_log"] == 0.2 and rows[0]["ks"] is None
    # seed+1 (in both tables) once, seed=7, seed=8: rms of 0.03, 0.04, 0.05
    assert pooled_scatter([read_table(a), read_table(b)]) == {"leiden gamma 1": pytest.approx(np.sqrt(0.0050 / 3))}
    assert plot_cost_vs_change([a, b], tmp_path / "f.png").stat().st_size > 5000
    (tmp_path / "c.md").write_text("no table here\n")
    with pytest.raises(ConfigError, match="no `granuflow bench accuracy` table"):
        read_table(tmp_path / "c.md")
