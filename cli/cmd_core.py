"""Core commands: ``raabb algorithms`` (and, from the core issue, sweep and check)."""

from __future__ import annotations

import click

from raabb import algorithms


@click.command("algorithms")
def algorithms_cmd() -> None:
    """List the built-in algorithms."""
    for name, alg in algorithms.BUILTINS.items():
        click.echo(f"{name:22s} {alg.summary}")


def register(main: click.Group) -> None:
    main.add_command(algorithms_cmd)
