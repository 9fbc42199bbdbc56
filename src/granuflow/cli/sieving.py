"""CLI verbs (sieving)."""

from __future__ import annotations

from pathlib import Path

import click

from . import cli


@cli.command()
@click.argument("run_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="gsd.csv to write (method `sieve`). Default: DIR/post/gsd.csv.")
@click.option("--levels", type=click.Path(path_type=Path), default=None,
              help="Per-level table (aperture_mm, mass, particle counts). Default: beside --out as levels.csv.")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Plot of the level masses and the GSD. Default: beside --out as gsd.png.")
@click.option("--param", default=None, help="gsd.csv `param` column. Default: the shaking mode.")
def sieve(run_dir: Path, out: Path | None, levels: Path | None, plot_path: Path | None, param: str | None) -> None:
    """GSD of a finished sieve run DIR: the mass retained on each sieve."""
    import json

    from .. import sieving

    result = sieving.analyse(run_dir)
    out = out or run_dir / "post" / "gsd.csv"
    mode = json.loads((run_dir / "manifest.json").read_text())["info"]["shaking"]["mode"]
    sieving.write_gsd_csv(out, result, param if param is not None else mode)
    sieving.write_levels_csv(levels or out.with_name("levels.csv"), result)
    sieving.plot(plot_path or out.with_name("gsd.png"), result)
    g = result.gsd()
    q = g.quantiles()
    click.echo(f"{run_dir}: {result.end_reason} at t = {result.end_time:.3g} s; "
               f"{len(result.mass)} levels, {result.total:.4g} kg; d10 {q['d10_mm']:.3g} mm, "
               f"d50 {q['d50_mm']:.3g} mm, d90 {q['d90_mm']:.3g} mm -> {out}")
