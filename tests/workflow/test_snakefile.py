"""The Snakemake workflow: lint, and what re-runs what (the hash of the keys each scene reads)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, SMOKE

SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile")]
pytestmark = pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")


def snakemake(workdir: Path, config: Path, *args: str) -> str:
    res = subprocess.run([*SNAKEMAKE, "--directory", str(workdir), "--configfile", str(config), "--cores", "1",
                          *args], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout + res.stderr


def test_lint_finds_nothing_but_the_software_definition(tmp_path):
    res = subprocess.run([*SNAKEMAKE, "--lint", "--configfile", str(SMOKE)], capture_output=True, text=True,
                         cwd=tmp_path)
    out = res.stdout + res.stderr
    lints = {line.strip() for line in out.splitlines() if line.strip().startswith("* ")}
    # LIGGGHTS has no conda package or container (Debian's, or a cluster's module): see the README
    assert lints == {"* Specify a conda environment or container for each rule.:"}


def test_reruns_follow_what_each_scene_reads(tmp_path):
    config = tmp_path / "a.yaml"
    shutil.copy(SMOKE, config)
    target = "results/smoke/fill/f0.1/run.complete.json"
    snakemake(tmp_path, config, target)
    assert (tmp_path / target).exists()
    moved = tmp_path / "elsewhere" / "b.yaml"
    moved.parent.mkdir()
    shutil.copy(config, moved)
    assert "Nothing to be done" in snakemake(tmp_path, moved, "-n", target)  # same content, other path
    faster = tmp_path / "rpm.yaml"
    faster.write_text(config.read_text().replace("rpm: 60", "rpm: 50"))
    assert "Nothing to be done" in snakemake(tmp_path, faster, "-n", target)  # the fill never turns the drum
    granulate = "results/smoke/granulate/f0.1_L0.12/run.complete.json"
    assert "run_granulate" in snakemake(tmp_path, faster, "-n", granulate)
    wider = tmp_path / "wider.yaml"
    wider.write_text(config.read_text().replace("diameter: 0.030", "diameter: 0.032"))
    assert "run_fill" in snakemake(tmp_path, wider, "-n", target)


def test_replicates_are_their_own_runs_from_their_own_fill(tmp_path):
    config = tmp_path / "rep.yaml"
    config.write_text(SMOKE.read_text().replace("  liquid_contents: [0.12", "  replicates: 2\n  liquid_contents: [0.12"))
    out = snakemake(tmp_path, config, "-n", "-p", "results/smoke/sieve/f0.1_L0.12_r1/gsd.csv")
    assert "results/smoke/fill/f0.1_r1/run.complete.json" in out
    assert "--scene granulate --fill 0.1 --replicate '_r1' --liquid 0.12 --from $(dirname results/smoke/fill/f0.1_r1/" in out
    assert "results/smoke/fill/f0.1/" not in out  # replicate 1 needs nothing of replicate 0
    everything = snakemake(tmp_path, config, "-n")
    assert "results/smoke/granules/final/cpm_0.01/f0.1_L0.12_r1/gsd.csv" in everything
    assert "results/smoke/granules/final/cpm_0.01/f0.1_L0.12/gsd.csv" in everything


def test_claims_target_sieves_and_settles_only_the_claim_points(tmp_path):
    config = tmp_path / "two_fills.yaml"
    config.write_text(SMOKE.read_text().replace("fill_levels: [0.1]", "fill_levels: [0.08, 0.1]"))
    out = snakemake(tmp_path, config, "-n", "-p", "claims")
    for method in ("sieve", "settle"):
        for point in ("f0.08_L0.12", "f0.1_L0.12", "f0.1_L0.3"):  # f at the lowest L, L at the highest f
            assert f"results/smoke/{method}/{point}/gsd.csv" in out
        assert f"results/smoke/{method}/f0.08_L0.3/gsd.csv" not in out
    assert "results/smoke/granules/final/leiden_1/f0.08_L0.3/gsd.csv" in out  # network methods everywhere
    assert "--out $(dirname results/smoke/claims/summary.csv)" in out
