"""The gRPC service (``raabb serve``): a thin servicer over the domain calls the CLI uses.

Each RPC parses its request (:mod:`cli.wire`, which names bad fields), calls the same
function the command calls -- :func:`proofs.prover.prove`, :func:`raabb.sweep.run_sweep`,
:func:`raabb.sweep.check_vectors` -- and converts the result back. Long work gets a
``should_stop`` that turns true when the client cancels, its deadline passes, or the server
stops after its grace period (``context.add_callback``, ``is_active``, ``time_remaining``).

Every Verifier method goes through one wrapper (:meth:`VerifierServicer._serving`) that
admits the call (at most ``max_concurrent`` in flight, else RESOURCE_EXHAUSTED) and maps
what the call raised to a status, in one place (:func:`status_of`):

==============================================  ==============================================
raised                                          status
==============================================  ==============================================
:class:`~cli.wire.FieldError`,                  INVALID_ARGUMENT, with a google.rpc.BadRequest
:class:`~raabb.errors.InvalidParameter`,        field violation naming the request field
:class:`~raabb.errors.InvalidVectors`,          (``format.frac_bits``, ``vectors[3].box_min.y``)
:class:`~raabb.errors.PluginError`,
:class:`~raabb.errors.AlgorithmStyleError`
plug-in source, server without --allow-plugins  PERMISSION_DENIED (it is code execution)
:class:`~raabb.errors.Cancelled`                DEADLINE_EXCEEDED past the client's deadline,
                                                else CANCELLED
:class:`~raabb.errors.BackendUnavailable`       FAILED_PRECONDITION
anything else                                   INTERNAL, logged with its traceback
==============================================  ==============================================

A verdict of ``unknown`` is an ordinary result (status OK). Bytes that do not parse as the
request message are INVALID_ARGUMENT naming ``request`` (:class:`Malformed`); a call
without the bearer token of ``--token-file`` is UNAUTHENTICATED (:class:`TokenInterceptor`).

**Plug-ins never run in the server process.** Plug-in source (``--allow-plugins``) is
loaded in an isolated process (:func:`raabb.isolation.describe`, within
:data:`PLUGIN_LOAD_TIMEOUT` and the deadline) and the Prove, Sweep or Check work that runs
it happens in another (:func:`raabb.isolation.run`): a plug-in that raises, exits, crashes
its interpreter or returns the wrong type is INVALID_ARGUMENT naming what it did; one that
hangs is stopped by the deadline (or the load time limit), its process group killed.

Health (grpc.health.v1) reports SERVING for ``""`` and ``raabb.v1.Verifier`` while the
server can take a call: NOT_SERVING while all ``max_concurrent`` slots are taken
(readiness; SERVING again when one frees) and from the start of a shutdown. Server
reflection lists the Verifier, health and reflection services. :meth:`Server.shutdown`
(what SIGTERM runs) sets every health status to NOT_SERVING first, then stops accepting
calls and lets the calls in flight finish within the grace period; calls still running then
are cancelled, which stops their work.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import hmac
import itertools
import logging
import math
import os
import pathlib
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import grpc
from google.rpc import code_pb2, error_details_pb2, status_pb2
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection
from grpc_status import rpc_status

from cli import isolated, proof_runner, wire
from cli.rpc.raabb.v1 import raabb_pb2 as pb
from cli.rpc.raabb.v1 import raabb_pb2_grpc as pb_grpc
from cli.wire import FieldError
from proofs import prover
from proofs.second import SOLVERS
from raabb import __version__, algorithms, isolation
from raabb import sweep as sweep_mod
from raabb import vectors as vectors_mod
from raabb.arith import Algorithm
from raabb.errors import (AlgorithmStyleError, BackendUnavailable, Cancelled, InvalidParameter,
                          InvalidVectors, PluginError, TimedOut)
from raabb.vectors import Vectors

log = logging.getLogger("raabb.service")

SERVICE_NAME = pb.DESCRIPTOR.services_by_name["Verifier"].full_name   # raabb.v1.Verifier
DEFAULT_MAX_CONCURRENT = 16
DEFAULT_MAX_MESSAGE_MB = 16
#: vectors one Check call may send (about 120 bytes each on the server)
MAX_CHECK_VECTORS = 1_000_000
#: the defaults of `raabb prove` and `raabb sweep` for unset options
PROVE_TIMEOUT, PROVE_JOBS, PROVE_CROSSCHECK, PROVE_SEARCH = 120.0, 2, 2.0, 20.0
PROVE_SECOND_TIMEOUT = 30.0
PROVE_GLUE = 0.0   # W off by default, as raabb prove (proofs/prover.py: prove)
SWEEP_JOBS = 1
#: a proof's time budget is clipped to the client's deadline plus this (s), so the parts of
#: a proof that poll no should_stop (in-process solver calls) end soon after the deadline
DEADLINE_SLACK = 1.0
#: how results name a plug-in sent without a label
PLUGIN_LABEL = "<plug-in>"
#: seconds plug-in source may take to load (in an isolated process) before the call fails
PLUGIN_LOAD_TIMEOUT = isolation.LOAD_TIMEOUT
#: addresses a server may listen on without TLS and a token
LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1", "[::1]")


# --- one call's view of its context ---------------------------------------------------------
class Call:
    """The domain's view of one RPC: ``should_stop`` and the time left."""

    def __init__(self, context: grpc.ServicerContext) -> None:
        self.context = context
        self._ended = threading.Event()
        if not context.add_callback(self._ended.set):
            self._ended.set()        # the RPC has already terminated

    def remaining(self) -> float | None:
        """Seconds to the client's deadline (None: no deadline)."""
        return self.context.time_remaining()

    def deadline_passed(self) -> bool:
        r = self.remaining()
        return r is not None and r <= 0

    def should_stop(self) -> bool:
        """True once the client cancelled, the deadline passed or the server stopped the call."""
        return self._ended.is_set() or not self.context.is_active() or self.deadline_passed()


class RpcStatus(Exception):
    """A status the servicer decides itself (policy, not a domain error)."""

    def __init__(self, code: grpc.StatusCode, message: str) -> None:
        super().__init__(message)
        self.code = code


# --- the one error mapping ------------------------------------------------------------------
def _field_of(e: Exception) -> str:
    if isinstance(e, InvalidParameter):
        return str(e.parameter).lstrip("-").replace("-", "_")
    if isinstance(e, InvalidVectors):
        row = f"[{e.row}]" if e.row is not None else ""
        return f"vectors{row}" + (f".{e.field}" if e.field else "")
    return "algorithm"      # PluginError, AlgorithmStyleError: only plug-ins raise them


def status_of(e: Exception, call: Call | None, method: str) -> tuple[grpc.StatusCode, str, str]:
    """(code, message, field) for what a call raised; field is "" unless the input was bad.

    The one place errors become statuses; unexpected errors are logged here.
    """
    if isinstance(e, RpcStatus):
        return e.code, str(e), ""
    if isinstance(e, (InvalidParameter, InvalidVectors, PluginError, AlgorithmStyleError)):
        field = _field_of(e)
        msg = str(e) if isinstance(e, FieldError) else f"{field}: {e}"
        return grpc.StatusCode.INVALID_ARGUMENT, msg, field
    if isinstance(e, Cancelled):
        if call is not None and call.deadline_passed():
            return grpc.StatusCode.DEADLINE_EXCEEDED, f"deadline exceeded: {e}", ""
        return grpc.StatusCode.CANCELLED, f"cancelled: {e}", ""
    if isinstance(e, BackendUnavailable):
        return grpc.StatusCode.FAILED_PRECONDITION, str(e), ""
    if isinstance(e, TimedOut):
        return grpc.StatusCode.DEADLINE_EXCEEDED, f"time limit exceeded: {e}", ""
    if isinstance(e, grpc.RpcError) and call is not None and not call.context.is_active():
        # the request stream broke because the client went away: nothing to report to
        return grpc.StatusCode.CANCELLED, "the client cancelled the call", ""
    details = getattr(e, "details", "")       # InternalError from an isolated process
    log.error("internal error in %s%s", method, f"; in the isolated process:\n{details}"
              if details else "", exc_info=e)
    return grpc.StatusCode.INTERNAL, f"internal error in {method}: {type(e).__name__}: {e}", ""


def abort(context: grpc.ServicerContext, code: grpc.StatusCode, message: str,
          field: str = "") -> None:
    """End the call with ``code``; INVALID_ARGUMENT carries a BadRequest naming ``field``."""
    if field:
        detail = error_details_pb2.BadRequest(field_violations=[
            error_details_pb2.BadRequest.FieldViolation(field=field, description=message)])
        st = status_pb2.Status(code=getattr(code_pb2, code.name), message=message)
        st.details.add().Pack(detail)
        # what abort_with_status does, spelled out so grpc_testing's context takes it too
        context.set_trailing_metadata(rpc_status.to_status(st).trailing_metadata)
    context.abort(code, message)


@contextlib.contextmanager
def _algorithm_errors(field: str) -> Iterator[None]:
    """A plug-in that misuses backend values (an ``if`` on one) is bad input in ``field``."""
    try:
        yield
    except AlgorithmStyleError as e:
        raise FieldError(field, f"{field}: {e}") from e


# --- requests that cannot be parsed -------------------------------------------------------
class Malformed:
    """What the server's deserializers give for bytes that are not the request message
    (grpc itself would answer INTERNAL; the servicer answers INVALID_ARGUMENT)."""

    def __init__(self, message: str) -> None:
        self.message = message

    def HasField(self, name: str) -> bool:        # noqa: N802 -- protobuf's spelling
        raise FieldError("request", f"request: not a valid message ({self.message})")

    def __getattr__(self, name: str) -> Any:
        raise FieldError("request", f"request: not a valid message ({self.message})")


def _parse(cls: Any) -> Callable[[bytes], Any]:
    def parse(data: bytes) -> Any:
        try:
            return cls.FromString(data)
        except Exception as e:  # DecodeError and friends: bad bytes from the client
            return Malformed(f"{cls.DESCRIPTOR.name}: {type(e).__name__}: {e}")
    return parse


def _well_formed(request: Any) -> Any:
    if isinstance(request, Malformed):
        raise FieldError("request", f"request: not a valid message ({request.message})")
    return request


def _add_verifier(servicer: "VerifierServicer", server: grpc.Server) -> None:
    """pb_grpc.add_VerifierServicer_to_server, with deserializers that let malformed
    bytes through as :class:`Malformed` (answered INVALID_ARGUMENT)."""
    methods = {
        "Prove": (grpc.unary_unary_rpc_method_handler, pb.ProveRequest, pb.ProveResponse),
        "Sweep": (grpc.unary_stream_rpc_method_handler, pb.SweepRequest, pb.SweepEvent),
        "Check": (grpc.stream_unary_rpc_method_handler, pb.CheckRequest, pb.CheckResponse),
        "ListAlgorithms": (grpc.unary_unary_rpc_method_handler, pb.ListAlgorithmsRequest,
                           pb.ListAlgorithmsResponse),
        "Report": (grpc.unary_stream_rpc_method_handler, pb.ReportRequest, pb.ReportEvent),
    }
    handlers = {name: make(getattr(servicer, name), request_deserializer=_parse(req),
                           response_serializer=resp.SerializeToString)
                for name, (make, req, resp) in methods.items()}
    server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler(SERVICE_NAME,
                                                                          handlers),))
    server.add_registered_method_handlers(SERVICE_NAME, handlers)


# --- authentication -----------------------------------------------------------------------
class TokenInterceptor(grpc.ServerInterceptor):
    """Every call but health checks must carry ``authorization: Bearer <token>``; others
    are refused with UNAUTHENTICATED (the token is compared in constant time)."""

    def __init__(self, token: str) -> None:
        self._want = f"Bearer {token}".encode()

    def intercept_service(self, continuation: Callable, details: Any) -> Any:
        handler = continuation(details)
        if details.method.startswith("/grpc.health.v1.Health/") or handler is None:
            return handler
        got = ""
        for key, value in details.invocation_metadata or ():
            if key == "authorization":
                got = value if isinstance(value, str) else value.decode("latin-1")
        if hmac.compare_digest(got.encode("utf-8", "replace"), self._want):
            return handler

        def deny(request: Any, context: grpc.ServicerContext) -> Any:
            context.abort(grpc.StatusCode.UNAUTHENTICATED,
                          "this server wants a bearer token (raabb ... --server HOST:PORT "
                          "--token-file FILE); none or a wrong one was sent")

        make = {(False, False): grpc.unary_unary_rpc_method_handler,
                (False, True): grpc.unary_stream_rpc_method_handler,
                (True, False): grpc.stream_unary_rpc_method_handler,
                (True, True): grpc.stream_stream_rpc_method_handler}[
            (handler.request_streaming, handler.response_streaming)]
        return make(deny, request_deserializer=handler.request_deserializer,
                    response_serializer=handler.response_serializer)


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (or ``localhost``)."""
    import ipaddress

    h = host.strip("[]")
    if h in LOOPBACK_HOSTS:
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


# --- the servicer ---------------------------------------------------------------------------
class VerifierServicer(pb_grpc.VerifierServicer):
    """raabb.v1.Verifier over the domain functions.

    Args:
        allow_plugins: accept :class:`PluginSource` (the server executes it).
        max_concurrent: Verifier calls in flight at once; more get RESOURCE_EXHAUSTED.
        max_jobs: the largest ``options.jobs`` (worker processes) a call may ask for.
        max_check_vectors: vectors one Check call may send.
        executor: a Dask cluster (:class:`raabb.executors.DaskCluster`) that runs the
            Sweep chunks and the uncached proofs (``raabb serve --scheduler``); None: this
            machine, as before. Plug-ins still never run in the server process: they
            travel to the workers as source and run isolated there.
    """

    def __init__(self, *, allow_plugins: bool = False,
                 max_concurrent: int = DEFAULT_MAX_CONCURRENT, max_jobs: int | None = None,
                 max_check_vectors: int = MAX_CHECK_VECTORS, executor: Any = None) -> None:
        self.executor = executor
        self.allow_plugins = allow_plugins
        self.max_concurrent = max_concurrent
        self.max_jobs = max_jobs or max(2, os.cpu_count() or 1)
        self.max_check_vectors = max_check_vectors
        self._slots = threading.BoundedSemaphore(max_concurrent)
        self._sweeps = concurrent.futures.ThreadPoolExecutor(max_concurrent,
                                                             thread_name_prefix="raabb-sweep")
        self._lock = threading.Lock()
        self._in_flight = 0
        #: called with True when every call slot is taken, False when one frees again
        #: (create_server wires it to the health status)
        self.on_saturation: Callable[[bool], None] | None = None

    def _count(self, delta: int) -> None:
        with self._lock:
            before = self._in_flight
            self._in_flight += delta
            after = self._in_flight
        full = self.max_concurrent
        if self.on_saturation is not None and (before >= full) != (after >= full):
            self.on_saturation(after >= full)

    def close(self) -> None:
        """Stop the sweep threads (after the server has stopped)."""
        self._sweeps.shutdown(wait=True, cancel_futures=True)

    @contextlib.contextmanager
    def _serving(self, context: grpc.ServicerContext, method: str) -> Iterator[Call]:
        """Admit one call, and map whatever it raises to a status (the one place)."""
        if not self._slots.acquire(blocking=False):
            abort(context, grpc.StatusCode.RESOURCE_EXHAUSTED,
                  f"the server is running its maximum of {self.max_concurrent} calls "
                  "(raabb serve --max-concurrent); retry later")
        self._count(+1)
        call = None
        t0 = time.monotonic()
        code = grpc.StatusCode.OK
        held = [True]

        def release() -> None:
            if held[0]:
                held[0] = False
                self._slots.release()
                self._count(-1)

        try:
            call = Call(context)
            yield call
            if call.should_stop() and not context.is_active():
                code = grpc.StatusCode.CANCELLED       # answered, but nobody was listening
        except GeneratorExit:
            # a streaming call whose client went away: grpc closes the generator
            code = grpc.StatusCode.CANCELLED
            raise
        except Exception as e:  # the one place unexpected errors become INTERNAL (logged)
            code, message, field = status_of(e, call, method)
            # the slot is free before the client sees the status: abort() ends the call
            # there, and a client retrying at once (or a fast test loop: measured in
            # tests/test_fuzz.py) must not find it still taken (RESOURCE_EXHAUSTED)
            release()
            abort(context, code, message, field)
        finally:
            release()
            level = logging.DEBUG if code == grpc.StatusCode.OK else logging.INFO
            log.log(level, "%s: %s in %.3f s", method, code.name, time.monotonic() - t0)

    # --- parsing shared by the RPCs ---------------------------------------------------------
    def _algorithm(self, msg: pb.Algorithm, field: str, call: Call | None = None) -> Algorithm:
        """The algorithm a request names. Plug-in source is loaded in an isolated process
        (never in the server's), within :data:`PLUGIN_LOAD_TIMEOUT` and the call's
        deadline; the result is a stand-in for cache look-ups and names, and the work
        itself runs isolated too (:meth:`_ref`)."""
        kind = msg.WhichOneof("kind")
        if kind is None:
            raise FieldError(field, f"{field} must set name (a built-in) or plugin (source)")
        if kind == "name":
            if msg.name not in algorithms.BUILTINS:
                hint = (" (a plug-in file is sent as plugin source, not by path)"
                        if ":" in msg.name else "")
                raise FieldError(f"{field}.name", f"{field}.name must be one of "
                                 f"{', '.join(algorithms.BUILTINS)}; got {msg.name!r}{hint}")
            return algorithms.BUILTINS[msg.name]
        if not self.allow_plugins:
            raise RpcStatus(grpc.StatusCode.PERMISSION_DENIED,
                            f"{field}.plugin: plug-in source is code the server would execute; "
                            "this server was started without --allow-plugins")
        p = msg.plugin
        if not p.function.isidentifier():
            raise FieldError(f"{field}.plugin.function", f"{field}.plugin.function must be a "
                             f"Python identifier; got {p.function!r}")
        timeout = PLUGIN_LOAD_TIMEOUT
        left = call.remaining() if call is not None else None
        if left is not None:
            timeout = max(0.05, min(timeout, left))
        try:
            info = isolation.describe(self._ref(msg), timeout=timeout,
                                      should_stop=call.should_stop if call else None)
        except PluginError as e:
            raise FieldError(f"{field}.plugin", f"{field}.plugin: {e}") from e
        return isolation.stand_in(info)

    @staticmethod
    def _ref(msg: pb.Algorithm) -> tuple:
        """The :data:`raabb.isolation.Ref` of an Algorithm message."""
        if msg.WhichOneof("kind") == "plugin":
            p = msg.plugin
            return ("source", p.source, p.function, p.label or PLUGIN_LABEL)
        return ("builtin", msg.name)

    def _jobs(self, options: Any, default: int, field: str) -> int:
        if not options.HasField("jobs"):
            return min(default, self.max_jobs)
        if not 1 <= options.jobs <= self.max_jobs:
            raise FieldError(field, f"{field} must be an integer in 1..{self.max_jobs} (this "
                             f"server's limit); got {options.jobs}")
        return int(options.jobs)

    # --- RPCs ------------------------------------------------------------------------------------
    def Prove(self, request: pb.ProveRequest, context: grpc.ServicerContext) -> pb.ProveResponse:
        with self._serving(context, "Prove") as call:
            return self._prove(_well_formed(request), call)
        raise AssertionError("unreachable")  # pragma: no cover -- _serving aborts or returns

    def _prove(self, request: pb.ProveRequest, call: Call) -> pb.ProveResponse:
        if not request.HasField("format"):
            raise FieldError("format", "format is required")
        fmt = wire.format_from_pb(request.format, "format")
        sem = wire.semantics_from_pb(request)
        inputs = wire.inputs_from_pb(request)
        # the prover's abstract model has facts for these choices only (its MODELLED table)
        from raabb.backends import abstract
        try:
            abstract.check_modelled(fmt, sem)
        except InvalidParameter as e:
            name = e.parameter.lstrip("-").replace("-", "_")
            field = "format.subnormals" if name == "subnormals" else f"semantics.{name}"
            raise FieldError(field, f"{field}: {e}") from e
        o = request.options
        timeout = o.timeout_seconds if o.HasField("timeout_seconds") else PROVE_TIMEOUT
        if not (math.isfinite(timeout) and 0 < timeout <= 86400):
            raise FieldError("options.timeout_seconds", "options.timeout_seconds must be seconds "
                             f"in (0, 86400]; got {timeout!r}")
        search = o.search_seconds if o.HasField("search_seconds") else PROVE_SEARCH
        if not (math.isfinite(search) and 0 <= search <= 86400):
            raise FieldError("options.search_seconds", "options.search_seconds must be seconds "
                             f"in 0..86400; got {search!r}")
        crosscheck = o.crosscheck_seconds if o.HasField("crosscheck_seconds") else PROVE_CROSSCHECK
        if not (math.isfinite(crosscheck) and 0 <= crosscheck <= 3600):
            raise FieldError("options.crosscheck_seconds", "options.crosscheck_seconds must be "
                             f"seconds in 0..3600; got {crosscheck!r}")
        jobs = self._jobs(o, PROVE_JOBS, "options.jobs")
        second = o.second_solver or None
        if second is not None and second not in SOLVERS:
            raise FieldError("options.second_solver", "options.second_solver must be one of "
                             f"{', '.join(SOLVERS)} (or empty); got {second!r}")
        second_timeout = (o.second_timeout_seconds if o.HasField("second_timeout_seconds")
                          else PROVE_SECOND_TIMEOUT)
        if not (math.isfinite(second_timeout) and 0 < second_timeout <= 3600):
            raise FieldError("options.second_timeout_seconds", "options.second_timeout_seconds "
                             f"must be seconds in (0, 3600]; got {second_timeout!r}")
        glue = o.glue_timeout_seconds if o.HasField("glue_timeout_seconds") else PROVE_GLUE
        if not (math.isfinite(glue) and 0 <= glue <= 3600):
            raise FieldError("options.glue_timeout_seconds", "options.glue_timeout_seconds must "
                             f"be seconds in 0..3600; got {glue!r}")
        from proofs.prover import parse_cross_goals
        try:
            goals = parse_cross_goals(o.crosscheck_goals or "miss")
        except InvalidParameter as e:
            raise FieldError("options.crosscheck_goals", "options.crosscheck_goals must be "
                             f"{e.allowed}; got {o.crosscheck_goals!r}") from None
        # last: a plug-in is loaded (isolated) only once every other field is valid
        alg = self._algorithm(request.algorithm, "algorithm", call)
        if not o.no_cache:
            v = proof_runner.cached_verdict(alg, fmt, sem, inputs, crosscheck=crosscheck,
                                            second_solver=second, crosscheck_goals=goals)
            if v is not None:
                return wire.verdict_to_pb(v)
        remaining = call.remaining()
        if remaining is not None:
            if remaining <= 0:
                raise Cancelled("the deadline passed before the proof started")
            timeout = min(timeout, remaining + DEADLINE_SLACK)
        a = request.algorithm
        source = ((a.plugin.source, a.plugin.function, a.plugin.label or PLUGIN_LABEL)
                  if a.WhichOneof("kind") == "plugin" else None)
        with wire.fields(names={"--timeout": "options.timeout_seconds",
                                "--crosscheck": "options.crosscheck_seconds",
                                "--jobs": "options.jobs", "--solver": "options.second_solver"}), \
                _algorithm_errors("algorithm"):
            if self.executor is not None:
                v = self._prove_on_cluster(
                    self._ref(a), fmt, sem, inputs, call, timeout=timeout, jobs=jobs,
                    crosscheck=crosscheck, search_budget=search, use_cache=not o.no_cache,
                    second_solver=second, second_timeout=second_timeout, glue_timeout=glue,
                    crosscheck_goals=goals)
                if call.deadline_passed():
                    raise Cancelled("the proof ended after the deadline")
                return wire.verdict_to_pb(v)
            v = proof_runner.prove_in_process(
                alg, source, fmt, sem, inputs, should_stop=call.should_stop, timeout=timeout,
                jobs=jobs, crosscheck=crosscheck, search_budget=search, use_cache=not o.no_cache,
                second_solver=second, second_timeout=second_timeout, glue_timeout=glue,
                crosscheck_goals=goals)
        if call.deadline_passed():
            raise Cancelled("the proof ended after the deadline")
        return wire.verdict_to_pb(v)

    def _prove_on_cluster(self, ref: tuple, fmt: Any, sem: Any, inputs: Any, call: Call,
                          **options: Any) -> Any:
        """One proof as a task of the cluster (proofs.campaign.proof_task: isolated on the
        worker, killed past its time limit); the call's end stops it there."""
        from proofs.campaign import prove_many
        from raabb.executors import Stop

        got: list = []
        try:
            prove_many(ref, [fmt], sem, inputs, options, self.executor,
                       on_verdict=lambda i, v: got.append(v), should_stop=call.should_stop)
        except Stop:
            raise Cancelled("the proof was cancelled") from None
        return got[0]

    def Sweep(self, request: pb.SweepRequest,
              context: grpc.ServicerContext) -> Iterator[pb.SweepEvent]:
        with self._serving(context, "Sweep") as call:
            yield from self._sweep(_well_formed(request), call)

    def _sweep(self, request: pb.SweepRequest, call: Call) -> Iterator[pb.SweepEvent]:
        fmts = [wire.format_from_pb(f, f"formats[{i}]") for i, f in enumerate(request.formats)]
        if not fmts:
            raise FieldError("formats", "formats must have at least one format")
        if not request.algorithms:
            raise FieldError("algorithms", "algorithms must have at least one algorithm")
        sem = wire.semantics_from_pb(request)
        with wire.fields(names={"--workload": "workload"}):
            vectors_mod.get_workload(request.workload)
        o = request.options
        jobs = self._jobs(o, SWEEP_JOBS, "options.jobs")
        algs = [self._algorithm(a, f"algorithms[{i}]", call)
                for i, a in enumerate(request.algorithms)]
        refs = [self._ref(a) for a in request.algorithms]
        if any(a.WhichOneof("kind") == "plugin" for a in request.algorithms) \
                and self.executor is None:
            # run_sweep sends plug-ins to its workers by file name, and a name made from a
            # client's label may name a different file here: keep source in this process
            jobs = 1
        chunk = o.chunk if o.HasField("chunk") else None
        names = {"--n": "n", "--seed": "seed", "--jobs": "options.jobs", "chunk": "options.chunk",
                 "--algorithm": "algorithms", "formats": "formats", "--workload": "workload"}
        progress: queue.SimpleQueue[tuple[int, int]] = queue.SimpleQueue()
        closed = threading.Event()

        def work() -> sweep_mod.SweepResult:
            stop = lambda: closed.is_set() or call.should_stop()       # noqa: E731
            report = lambda done, total: progress.put((done, total))   # noqa: E731
            with wire.fields(names=names), _algorithm_errors("algorithms"):
                if self.executor is not None:
                    # the cluster runs the chunks; plug-ins go as source, run isolated there
                    return sweep_mod.run_sweep(
                        fmts, refs, request.workload, request.n, request.seed, sem,
                        executor=self.executor, chunk=chunk, skip=not o.no_skip,
                        should_stop=stop, on_progress=report)
                if isolation.has_plugin(refs):    # plug-in code never runs in the server
                    with wire.fields(names=names):
                        sweep_mod._check_n(request.n)
                        vectors_mod.check_seed(request.seed)
                    return isolation.run(
                        isolated.sweep_target, (refs, fmts, request.workload, request.n,
                                                request.seed, sem),
                        dict(jobs=jobs, chunk=chunk, skip=not o.no_skip), should_stop=stop,
                        on_progress=report, name="raabb-plugin-sweep",
                        plugin=", ".join(a.name for a, r in zip(algs, refs)
                                         if r[0] != "builtin"))
                return sweep_mod.run_sweep(
                    fmts, algs, request.workload, request.n, request.seed, sem, jobs=jobs,
                    chunk=chunk, skip=not o.no_skip, should_stop=stop, on_progress=report)

        fut = self._sweeps.submit(work)
        try:
            while True:
                try:
                    done, total = progress.get(timeout=0.1)
                except queue.Empty:
                    if fut.done():
                        break
                    continue
                yield pb.SweepEvent(progress=pb.SweepProgress(done=done, total=total))
            res = fut.result()
        finally:
            closed.set()                   # a closed stream stops the sweep at its next chunk
            concurrent.futures.wait([fut])
        for row, fm in zip(res.rows, res.false_misses, strict=True):
            yield pb.SweepEvent(row=wire.sweep_row_to_pb(row, fm))
        yield pb.SweepEvent(done=wire.sweep_done_to_pb(res, __version__))

    def Report(self, request: pb.ReportRequest,
               context: grpc.ServicerContext) -> Iterator[pb.ReportEvent]:
        with self._serving(context, "Report") as call:
            yield from self._report(_well_formed(request), call)

    def _report(self, request: pb.ReportRequest, call: Call) -> Iterator[pb.ReportEvent]:
        """``raabb report`` in a temporary directory of the server; the files go back in the
        done event. Built-in designs only: the report runs its designs in this process."""
        import tempfile

        from proofs import report as report_mod
        from raabb.formats import FLOAT64

        fmts = [wire.format_from_pb(f, f"formats[{i}]") for i, f in enumerate(request.formats)]
        if not 1 <= len(fmts) <= 64:
            raise FieldError("formats", f"formats must have 1..64 formats; got {len(fmts)}")
        names = list(request.algorithms)
        if not 1 <= len(names) <= 16 or len(set(names)) != len(names):
            raise FieldError("algorithms", "algorithms must name 1..16 distinct designs; got "
                             f"{names!r}")
        algs = []
        for i, name in enumerate(names):
            if ":" in name or name.endswith(".py"):
                raise FieldError(f"algorithms[{i}]", f"algorithms[{i}]: Report takes built-in "
                                 f"designs only (run `raabb report` locally for {name!r})")
            try:
                algs.append(algorithms.get(name))
            except (InvalidParameter, KeyError, ValueError) as e:
                raise FieldError(f"algorithms[{i}]", f"algorithms[{i}]: {e}") from None
        sem = wire.semantics_from_pb(request)
        inputs = (wire.format_from_pb(request.inputs, "inputs") if request.HasField("inputs")
                  else FLOAT64)
        n = request.n if request.HasField("n") else 100_000
        if not 1 <= n <= 10**7:
            raise FieldError("n", f"n must be in 1..10^7; got {n}")
        timeout = request.timeout_seconds if request.HasField("timeout_seconds") else 120.0
        if not 0 < timeout <= 3600:
            raise FieldError("timeout_seconds", f"timeout_seconds must be in (0, 3600]; got "
                             f"{timeout}")
        scenes = tuple(request.scenes)
        for i, sc in enumerate(scenes):
            if sc not in report_mod.SCENES:
                raise FieldError(f"scenes[{i}]", f"scenes[{i}] must be one of "
                                 f"{', '.join(report_mod.SCENES)}; got {sc!r}")
        size = request.scene_size if request.HasField("scene_size") else 64
        if not 8 <= size <= 256:
            raise FieldError("scene_size", f"scene_size must be in 8..256; got {size}")
        with wire.fields(names={"--seed": "seed"}):
            vectors_mod.check_seed(request.seed)
        progress: queue.SimpleQueue[tuple[int, int, str]] = queue.SimpleQueue()
        closed = threading.Event()
        tmp = tempfile.TemporaryDirectory(prefix="raabb-report-")
        out = pathlib.Path(tmp.name)
        t0 = time.monotonic()

        def work() -> dict:
            # in a process of its own, as plug-in work is: z3 and the report's scene and
            # sweep work never run in the server's process
            stop = lambda: closed.is_set() or call.should_stop()       # noqa: E731
            return isolation.run(
                isolated.report_target, ([a.name for a in algs], fmts, sem, inputs, n,
                                         request.seed, timeout, scenes, size, str(out)),
                should_stop=stop, on_progress=lambda d, t, w: progress.put((d, t, w)),
                name="raabb-report")

        try:
            fut = self._sweeps.submit(work)
            try:
                while True:
                    try:
                        d, total, what = progress.get(timeout=0.1)
                    except queue.Empty:
                        if fut.done():
                            break
                        continue
                    yield pb.ReportEvent(progress=pb.ReportProgress(done=d, total=total,
                                                                    step=what))
                doc = fut.result()
            finally:
                closed.set()               # a closed stream stops the report at its next step
                concurrent.futures.wait([fut])
            files = [f for f in sorted(out.rglob("*")) if f.is_file()]
            for f in files:
                yield pb.ReportEvent(file=pb.ReportFile(path=str(f.relative_to(out)),
                                                        content=f.read_bytes()))
            yield pb.ReportEvent(done=pb.ReportDone(
                schema=doc["schema"], raabb_version=__version__, files=len(files),
                elapsed_seconds=time.monotonic() - t0))
        finally:
            tmp.cleanup()

    def Check(self, request_iterator: Iterator[pb.CheckRequest],
              context: grpc.ServicerContext) -> pb.CheckResponse:
        with self._serving(context, "Check") as call:
            return self._check(request_iterator, call)
        raise AssertionError("unreachable")  # pragma: no cover

    def _check(self, requests: Iterator[pb.CheckRequest], call: Call) -> pb.CheckResponse:
        it = iter(requests)
        first = next(it, None)
        if first is not None:
            _well_formed(first)
        if first is None or not first.HasField("config"):
            raise FieldError("config", "config is required in the first message")
        c = first.config
        if not c.HasField("format"):
            raise FieldError("config.format", "config.format is required")
        fmt = wire.format_from_pb(c.format, "config.format")
        sem = wire.semantics_from_pb(c)
        alg = self._algorithm(c.algorithm, "config.algorithm", call)
        ref = self._ref(c.algorithm)
        received = [0]

        def batches() -> Iterator[Vectors]:
            """The request stream's vectors, validated batch by batch (rows numbered over
            the whole call) and decided as they arrive."""
            for i, req in enumerate(itertools.chain([first], it)):
                _well_formed(req)
                if i and req.HasField("config"):
                    raise FieldError("config", f"config is allowed in the first message only "
                                     f"(message {i} has one)")
                if req.HasField("vectors"):
                    v = wire.vectors_from_batch(req.vectors)
                    if received[0] + len(v) > self.max_check_vectors:
                        raise FieldError("vectors", f"vectors: at most {self.max_check_vectors} "
                                         "per Check call (this server's limit); got more than "
                                         "that")
                    wire.validate(v, row_offset=received[0])
                    received[0] += len(v)
                    yield v
                if call.should_stop():
                    raise Cancelled(f"check stopped after {received[0]} vectors were received")

        with _algorithm_errors("config.algorithm"):
            if ref[0] != "builtin":       # plug-in code never runs in the server
                parts = list(batches())
                res = isolation.run(isolated.check_target, (ref, fmt, parts, sem),
                                    should_stop=call.should_stop, name="raabb-plugin-check",
                                    plugin=alg.name)
            else:
                res = sweep_mod.check_stream(alg, fmt, batches(), sem,
                                             should_stop=call.should_stop)
        if res.row.n == 0 and not c.allow_empty:
            raise FieldError("vectors", "vectors: none were sent; an empty set checks nothing "
                             "(set config.allow_empty to accept it)")
        out = pb.CheckResponse(row=wire.row_to_pb(res.row),
                               false_miss_rows=res.false_miss_rows.tolist())
        if not c.counts_only:
            out.exact.extend(res.exact.tolist())
            out.hit.extend(res.hit.tolist())
        return out

    def ListAlgorithms(self, request: pb.ListAlgorithmsRequest,
                       context: grpc.ServicerContext) -> pb.ListAlgorithmsResponse:
        with self._serving(context, "ListAlgorithms"):
            _well_formed(request)
            return pb.ListAlgorithmsResponse(
                algorithms=[pb.AlgorithmInfo(name=name, summary=alg.summary)
                            for name, alg in algorithms.BUILTINS.items()],
                plugins_allowed=self.allow_plugins)
        raise AssertionError("unreachable")  # pragma: no cover


# --- the server ---------------------------------------------------------------------------
@dataclasses.dataclass
class Server:
    """A started-or-not gRPC server with its health and servicer (from :func:`create_server`)."""

    grpc_server: grpc.Server
    health: health.HealthServicer
    servicer: VerifierServicer
    address: str

    def start(self, *, warm_up: bool = True) -> None:
        """Start serving; ``warm_up`` also starts the proof processes' forkserver now (in
        the background), so the first uncached proof does not wait for its imports."""
        self.grpc_server.start()
        if warm_up:
            threading.Thread(target=proof_runner.warm_up, name="raabb-warm-up",
                             daemon=True).start()

    def shutdown(self, grace: float = 30.0, *, drain_delay: float = 0.0,
                 force: threading.Event | None = None) -> None:
        """Health NOT_SERVING; after ``drain_delay`` s, refuse new calls and let the calls in
        flight finish within ``grace`` s (then they are cancelled, which stops their work).

        ``force`` set while waiting ends the grace period at once.
        """
        log.info("shutting down: health NOT_SERVING, draining calls in flight (grace %.0f s)",
                 grace)
        self.health.enter_graceful_shutdown()
        if drain_delay > 0:
            time.sleep(drain_delay)
        stopped = self.grpc_server.stop(grace)
        while not stopped.wait(0.1):
            if force is not None and force.is_set():
                self.grpc_server.stop(0)
        self.servicer.close()
        log.info("stopped")

    def stop(self, grace: float | None = None) -> None:
        """Stop now (tests); see :meth:`shutdown` for the graceful order."""
        self.grpc_server.stop(grace).wait()
        self.servicer.close()


def _check_int(value: Any, parameter: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise InvalidParameter(parameter, f"an integer in {lo}..{hi}", value)
    return value


def _read_pem(path: str, parameter: str, marker: bytes) -> bytes:
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as e:
        raise InvalidParameter(parameter, "a readable PEM file", path,
                               hint=e.strerror or str(e)) from None
    if marker not in data:
        raise InvalidParameter(parameter, "a PEM file", path,
                               hint=f"no {marker.decode()} block in it")
    return data


def create_server(address: str = "127.0.0.1:0", *, max_workers: int | None = None,
                  max_concurrent: int = DEFAULT_MAX_CONCURRENT,
                  max_message_mb: int = DEFAULT_MAX_MESSAGE_MB, allow_plugins: bool = False,
                  max_jobs: int | None = None, tls_cert: str | None = None,
                  tls_key: str | None = None, token: str | None = None,
                  insecure: bool = False, executor: Any = None) -> tuple[Server, int]:
    """A Verifier server with health and reflection, bound (not started) to ``address``.

    Args:
        address: ``host:port``; port 0 picks a free port (tests).
        max_workers: RPC threads; default ``max_concurrent + 8`` (health checks, reflection
            and refusals need threads while ``max_concurrent`` calls run).
        max_concurrent: Verifier calls in flight at once; more get RESOURCE_EXHAUSTED.
        max_message_mb: the largest message sent or received, MiB.
        allow_plugins: accept plug-in source (code execution on the server).
        max_jobs: the largest worker-process count a call may ask for (default: CPUs, >= 2).
        tls_cert, tls_key: PEM files of the server's certificate and key: serve TLS.
        token: the bearer token every call but health checks must carry.
        insecure: allow a non-loopback address without TLS and a token.
        executor: a Dask cluster for Sweep and Prove work (``--scheduler``), or None.

    Returns:
        (server, port): the port actually bound.

    Raises:
        InvalidParameter: a limit out of range, an address that cannot be bound, a
            non-loopback address without TLS and a token (unless ``insecure``), or
            unreadable certificate files.
    """
    host = address.rpartition(":")[0]
    if (tls_cert is None) != (tls_key is None):
        raise InvalidParameter("--tls-cert/--tls-key", "given together", "only one of them")
    if not is_loopback(host) and not insecure and (tls_cert is None or token is None):
        raise InvalidParameter("--host", "a loopback address, unless --tls-cert, --tls-key and "
                               "--token-file are given (or --insecure, on a network you trust)",
                               host, hint="the service runs proofs and, with --allow-plugins, "
                               "code for anyone who can reach it")
    creds = None
    if tls_cert is not None:
        creds = grpc.ssl_server_credentials([(
            _read_pem(tls_key, "--tls-key", b"PRIVATE KEY-----"),  # type: ignore[arg-type]
            _read_pem(tls_cert, "--tls-cert", b"-----BEGIN CERTIFICATE-----"))])
    _check_int(max_concurrent, "--max-concurrent", 1, 4096)
    _check_int(max_message_mb, "--max-message-mb", 1, 2047)
    if max_workers is None:
        max_workers = max_concurrent + 8
    _check_int(max_workers, "max_workers", max_concurrent + 2, 8192)
    proof_runner.context()      # fix the forkserver's preload before anything starts it
    servicer = VerifierServicer(allow_plugins=allow_plugins, max_concurrent=max_concurrent,
                                max_jobs=max_jobs, executor=executor)
    limit = max_message_mb * 1024 * 1024
    server = grpc.server(
        concurrent.futures.ThreadPoolExecutor(max_workers, thread_name_prefix="raabb-rpc"),
        options=[("grpc.max_receive_message_length", limit),
                 ("grpc.max_send_message_length", limit),
                 ("grpc.so_reuseport", 0)],     # a port in use is an error, not shared
        interceptors=[TokenInterceptor(token)] if token is not None else None,
        # beyond the thread pool, refuse (RESOURCE_EXHAUSTED) rather than queue
        maximum_concurrent_rpcs=max_workers)
    _add_verifier(servicer, server)
    health_servicer = health.HealthServicer(
        experimental_non_blocking=True,
        experimental_thread_pool=concurrent.futures.ThreadPoolExecutor(1))
    health_pb2_grpc.add_HealthServicer_to_server(health_servicer, server)
    for name in ("", SERVICE_NAME):
        health_servicer.set(name, health_pb2.HealthCheckResponse.SERVING)

    def saturated(full: bool) -> None:
        # readiness: every call slot taken -> NOT_SERVING until one frees (draining wins:
        # after enter_graceful_shutdown the health servicer ignores set())
        st = (health_pb2.HealthCheckResponse.NOT_SERVING if full
              else health_pb2.HealthCheckResponse.SERVING)
        for name in ("", SERVICE_NAME):
            health_servicer.set(name, st)

    servicer.on_saturation = saturated
    reflection.enable_server_reflection(
        (SERVICE_NAME, health_pb2.DESCRIPTOR.services_by_name["Health"].full_name,
         reflection.SERVICE_NAME), server)
    try:
        port = (server.add_secure_port(address, creds) if creds is not None
                else server.add_insecure_port(address))
    except RuntimeError as e:
        raise InvalidParameter("--host/--port", "an address this machine can listen on and "
                               "that is not in use", address) from e
    return Server(server, health_servicer, servicer, address), port


def format_address(host: str, port: int) -> str:
    """``host:port``, with an IPv6 host in brackets."""
    return f"[{host}]:{port}" if ":" in host and not host.startswith("[") else f"{host}:{port}"


def serve(host: str = "127.0.0.1", port: int = 50051, *, grace: float = 30.0,
          drain_delay: float = 1.0, on_ready: Callable[[int], None] | None = None,
          **limits: Any) -> None:
    """Run a server until SIGTERM or SIGINT, then shut it down gracefully.

    A second signal during the grace period stops at once.
    """
    server, bound = create_server(format_address(host, port), **limits)
    server.start()
    log.info("raabb %s serving raabb.v1.Verifier on %s", __version__, format_address(host, bound))
    if on_ready is not None:
        on_ready(bound)
    stop, force = threading.Event(), threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        (force if stop.is_set() else stop).set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        while not stop.wait(0.5):
            pass
        log.info("received a stop signal")
        server.shutdown(grace, drain_delay=drain_delay, force=force)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


__all__ = ["Call", "DEFAULT_MAX_CONCURRENT", "DEFAULT_MAX_MESSAGE_MB", "MAX_CHECK_VECTORS",
           "RpcStatus", "SERVICE_NAME", "Server", "VerifierServicer", "abort", "create_server",
           "format_address", "serve", "status_of"]
