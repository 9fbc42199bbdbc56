"""CLI verbs for the engine side: check a config, render a scene, run a deck."""

from __future__ import annotations

from pathlib import Path

import click

from granuflow.cli import cli
from granuflow.cli.analysis import bench
from granuflow.scenes.registry import SCENES


@cli.command()
@click.argument("config", type=click.Path(path_type=Path))
def check(config: Path) -> None:
    """Validate CONFIG (schema, then physics); print the derived plan."""
    from granuflow import physics
    from granuflow.config import load

    study = load(config)
    click.echo(f"{config}: ok (config hash {study.hash})")
    click.echo(f"  fines' Rayleigh time {study.rayleigh_time():.3g} s; timestep "
               f"{study['simulation']['timestep']:g} s = {study['simulation']['timestep'] / study.rayleigh_time():.2f} T_R")
    click.echo(f"  granulation: {study['drum']['revolutions']} rev at {study['drum']['rpm']} rpm = "
               f"{study.granulate_steps()} steps; drum Froude number "
               f"{float(physics.drum_froude(study['drum']['diameter'], study['drum']['rpm'])):.3g}")
    t_c = study.hertz_contact_time()
    click.echo(f"  Hertz contact time of two fines at the wall speed {t_c:.3g} s; timestep = "
               f"{study['simulation']['timestep'] / t_c:.3f} of it (LIGGGHTS stops above "
               f"simulation.max_hertz_fraction = {study['simulation']['max_hertz_fraction']})")
    points = len(study.points())
    for fill in study["sweep"]["fill_levels"]:
        c = study.counts(fill)
        click.echo(f"  fill {fill:g}: {c.fines} fines + {c.seeds} seeds")
    reps = study["sweep"]["replicates"]
    click.echo(f"  sweep: {points} point{'s' if points != 1 else ''} (fill x liquid)"
               + (f" x {reps} replicates (insertion seeds)" if reps > 1 else ""))


def _replicate(text: str) -> int:
    value = text[2:] if text.startswith("_r") else (text or "0")
    if not value.isdigit():
        raise click.BadParameter(f"'{text}': expected a replicate number 0, 1, ... (or the folder suffix _r<k>)",
                                 param_hint="--replicate")
    return int(value)


@cli.command()
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--scene", required=True, type=click.Choice(list(SCENES)), help="Scene to render.")
@click.option("--fill", "fill", type=float, required=True, help="Fill level f (fraction, e.g. 0.04).")
@click.option("--liquid", type=float, default=None, help="Liquid content L on the seeds (fraction, e.g. 0.12).")
@click.option("--replicate", default="0", show_default=True, callback=lambda ctx, param, v: _replicate(v),
              help="Replicate of the point (sweep.replicates): k > 0 inserts the bed with seeds derived from the "
                   "config's seed and k; scenes that start --from a run must name its replicate. Also taken as "
                   "the point folder's suffix ('' for 0, _r<k>), as the Snakefile passes it.")
@click.option("--from", "source", type=click.Path(path_type=Path), default=None,
              help="Completed run dir this scene starts from (granulate: a fill run; sieve: a granulate run).")
@click.option("--from-dump", "from_dump", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="sieve, settle: start from an atom dump of your own drum run instead of --from (columns id, "
                   "type, radius or diameter, mass or density, x y z, f_surfaceLiquidContent[0]; box periodic in z).")
@click.option("--frame", type=int, default=-1, help="With --from-dump: the frame index (-1 = last).")
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Deck directory to write.")
@click.option("--backend", default=None, help="What runs the scene (settle: liggghts or cfdem); default: the scene's first.")
@click.option("--force", is_flag=True, help="Replace a completed run in --out (its outputs are deleted).")
def render(config: Path, scene: str, fill: float, liquid: float | None, replicate: int, source: Path | None,
           from_dump: Path | None, frame: int, out: Path, backend: str | None, force: bool) -> None:
    """Render SCENE of CONFIG at one sweep point into a self-contained deck directory."""
    from granuflow.config import load
    from granuflow.scenes.render import Point
    from granuflow.scenes.render import render as render_scene

    if from_dump is not None:
        if source is not None:
            raise click.BadParameter("give --from or --from-dump, not both", param_hint="--from-dump")
        from granuflow.scenes.dump_source import render_from_dump

        deck = render_from_dump(load(config), scene, Point(fill, liquid, replicate), out, from_dump, frame, backend, force)
    else:
        deck = render_scene(load(config), scene, Point(fill, liquid, replicate), out, source, force=force, backend=backend)
    click.echo(f"rendered {scene} -> {deck}")


@cli.command()
@click.argument("deck", type=click.Path(path_type=Path))
@click.option("--np", "np", type=click.IntRange(min=1), default=None, help="MPI ranks (default: engine.np of the config).")
@click.option("--launcher", type=click.Choice(["mpirun", "srun", "none"]), default=None,
              help="How to start LIGGGHTS (default: engine.launcher of the config).")
@click.option("--force", is_flag=True, help="Run again from scratch even if complete.")
@click.option("--fresh", is_flag=True, help="Ignore restart files and start from step 0.")
def run(deck: Path, np: int | None, launcher: str | None, force: bool, fresh: bool) -> None:
    """Run a rendered DECK with LIGGGHTS; resume from its last restart file if it was interrupted."""
    from granuflow.engine.runner import run as run_deck

    record = run_deck(deck, np=np, launcher=launcher, force=force, fresh=fresh)
    from granuflow.rundir import read_pieces

    why = f", ended by {record.end_reason}" if record.end_reason else ""
    pieces = read_pieces(deck)
    total = f"; {sum(p['wall_seconds'] for p in pieces):.1f} s over {len(pieces)} pieces" if len(pieces) > 1 else ""
    click.echo(f"{record.scene} complete: {record.steps} steps in {record.wall_seconds} s{why}{total}")


@bench.command("timestep")
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--fill", "fill", type=float, required=True, help="Fill level f of the bed to granulate.")
@click.option("--liquid", type=float, required=True, help="Liquid content L on the seeds.")
@click.option("--fractions", default="0.05,0.1,0.16,0.3,0.5,0.65", show_default=True,
              help="Timesteps to try, as fractions of the fines' Rayleigh time (the smallest is the reference).")
@click.option("--np", "np", type=click.IntRange(min=1), default=1,
              help="MPI ranks per run (the reference runs once more on another count, see above).")
@click.option("--workdir", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Where the decks and runs go.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the table here (.md or .csv).")
def bench_timestep(config: Path, fill: float, liquid: float, fractions: str, np: int, workdir: Path,
                   out: Path | None) -> None:
    """Granulation run time against error over timesteps dt = k T_R, and where it becomes unstable.

    Runs one fill, then one granulation per fraction. The reference (the smallest fraction) runs
    once more on 2 ranks (1 rank if --np is not 1): a chaotic flow differs run to run with the
    decomposition, and differences below that scatter are not timestep errors."""
    from granuflow.bench.timestep import run_benchmark

    ks = [float(k) for k in fractions.split(",") if k.strip()]
    click.echo(run_benchmark(config, fill, liquid, ks, workdir, out, np=np), nl=False)


@bench.command("accuracy")
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--fill", "fill", type=float, required=True, help="Fill level f of the bed to granulate.")
@click.option("--liquid", type=float, required=True, help="Liquid content L on the seeds.")
@click.option("--vary", "vary", multiple=True, required=True,
              help="One variant: key=value[;key=value] with dotted config keys, e.g. liquid.max_separation_ratio=1.5, "
                   "drum.rotation=moving_mesh, drum.thickness=0.01, engine.np=2 (repeat for more variants).")
@click.option("--revolutions", type=float, default=None, help="Override drum.revolutions for every run.")
@click.option("--scatter", type=click.Choice(["np", "seed"]), default="np",
              help="Run-to-run scatter: the reference on another MPI decomposition, or from another insertion seed.")
@click.option("--np", "np", type=click.IntRange(min=1), default=1, help="MPI ranks per run (unless a variant sets engine.np).")
@click.option("--workdir", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Where the decks and runs go.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the table here (.md or .csv).")
def bench_accuracy(config: Path, fill: float, liquid: float, vary: tuple[str, ...], revolutions: float | None,
                   scatter: str, np: int, workdir: Path, out: Path | None) -> None:
    """What each cost choice costs (wall time, particle-steps/s) and changes (every network method's GSD
    vs the reference, against the run-to-run scatter), one choice at a time."""
    from granuflow.bench.accuracy import Variant, run_benchmark, table_markdown

    variants = [Variant.parse(v) for v in vary]
    res = run_benchmark(config, fill, liquid, variants, workdir, out, revolutions=revolutions, np=np, scatter=scatter)
    click.echo(table_markdown(res), nl=False)


@bench.command("accuracy-plot")
@click.argument("tables", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True, help="The figure (.png).")
def bench_accuracy_plot(tables: tuple[Path, ...], out: Path) -> None:
    """Run time against error from `bench accuracy` tables (.md): each variant's wall time over its
    reference and its GSD change over the seed scatter pooled from every table's seed pairs."""
    from granuflow.bench.accuracy import plot_cost_vs_change, pooled_scatter, read_table

    scatter = pooled_scatter([read_table(t) for t in tables])
    click.echo("seed scatter (rms W1, ln size): " + ", ".join(f"{m} {v:.3f}" for m, v in sorted(scatter.items())))
    click.echo(f"wrote {plot_cost_vs_change(list(tables), out)}")


@bench.command("scaling")
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--fills", default="0.04,0.08,0.16", show_default=True, help="Comma-separated fill levels.")
@click.option("--np", "nps", default="1,2", show_default=True, help="Comma-separated MPI rank counts.")
@click.option("--steps", type=click.IntRange(min=1), default=20000, show_default=True,
              help="Granulation steps per run (the rate is LIGGGHTS's loop time of that run).")
@click.option("--liquid", type=float, default=None, help="Liquid content (default: the sweep's first).")
@click.option("--workdir", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Where the fills and decks go (a finished fill there is reused).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the table here (.md or .csv).")
def bench_scaling(config: Path, fills: str, nps: str, steps: int, liquid: float | None, workdir: Path,
                  out: Path | None) -> None:
    """Particle-steps per second of the granulate deck against particle count and ranks, the fitted
    model, and the study's projected granulation cost."""
    from granuflow.bench.scaling import run_benchmark, table_markdown

    res = run_benchmark(config, [float(f) for f in fills.split(",")], [int(n) for n in nps.split(",")], steps,
                        workdir, out, liquid)
    click.echo(table_markdown(res), nl=False)


@bench.command("profile")
@click.argument("run_dir", metavar="RUN", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True, help="The table (.csv).")
def bench_profile(run_dir: Path, out: Path) -> None:
    """Where RUN's engine time went, run command by run command (a chunked deck's log is a time profile):
    ms per step, the Pair / Neigh / Comm / Outpt / Other shares, atoms on the fullest and emptiest rank,
    neighbour-list builds. Reads RUN's log.liggghts (a resumed run's: its last piece only). Times are wall
    clock: a chunk the engine spent paused (SIGSTOP) or sharing its cores shows as one slow row, with every
    part slower, so compare two runs' Pair seconds before their ratio."""
    from granuflow.engine.runner import LOG
    from granuflow.io.loop_log import profile
    from granuflow.io.tables import write_csv
    from granuflow.rundir import read_manifest

    log = run_dir / LOG
    if not log.exists():
        raise click.ClickException(f"{run_dir} has no {LOG}: the run has not started (granuflow run {run_dir})")
    table = profile(log.read_text(), read_manifest(run_dir).run.timestep)
    write_csv(out, table)
    ms, t = table["ms_per_step"], table["time_s"]
    slow = int(ms.argmax())
    click.echo(f"{len(ms)} runs to t = {t[-1]:.4g} s: {ms.mean():.3g} ms per step on average, the slowest "
               f"{ms[slow]:.3g} ms at t = {t[slow]:.4g} s (Other {table['other_pct'][slow]:.0f} %, "
               f"Comm {table['comm_pct'][slow]:.0f} %) -> {out}")
