"""Sieve plates and pan: exact pitches, ISO wire widths, mesh quality, and LIGGGHTS accepts them."""

from __future__ import annotations

import math
import shutil

import meshio
import numpy as np
import pytest

from granuflow.config import section_defaults
from granuflow.engine import launch
from granuflow.errors import ConfigError, DeckError
from granuflow.geometry import quality
from granuflow.geometry import sieve as geom
from granuflow.geometry.drum import write_stl

#: The study's series and spacing, as the config schema's defaults give them.
STUDY_APERTURES = tuple(section_defaults("sieve")["apertures"])
SPACING = section_defaults("sieve")["spacing"]

T = 5e-3
needs_engine = pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")


@pytest.fixture(scope="module")
def study_stack():
    k = geom.cell_periods(STUDY_APERTURES, T, 0.4)
    ly = k * T
    lx = 5 * ly
    plates = geom.layout(STUDY_APERTURES, lx, ly, z_top=len(STUDY_APERTURES) * SPACING, spacing=SPACING)
    return lx, ly, plates


def test_iso_table_values_are_returned_at_table_apertures():
    for a_mm, w_mm in geom.ISO3310_WIRE_MM.items():
        assert geom.nominal_wire(a_mm * 1e-3) == pytest.approx(w_mm * 1e-3, rel=1e-12)
    # between entries: monotone
    assert 0.56e-3 < geom.nominal_wire(1.2e-3) < 0.71e-3


def test_study_series_fits_whole_pitches_with_near_nominal_wire(study_stack):
    lx, ly, plates = study_stack
    assert ly == pytest.approx(4 * T)  # 4 copies of the 5 mm drum slab
    assert [p.aperture for p in plates[:-1]] == sorted(STUDY_APERTURES, reverse=True)
    assert plates[-1].aperture == 0  # pan last
    for p in plates[:-1]:
        pitch = p.aperture + p.wire
        assert p.n_pitch_y * pitch == pytest.approx(ly, rel=1e-12)
        assert p.n_pitch_x * pitch == pytest.approx(lx, rel=1e-12)
        assert abs(p.wire / p.nominal_wire - 1) <= 0.4
    z = [p.z for p in plates]
    assert np.allclose(np.diff(z), -SPACING)


def test_meshes_have_the_designed_open_area_and_no_slivers(study_stack):
    lx, ly, plates = study_stack
    for p in plates:
        mesh = geom.plate_mesh(p, lx, ly)
        tris = mesh.cells_dict["triangle"]
        assert geom.open_fraction(mesh, lx, ly) == pytest.approx(p.open_area, abs=1e-9)
        q = quality.measure(mesh.points, tris, 1e-9)
        assert q.min_angle_deg >= quality.MIN_ANGLE_DEG
        assert q.n_duplicate_triangles == 0 and q.n_duplicate_nodes == 0 and q.max_edge_use <= 2
        assert mesh.points[:, 0].min() >= 0 and mesh.points[:, 0].max() <= lx * (1 + 1e-12)
        assert np.all(mesh.points[:, 2] == p.z)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # meshio probes for binary STL
def test_stl_round_trip(tmp_path, study_stack):
    lx, ly, plates = study_stack
    mesh = geom.plate_mesh(plates[0], lx, ly)
    back = meshio.read(write_stl(mesh, tmp_path / "s.stl"))
    assert len(back.cells_dict["triangle"]) == len(mesh.cells_dict["triangle"])
    assert (tmp_path / "s.stl").read_text().startswith("solid")


def test_no_whole_pitch_fit_is_a_config_error():
    with pytest.raises(ConfigError, match="no whole number of pitches"):
        geom.pitch_count(5.657e-3, 10e-3, 0.1)
    with pytest.raises(ConfigError, match="smaller than the"):
        geom.pitch_count(8e-3, 5e-3, 0.4)


def test_quality_rejects_slivers_and_duplicates():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.001, 0]], float)
    with pytest.raises(DeckError, match="sliver"):
        quality.check(pts, np.array([[0, 1, 4]]), "bad")
    with pytest.raises(DeckError, match="duplicate triangles"):
        quality.check(pts, np.array([[0, 1, 2], [1, 2, 0]]), "bad")
    with pytest.raises(DeckError, match="duplicate nodes"):
        quality.check(np.vstack([pts, pts[:1]]), np.array([[0, 1, 2], [5, 3, 2]]), "bad")


@needs_engine
def test_liggghts_loads_the_whole_study_stack(tmp_path, study_stack):
    lx, ly, plates = study_stack
    names = []
    for p in plates:
        write_stl(geom.plate_mesh(p, lx, ly), tmp_path / f"{p.name}.stl")
        names.append(p.name)
    top = plates[0].z + 0.03
    deck = "\n".join([
        "atom_style granular", "atom_modify map array sort 0 0.0", "boundary p p f", "newton off",
        "communicate single vel yes", "units si",
        f"region box block 0 {lx!r} 0 {ly!r} -0.01 {top!r} units box", "create_box 3 box",
        "fix m1 all property/global youngsModulus peratomtype 5.7e6 5.7e6 5.7e6",
        "fix m2 all property/global poissonsRatio peratomtype 0.3 0.3 0.3",
        "fix m3 all property/global coefficientRestitution peratomtypepair 3 " + " ".join(["0.2"] * 9),
        "fix m4 all property/global coefficientFriction peratomtypepair 3 " + " ".join(["0.5"] * 9),
        "neighbor 2.5e-4 bin", "pair_style gran model hertz tangential history", "pair_coeff * *", "timestep 1e-6",
        *[f"fix {n} all mesh/surface file {n}.stl type 3" for n in names],
        f"fix walls all wall/gran model hertz tangential history mesh n_meshes {len(names)} meshes {' '.join(names)}",
        "run 0",
    ])
    (tmp_path / "in.load").write_text(deck + "\n")
    launch.run_blocking("in.load", tmp_path, np=1)
    log = (tmp_path / "log.liggghts").read_text()
    assert "ERROR" not in log
    n_tri = sum(len(geom.plate_mesh(p, lx, ly).cells_dict["triangle"]) for p in plates)
    assert n_tri > 10000 and math.isfinite(n_tri)
