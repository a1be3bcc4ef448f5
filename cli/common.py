"""What every click command shares: exit codes, error mapping, format and semantics options.

Errors are mapped here, in one place (:func:`handle_errors`, and :class:`RaabbGroup` for
anything raised outside a command's body):

=====  =============================================================================
exit   meaning
=====  =============================================================================
0      success (``prove``: proved; ``check``: no false miss, the RTL agrees)
1      a finding: ``prove`` a counterexample, ``check`` a false miss
2      bad input (:data:`USER_ERRORS`: a parameter, a vector file, a plug-in that cannot
       be loaded or that fails while it runs); one ``Error:`` line naming the parameter
3      ``prove``: unknown or timeout (for any format, and no counterexample)
4      ``prove``: solver error (a model failing replay, two solvers disagreeing)
5      ``check --rtl-results``: the RTL differs from the model but never falsely misses
6      ``--server``: the server could not answer (unreachable, overloaded, shutting down);
       ``--cluster``/``--scheduler``: the Dask cluster could not be reached or lost work
70     internal error: a bug in raabb (or its server); one line says where the details
       (the traceback) were written. Never a verdict.
130    interrupted (Ctrl-C, or a cancelled call); 143 terminated (SIGTERM)
=====  =============================================================================

No input gives a traceback: an unexpected exception is written to a crash report
(:func:`crash_report`) and the command exits :data:`EXIT_INTERNAL`.
"""

from __future__ import annotations

import contextlib
import datetime
import functools
import os
import pathlib
import platform
import signal
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator
from typing import Any

import click

from raabb import __version__
from raabb.errors import (AlgorithmStyleError, Cancelled, InvalidParameter, InvalidVectors,
                          PluginError, RaabbError)
from raabb.formats import (DATAPATHS, E_RANGE, M_RANGE, SUBNORMALS, Format, Semantics,
                           parse_int_list)

USER_ERRORS = (InvalidParameter, InvalidVectors, PluginError, AlgorithmStyleError)

EXIT_OK = 0
EXIT_FOUND = 1
EXIT_USAGE = 2
EXIT_UNKNOWN = 3
EXIT_SOLVER = 4
EXIT_MISMATCH = 5
EXIT_REMOTE = 6
EXIT_INTERNAL = 70          # EX_SOFTWARE of sysexits.h
EXIT_INTERRUPTED = 130      # 128 + SIGINT
EXIT_TERMINATED = 143       # 128 + SIGTERM

#: the exit-code lines of each command's --help (``\b``: click keeps the lines as they are)
EXIT_HELP_COMMON = ("  2 bad input (one Error: line naming the parameter)\n"
                    "  6 --server could not answer\n"
                    "  70 internal error (a bug: one line says where the details are)\n"
                    "  130 interrupted, 143 terminated (SIGTERM)")


def exit_help(*lines: str) -> str:
    """The ``Exit codes:`` block of a command's help: its own lines, then the common ones."""
    return "\b\nExit codes:\n" + "".join(f"  {ln}\n" for ln in lines) + EXIT_HELP_COMMON


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that ``finally`` blocks run (workers are
    stopped, partial results written) before the command exits 143."""


def crash_dir() -> pathlib.Path:
    """Where crash reports go: ``$RAABB_CRASH_DIR``, else ``$XDG_STATE_HOME/raabb/crash``
    (``~/.local/state/raabb/crash``); the temporary directory if that cannot be made."""
    d = os.environ.get("RAABB_CRASH_DIR")
    if d:
        return pathlib.Path(d)
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"),
                                                           ".local", "state")
    return pathlib.Path(base) / "raabb" / "crash"


def crash_report(e: BaseException) -> str:
    """Write ``e``'s traceback, the command line and the versions to a new file; its path."""
    now = datetime.datetime.now()
    text = (f"raabb {__version__} internal error, {now.isoformat(timespec='seconds')}\n"
            f"command: {' '.join(sys.argv)}\n"
            f"python {platform.python_version()} on {platform.platform()}\n\n"
            + "".join(traceback.format_exception(type(e), e, e.__traceback__)))
    name = f"raabb-crash-{now:%Y%m%d-%H%M%S}-{os.getpid()}.txt"
    for d in (crash_dir(), pathlib.Path(tempfile.gettempdir())):
        try:
            d.mkdir(parents=True, exist_ok=True)
            path = d / name
            path.write_text(text)
            return str(path)
        except OSError:
            continue
    sys.stderr.write(text)      # nowhere to write it: the traceback itself, once
    return "standard error"


def _internal(e: BaseException) -> None:
    where = crash_report(e)
    msg = str(e).splitlines()[0] if str(e) else ""
    click.echo(f"Error: internal error ({type(e).__name__}{': ' + msg if msg else ''}); "
               f"this is a bug in raabb, not a verdict. Details: {where}", err=True)
    sys.exit(EXIT_INTERNAL)


def exit_code_of(e: RaabbError) -> int:
    """The exit code of a raabb error that is not bad input (the one table, above)."""
    from raabb.errors import ClusterError, SolverError

    if isinstance(e, SolverError):
        return EXIT_SOLVER
    if isinstance(e, ClusterError):
        return EXIT_REMOTE
    code = getattr(e, "code", None)          # cli.client.RemoteError
    if code is not None:
        return EXIT_INTERNAL if getattr(code, "name", "") == "INTERNAL" else EXIT_REMOTE
    return EXIT_INTERNAL


def handle_errors(fn: Callable) -> Callable:
    """Map every exception of a command to its exit code with a one-line message."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (click.exceptions.ClickException, click.exceptions.Exit,
                click.exceptions.Abort):
            raise                                # click's own usage errors (exit 2)
        except USER_ERRORS as e:
            click.echo(f"Error: {e}", err=True)
            sys.exit(EXIT_USAGE)
        except Cancelled as e:
            click.echo(f"Cancelled: {e}", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except Terminated:
            click.echo("Terminated.", err=True)
            sys.exit(EXIT_TERMINATED)
        except KeyboardInterrupt:
            click.echo("Interrupted.", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except RaabbError as e:
            # SolverError, a failed server call: loud, never a verdict
            code = exit_code_of(e)
            if code == EXIT_INTERNAL:
                _internal(e)
            click.echo(f"Error: {e}", err=True)
            sys.exit(code)
        except Exception as e:  # the one place a bug becomes exit 70 (and a crash report)
            _internal(e)

    return wrapper


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """While the body runs, SIGTERM raises :class:`Terminated` in the main thread."""
    def on_term(signum: int, frame: Any) -> None:
        raise Terminated()

    try:
        old = signal.signal(signal.SIGTERM, on_term)
    except ValueError:           # not the main thread (an embedding caller): leave it
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


class RaabbGroup(click.Group):
    """The ``raabb`` group: SIGTERM becomes :class:`Terminated`, and whatever escapes a
    command (or click's parameter conversion) is mapped as :func:`handle_errors` maps it;
    Ctrl-C exits 130, never click's "Aborted!" with exit 1."""

    def invoke(self, ctx: click.Context) -> Any:
        with sigterm_raises():
            try:
                return handle_errors(super().invoke)(ctx)
            except click.UsageError as e:
                # click's usage errors, as one line like every other bad input
                where = f"raabb {e.ctx.command_path.split(' ', 1)[-1]} --help" if e.ctx \
                    else "raabb --help"
                click.echo(f"Error: {e.format_message()} (see {where})", err=True)
                sys.exit(EXIT_USAGE)


def algorithm_refs(text: str, *, remote: bool = False, single: bool = False) -> list[tuple]:
    """The ``--algorithm`` items as :data:`raabb.isolation.Ref` tuples, checked.

    A plug-in is loaded once in an isolated process (:func:`raabb.isolation.describe`)
    to report a broken one before any work starts -- never in this process. With
    ``remote`` the server loads it instead (the file is only checked to exist).
    """
    from raabb import isolation

    refs = [isolation.ref_of(text)] if single else isolation.refs_of(text)
    if not remote:
        for r in refs:
            if r[0] != "builtin":
                isolation.describe(r)
    return refs


def run_isolated(target: Callable, *args: Any, refs: list[tuple], **kw: Any) -> Any:
    """``target(*args, **kw)`` of :mod:`cli.isolated` in an isolated process (plug-ins)."""
    from raabb import isolation

    plugins = [isolation.ref_name(r) for r in refs if r[0] != "builtin"]
    timeout = kw.pop("isolation_timeout", None)
    grace = kw.pop("isolation_grace", isolation.STOP_GRACE)
    should_stop = kw.pop("should_stop", None)
    on_progress = kw.pop("on_progress", None)
    return isolation.run(target, args, kw, timeout=timeout, should_stop=should_stop,
                         on_progress=on_progress, plugin=", ".join(plugins) or None,
                         name="raabb-plugin-run", grace=grace)


def cluster_options(fn: Callable) -> Callable:
    """--cluster local[:N] and --scheduler tcp://HOST:8786: run the work on Dask."""
    opts = [
        click.option("--cluster", default=None, metavar="local[:N]",
                     help="Run the work on a Dask LocalCluster of N worker processes started "
                          "here (local: one per CPU); the numbers do not depend on it."),
        click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
                     help="Run the work on an existing Dask cluster (dask scheduler / dask "
                          "worker; README).")
    ]
    for o in reversed(opts):
        fn = o(fn)
    return fn


@contextlib.contextmanager
def executor_from(kw: dict, jobs: int = 1, *, quiet: bool = False) -> Iterator[Any]:
    """The executor of --cluster / --scheduler (popped from ``kw``) or --jobs; with a
    cluster, says on standard error where it runs and the dashboard's address."""
    from raabb import executors

    cluster, scheduler = kw.pop("cluster", None), kw.pop("scheduler", None)
    if cluster is not None:
        executors.parse_cluster(cluster)            # bad input before anything starts
    if scheduler is not None:
        executors.check_scheduler(scheduler)
    with executors.from_options(cluster, scheduler, jobs) as ex:
        if ex.kind == "dask" and not quiet:
            click.echo(f"dask: {ex.describe()}; dashboard: {ex.dashboard or 'none'}", err=True)
        yield ex


def mant_list(text: str) -> list[int]:
    return parse_int_list(text, "--mant", *M_RANGE)


def exp_list(text: str) -> list[int]:
    return parse_int_list(text, "--exp", *E_RANGE)


def server_option(fn: Callable) -> Callable:
    """--server HOST:PORT (run the command on a `raabb serve` instance instead of locally),
    with --tls-ca, --token-file and --deadline for that connection."""
    opts = [
        click.option("--server", default=None, metavar="HOST:PORT",
                     help="Run on a raabb server (raabb serve) instead of locally; the "
                          "output is the same."),
        click.option("--tls-ca", default=None, envvar="RAABB_TLS_CA", metavar="PEM",
                     help="With --server: connect over TLS, trusting this CA certificate "
                          "(env RAABB_TLS_CA)."),
        click.option("--token-file", default=None, envvar="RAABB_TOKEN_FILE", metavar="FILE",
                     help="With --server: send the bearer token in FILE (env "
                          "RAABB_TOKEN_FILE)."),
        click.option("--deadline", "deadline_text", default=None, metavar="SECONDS",
                     help="With --server: give up after this long [default: prove: --timeout "
                          "+ 30; sweep: 86400; check: 3600]."),
    ]
    for o in reversed(opts):
        fn = o(fn)
    return fn


def client_from(server: str, kw: dict) -> Any:
    """A :class:`cli.client.Client` for ``--server`` and the connection options in ``kw``
    (popped)."""
    from cli.client import Client

    tls_ca, token_file = kw.pop("tls_ca", None), kw.pop("token_file", None)
    deadline = kw.pop("deadline_text", None)
    if deadline is not None:
        try:
            d = float(deadline)
        except ValueError:
            d = float("nan")
        if not 0 < d <= 10**7:
            raise InvalidParameter("--deadline", "seconds in (0, 10^7]", deadline)
        deadline = d
    return Client(server, tls_ca=tls_ca, token_file=token_file, deadline=deadline)


def pop_client_options(kw: dict) -> None:
    """Drop the connection options of a local run (they only apply with --server)."""
    for k in ("tls_ca", "token_file", "deadline_text"):
        kw.pop(k, None)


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


def datapath_options(fn: Callable) -> Callable:
    """--datapath (a named preset), --overflow, --convert, --zero-sign: the datapath's
    operators where they differ from IEEE 754 (raabb.formats.Semantics, DATAPATHS)."""
    ch = Semantics.CHOICES
    opts = [
        click.option("--datapath", type=click.Choice(list(DATAPATHS)), default="ieee",
                     show_default=True,
                     help="A named datapath. flopoco: the authors' FloPoCo-built RTL "
                          "(--subnormals flopoco --overflow inf --convert phase1 --zero-sign "
                          "rne); an option given explicitly overrides the preset."),
        click.option("--overflow", type=click.Choice(ch["overflow"]), default="ieee",
                     show_default=True,
                     help="ieee: IEEE 754 7.4 (toward zero gives the largest finite value); "
                          "inf: infinity in every direction (FloPoCo)."),
        click.option("--convert", type=click.Choice(ch["convert"]), default="ieee",
                     show_default=True,
                     help="The input converters: ieee (correctly rounded) or phase1 (the "
                          "authors' phase 1 as built: truncated port, one ulp outward even "
                          "when exact, -0 -> +0)."),
        click.option("--zero-sign", type=click.Choice(ch["zero_sign"]), default="ieee",
                     show_default=True,
                     help="Sign of an exact zero x - x: ieee (-0 under RTN) or rne (+0 in "
                          "every direction, as FloPoCo)."),
    ]
    for o in reversed(opts):
        fn = o(fn)
    return fn


def _explicit(name: str) -> bool:
    """Whether the current command's option ``name`` was given on the command line."""
    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return True
    src = ctx.get_parameter_source(name)
    return src is not None and src.name not in ("DEFAULT", "DEFAULT_MAP")


def semantics_from(kw: dict) -> Semantics:
    """The Semantics of the command's options (popped from ``kw``); with --datapath, the
    preset fills every datapath option not given explicitly (see :func:`datapath_from`)."""
    return datapath_from(kw, None)[0]


def datapath_from(kw: dict, subnormals: str | None) -> tuple[Semantics, str | None]:
    """(Semantics, subnormal mode) of the command's options, popped from ``kw``.

    --datapath NAME applies raabb.formats.DATAPATHS[NAME] to each option (including
    --subnormals) that the command line did not give explicitly.
    """
    preset = DATAPATHS[kw.pop("datapath", "ieee")]
    values = {}
    for name in Semantics.CHOICES:
        if name in kw:
            v = kw.pop(name)
            values[name] = preset[name] if name in preset and not _explicit(name) else v
        elif name in preset:
            values[name] = preset[name]
    if subnormals is not None and "subnormals" in preset and not _explicit("subnormals"):
        subnormals = preset["subnormals"]
    if subnormals is not None and subnormals not in SUBNORMALS:
        raise InvalidParameter("--subnormals", "one of " + ", ".join(SUBNORMALS), subnormals)
    return Semantics(**values), subnormals


def modelled_datapath_only(fmts: list[Format], sem: Semantics, what: str) -> None:
    """Refuse a format or hardware semantics the prover's abstract rounding model has no
    facts for (raabb.backends.abstract.MODELLED: today every choice of Semantics, FloPoCo's
    datapath included), naming the option that selects it: --datapath if that preset was
    given and selects it, else the option itself (--subnormals, --overflow, --convert, ...)."""
    from raabb.backends import abstract

    ctx = click.get_current_context(silent=True)
    preset = ctx.params.get("datapath") if ctx is not None else None
    for f in fmts:
        try:
            abstract.check_modelled(f, sem)
        except InvalidParameter as e:
            if preset not in (None, "ieee") and not _explicit(e.parameter.lstrip("-").replace("-", "_")):
                raise InvalidParameter("--datapath", f"a datapath whose choices are modelled {what} "
                                       f"({e.parameter} must be {e.allowed})", preset) from e
            raise


def formats_from(mants: list[int], exps: list[int], subnormals: str) -> list[Format]:
    return [Format(e, m, subnormals) for e in exps for m in mants]
