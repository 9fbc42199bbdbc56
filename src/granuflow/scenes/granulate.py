"""Scene `granulate`: wet the seeds of a settled bed with liquid content L and rotate the drum.

Starts from a completed `fill` run of the same fill level (its data file is
copied into the deck). Writes the start and end states (atoms with their liquid +
bridge pairs) and a data file, which the sieve and settle scenes start from.
"""

from __future__ import annotations

from granuflow.config import Study
from granuflow.errors import DeckError
from granuflow.io.dump import DEFAULT_PAIR_KEYWORDS, pair_column_names
from granuflow.scenes import common, fill
from granuflow.scenes.base import Plan, Scene

TEMPLATE = "granulate.in.j2"
#: sieve.apertures: recorded for the analyses of this run, which bin their GSDs on the series.
READS = ("drum", "particles", "material", "liquid", "simulation.timestep", "simulation.max_rayleigh_fraction",
         "simulation.max_hertz_fraction", "simulation.skin", "simulation.thermo_interval",
         "simulation.restart_interval", "simulation.dump_interval", "sieve.apertures")

#: compute pair/gran/local keywords; with hertz/history + washino they give 33 columns.
PAIR_KEYWORDS = " ".join(DEFAULT_PAIR_KEYWORDS)
PAIR_COLUMNS = 33
ATOM_COLUMNS = "id type radius mass x y z vx vy vz omegax omegay omegaz f_surfaceLiquidContent[0]"
#: Periodic atom dumps (simulation.dump_interval), one plain file per step: Debian's LIGGGHTS has no
#: gzip, and a resumed run rewrites the same steps' files instead of appending duplicates.
SNAPSHOTS = "dumps/atoms.*.atoms"


def atom_format() -> str:
    """Atom dump format: 15 digits, so that gaps of near-contact pairs (1e-9 m) survive the round trip
    (LIGGGHTS's default %g puts some of them on the wrong side of contact, where the bridge force jumps)."""
    return " ".join(["%d", "%d"] + ["%.15g"] * (len(ATOM_COLUMNS.split()) - 2))


def pair_format() -> str:
    """dump_modify format for the pair dump: ids as integers (%.0f; %d prints garbage on doubles)."""
    names = pair_column_names(PAIR_KEYWORDS, PAIR_COLUMNS)
    return " ".join("%.0f" if n in ("id_i", "id_j", "periodic") else "%.12g" for n in names)


def prepare(study: Study, point, source, deck) -> Plan:
    src = source.manifest
    if abs(src.point.fill - point.fill) > 1e-12:
        raise DeckError(f"--from {source.dir} is a fill run at fill level {src.point.fill}, not {point.fill}")
    for section in ("drum", "particles", "material"):
        theirs = src.config.values[section]
        # the keys the fill read, and those it would have read had they been set (drum.lifters in
        # this config only: a smooth fill is not a drum with lifters)
        could = {k.partition(".")[2] for k in fill.READS if k.startswith(section + ".")} or set(study[section])
        ours = {k: v for k, v in study[section].items() if k in theirs or k in could}
        if theirs != ours:
            diff = sorted(k for k in set(theirs) | set(ours) if ours.get(k) != theirs.get(k))
            raise DeckError(f"--from {source.dir} was filled with other {section} settings ({', '.join(diff)}); "
                            "re-run the fill scene with this config")
    data = source.dir / "post" / "final.data"
    if not data.exists():
        raise DeckError(f"--from {source.dir} has no post/final.data; re-run it with `granuflow run {source.dir}`")
    drum = study["drum"]
    steps = study.granulate_steps()
    context = {
        **common.simulation(study), **common.materials(study, wall=common.drum_wall_contact(study)),
        **common.liquid_model(study.bridge_model),
        "drum_mesh": common.add_drum_mesh(study, deck),
        "bed_data": deck.add_input("bed.data", data),
        "liquid": common.fmt(point.liquid),
        "omega": common.fmt(study.omega),
        "period": common.fmt(60.0 / drum["rpm"]),
        "moving_mesh": drum["rotation"] == "moving_mesh",
        "total_steps": steps,
        "dump_interval": study["simulation"]["dump_interval"],
        "snapshots": SNAPSHOTS,
        "pair_keywords": PAIR_KEYWORDS,
        "pair_columns": PAIR_COLUMNS,
        "pair_format": pair_format(),
        "atom_columns": ATOM_COLUMNS,
        "atom_format": atom_format(),
    }
    frames = {name: {"atoms": f"post/{name}.atoms", "pairs": f"post/{name}.pairs"} for name in ("start", "final")}
    return Plan(
        template=TEMPLATE, context=context, max_steps=steps, resumable=True,
        outputs=("post/start.atoms", "post/start.pairs", "post/final.atoms", "post/final.pairs", "post/final.data"),
        frames=frames, resume_keeps=("post/start.atoms", "post/start.pairs"), step_offset=1,
        vmax_limit=common.speed_limit(study), expect={"bed_angular_velocity": study.omega},
        info={"steps": steps, "revolutions": drum["revolutions"], "omega_rad_s": study.omega,
              "snapshots": SNAPSHOTS if study["simulation"]["dump_interval"] else None,
              "rotation": drum["rotation"], "source_config_hash": src.config.hash,
              "liquid_on": f"seeds (type {common.SEEDS}) only"})


SCENE = Scene("granulate", READS, prepare, starts_from="fill", needs_liquid=True, wet=True,
              description="seeds wetted with liquid content L, drum rotated", length_key="drum.revolutions")
