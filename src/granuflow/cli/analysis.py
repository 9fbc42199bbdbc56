"""CLI verbs for the network analysis: bridges, granules, compare, bench. Thin shells over
granuflow.analysis, granuflow.report and granuflow.bench."""

from __future__ import annotations

import functools
from pathlib import Path

import click

from granuflow.cli import cli
from granuflow.io.dump import DEFAULT_PAIR_KEYWORDS

ATOMS = click.argument("atoms", type=click.Path(exists=True, dir_okay=False, path_type=Path))


_FRAME_OPTIONS = [
    click.option("--pairs", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
                 help="pair/gran/local dump (same step as the atom frame); default: find pairs by KD-tree."),
    click.option("--pair-keywords", default=" ".join(DEFAULT_PAIR_KEYWORDS),
                 help="Keywords of the compute pair/gran/local that wrote --pairs (decodes c_ID[k])."),
    click.option("--frame", type=int, default=-1, help="Frame index in ATOMS (-1 = last)."),
    click.option("--density", type=float, default=None, help="Solid density [kg/m^3] for dumps without a mass column."),
]


def frame_options(fn):
    """--pairs, --pair-keywords, --frame, --density: which snapshot and which pair source."""
    for option in reversed(_FRAME_OPTIONS):
        fn = option(fn)
    return fn


def model_options(fn):
    """The bridge model flags (defaults: the study's Table 3 and config/config.yaml)."""
    @click.option("--surface-tension", type=float, default=0.073, help="Surface tension [N/m].")
    @click.option("--viscosity", type=float, default=1e-3, help="Binder viscosity [Pa s].")
    @click.option("--contact-angle", type=float, default=0.0, help="Contact angle [degrees].")
    @click.option("--min-sep-ratio", type=float, default=0.02,
                  help="LIGGGHTS minSeparationDistanceRatio: lubrication cap gap/rEff [-].")
    @click.option("--max-sep-ratio", type=float, default=1.1,
                  help="LIGGGHTS maxSeparationDistanceRatio: bridge cutoff (ratio-1)(ri+rj) [-].")
    @click.option("--bridge-volume-fraction", type=float, default=0.05,
                  help="Share of the pair's liquid in a bridge [-].")
    @functools.wraps(fn)
    def wrapper(*args, surface_tension, viscosity, contact_angle, min_sep_ratio, max_sep_ratio,
                bridge_volume_fraction, **kwargs):
        from granuflow.analysis.bridges import BridgeModel

        model = BridgeModel(surface_tension, viscosity, contact_angle, min_sep_ratio, max_sep_ratio,
                            bridge_volume_fraction)
        return fn(*args, model=model, **kwargs)
    return wrapper


@cli.command()
@ATOMS
@frame_options
@model_options
@click.option("--out", required=True, type=click.Path(path_type=Path), help="edges.csv to write (+ .json provenance).")
def bridges(atoms, pairs, pair_keywords, frame, density, model, out):
    """Liquid-bridge network of one ATOMS frame: edges.csv with id_i,id_j,gap [m],
    f_cap,f_visc_n,f_visc_t,f_bridge [N] (f_bridge = |F_cap + F_visc|)."""
    from granuflow.analysis.pipeline import load_network, write_edges

    state, net = load_network(atoms, pairs, frame, pair_keywords, density, model)
    write_edges(net, out, {"atoms": atoms, "pairs": pairs}, model, "pair dump" if pairs else "kd-tree")
    click.echo(f"{len(net)} bridges among {len(state)} particles (step {state.timestep}) -> {out}")


@cli.command()
@ATOMS
@frame_options
@model_options
@click.option("--method", type=click.Choice(["component", "leiden"]), default="leiden", help="Granule definition.")
@click.option("--zeta", type=float, default=0.6, help="component: fraction of weakest bridges dropped [-].")
@click.option("--resolution", type=float, default=1.0, help="leiden: modularity resolution gamma [-].")
@click.option("--seed", type=int, default=0, help="leiden: random seed (first of --n-seeds).")
@click.option("--n-seeds", type=int, default=1, help="leiden: seeds to run; >1 gives a consensus + NMI.")
@click.option("--backend", type=click.Choice(["igraph", "leidenalg"]), default="igraph", help="leiden implementation.")
@click.option("--iterations", default="auto", show_default=True,
              help="leiden: iterations; -1 = until stable; auto = 2, or 1 above 1e6 bridges (see README).")
@click.option("--seed-type", type=int, default=None,
              help="Atom type of the seed particles (default: larger size class).")
@click.option("--fine-diameter", type=float, default=None, help="d_f for s/d_f [m] (default: smallest diameter).")
@click.option("--plot/--no-plot", default=True, help="Write gsd.png.")
@click.option("--vtk/--no-vtk", default=False, help="Write granules.vtk (particles coloured by granule).")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output directory.")
def granules(atoms, pairs, pair_keywords, frame, density, model, method, zeta, resolution, seed, n_seeds, backend,
             iterations, seed_type, fine_diameter, plot, vtk, out):
    """Granules of one ATOMS frame: labels.csv, granules.csv, gsd.csv, gsd_sieve.csv, summary.json
    (+ gsd.png, granules.vtk) in OUT."""
    from granuflow.analysis.pipeline import find_granules, load_network, write_granules
    from granuflow.report.figures import plot_gsd, write_vtk

    if method == "leiden":
        from granuflow.analysis.granules import resolve_iterations

        resolve_iterations(iterations, 0)  # a bad value fails before the dumps are read
    state, net = load_network(atoms, pairs, frame, pair_keywords, density, model)
    args = {"zeta": zeta} if method == "component" else {
        "resolution": resolution, "seed": seed, "n_seeds": n_seeds, "backend": backend, "n_iterations": iterations}
    result = find_granules(state, net, method, seed_type, fine_diameter, **args)
    params = {"method": method, **args, "frame": frame, "seed_type": seed_type, "bridge_model": model.as_dict(),
              "pair_source": "pair dump" if pairs else "kd-tree"}
    write_granules(result, out, {"atoms": atoms, "pairs": pairs}, params)
    if plot:
        plot_gsd([(f"{method} {result.partition.param}", result.gsd())], out / "gsd.png", result.fine_diameter_mm,
                 f"{atoms.name}, step {state.timestep}")
    if vtk:
        write_vtk(state, result.partition.labels, out / "granules.vtk")
    s = result.summary()
    click.echo(f"{s['n_granules']} granules ({s['n_singlets']} singlets) from {s['n_edges']} bridges; "
               f"d50 = {s['gsd']['d50_mm']:.3g} mm; largest holds {s['largest_granule_mass_fraction']:.1%} -> {out}")


@cli.command()
@click.argument("gsd_a", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.argument("gsd_b", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--method", "methods", multiple=True, help="method to pick in a file holding several (once per file).")
@click.option("--param", "params", multiple=True, help="param to pick in a file holding several (once per file).")
@click.option("--plot", type=click.Path(path_type=Path), default=None, help="Also write both GSDs to this PNG.")
def compare(gsd_a, gsd_b, methods, params, plot):
    """KS distance and Wasserstein-1 distance on ln(size) between two gsd.csv files."""
    from granuflow.analysis.gsd import distances, read_gsd_csv
    from granuflow.report.figures import plot_gsd

    picks = [(methods[k] if k < len(methods) else None, params[k] if k < len(params) else None) for k in range(2)]
    (la, a, d_f), (lb, b, _) = (read_gsd_csv(p, *pick) for p, pick in zip((gsd_a, gsd_b), picks))
    d = distances(a, b)
    click.echo(f"A: {gsd_a} ({la}); d50 = {a.quantile(0.5):.4g} mm")
    click.echo(f"B: {gsd_b} ({lb}); d50 = {b.quantile(0.5):.4g} mm")
    click.echo(f"ks = {d['ks']:.6g}")
    click.echo(f"w1_log = {d['w1_log']:.6g}")
    if plot:
        plot_gsd([(f"A {la}", a), (f"B {lb}", b)], plot, d_f)


@cli.group()
def bench():
    """Benchmarks (time and peak memory per stage)."""


@bench.command("network")
@click.option("--particles", type=int, default=100_000, help="Particles in the synthetic bidisperse packing.")
@click.option("--seed", type=int, default=0, help="Seed of the packing and of Leiden.")
@click.option("--with-pairs/--no-pairs", default=False, help="Also write and parse a 33-column pair dump.")
@click.option("--repeat", type=int, default=1, help="Passes over the same dumps; the table gives each stage's minimum.")
@click.option("--workdir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Where the synthetic dumps go (default: a temporary directory, removed after).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the result table here (.md or .csv); always printed.")
def bench_network(particles, seed, with_pairs, repeat, workdir, out):
    """Whole network analysis on a synthetic dense bidisperse packing: time [s] and peak RSS [MB] per stage."""
    from granuflow.bench.network import run_benchmark

    table = run_benchmark(particles, seed=seed, with_pairs=with_pairs, workdir=workdir, out=out, repeat=repeat)
    click.echo(table)


@bench.command("leiden")
@click.option("--atoms", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Atom dump to analyse (last frame); default: the synthetic packing of bench network.")
@click.option("--pairs", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Its pair dump (default: pairs from the atom state).")
@click.option("--particles", type=int, default=100_000, help="Synthetic packing size (without --atoms).")
@click.option("--iterations", default="1,2,-1", show_default=True,
              help="Iteration counts, comma-separated; the last is the reference (-1 = until stable).")
@click.option("--seeds", "n_seeds", type=int, default=4, show_default=True, help="Leiden seeds per count (>= 2).")
@click.option("--resolution", type=float, default=1.0, show_default=True, help="Modularity resolution gamma.")
@click.option("--seed", type=int, default=0, help="First Leiden seed (and the packing's seed).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Write the table here.")
def bench_leiden(atoms, pairs, particles, iterations, n_seeds, resolution, seed, out):
    """Leiden run time against GSD error per iteration count (error vs the seed-to-seed noise)."""
    from granuflow.bench.leiden import run_benchmark

    try:
        counts = tuple(int(v) for v in iterations.split(","))
    except ValueError:
        raise click.BadParameter(f"'{iterations}' is not a comma-separated list of integers", param_hint="--iterations")
    if n_seeds < 2:
        raise click.BadParameter(f"{n_seeds} < 2: the noise floor needs two seeds", param_hint="--seeds")
    click.echo(run_benchmark(counts, n_seeds, resolution, atoms, pairs, particles, seed, out))
