"""A small Python client for ``raabb serve``, returning the domain objects local calls return.

>>> with Client("127.0.0.1:50051") as c:                                 # doctest: +SKIP
...     v = c.prove("robust", Format(8, 7))
...     print(render_verdict(v))          # exactly what `raabb prove` prints

:meth:`Client.prove` returns a :class:`proofs.prover.Verdict`, :meth:`Client.sweep` a
:class:`raabb.sweep.SweepResult`, :meth:`Client.check` a :class:`raabb.sweep.CheckResult`,
so a command can print a remote result with the code that prints a local one.

Algorithms are given as locally: a built-in's name, an :class:`~raabb.arith.Algorithm`
from :func:`raabb.algorithms.get`, or ``path/to/file.py:function`` -- the file is read here
and sent as source (the server must run with ``--allow-plugins``), named as locally.

Errors come back as raabb's own: INVALID_ARGUMENT as :class:`~cli.wire.FieldError` (an
:class:`~raabb.errors.InvalidParameter` naming the request field), PERMISSION_DENIED as
:class:`~raabb.errors.PluginError`, DEADLINE_EXCEEDED and CANCELLED as
:class:`~raabb.errors.Cancelled`, everything else as :class:`RemoteError`; so
:func:`cli.common.handle_errors` maps them to the same exit codes as local errors.
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import grpc
import numpy as np
from google.rpc import error_details_pb2
from grpc_status import rpc_status

from cli import wire
from cli.rpc.raabb.v1 import raabb_pb2 as pb
from cli.rpc.raabb.v1 import raabb_pb2_grpc as pb_grpc
from proofs.prover import Verdict
from raabb import algorithms as algorithms_mod
from raabb.arith import Algorithm
from raabb.errors import Cancelled, PluginError, RaabbError
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics
from raabb.sweep import CheckResult, PickedVectors, SweepResult
from raabb.vectors import Vectors

#: vectors per Check message (about 1.6 MB)
CHECK_BATCH = 16384
#: a Prove call's deadline is the proof's timeout plus this, unless given (s)
PROVE_DEADLINE_SLACK = 30.0
#: default deadlines of the other calls (s): a server that stops answering cannot hang a
#: CI job for ever
SWEEP_DEADLINE = 86400.0
CHECK_DEADLINE = 3600.0
LIST_DEADLINE = 30.0


class RemoteError(RaabbError, RuntimeError):
    """The server failed the call (unreachable, overloaded, shutting down, or an internal
    error); ``code`` is the gRPC status code."""

    def __init__(self, code: grpc.StatusCode, message: str) -> None:
        self.code = code
        super().__init__(f"raabb server: {code.name}: {message}")



def _collect(stream: Any, item: str, what: str, unit: str,
             should_stop: Callable[[], bool] | None,
             on_progress: Callable[[Any], None] | None) -> tuple[list, Any]:
    """Read a server stream of progress / ``item`` / done events: (the items, the done
    message or None). Progress goes to ``on_progress``; ``should_stop`` is polled then and
    cancels the call (Cancelled). A stream left early (Ctrl-C, an error) is cancelled, so
    the server's work stops too."""
    items: list = []
    done = None
    try:
        for ev in stream:
            kind = ev.WhichOneof("event")
            if kind == "progress":
                if on_progress is not None:
                    on_progress(ev.progress)
                if should_stop is not None and should_stop():
                    stream.cancel()
                    raise Cancelled(f"{what} stopped after {ev.progress.done} of "
                                    f"{ev.progress.total} {unit}")
            elif kind == item:
                items.append(getattr(ev, item))
            elif kind == "done":
                done = ev.done
    except grpc.RpcError as e:
        raise _error(e) from None
    finally:
        if done is None:
            stream.cancel()
    return items, done

def _error(e: grpc.RpcError) -> RaabbError:
    """raabb's error for a failed call."""
    code, details = e.code(), e.details() or ""
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        field = ""
        st = rpc_status.from_call(e)  # type: ignore[arg-type]  # a failed call is a grpc.Call
        for d in (st.details if st is not None else []):
            if d.Is(error_details_pb2.BadRequest.DESCRIPTOR):
                br = error_details_pb2.BadRequest()
                d.Unpack(br)
                if br.field_violations:
                    field = br.field_violations[0].field
        return wire.FieldError(field, details)
    if code == grpc.StatusCode.PERMISSION_DENIED:
        return PluginError(details)
    if code in (grpc.StatusCode.DEADLINE_EXCEEDED, grpc.StatusCode.CANCELLED):
        return Cancelled(details)
    return RemoteError(code, details)


def read_token(path: str, parameter: str) -> str:
    """The bearer token in a file (surrounding whitespace stripped)."""
    from raabb.errors import InvalidParameter

    try:
        token = pathlib.Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as e:
        raise InvalidParameter(parameter, "a readable file holding a token", path,
                               hint=getattr(e, "strerror", None) or str(e)) from None
    if not token or any(c.isspace() for c in token) or not token.isprintable():
        raise InvalidParameter(parameter, "a file holding one token (printable, no spaces)",
                               path)
    return token


def algorithm_to_pb(alg: str | Algorithm) -> pb.Algorithm:
    """A built-in by name; ``file.py:function`` (or an Algorithm loaded from one) as source."""
    if isinstance(alg, Algorithm):
        if algorithms_mod.BUILTINS.get(alg.name) is alg:
            return pb.Algorithm(name=alg.name)
        spec = alg.name
    else:
        spec = str(alg)
        if ":" not in spec or not spec.rpartition(":")[0].endswith(".py"):
            return pb.Algorithm(name=spec)    # unknown names: the server lists the built-ins
    path_s, _, function = spec.rpartition(":")
    path = pathlib.Path(path_s)
    if not path_s.endswith(".py") or not path.is_file():
        raise PluginError(f"cannot send algorithm {spec!r}: only built-ins and plug-ins "
                          "loaded from path/to/file.py:function can be sent to a server")
    try:
        source = path.read_text()
    except OSError as e:
        raise PluginError(f"cannot read plug-in file {path_s!r}: {e}") from e
    return pb.Algorithm(plugin=pb.PluginSource(source=source, function=function, label=path_s))


class Client:
    """A connection to ``raabb serve`` at ``address`` (``host:port``).

    Args:
        address: the server.
        max_message_mb: the largest message received or sent, MiB (match the server's).
        tls_ca: a PEM file of the CA that signed the server's certificate: connect over
            TLS (a server on a non-loopback address requires it).
        token_file: a file holding the bearer token the server wants (``--token-file``
            of ``raabb serve``); sent as ``authorization: Bearer ...`` on every call.
        deadline: the deadline of every call (s), instead of the per-call defaults.
    """

    def __init__(self, address: str, *, max_message_mb: int = 64, tls_ca: str | None = None,
                 token_file: str | None = None, deadline: float | None = None) -> None:
        from raabb.errors import InvalidParameter

        limit = max_message_mb * 1024 * 1024
        self.address = address
        self.deadline = deadline
        options = [("grpc.max_receive_message_length", limit),
                   ("grpc.max_send_message_length", limit)]
        self._metadata: tuple = ()
        if token_file is not None:
            token = read_token(token_file, "--token-file")
            self._metadata = (("authorization", f"Bearer {token}"),)
        if tls_ca is not None:
            try:
                root = pathlib.Path(tls_ca).read_bytes()
            except OSError as e:
                raise InvalidParameter("--tls-ca", "a readable PEM file of a CA certificate",
                                       tls_ca, hint=e.strerror or str(e)) from None
            if b"-----BEGIN CERTIFICATE-----" not in root:
                raise InvalidParameter("--tls-ca", "a PEM file of a CA certificate", tls_ca,
                                       hint="no BEGIN CERTIFICATE block in it")
            self._channel = grpc.secure_channel(
                address, grpc.ssl_channel_credentials(root_certificates=root), options=options)
        else:
            self._channel = grpc.insecure_channel(address, options=options)
        self._stub = pb_grpc.VerifierStub(self._channel)

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _deadline(self, given: float | None, default: float | None) -> float | None:
        if given is not None:
            return given
        return self.deadline if self.deadline is not None else default

    def _unary(self, method: Any, request: Any, deadline: float | None) -> Any:
        """A unary call as a future, so Ctrl-C cancels it on the server too."""
        fut = method.future(request, timeout=deadline, metadata=self._metadata)
        try:
            return fut.result()
        except grpc.RpcError as e:
            raise _error(e) from None
        except KeyboardInterrupt:
            fut.cancel()
            raise

    # --- the RPCs ------------------------------------------------------------------------------
    def prove(self, alg: str | Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
              inputs: Format = FLOAT64, *, timeout: float = 120.0, jobs: int = 2,
              crosscheck: float = 2.0, search_budget: float = 20.0, use_cache: bool = True,
              second_solver: str | None = None, second_timeout: float = 30.0,
              glue_timeout: float = 0.0, deadline: float | None = None,
              crosscheck_goals="miss") -> Verdict:
        """:func:`proofs.prover.prove` on the server; the same arguments, the same Verdict.

        ``deadline`` (s) bounds the call; default ``timeout`` + 30 s. Past it the server
        stops the proof and this raises :class:`~raabb.errors.Cancelled`.
        """
        req = pb.ProveRequest(
            format=wire.format_to_pb(fmt), algorithm=algorithm_to_pb(alg),
            semantics=wire.semantics_to_pb(sem), inputs=wire.format_to_pb(inputs),
            options=pb.ProveOptions(timeout_seconds=timeout, jobs=jobs,
                                    crosscheck_seconds=crosscheck, search_seconds=search_budget,
                                    no_cache=not use_cache, second_solver=second_solver or "",
                                    second_timeout_seconds=second_timeout,
                                    glue_timeout_seconds=glue_timeout,
                                    crosscheck_goals=(",".join(crosscheck_goals)
                                                      if isinstance(crosscheck_goals, (tuple, list))
                                                      else crosscheck_goals)))
        resp = self._unary(self._stub.Prove, req,
                           self._deadline(deadline, timeout + PROVE_DEADLINE_SLACK))
        return wire.verdict_from_pb(resp)

    def sweep(self, formats: Iterable[Format], algorithms: Iterable[str | Algorithm],
              workload: str, n: int, seed: int, sem: Semantics = DEFAULT_SEMANTICS, *,
              jobs: int = 1, chunk: int | None = None, skip: bool = True,
              should_stop: Callable[[], bool] | None = None,
              on_progress: Callable[[int, int], None] | None = None,
              deadline: float | None = None) -> SweepResult:
        """:func:`raabb.sweep.run_sweep` on the server; the same arguments and SweepResult.

        ``on_progress(done, n)`` is called as progress events arrive; ``should_stop`` is
        polled then too, and cancels the sweep on the server (raising Cancelled).
        """
        options = pb.SweepOptions(jobs=jobs, no_skip=not skip)
        if chunk is not None:
            options.chunk = chunk
        req = pb.SweepRequest(formats=[wire.format_to_pb(f) for f in formats],
                              algorithms=[algorithm_to_pb(a) for a in algorithms],
                              workload=workload, n=n, seed=seed,
                              semantics=wire.semantics_to_pb(sem), options=options)
        stream = self._stub.Sweep(req, timeout=self._deadline(deadline, SWEEP_DEADLINE),
                                  metadata=self._metadata)
        rows, done = _collect(stream, "row", "sweep", "vectors", should_stop,
                              None if on_progress is None
                              else lambda p: on_progress(p.done, p.total))
        if done is None:
            raise RemoteError(grpc.StatusCode.UNKNOWN, "the sweep stream ended without its result")
        return wire.sweep_from_pb(rows, done)

    def report(self, formats: Iterable[Format], designs: Iterable[str], out: Any,
               sem: Semantics = DEFAULT_SEMANTICS, *, inputs: Format | None = None,
               n: int | None = None, seed: int = 0, timeout: float | None = None,
               scenes: Iterable[str] = (), scene_size: int | None = None,
               should_stop: Callable[[], bool] | None = None,
               on_progress: Callable[[int, int, str], None] | None = None,
               deadline: float | None = None) -> dict:
        """``raabb report`` on the server; its files are written into the directory ``out``
        (created). Returns report.json's object."""
        import json
        import pathlib

        req = pb.ReportRequest(formats=[wire.format_to_pb(f) for f in formats],
                               algorithms=list(designs), semantics=wire.semantics_to_pb(sem),
                               seed=seed, scenes=list(scenes))
        if inputs is not None:
            req.inputs.CopyFrom(wire.format_to_pb(inputs))
        for name, value in (("n", n), ("timeout_seconds", timeout),
                            ("scene_size", scene_size)):
            if value is not None:
                setattr(req, name, value)
        stream = self._stub.Report(req, timeout=self._deadline(deadline, SWEEP_DEADLINE),
                                   metadata=self._metadata)
        files, done = _collect(stream, "file", "report", "steps", should_stop,
                               None if on_progress is None
                               else lambda p: on_progress(p.done, p.total, p.step))
        if done is None or done.files != len(files):
            raise RemoteError(grpc.StatusCode.UNKNOWN,
                              "the report stream ended without all its files")
        root = pathlib.Path(out).resolve()
        for f in files:
            path = (root / f.path).resolve()
            if root not in path.parents:       # a server cannot write outside ``out``
                raise RemoteError(grpc.StatusCode.UNKNOWN,
                                  f"the server sent a file outside the report: {f.path!r}")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(f.content)
        return json.loads((root / "report.json").read_text())

    def check(self, alg: str | Algorithm, fmt: Format, vectors: Vectors | Iterable[Vectors],
              sem: Semantics = DEFAULT_SEMANTICS, *, batch: int = CHECK_BATCH,
              deadline: float | None = None, allow_empty: bool = False) -> CheckResult:
        """:func:`raabb.sweep.check_vectors` on the server, the vectors streamed in batches.

        ``vectors`` may be one :class:`Vectors` or an iterable of batches (read lazily, as
        :func:`raabb.vectors.iter_load` gives them). The result's ``picked`` holds the
        false-miss vectors.
        """
        config = pb.CheckConfig(format=wire.format_to_pb(fmt), algorithm=algorithm_to_pb(alg),
                                semantics=wire.semantics_to_pb(sem), allow_empty=allow_empty)
        parts = [vectors] if isinstance(vectors, Vectors) else vectors
        kept: list[Vectors] = []

        def requests() -> Iterator[pb.CheckRequest]:
            first = True
            for v in parts:
                kept.append(v)
                for s in range(0, max(len(v), 1 if first else 0), batch):
                    yield pb.CheckRequest(config=config if first else None,
                                          vectors=wire.vectors_to_batch(v[s:s + batch]))
                    first = False
            if first:
                yield pb.CheckRequest(config=config)

        # the vectors are kept here only until the answer names the false misses
        resp = self._unary(self._stub.Check, requests(), self._deadline(deadline,
                                                                        CHECK_DEADLINE))
        exact, hit = np.array(resp.exact, dtype=bool), np.array(resp.hit, dtype=bool)
        return CheckResult(wire.row_from_pb(resp.row), exact, hit,
                           PickedVectors.every(Vectors.concat(kept)))

    def list_algorithms(self, *, deadline: float | None = None) -> dict[str, str]:
        """The server's built-ins: name -> summary, in the order `raabb algorithms` prints."""
        resp = self._unary(self._stub.ListAlgorithms, pb.ListAlgorithmsRequest(),
                           self._deadline(deadline, LIST_DEADLINE))
        return {a.name: a.summary for a in resp.algorithms}

    def plugins_allowed(self, *, deadline: float | None = 30.0) -> bool:
        """Whether the server accepts plug-in source (started with --allow-plugins)."""
        resp = self._unary(self._stub.ListAlgorithms, pb.ListAlgorithmsRequest(), deadline)
        return bool(resp.plugins_allowed)


__all__ = ["CHECK_BATCH", "Client", "RemoteError", "algorithm_to_pb"]
