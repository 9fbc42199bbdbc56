"""The ``granuflow`` command: thin shells over the library; logging is set up here only."""

from __future__ import annotations

import logging
import sys

import click

from granuflow.errors import GranuflowError


@click.group(context_settings={"help_option_names": ["-h", "--help"], "show_default": True})
@click.version_option(package_name="granuflow")
@click.option("-v", "--verbose", is_flag=True, help="Debug logging.")
def cli(verbose: bool) -> None:
    """Workflow for LIGGGHTS DEM studies of wet drum granulation."""
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")


def _register() -> None:
    from granuflow.cli import analysis, bench_planted, cfdem, engine, report, settling, sieving  # noqa: F401  (each module adds its verbs to `cli`)


def main(argv: list[str] | None = None) -> int:
    _register()
    try:
        cli.main(args=argv, standalone_mode=False)
    except GranuflowError as exc:
        click.echo(f"error: {exc}", err=True)
        return exc.exit_code
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
