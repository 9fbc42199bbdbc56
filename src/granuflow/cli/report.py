"""CLI verb `report`: the method comparison across a finished sweep."""

from __future__ import annotations

from pathlib import Path

import click

from granuflow.cli import cli


@cli.command()
@click.argument("results", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Directory for summary.csv, best_fit.csv, shifts.csv, the figures and curves/ (every GSD read, "
                   "with its record: an input for a later report once the runs are gone).")
def report(results: tuple[Path, ...], out: Path) -> None:
    """Summarise the gsd.csv files RESULTS (a directory: every gsd.csv below it), each identified by
    its record gsd.json: d10/d50/d90 and KS/W1 against sieving (of the same replicate), the Leiden /
    CPM resolution closest to sieving and to settling per point (best_fit.csv), plus GSD figures per
    sweep point (all methods), per method (effect of f and of L) and granulated vs control. Pass an
    earlier report's OUT/curves with new results to extend it: a curve found in both is kept once, a
    run's curve replaces a differing archived one (said as a note), two runs that differ are refused.
    Archives inside a directory RESULTS (another report's curves/) are not read unless passed."""
    from granuflow.report.comparison import report as make_report

    from granuflow.io.tables import read_csv

    notes: list[str] = []
    table, figs = make_report(results, out, notes)
    for note in notes:
        click.echo(f"note: {note}", err=True)
    click.echo(f"{table}, {Path(out) / 'best_fit.csv'} and {len(figs)} figures in {out}")
    slipped = read_csv(table)["bed_follows_drum"] == "no"
    if slipped.any():
        click.echo(f"warning: {int(slipped.sum())} of {slipped.size} GSDs come from granulate runs whose bed did not "
                   "follow the drum (it rocked on a slipping wall: run.complete.json warnings); summary.csv column "
                   "bed_follows_drum", err=True)
