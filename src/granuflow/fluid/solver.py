"""Volume-averaged incompressible flow on the coarse grid (CFDEM's model B, unresolved CFD-DEM).

Unknown: the superficial velocity q = eps u (u interstitial) on the MAC grid of `Grid`.

    d q/dt + div(q u) = -grad(p)/rho + nu lap(q) + f_p/rho        (model B: grad p not times eps)
    div(q + s) = 0                                                (mixture volume; s = solid flux)

f_p is the particles' reaction (minus the drag impulse they received, spread with the
kernel); gravity is in the hydrostatic part of p, and the particles receive Archimedes
rho_f V g explicitly (CFDEM's Archimedes with treatForceDEM). s = sum V_p v_p / V_cell spread with
the kernel, so div(q + s) = 0 is the discrete eps_t + div(eps u) = 0.

Because grad(p) acts on q without eps, the projection's Poisson matrix has constant coefficients
and is factorised once (scipy.sparse.linalg.splu). Time stepping: explicit (forward Euler) for
viscosity, convection and particle forcing, with automatic sub-steps that keep the viscous
number nu dt (2/hx^2 + 2/hy^2) <= 0.5 and the convective CFL <= 0.5; then the projection.
Convection is first-order upwind in flux form (conservative; CFDEM's settling tutorial uses
limitedLinearV, a bounded scheme of the same family). The viscous term is nu lap(q), i.e.
CFDEM's divDevReff on U with eps taken out of the derivative (exact where eps is uniform).

Monitored each step (`FluidMonitor`): CFL, viscous number, the divergence residual after the
projection, non-finite values. `FluidSolver.step` raises `FluidInstability` (an EngineError)
with the number that failed, instead of returning a state that cannot be trusted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from granuflow.errors import EngineError
from granuflow.fluid.grid import Grid

COMPONENTS = ("u", "v", "w")
#: Limits. The sub-stepping keeps CFL and viscous number at 0.5; a larger value after it means a blow-up.
CFL_LIMIT = 1.0
DIVERGENCE_LIMIT = 1e-8  # relative residual |div(q + s)| h / max |q + s|


class FluidInstability(EngineError):
    """The fluid solution blew up or stopped satisfying continuity."""


@dataclass
class FluidMonitor:
    cfl: float = 0.0
    viscous: float = 0.0
    divergence: float = 0.0
    substeps: int = 1


def _second_difference(n: int, h: float, periodic: bool, staggered: bool) -> sp.csr_matrix:
    """1-D d2/dx2 on n nodes: periodic; or wall faces (held at 0, rows zeroed); or no-slip centres."""
    main = -2.0 * np.ones(n)
    off = np.ones(n - 1)
    m = sp.diags([off, main, off], [-1, 0, 1], shape=(n, n), format="lil")
    if periodic:
        if n == 1:
            return sp.csr_matrix((1, 1))
        m[0, n - 1] += 1.0
        m[n - 1, 0] += 1.0
    elif staggered:
        m[0, :] = 0.0
        m[n - 1, :] = 0.0
    else:  # no-slip wall halfway beyond the first/last centre: ghost = -value
        m[0, 0] -= 1.0
        m[n - 1, n - 1] -= 1.0
    return (m / h**2).tocsr()


def _pad_periodic(a, axis, periodic):
    """Face values along `axis` with the periodic duplicate appended (n faces -> n + 1)."""
    return np.concatenate([a, np.take(a, [0], axis=axis)], axis=axis) if periodic else a


def _mid_faces(a, axis, periodic):
    """Mean of neighbouring nodes on the len+1 faces between them along `axis` (walls: 0)."""
    if periodic:
        ext = np.concatenate([np.take(a, [-1], axis=axis), a], axis=axis)
    else:
        z = np.zeros_like(np.take(a, [0], axis=axis))
        ext = np.concatenate([z, a, z], axis=axis)
        n = a.shape[axis]
        mid = 0.5 * (np.take(ext, np.arange(n + 1), axis=axis) + np.take(ext, np.arange(1, n + 2), axis=axis))
        idx = [slice(None)] * a.ndim
        for k in (0, n):
            idx[axis] = k
            mid[tuple(idx)] = 0.0
        return mid
    mid = 0.5 * (ext + np.roll(ext, -1, axis=axis))
    return np.concatenate([mid[tuple(slice(0, -1) if d == axis else slice(None) for d in range(a.ndim))],
                           np.take(mid, [0], axis=axis)], axis=axis)


def _beside(a, axis, periodic, n_out):
    """Mean of the two cell columns of `a` (cell-centred along `axis`) beside each of n_out faces."""
    n = a.shape[axis]
    if periodic:
        return 0.5 * (np.roll(a, 1, axis=axis) + a)
    lo = np.take(a, np.clip(np.arange(n_out) - 1, 0, n - 1), axis=axis)
    hi = np.take(a, np.clip(np.arange(n_out), 0, n - 1), axis=axis)
    return 0.5 * (lo + hi)


def _upwind(phi, carrier, axis, periodic):
    """carrier * upwind(phi) on the len+1 faces along `axis`; zero on wall faces."""
    n = phi.shape[axis]
    if periodic:
        ext = np.concatenate([np.take(phi, [-1], axis=axis), phi, np.take(phi, [0], axis=axis)], axis=axis)
    else:
        ext = np.concatenate([np.take(phi, [0], axis=axis), phi, np.take(phi, [-1], axis=axis)], axis=axis)
    left = np.take(ext, np.arange(n + 1), axis=axis)
    right = np.take(ext, np.arange(1, n + 2), axis=axis)
    flux = np.where(carrier > 0, carrier * left, carrier * right)
    if not periodic:
        idx = [slice(None)] * phi.ndim
        for k in (0, n):
            idx[axis] = k
            flux[tuple(idx)] = 0.0
    return flux


class FluidSolver:
    """Fluid state and time stepping on `grid`: rho [kg/m^3], mu [Pa s]."""

    def __init__(self, grid: Grid, rho: float = 1000.0, mu: float = 1e-3, convection: bool = True,
                 zero_volume_flux: bool | None = None):
        self.grid, self.rho, self.mu, self.nu = grid, float(rho), float(mu), float(mu) / float(rho)
        self.convection = convection
        # a periodic vertical axis needs the container's reaction (mean pressure gradient) that
        # keeps the mixture's volume flux at zero, as in batch settling
        self.zero_volume_flux = grid.periodic[1] if zero_volume_flux is None else zero_volume_flux
        self.q = {c: np.zeros(grid.shape("c" if c == "w" else c)) for c in COMPONENTS}
        self.p = np.zeros(grid.shape("c"))
        self.eps = np.ones(grid.shape("c"))
        self.monitor = FluidMonitor()
        self._walls = {c: grid.wall_mask(c) if c != "w" else np.zeros(grid.shape("c"), bool) for c in COMPONENTS}
        self._build_operators()

    # ----------------------------------------------------------------- operators
    def _build_operators(self) -> None:
        g = self.grid
        (nx, ny), (hx, hy) = g.n, g.h
        px, py = g.periodic
        lap = {}
        for c in COMPONENTS:
            shape = g.shape("c" if c == "w" else c)
            dxx = _second_difference(shape[0], hx, px, c == "u")
            dyy = _second_difference(shape[1], hy, py, c == "v")
            L = sp.kron(dxx, sp.identity(shape[1])) + sp.kron(sp.identity(shape[0]), dyy)
            keep = sp.diags((~self._walls[c]).ravel().astype(float))
            lap[c] = (keep @ L).tocsr()
        self._lap = lap
        # divergence: cells x (u faces, v faces)
        su, sv = g.shape("u"), g.shape("v")
        rows, cols, vals = [], [], []
        cell = np.arange(nx * ny).reshape(nx, ny)
        i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        right = np.mod(i + 1, su[0]) if px else i + 1
        top = np.mod(j + 1, sv[1]) if py else j + 1
        for idx, sign in ((right * su[1] + j, 1.0), (i * su[1] + j, -1.0)):
            rows.append(cell.ravel()); cols.append(idx.ravel()); vals.append(np.full(nx * ny, sign / hx))
        nu_ = su[0] * su[1]
        for idx, sign in ((i * sv[1] + top, 1.0), (i * sv[1] + j, -1.0)):
            rows.append(cell.ravel()); cols.append(nu_ + idx.ravel()); vals.append(np.full(nx * ny, sign / hy))
        D = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(nx * ny, nu_ + sv[0] * sv[1]))
        D.sum_duplicates()
        D.eliminate_zeros()  # a periodic axis of one cell has no divergence along it
        wall = np.concatenate([self._walls["u"].ravel(), self._walls["v"].ravel()])
        G = (sp.diags((~wall).astype(float)) @ (-D.T)).tocsr()
        self._D, self._G, self._nu_faces = D, G, nu_
        L = (D @ G).tolil()
        L[0, :] = 0.0
        L[0, 0] = 1.0  # pin p: the Poisson matrix is singular (constant mode); the rhs sums to zero
        self._poisson = spla.splu(L.tocsc())

    # ----------------------------------------------------------------- fields
    def eps_on(self, comp: str) -> np.ndarray:
        """Void fraction at the nodes of `comp` (mean of the two cells beside a face)."""
        e = self.eps
        if comp in ("c", "w"):
            return e
        axis = 0 if comp == "u" else 1
        periodic = self.grid.periodic[axis]
        if periodic:
            return 0.5 * (e + np.roll(e, 1, axis=axis))
        pad = np.concatenate([np.take(e, [0], axis=axis), e, np.take(e, [-1], axis=axis)], axis=axis)
        a = np.take(pad, np.arange(e.shape[axis] + 1), axis=axis)
        b = np.take(pad, np.arange(1, e.shape[axis] + 2), axis=axis)
        return 0.5 * (a + b)

    def velocity(self, comp: str) -> np.ndarray:
        """Interstitial velocity u = q / eps at the nodes of `comp`."""
        return self.q[comp] / self.eps_on(comp)

    def momentum(self) -> np.ndarray:
        """Fluid momentum rho V sum(q) [kg m/s] (wall faces hold zero)."""
        v = self.grid.cell_volume
        return np.array([self.rho * v * self.q[c].sum() for c in COMPONENTS])

    def divergence(self, solid: dict | None = None) -> np.ndarray:
        flux = np.concatenate([self.q["u"].ravel(), self.q["v"].ravel()])
        if solid is not None:
            flux = flux + np.concatenate([solid["u"].ravel(), solid["v"].ravel()])
        return (self._D @ flux).reshape(self.grid.shape("c"))

    # ----------------------------------------------------------------- convection
    def _convection(self) -> dict:
        """-div(q u) per component: first-order upwind, flux form (telescoping, so periodic
        domains conserve momentum exactly); no flux through walls."""
        g = self.grid
        px, py = g.periodic
        U, V = self.velocity("u"), self.velocity("v")
        out = {}
        for comp in COMPONENTS:
            if comp == "u":
                cx = _mid_faces(U, 0, px)
                cy = _pad_periodic(_beside(V, 0, px, U.shape[0]), 1, py)
            elif comp == "v":
                cx = _pad_periodic(_beside(U, 1, py, V.shape[1]), 0, px)
                cy = _mid_faces(V, 1, py)
            else:
                cx, cy = _pad_periodic(U, 0, px), _pad_periodic(V, 1, py)
            phi = self.q[comp]
            div = (np.diff(_upwind(phi, cx, 0, px), axis=0) / g.h[0]
                   + np.diff(_upwind(phi, cy, 1, py), axis=1) / g.h[1])
            div[self._walls[comp]] = 0.0
            out[comp] = -div
        return out

    # ----------------------------------------------------------------- time step
    def step(self, dt: float, force: dict | None = None, solid: dict | None = None) -> FluidMonitor:
        """Advance by dt [s] with per-component acceleration `force` (dq/dt, m/s^2) held constant
        and the solid flux `solid` (u, v faces, m/s) at the end of the step."""
        g = self.grid
        hmin = float(min(g.h))
        vel_max = max(float(np.abs(self.velocity(c)).max()) for c in ("u", "v")) if self.convection else 0.0
        if not all(np.all(np.isfinite(self.q[c])) for c in COMPONENTS):
            raise FluidInstability("fluid velocity is not finite before a step: the coupled run is unstable; "
                                   "shorten the coupling interval or coarsen the grid")
        visc = self.nu * dt * (2.0 / g.h[0] ** 2 + 2.0 / g.h[1] ** 2)
        cfl = vel_max * dt / hmin
        nsub = max(1, math.ceil(visc / 0.5), math.ceil(cfl / 0.5))
        if nsub > 1000:
            raise FluidInstability(f"fluid needs {nsub} sub-steps per coupling step (CFL {cfl:.3g}, viscous "
                                   f"number {visc:.3g}): the flow blew up or the coupling interval is too long")
        h = dt / nsub
        zero = {c: 0.0 for c in COMPONENTS}
        force = force or zero
        solid_flux = np.zeros(self._D.shape[1]) if solid is None else np.concatenate(
            [solid["u"].ravel(), solid["v"].ravel()])
        for _ in range(nsub):
            conv = self._convection() if self.convection else zero
            for c in COMPONENTS:
                q = self.q[c]
                rate = self.nu * (self._lap[c] @ q.ravel()).reshape(q.shape) + force[c] + conv[c]
                q += h * rate
                q[self._walls[c]] = 0.0
            self._project(h, solid_flux)
        self._check(dt, solid_flux, nsub, cfl / nsub, visc / nsub)
        return self.monitor

    def _project(self, h: float, solid_flux: np.ndarray) -> None:
        g = self.grid
        nu_ = self._nu_faces
        flux = np.concatenate([self.q["u"].ravel(), self.q["v"].ravel()])
        rhs = (self._D @ (flux + solid_flux)) / h
        rhs[0] = 0.0
        phi = self._poisson.solve(rhs)
        corr = h * (self._G @ phi)
        self.q["u"] -= corr[:nu_].reshape(g.shape("u"))
        self.q["v"] -= corr[nu_:].reshape(g.shape("v"))
        self.p = self.rho * phi.reshape(g.shape("c"))
        if self.zero_volume_flux:
            s_v = solid_flux[nu_:].reshape(g.shape("v"))
            self.q["v"] -= (self.q["v"] + s_v).mean()

    def _check(self, dt, solid_flux, nsub, cfl, visc) -> None:
        for c in COMPONENTS:
            if not np.all(np.isfinite(self.q[c])):
                raise FluidInstability(f"fluid velocity {c} is not finite after a {dt:.3g} s step: the coupled "
                                       "run is unstable; shorten the coupling interval or coarsen the grid")
        flux = np.concatenate([self.q["u"].ravel(), self.q["v"].ravel()]) + solid_flux
        scale = max(float(np.abs(flux).max()), 1e-30)
        div = float(np.abs(self._D @ flux).max()) * float(min(self.grid.h)) / scale
        vel_max = max(float(np.abs(self.velocity(c)).max()) for c in ("u", "v"))
        cfl_end = vel_max * dt / nsub / float(min(self.grid.h))
        self.monitor = FluidMonitor(cfl=max(cfl, cfl_end), viscous=visc, divergence=div, substeps=nsub)
        if div > DIVERGENCE_LIMIT:
            raise FluidInstability(f"fluid continuity residual {div:.3g} after the projection (limit "
                                   f"{DIVERGENCE_LIMIT:g}): the pressure solve failed")
        if self.convection and cfl_end > CFL_LIMIT:
            raise FluidInstability(f"fluid CFL {cfl_end:.3g} > {CFL_LIMIT:g} at the end of a step: the flow "
                                   "accelerated beyond what the step resolves (unstable coupling)")
