"""CLI verbs for the network analysis: bridges, granules, compare, bench. Thin shells over
granuflow.analysis, granuflow.report and granuflow.bench."""

from __future__ import annotations

import functools
from pathlib import Path

import click

from granuflow.cli import cli
from granuflow.io.dump import DEFAULT_PAIR_KEYWORDS

TARGET = click.argument("target", metavar="RUN_OR_ATOMS", type=click.Path(exists=True, path_type=Path))


_FRAME_OPTIONS = [
    click.option("--frame", default=None,
                 help="A run directory's declared frame (start, final; default final) or an index in an atom "
                      "dump (-1 = last, the default)."),
    click.option("--pairs", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
                 help="pair/gran/local dump (same step as the atom frame); a run's frame brings its own; "
                      "default for a dump: pairs by KD-tree."),
    click.option("--pair-keywords", default=" ".join(DEFAULT_PAIR_KEYWORDS),
                 help="Keywords of the compute pair/gran/local that wrote --pairs (decodes c_ID[k])."),
    click.option("--density", type=float, default=None, help="Solid density [kg/m^3] for dumps without a mass column."),
]


def frame_options(fn):
    """--frame, --pairs, --pair-keywords, --density: which snapshot and which pair source."""
    for option in reversed(_FRAME_OPTIONS):
        fn = option(fn)
    return fn


#: flag -> BridgeModel field (the config's `liquid` keys)
_MODEL_FLAGS = {
    "surface_tension": ("--surface-tension", "Surface tension [N/m]."),
    "viscosity": ("--viscosity", "Binder viscosity [Pa s]."),
    "contact_angle": ("--contact-angle", "Contact angle [degrees]."),
    "min_separation_ratio": ("--min-sep-ratio", "LIGGGHTS minSeparationDistanceRatio: lubrication cap gap/rEff [-]."),
    "max_separation_ratio": ("--max-sep-ratio", "LIGGGHTS maxSeparationDistanceRatio: bridge cutoff (ratio-1)(ri+rj) [-]."),
    "bridge_volume_fraction": ("--bridge-volume-fraction", "Share of the pair's liquid in a bridge [-]."),
}


def model_options(fn):
    """The bridge-model flags: overrides of the model the run was rendered with (its manifest), or of
    the study's defaults for a dump outside any run. Collected into ``model_overrides``."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        return fn(*args, model_overrides={k: kwargs.pop(k) for k in _MODEL_FLAGS}, **kwargs)
    for name, (flag, text) in reversed(_MODEL_FLAGS.items()):
        wrapper = click.option(flag, name, type=float, default=None,
                               help=f"{text} Default: the run's model (manifest), else the study's.")(wrapper)
    return wrapper


@cli.command()
@TARGET
@frame_options
@model_options
@click.option("--seed-type", type=int, default=None, help="Atom type of the seeds (default: the run's, else the larger size class).")
@click.option("--fine-diameter", type=float, default=None, help="d_f for s/d_f [m] (default: the run's, else the smallest diameter).")
@click.option("--out", required=True, type=click.Path(path_type=Path), help="edges.csv to write (+ .json provenance).")
def bridges(target, frame, pairs, pair_keywords, density, model_overrides, seed_type, fine_diameter, out):
    """Liquid-bridge network of one frame of a run directory or an atom dump: edges.csv with
    id_i,id_j,gap [m], f_cap,f_visc_n,f_visc_t,f_bridge [N] (f_bridge = |F_cap + F_visc|)."""
    from granuflow.analysis.pipeline import frame_input, load_network, write_edges

    inp = frame_input(target, frame, pairs, model_overrides, seed_type, fine_diameter)
    state, net = load_network(inp, pair_keywords, density)
    write_edges(net, out, {"atoms": inp.atoms, "pairs": inp.pairs}, inp.model, "pair dump" if inp.pairs else "kd-tree")
    click.echo(f"{len(net)} bridges among {len(state)} particles (step {state.timestep}) -> {out}")


@cli.command()
@TARGET
@frame_options
@model_options
@click.option("--method", type=click.Choice(["component", "leiden", "cpm"]), default="leiden",
              help="Granule definition (cpm = leiden with --objective cpm).")
@click.option("--param", type=float, default=None, help="The method's parameter: zeta (component) or gamma (leiden).")
@click.option("--zeta", type=float, default=None, help="component: fraction of weakest bridges dropped [-] (default 0.6).")
@click.option("--resolution", type=float, default=None,
              help="leiden: modularity resolution gamma [-] (default 1; with --objective cpm: 0.01).")
@click.option("--seed", type=int, default=0, help="leiden: random seed (first of --n-seeds).")
@click.option("--n-seeds", type=int, default=1, help="leiden: seeds to run; >1 gives a consensus + NMI.")
@click.option("--backend", type=click.Choice(["igraph", "leidenalg"]), default="igraph", help="leiden implementation.")
@click.option("--weight", type=click.Choice(["bridge", "pair", "capillary", "unit"]), default="bridge",
              help="Edge weight: bridge |F_cap + F_visc| (the study's), pair (|F| of the pair dump: contact + bridge; "
                   "needs pairs), capillary |F_cap|, unit (1 per bridge). docs/bench/planted.md compares them.")
@click.option("--objective", type=click.Choice(["modularity", "cpm"]), default="modularity",
              help="leiden: modularity (the study's) or the constant Potts model (resolution-limit-free; "
                   "--param is then a bridge weight per particle pair in units of two fines' contact capillary "
                   "force 2 pi r_eff sigma cos theta).")
@click.option("--iterations", default="auto", show_default=True,
              help="leiden: iterations; -1 = until stable; auto = 2, or 1 above 1e6 bridges (see README).")
@click.option("--seed-type", type=int, default=None,
              help="Atom type of the seed particles (default: the run's, else the larger size class).")
@click.option("--fine-diameter", type=float, default=None,
              help="d_f for s/d_f [m] (default: the run's, else the smallest diameter).")
@click.option("--frames", default=None,
              help="Every frame of a run directory in step order (start, the periodic dumps, final), sliced as "
                   "start:stop:step (':' = all): writes over_time.csv, gsd_over_time.csv, over_time.png.")
@click.option("--plot/--no-plot", default=True, help="Write gsd.png.")
@click.option("--vtk/--no-vtk", default=False, help="Write granules.vtk (particles coloured by granule).")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output directory.")
def granules(target, frame, pairs, pair_keywords, density, model_overrides, method, param, zeta, resolution, seed,
             n_seeds, backend, weight, objective, iterations, seed_type, fine_diameter, frames, plot, vtk, out):
    """Granules of one frame of a run directory (RUN --frame final) or of an atom dump: labels.csv,
    granules.csv, gsd.csv (+ its record gsd.json), gsd_sieve.csv, summary.json (+ gsd.png, granules.vtk) in OUT."""
    from granuflow.analysis.granules import DEFAULT_RESOLUTION
    from granuflow.analysis.pipeline import find_granules, frame_input, load_network, write_granules
    from granuflow.report.figures import plot_gsd, write_vtk

    if method == "cpm":
        method, objective = "leiden", "cpm"
    knob = "zeta" if method == "component" else "resolution"
    given = {"zeta": zeta, "resolution": resolution}[knob]
    if param is not None and given is not None and param != given:
        raise click.BadParameter(f"--param {param:g} and --{knob} {given:g} disagree; give one", param_hint="--param")
    default = {"zeta": 0.6, "resolution": DEFAULT_RESOLUTION[objective]}[knob]
    value = param if param is not None else given if given is not None else default
    if method == "leiden":
        from granuflow.analysis.granules import resolve_iterations

        resolve_iterations(iterations, 0)  # a bad value fails before the dumps are read
    args = {"zeta": value} if method == "component" else {
        "resolution": value, "seed": seed, "n_seeds": n_seeds, "backend": backend, "n_iterations": iterations,
        "objective": objective}
    if frames is not None:
        from granuflow.analysis.over_time import over_time, write_over_time

        if not target.is_dir() or frame is not None:
            raise click.BadParameter("--frames needs a run directory (and no --frame)", param_hint="--frames")
        table, results = over_time(target, [(method, args)], frames, model_overrides, weight)
        point = read_point(target)
        files = write_over_time(table, results, out, f"{method} {results[0][3].partition.param}, {point}")
        click.echo(f"{len(results)} frames from {table['revolutions'][0]:.3g} to {table['revolutions'][-1]:.3g} "
                   f"revolutions -> {files['summary']}")
        return
    inp = frame_input(target, frame, pairs, model_overrides, seed_type, fine_diameter)
    state, net = load_network(inp, pair_keywords, density, weight)
    result = find_granules(state, net, method, inp, **args)
    params = {"method": method, **args, "edge_weight": weight, "frame": inp.frame_name or inp.frame,
              "seed_type": inp.seed_type,
              "bridge_model": inp.model.as_dict(), "pair_source": "pair dump" if inp.pairs else "kd-tree"}
    write_granules(result, out, inp, params)
    if plot:
        p = inp.point
        where = (f"f = {p.fill:g}, L = {p.liquid:g}{f', replicate {p.replicate}' if p.replicate else ''}, "
                 if p and p.liquid else "")
        t = result.table
        plot_gsd([(f"{method} {result.partition.param}", result.gsd())], out / "gsd.png", result.fine_diameter_mm,
                 f"{where}{inp.frame_name or inp.atoms.name} state, step {state.timestep}", inp.sieve_series_mm,
                 [float(t.mass[t.spans_period].sum() / t.mass.sum())])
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

    for flag, given in (("--method", methods), ("--param", params)):
        if len(given) > 2:  # a third would be silently ignored
            raise click.BadParameter(f"--{flag[2:]} is given {len(given)} times; at most once per file (2)",
                                     param_hint=flag)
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


@bench.command("size")
@click.option("--particles", default="10000,30000,100000,300000", show_default=True,
              help="System sizes N of the synthetic packing, comma-separated.")
@click.option("--seeds", "n_seeds", type=int, default=3, show_default=True,
              help="Construction seeds per N (0..K-1; Leiden seed = construction seed).")
@click.option("--iterations", default="auto", show_default=True, help="Leiden iterations (see granules).")
@click.option("--synthetic/--no-synthetic", default=True, help="Measure the synthetic packings.")
@click.option("--planted/--no-planted", default=False,
              help="Also planted beds (real LIGGGHTS) at 1 and k x k times the area: ARI and d50 per size.")
@click.option("--planted-beds", default="seeds-0.30,all-0.12", show_default=True, help="Planted bed kinds.")
@click.option("--planted-scales", default="1,2", show_default=True, help="Box width factors k of the planted beds.")
@click.option("--workdir", type=click.Path(file_okay=False, path_type=Path), default=Path("planted-size"),
              help="Planted beds go (and are reused from) here.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Write the tables here.")
@click.option("--csv", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Every run, one row each.")
def bench_size(particles, n_seeds, iterations, synthetic, planted, planted_beds, planted_scales, workdir, out, csv):
    """GSD of every network method against system size N: is it a property of the material or of the box?"""
    from granuflow.analysis.granules import resolve_iterations
    from granuflow.bench.size import planted_sizes, run_benchmark

    try:
        sizes = tuple(int(float(v)) for v in particles.split(","))
        scales = tuple(int(v) for v in planted_scales.split(","))
    except ValueError:
        raise click.BadParameter(f"'{particles}' / '{planted_scales}': comma-separated numbers") from None
    if n_seeds < 1:
        raise click.BadParameter(f"{n_seeds} < 1", param_hint="--seeds")
    resolve_iterations(iterations, 0)
    from granuflow.bench.planted import STANDARD_BEDS

    bad = [b for b in planted_beds.split(",") if b.strip() not in STANDARD_BEDS]
    if planted and bad:
        raise click.BadParameter(f"unknown bed(s) {', '.join(bad)}; use {', '.join(STANDARD_BEDS)}",
                                 param_hint="--planted-beds")
    text = run_benchmark(sizes, tuple(range(n_seeds)), iterations=iterations, out=out, csv=csv) if synthetic else ""
    if planted:
        text += "\n" + planted_sizes(tuple(b.strip() for b in planted_beds.split(",")), scales, workdir,
                                     n_seeds=n_seeds)
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text)
    click.echo(text)


def read_point(run_dir: Path) -> str:
    """'f = 0.1, L = 0.12' of a run directory (for titles)."""
    from granuflow.rundir import read_manifest

    p = read_manifest(run_dir).point
    return (f"f = {p.fill:g}" + (f", L = {p.liquid:g}" if p.liquid is not None else "")
            + (f", replicate {p.replicate}" if p.replicate else ""))


@cli.command("bed-motion")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="CSV of the table (default: print it only).")
def bed_motion_cmd(run_dir: Path, out: Path | None) -> None:
    """Does the drum turn the bed? Per frame of a granulate run: the angular velocity of the wall layer
    and of the inner bed (in units of the drum's) and the bed's centre-of-mass angle."""
    from granuflow.analysis.bed_motion import COLUMNS, bed_motion, verdict
    from granuflow.io.tables import write_csv

    table = bed_motion(run_dir)
    for row in zip(*(table[c] for c in COLUMNS)):
        click.echo("{} step {} t {:.3f} s: wall {:+.2f} inner {:+.2f} sd {:.2f} angle {:.1f} deg; "
                   "{} touching the wall: spin {:+.2f} slip {:+.2f}".format(*row))
    click.echo(verdict(table))
    if out:
        write_csv(out, table)
        click.echo(f"wrote {out}")
