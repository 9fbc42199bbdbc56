"""Scene `settle`, backend `cfdem`: the granulated state settling in a still-water column, as a
CFDEM case (cfdemSolverPiso + LIGGGHTS) for a machine that has CFDEM.

Layout (CFDEM's settlingTestMPI tutorial): ``CFD/`` (0/, constant/, system/), ``DEM/in.liggghts_run``
with the placed state in ``DEM/inputs/``, ``Allrun.sh`` and ``parCFDDEMrun.sh``. Every path in the
DEM deck is relative to ``CFD/``, where CFDEM runs. The run directory's ``in.liggghts`` (which every
granuflow deck has) is the same deck as ``DEM/in.liggghts_run``. `granuflow check-case DIR`
validates the case offline (granuflow.cfdem.check); docs/settling-cfdem.md says what it holds.

`prepare` reads the granulate run's `post/final.data` and the liquid of `post/final.atoms`; `plan`
does the work from in-memory arrays. Every check runs before any file is written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granuflow import physics
from granuflow.config import Study
from granuflow.errors import ConfigError, DeckError
from granuflow.geometry import column as geom
from granuflow.io.datafile import GranularData, write_atomfile, write_data
from granuflow.scenes import common, granulate
from granuflow.scenes.base import Plan, Scene

#: Rendered as the run directory's in.liggghts (by render.write_run) and as DEM/in.liggghts_run.
TEMPLATE = "settle/DEM/in.liggghts_run.j2"
DECK = "DEM/in.liggghts_run"
#: The case's other files: template under templates/cfdem/settle/ -> file in the run directory.
CASE_FILES = tuple(f"CFD/0/{f}" for f in ("U", "p", "rho", "voidfraction", "Ksl", "Us")) + tuple(
    f"CFD/constant/{f}" for f in ("couplingProperties", "liggghtsCommands", "transportProperties", "g",
                                  "turbulenceProperties")) + tuple(
    f"CFD/system/{f}" for f in ("blockMeshDict", "controlDict", "fvSchemes", "fvSolution", "decomposeParDict")) + (
    "Allrun.sh", "parCFDDEMrun.sh")
#: sieve.apertures: recorded for the settling GSD, binned on the study's series.
READS = ("drum.thickness", "particles", "material", "liquid", "simulation.timestep",
         "simulation.max_rayleigh_fraction", "simulation.max_hertz_fraction", "simulation.skin",
         "simulation.thermo_interval", "simulation.restart_interval", "sieve.apertures", "engine.launcher", "settle")
#: The `divided` void fraction spreads a particle over 29 points within its radius: a cell must hold
#: several diameters (CFDEM's documentation: ~3) for the cell's void fraction to mean anything.
MIN_CELL_DIAMETERS = 3.0
#: dividedProps alphaMin, as the tutorial: the void fraction is clipped there in a dense cell.
ALPHA_MIN = 0.3
#: OpenFOAM time directory names: timeFormat general with this precision.
TIME_PRECISION = 8
DEM_IN = "../DEM"  # the DEM directory seen from CFD/, where CFDEM runs


@dataclass(frozen=True)
class Timing:
    """DEM steps, coupling and CFD time step of the case (all whole numbers of each other)."""

    dt: float  # DEM timestep [s]
    coupling_interval: int  # DEM steps per coupling
    substeps: int  # CFD steps per coupling
    dump_couplings: int  # couplings between dumps
    couplings: int  # couplings in the run

    @property
    def coupling_time(self) -> float:
        return self.coupling_interval * self.dt

    @property
    def delta_t(self) -> float:
        return self.coupling_time / self.substeps

    @property
    def dump_every(self) -> int:
        return self.dump_couplings * self.coupling_interval

    @property
    def steps(self) -> int:
        return self.couplings * self.coupling_interval

    @property
    def end_time(self) -> float:
        return self.couplings * self.coupling_time


def _k(cfg: dict, key: str) -> str:
    return f"settle.{key} = {cfg[key]:g}"


def timing(study: Study) -> Timing:
    """The case's timing from the config; ConfigError naming the key if deltaT does not fit."""
    cfg, dt = study["settle"], study["simulation"]["timestep"]
    n = cfg["coupling_interval"]
    tc = n * dt
    ratio = tc / cfg["cfd_timestep"]
    k = round(ratio)
    if ratio < 1 - 1e-9 or abs(ratio - k) > 1e-9 * ratio:
        raise ConfigError(f"{_k(cfg, 'cfd_timestep')} s: does not divide the coupling time "
                          f"(settle.coupling_interval x simulation.timestep = {n} x {dt:g} s = {tc:g} s); "
                          f"allowed: {tc:g} s / k for a whole k >= 1 (CFDEM stops otherwise)")
    dump = max(1, round(cfg["dump_interval"] / tc))
    couplings = dump * max(1, math.ceil(cfg["end_time"] / (dump * tc) - 1e-9))
    return Timing(dt=dt, coupling_interval=n, substeps=k, dump_couplings=dump, couplings=couplings)


def cells(length: float, cell: float) -> int:
    """The largest number of equal cells along `length` that are not smaller than `cell`."""
    return int(math.floor(length / cell + 1e-9))


def mesh_problems(study: Study, col: geom.Column, d_max: float) -> list[str]:
    """Cell size against the void-fraction limit, cells per axis, ranks per cell column."""
    cfg = study["settle"]
    out = []
    if cfg["cell_size"] < MIN_CELL_DIAMETERS * d_max:
        out.append(f"{_k(cfg, 'cell_size')} m: below the `divided` void-fraction limit; allowed: >= "
                   f"{MIN_CELL_DIAMETERS:g} x the largest particle diameter ({d_max:g} m) = "
                   f"{MIN_CELL_DIAMETERS * d_max:g} m")
        return out
    for key, length in (("width", col.width), ("height", col.height), ("depth", col.depth)):
        if cells(length, cfg["cell_size"]) < 1:
            out.append(f"settle.{key} = {length:g} m (as meshed): holds no cell of settle.cell_size = "
                       f"{cfg['cell_size']:g} m; allowed: >= {cfg['cell_size']:g} m")
    nx = cells(col.width, cfg["cell_size"])
    if not out and cfg["ranks"] > nx:
        out.append(f"settle.ranks = {cfg['ranks']}: the mesh is split along x into one slab per rank, and has "
                   f"{nx} cells along x; allowed: <= {nx}")
    if cfg["ranks"] > 1 and study["engine"]["launcher"] == "none":
        out.append(f"settle.ranks = {cfg['ranks']} with engine.launcher = none: a parallel run needs mpirun or "
                   "srun; allowed: ranks = 1, or launcher mpirun | srun")
    return out


def _patches(col: geom.Column) -> list[dict]:
    """blockMesh patches of the column (vertex numbering of CFD/system/blockMeshDict)."""
    f = common.fmt
    w, d = col.width, col.depth

    def cyc(name, nbr, face, sep):
        return {"name": name, "type": "cyclic", "kind": "cyclic", "neighbour": nbr, "face": face,
                "separation": [f(s) for s in sep]}
    return [
        {"name": "bottom", "type": "wall", "kind": "wall", "face": (1, 5, 4, 0)},
        {"name": "top", "type": "patch", "kind": "open", "face": (3, 7, 6, 2)},
        cyc("left", "right", (0, 4, 7, 3), (w, 0, 0)), cyc("right", "left", (2, 6, 5, 1), (-w, 0, 0)),
        cyc("back", "front", (0, 3, 2, 1), (0, 0, d)), cyc("front", "back", (4, 5, 6, 7), (0, 0, -d)),
    ]


def force_models(cfg: dict) -> list[str]:
    """CFDEM forceModels: drag + Archimedes (buoyancy; cfdemSolverPiso's p has no hydrostatic part);
    modelType A and Bfull also need gradPForce and viscForce (CFDEM stops otherwise)."""
    extra = ["gradPForce", "viscForce"] if cfg["model_type"] in ("A", "Bfull") else []
    return [cfg["drag_model"], *extra, "Archimedes"]


def time_name(t: float) -> str:
    """OpenFOAM's name of time directory t (timeFormat general)."""
    return f"{t:.{TIME_PRECISION}g}"


def plan(study: Study, data: GranularData, liquid: np.ndarray, deck, *, period: float) -> Plan:
    """Case files and plan for settling `data` (a drum state, periodic z with `period`)."""
    cfg = study["settle"]
    if np.any(data.types == common.WALL):
        raise DeckError("the source state has atoms of the wall type 3; it must hold particles only (types 1, 2)")
    if not np.any(data.types == common.FINES):
        raise DeckError("the source state has no atom of type 1; LIGGGHTS's granular models need type 1 to exist")
    # Every check before any file is written.
    t = timing(study)
    col = geom.column(cfg["width"], cfg["height"], cfg["depth"], period)
    d_max = float(data.diameter.max())
    problems = mesh_problems(study, col, d_max) + geom.fit_problems(
        data, col, clearance=cfg["clearance"], gap=cfg["placement_gap"])
    if problems:
        raise ConfigError("\n".join(problems))
    placed = geom.drum_to_column(data, liquid, col, period=period, clearance=cfg["clearance"],
                                 gap=cfg["placement_gap"])
    n = [cells(length, cfg["cell_size"]) for length in (col.width, col.height, col.depth)]

    write_data(deck.path("DEM/inputs/state.data"), placed.data)
    write_atomfile(deck.path("DEM/inputs/state.liquid"), placed.data.ids, placed.liquid,
                   "surfaceLiquidContent (volume fraction) per atom id")
    deck.added("DEM/inputs/state.data")
    deck.added("DEM/inputs/state.liquid")

    f = common.fmt
    rho, mu = cfg["water_density"], cfg["water_viscosity"]
    context = {
        **common.simulation(study), **common.materials(study), **common.liquid_model(study.bridge_model),
        # DEM deck
        "ranks": cfg["ranks"], "copies": col.copies, "height": f(col.height),
        "data_file": f"{DEM_IN}/inputs/state.data", "liquid_file": f"{DEM_IN}/inputs/state.liquid",
        "coupling_interval": t.coupling_interval, "dump_every": t.dump_every, "dump_time": f(t.dump_every * t.dt),
        "atoms_pattern": f"{DEM_IN}/post/settle.*.atoms", "pairs_pattern": f"{DEM_IN}/post/settle.*.pairs",
        "atom_columns": granulate.ATOM_COLUMNS, "atom_format": granulate.atom_format(),
        "pair_keywords": granulate.PAIR_KEYWORDS, "pair_columns": granulate.PAIR_COLUMNS,
        "pair_format": granulate.pair_format(),
        # CFD case
        "patches": _patches(col), "width": f(col.width), "depth": f(col.depth),
        "nx": n[0], "ny": n[1], "nz": n[2],
        "cell_x": f"{col.width / n[0]:.6g}", "cell_y": f"{col.height / n[1]:.6g}", "cell_z": f"{col.depth / n[2]:.6g}",
        "cell_ratio": f"{min(col.width / n[0], col.height / n[1], col.depth / n[2]) / d_max:.3g} largest diameters",
        "rho_water": f(rho), "mu_water": f(mu), "nu_water": f(mu / rho),
        "g_vector": [f(0.0), f(-physics.GRAVITY), f(0.0)],
        "model_type": cfg["model_type"], "drag_model": cfg["drag_model"], "force_models": force_models(cfg),
        "coupling_time": f(t.coupling_time), "alpha_min": f(ALPHA_MIN), "liggghts_path": f"{DEM_IN}/in.liggghts_run",
        "end_time": f(t.end_time), "delta_t": f(t.delta_t), "substeps": t.substeps, "couplings": t.couplings,
        "write_every": t.dump_couplings * t.substeps, "time_precision": TIME_PRECISION,
        "launcher": study["engine"]["launcher"],
    }
    from granuflow import __version__
    from granuflow.scenes.render import environment  # render imports the registry, which imports this module

    env = environment("cfdem")
    full = {**context, "scene": "settle", "provenance": f"granuflow {__version__}, config {study.hash}"}
    deck.add_text(DECK, env.get_template(TEMPLATE).render(**full, resume=False))
    for rel in CASE_FILES:
        path = deck.add_text(rel, env.get_template(f"settle/{rel}.j2").render(**full))
        if rel.endswith(".sh"):
            path.chmod(0o755)

    steps = list(range(0, t.steps + 1, t.dump_every))
    frame = lambda s: {"atoms": f"DEM/post/settle.{s}.atoms", "pairs": f"DEM/post/settle.{s}.pairs"}  # noqa: E731
    frames = {"start": frame(0), **{f"t{s * t.dt:.4f}": frame(s) for s in steps[1:-1]}, "final": frame(steps[-1])}
    end = time_name(t.end_time)
    info = {
        "backend": "cfdem: run ./Allrun.sh where CFDEM is installed; validate with `granuflow check-case DIR`",
        "column": {"width": col.width, "height": col.height, "depth": col.depth, "copies_of_drum_slab": col.copies,
                   "periodic": "x, z", "bottom": "wall", "top": "open (totalPressure p0 = 0)"},
        "bed": {"bottom": placed.bed_bottom, "top": placed.bed_top, "particles": placed.data.n},
        "mesh": {"cells": n, "cell_size": [col.width / n[0], col.height / n[1], col.depth / n[2]]},
        "coupling": {"interval_steps": t.coupling_interval, "time": t.coupling_time, "cfd_deltaT": t.delta_t,
                     "cfd_steps_per_coupling": t.substeps},
        "models": {"modelType": cfg["model_type"], "forceModels": force_models(cfg), "voidFractionModel": "divided",
                   "momCoupleModels": ["implicitCouple"], "implForceDEM": False},
        "water": {"density": rho, "viscosity": mu, "nu": mu / rho},
        "end_time": t.end_time, "dem_steps": t.steps, "ranks": cfg["ranks"],
    }
    return Plan(
        template=TEMPLATE, context=context, max_steps=t.steps, resumable=False,
        outputs=(frame(steps[-1])["atoms"], frame(steps[-1])["pairs"], *(f"CFD/{end}/{fld}" for fld in
                                                                         ("U", "p", "voidfraction"))),
        frames=frames, info=info)


def _same_source(study: Study, point, source) -> None:
    """The granulate run was made with this study's particles, material, liquid and slab, at this point."""
    src = source.manifest
    if (src.point.fill, src.point.liquid) != (point.fill, point.liquid):
        raise DeckError(f"--from {source.dir} is a granulate run at fill {src.point.fill}, liquid {src.point.liquid}, "
                        f"not fill {point.fill}, liquid {point.liquid}")
    theirs = src.config.values
    diff = [f"{section}.{k}" for section in ("particles", "material", "liquid")
            for k in sorted(set(theirs.get(section, {})) | set(study[section]))
            if theirs.get(section, {}).get(k) != study[section].get(k)]
    if theirs.get("drum", {}).get("thickness") != study["drum"]["thickness"]:
        diff.append("drum.thickness")
    if diff:
        raise DeckError(f"--from {source.dir} was granulated with other settings ({', '.join(diff)}); "
                        "re-run the granulate scene with this config")


def prepare(study: Study, point, source, deck) -> Plan:
    _same_source(study, point, source)
    data, liquid = source.granulated_state()
    return plan(study, data, liquid, deck, period=study["drum"]["thickness"])


SCENE = Scene("settle", READS, prepare, backend="cfdem", starts_from="granulate", needs_liquid=True, wet=True,
              description="granulated state settling in a still-water column (CFDEM case, checked offline)")
