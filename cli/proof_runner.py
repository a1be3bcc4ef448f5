"""Proofs for the service, run where forking is safe.

:func:`proofs.prover.prove` solves its queries in worker processes made with ``fork``. A
gRPC server process must not fork: its core threads are running (seen here: the forked
workers crash, "Other threads are currently calling into gRPC, skipping fork() handlers").
So the service runs each uncached proof in a fresh process of a *forkserver* (a clean
interpreter that never imported grpc; this module imports no grpc either), where the prover
may fork as it likes; one proof per process also keeps concurrent proofs apart.

Proof processes run at a lower CPU priority (:data:`NICENESS`) than the server, so a long
proof does not slow the quick calls down. The process supervision itself (process groups,
stop requests, killing, dying with the server) is :func:`raabb.isolation.run`'s.
Cache hits need no process: :func:`cached_verdict`
reads the prover's cache in the server process (a look-up: no solver, no fork).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from proofs import prover
from proofs.prover import Verdict
from raabb import isolation
from raabb.arith import Algorithm
from raabb.formats import Format, Semantics

#: modules the forkserver imports once, so each proof process starts warm
PRELOAD = ["cli.proof_runner", "cli.isolated", "proofs.prover", "proofs.campaign", "proofs.statements",
           "proofs.search", "raabb.isolation", "raabb.sweep", "raabb.backends.bounds",
           "raabb.backends.numpy"]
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
        isolation.add_preload(PRELOAD)
        _ctx = isolation.context()
    return _ctx


def warm_up() -> None:
    """Start the forkserver now (it imports the prover once: about a second)."""
    p = context().Process(target=_noop)
    p.start()
    p.join()


def _noop() -> None:
    pass


def spec_of(alg: Algorithm, source: tuple[str, str, str] | None) -> tuple:
    """A picklable description of ``alg`` (a :data:`raabb.isolation.Ref`): a built-in's
    name, or plug-in source."""
    if source is not None:
        return ("source", *source)
    return ("builtin", alg.name)


def cached_verdict(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, *,
                   crosscheck: float, second_solver: str | None = None,
                   crosscheck_goals=prover.DEFAULT_CROSS_GOALS) -> Verdict | None:
    """The cached verdict :func:`prover.prove` would return, or None (prover.cached)."""
    return prover.cached(alg, fmt, sem, inputs, crosscheck=crosscheck, second_solver=second_solver,
                         crosscheck_goals=crosscheck_goals)


def prove_in_process(alg: Algorithm, source: tuple[str, str, str] | None, fmt: Format,
                     sem: Semantics, inputs: Format, *, should_stop: Callable[[], bool],
                     poll: float = 0.05, **options: Any) -> Verdict:
    """:func:`prover.prove` in a fresh forkserver process (:func:`raabb.isolation.run`);
    ``should_stop`` stops it.

    Args:
        alg: the algorithm (a built-in, or a stand-in for the plug-in in ``source``).
        source: (source text, function, label) for a plug-in, else None.
        should_stop: polled every ``poll`` s; when true the proof is asked to stop (the
            prover terminates its workers), and its process group is killed if it has not
            ended :data:`STOP_GRACE` s later: :class:`~raabb.errors.Cancelled`.
        options: prove()'s keyword options (timeout, jobs, crosscheck, search_budget,
            use_cache).

    Raises:
        Cancelled: stopped by ``should_stop``.
        InvalidParameter: the prover refused an option.
        PluginFailed: a plug-in that raised, exited or crashed its process.
        SolverError: the prover's solver error.
        InternalError: a proof process of a built-in that died, or a bug in it.
    """
    from cli.isolated import prove_target

    ref = spec_of(alg, source)
    return isolation.run(prove_target, (ref, fmt, sem, inputs), options,
                         should_stop=should_stop, poll=poll, grace=STOP_GRACE,
                         plugin=isolation.ref_name(ref) if source is not None else None,
                         name=f"{PROCESS_PREFIX}{fmt.name}", niceness=NICENESS,
                         # the forkserver's environment is the one it started with
                         env={"RAABB_CACHE": str(prover.cache_dir())})


__all__ = ["cached_verdict", "context", "prove_in_process", "spec_of", "warm_up"]
