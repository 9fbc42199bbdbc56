"""Analysis of users' own dumps: missing liquid or mass columns, d_f given in metres."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from granuflow.io.tables import read_csv


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "granuflow.cli.__main__", *map(str, args)],
                          capture_output=True, text=True)


def _strip_columns(src, dst, drop):
    lines = src.read_text().splitlines()
    head = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    names = lines[head].split()[2:]
    keep = [k for k, n in enumerate(names) if n not in drop]
    out = lines[:head] + ["ITEM: ATOMS " + " ".join(names[k] for k in keep)]
    out += [" ".join(row.split()[k] for k in keep) for row in lines[head + 1:]]
    dst.write_text("\n".join(out) + "\n")


def test_dump_without_liquid_is_refused(granulate_run, tmp_path):
    dry = tmp_path / "dry.atoms"
    _strip_columns(granulate_run / "post" / "final.atoms", dry, {"f_surfaceLiquidContent[0]"})
    res = _cli("granules", dry, "--method", "component", "--out", tmp_path / "g")
    assert res.returncode != 0
    assert "has no liquid column (f_surfaceLiquidContent[0]); without it no bridge can form" in res.stderr


def test_dump_without_mass_needs_density_and_fine_diameter_is_metres(granulate_run, tmp_path):
    nomass = tmp_path / "nomass.atoms"
    _strip_columns(granulate_run / "post" / "final.atoms", nomass, {"mass"})
    res = _cli("granules", nomass, "--method", "component", "--out", tmp_path / "a")
    assert res.returncode != 0 and "pass a density" in res.stderr
    ref = _cli("granules", granulate_run / "post" / "final.atoms", "--method", "component", "--no-plot",
               "--out", tmp_path / "ref")
    res = _cli("granules", nomass, "--method", "component", "--density", 2900, "--fine-diameter", 0.002,
               "--no-plot", "--out", tmp_path / "b")
    assert ref.returncode == 0 and res.returncode == 0, res.stderr
    a, b = read_csv(tmp_path / "ref" / "gsd.csv"), read_csv(tmp_path / "b" / "gsd.csv")
    assert np.allclose(a["size_mm"], b["size_mm"]) and np.allclose(a["cum_mass_fraction"], b["cum_mass_fraction"])
    # the smoke fines are 1 mm; with d_f = 2 mm given in metres s/d_f halves
    assert np.allclose(b["s_over_df"], a["s_over_df"] / 2)
