"""CLI verbs (sieving)."""

from __future__ import annotations

from pathlib import Path

import click

from granuflow.cli import cli
from granuflow.cli.analysis import bench


@cli.command()
@click.argument("run_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="gsd.csv to write (method `sieve`). Default: DIR/post/gsd.csv.")
@click.option("--levels", type=click.Path(path_type=Path), default=None,
              help="Per-level table (aperture_mm, mass, particle counts). Default: beside --out as levels.csv.")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Plot of the level masses and the GSD. Default: beside --out as gsd.png.")
@click.option("--over-time", type=click.Path(path_type=Path), default=None,
              help="The GSD at every level check, and its distance to the final GSD. Default: beside --out as gsd_time.csv.")
@click.option("--param", default=None, help="gsd.csv `param` column. Default: the shaking mode.")
@click.option("--progress", is_flag=True,
              help="Only the GSD at each level check so far, against the latest (--out, default "
                   "DIR/sieve_progress.csv, its record beside it as .json; a run that has not finished, or one to "
                   "compare with `sieve-compare`); no gsd.csv.")
def sieve(run_dir: Path, out: Path | None, levels: Path | None, plot_path: Path | None, over_time: Path | None,
          param: str | None, progress: bool) -> None:
    """GSD of a finished sieve run DIR: the mass retained on each sieve (gsd.csv + its record gsd.json),
    the levels (levels.csv) and the GSD over shaking time (gsd_time.csv)."""
    from granuflow.analysis import sieve as sieving
    from granuflow.io.tables import write_csv, write_json

    if progress:
        latest, columns = sieving.progress(run_dir)
        out = write_csv(out or run_dir / "sieve_progress.csv", columns)
        write_json(out.with_suffix(".json"), sieving.progress_record(latest))
        q = latest.gsd().quantiles()
        state = "NOT FINISHED" if latest.end_reason == "unfinished" else f"finished ({latest.end_reason})"
        click.echo(f"{run_dir}: {state}, {len(columns['time_s'])} level checks to t = {latest.end_time:.3g} s "
                   f"({columns['counted_mass_fraction'][-1]:.4f} of the mass on the levels); at the latest: "
                   f"d10 {q['d10_mm']:.3g} mm, d50 {q['d50_mm']:.3g} mm, d90 {q['d90_mm']:.3g} mm -> {out}")
        return
    result = sieving.analyse(run_dir)
    out = out or run_dir / "post" / "gsd.csv"
    sieving.write_gsd_csv(out, result, param)
    sieving.write_levels_csv(levels or out.with_name("levels.csv"), result)
    sieving.plot(plot_path or out.with_name("gsd.png"), result)
    sieving.write_time_csv(over_time or out.with_name("gsd_time.csv"), result)
    g = result.gsd()
    q = g.quantiles()
    click.echo(f"{run_dir}: {result.end_reason} at t = {result.end_time:.3g} s; "
               f"{len(result.mass)} levels, {result.total:.4g} kg; d10 {q['d10_mm']:.3g} mm, "
               f"d50 {q['d50_mm']:.3g} mm, d90 {q['d90_mm']:.3g} mm -> {out}")


@cli.command("sieve-compare")
@click.argument("table_a", metavar="A", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.argument("table_b", metavar="B", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--replicate", "replicates", type=click.Path(exists=True, dir_okay=False, path_type=Path), nargs=2,
              multiple=True, metavar="A_R B_R",
              help="Another insertion of A's point and of B's (repeatable): the shift becomes the mean over the "
                   "insertions, against their scatter.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="CSV to write: per common check time, d50 of each, B's shift against A, KS, W1 "
                   "(with --replicate: the mean shift, the insertion scatter, their ratio, each insertion's shift).")
def sieve_compare(table_a: Path, table_b: Path, replicates: tuple, out: Path) -> None:
    """Two sieves at equal shaking times, from their progress tables (`granuflow sieve DIR --progress`):
    how B's GSD sits against A's (shift on ln size, > 0: B coarser) while both still move. Unfinished
    sieves are compared only where both have a level check; this is not a final GSD. With --replicate the
    scatter is the report's (rms shift from insertion 0 to each other insertion, at both points)."""
    from granuflow.analysis import sieve as sieving
    from granuflow.io.tables import write_csv, write_json

    paths_a, paths_b = [table_a, *(r[0] for r in replicates)], [table_b, *(r[1] for r in replicates)]
    a, b = [sieving.read_progress(p) for p in paths_a], [sieving.read_progress(p) for p in paths_b]
    cols = sieving.compare_replicated(a, b) if replicates else sieving.compare_progress(a[0], b[0])
    out = write_csv(out, cols)
    write_json(out.with_suffix(".json"), {"what": "two sieves at equal shaking times (progress tables)",
                                          "a": [{"table": str(p), "point": x.record["point"]} for p, x in zip(paths_a, a)],
                                          "b": [{"table": str(p), "point": x.record["point"]} for p, x in zip(paths_b, b)]})
    t, sh = cols["time_s"], cols["shift_log_b_vs_a"]
    if replicates:
        click.echo(f"{len(t)} common checks, t = {t[0]:.3g} to {t[-1]:.3g} s, {len(a)} insertions each; at the last: "
                   f"mean shift {sh[-1]:+.3f} against a scatter of {cols['scatter_log'][-1]:.3f} -> {out}")
        return
    click.echo(f"{len(t)} common checks, t = {t[0]:.3g} to {t[-1]:.3g} s; B against A at the last: shift "
               f"{sh[-1]:+.3f}, d50 {cols['d50_a_mm'][-1]:.3g} -> {cols['d50_b_mm'][-1]:.3g} mm -> {out}")


@bench.command("sieve")
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--from", "source", required=True, type=click.Path(path_type=Path),
              help="Completed granulate run dir: the state both modes sieve.")
@click.option("--fill", type=float, required=True, help="Fill level of that run (fraction).")
@click.option("--liquid", type=float, required=True, help="Liquid content of that run (fraction).")
@click.option("--workdir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Where the sieve runs (2 modes x seeds) go.")
@click.option("--seeds", default="1,2",
              help="Comma-separated seeds (>= 2; bed offsets in the cell) for the run-to-run scatter.")
@click.option("--time-limit", type=float, default=None, help="Override sieve.time_limit [s].")
@click.option("--np", "np", type=click.IntRange(min=1), default=None, help="MPI ranks (default: engine.np of the config).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Markdown table to write (numbers also as JSON beside it).")
def bench_sieve(config, source, fill, liquid, workdir, seeds, time_limit, np, out):
    """Shaking modes: run time, GSD difference (KS, W1) vs seed scatter, and which mode may be the default."""
    from granuflow.bench.sieve import run_benchmark, table_markdown, write

    res = run_benchmark(config, source, workdir, fill=fill, liquid=liquid,
                        seeds=tuple(int(s) for s in seeds.split(",")), time_limit=time_limit, np=np)
    write(res, out)
    click.echo(table_markdown(res))
