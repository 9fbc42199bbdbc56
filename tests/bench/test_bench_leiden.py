"""bench leiden: one row per iteration count; the reference row's error is its own seed-to-seed noise."""

import re

import pytest
from click.testing import CliRunner

from granuflow.bench.leiden import run_benchmark
from granuflow.cli import _register, cli


def rows(text):
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if re.match(r"\| -?\d+ \|", line)]


def test_table_has_a_row_per_count_and_the_reference_error_is_its_noise(tmp_path):
    text = run_benchmark((1, 2), n_seeds=2, particles=3000, out=tmp_path / "t.md")
    assert (tmp_path / "t.md").read_text() == text
    table = rows(text)
    assert [r[0] for r in table] == ["1", "2"]
    ref = table[-1]
    assert ref[4] == ref[7] and ref[5] == ref[8]  # KS / W1 vs ref == seed-to-seed at the reference
    for r in table:
        assert 0.0 <= float(r[4]) <= 1.0 and 0.0 < float(r[2].split()[0]) < 1.0  # KS, Q


def test_cli_refuses_one_seed_and_bad_counts():
    _register()
    result = CliRunner().invoke(cli, ["bench", "leiden", "--particles", "1000", "--seeds", "1"])
    assert result.exit_code != 0 and "noise floor needs two seeds" in result.output
    result = CliRunner().invoke(cli, ["bench", "leiden", "--particles", "1000", "--iterations", "1,x"])
    assert result.exit_code != 0 and "'1,x' is not a comma-separated list" in result.output


def test_bad_iteration_count_is_refused_before_running():
    with pytest.raises(Exception, match="Leiden iterations '0' not allowed"):
        run_benchmark((0, 2), n_seeds=2, particles=1000)
