"""Data files and atomfiles: exact round trips (Python and LIGGGHTS), and the drum -> sieve placement."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from granuflow.analysis.pipeline import largest_cluster_size
from granuflow.engine import launch
from granuflow.errors import DeckError
from granuflow.geometry import placement
from granuflow.io.datafile import GranularData, read_atomfile, read_data, write_atomfile, write_data
from granuflow.physics import BridgeModel

T = 5e-3
needs_engine = pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")


def drum_state(n=40, seed=3) -> GranularData:
    rng = np.random.default_rng(seed)
    d = np.where(rng.random(n) < 0.3, 2e-3, 1e-3)
    x = np.column_stack([rng.uniform(-0.01, 0.01, n), rng.uniform(-0.014, -0.005, n), rng.uniform(0, T, n)])
    return GranularData(box=np.array([[-0.0153, 0.0153], [-0.0153, 0.0153], [0.0, T]]), n_types=3,
                        ids=np.arange(1, n + 1) * 2, types=np.where(d > 1.5e-3, 2, 1), diameter=d,
                        density=np.full(n, 2900.0), x=x, image=rng.integers(-2, 3, (n, 3)) * [0, 0, 1],
                        v=rng.normal(size=(n, 3)), omega=rng.normal(size=(n, 3)))


def test_python_round_trip_is_bit_exact(tmp_path):
    a = drum_state()
    b = read_data(write_data(tmp_path / "s.data", a))
    for name in ("ids", "types", "diameter", "density", "x", "image", "v", "omega", "box"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    ids, q = read_atomfile(write_atomfile(tmp_path / "q.txt", a.ids[::-1], np.linspace(0, 0.3, a.n)))
    assert np.array_equal(ids, a.ids) and np.array_equal(q, np.linspace(0, 0.3, a.n)[::-1])


def test_malformed_files_name_the_problem(tmp_path):
    (tmp_path / "bad.data").write_text("title\n\n3 atoms\n\nAtoms\n\n1 1 0.001 2900 0 0 0\n")
    with pytest.raises(DeckError, match="expected 3 granular atom lines"):
        read_data(tmp_path / "bad.data")
    with pytest.raises(DeckError, match="not found"):
        read_data(tmp_path / "missing.data")
    (tmp_path / "bad.q").write_text("1 0.1\n")
    with pytest.raises(DeckError, match="atom count"):
        read_atomfile(tmp_path / "bad.q")


@needs_engine
def test_liggghts_reads_ours_and_restores_liquid_exactly(tmp_path):
    a = drum_state()
    a.x[:, 1] += 0.005  # keep inside the box
    write_data(tmp_path / "s.data", a)
    liquid = np.random.default_rng(1).uniform(0, 0.3, a.n)
    write_atomfile(tmp_path / "s.q", a.ids, liquid)
    deck = "\n".join([
        "atom_style granular", "atom_modify map array", "boundary f f p", "newton off",
        "communicate single vel yes", "units si", "read_data s.data", "neighbor 2.5e-4 bin",
        "fix m1 all property/global youngsModulus peratomtype 5.7e6 5.7e6 5.7e6",
        "fix m2 all property/global poissonsRatio peratomtype 0.3 0.3 0.3",
        "fix m3 all property/global coefficientRestitution peratomtypepair 3 " + " ".join(["0.2"] * 9),
        "fix m4 all property/global coefficientFriction peratomtypepair 3 " + " ".join(["0.5"] * 9),
        "fix m5 all property/global coefficientRollingFriction peratomtypepair 3 " + " ".join(["0.02"] * 9),
        "fix l1 all property/global surfaceLiquidContentInitial scalar 0.0",
        "fix l2 all property/global surfaceTension scalar 0.073",
        "fix l3 all property/global fluidViscosity scalar 0.001",
        "fix l4 all property/global contactAngle peratomtype 0 0 0",
        "fix l5 all property/global minSeparationDistanceRatio scalar 0.02",
        "fix l6 all property/global maxSeparationDistanceRatio scalar 1.1",
        "pair_style gran model hertz tangential history cohesion washino/capillary/viscous rolling_friction cdt",
        "pair_coeff * *", "timestep 1e-6", "run 0",
        "variable q atomfile s.q", "set group all property/atom surfaceLiquidContent v_q",
        "variable dq atom abs(f_surfaceLiquidContent-v_q)", "compute dqmax all reduce max v_dq",
        "thermo_style custom step c_dqmax",
        "variable dqm equal c_dqmax", "run 0", 'print "DQMAX ${dqm}"', "write_data back.data",
    ])
    (tmp_path / "in.rt").write_text(deck + "\n")
    launch.run_blocking("in.rt", tmp_path, np=1)
    log = (tmp_path / "log.liggghts").read_text()
    assert [ln for ln in log.splitlines() if ln.startswith("DQMAX")] == ["DQMAX 0"]
    b = read_data(tmp_path / "back.data")
    assert np.array_equal(a.ids[np.argsort(a.ids)], b.ids)
    for name in ("types", "diameter", "density", "x", "image", "v", "omega"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_placement_keeps_particles_and_relative_positions():
    a = drum_state()
    liquid = np.linspace(0, 0.2, a.n)
    lx = placement.cell_x(a, 3 * T, 2e-3)
    p = placement.drum_to_sieve(a, liquid, period=T, copies=3, lx=lx, z_plate=0.1, gap=2e-4,
                                offset=(0.004, 0.011), zlo=-0.01, zhi=0.2)
    s = p.data
    assert s.n == 3 * a.n and len(np.unique(s.ids)) == s.n
    assert np.array_equal(s.ids[: a.n], a.ids)  # copy 0 keeps the drum's ids
    for name in ("types", "diameter", "density"):
        assert np.array_equal(getattr(s, name), np.tile(getattr(a, name), 3))
    assert np.array_equal(s.mass, np.tile(a.mass, 3))
    assert np.array_equal(p.liquid, np.tile(liquid, 3))
    assert not s.v.any() and not s.omega.any() and not s.image.any()
    assert (s.x[:, 2] - s.radius).min() == pytest.approx(0.1 + 2e-4)
    assert np.all((s.x[:, :2] >= 0) & (s.x[:, :2] < [lx, 3 * T]))
    # relative positions: drum x -> x, drum y -> z, drum z -> y (minimum image in the new periodic x, y)
    d_old = a.x[:, None, :] - a.x[None, :, :]
    d_old[..., 2] -= T * np.round(d_old[..., 2] / T)
    c0 = s.x[: a.n]
    d_new = c0[:, None, :] - c0[None, :, :]
    d_new[..., 0] -= lx * np.round(d_new[..., 0] / lx)
    d_new[..., 1] -= 3 * T * np.round(d_new[..., 1] / (3 * T))
    near = (np.abs(d_old[..., 2]) < T / 3) & (np.abs(d_old[..., 0]) < lx / 3)  # unambiguous images in both cells
    assert np.allclose(d_new[..., 0][near], d_old[..., 0][near], atol=1e-12)
    assert np.allclose(d_new[..., 2][near], d_old[..., 1][near], atol=1e-12)
    # along y the nearest image may sit in the next copy of the slab: equal modulo T
    dy = np.mod(d_new[..., 1][near] - d_old[..., 2][near] + T / 2, T) - T / 2
    assert np.allclose(dy, 0.0, atol=1e-12)


def two_spheres(gap: float) -> GranularData:
    x = np.array([[0.0, 0.0, 0.002], [1e-3 + gap, 0.0, 0.002], [0.01, 0.0, 0.002]])
    return GranularData(box=np.array([[-0.02, 0.02], [-0.02, 0.02], [0, T]]), n_types=3, ids=np.array([1, 2, 3]),
                        types=np.array([1, 1, 1]), diameter=np.full(3, 1e-3), density=np.full(3, 2900.0), x=x,
                        image=np.zeros((3, 3), int), v=np.zeros((3, 3)), omega=np.zeros((3, 3)))


def test_cluster_bound_follows_the_bridges():
    """The sieve-skipping bound is the network's: its bridge test and its sieve-equivalent size (e2)."""
    model = BridgeModel.study()
    wet, dry = np.full(3, 0.3), np.zeros(3)
    # two wet touching 1 mm spheres: principal box 2 x 1 x 1 mm -> passes a 1 mm aperture; the lone third too
    assert largest_cluster_size(two_spheres(0.0).state(wet), model) == pytest.approx(1e-3)
    # an L of three wet spheres: principal axes along the diagonals, e2 = 1 mm + sqrt(2)/2 mm
    s = two_spheres(0.0)
    s.x[2] = [0.0, 1e-3, 0.002]
    assert largest_cluster_size(s.state(wet), model) == pytest.approx(1e-3 * (1 + math.sqrt(0.5)))
    assert largest_cluster_size(s.state(dry), model) == pytest.approx(1e-3)
    # beyond the rupture distance: no bridge
    assert largest_cluster_size(two_spheres(0.2e-3).state(wet), model) == pytest.approx(1e-3)
