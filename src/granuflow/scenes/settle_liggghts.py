"""Scene `settle`, backend `liggghts` (the default): the granulated state placed at the top of a
still-water column and left to settle, LIGGGHTS coupled both ways to the embedded coarse-grid
fluid (granuflow.fluid; docs/settling.md). Runs wherever Debian's liggghts runs.

The column is the cfdem backend's (granuflow.geometry.column: x periodic, bottom wall, water
surface at y = settle.height, bed centred in x with its top settle.placement_gap below the
surface) with **one drum slab along z** (settle.depth is not read): the fluid grid has one
cell across the periodic slab (fluid/grid.py), so tiling slabs would only repeat every granule.

The run is driven by ``granuflow.fluid.run`` (the manifest's ``run.driver``), which the
runner starts instead of the LIGGGHTS executable. The rendered run directory holds:

    in.liggghts, in.resume.liggghts   the DEM setup (fresh / from a restart file)
    in.finish.liggghts                final atoms + pairs, after the last interval
    coupling.json                     grid, fluid, schedule and stop criterion for the driver
    inputs/state.data, state.liquid   the placed state and its liquid, per atom id

Settling frames go to ``dumps/`` (``dumps/frames.csv`` lists them; post/ is cleared on a
resume, dumps/ is not); the run ends when the lowest particle surface comes within
FLOOR_CLEARANCE (one largest diameter) of the floor, or at settle.end_time. ``granuflow settle``
measures the GSD in the last frame before that (granuflow.analysis.settle).

Every check runs at render, before any file is written (`problems`): grid too fine or too coarse
for the particles, a particle CFL or drag number over the coupling's limit, a column too short
for the measurement criterion.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from granuflow import physics
from granuflow.analysis.bridges import network_from_state
from granuflow.analysis.granules import components
from granuflow.config import Study
from granuflow.errors import ConfigError, DeckError
from granuflow.fluid.coupling import DRAG_NUMBER_LIMIT, EPS_MIN, kernel_half_width
from granuflow.fluid.grid import Grid
from granuflow.geometry import column as geom
from granuflow.io.datafile import GranularData, write_atomfile, write_data
from granuflow.physics import drag as drag_laws
from granuflow.scenes import common, granulate
from granuflow.scenes.base import Plan, Scene
from granuflow.scenes.settle_cfdem import _same_source

TEMPLATE = "settle.in.j2"
FINISH_TEMPLATE = "settle_finish.in.j2"
DRIVER = "granuflow.fluid.run"
#: settle.depth, ranks, cfd_timestep are the cfdem backend's (one slab; one rank; fluid sub-steps automatic).
READS = ("drum.thickness", "particles", "material", "liquid", "simulation.timestep",
         "simulation.max_rayleigh_fraction", "simulation.max_hertz_fraction", "simulation.skin",
         "simulation.thermo_interval", "simulation.restart_interval", "sieve.apertures",
         "settle.height", "settle.width", "settle.clearance", "settle.placement_gap", "settle.water_density",
         "settle.water_viscosity", "settle.drag_model", "settle.model_type", "settle.coupling_interval",
         "settle.fluid_cell_size", "settle.kernel_width", "settle.end_time", "settle.dump_interval")
#: settle.drag_model (CFDEM's names) -> granuflow.physics.drag law
DRAG_MODELS = {"DiFeliceDrag": "difelice", "SchillerNaumannDrag": "schiller_naumann"}
#: Smallest cell in smallest particle diameters: the kernels keep the void fraction valid on any
#: grid, but a fluid finer than the smallest particle resolves nothing the unresolved model holds.
MIN_CELL_DIAMETERS = 0.5
#: The bed must span at least this many cells across, and the column this many along x:
#: otherwise all particles share one column of cells and no return flow beside the bed exists.
MIN_BED_CELLS = 2
MIN_COLUMN_CELLS = 3
#: Particle CFL: the fastest granule may move at most this fraction of the narrowest kernel (the
#: smallest particle's tent half-width, at least a cell) per coupling interval: the fluid velocity
#: and drag it feels are held over the interval and vary on that length.
PARTICLE_CFL_LIMIT = 0.5
#: The column must let the fastest granule fall for at least this many frames before it reaches the
#: floor, so that the measurement frame (the last before the floor) is not the start.
MIN_FRAMES_TO_FLOOR = 3
#: "Reaches the floor": lowest particle surface within this many largest diameters of the floor.
FLOOR_CLEARANCE_DIAMETERS = 1.0


@dataclass(frozen=True)
class Timing:
    dt: float
    every: int  # K: DEM steps per coupling interval
    dump_every: int  # steps between frames (a multiple of K)
    restart_every: int  # steps between restart files (a multiple of K; 0 = none)
    steps: int  # the run's last step (a multiple of dump_every)

    @property
    def coupling_time(self) -> float:
        return self.every * self.dt

    @property
    def dump_time(self) -> float:
        return self.dump_every * self.dt


def timing(study: Study) -> Timing:
    cfg, dt = study["settle"], study["simulation"]["timestep"]
    k = cfg["coupling_interval"]
    dump = k * max(1, round(cfg["dump_interval"] / (k * dt)))
    steps = dump * max(1, math.ceil(cfg["end_time"] / (dump * dt) - 1e-9))
    ri = study["simulation"]["restart_interval"]
    restart = k * max(1, math.ceil(ri / k)) if ri else 0
    return Timing(dt, k, dump, restart, steps)


def drag_law(cfg: dict) -> str:
    if cfg["model_type"] != "B":
        raise ConfigError(f"settle.model_type = {cfg['model_type']}: the embedded backend (liggghts) is CFDEM's "
                          "model B; allowed: B (A and Bfull: --backend cfdem)")
    if cfg["drag_model"] not in DRAG_MODELS:
        raise ConfigError(f"settle.drag_model = {cfg['drag_model']}: the embedded backend (liggghts) has "
                          f"{', '.join(DRAG_MODELS)}; allowed: those (others: --backend cfdem)")
    return DRAG_MODELS[cfg["drag_model"]]


def fluid_grid(col: geom.Column, slab: float, cell: float) -> Grid:
    """x periodic (as the column), y walled (floor and water surface), one cell across the slab."""
    return Grid.column((0.0, 0.0), (col.width, col.height), 0.0, slab, cell, periodic=(True, False))


def largest_granule(data: GranularData, liquid: np.ndarray, study: Study) -> tuple[float, float]:
    """(volume-equivalent diameter, mean density) of the largest bridge-bound cluster of the state."""
    state = data.state(liquid, periodic=(True, False, True))
    net = network_from_state(state, study.bridge_model)
    labels = components(len(state), net.i, net.j)
    vol = state.volume()
    vsum = np.bincount(labels, vol)
    big = int(np.argmax(vsum))
    return float(np.cbrt(6 * vsum[big] / np.pi)), float(state.mass[labels == big].sum() / vsum[big])


def estimates(data: GranularData, liquid: np.ndarray, study: Study, grid: Grid, law: str, t: Timing) -> dict:
    """Numbers the checks and the manifest use: the fastest granule's speed (its largest cluster as a
    solid sphere: an upper bound), particle CFL, and the drag number of the placed bed."""
    cfg = study["settle"]
    rho, mu = cfg["water_density"], cfg["water_viscosity"]
    d_v, rho_g = largest_granule(data, liquid, study)
    d = data.diameter
    v_single = drag_laws.terminal_velocity(d, data.density, law, rho_f=rho, mu=mu)
    v_fast = max(float(np.max(v_single)), float(drag_laws.terminal_velocity(d_v, rho_g, law, rho_f=rho, mu=mu)))
    reach = max(float(grid.h.min()), float(kernel_half_width(d.min(), cfg["kernel_width"])))
    # drag number of the placed bed: K_sl = sum beta / V_cell at each particle's terminal slip
    x = data.x.copy()
    vol = np.pi / 6 * d**3
    w = grid.weights(x, "c", kernel_half_width(d, cfg["kernel_width"]))
    eps = np.maximum(1.0 - (w.T @ vol).reshape(grid.shape("c")) / grid.cell_volume, EPS_MIN)
    eps_p = np.clip(w @ eps.ravel(), EPS_MIN, 1.0)
    slip = drag_laws.terminal_velocity(d, data.density, law, eps=eps_p if law == "difelice" else 1.0,
                                       rho_f=rho, mu=mu)
    beta = drag_laws.drag_beta(law, d, slip, eps_p, rho, mu)
    ksl = (w.T @ beta).reshape(grid.shape("c")) / grid.cell_volume
    rate = float((ksl / (rho * eps)).max())
    return {"v_fast": v_fast, "largest_granule_d_v": d_v, "largest_granule_density": rho_g,
            "v_terminal_max_single": float(np.max(v_single)),
            "particle_cfl": v_fast * t.coupling_time / reach, "kernel_reach": reach, "drag_rate": rate,
            "drag_number": rate * t.coupling_time, "bed_eps_min": float(eps.min())}


def problems(study: Study, data: GranularData, col: geom.Column, grid: Grid, t: Timing, est: dict | None,
             bed_bottom: float) -> list[str]:
    """Why this column, grid and coupling cannot give the settling measurement (empty: they can)."""
    cfg = study["settle"]
    out = []
    d_max, d_min = float(data.diameter.max()), float(data.diameter.min())
    h = grid.h
    if h.min() < MIN_CELL_DIAMETERS * d_min:
        out.append(f"settle.fluid_cell_size = {cfg['fluid_cell_size']:g} m: grid too fine for the particles (cells "
                   f"{h[0]:.4g} x {h[1]:.4g} m); the unresolved model needs cells >= {MIN_CELL_DIAMETERS:g} x "
                   f"the smallest diameter ({d_min:g} m); allowed: >= {MIN_CELL_DIAMETERS * d_min:.4g} m")
    ext_x, _ = geom.bed_extent(data)
    if grid.n[0] < MIN_COLUMN_CELLS or ext_x < MIN_BED_CELLS * h[0]:
        out.append(f"settle.fluid_cell_size = {cfg['fluid_cell_size']:g} m: grid too coarse for the bed ({grid.n[0]} cells "
                   f"across the column, the {ext_x:.4g} m wide bed spans {ext_x / h[0]:.2g}); the fluid needs >= "
                   f"{MIN_COLUMN_CELLS} cells across and the bed >= {MIN_BED_CELLS}; allowed: <= "
                   f"{min(ext_x / MIN_BED_CELLS, col.width / MIN_COLUMN_CELLS):.4g} m")
    if est is None:
        return out
    k = t.every
    if est["particle_cfl"] > PARTICLE_CFL_LIMIT:
        k_max = int(PARTICLE_CFL_LIMIT * est["kernel_reach"] / (est["v_fast"] * t.dt))
        out.append(f"settle.coupling_interval = {k}: particle CFL {est['particle_cfl']:.3g} > {PARTICLE_CFL_LIMIT:g} "
                   f"(the fastest granule, {est['v_fast']:.3g} m/s, crosses that much of the {est['kernel_reach']:.4g} m "
                   "narrowest kernel per "
                   f"coupling interval of {t.coupling_time:.3g} s); allowed: <= {max(k_max, 1)} steps")
    if est["drag_number"] > DRAG_NUMBER_LIMIT:
        k_max = int(DRAG_NUMBER_LIMIT / (est["drag_rate"] * t.dt))
        out.append(f"settle.coupling_interval = {k}: drag number T K_sl/(rho eps) = {est['drag_number']:.3g} > "
                   f"{DRAG_NUMBER_LIMIT:g} in the placed bed (the explicit coupling is unstable); allowed: <= "
                   f"{max(k_max, 1)} steps")
    fall = bed_bottom - FLOOR_CLEARANCE_DIAMETERS * d_max
    need = MIN_FRAMES_TO_FLOOR * t.dump_time * est["v_fast"]
    if fall < need:
        out.append(f"settle.height = {cfg['height']:g} m: column too short for the measurement (the last frame "
                   f"before the first granule reaches the floor): the fastest granule ({est['v_fast']:.3g} m/s) "
                   f"falls the {max(fall, 0):.4g} m to the floor in {max(fall, 0) / est['v_fast']:.3g} s, fewer than "
                   f"{MIN_FRAMES_TO_FLOOR} frames of {t.dump_time:.3g} s; allowed: >= {cfg['height'] + need - fall:.4g} m "
                   f"(or settle.dump_interval <= {max(fall, 0) / est['v_fast'] / MIN_FRAMES_TO_FLOOR:.3g} s)")
    return out


def plan(study: Study, data: GranularData, liquid: np.ndarray, deck, *, period: float, x_offset: float = 0.0) -> Plan:
    """The deck, coupling.json and plan for settling `data` (a drum state, periodic z with `period`).
    `x_offset` shifts the placed bed along the periodic x (the benchmark's run-to-run scatter)."""
    cfg = study["settle"]
    if np.any(data.types == common.WALL):
        raise DeckError("the source state has atoms of the wall type 3; it must hold particles only (types 1, 2)")
    if not np.any(data.types == common.FINES):
        raise DeckError("the source state has no atom of type 1; LIGGGHTS's granular models need type 1 to exist")
    law = drag_law(cfg)
    t = timing(study)
    col = geom.column(cfg["width"], cfg["height"], period, period)
    fit = geom.fit_problems(data, col, clearance=cfg["clearance"], gap=cfg["placement_gap"])
    if fit:
        raise ConfigError("\n".join(fit))
    placed = geom.drum_to_column(data, liquid, col, period=period, clearance=cfg["clearance"],
                                 gap=cfg["placement_gap"])
    state = placed.data
    if x_offset:
        state.x[:, 0] = np.mod(state.x[:, 0] + x_offset, col.width)
    grid = fluid_grid(col, period, cfg["fluid_cell_size"])
    bad = problems(study, state, col, grid, t, None, placed.bed_bottom)  # grid first: the estimates need it
    est = None if bad else estimates(state, placed.liquid, study, grid, law, t)
    bad = bad or problems(study, state, col, grid, t, est, placed.bed_bottom)
    if bad:
        raise ConfigError("\n".join(bad))

    write_data(deck.path("inputs/state.data"), state)
    write_atomfile(deck.path("inputs/state.liquid"), state.ids, placed.liquid,
                   "surfaceLiquidContent (volume fraction) per atom id")
    deck.added("inputs/state.data")
    deck.added("inputs/state.liquid")

    f = common.fmt
    d_max = float(state.diameter.max())
    rho, mu = cfg["water_density"], cfg["water_viscosity"]
    atoms_pattern, pairs_pattern = "dumps/settle.*.atoms", "dumps/settle.*.pairs"
    context = {
        **common.simulation(study), **common.materials(study), **common.liquid_model(study.bridge_model),
        "width": f(col.width), "height": f(col.height), "nx": grid.n[0], "ny": grid.n[1],
        "coupling_interval": t.every, "data_file": "inputs/state.data", "liquid_file": "inputs/state.liquid",
        "dump_every": t.dump_every, "dump_time": f(t.dump_time), "frames_index": "dumps/frames.csv",
        "atoms_pattern": atoms_pattern, "pairs_pattern": pairs_pattern,
        "atom_columns": granulate.ATOM_COLUMNS, "atom_format": granulate.atom_format(),
        "pair_keywords": granulate.PAIR_KEYWORDS, "pair_columns": granulate.PAIR_COLUMNS,
        "pair_format": granulate.pair_format(),
    }
    coupling = {
        "grid": {"lo": list(grid.lo), "hi": list(grid.hi), "zlo": grid.zlo, "zhi": grid.zhi, "n": list(grid.n),
                 "periodic": list(grid.periodic)},
        "fluid": {"rho": rho, "mu": mu, "law": law, "gravity": [0.0, -physics.GRAVITY, 0.0], "every": t.every,
                  "eps_min": EPS_MIN, "kernel": cfg["kernel_width"]},
        "timestep": t.dt, "steps": t.steps, "dump_every": t.dump_every, "restart_every": t.restart_every,
        "restart": "restart/settle.{step}.restart", "fluid_state": "restart/settle.{step}.fluid.npz",
        "frames": {"atoms": atoms_pattern.replace("*", "{step}"), "pairs": pairs_pattern.replace("*", "{step}"),
                   "index": "dumps/frames.csv"},
        "floor": {"y": 0.0, "clearance": FLOOR_CLEARANCE_DIAMETERS * d_max},
        "finish": "in.finish.liggghts", "outputs": {"frames": "post/frames.csv", "fluid": "post/fluid.npz"},
    }
    deck.add_text("coupling.json", json.dumps(coupling, indent=2, sort_keys=True) + "\n")
    from granuflow import __version__
    from granuflow.scenes.render import environment  # render imports the registry, which imports this module

    finish = environment().get_template(FINISH_TEMPLATE).render(
        **context, scene="settle", provenance=f"granuflow {__version__}, config {study.hash}")
    deck.add_text("in.finish.liggghts", finish)

    info = {
        "backend": "liggghts: LIGGGHTS (libliggghts) coupled to the embedded coarse-grid fluid, one rank; "
                   "docs/settling.md",
        "column": {"width": col.width, "height": col.height, "depth": col.depth, "copies_of_drum_slab": 1,
                   "periodic": "x, z", "bottom": "wall", "top": "lid at the water surface (closed)",
                   "x_offset": float(x_offset)},
        "bed": {"bottom": placed.bed_bottom, "top": placed.bed_top, "particles": state.n,
                "mass": float(state.mass.sum())},
        "grid": {"cells": list(grid.n), "cell_size": [float(h) for h in grid.h], "slab": period,
                 "periodic": "x", "walls": "floor, water surface"},
        "fluid": {"law": law, "drag_model": cfg["drag_model"], "model_type": "B", "density": rho, "viscosity": mu,
                  "eps_min": EPS_MIN, "kernel_diameters": cfg["kernel_width"]},
        "coupling": {"interval_steps": t.every, "time": t.coupling_time, "drag_number_limit": DRAG_NUMBER_LIMIT,
                     "particle_cfl_limit": PARTICLE_CFL_LIMIT},
        "timing": {"dt": t.dt, "steps": t.steps, "end_time": t.steps * t.dt, "dump_every": t.dump_every,
                   "dump_time": t.dump_time, "restart_every": t.restart_every},
        "estimates": est,
        "measurement": {"criterion": "the last frame before the lowest particle surface comes within "
                                     f"{FLOOR_CLEARANCE_DIAMETERS:g} largest diameter of the floor (the first granule "
                                     "reaches the floor); the last frame if none does by end_time",
                        "floor_clearance": FLOOR_CLEARANCE_DIAMETERS * d_max, "frames_index": "post/frames.csv"},
        "limitation": "one fluid cell spans the periodic slab, so no fluid passes a granule along z: a granule thinner "
                      "than the slab settles like a broadside cylinder of its width (docs/settling.md: a rigid cluster "
                      "of 93 fines settles 1.38 x one fine, 0.58 x its envelope sphere, 1.06 x the cylinder estimate)",
    }
    frame = {"atoms": atoms_pattern.replace("*", "0"), "pairs": pairs_pattern.replace("*", "0")}
    return Plan(
        template=TEMPLATE, context=context, max_steps=t.steps, resumable=bool(t.restart_every),
        outputs=("post/final.atoms", "post/final.pairs", "post/frames.csv", "post/fluid.npz"),
        frames={"start": frame, "final": {"atoms": "post/final.atoms", "pairs": "post/final.pairs"}},
        vmax_limit=20.0 * max(est["v_fast"], math.sqrt(2 * physics.GRAVITY * col.height)), info=info, driver=DRIVER)


def prepare(study: Study, point, source, deck, x_offset: float = 0.0) -> Plan:
    """The scene's prepare; `x_offset` [m] shifts the bed along x (granuflow.bench.settle's scatter)."""
    _same_source(study, point, source)
    data, liquid = source.granulated_state()
    return plan(study, data, liquid, deck, period=study["drum"]["thickness"], x_offset=x_offset)


SCENE = Scene("settle", READS, prepare, backend="liggghts", starts_from="granulate", needs_liquid=True, wet=True,
              description="granulated state settling in a still-water column (LIGGGHTS + embedded coarse-grid fluid)")
