"""Scene `sieve`: the granulated state placed on a mesh-sieve stack and shaken (study section "Sieving").

`prepare` reads the granulate run's `post/final.data` and the liquid of `post/final.atoms`;
`plan` does the work from in-memory arrays, so tests can sieve hand-made states.
See docs/sieving.md for the choices (axis mapping, tiling, levels, shaking modes).
"""

from __future__ import annotations

import math

import numpy as np

from granuflow import physics
from granuflow.analysis.pipeline import largest_cluster_size
from granuflow.config import Study
from granuflow.errors import DeckError
from granuflow.geometry import placement
from granuflow.geometry import sieve as geom
from granuflow.io.datafile import GranularData, write_atomfile, write_data
from granuflow.scenes import common
from granuflow.scenes.base import Plan, Scene

TEMPLATE = "sieve.in.j2"
READS = ("seed", "drum.thickness", "particles", "material", "liquid", "simulation.timestep",
         "simulation.max_rayleigh_fraction", "simulation.max_hertz_fraction", "simulation.skin",
         "simulation.thermo_interval", "simulation.restart_interval", "sieve")
G = physics.GRAVITY


def shaking(cfg: dict) -> dict:
    """Amplitude, angular frequency and derived values for Fr_s = A omega^2 / g."""
    a = cfg["amplitude"]
    omega = float(physics.sieve_angular_frequency(cfg["froude"], a, G))
    frequency = omega / (2 * math.pi)
    return {"amplitude": a, "omega": omega, "period": 1 / frequency, "frequency": frequency,
            "accel": a * omega**2, "v0": a * omega, "froude": float(physics.sieve_froude(a, frequency, G))}


def choose_apertures(cfg: dict, bound: float | None) -> tuple[list[float], list[float]]:
    """(kept, skipped): skip sieves with aperture >= bound except the smallest of them (a guard)."""
    aps = sorted(cfg["apertures"], reverse=True)
    if bound is None or not cfg["skip_unreachable"]:
        return aps, []
    above = [a for a in aps if a >= bound]
    keep_from = len(above) - 1 if above else 0
    return aps[keep_from:], aps[:keep_from]


def plan(study: Study, data: GranularData, liquid: np.ndarray, deck, *, period: float, seed_tag: str = "",
         rigid_clumps=()) -> dict:
    """Meshes, state files and template context for sieving `data` (a drum state, periodic z).

    rigid_clumps: lists of source ids each integrated as one rigid body (in every copy of the slab).
    """
    cfg = study["sieve"]
    if np.any(data.types == common.WALL):
        raise DeckError("the source state has atoms of the wall type 3; it must hold particles only (types 1, 2)")
    if not np.any(data.types == common.FINES):
        raise DeckError("the source state has no atom of type 1; LIGGGHTS's granular models need type 1 to exist")
    bound = largest_cluster_size(data.state(liquid), study.bridge_model)
    kept, skipped = choose_apertures(cfg, bound)
    shake = shaking(cfg)
    d_max = float(data.diameter.max())
    margin = cfg["level_margin"]
    if margin <= shake["amplitude"] + d_max / 2 or margin >= cfg["spacing"] / 2:
        raise DeckError(f"sieve.level_margin = {margin} m must exceed amplitude + largest radius "
                        f"({shake['amplitude'] + d_max / 2:.4g} m) and stay below spacing/2; change it")

    copies = geom.cell_periods(kept, period, cfg["wire_tolerance"])
    ly = copies * period
    lx = placement.cell_x(data, ly, cfg["x_clearance"])
    n = len(kept)
    spacing = cfg["spacing"]
    z_top = n * spacing  # pan at z = 0
    plates = geom.layout(kept, lx, ly, z_top, spacing=spacing, tolerance=cfg["wire_tolerance"])
    zlo = -spacing / 2
    rng = np.random.default_rng(common.engine_seed(study["seed"], f"sieve:offset{seed_tag}"))
    offset = (rng.uniform(0, lx), rng.uniform(0, ly)) if cfg["random_offset"] else (0.0, 0.0)
    bed_height = float((data.x[:, 1] + data.radius).max() - (data.x[:, 1] - data.radius).min())
    lid_z = z_top + max(spacing, cfg["placement_gap"] + bed_height + d_max + 4 * shake["amplitude"])
    zhi = lid_z + spacing / 4
    placed = placement.drum_to_sieve(data, liquid, period=period, copies=copies, lx=lx, z_plate=z_top,
                                     gap=cfg["placement_gap"], offset=offset, zlo=zlo, zhi=zhi)

    meshes = []
    for p in plates:
        meshes.append({"id": p.name, "file": deck.add_mesh(p.name, geom.plate_mesh(p, lx, ly)),
                       "aperture": p.aperture})
    levels = []
    for i, p in enumerate(plates):  # top first; the level of plate i reaches up to the plate above
        upper = zhi if i == 0 else plates[i - 1].z - margin
        lower = zlo if p.aperture == 0 else p.z - margin
        levels.append({"id": f"lvl_{p.name}", "aperture": p.aperture, "zlo": common.fmt(lower),
                       "zhi": common.fmt(upper), "z_plate": p.z})
    write_data(deck.path("inputs/state.data"), placed.data)
    write_atomfile(deck.path("inputs/state.liquid"), placed.data.ids, placed.liquid,
                   "surfaceLiquidContent (volume fraction) per atom id")
    deck.added("inputs/state.data")
    deck.added("inputs/state.liquid")

    sim = study["simulation"]
    dt = sim["timestep"]
    chunk = max(1, round(cfg["check_interval"] / dt))
    max_steps = chunk * max(1, math.ceil(cfg["time_limit"] / (chunk * dt)))
    # Restarts fall on level checks. LIGGGHTS's fix rigid has no restart: clumped beds start over.
    resumable = bool(sim["restart_interval"]) and not rigid_clumps
    restart_every = chunk * max(1, math.ceil(sim["restart_interval"] / chunk)) if resumable else 0
    total_mass = float(placed.data.mass.sum())
    context = {
        **common.simulation(study), **common.materials(study), **common.liquid_model(study.bridge_model),
        "shaking": cfg["shaking"], "froude": common.fmt(shake["froude"]),
        "amplitude": common.fmt(shake["amplitude"]), "omega": common.fmt(shake["omega"]),
        "period": common.fmt(shake["period"]), "accel": common.fmt(shake["accel"]), "v0": shake["v0"],
        "data_file": "inputs/state.data", "liquid_file": "inputs/state.liquid",
        "meshes": meshes, "lid_z": common.fmt(lid_z), "levels": levels, "below": common.fmt(margin),
        "chunk": chunk, "max_steps": max_steps, "min_steps": round(cfg["min_time"] / dt),
        "steady_mass": common.fmt(cfg["steady_mass_fraction"] * total_mass),
        "steady_checks": cfg["steady_checks"], "dump_every": cfg["dump_interval"], "restart_every": restart_every,
        "rigid_clumps": [[int(i) + c * int(data.ids.max()) for i in ids]
                         for c in range(copies) for ids in rigid_clumps],
    }
    info = {
        "apertures_kept_mm": [a * 1e3 for a in kept],
        "apertures_skipped_mm": [a * 1e3 for a in skipped],
        "skip_reason": (f"largest bridge-bound cluster passes <= {bound * 1e3:.3f} mm (middle side of its "
                        "bounding box); sieves >= that are skipped except the smallest (guard)")
        if skipped else "none skipped",
        "cluster_bound_mm": bound * 1e3 if math.isfinite(bound) else None,
        "cell": {"lx": lx, "ly": ly, "copies_of_drum_slab": copies, "offset": list(placed.offset)},
        "plates": [p.as_dict() for p in plates],
        "levels": [{k: (float(v) if k in ("zlo", "zhi") else v) for k, v in lev.items()} for lev in levels],
        "shaking": {**shake, "mode": cfg["shaking"], "axes": "x, y, z in phase"},
        "particles": placed.data.n, "total_mass": total_mass, "lid_z": lid_z,
        "steady": (f"steady when < {cfg['steady_mass_fraction']} of the mass changes level per "
                   f"{cfg['check_interval']} s check for {cfg['steady_checks']} checks in a row, after "
                   f"{cfg['min_time']} s; else time limit {cfg['time_limit']} s"),
        "not_written": "no pair dumps; meshes static in inertial_force mode",
    }
    return Plan(
        template=TEMPLATE, context=context, max_steps=max_steps, resumable=resumable,
        outputs=("post/final.atoms", "post/levels.txt"), resume_keeps=("post/levels.txt",) if resumable else (),
        frames={"final": {"atoms": "post/final.atoms", "pairs": None}},
        vmax_limit=50.0 * max(shake["v0"], math.sqrt(2 * G * (lid_z - zlo))), info=info)


def prepare(study: Study, point, source, deck) -> Plan:
    data, liquid = source.granulated_state()
    return plan(study, data, liquid, deck, period=study["drum"]["thickness"], seed_tag=point.suffix)


SCENE = Scene("sieve", READS, prepare, starts_from="granulate", needs_liquid=True, wet=True,
              description="granulated state shaken on a stack of mesh sieves")
