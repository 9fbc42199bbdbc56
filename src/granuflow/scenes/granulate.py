"""Scene `granulate`: wet the seeds of a settled bed with liquid content L and rotate the drum.

Starts from a completed `fill` run of the same fill level (its data file is
copied into the deck). Writes the start and end states (atoms + bridge pairs),
and a data file + per-atom liquid file that the sieve and settle scenes start from.
"""

from __future__ import annotations

from pathlib import Path

from granuflow.config import Study
from granuflow.errors import DeckError
from granuflow.io.dump import DEFAULT_PAIR_KEYWORDS, pair_column_names
from granuflow.scenes import common
from granuflow.scenes.render import completed_source

TEMPLATE = "granulate.in.j2"
NEEDS_LIQUID = True

#: compute pair/gran/local keywords; with hertz/history + washino they give 33 columns.
PAIR_KEYWORDS = " ".join(DEFAULT_PAIR_KEYWORDS)
PAIR_COLUMNS = 33
ATOM_COLUMNS = "id type radius mass x y z vx vy vz omegax omegay omegaz f_surfaceLiquidContent[0]"


def atom_format() -> str:
    """Atom dump format: 15 digits, so that gaps of near-contact pairs (1e-9 m) survive the round trip
    (LIGGGHTS's default %g puts some of them on the wrong side of contact, where the bridge force jumps)."""
    return " ".join(["%d", "%d"] + ["%.15g"] * (len(ATOM_COLUMNS.split()) - 2))


def pair_format() -> str:
    """dump_modify format for the pair dump: ids as integers (%.0f; %d prints garbage on doubles)."""
    names = pair_column_names(PAIR_KEYWORDS, PAIR_COLUMNS)
    return " ".join("%.0f" if n in ("id_i", "id_j", "periodic") else "%.12g" for n in names)


def prepare(study: Study, point, source: Path | None, deck) -> dict:
    src = completed_source(source, "granulate", expect="fill")
    if abs(src["point"]["fill"] - point.fill) > 1e-12:
        raise DeckError(f"--from {source} is a fill run at fill level {src['point']['fill']}, not {point.fill}")
    for section in ("drum", "particles", "material"):
        theirs = src["config"]["values"][section]
        ours = {k: v for k, v in study[section].items() if k not in ("rpm", "revolutions", "rotation")}
        theirs = {k: v for k, v in theirs.items() if k in ours}
        if theirs != ours:
            diff = sorted(k for k in ours if theirs.get(k) != ours[k])
            raise DeckError(f"--from {source} was filled with other {section} settings ({', '.join(diff)}); "
                            "re-run the fill scene with this config")
    data = Path(source) / "post" / "final.data"
    if not data.exists():
        raise DeckError(f"--from {source} has no post/final.data; re-run it with `granuflow run {source}`")
    drum = study["drum"]
    steps = study.granulate_steps()
    context = {
        **common.simulation(study), **common.materials(study), **common.liquid_model(study),
        "drum_mesh": common.add_drum_mesh(study, deck),
        "bed_data": deck.add_input("bed.data", data),
        "liquid": common.fmt(point.liquid),
        "omega": common.fmt(study.omega),
        "period": common.fmt(60.0 / drum["rpm"]),
        "moving_mesh": drum["rotation"] == "moving_mesh",
        "total_steps": steps,
        "dump_interval": study["simulation"]["dump_interval"],
        "pair_keywords": PAIR_KEYWORDS,
        "pair_columns": PAIR_COLUMNS,
        "pair_format": pair_format(),
        "atom_columns": ATOM_COLUMNS,
        "atom_format": atom_format(),
    }
    outputs = ["post/start.atoms", "post/start.pairs", "post/final.atoms", "post/final.pairs", "post/final.data"]
    return {
        "template": TEMPLATE,
        "context": context,
        "max_steps": steps,
        "resumable": True,
        "outputs": outputs,
        "derived": ["post/final.liquid"],
        "resume_keeps": ["post/start.atoms", "post/start.pairs"],
        "vmax_limit": common.speed_limit(study),
        "info": {"steps": steps, "revolutions": drum["revolutions"], "omega_rad_s": study.omega,
                 "rotation": drum["rotation"], "source_config_hash": src["config"]["hash"],
                 "liquid_on": "seeds (type 2) only"},
    }


def finalize(run_dir: Path, manifest: dict) -> None:
    """Per-atom liquid as a LAMMPS atomfile (`variable q atomfile`): write_data drops it."""
    from granuflow.io.datafile import write_atomfile
    from granuflow.io.dump import read_state

    final = read_state(run_dir / "post" / "final.atoms")
    write_atomfile(run_dir / "post" / "final.liquid", final.id, final.liquid,
                   comment="per-atom surfaceLiquidContent (volume fraction), from final.atoms")
