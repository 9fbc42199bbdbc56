"""Entry points: scripts/sweep.sh passes Snakemake flags on without a config, and the CLI
options that used to do something other than they say (`run --np 0`, `bench timestep`'s
extra reference run)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from granuflow.cli import main

ROOT = Path(__file__).resolve().parents[1]


def sweep(*args):
    return subprocess.run(["bash", "scripts/sweep.sh", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


def test_sweep_with_only_snakemake_flags_uses_the_smoke_config():
    res = sweep("-n")  # was: granuflow check -n -> "No such option '-n'"
    assert res.returncode == 0, res.stderr[-2000:]
    assert "config/smoke.yaml: ok" in res.stdout
    log = res.stdout + res.stderr
    assert "config/smoke.yaml" in log.split("Config file(s):", 1)[1].splitlines()[0]
    assert "Nothing to be done" in log or "This was a dry-run" in log


def test_sweep_with_a_config_then_flags():
    res = sweep("config/smoke.yaml", "-n", "--forceall")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "config/smoke.yaml: ok" in res.stdout
    assert "This was a dry-run" in res.stdout + res.stderr


def test_sweep_with_a_missing_config_fails():
    res = sweep("config/nonexistent.yaml", "-n")
    assert res.returncode != 0 and "config/nonexistent.yaml: cannot read config" in res.stderr


@pytest.mark.parametrize("np_", ["0", "-1"])
def test_run_rejects_fewer_than_one_rank(tmp_path, capsys, np_):
    # was: silently one rank (np 0 is falsy, so the config's engine.np was used)
    assert main(["run", str(tmp_path), "--np", np_]) == 2
    err = capsys.readouterr().err
    assert "Invalid value for '--np'" in err and ">=1" in err.replace(" ", "")


def test_bench_timestep_help_says_it_runs_an_extra_reference(capsys):
    assert main(["bench", "timestep", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "once more on 2 ranks (1 rank if --np is not 1)" in text
