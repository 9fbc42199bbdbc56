"""README stays true: the config table matches the schema; the quick start names the scripts."""

from __future__ import annotations

import re
import subprocess

from conftest import ROOT

from granuflow.config.schema_doc import markdown


def test_readme_config_table_matches_schema():
    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- config-keys:start -->\n")[1].split("<!-- config-keys:end -->")[0]
    assert block == markdown(), "regenerate with: python -m granuflow.config.schema_doc"


def test_quick_start_has_two_commands_that_exist():
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start")[1].split("##")[0]
    cmds = re.findall(r"^bash (scripts/\S+)", quick, flags=re.M)
    assert cmds == ["scripts/sweep.sh", "scripts/test.sh"]
    assert all((ROOT / c).exists() for c in cmds)
    assert "scripts/test.sh" in (ROOT / ".ci" / "run").read_text()


def test_snakemake_plans_the_smoke_sweep():
    res = subprocess.run(["snakemake", "-n", "--configfile", "config/smoke.yaml", "--forceall"], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    for rule in ("run_fill", "run_granulate", "detect_granules", "granules_over_time", "run_sieve", "run_settle"):
        assert rule in res.stdout
