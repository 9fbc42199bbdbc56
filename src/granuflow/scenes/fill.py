"""Scene `fill`: insert the dry bed (exact seed and fine counts) in the drum and let it settle.

No cohesion model: the bed is dry until the granulate scene wets the seeds.
"""

from __future__ import annotations

import math

from granuflow import physics
from granuflow.config import Study
from granuflow.geometry.drum import LIFTER_KEYS
from granuflow.scenes import common
from granuflow.scenes.base import Plan, Scene

TEMPLATE = "fill.in.j2"
#: Dry: the rotation, the liquid and the sieves do not change a fill (drum.rpm re-runs no fill).
READS = ("seed", "drum.diameter", "drum.thickness", "drum.chord_tolerance", *(f"drum.{k}" for k in LIFTER_KEYS),
         "particles", "material",
         "simulation.timestep", "simulation.max_rayleigh_fraction", "simulation.max_hertz_fraction", "simulation.skin",
         "simulation.thermo_interval", "simulation.restart_interval", "simulation.insertion_packing",
         "simulation.settle_time", "simulation.settle_speed")


def prepare(study: Study, point, source, deck) -> Plan:
    counts = study.counts(point.fill)
    sim = study["simulation"]
    chunk = sim["thermo_interval"]
    max_steps = study.settle_steps()
    # Never call the bed settled before it could have fallen from the top of the insertion region.
    top = study.insertion_top(point.fill)
    drop = top + study.radius
    min_steps = min(max_steps, int(1.5 * math.sqrt(2 * drop / physics.GRAVITY) / sim["timestep"]))
    context = {
        **common.simulation(study), **common.materials(study), **common.species(study), **common.drum_box(study),
        "drum_mesh": common.add_drum_mesh(study, deck),
        "n_fines": counts.fines, "n_seeds": counts.seeds,
        "ins_radius": common.fmt(study.insertion_radius),
        "ins_ytop": common.fmt(top),
        "seed_ins_seeds": common.engine_seed(study["seed"], f"fill:{point.fill}{point.suffix}:seeds"),
        "seed_ins_fines": common.engine_seed(study["seed"], f"fill:{point.fill}{point.suffix}:fines"),
        "seed_templates": [common.engine_seed(study["seed"], f"template:{i}{point.suffix}") for i in range(4)],
        "settle_chunk": chunk, "max_steps": max_steps, "min_steps": min_steps, "settle_speed": common.fmt(sim["settle_speed"]),
    }
    return Plan(
        template=TEMPLATE, context=context, max_steps=max_steps, resumable=True,
        outputs=("post/final.data", "post/final.atoms"),
        frames={"final": {"atoms": "post/final.atoms", "pairs": None}},
        vmax_limit=common.speed_limit(study, rotating=False),
        expect={"inserted": {"fines": counts.fines, "seeds": counts.seeds}},
        info={"fines": counts.fines, "seeds": counts.seeds, "insertion_top_y": top,
              "settle": f"stops when rms speed < {sim['settle_speed']} m/s or after {sim['settle_time']} s"})


SCENE = Scene("fill", READS, prepare, description="dry bed inserted and settled in the drum")
