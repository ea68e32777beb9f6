"""The ``continuumlab`` command line.

One Typer app; each stage of the pipeline is one command. User errors
(:class:`continuumlab.errors.ContinuumLabError`) become one line on stderr and
exit code 2, never a traceback.
"""

from __future__ import annotations

import sys

import typer

from continuumlab.errors import ContinuumLabError

app = typer.Typer(
    name="continuumlab",
    help="Tendon-driven continuum robots: simulate, validate, collect, learn, identify.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def fail(message: str) -> typer.Exit:
    """Print one line on stderr and return the exit-2 exception to raise."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def main() -> None:
    """Entry point of the ``continuumlab`` script."""
    try:
        app()
    except ContinuumLabError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)


# ---------------------------------------------------------------------------
# Commands. Each stage owns one section; edit only your own.
# ---------------------------------------------------------------------------

# === robot / sweep (issue 2) ===

# === data (issue 3) ===

# === models / benchmark (issue 4) ===


if __name__ == "__main__":
    main()
