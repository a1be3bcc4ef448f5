"""The gRPC service: stubs and pins, in-process servicer tests (grpc_testing), and real
servers on free loopback ports (every RPC, health, reflection, deadlines, cancellation, bad
input, plug-in refusal, overload, graceful shutdown)."""

from __future__ import annotations

import math
import multiprocessing
import pathlib
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
from collections.abc import Callable, Iterator

import grpc
import grpc_testing
import numpy as np
import pytest
from click.testing import CliRunner
from google.protobuf import descriptor_pb2
from google.rpc import error_details_pb2
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc
from grpc_status import rpc_status

from cli import codegen, proof_runner, wire
from cli.client import Client, RemoteError
from cli.cmd_prove import render_verdict
from cli.main import main as cli_main
from cli.rpc.raabb.v1 import raabb_pb2 as pb
from cli.rpc.raabb.v1 import raabb_pb2_grpc as pb_grpc
from cli.service import SERVICE_NAME, VerifierServicer, create_server
from proofs.prover import Counterexample, LemmaResult, Verdict, prove
from raabb import algorithms
from raabb import sweep as sweep_mod
from raabb import vectors as vectors_mod
from raabb.errors import Cancelled, InvalidParameter, PluginError
from raabb.formats import FLOAT64, Format, Semantics
from raabb.vectors import Vectors
from tests.slowdown import slow_queries

VERIFIER = pb.DESCRIPTOR.services_by_name["Verifier"]
#: a proof that takes a few seconds uncached (and is then cached)
QUICK = dict(alg="robust", fmt=Format(5, 3), crosscheck=0.0)
#: a proof that runs long on any machine: woo's whole-theorem query W does not finish in
#: minutes (README). (robust at E11M52 did once; on this stop's faster machine it could
#: finish within the 1.5 s deadline below: the service proves in forkserver processes,
#: which slow_queries' patch does not reach.)
SLOW = pb.ProveRequest(format=pb.Format(exp_bits=8, frac_bits=4),
                       algorithm=pb.Algorithm(name="woo"),
                       options=pb.ProveOptions(timeout_seconds=600, crosscheck_seconds=600,
                                               search_seconds=600, no_cache=True, jobs=1))
PLUGIN = '''
from raabb.algorithms.interval import interval_axis


def axis(ar, a):
    """robust's per-axis step, as a user would wrap it."""
    return interval_axis(ar, a, variant="robust")
'''


# --- fixtures ------------------------------------------------------------------------------
@pytest.fixture(scope="module", autouse=True)
def proof_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[pathlib.Path]:
    """A proof cache of this module's own (RAABB_CACHE)."""
    path = tmp_path_factory.mktemp("proof-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAABB_CACHE", str(path))
        yield path


def _serve(**kw) -> tuple:
    server, port = create_server("127.0.0.1:0", **kw)
    server.start()
    return server, f"127.0.0.1:{port}"


@pytest.fixture(scope="module")
def served() -> Iterator[str]:
    """A real server without plug-ins; its address."""
    server, addr = _serve(max_concurrent=6)
    yield addr
    server.stop(0)


@pytest.fixture(scope="module")
def plugin_served() -> Iterator[str]:
    """A real server started with allow_plugins."""
    server, addr = _serve(max_concurrent=4, allow_plugins=True)
    yield addr
    server.stop(0)


@pytest.fixture
def one_slot() -> Iterator[tuple]:
    """A real server that admits one call at a time: (server, address)."""
    server, addr = _serve(max_concurrent=1)
    yield server, addr
    server.stop(0)


@pytest.fixture(scope="module")
def client(served: str) -> Iterator[Client]:
    with Client(served) as c:
        yield c


def _stub(addr: str) -> pb_grpc.VerifierStub:
    return pb_grpc.VerifierStub(grpc.insecure_channel(addr))


def _field(err: grpc.RpcError) -> str:
    """The field of the BadRequest violation in a failed call's status details."""
    st = rpc_status.from_call(err)
    assert st is not None, err.details()
    br = error_details_pb2.BadRequest()
    assert st.details[0].Unpack(br)
    return br.field_violations[0].field


def _proof_processes() -> list:
    return [p for p in multiprocessing.active_children()
            if p.name.startswith(proof_runner.PROCESS_PREFIX)]


def _eventually(pred: Callable[[], bool], seconds: float) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


def _held_check(stub: pb_grpc.VerifierStub) -> tuple[threading.Event, grpc.Future]:
    """A Check call that stays open (its request stream waits) until the event is set."""
    gate = threading.Event()

    def requests() -> Iterator[pb.CheckRequest]:
        yield pb.CheckRequest(config=pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=7),
                                                    algorithm=pb.Algorithm(name="interval"),
                                                    allow_empty=True))
        gate.wait(20)

    return gate, stub.Check.future(requests(), timeout=30)


def _admitted(stub: pb_grpc.VerifierStub) -> bool:
    """True once the server refuses a further call (its one slot is taken)."""
    try:
        stub.ListAlgorithms(pb.ListAlgorithmsRequest(), timeout=5)
    except grpc.RpcError as e:
        return e.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    return False


def _strip(d: dict, keys: tuple[str, ...] = ("seconds", "tests_per_second")) -> dict:
    return {k: v for k, v in d.items() if k not in keys}


# --- stubs and pins -----------------------------------------------------------------------
def test_checked_in_stubs_match_the_proto() -> None:
    """Regenerating the stubs from proto/ gives exactly the checked-in files."""
    assert codegen.diff() == ""


def test_protobuf_pin_admits_the_gencode() -> None:
    """pyproject's protobuf lower bound is the gencode version the stubs check at import."""
    text = (codegen.OUT_ROOT / "raabb" / "v1" / "raabb_pb2.py").read_text()
    m = re.search(r"Domain\.PUBLIC,\s*(\d+),\s*(\d+),\s*(\d+),", text)
    assert m, "no ValidateProtobufRuntimeVersion call in raabb_pb2.py"
    gencode = ".".join(m.groups())
    deps = tomllib.loads((codegen.ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pin = next(d for d in deps if d.startswith("protobuf"))
    assert f">={gencode}," in pin and f"<{int(m.group(1)) + 1}" in pin, (pin, gencode)


def test_row_message_has_the_sweep_json_fields() -> None:
    """The Row message's fields are exactly a raabb.sweep/1 row's fields."""
    assert [f.name for f in pb.Row.DESCRIPTOR.fields] == list(sweep_mod.CSV_FIELDS)


def test_every_message_and_rpc_is_commented() -> None:
    """Every service, RPC, message and enum in the .proto has a comment right above it."""
    lines = (codegen.PROTO_ROOT / "raabb" / "v1" / "raabb.proto").read_text().splitlines()
    heads = [i for i, line in enumerate(lines)
             if re.match(r"\s*(message|enum|rpc|service) ", line)]
    assert sum(lines[i].strip().startswith("rpc ") for i in heads) == 5
    assert [lines[i] for i in heads if not lines[i - 1].strip().startswith("//")] == []


def test_verdict_with_counterexample_round_trips_through_the_wire() -> None:
    """A Verdict with a counterexample, lemmas and semantics survives proto and back."""
    vec = Vectors.from_rows([{"origin": [0.5, -0.0, 1e-310], "inv_dir": [2.0, -3.5, 1e300],
                              "box_min": [0.25, -1.0, 0.0], "box_max": [1.0, 0.0, 5e-324],
                              "parallel": [False, True, False]}])
    v = Verdict("counterexample", "naive", Format(5, 3, "ftz"),
                Semantics("ternary", "zero", "directed", "zero"), Format(8, 23), 1.25,
                [LemmaResult("A-near[weak]", "pos-below", "violated", 0.5, "abstract", "stmt",
                             "violated"),
                 LemmaResult("X[miss]", "-", "unknown", 2.0, "bit-precise", "timeout")],
                "weak", Counterexample(vec, "structured search", [("mul[rne]", "a, b -> c")]),
                "", False, "route text")
    msg = pb.ProveResponse.FromString(wire.verdict_to_pb(v).SerializeToString())
    back = wire.verdict_from_pb(msg)
    assert back.as_dict() == v.as_dict()
    assert back.counterexample.vectors.equals(vec)
    assert render_verdict(back) == render_verdict(v)


# --- in-process servicer (grpc_testing) ----------------------------------------------------
@pytest.fixture
def in_process() -> Iterator[tuple]:
    """A grpc_testing server over a fresh servicer (no network)."""
    servicer = VerifierServicer(max_concurrent=2)
    yield grpc_testing.server_from_dictionary({VERIFIER: servicer},
                                              grpc_testing.strict_real_time()), servicer
    servicer.close()


def _unary(test_server, name: str, request) -> tuple:
    rpc = test_server.invoke_unary_unary(VERIFIER.methods_by_name[name], (), request, None)
    return rpc.termination()


def _check_rpc(test_server, requests: list) -> tuple:
    rpc = test_server.invoke_stream_unary(VERIFIER.methods_by_name["Check"], (), None)
    for r in requests:
        rpc.send_request(r)
    rpc.requests_closed()
    return rpc.termination()


def test_in_process_list_algorithms(in_process) -> None:
    """ListAlgorithms lists the built-ins in order and says plug-ins are off."""
    resp, _, code, _ = _unary(in_process[0], "ListAlgorithms", pb.ListAlgorithmsRequest())
    assert code == grpc.StatusCode.OK
    assert [a.name for a in resp.algorithms] == list(algorithms.BUILTINS)
    assert not resp.plugins_allowed


def test_in_process_check_counts_as_the_domain_does(in_process) -> None:
    """Check over two batches counts as check_vectors does on the concatenation."""
    vec = vectors_mod.generate("hard", 600, 1)
    cfg = pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=3),
                         algorithm=pb.Algorithm(name="naive"))
    resp, _, code, details = _check_rpc(in_process[0], [
        pb.CheckRequest(config=cfg, vectors=wire.vectors_to_batch(vec[:250])),
        pb.CheckRequest(vectors=wire.vectors_to_batch(vec[250:]))])
    assert code == grpc.StatusCode.OK, details
    local = sweep_mod.check_vectors("naive", Format(8, 3), vec)
    assert _strip(wire.row_from_pb(resp.row).as_dict()) == _strip(local.row.as_dict())
    assert list(resp.hit) == local.hit.tolist() and list(resp.exact) == local.exact.tolist()
    assert list(resp.false_miss_rows) == local.false_miss_rows.tolist()


def test_in_process_bad_input_names_the_field(in_process) -> None:
    """A bad format is INVALID_ARGUMENT whose message names the request field."""
    _, _, code, details = _unary(in_process[0], "Prove", pb.ProveRequest(
        format=pb.Format(exp_bits=12, frac_bits=3), algorithm=pb.Algorithm(name="robust")))
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert details.startswith("format.exp_bits must be an integer in 2..11; got 12")


def test_in_process_plugin_source_is_refused(in_process) -> None:
    """Plug-in source without allow_plugins is PERMISSION_DENIED, naming the flag."""
    _, _, code, details = _unary(in_process[0], "Prove", pb.ProveRequest(
        format=pb.Format(exp_bits=5, frac_bits=3),
        algorithm=pb.Algorithm(plugin=pb.PluginSource(source=PLUGIN, function="axis"))))
    assert code == grpc.StatusCode.PERMISSION_DENIED
    assert "--allow-plugins" in details


def test_in_process_unexpected_error_is_internal_and_logged(in_process, monkeypatch,
                                                            caplog) -> None:
    """A bug in the domain call becomes INTERNAL and is logged with its traceback."""
    def boom(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(sweep_mod, "check_stream", boom)
    cfg = pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=7),
                         algorithm=pb.Algorithm(name="interval"))
    with caplog.at_level("ERROR", logger="raabb.service"):
        _, _, code, details = _check_rpc(in_process[0], [pb.CheckRequest(config=cfg)])
    assert code == grpc.StatusCode.INTERNAL and "RuntimeError: boom" in details
    rec = next(r for r in caplog.records if r.name == "raabb.service")
    assert "internal error in Check" in rec.getMessage() and rec.exc_info is not None


# --- a real server: every RPC --------------------------------------------------------------
def test_prove_remote_equals_local(client: Client, served: str) -> None:
    """Prove: uncached (in a proof process), then cached; the cached verdict equals local."""
    first = client.prove(QUICK["alg"], QUICK["fmt"], crosscheck=QUICK["crosscheck"])
    again = client.prove(QUICK["alg"], QUICK["fmt"], crosscheck=QUICK["crosscheck"])
    assert first.verdict == "proved" and not first.cached and again.cached
    local = prove(algorithms.get(QUICK["alg"]), QUICK["fmt"], crosscheck=QUICK["crosscheck"])
    assert local.cached       # the server's proof wrote this module's cache
    assert _strip(again.as_dict()) == _strip(local.as_dict())

    def untimed(text: str) -> str:
        return re.sub(r"in \d+\.\d\d s", "in _ s", text)

    assert untimed(render_verdict(again)) == untimed(render_verdict(local))
    # the service answers cache hits in its own process: its look-up finds prove()'s entry
    hit = proof_runner.cached_verdict(algorithms.get(QUICK["alg"]), QUICK["fmt"], Semantics(),
                                      FLOAT64, crosscheck=QUICK["crosscheck"])
    assert hit is not None and _strip(hit.as_dict()) == _strip(local.as_dict())
    raw = _stub(served).Prove(pb.ProveRequest(
        format=wire.format_to_pb(QUICK["fmt"]), algorithm=pb.Algorithm(name=QUICK["alg"]),
        options=pb.ProveOptions(crosscheck_seconds=0.0)), timeout=30)
    assert raw.verdict == pb.VERDICT_PROVED and raw.cached and raw.solver.startswith("z3 ")
    assert raw.semantics.nan_minmax == pb.NAN_MINMAX_IGNORE           # defaults spelled out
    assert raw.inputs.exp_bits == FLOAT64.exp_bits and raw.inputs.frac_bits == FLOAT64.frac_bits


def test_unknown_verdict_is_an_ordinary_result(served: str, monkeypatch) -> None:
    """A proof that runs out of time answers OK with verdict UNKNOWN and a reason."""
    slow_queries(monkeypatch)      # the server runs in this process: its workers are slowed
    req = pb.ProveRequest(format=pb.Format(exp_bits=11, frac_bits=52),
                          algorithm=pb.Algorithm(name="robust"),
                          options=pb.ProveOptions(timeout_seconds=0.5, crosscheck_seconds=0.5,
                                                  no_cache=True, jobs=1))
    resp = _stub(served).Prove(req, timeout=30)
    assert resp.verdict == pb.VERDICT_UNKNOWN and resp.reason and not resp.cached


def test_sweep_remote_equals_local(client: Client) -> None:
    """Sweep streams progress, then rows and false-miss vectors equal to run_sweep's."""
    fmts, algs = [Format(8, 3), Format(8, 7)], ["naive", "interval"]
    seen: list[tuple[int, int]] = []
    remote = client.sweep(fmts, algs, "hard", 150_000, 7, chunk=65536,
                          on_progress=lambda d, t: seen.append((d, t)))
    local = sweep_mod.run_sweep(fmts, algs, "hard", 150_000, 7, chunk=65536)
    assert seen == [(65536, 150_000), (131072, 150_000), (150_000, 150_000)]
    got, want = remote.as_dict(), local.as_dict()
    assert [_strip(r) for r in got["rows"]] == [_strip(r) for r in want["rows"]]
    assert _strip(got, ("elapsed_seconds", "rows")) == _strip(want, ("elapsed_seconds", "rows"))
    assert remote.total_false_misses() > 0
    for a, b in zip(remote.false_misses, local.false_misses, strict=True):
        assert a.index.tolist() == b.index.tolist() and a.vectors.equals(b.vectors)


def test_check_remote_equals_local(client: Client) -> None:
    """Check streams vectors in batches; decisions and counts equal check_vectors'."""
    vec = vectors_mod.generate("hard", 5000, 3)
    remote = client.check("naive", Format(8, 3), vec, batch=1000)
    local = sweep_mod.check_vectors("naive", Format(8, 3), vec)
    assert np.array_equal(remote.exact, local.exact) and np.array_equal(remote.hit, local.hit)
    assert _strip(remote.row.as_dict()) == _strip(local.row.as_dict())
    assert len(remote.false_miss_rows) > 0


def test_check_remote_under_flopoco_equals_local(client: Client) -> None:
    """FloPoCo's datapath travels over the wire: the server decides as the local model."""
    fmt = Format(11, 4, "flopoco")
    sem = Semantics(overflow="inf", convert="phase1", zero_sign="rne")
    vec = vectors_mod.generate("hard", 2000, 5)
    remote = client.check("interval", fmt, vec, sem, batch=700)
    local = sweep_mod.check_vectors("interval", fmt, vec, sem)
    assert np.array_equal(remote.hit, local.hit) and np.array_equal(remote.exact, local.exact)
    assert not np.array_equal(local.hit, sweep_mod.check_vectors("interval", Format(11, 4, "ftz"),
                                                                  vec).hit)


def test_list_algorithms(client: Client) -> None:
    """ListAlgorithms gives each built-in's summary, as `raabb algorithms` prints them."""
    assert client.list_algorithms() == {n: a.summary for n, a in algorithms.BUILTINS.items()}
    assert not client.plugins_allowed()


# --- health and reflection --------------------------------------------------------------
def test_health_serving(served: str) -> None:
    """grpc.health.v1 reports SERVING for the server and the Verifier; NOT_FOUND otherwise."""
    h = health_pb2_grpc.HealthStub(grpc.insecure_channel(served))
    for name in ("", SERVICE_NAME):
        assert h.Check(health_pb2.HealthCheckRequest(service=name), timeout=5).status == \
            health_pb2.HealthCheckResponse.SERVING
    with pytest.raises(grpc.RpcError) as e:
        h.Check(health_pb2.HealthCheckRequest(service="nope"), timeout=5)
    assert e.value.code() == grpc.StatusCode.NOT_FOUND


def test_reflection_lists_the_services(served: str) -> None:
    """Server reflection lists Verifier, health and reflection, and serves raabb.proto."""
    stub = reflection_pb2_grpc.ServerReflectionStub(grpc.insecure_channel(served))
    reqs = [reflection_pb2.ServerReflectionRequest(list_services=""),
            reflection_pb2.ServerReflectionRequest(file_containing_symbol=SERVICE_NAME)]
    listed, found = list(stub.ServerReflectionInfo(iter(reqs), timeout=5))
    names = {s.name for s in listed.list_services_response.service}
    assert names == {SERVICE_NAME, "grpc.health.v1.Health",
                     "grpc.reflection.v1alpha.ServerReflection"}
    fd = descriptor_pb2.FileDescriptorProto.FromString(
        found.file_descriptor_response.file_descriptor_proto[0])
    assert fd.name == "raabb/v1/raabb.proto" and fd.service[0].name == "Verifier"


# --- deadlines and cancellation -------------------------------------------------------------
def test_deadline_interrupts_a_slow_proof(served: str, monkeypatch) -> None:
    """A tiny deadline on an expensive uncached proof: DEADLINE_EXCEEDED, and the proof stops."""
    t0 = time.monotonic()
    with pytest.raises(grpc.RpcError) as e:
        _stub(served).Prove(SLOW, timeout=1.5)
    assert e.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
    assert time.monotonic() - t0 < 4
    assert _eventually(lambda: not _proof_processes(), 8), "the proof process kept running"


def test_client_deadline_is_cancelled(client: Client, monkeypatch) -> None:
    """The client raises raabb's Cancelled when its deadline passes."""
    slow_queries(monkeypatch)
    with pytest.raises(Cancelled):
        client.prove("woo", Format(8, 4), timeout=600, crosscheck=600, use_cache=False,
                     jobs=1, deadline=0.5)          # woo: long on any machine (SLOW)
    assert _eventually(lambda: not _proof_processes(), 8)


def test_cancelling_a_proof_stops_it(served: str, monkeypatch) -> None:
    """Cancelling a running Prove stops its proof process."""
    slow_queries(monkeypatch)
    fut = _stub(served).Prove.future(SLOW, timeout=60)
    assert _eventually(lambda: bool(_proof_processes()), 10), "no proof process started"
    fut.cancel()
    assert _eventually(lambda: not _proof_processes(), 8), "the proof process kept running"
    assert fut.cancelled()


def test_cancelling_a_sweep_stops_it(one_slot) -> None:
    """Cancelling a Sweep stream stops the sweep (its slot is free again soon after)."""
    _, addr = one_slot
    stub = _stub(addr)
    stream = stub.Sweep(pb.SweepRequest(
        formats=[pb.Format(exp_bits=8, frac_bits=m) for m in range(1, 24)],
        algorithms=[pb.Algorithm(name="interval")], workload="uniform", n=10**9,
        options=pb.SweepOptions(chunk=65536)), timeout=60)
    assert next(stream).WhichOneof("event") == "progress"
    stream.cancel()
    assert _eventually(lambda: not _admitted(stub), 10), "the sweep kept its slot"


# --- bad input: INVALID_ARGUMENT naming the field ---------------------------------------------
_F = pb.Format(exp_bits=5, frac_bits=3)
_A = pb.Algorithm(name="robust")
PROVE_BAD = [
    (dict(format=pb.Format(exp_bits=1, frac_bits=3)), "format.exp_bits"),
    (dict(format=pb.Format(exp_bits=5, frac_bits=0)), "format.frac_bits"),
    (dict(format=pb.Format(exp_bits=5, frac_bits=3, subnormals=7)), "format.subnormals"),
    (dict(format=None), "format"),
    (dict(algorithm=pb.Algorithm()), "algorithm"),
    (dict(algorithm=pb.Algorithm(name="nope")), "algorithm.name"),
    (dict(algorithm=pb.Algorithm(name="mine.py:axis")), "algorithm.name"),
    (dict(semantics=pb.Semantics(nan_minmax=9)), "semantics.nan_minmax"),
    (dict(semantics=pb.Semantics(ftz_ops=3)), "semantics.ftz_ops"),
    (dict(inputs=pb.Format(exp_bits=12, frac_bits=3)), "inputs.exp_bits"),
    (dict(inputs=pb.Format(exp_bits=5, frac_bits=3, subnormals=pb.SUBNORMALS_FTZ)),
     "inputs.subnormals"),
    (dict(options=pb.ProveOptions(jobs=0)), "options.jobs"),
    (dict(options=pb.ProveOptions(jobs=65)), "options.jobs"),
    (dict(options=pb.ProveOptions(timeout_seconds=-1)), "options.timeout_seconds"),
    (dict(options=pb.ProveOptions(timeout_seconds=math.inf)), "options.timeout_seconds"),
    (dict(options=pb.ProveOptions(crosscheck_seconds=4000)), "options.crosscheck_seconds"),
    (dict(options=pb.ProveOptions(crosscheck_goals="miss,nan")), "options.crosscheck_goals"),
    (dict(options=pb.ProveOptions(search_seconds=math.nan)), "options.search_seconds"),
    (dict(options=pb.ProveOptions(second_solver="yices")), "options.second_solver"),
    (dict(options=pb.ProveOptions(second_timeout_seconds=0)), "options.second_timeout_seconds"),
    # the phase-1 converter needs a format without subnormals (FloPoCo's datapath itself
    # is modelled by the prover: tests/test_prove_flopoco.py)
    (dict(semantics=pb.Semantics(convert=pb.CONVERT_PHASE1)), "format.subnormals"),
    (dict(semantics=pb.Semantics(convert=9)), "semantics.convert"),
]


@pytest.mark.parametrize(("change", "field"), PROVE_BAD, ids=[f for _, f in PROVE_BAD])
def test_prove_bad_input(served: str, change: dict, field: str) -> None:
    """A bad Prove field is INVALID_ARGUMENT with a BadRequest violation naming it."""
    kw = {"format": _F, "algorithm": _A, **change}
    req = pb.ProveRequest(**{k: v for k, v in kw.items() if v is not None})
    with pytest.raises(grpc.RpcError) as e:
        _stub(served).Prove(req, timeout=10)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert _field(e.value) == field and field in e.value.details()


_SF = [pb.Format(exp_bits=8, frac_bits=3), pb.Format(exp_bits=8, frac_bits=7)]
SWEEP_BAD = [
    (dict(formats=[]), "formats"),
    (dict(formats=[_SF[0], pb.Format(exp_bits=8, frac_bits=99)]), "formats[1].frac_bits"),
    (dict(algorithms=[]), "algorithms"),
    (dict(algorithms=[pb.Algorithm(name="naive"), pb.Algorithm(name="nope")]),
     "algorithms[1].name"),
    (dict(algorithms=[pb.Algorithm(name="naive"), pb.Algorithm(name="naive")]), "algorithms"),
    (dict(workload="nope"), "workload"),
    (dict(n=0), "n"),
    (dict(n=10**12), "n"),
    (dict(options=pb.SweepOptions(chunk=0)), "options.chunk"),
    (dict(options=pb.SweepOptions(jobs=1000)), "options.jobs"),
    (dict(semantics=pb.Semantics(zero_times_inf=5)), "semantics.zero_times_inf"),
]


@pytest.mark.parametrize(("change", "field"), SWEEP_BAD, ids=[f for _, f in SWEEP_BAD])
def test_sweep_bad_input(served: str, change: dict, field: str) -> None:
    """A bad Sweep field is INVALID_ARGUMENT with a BadRequest violation naming it."""
    kw = {"formats": _SF, "algorithms": [pb.Algorithm(name="naive")], "workload": "uniform",
          "n": 1000, **change}
    with pytest.raises(grpc.RpcError) as e:
        list(_stub(served).Sweep(pb.SweepRequest(**kw), timeout=10))
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert _field(e.value) == field and field in e.value.details()


def _batch(**over) -> pb.VectorBatch:
    row = {"origin": [0.1, 0.2, 0.3], "inv_dir": [1.0, 2.0, -4.0], "box_min": [0.0, 0.0, 0.0],
           "box_max": [1.0, 1.0, 1.0], "parallel": [False, False, False]}
    row.update(over)
    return pb.VectorBatch(**row)


_CFG = pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=7),
                      algorithm=pb.Algorithm(name="interval"))
CHECK_BAD = [
    ([pb.CheckRequest(vectors=_batch())], "config"),
    ([pb.CheckRequest(config=pb.CheckConfig(algorithm=_A))], "config.format"),
    ([pb.CheckRequest(config=pb.CheckConfig(format=_F))], "config.algorithm"),
    ([pb.CheckRequest(config=pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=53),
                                            algorithm=_A))], "config.format.frac_bits"),
    ([pb.CheckRequest(config=_CFG), pb.CheckRequest(config=_CFG)], "config"),
    ([pb.CheckRequest(config=_CFG, vectors=_batch()),
      pb.CheckRequest(vectors=_batch(box_min=[0.0, 2.0, 0.0]))], "vectors[1].box_min.y"),
    ([pb.CheckRequest(config=_CFG, vectors=_batch(origin=[math.nan, 0.0, 0.0]))],
     "vectors[0].origin.x"),
    ([pb.CheckRequest(config=_CFG, vectors=_batch(inv_dir=[1.0, 0.0, 1.0]))],
     "vectors[0].inv_dir.y"),
    ([pb.CheckRequest(config=_CFG, vectors=_batch(inv_dir=[1.0, 2.0]))], "vectors.inv_dir"),
    ([pb.CheckRequest(config=_CFG, vectors=_batch(origin=[1.0, 2.0]))], "vectors.origin"),
]


@pytest.mark.parametrize(("requests", "field"), CHECK_BAD, ids=[f for _, f in CHECK_BAD])
def test_check_bad_input(served: str, requests: list, field: str) -> None:
    """A bad Check message is INVALID_ARGUMENT naming the field (rows counted across batches)."""
    with pytest.raises(grpc.RpcError) as e:
        _stub(served).Check(iter(requests), timeout=10)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert _field(e.value) == field and field in e.value.details()


def test_client_raises_field_errors(client: Client) -> None:
    """The client turns INVALID_ARGUMENT into an InvalidParameter naming the request field."""
    with pytest.raises(InvalidParameter) as e:
        client.sweep([Format(8, 3)], ["naive"], "nope", 10, 0)
    assert e.value.parameter == "workload" and "workload" in str(e.value)


def test_unreachable_server_is_a_remote_error() -> None:
    """A client of a port nobody listens on raises RemoteError (UNAVAILABLE)."""
    with socket.socket() as s:                # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with Client(f"127.0.0.1:{port}") as c, pytest.raises(RemoteError) as e:
        c.list_algorithms(deadline=5)
    assert e.value.code == grpc.StatusCode.UNAVAILABLE


def test_message_size_limit_is_resource_exhausted() -> None:
    """A message above --max-message-mb is refused with RESOURCE_EXHAUSTED."""
    server, addr = _serve(max_message_mb=1)
    try:
        big = wire.vectors_to_batch(vectors_mod.generate("uniform", 20_000, 0))  # ~2 MB
        with pytest.raises(grpc.RpcError) as e:
            _stub(addr).Check(iter([pb.CheckRequest(config=_CFG, vectors=big)]), timeout=10)
        assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    finally:
        server.stop(0)


# --- plug-ins ---------------------------------------------------------------------------------
def _plugin_file(tmp_path: pathlib.Path) -> str:
    p = tmp_path / "mine.py"
    p.write_text(PLUGIN)
    return f"{p}:axis"


def test_plugin_source_refused_without_the_flag(served: str, tmp_path: pathlib.Path) -> None:
    """Every RPC refuses plug-in source with PERMISSION_DENIED unless --allow-plugins."""
    alg = pb.Algorithm(plugin=pb.PluginSource(source=PLUGIN, function="axis"))
    stub = _stub(served)
    calls = [lambda: stub.Prove(pb.ProveRequest(format=_F, algorithm=alg), timeout=10),
             lambda: list(stub.Sweep(pb.SweepRequest(formats=_SF, algorithms=[alg],
                                                     workload="uniform", n=10), timeout=10)),
             lambda: stub.Check(iter([pb.CheckRequest(config=pb.CheckConfig(
                 format=_F, algorithm=alg))]), timeout=10)]
    for call in calls:
        with pytest.raises(grpc.RpcError) as e:
            call()
        assert e.value.code() == grpc.StatusCode.PERMISSION_DENIED
        assert "--allow-plugins" in e.value.details()
    with Client(served) as c, pytest.raises(PluginError):
        c.check(_plugin_file(tmp_path), Format(8, 7), vectors_mod.generate("uniform", 10, 0))


def test_plugin_source_runs_with_the_flag(plugin_served: str, tmp_path: pathlib.Path) -> None:
    """With --allow-plugins a plug-in file is sent as source and named as it is locally."""
    spec = _plugin_file(tmp_path)
    with Client(plugin_served) as c:
        assert c.plugins_allowed()
        remote = c.sweep([Format(8, 3)], [spec], "hard", 20_000, 2, jobs=2)
    local = sweep_mod.run_sweep([Format(8, 3)], [algorithms.get(spec)], "hard", 20_000, 2)
    assert remote.rows[0].algorithm == spec
    assert [_strip(r) for r in remote.as_dict()["rows"]] == \
        [_strip(r) for r in local.as_dict()["rows"]]


@pytest.mark.parametrize("source", ["def axis(ar, a:\n", "x = 1\n"], ids=["syntax", "missing"])
def test_bad_plugin_source_is_invalid_argument(plugin_served: str, source: str) -> None:
    """Plug-in source that does not load is INVALID_ARGUMENT naming the plugin field."""
    alg = pb.Algorithm(plugin=pb.PluginSource(source=source, function="axis", label="mine.py"))
    with pytest.raises(grpc.RpcError) as e:
        _stub(plugin_served).Check(iter([pb.CheckRequest(config=pb.CheckConfig(
            format=_F, algorithm=alg))]), timeout=10)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert _field(e.value) == "config.algorithm.plugin"


def test_plugin_that_branches_on_a_value_is_invalid_argument(plugin_served: str) -> None:
    """A plug-in with a Python if on a backend value is INVALID_ARGUMENT naming its field."""
    source = PLUGIN.replace('    return interval_axis', '    if a.origin:\n        pass\n'
                            '    return interval_axis')
    alg = pb.Algorithm(plugin=pb.PluginSource(source=source, function="axis", label="mine.py"))
    with pytest.raises(grpc.RpcError) as e:
        _stub(plugin_served).Check(iter([pb.CheckRequest(
            config=pb.CheckConfig(format=_F, algorithm=alg), vectors=_batch())]), timeout=10)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert _field(e.value) == "config.algorithm"


# --- overload and shutdown -----------------------------------------------------------------
def test_overload_is_resource_exhausted(one_slot) -> None:
    """Past max_concurrent calls in flight, calls get RESOURCE_EXHAUSTED; health still
    answers, NOT_SERVING while every slot is taken and SERVING again after."""
    _, addr = one_slot
    stub = _stub(addr)
    gate, fut = _held_check(stub)
    assert _eventually(lambda: _admitted(stub), 10), "the held call was never admitted"
    with pytest.raises(grpc.RpcError) as e:
        stub.ListAlgorithms(pb.ListAlgorithmsRequest(), timeout=5)
    assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "--max-concurrent" in e.value.details()
    # health answers, and says the server cannot take a call now (readiness)
    h = health_pb2_grpc.HealthStub(grpc.insecure_channel(addr))

    def status() -> int:
        return h.Check(health_pb2.HealthCheckRequest(), timeout=5).status

    assert status() == health_pb2.HealthCheckResponse.NOT_SERVING
    gate.set()
    assert fut.result().row.n == 0
    assert _eventually(lambda: not _admitted(stub), 5)
    assert _eventually(lambda: status() == health_pb2.HealthCheckResponse.SERVING, 5)


def test_graceful_shutdown_drains_in_flight_calls(one_slot) -> None:
    """Shutdown: health NOT_SERVING first, the call in flight completes, new calls fail."""
    server, addr = one_slot
    stub = _stub(addr)
    h = health_pb2_grpc.HealthStub(grpc.insecure_channel(addr))
    gate, fut = _held_check(stub)
    assert _eventually(lambda: _admitted(stub), 10)
    stopper = threading.Thread(target=server.shutdown, kwargs=dict(grace=20, drain_delay=0.5))
    stopper.start()
    assert _eventually(lambda: h.Check(health_pb2.HealthCheckRequest(), timeout=5).status
                       == health_pb2.HealthCheckResponse.NOT_SERVING, 5)
    time.sleep(0.6)                       # past the drain delay: new calls are refused now
    gate.set()
    assert fut.result(timeout=10).row.n == 0
    stopper.join(10)
    assert not stopper.is_alive()
    with pytest.raises(grpc.RpcError) as e:
        stub.ListAlgorithms(pb.ListAlgorithmsRequest(), timeout=5)
    assert e.value.code() == grpc.StatusCode.UNAVAILABLE


def test_serve_command_stops_on_sigterm(proof_cache: pathlib.Path) -> None:
    """`raabb serve --port 0` prints its address, serves health, and exits 0 on SIGTERM."""
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "serve", "--port", "0",
                             "--drain-delay", "0.2"], stderr=subprocess.PIPE, text=True,
                            cwd=codegen.ROOT)
    try:
        addr = None
        for line in proc.stderr:
            m = re.search(r"listening on (\S+)", line)
            if m:
                addr = m.group(1)
                break
        assert addr, "the server did not start"
        h = health_pb2_grpc.HealthStub(grpc.insecure_channel(addr))
        assert h.Check(health_pb2.HealthCheckRequest(), timeout=10).status == \
            health_pb2.HealthCheckResponse.SERVING
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(20) == 0
        assert "NOT_SERVING" in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()


def test_serve_help_warns_about_plugins() -> None:
    """`raabb serve --help` says plug-in source is code execution and is off by default."""
    out = CliRunner().invoke(cli_main, ["serve", "--help"])
    assert out.exit_code == 0
    text = " ".join(out.output.split())
    assert "--allow-plugins" in text and "RUNS THE CLIENT'S CODE ON THE SERVER" in text
    assert "refused (PERMISSION_DENIED)" in text


def test_create_server_rejects_bad_limits() -> None:
    """create_server names the limit that is out of range."""
    with pytest.raises(InvalidParameter, match="--max-concurrent"):
        create_server("127.0.0.1:0", max_concurrent=0)
    with pytest.raises(InvalidParameter, match="max_workers"):
        create_server("127.0.0.1:0", max_concurrent=8, max_workers=8)
