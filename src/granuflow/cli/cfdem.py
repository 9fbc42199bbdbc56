"""CLI verbs for CFDEM cases: check a case offline."""

from __future__ import annotations

from pathlib import Path

import click

from granuflow.cli import cli
from granuflow.errors import DeckError


@cli.command("check-case")
@click.argument("case", metavar="DIR", type=click.Path(path_type=Path))
@click.option("--no-dem", is_flag=True, help="Skip the standalone LIGGGHTS run of the DEM deck.")
@click.option("--keep", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Work in this scratch directory and keep it (default: a temporary one, removed).")
def check_case(case: Path, no_dem: bool, keep: Path | None) -> None:
    """Validate the CFDEM case DIR with OpenFOAM's tools, CFDEM's rules and LIGGGHTS, in a scratch
    copy (DIR is not modified). One line per problem; exit code 1 if there is any."""
    from granuflow.cfdem.check import check_case as run_checks

    report = run_checks(case, dem=not no_dem, keep=keep)
    for note in report.notes:
        click.echo(f"note: {note}")
    for problem in report.problems:
        click.echo(str(problem))
    if report.problems:
        raise DeckError(f"{case}: {len(report.problems)} problem(s) in the CFDEM case (listed above)")
    for line in report.passed:
        click.echo(f"ok: {line}")
    click.echo(f"{case}: CFDEM case ok (not run: cfdemSolverPiso itself needs CFDEM)")
