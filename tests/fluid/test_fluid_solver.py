"""Grid kernels and the fluid solver alone (no LIGGGHTS)."""

from __future__ import annotations

import numpy as np
import pytest

from granuflow.errors import EngineError
from granuflow.fluid import FluidInstability, FluidSolver, Grid

PERIODICITIES = [(True, True), (False, False), (True, False), (False, True)]


@pytest.mark.parametrize("periodic", PERIODICITIES)
def test_kernel_rows_sum_to_one_and_conserve_volume_at_walls(periodic):
    g = Grid.column((0.0, 0.0), (0.03, 0.06), 0.0, 0.005, 6e-3, periodic)
    assert g.n == (5, 10) and g.cell_volume == pytest.approx(0.006 * 0.006 * 0.005)
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.uniform(0, 0.03, 500), rng.uniform(0, 0.06, 500), rng.uniform(0, 0.005, 500)])
    x[:4, :2] = [[0.0, 0.0], [0.03, 0.06], [1e-4, 0.0599], [0.015, 0.003]]  # walls and corners
    for comp in ("c", "u", "v"):
        w = g.weights(x, comp)
        assert w.shape == (500, int(np.prod(g.shape(comp))))
        assert np.allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)
    # a particle at a cell centre puts all its weight in that cell
    w = g.weights(np.array([[0.009, 0.015, 0.0]]), "c").toarray().reshape(g.shape("c"))
    assert w[1, 2] == pytest.approx(1.0)


@pytest.mark.parametrize("periodic", PERIODICITIES)
def test_wide_kernel_rows_sum_to_one_and_one_cell_wide_is_cic(periodic):
    g = Grid.column((0.0, 0.0), (0.03, 0.06), 0.0, 0.005, 1e-3, periodic)
    rng = np.random.default_rng(2)
    x = np.column_stack([rng.uniform(0, 0.03, 300), rng.uniform(0, 0.06, 300), np.zeros(300)])
    x[:3, :2] = [[0.0, 0.0], [0.03, 0.06], [2e-4, 0.0599]]
    half = np.where(np.arange(300) % 2 == 0, 6e-3, 1.5e-3)  # seeds' and fines' tents on one grid
    for comp in ("c", "u", "v"):
        w = g.weights(x, comp, half)
        assert np.allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)
        assert w[0].nnz > w[1].nnz  # the wide tent covers more nodes
        assert abs(g.weights(x, comp, np.full(300, 1e-3)) - g.weights(x, comp)).max() < 1e-12
    # a tent of whole cells interpolates a linear field exactly away from walls (symmetric)
    X, Y = g.centres("u")
    inner = np.array([[0.015, 0.03, 0.0], [0.0142, 0.0317, 0.0]])
    wu = g.weights(inner, "u", np.full(2, 4e-3))
    assert wu @ (2.0 * Y + 1.0).ravel() == pytest.approx(2.0 * inner[:, 1] + 1.0)


def test_interpolation_of_a_linear_field_is_exact_inside():
    g = Grid.column((0.0, 0.0), (0.03, 0.06), 0.0, 0.005, 6e-3, (True, True))
    X, Y = g.centres("u")
    field = 2.0 * Y + 1.0  # linear in y on the u nodes
    x = np.array([[0.011, 0.031, 0.0], [0.02, 0.04, 0.0]])
    assert g.weights(x, "u") @ field.ravel() == pytest.approx(2.0 * x[:, 1] + 1.0)


@pytest.mark.parametrize("periodic", PERIODICITIES)
def test_projection_is_divergence_free_with_a_solid_flux(periodic):
    g = Grid.column((0.0, 0.0), (0.03, 0.06), 0.0, 0.005, 6e-3, periodic)
    f = FluidSolver(g, zero_volume_flux=False)
    rng = np.random.default_rng(1)
    for c in "uvw":
        f.q[c] = rng.normal(0, 0.01, f.q[c].shape)
        f.q[c][f._walls[c]] = 0.0
    solid = {c: rng.normal(0, 0.01, g.shape(c)) * ~g.wall_mask(c) for c in "uv"}
    mon = f.step(1e-3, solid=solid)
    assert np.abs(f.divergence(solid)).max() * 6e-3 < 1e-12
    assert mon.divergence < 1e-12 and mon.substeps == 1


def test_periodic_fluid_conserves_momentum_and_walls_absorb_it():
    g = Grid.column((0.0, 0.0), (0.024, 0.024), 0.0, 0.005, 6e-3, (True, True))
    f = FluidSolver(g, zero_volume_flux=False)
    rng = np.random.default_rng(2)
    for c in "uvw":
        f.q[c] = rng.normal(0, 0.05, f.q[c].shape)
    p0 = f.momentum()
    for _ in range(50):
        f.step(2e-3)
    assert np.allclose(f.momentum(), p0, rtol=0, atol=1e-15 * np.abs(p0).max() * 100)
    # a forcing adds exactly rho V dt sum(force)
    force = {c: rng.normal(0, 1.0, f.q[c].shape) for c in "uvw"}
    p1 = f.momentum()
    f.step(1e-3, force)
    added = np.array([1000.0 * g.cell_volume * 1e-3 * force[c].sum() for c in "uvw"])
    assert f.momentum() - p1 == pytest.approx(added, rel=1e-9, abs=1e-18)
    walled = FluidSolver(Grid.column((0.0, 0.0), (0.024, 0.024), 0.0, 0.005, 6e-3))
    walled.q["w"][:] = 0.1
    before = walled.momentum()[2]
    walled.step(5.0)  # viscous decay to the no-slip walls: rate ~ 2 nu (pi/L)^2 = 0.034 /s
    assert 0.7 * before < walled.momentum()[2] < 0.95 * before


def test_zero_volume_flux_holds_mean_vertical_flux():
    g = Grid.column((0.0, 0.0), (0.012, 0.024), 0.0, 0.005, 6e-3, (True, True))
    f = FluidSolver(g)
    assert f.zero_volume_flux
    solid = {"u": np.zeros(g.shape("u")), "v": np.full(g.shape("v"), -0.01)}
    f.step(1e-3, {"u": 0.0, "v": -1.0, "w": 0.0}, solid)
    assert (f.q["v"] + solid["v"]).mean() == pytest.approx(0.0, abs=1e-15)


def test_instability_is_a_clear_error():
    g = Grid.column((0.0, 0.0), (0.024, 0.024), 0.0, 0.005, 6e-3, (True, True))
    f = FluidSolver(g, zero_volume_flux=False)
    f.q["u"][0, 0] = np.nan
    with pytest.raises(FluidInstability, match="not finite"):
        f.step(1e-3)
    f = FluidSolver(g, zero_volume_flux=False)
    f.q["u"][:] = 1e4  # 1e4 m/s on 6 mm cells: would need > 1000 sub-steps
    with pytest.raises(FluidInstability, match="sub-steps per coupling step"):
        f.step(1e-3)
    assert issubclass(FluidInstability, EngineError)
