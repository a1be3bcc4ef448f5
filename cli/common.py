"""What every click command shares: format and semantics options, and error mapping.

Errors are mapped here, in one place: a :class:`~raabb.errors.RaabbError` caused by the
user's input is printed as ``Error: <message>`` and exits with code 2 (click's usage-error
code); :class:`~raabb.errors.Cancelled` exits 130. Nothing else is caught: a bug shows
its traceback.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any

import click

from raabb.errors import Cancelled, InvalidParameter, InvalidVectors, PluginError, RaabbError
from raabb.formats import E_RANGE, M_RANGE, Format, Semantics, parse_int_list

USER_ERRORS = (InvalidParameter, InvalidVectors, PluginError)


def handle_errors(fn: Callable) -> Callable:
    """Map raabb's user errors to exit code 2 with a one-line message."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except USER_ERRORS as e:
            click.echo(f"Error: {e}", err=True)
            sys.exit(2)
        except Cancelled as e:
            click.echo(f"Cancelled: {e}", err=True)
            sys.exit(130)
        except KeyboardInterrupt:
            click.echo("Interrupted.", err=True)
            sys.exit(130)
        except RaabbError as e:
            # SolverError and other non-input errors: loud, never a verdict
            click.echo(f"Error: {e}", err=True)
            sys.exit(4)

    return wrapper


def mant_list(text: str) -> list[int]:
    return parse_int_list(text, "--mant", *M_RANGE)


def exp_list(text: str) -> list[int]:
    return parse_int_list(text, "--exp", *E_RANGE)


def server_option(fn: Callable) -> Callable:
    """--server HOST:PORT: run the command on a `raabb serve` instance instead of locally."""
    return click.option("--server", default=None, metavar="HOST:PORT",
                        help="Run on a raabb server (raabb serve) instead of locally; the "
                             "output is the same.")(fn)


def semantics_options(fn: Callable) -> Callable:
    """--nan-minmax, --zero-times-inf, --ftz-convert, --ftz-ops (hardware semantics)."""
    ch = Semantics.CHOICES
    opts = [
        click.option("--nan-minmax", type=click.Choice(ch["nan_minmax"]), default="ignore",
                     show_default=True, help="NaN behaviour of the min/max units."),
        click.option("--zero-times-inf", type=click.Choice(ch["zero_times_inf"]), default="nan",
                     show_default=True, help="What the multiplier returns for 0*inf."),
        click.option("--ftz-convert", type=click.Choice(ch["ftz_convert"]), default="zero",
                     show_default=True,
                     help="With --subnormals ftz: how converters flush tiny results."),
        click.option("--ftz-ops", type=click.Choice(ch["ftz_ops"]), default="zero",
                     show_default=True,
                     help="With --subnormals ftz: how sub/mul flush tiny results."),
    ]
    for o in reversed(opts):
        fn = o(fn)
    return fn


def semantics_from(kw: dict) -> Semantics:
    return Semantics(nan_minmax=kw.pop("nan_minmax"), zero_times_inf=kw.pop("zero_times_inf"),
                     ftz_convert=kw.pop("ftz_convert"), ftz_ops=kw.pop("ftz_ops"))


def formats_from(mants: list[int], exps: list[int], subnormals: str) -> list[Format]:
    return [Format(e, m, subnormals) for e in exps for m in mants]
