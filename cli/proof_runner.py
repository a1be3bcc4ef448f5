"""Proofs for the service, run where forking is safe.

:func:`proofs.prover.prove` solves its queries in worker processes made with ``fork``. A
gRPC server process must not fork: its core threads are running (seen here: the forked
workers crash, "Other threads are currently calling into gRPC, skipping fork() handlers").
So the service runs each uncached proof in a fresh process of a *forkserver* (a clean
interpreter that never imported grpc; this module imports no grpc either), where the prover
may fork as it likes; one proof per process also keeps concurrent proofs apart.

Proof processes run at a lower CPU priority (:data:`NICENESS`) than the server, so a long
proof does not slow the quick calls down. Cache hits need no process: :func:`cached_verdict`
reads the prover's cache in the server process (a look-up: no solver, no fork).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import time
from collections.abc import Callable
from typing import Any

from proofs import prover
from proofs.prover import Verdict
from raabb import algorithms
from raabb.arith import Algorithm
from raabb.errors import (AlgorithmStyleError, BackendUnavailable, Cancelled, InvalidParameter,
                          PluginError, RaabbError, ReplayMismatch, SolverError)
from raabb.formats import Format, Semantics

#: modules the forkserver imports once, so each proof process starts warm
PRELOAD = ["cli.proof_runner", "proofs.prover", "proofs.statements", "proofs.search",
           "raabb.sweep", "raabb.backends.bounds", "raabb.backends.numpy"]
#: the name of every proof process starts with this
PROCESS_PREFIX = "raabb-prove-"
#: proof processes run this much nicer than the server (Unix nice increment)
NICENESS = 10
#: after a stop request, seconds a proof process gets to end on its own before it is killed
STOP_GRACE = 5.0

_ctx: Any = None


def context() -> Any:
    """The forkserver context (started on first use, with :data:`PRELOAD`)."""
    global _ctx
    if _ctx is None:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        _ctx = ctx
    return _ctx


def warm_up() -> None:
    """Start the forkserver now (it imports the prover once: about a second)."""
    p = context().Process(target=_noop)
    p.start()
    p.join()


def _noop() -> None:
    pass


def spec_of(alg: Algorithm, source: tuple[str, str, str] | None) -> tuple:
    """A picklable description of ``alg``: a built-in's name, or plug-in source."""
    if source is not None:
        return ("source", *source)
    return ("builtin", alg.name)


def _resolve(spec: tuple) -> Algorithm:
    if spec[0] == "builtin":
        return algorithms.BUILTINS[spec[1]]
    _, text, function, label = spec
    return algorithms.load_source(text, function, label=label)


def cached_verdict(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, *,
                   crosscheck: float, second_solver: str | None = None) -> Verdict | None:
    """The cached verdict :func:`prover.prove` would return, or None (prover.cached)."""
    return prover.cached(alg, fmt, sem, inputs, crosscheck=crosscheck, second_solver=second_solver)


def _child(spec: tuple, fmt: Format, sem: Semantics, inputs: Format, options: dict,
           cache: str, stop: Any, conn: multiprocessing.connection.Connection) -> None:
    """The proof process: prove, send the outcome, exit. A bug's traceback goes to stderr
    (the server's log) and the process exits without an answer (the server says INTERNAL)."""
    # a process group of its own: the server can kill the proof and its solver workers at once
    os.setpgrp()
    # below the server's priority (its workers inherit it): a long proof takes the CPU the
    # quick calls leave, and cannot slow them down
    os.nice(NICENESS)
    # the forkserver's environment is the one it started with: use the server's cache now
    os.environ["RAABB_CACHE"] = cache
    try:
        v = prover.prove(_resolve(spec), fmt, sem, inputs, should_stop=stop.is_set, **options)
        conn.send(("ok", v))
    except Cancelled as e:
        conn.send(("cancelled", str(e)))
    except InvalidParameter as e:
        conn.send(("invalid", str(e.parameter), str(e.allowed), repr(e.value)))
    except RaabbError as e:
        conn.send(("error", type(e).__name__, str(e)))
    finally:
        conn.close()


class _Invalid(InvalidParameter):
    """An InvalidParameter from the proof process (its value as repr text)."""

    def __init__(self, parameter: str, allowed: str, value_repr: str) -> None:
        self.parameter, self.allowed, self.value = parameter, allowed, value_repr
        ValueError.__init__(self, f"{parameter} must be {allowed}; got {value_repr}")


def prove_in_process(alg: Algorithm, source: tuple[str, str, str] | None, fmt: Format,
                     sem: Semantics, inputs: Format, *, should_stop: Callable[[], bool],
                     poll: float = 0.05, **options: Any) -> Verdict:
    """:func:`prover.prove` in a fresh forkserver process; ``should_stop`` stops it.

    Args:
        alg: the algorithm (a built-in, or loaded from ``source``).
        source: (source text, function, label) for a plug-in, else None.
        should_stop: polled every ``poll`` s; when true the proof is asked to stop (the
            prover terminates its workers) and :class:`~raabb.errors.Cancelled` is raised.
        options: prove()'s keyword options (timeout, jobs, crosscheck, search_budget,
            use_cache).

    Raises:
        Cancelled: stopped by ``should_stop``.
        InvalidParameter: the prover refused an option.
        SolverError: the prover's solver error, or a proof process that died.
    """
    ctx = context()
    stop = ctx.Event()
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(spec_of(alg, source), fmt, sem, inputs, options,
                                            str(prover.cache_dir()), stop, send),
                       name=f"{PROCESS_PREFIX}{fmt.name}")
    proc.start()
    send.close()
    stopped_at: float | None = None
    try:
        while not recv.poll(poll):
            if not proc.is_alive() and not recv.poll(0):
                raise SolverError(f"the proof process died (exit code {proc.exitcode}); its "
                                  "traceback is in the server's log")
            if stopped_at is None and should_stop():
                stop.set()
                stopped_at = time.monotonic()
            elif stopped_at is not None and time.monotonic() - stopped_at > STOP_GRACE:
                raise Cancelled("the proof did not stop in time; its processes were killed")
        try:
            outcome = recv.recv()
        except EOFError:
            raise SolverError(f"the proof process died (exit code {proc.exitcode}); its "
                              "traceback is in the server's log") from None
    finally:
        stop.set()                 # (no-op once the proof has answered)
        recv.close()
        late = stopped_at is not None and time.monotonic() - stopped_at > STOP_GRACE
        proc.join(0 if late else STOP_GRACE)
        if proc.is_alive():
            # stuck (a solver call that polls nothing): the proof and its workers, at once
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:      # not yet a group leader
                proc.kill()
            proc.join()
    kind = outcome[0]
    if kind == "ok":
        return outcome[1]
    if kind == "cancelled":
        raise Cancelled(outcome[1])
    if kind == "invalid":
        raise _Invalid(*outcome[1:])
    cls = _ERRORS.get(outcome[1])
    if cls is not None:
        raise cls(outcome[2])
    raise SolverError(f"{outcome[1]}: {outcome[2]}")


#: the proof process's errors raised again by name (their messages say everything)
_ERRORS: dict[str, type[RaabbError]] = {c.__name__: c for c in (
    SolverError, ReplayMismatch, BackendUnavailable, PluginError, AlgorithmStyleError)}


__all__ = ["cached_verdict", "context", "prove_in_process", "spec_of", "warm_up"]
