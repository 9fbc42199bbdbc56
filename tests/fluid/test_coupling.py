"""The coupled LIGGGHTS + coarse-grid fluid against analytic numbers and LIGGGHTS's own drag fix.

Real LIGGGHTS (libliggghts.so.3) through granuflow.engine.library; each test runs seconds.
Measured numbers are in docs/settling.md.
"""

from __future__ import annotations

import numpy as np
import pytest
from fluidcase import FINE, SEED, THICKNESS, atoms, coupled, deck, write_data

from granuflow.engine.library import Library
from granuflow.fluid import CoupledRun, FluidParams, Grid
from granuflow.physics import drag

pytestmark = pytest.mark.engine

COLUMN = ((0.0, 0.03), (0.0, 0.08))  # x, y [m]: 5 x 13 cells of ~6 mm, slab 5 mm


@pytest.mark.parametrize("particle, seconds", [(FINE, 0.1), (SEED, 0.25)], ids=["fine", "seed"])
def test_single_sphere_reaches_difelice_terminal_velocity(tmp_path, particle, seconds):
    d, rho = particle
    a, _ = atoms([[0.015, 0.075, 0.5 * THICKNESS]], d, rho)
    params = FluidParams(every=50)
    lmp, run = coupled(tmp_path, deck(COLUMN) + a, COLUMN, params)
    try:
        n = int(round(seconds / (params.every * run.dt)))
        tail = []
        run.advance(n - 20)
        for _ in range(20):  # average the last 20 intervals: eps at the particle ripples cell by cell
            run.advance(1)
            uf, eps, _ = run.fluid_at(run.state["x"], run.state["radius"])
            tail.append((-run.state["v"][0, 1], uf[0, 1] - run.state["v"][0, 1], eps[0]))
    finally:
        lmp.close()
    v, slip, eps = np.mean(tail, axis=0)
    clear = drag.terminal_velocity(d, rho, "difelice")
    local = drag.terminal_velocity(d, rho, "difelice", eps=eps)
    print(f"\n{d * 1e3} mm: v {v:.5f} (clear-water Di Felice {clear:.5f}, {v / clear - 1:+.2%}); "
          f"slip {slip:.5f} vs Di Felice at eps {eps:.4f}: {local:.5f} ({slip / local - 1:+.2%})")
    assert v == pytest.approx(clear, rel=0.02)
    assert slip == pytest.approx(local, rel=0.005)
    assert max(r.cfl for r in run.records) < 0.01 and max(r.divergence for r in run.records) < 1e-10


def _reference_drag_lines(rho_f=1000.0, mu=1e-3, g=9.81):
    """Di Felice at eps = 1 in still water + Archimedes, as an atom-variable formula in LIGGGHTS."""
    return [
        f"variable rf atom {rho_f}*2*r*sqrt(vx*vx+vy*vy+vz*vz)/{mu}",
        f"variable bf atom PI/8*{mu}*2*r*(0.63*sqrt(v_rf)+4.8)^2",
        "variable fxr atom -v_bf*vx",
        f"variable fyr atom -v_bf*vy+{rho_f}*4/3*PI*r*r*r*{g}",
        "variable fzr atom -v_bf*vz",
        "fix refdrag all addforce v_fxr v_fyr v_fzr",
    ]


def _stokes_reference_lines(d, rho_f=1000.0, mu=1e-3, g=9.81):
    """LIGGGHTS's own linear drag (fix viscous, gamma = 3 pi mu d) + Archimedes as a constant force."""
    return [f"fix refdrag all viscous {3 * np.pi * mu * d!r}",
            f"fix refbuoy all addforce 0 {rho_f * np.pi / 6 * d**3 * g!r} 0"]


@pytest.mark.parametrize("law, every, tol", [("stokes", 50, 1e-10), ("difelice", 1, 1e-4), ("difelice", 50, 5e-3)])
def test_frozen_fluid_equals_liggghts_own_drag_fix(tmp_path, law, every, tol):
    """u_f = 0, eps = 1: the coupled run is per-particle drag. LIGGGHTS's own fixes must give the
    same trajectories: `fix viscous` for Stokes (exact at any coupling interval: beta is constant),
    `fix addforce` with Di Felice as an atom-variable formula, evaluated every step (the coupled
    beta is evaluated once per interval, a lag of O(interval / particle relaxation time))."""
    rng = np.random.default_rng(4)
    x = np.column_stack([np.linspace(0.004, 0.026, 6), np.full(6, 0.06), np.full(6, 0.5 * THICKNESS)])
    v = rng.uniform(-0.2, 0.2, (6, 3))
    lines = deck(COLUMN)
    a, n = atoms(x, *FINE, velocities=v)
    steps = 4000  # 0.02 s: the transient from the initial velocities
    params = FluidParams(law=law, every=every, frozen=True)
    lmp, run = coupled(tmp_path / "coupled", lines + a, COLUMN, params)
    try:
        run.advance(steps // every)
        got = run.state
    finally:
        lmp.close()
    reference = _stokes_reference_lines(FINE[0]) if law == "stokes" else _reference_drag_lines()
    with Library(tmp_path / "reference") as ref:
        ref.commands(lines + a + reference + ["fix integr all nve/sphere"])
        ref.run(steps)
        want = ref.gather(["id", "x", "v"])
    dv = np.abs(got["v"] - want["v"]).max() / np.abs(want["v"]).max()
    dx = np.abs(got["x"] - want["x"]).max() / np.abs(want["x"] - x).max()
    print(f"\n{law}, every {every}: max |dv|/|v| {dv:.2e}, max |dx|/displacement {dx:.2e}")
    assert dv < tol and dx < tol


def test_momentum_passes_exactly_between_particles_and_fluid(tmp_path):
    """Fully periodic box, no gravity, no buoyancy: moving particles in still water. Their momentum
    goes into the fluid and the total stays constant to round-off."""
    box = ((0.0, 0.024), (0.0, 0.024))
    rng = np.random.default_rng(7)
    n = 200
    x = np.column_stack([rng.uniform(0, 0.024, n), rng.uniform(0, 0.024, n), rng.uniform(0, THICKNESS, n)])
    # keep the random placement free of overlaps: a coarse lattice with jitter
    g = np.stack(np.meshgrid(np.arange(10), np.arange(10), np.arange(2), indexing="ij"), -1).reshape(-1, 3)
    x = (g + 0.5 + rng.uniform(-0.2, 0.2, g.shape)) * np.array([0.0024, 0.0024, 0.0025])
    v = rng.normal(0.0, 0.05, (n, 3)) + np.array([0.05, -0.1, 0.02])
    data = write_data(tmp_path / "atoms.data", box, x, FINE[0], FINE[1], v)
    lines = [ln for ln in deck(box, periodic=(True, True), gravity=False) if not ln.startswith(("region", "create_box"))]
    lines.insert(lines.index("neighbor 0.0002 bin"), f"read_data {data}")
    params = FluidParams(every=20, buoyancy=False, gravity=(0.0, 0.0, 0.0))
    lmp, run = coupled(tmp_path, lines, box, params, periodic=(True, True))
    try:
        p0 = run.particle_momentum()
        recs = run.advance(100)
    finally:
        lmp.close()
    total = np.array([r.particle_momentum + r.fluid_momentum for r in recs])
    moved = np.abs(recs[-1].fluid_momentum) / np.abs(p0)
    err = np.abs(total - p0).max() / np.abs(p0).max()
    print(f"\nfluid took {moved.round(3)} of the particles' momentum; |P_total - P0| / |P0| = {err:.2e}")
    assert moved.min() > 0.2  # the exchange is real
    assert err < 1e-9


def _suspension(tmp_path, phi, seconds=0.06, seed=1):
    """Homogeneous suspension of fines, periodic in x and y (zero volume flux), settling."""
    box = ((0.0, 0.012), (0.0, 0.024))
    d, rho = FINE
    n = int(round(phi * 0.012 * 0.024 * THICKNESS / (np.pi / 6 * d**3)))
    rng = np.random.default_rng(seed)
    # jittered lattice with spacing a: no overlaps, homogeneous
    m = np.array([24, 48, 10])
    cells = np.stack(np.meshgrid(*[np.arange(k) for k in m], indexing="ij"), -1).reshape(-1, 3)
    pick = cells[rng.choice(len(cells), n, replace=False)]
    a = np.array([0.012, 0.024, THICKNESS]) / m
    x = (pick + 0.5 + rng.uniform(-0.2, 0.2, pick.shape) * (1 - d / a)) * a
    data = write_data(tmp_path / "atoms.data", box, x, d, rho)
    lines = [ln for ln in deck(box, periodic=(True, True), dt=1e-5) if not ln.startswith(("region", "create_box"))]
    lines.insert(lines.index("neighbor 0.0002 bin"), f"read_data {data}")
    params = FluidParams(every=20)
    lmp, run = coupled(tmp_path, lines, box, params, periodic=(True, True))
    try:
        total = int(round(seconds / (params.every * run.dt)))
        recs = run.advance(total, observe=lambda r, st: {"vy": float(np.mean(st["v"][:, 1]))})
    finally:
        lmp.close()
    half = len(recs) // 2
    v = -np.mean([r.extra["vy"] for r in recs[half:]])
    eps = 1.0 - n * np.pi / 6 * d**3 / (0.012 * 0.024 * THICKNESS)
    return v, eps, n, recs


@pytest.mark.parametrize("phi", [0.1, 0.2])
def test_hindered_settling_follows_richardson_zaki(tmp_path, phi):
    d, rho = FINE
    v, eps, n, recs = _suspension(tmp_path, phi)
    vt = drag.terminal_velocity(d, rho)
    nrz = drag.richardson_zaki_exponent(drag.particle_reynolds(d, vt))
    rz = drag.hindered_settling_velocity(vt, eps, nrz)
    model = drag.difelice_batch_settling_velocity(d, rho, eps)
    print(f"\nphi {1 - eps:.3f} ({n} fines): v {v:.5f}; Richardson-Zaki (n={nrz:.2f}) {rz:.5f} "
          f"({v / rz - 1:+.1%}); Di Felice model B {model:.5f} ({v / model - 1:+.1%}); single {vt:.5f}; "
          f"max drag number {max(r.drag_number for r in recs):.3g}")
    assert v == pytest.approx(rz, rel=0.10)  # RZ's own scatter is ~10 % (Di Felice 1994, Fig. 4)
    assert v < 0.95 * vt


@pytest.fixture(scope="module")
def cluster_run(tmp_path_factory):
    """~100 fines held as one rigid body (fix rigid), settling in the column at the default grid."""
    d, rho = FINE
    s = 1.02 * d  # lattice spacing: no contacts, no overlaps (washino trap: never exactly touching)
    k = np.arange(-4, 5)
    pts = np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3) * s
    r_cl = 2.9 * s
    pts = pts[np.linalg.norm(pts, axis=1) <= r_cl]
    box = ((0.0, 0.036), (0.0, 0.12))
    x = np.array([0.018, 0.105, 0.5 * THICKNESS]) + pts
    a, _ = atoms(x, d, rho)
    params = FluidParams(every=50)
    lmp = Library(tmp_path_factory.mktemp("cluster"))
    try:
        lmp.commands(deck(box) + a + ["group cl type 1", "fix integr cl rigid single"])
        run = CoupledRun(lmp, Grid.column((0.0, 0.0), (0.036, 0.12), 0.0, THICKNESS), params)
        run.setup()
        recs = run.advance(int(round(0.4 / (params.every * run.dt))),
                           observe=lambda r, st: {"vy": float(np.mean(st["v"][:, 1]))})
    finally:
        lmp.close()
    v = -np.mean([r.extra["vy"] for r in recs[-20:]])
    r_env = r_cl + d / 2  # envelope sphere: the cluster's outer radius, its mean density
    phi_env = len(pts) * (d / 2) ** 3 / r_env**3
    v_env = drag.terminal_velocity(2 * r_env, 1000.0 + phi_env * (rho - 1000.0))
    excess = len(pts) * np.pi / 6 * d**3 * (rho - 1000.0) / THICKNESS  # per length of the periodic slab
    v_cyl = drag.cylinder_terminal_velocity(2 * r_env, excess)
    v_one = drag.terminal_velocity(d, rho)
    print(f"\ncluster of {len(pts)} fines (envelope {2 * r_env * 1e3:.2f} mm, solid fraction {phi_env:.2f}): "
          f"v {v:.4f} m/s; one fine {v_one:.4f} (x{v / v_one:.3f}); envelope sphere {v_env:.4f} "
          f"(ratio {v / v_env:.2f}); broadside cylinder {v_cyl:.4f} (ratio {v / v_cyl:.3f})")
    return len(pts), v, v_one, v_env, v_cyl


def test_rigid_cluster_settles_faster_than_one_fine(cluster_run):
    n, v, v_one, _, _ = cluster_run
    assert 55 <= n <= 150
    assert v > 1.25 * v_one  # measured: x1.39 at the default 1 mm grid, kernel 3 d (x1.06 at 6 mm cells)


def test_rigid_cluster_settles_like_its_envelope_in_the_quasi_2d_slab(cluster_run):
    """The stated factor: within 2 of the envelope sphere (measured 0.59), because one cell spans the
    periodic slab and no fluid passes the cluster along z; within 15 % of that geometry's own
    estimate, a broadside cylinder of the envelope's diameter (measured +6.6 %)."""
    _, v, _, v_env, v_cyl = cluster_run
    assert 1 / 2 < v / v_env < 2
    assert v == pytest.approx(v_cyl, rel=0.15)


def test_kernel_weights_reused_across_an_interval_change_nothing(tmp_path, monkeypatch):
    """The weights built at an interval's end (eps, solid flux) serve the next interval's start: the
    records are bitwise those of a run that rebuilds them every time."""
    from granuflow.fluid.coupling import CoupledRun

    for sub in ("cached", "fresh"):
        (tmp_path / sub).mkdir()
    _, _, _, cached = _suspension(tmp_path / "cached", 0.1, seconds=0.01)
    monkeypatch.setattr(CoupledRun, "_weights", lambda self, st: self._kernel_weights(st["x"], st["radius"]))
    _, _, _, fresh = _suspension(tmp_path / "fresh", 0.1, seconds=0.01)
    assert len(cached) == len(fresh) > 10
    for a, b in zip(cached, fresh):
        assert np.array_equal(a.particle_momentum, b.particle_momentum)
        assert np.array_equal(a.fluid_momentum, b.fluid_momentum) and a.drag_number == b.drag_number
