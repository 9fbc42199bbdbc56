"""Outputs: PNG and VTK, and the CLI verbs end to end on small dumps (files, columns, provenance)."""

import json

import numpy as np
import pytest

from granuflow.analysis.gsd import GSD
from granuflow.cli import main
from granuflow.io.dump import write_dump
from granuflow.io.tables import read_csv
from granuflow.report.figures import plot_gsd, write_vtk
from granuflow.state import Box, ParticleState

RF = 2.5e-4
BOX = Box([0, 0, 0], [0.01, 0.01, 0.005], (False, False, True))
COLUMNS = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
           "omegax", "omegay", "omegaz", "f_surfaceLiquidContent[0]"]


def two_clusters_state():
    """Two wet chains of 5 fines (touching-ish, gap 10 um) far apart, plus one dry lone fine."""
    x = [[0.002 + k * (2 * RF + 1e-5), 0.002, 0.0025] for k in range(5)]
    x += [[0.007, 0.002 + k * (2 * RF + 1e-5), 0.0025] for k in range(5)]
    x += [[0.005, 0.008, 0.001]]
    n = len(x)
    r = np.full(n, RF)
    return ParticleState(id=np.arange(10, 10 + n), type=np.ones(n, int), radius=r, mass=2900 * 4 / 3 * np.pi * r**3,
                         x=np.array(x), v=np.zeros((n, 3)), omega=np.zeros((n, 3)),
                         liquid=np.r_[np.full(10, 0.1), 0.0], box=BOX)


def write_state(path, s):
    data = np.column_stack([s.id, s.type, s.radius, s.mass, s.x, s.v, s.omega, s.liquid])
    write_dump(path, "ATOMS", [(500, s.box, COLUMNS, data)], fmt="%.17g")


def test_plot_and_vtk(tmp_path):
    g = GSD(np.array([0.5, 1.0, 3.0]), np.array([0.2, 0.5, 1.0]))
    png = plot_gsd([("a", g), ("b", GSD(g.size_mm * 2, g.cum_mass_fraction))], tmp_path / "g.png", 0.5)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    import pyvista as pv  # VTK's own reader, as ParaView uses

    s = two_clusters_state()
    labels = np.r_[np.zeros(5, int), np.ones(5, int), 2]
    vtk = write_vtk(s, labels, tmp_path / "p.vtk")
    mesh = pv.read(vtk)
    assert mesh.n_points == len(s) and mesh.n_cells == len(s)  # one vertex cell per particle
    np.testing.assert_array_equal(mesh.point_data["granule"], labels)
    np.testing.assert_allclose(mesh.point_data["radius"], s.radius)


def test_cli_granules_bridges_compare(tmp_path, capsys):
    atoms = tmp_path / "atoms.dump"
    write_state(atoms, two_clusters_state())
    assert main(["bridges", str(atoms), "--out", str(tmp_path / "edges.csv")]) == 0
    edges = read_csv(tmp_path / "edges.csv")
    assert list(edges) == ["id_i", "id_j", "gap", "f_cap", "f_visc_n", "f_visc_t", "f_bridge"]
    assert len(edges["id_i"]) == 8 and np.all(edges["f_bridge"] > 0)
    prov = json.loads((tmp_path / "edges.csv.json").read_text())
    assert prov["inputs"]["atoms"]["sha256"] and prov["n_edges"] == 8

    for method in ("component", "leiden"):
        out = tmp_path / method
        assert main(["granules", str(atoms), "--method", method, "--zeta", "0", "--out", str(out), "--vtk"]) == 0
        labels = read_csv(out / "labels.csv")
        assert list(labels) == ["id", "granule"] and len(labels["id"]) == 11
        gran = read_csv(out / "granules.csv")
        assert list(gran)[:6] == ["granule", "n_particles", "n_seeds", "mass", "size_mm", "volume_diameter_mm"]
        np.testing.assert_array_equal(gran["n_particles"], [5, 5, 1])  # two chains and a dry singlet
        gsd = read_csv(out / "gsd.csv")
        assert list(gsd) == ["method", "param", "size_mm", "s_over_df", "cum_mass_fraction"]
        assert gsd["cum_mass_fraction"][-1] == 1.0 and np.all(np.diff(gsd["cum_mass_fraction"]) >= 0)
        assert (out / "gsd.png").exists() and (out / "granules.vtk").exists()
        summary = json.loads((out / "summary.json").read_text())
        assert summary["results"]["n_granules"] == 3 and summary["parameters"]["method"] == method
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "component" / "gsd.csv"), str(tmp_path / "leiden" / "gsd.csv"),
                 "--plot", str(tmp_path / "cmp.png")]) == 0
    text = capsys.readouterr().out
    assert "ks = 0\n" in text and "w1_log = 0\n" in text  # same granules by both methods here
    assert (tmp_path / "cmp.png").exists()


def test_cli_reports_bad_dump(tmp_path, capsys):
    atoms = tmp_path / "atoms.dump"
    write_state(atoms, two_clusters_state())
    atoms.write_text("".join(atoms.read_text().splitlines(keepends=True)[:-2]))
    assert main(["granules", str(atoms), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert f"error: {atoms}: frame 0 (step 500)" in err and "truncated: header announces 11 rows, found 9" in err


@pytest.mark.parametrize("n", [2000])
def test_bench_network_small(tmp_path, n):
    from granuflow.bench.network import run_benchmark

    table = run_benchmark(n, out=tmp_path / "bench.md")
    assert "whole analysis" in table and (tmp_path / "bench.md").read_text() == table
