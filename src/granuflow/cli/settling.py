"""CLI verbs (liquid settling): `granuflow settle DIR` and `granuflow bench settle`."""

from __future__ import annotations

from pathlib import Path

import click

from granuflow.cli import cli
from granuflow.cli.analysis import bench


@cli.command()
@click.argument("run_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="gsd.csv to write (method `settle`; its record gsd.json beside it). Default: DIR/post/gsd.csv.")
@click.option("--granules", "granules_path", type=click.Path(path_type=Path), default=None,
              help="Per-granule table with height and settling speeds. Default: beside --out as granules.csv.")
@click.option("--over-time", "time_path", type=click.Path(path_type=Path), default=None,
              help="The GSD's quantiles in every frame. Default: beside --out as gsd_time.csv.")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Plot of size against settling speed. Default: beside --out as settle.png.")
def settle(run_dir: Path, out: Path | None, granules_path: Path | None, time_path: Path | None,
           plot_path: Path | None) -> None:
    """GSD of a finished settle run DIR: bridge-network granules in the last frame before the first
    granule reaches the floor (gsd.csv + gsd.json, granules.csv, gsd_time.csv, settle.png)."""
    from granuflow.analysis import settle as settling

    result = settling.analyse(run_dir)
    out = out or run_dir / "post" / "gsd.csv"
    settling.write_outputs(result, out, granules_path, time_path, plot_path)
    q = result.gsd().quantiles()
    click.echo(f"{run_dir}: measured at t = {result.frame.time:.4g} s ({result.reason}; run ended by "
               f"{result.end_reason} at {result.end_time:.4g} s); {len(result.frame.granules.table)} granules; "
               f"d10 {q['d10_mm']:.3g} mm, d50 {q['d50_mm']:.3g} mm, d90 {q['d90_mm']:.3g} mm; granules/singlets "
               f"speed ratio {settling.speed_ratio(result):.3g} -> {out}")


@bench.command("settle")
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--from", "source", required=True, type=click.Path(path_type=Path),
              help="Completed granulate run dir: the state every variant settles.")
@click.option("--fill", type=float, required=True, help="Fill level of that run (fraction).")
@click.option("--liquid", type=float, required=True, help="Liquid content of that run (fraction).")
@click.option("--workdir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Where the settle runs go.")
@click.option("--cells", default="0.75e-3,1.5e-3,3e-3", help="Comma-separated settle.fluid_cell_size values [m].")
@click.option("--intervals", default="25,50,100", help="Comma-separated settle.coupling_interval values [steps].")
@click.option("--laws", default="DiFeliceDrag,SchillerNaumannDrag", help="Comma-separated settle.drag_model values.")
@click.option("--offsets", default="0,0.37,0.71",
              help="Bed x offsets as fractions of a cell (>= 2; the run-to-run scatter at the default settings).")
@click.option("--end-time", type=float, default=None, help="Override settle.end_time [s].")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Markdown table to write (numbers also as JSON beside it).")
def bench_settle(config, source, fill, liquid, workdir, cells, intervals, laws, offsets, end_time, out):
    """Wall time per simulated second against grid size and coupling interval K, and the settling
    GSD's change (KS, W1) with grid, K and drag law against the run-to-run scatter."""
    from granuflow.bench.settle import run_benchmark, table_markdown, write

    floats = lambda s: tuple(float(v) for v in s.split(",") if v.strip())  # noqa: E731
    res = run_benchmark(config, source, workdir, fill=fill, liquid=liquid, cells=floats(cells),
                        intervals=tuple(int(v) for v in intervals.split(",") if v.strip()),
                        laws=tuple(v.strip() for v in laws.split(",") if v.strip()), offsets=floats(offsets),
                        end_time=end_time)
    write(res, out)
    click.echo(table_markdown(res))
