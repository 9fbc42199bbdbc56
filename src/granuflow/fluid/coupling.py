"""LIGGGHTS (through `granuflow.engine.library`) coupled both ways to the coarse-grid fluid.

One coupling interval of K DEM steps (T = K dt):

1. gather x, v, r, m (sorted by id); void fraction eps on the grid (CIC kernel); fluid velocity
   u_f and eps interpolated to each particle with the same kernel;
2. per particle: beta = drag law(d, |u_f - v_p|, eps) and Archimedes -rho_f V g; written into
   `fix property/atom gfcpl` (beta, u_f, F_buoyancy); LIGGGHTS then applies
   F = beta (u_f - v) + F_b **every step** (fix addforce with atom variables), so the drag
   follows v within the interval;
3. `run K pre no post no`;
4. the drag impulse each particle really received is J = beta (u_f T - dx): fix addforce acts
   at post_force with the half-step velocity v_{n+1/2} = dx_n / dt, so the sum over the K
   steps is exact (the very first interval adds the half-kick of the setup's evaluation at v_0). The fluid receives -J (same kernel, positions of step 1), and its
   continuity sees the solid flux of the new positions; one fluid step of T.

So momentum passes between particles and fluid exactly (tests/fluid/test_coupling.py). The
fluid half is explicit: a dense bed relaxes the fluid at rate K_sl / (rho eps); the drag
number T max(K_sl / (rho eps)) is monitored and must stay below DRAG_NUMBER_LIMIT.

`CoupledRun` owns no deck: the caller issues the DEM setup (atoms, walls, pair style, gravity,
integrator, timestep) and then calls `setup()`, which adds the coupling fix and variables.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granuflow.errors import ConfigError, EngineError
from granuflow.fluid.grid import Grid
from granuflow.fluid.solver import COMPONENTS, FluidInstability, FluidSolver
from granuflow.physics import drag as drag_laws

FIX_ID = "gfcpl"
_GATHER = ["id", "x", "v", "f", "radius", "rmass"]
#: The explicit fluid update is stable for T K_sl/(rho eps) < 2; we stop at 1.
DRAG_NUMBER_LIMIT = 1.0
#: Void fraction floor on the grid (a cell cannot be emptier of fluid than a random close packing).
EPS_MIN = 0.3
#: Kernel half-width in particle diameters: 3 d, the old rule of cells of ~3 largest diameters.
KERNEL_DIAMETERS = 3.0

_SETUP = f"""fix {FIX_ID} all property/atom {FIX_ID} vector no no no 0. 0. 0. 0. 0. 0. 0.
variable gfcfx atom f_{FIX_ID}[1]*(f_{FIX_ID}[2]-vx)+f_{FIX_ID}[5]
variable gfcfy atom f_{FIX_ID}[1]*(f_{FIX_ID}[3]-vy)+f_{FIX_ID}[6]
variable gfcfz atom f_{FIX_ID}[1]*(f_{FIX_ID}[4]-vz)+f_{FIX_ID}[7]
fix gfcdrag all addforce v_gfcfx v_gfcfy v_gfcfz"""


def kernel_half_width(diameter, kernel: float) -> np.ndarray:
    """Each particle's tent half-width [m]: `kernel` of its diameters (Grid.weights raises it to one cell)."""
    return kernel * np.asarray(diameter, float)


@dataclass(frozen=True)
class FluidParams:
    """Fluid and coupling settings (SI). `frozen`: u_f = 0 and eps = 1 everywhere, never advanced
    (the per-particle-drag limit). `gravity` must equal the deck's `fix gravity` vector."""

    rho: float = drag_laws.WATER_DENSITY
    mu: float = drag_laws.WATER_VISCOSITY
    law: str = "difelice"
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    every: int = 50
    eps_min: float = EPS_MIN
    #: half-width of each particle's tent kernel in its own diameters (at least one cell): the
    #: volume a particle is averaged over no longer shrinks with the cell (docs/settling.md)
    kernel: float = KERNEL_DIAMETERS
    convection: bool = True
    frozen: bool = False
    buoyancy: bool = True
    #: hold the mixture's mean vertical volume flux at zero (the container's reaction); None: on
    #: when the vertical axis is periodic and gravity acts along it
    zero_volume_flux: bool | None = None

    def check(self) -> None:
        if self.law not in drag_laws.DRAG_LAWS:
            raise ConfigError(f"fluid.law '{self.law}' unknown; use one of {', '.join(drag_laws.DRAG_LAWS)}")
        if self.every < 1:
            raise ConfigError(f"fluid.every must be >= 1 DEM step, got {self.every}")
        if self.kernel < 0:
            raise ConfigError(f"fluid.kernel must be >= 0 particle diameters, got {self.kernel}")
        if not (0.0 < self.eps_min < 1.0):
            raise ConfigError(f"fluid.eps_min must be in (0, 1), got {self.eps_min}")
        if self.rho <= 0 or self.mu <= 0:
            raise ConfigError(f"fluid density and viscosity must be > 0, got {self.rho}, {self.mu}")


@dataclass
class Record:
    """One coupling interval: time at its end and the monitors."""

    step: int
    time: float
    particle_momentum: np.ndarray  # sum m v + dt/2 f (CoupledRun.particle_momentum)
    fluid_momentum: np.ndarray
    drag_impulse: np.ndarray  # total impulse the particles received from the fluid in the interval
    eps_min: float
    eps_clipped: int
    drag_number: float
    cfl: float
    divergence: float
    extra: dict = field(default_factory=dict)


class CoupledRun:
    """Couple a LIGGGHTS `Library` instance to a `FluidSolver` on `grid`."""

    def __init__(self, lmp, grid: Grid, params: FluidParams = FluidParams(), dt: float | None = None):
        params.check()
        self.lmp, self.grid, self.params = lmp, grid, params
        zvf = params.zero_volume_flux
        if zvf is None:
            zvf = bool(grid.periodic[1] and params.gravity[1] != 0.0)
        self.fluid = FluidSolver(grid, params.rho, params.mu, convection=params.convection, zero_volume_flux=zvf)
        self.dt = dt
        self.step = 0
        self.records: list[Record] = []
        self.state: dict[str, np.ndarray] = {}
        self._setup_done = False
        self._started = False
        self._kernel: tuple = (None, None, {})  # (positions, radii, weights on grids u, v, c) of one state

    # ----------------------------------------------------------------- setup
    def setup(self) -> None:
        """Add the coupling fix + addforce, `run 0`, read the state."""
        self.lmp.commands(_SETUP)
        self.lmp.run(0)
        if self.dt is None:
            self.dt = float(self.lmp.get_global("dt"))
        self.step = int(self.lmp.get_global("ntimestep"))
        self.box = (np.array(self.lmp.get_global("boxlo")), np.array(self.lmp.get_global("boxhi")))
        self.state = self.lmp.gather(_GATHER)
        self._check_inside(self.state["x"])
        self._update_eps(self.state)
        self._setup_done = True

    def _check_inside(self, x) -> None:
        g = self.grid
        lo = np.array([*g.lo, g.zlo]) - 1e-12
        hi = np.array([*g.hi, g.zhi]) + 1e-12
        out = np.any((x < lo) | (x > hi), axis=1)
        if out.any():
            raise EngineError(f"{int(out.sum())} particles lie outside the fluid grid "
                              f"(x,y {g.lo}..{g.hi}, z {g.zlo}..{g.zhi}): the grid must cover the DEM box")

    # ----------------------------------------------------------------- particle <-> grid
    def _update_eps(self, st) -> None:
        if self.params.frozen:
            self.fluid.eps[:] = 1.0
            self._clipped = 0
            return
        vol = 4.0 / 3.0 * np.pi * st["radius"] ** 3
        w = self._weights(st)["c"]
        phi = (w.T @ vol).reshape(self.grid.shape("c")) / self.grid.cell_volume
        eps = 1.0 - phi
        self._clipped = int((eps < self.params.eps_min).sum())
        self.fluid.eps = np.maximum(eps, self.params.eps_min)

    def half_width(self, radius) -> np.ndarray:
        return kernel_half_width(2.0 * np.asarray(radius, float), self.params.kernel)

    def _weights(self, st) -> dict:
        """Kernel weights of the particles at ``st``'s positions on the u, v and cell-centre grids,
        built once per state: the end of one interval (eps, solid flux) is the start of the next."""
        x, radius, cached = self._kernel
        if x is not st["x"] or radius is not st["radius"]:
            cached = self._kernel_weights(st["x"], st["radius"])
            self._kernel = (st["x"], st["radius"], cached)
        return cached

    def _kernel_weights(self, x, radius) -> dict:
        half = self.half_width(radius)
        return {g: self.grid.weights(x, g, half) for g in ("u", "v", "c")}

    def fluid_at(self, x, radius, st=None):
        """(u_f per particle (n, 3), eps per particle, kernel weights per component); ``st``: the state
        these positions are from (its weights are reused)."""
        w = self._weights(st) if st is not None else self._kernel_weights(x, radius)
        weights = {c: w["c" if c == "w" else c] for c in COMPONENTS}
        if self.params.frozen:
            return np.zeros((len(x), 3)), np.ones(len(x)), weights
        uf = np.stack([weights[c] @ self.fluid.velocity(c).ravel() for c in COMPONENTS], axis=1)
        eps_p = weights["w"] @ self.fluid.eps.ravel()
        return uf, eps_p, weights

    def _solid_flux(self, st) -> dict:
        vol = 4.0 / 3.0 * np.pi * st["radius"] ** 3
        out = {}
        for k, c in enumerate(("u", "v")):
            w = self._weights(st)[c]
            s = (w.T @ (vol * st["v"][:, k])).reshape(self.grid.shape(c)) / self.grid.cell_volume
            s[self.grid.wall_mask(c)] = 0.0  # particles do not cross walls
            out[c] = s
        return out

    def _displacement(self, x0, x1) -> np.ndarray:
        dx = x1 - x0
        lo, hi = self.box
        length = hi - lo
        periodic = np.array([*self.grid.periodic, True])
        dx[:, periodic] -= length[periodic] * np.round(dx[:, periodic] / length[periodic])
        return dx

    def particle_momentum(self, st=None) -> np.ndarray:
        """Sum of m v_(n+1/2) = m v + dt/2 f: the velocity-Verlet momentum that already holds the
        half-kick of the last force evaluation (whose drag impulse the fluid has received)."""
        st = self.state if st is None else st
        return (st["rmass"][:, None] * st["v"] + 0.5 * self.dt * st["f"]).sum(axis=0)

    # ----------------------------------------------------------------- restart
    def save(self, path) -> None:
        """The fluid state at the current coupling step (q, p, eps, step) as an .npz written
        atomically: a LIGGGHTS restart file of the same step plus this file resume the run."""
        import os
        from pathlib import Path

        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, step=np.int64(self.step), nx=np.int64(self.grid.n[0]), ny=np.int64(self.grid.n[1]),
                 p=self.fluid.p, eps=self.fluid.eps, **{f"q_{c}": self.fluid.q[c] for c in COMPONENTS})
        os.replace(tmp, path)

    def restore(self, path) -> None:
        """Load a state written by `save` at the LIGGGHTS step `setup()` found (the restart's step).
        The next interval re-does LIGGGHTS's setup (`run pre yes`), whose force evaluation gives the
        first half-kick: it is accounted as at a fresh start (docs/settling.md, restart)."""
        if not self._setup_done:
            raise EngineError("CoupledRun.restore needs setup() first (it checks the restart's step)")
        with np.load(path) as z:
            if int(z["step"]) != self.step:
                raise EngineError(f"fluid state {path} is of step {int(z['step'])}, LIGGGHTS restarted at step "
                                  f"{self.step}: they must come from the same coupling step")
            if (int(z["nx"]), int(z["ny"])) != tuple(self.grid.n):
                raise EngineError(f"fluid state {path} is on a {int(z['nx'])} x {int(z['ny'])} grid, this run's "
                                  f"grid is {self.grid.n[0]} x {self.grid.n[1]}: re-render or start fresh")
            for c in COMPONENTS:
                self.fluid.q[c] = np.array(z[f"q_{c}"])
            self.fluid.p = np.array(z["p"])
        self._update_eps(self.state)  # eps follows from the particles (identical to the saved one)
        self._started = False

    # ----------------------------------------------------------------- the loop
    def advance(self, intervals: int, observe=None, *, commands=(), post: bool = False) -> list[Record]:
        """Run `intervals` coupling intervals of `params.every` DEM steps; `observe(run, state)` may
        return a dict stored in Record.extra. `commands`: LIGGGHTS commands issued before each
        interval's run in the same round trip (e.g. thermo variables); `post`: LIGGGHTS's run summary
        (timings, dangerous neighbour builds) after the last interval."""
        if not self._setup_done:
            self.setup()
        p = self.params
        k = p.every
        T = k * self.dt
        g_vec = np.array(p.gravity, float)
        for n_done in range(intervals):
            st = self.state
            if len(st["id"]) == 0:
                raise EngineError("no particles left in the coupled run")
            d = 2.0 * st["radius"]
            vol = np.pi / 6.0 * d**3
            uf, eps_p, weights = self.fluid_at(st["x"], st["radius"], st)
            slip = np.linalg.norm(uf - st["v"], axis=1)
            beta = drag_laws.drag_beta(p.law, d, slip, eps_p, p.rho, p.mu)
            fb = (-p.rho * vol)[:, None] * g_vec[None, :] if p.buoyancy else np.zeros((len(d), 3))
            values = np.column_stack([beta, uf, fb])
            ids_before = st["id"]
            # the first run re-does the setup so that its first half-kick already carries the drag
            first = not self._started
            res = self.lmp.call([("scatter_fix", (FIX_ID, values), {}),
                                 *([("command", (list(commands),), {})] if commands else []),
                                 ("run", (k,), {"pre": first, "post": post and n_done == intervals - 1}),
                                 ("gather", (_GATHER,), {})])
            self._started = True
            new = res[-1]
            if len(new["id"]) != len(ids_before) or np.any(new["id"] != ids_before):
                raise EngineError(f"the particle set changed during a coupling interval ({len(ids_before)} -> "
                                  f"{len(new['id'])} atoms): lost atoms or insertion are not supported here")
            dx = self._displacement(st["x"], new["x"])
            impulse = beta[:, None] * (uf * T - dx)  # exactly what fix addforce applied for the drag
            if first:  # the setup's force evaluation (at v_0) gives the first half-kick
                impulse += 0.5 * self.dt * beta[:, None] * (uf - st["v"])
            drag_number = 0.0
            if not p.frozen:
                force = {}
                for j, c in enumerate(COMPONENTS):
                    src = -(weights[c].T @ impulse[:, j]).reshape(self.fluid.q[c].shape)
                    force[c] = src / (p.rho * self.grid.cell_volume * T)
                ksl = (weights["w"].T @ beta).reshape(self.grid.shape("c")) / self.grid.cell_volume
                drag_number = float(T * (ksl / (p.rho * self.fluid.eps)).max())
                if drag_number > DRAG_NUMBER_LIMIT:
                    raise FluidInstability(
                        f"drag number T K_sl/(rho eps) = {drag_number:.3g} > {DRAG_NUMBER_LIMIT:g}: the fluid "
                        f"relaxes faster than the coupling interval ({k} steps, {T:.3g} s); couple more often")
                self._update_eps(new)
                mon = self.fluid.step(T, force, self._solid_flux(new))
            else:
                mon = self.fluid.monitor
            self.step += k
            self.state = new
            pm = self.particle_momentum(new)
            rec = Record(self.step, self.step * self.dt, pm, self.fluid.momentum(), impulse.sum(axis=0),
                         float(self.fluid.eps.min()), self._clipped, drag_number, mon.cfl, mon.divergence)
            if observe is not None:
                rec.extra = observe(self, new) or {}
            self.records.append(rec)
        return self.records[-intervals:]
