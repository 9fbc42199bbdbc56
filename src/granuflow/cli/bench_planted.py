"""``granuflow bench planted``: ARI of every granule method against beds of planted granules made with
LIGGGHTS. A thin shell over granuflow.bench.planted; registered by importing this module
(granuflow.cli._register)."""

from __future__ import annotations

from pathlib import Path

import click

from granuflow.cli.analysis import bench


def _floats(text: str, flag: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(f"'{text}' is not a comma-separated list of numbers", param_hint=flag) from None
    if not values:
        raise click.BadParameter("give at least one value", param_hint=flag)
    return values


def _bed_names():
    from granuflow.bench.planted import STANDARD_BEDS

    return [*STANDARD_BEDS, "tiny"]


@bench.command("planted")
@click.option("--bed", "bed_names", multiple=True, type=click.Choice(_bed_names()),
              help="Bed to build and score (repeatable); default: the three documented beds "
                   "(docs/bench/planted.md). tiny: a 4-cluster bed for tests.")
@click.option("--seed-offset", type=int, default=0,
              help="Shift every bed's random seed by this: held-out replicates of the same kind of bed.")
@click.option("--weights", default="bridge,pair,capillary",
              help="Edge weights, comma-separated: bridge (|F_cap + F_visc|, the study's), pair (|F| of the "
                   "pair dump: contact + bridge), capillary (|F_cap|), unit (1 per bridge).")
@click.option("--zetas", default="0,0.3,0.6,0.9", help="Component detection: fractions of weakest bridges dropped.")
@click.option("--gammas", default="0.5,1,1.5,2,3,4", help="Leiden modularity resolutions gamma.")
@click.option("--cpm", default="0.001,0.003,0.01,0.03,0.1",
              help="Leiden CPM resolutions, in units of two fines' contact capillary force.")
@click.option("--seeds", "n_seeds", type=int, default=3, help="Leiden seeds per setting (ARI mean ± sd).")
@click.option("--seed", type=int, default=0, help="First Leiden seed.")
@click.option("--workdir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Keep the beds here, one directory per bed (default: a temporary directory, removed after).")
@click.option("--reuse", is_flag=True, default=False,
              help="Score the beds already built in --workdir instead of building them again.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Write the table here.")
def bench_planted(bed_names, seed_offset, weights, zetas, gammas, cpm, n_seeds, seed, workdir, reuse, out):
    """Planted granules: adjusted Rand index of components / Leiden modularity / Leiden CPM per
    parameter and edge weight against the known granule of every particle. Each bed: 1-rank LIGGGHTS
    run of seconds to a minute."""
    from granuflow.bench.planted import EDGE_WEIGHTS, STANDARD_BEDS, TINY_BED, run_benchmark, shifted

    kinds = tuple(w.strip() for w in weights.split(",") if w.strip())
    bad = [w for w in kinds if w not in EDGE_WEIGHTS]
    if bad or not kinds:
        raise click.BadParameter(f"unknown edge weight(s) {', '.join(bad) or '(none given)'}; use "
                                 f"{', '.join(EDGE_WEIGHTS)}", param_hint="--weights")
    if n_seeds < 1:
        raise click.BadParameter(f"{n_seeds} < 1", param_hint="--seeds")
    if reuse and workdir is None:
        raise click.BadParameter("--reuse scores beds kept in --workdir: give --workdir", param_hint="--reuse")
    specs = [TINY_BED if n == "tiny" else STANDARD_BEDS[n] for n in (bed_names or STANDARD_BEDS)]
    specs = [shifted(s, seed_offset) for s in specs]
    click.echo(run_benchmark(specs, workdir, out, weights=kinds, zetas=_floats(zetas, "--zetas"),
                             gammas=_floats(gammas, "--gammas"), cpm=_floats(cpm, "--cpm"), n_seeds=n_seeds,
                             seed=seed, build=not reuse))
