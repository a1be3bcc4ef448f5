"""The bad-input catalogue: every case is one line of error naming the parameter, with the
exit code (CLI) or status (gRPC) the docs promise, and never a traceback.

CLI cases run through click's CliRunner in a directory holding the files they name
(plug-ins that raise, exit, crash; vector files that are empty, out of range, corrupt).
gRPC cases run on an in-process servicer (grpc_testing) or, for what only the wire can
carry (malformed bytes, a missing token), on a real loopback server.
"""

from __future__ import annotations

import json
import pathlib
import shutil

import grpc
import numpy as np
import pytest
from click.testing import CliRunner
from google.rpc import error_details_pb2

from cli.main import main
from cli.rpc.raabb.v1 import raabb_pb2 as pb
from cli.service import create_server
from cli import wire
from raabb import vectors as V

PLUGINS = {
    "ok.py": '''
from raabb.algorithms.interval import interval_axis


def axis(ar, a):
    """robust's step."""
    return interval_axis(ar, a, variant="robust")


def one(ar):
    return None
''',
    "boom.py": '''
def axis(ar, a):
    raise ZeroDivisionError("boom")


def none(ar, a):
    return None


def wrong(ar, a):
    return 3


def whole(ar, ray, box):
    return True
''',
    "exits.py": '''
import sys


def axis(ar, a):
    sys.exit(3)
''',
    "topexit.py": "import sys\nsys.exit(0)\n\ndef axis(ar, a):\n    pass\n",
    "crash.py": "import os\nos._exit(9)\n\ndef axis(ar, a):\n    pass\n",
    "syntax.py": "def axis(ar, a)\n    pass\n",
    "raises.py": "raise RuntimeError('at import')\n\ndef axis(ar, a):\n    pass\n",
}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> pathlib.Path:
    """A directory with the plug-ins and vector files the cases name, and a vector set."""
    d = tmp_path_factory.mktemp("bad")
    for name, text in PLUGINS.items():
        (d / name).write_text(text)
    V.save(d / "empty.npz", V.Vectors.empty())
    (d / "comment.txt").write_text("# nothing but a comment\n\n")
    V.save(d / "v.txt", V.generate("uniform", 20, 0))
    good = (d / "v.txt").read_text().splitlines()
    body = good[1]
    toks = body.split()

    def variant(name: str, k: int, tok: str | None, line: str | None = None) -> None:
        t = list(toks)
        if tok is not None:
            t[k] = tok
        (d / name).write_text("\n".join(good[:2] + [line or " ".join(t)] + good[2:]) + "\n")

    variant("huge.txt", 0, "0x1.0p+99999")
    variant("decimal.txt", 3, "0.5")
    variant("short.txt", 0, None, " ".join(toks[:14]))
    variant("flag.txt", 13, "2")
    variant("nan.txt", 6, "nan")
    variant("order.txt", 6, "0x1.0p+1")          # box_min.x = 2 > box_max.x (<= 1)
    (d / "long.txt").write_text("0" * 10000 + "\n")
    (d / "binary.txt").write_bytes(b"\xff\xfe" + b"0" * 10 + b"\n")
    v = V.generate("uniform", 10, 0)
    np.savez(d / "dtype.npz", origin=v.origin.astype(np.float32), inv_dir=v.inv_dir,
             box_min=v.box_min, box_max=v.box_max, parallel=v.parallel)
    (d / "corrupt.npz").write_bytes(b"PK\x03\x04 not really a zip file")
    _huge_header_npz(d / "crafted.npz")
    (d / "results.txt").write_text("1\n2\n")
    (d / "afile").write_text("x")
    (d / "other").mkdir()
    (d / "other" / "mine.v").write_text("module m; endmodule\n")
    (d / "cert.pem").write_text("not a certificate\n")
    (d / "token.txt").write_text("two words\n")
    r = CliRunner().invoke(main, ["vectors", "--mant", "7", "--exp", "8", "--subnormals", "ftz",
                                  "--n", "30", "--out", str(d / "set")])
    assert r.exit_code == 0, r.output
    shutil.copytree(d / "set", d / "edited")
    with open(d / "edited" / "inputs.hex", "a") as fh:
        fh.write("// an edit\n")
    shutil.copytree(d / "set", d / "nohash")
    doc = json.loads((d / "nohash" / "manifest.json").read_text())
    del doc["sha256"]
    (d / "nohash" / "manifest.json").write_text(json.dumps(doc))
    return d


def _huge_header_npz(path: pathlib.Path) -> None:
    """An .npz whose origin header claims 10^9 rows (and holds no data)."""
    import io
    import zipfile

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                               "shape": (10**9, 3)})
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("origin.npy", buf.getvalue())


SET = ["--mant", "7", "--exp", "8", "--subnormals", "ftz"]
FAR = ["--server", "127.0.0.1:1"]
#: (arguments, exit code, what the one-line message must contain)
CLI = [
    # prove
    (["prove", "--mant", "0"], 2, "--mant"),
    (["prove", "--mant", "1..1000000000000"], 2, "--mant must be in 1..52"),
    (["prove", "--mant", "3", "--exp", "12"], 2, "--exp"),
    (["prove", "--mant", "3", "--subnormals", "daz"], 2, "--subnormals"),
    (["prove", "--mant", "3", "--inputs", "float8"], 2, "--inputs"),
    (["prove", "--mant", "3", "--algorithm", "fast"], 2, "--algorithm"),
    (["prove", "--mant", "3", "--algorithm", "missing.py:axis"], 2, "missing.py"),
    (["prove", "--mant", "3", "--algorithm", "boom.py:axis"], 2,
     "boom.py:axis raised ZeroDivisionError: boom (at boom.py:3 in axis)"),
    (["prove", "--mant", "3", "--algorithm", "boom.py:none"], 2, "boom.py:none returned NoneType"),
    (["prove", "--mant", "3", "--algorithm", "boom.py:wrong"], 2, "boom.py:wrong returned int"),
    (["prove", "--mant", "3", "--algorithm", "boom.py:whole"], 2, "boom.py:whole returned bool"),
    (["prove", "--mant", "3", "--algorithm", "topexit.py:axis"], 2, "topexit.py"),
    (["prove", "--mant", "3", "--algorithm", "exits.py:axis"], 2,
     "exits.py:axis called sys.exit(3)"),
    (["prove", "--mant", "3", "--algorithm", "crash.py:axis"], 2,
     "crash.py:axis died (exit code 9)"),
    (["prove", "--mant", "3", "--algorithm", "syntax.py:axis"], 2, "syntax.py"),
    (["prove", "--mant", "3", "--algorithm", "raises.py:axis"], 2, "raises.py"),
    (["prove", "--mant", "3", "--algorithm", "ok.py:nope"], 2, "ok.py has no attribute 'nope'"),
    (["prove", "--mant", "3", "--algorithm", "ok.py:one"], 2, "ok.py:one must take"),
    (["prove", "--mant", "3", "--algorithm", "ok.py:2x"], 2, "function name"),
    (["prove", "--mant", "3", "--timeout", "-1"], 2, "--timeout"),
    (["prove", "--mant", "3", "--jobs", "0"], 2, "--jobs"),
    (["prove", "--mant", "3", "--crosscheck", "5000"], 2, "--crosscheck"),
    (["prove", "--mant", "3", "--crosscheck-goals", "nan"], 2, "--crosscheck-goals"),
    (["prove", "--mant", "3", "--crosscheck-goals", ","], 2, "--crosscheck-goals"),
    (["prove", "--mant", "3", "--table-n", "-1"], 2, "--table-n"),
    (["prove", "--mant", "3", "--plot", "x.png"], 2, "--plot must be used with --table"),
    (["prove", "--mant", "3", "--table", "--plot", "nodir/x.png"], 2, "--plot"),
    (["prove", "--mant", "3", "--table", "--plot", "x.pdf"], 2, "--plot"),
    (["prove", "--mant", "3", "--export-smt2", "afile"], 2, "--export-smt2"),
    (["prove", "--mant", "3", "--export-smt2", "d", *FAR], 2, "--export-smt2"),
    (["prove", "--mant", "3", "--solver", "yices"], 2, "--solver"),
    (["prove", "--mant", "3", "--deadline", "-5", *FAR], 2, "--deadline"),
    (["prove", "--mant", "3", "--tls-ca", "missing.pem", *FAR], 2, "--tls-ca"),
    (["prove", "--mant", "3", "--tls-ca", "cert.pem", *FAR], 2, "--tls-ca"),
    (["prove", "--mant", "3", "--token-file", "missing", *FAR], 2, "--token-file"),
    (["prove", "--mant", "3", "--token-file", "token.txt", *FAR], 2, "--token-file"),
    (["prove", "--mant", "3", "--crosscheck", "0", *FAR], 6, "UNAVAILABLE"),
    # sweep
    (["sweep", "--n", "0"], 2, "--n"),
    (["sweep", "--n", "1e12"], 2, "--n"),
    (["sweep", "--seed", "-1"], 2, "--seed"),
    (["sweep", "--jobs", "0"], 2, "--jobs"),
    (["sweep", "--workload", "scenes"], 2, "--workload"),
    (["sweep", "--json", "--csv"], 2, "--json/--csv"),
    (["sweep", "--plot", "nodir/x.png"], 2, "--plot"),
    (["sweep", "--save-false-misses", "fm.txt"], 2, "--save-false-misses"),
    (["sweep", "--save-false-misses", "nodir/fm.npz"], 2, "--save-false-misses"),
    (["sweep", "--algorithm", "interval,interval"], 2, "--algorithm must be distinct"),
    (["sweep", "--algorithm", ","], 2, "--algorithm"),
    (["sweep", "--mant", "1..10000000"], 2, "--mant must be in 1..52"),
    (["sweep", "--exp", "5,12"], 2, "--exp"),
    (["sweep", "--chunk", "0"], 2, "--chunk"),
    (["sweep", "--mant", "3", "--n", "100", "--algorithm", "boom.py:axis"], 2, "boom.py:axis"),
    (["sweep", "--mant", "3", "--n", "100", "--algorithm", "exits.py:axis,interval"], 2,
     "exits.py:axis"),
    # check
    (["check", "missing.npz", "--mant", "3"], 2, "missing.npz: no such file"),
    (["check", "v.csv", "--mant", "3"], 2, "vector file"),
    (["check", "empty.npz", "--mant", "3"], 2, "--allow-empty"),
    (["check", "comment.txt", "--mant", "3"], 2, "--allow-empty"),
    (["check", "huge.txt", "--mant", "3"], 2, "row 1, field origin.x: line 3: '0x1.0p+99999'"),
    (["check", "decimal.txt", "--mant", "3"], 2, "field inv_dir.x"),
    (["check", "short.txt", "--mant", "3"], 2, "field parallel.z"),
    (["check", "flag.txt", "--mant", "3"], 2, "field parallel.y"),
    (["check", "nan.txt", "--mant", "3"], 2, "field box_min.x"),
    (["check", "order.txt", "--mant", "3"], 2, "field box_min.x"),
    (["check", "long.txt", "--mant", "3"], 2, "longer than 4096 bytes"),
    (["check", "binary.txt", "--mant", "3"], 2, "not ASCII"),
    (["check", "dtype.npz", "--mant", "3"], 2, "field origin: dtype is float32"),
    (["check", "corrupt.npz", "--mant", "3"], 2, "not a readable .npz"),
    (["check", "crafted.npz", "--mant", "3"], 2, "field origin: has 1000000000 rows"),
    (["check", "v.txt", "--mant", "3", "--results", "r.txt"], 2, "--results"),
    (["check", "v.txt", "--mant", "3", "--results", "nodir/r.npz"], 2, "--results"),
    (["check", "v.txt", "--mant", "3", "--rtl-results", "results.txt"], 2, "line 2"),
    (["check", "v.txt", "--mant", "60"], 2, "--mant"),
    (["check", "v.txt", "--mant", "3", "--algorithm", "boom.py:none"], 2, "boom.py:none"),
    (["check", "set", "--mant", "6", "--exp", "8", "--subnormals", "ftz"], 2, "--mant"),
    (["check", "edited", *SET], 2, "inputs.hex: does not match the sha256"),
    (["check", "nohash", *SET], 2, "has no sha256"),
    # vectors
    (["vectors", *SET, "--out", "afile"], 2, "--out"),
    (["vectors", *SET, "--out", "other"], 2, "--out"),
    (["vectors", *SET, "--out", "set", "--port-rounding", "rtz"], 2, "--port-rounding"),
    (["vectors", *SET, "--out", "set", "--n", "0"], 2, "--n"),
    (["vectors", *SET, "--out", "set", "--n", "2000000"], 2, "--n"),
    (["vectors", *SET, "--out", "set", "--algorithm", "crash.py:axis"], 2, "crash.py"),
    # serve
    (["serve", "--host", "0.0.0.0", "--port", "0"], 2, "--host"),
    (["serve", "--tls-cert", "cert.pem", "--port", "0"], 2, "--tls-cert/--tls-key"),
    (["serve", "--token-file", "missing", "--port", "0"], 2, "--token-file"),
    (["serve", "--tls-cert", "cert.pem", "--tls-key", "cert.pem", "--port", "0"], 2,
     "--tls-key"),
]


@pytest.mark.parametrize(("args", "code", "names"), CLI, ids=[" ".join(a) for a, _, _ in CLI])
def test_cli_bad_input(files: pathlib.Path, monkeypatch, args: list, code: int,
                       names: str) -> None:
    """Bad CLI input exits with its documented code and one `Error:` line naming it."""
    monkeypatch.chdir(files)
    monkeypatch.setenv("RAABB_CRASH_DIR", str(files / "crash"))
    before = {p: p.stat().st_mtime_ns for p in (files / "set").iterdir()}
    r = CliRunner().invoke(main, args)
    out = r.output.strip()
    assert r.exit_code == code, out
    assert "Traceback" not in r.output and not (files / "crash").exists()
    lines = [ln for ln in out.splitlines() if not ln.startswith("note: ")]
    assert len(lines) == 1 and names in lines[0], out
    if args[0] == "vectors":     # a refused run leaves the old set as it was
        assert {p: p.stat().st_mtime_ns for p in (files / "set").iterdir()} == before


def test_catalogue_size() -> None:
    """The catalogue holds at least 60 cases across the CLI and gRPC."""
    assert len(CLI) + len(GRPC) >= 60 and len(GRPC) >= 15


# --- gRPC -----------------------------------------------------------------------------------
VERIFIER = pb.DESCRIPTOR.services_by_name["Verifier"]
_F = pb.Format(exp_bits=8, frac_bits=3)
_ALG = pb.Algorithm(name="interval")


def _vec(n: int, bad_row: int | None = None, field: str = "box_min", value: float = np.nan):
    v = V.generate("uniform", n, 1)
    if bad_row is not None:
        getattr(v, field)[bad_row, 1] = value
    return wire.vectors_to_batch(v)


def _check(*batches, allow_empty: bool = False, alg: pb.Algorithm = _ALG) -> list:
    cfg = pb.CheckConfig(format=_F, algorithm=alg, allow_empty=allow_empty)
    msgs = [pb.CheckRequest(config=cfg)]
    for b in batches:
        msgs.append(pb.CheckRequest(vectors=b))
    return ["Check", msgs]


def _sweep(**kw) -> list:
    base = dict(formats=[_F], algorithms=[_ALG], workload="uniform", n=100, seed=0)
    base.update(kw)
    return ["Sweep", pb.SweepRequest(**base)]


def _prove(**kw) -> list:
    base = dict(format=pb.Format(exp_bits=5, frac_bits=3), algorithm=pb.Algorithm(name="robust"))
    base.update(kw)
    return ["Prove", pb.ProveRequest(**base)]


_SRC = "def axis(ar, a):\n    raise ValueError('x')\n"
#: (call, status, field named in the BadRequest and the message)
GRPC = [
    (_check(), grpc.StatusCode.INVALID_ARGUMENT, "vectors"),
    (_check(_vec(0)), grpc.StatusCode.INVALID_ARGUMENT, "vectors"),
    (_check(_vec(5), _vec(5, 2)), grpc.StatusCode.INVALID_ARGUMENT, "vectors[7].box_min.y"),
    (_check(_vec(5, 0, "origin", np.inf)), grpc.StatusCode.INVALID_ARGUMENT,
     "vectors[0].origin.y"),
    (_check(_vec(4, 3, "inv_dir", 0.0)), grpc.StatusCode.INVALID_ARGUMENT, "vectors[3].inv_dir.y"),
    (_check(pb.VectorBatch(origin=[1.0, 2.0])), grpc.StatusCode.INVALID_ARGUMENT,
     "vectors.origin"),
    (["Check", [pb.CheckRequest(vectors=_vec(2))]], grpc.StatusCode.INVALID_ARGUMENT, "config"),
    (["Check", [pb.CheckRequest(config=pb.CheckConfig(algorithm=_ALG))]],
     grpc.StatusCode.INVALID_ARGUMENT, "config.format"),
    (["Check", [pb.CheckRequest(config=pb.CheckConfig(format=_F, algorithm=_ALG)),
                pb.CheckRequest(config=pb.CheckConfig(format=_F))]],
     grpc.StatusCode.INVALID_ARGUMENT, "config"),
    (_check(_vec(2), alg=pb.Algorithm(name="nope")), grpc.StatusCode.INVALID_ARGUMENT,
     "config.algorithm.name"),
    (_check(_vec(2), alg=pb.Algorithm(plugin=pb.PluginSource(source=_SRC, function="axis"))),
     grpc.StatusCode.PERMISSION_DENIED, ""),
    (_sweep(n=0), grpc.StatusCode.INVALID_ARGUMENT, "n"),
    (_sweep(seed=2**64 - 1, n=10**12), grpc.StatusCode.INVALID_ARGUMENT, "n"),
    (_sweep(workload="scenes"), grpc.StatusCode.INVALID_ARGUMENT, "workload"),
    (_sweep(formats=[]), grpc.StatusCode.INVALID_ARGUMENT, "formats"),
    (_sweep(algorithms=[]), grpc.StatusCode.INVALID_ARGUMENT, "algorithms"),
    (_sweep(formats=[pb.Format(exp_bits=8, frac_bits=53)]), grpc.StatusCode.INVALID_ARGUMENT,
     "formats[0].frac_bits"),
    (_sweep(options=pb.SweepOptions(jobs=0)), grpc.StatusCode.INVALID_ARGUMENT, "options.jobs"),
    (_sweep(options=pb.SweepOptions(chunk=0)), grpc.StatusCode.INVALID_ARGUMENT, "options.chunk"),
    (_sweep(algorithms=[_ALG, _ALG]), grpc.StatusCode.INVALID_ARGUMENT, "algorithms"),
    (_prove(algorithm=pb.Algorithm(plugin=pb.PluginSource(source=_SRC, function="1x"))),
     grpc.StatusCode.PERMISSION_DENIED, ""),
    (_prove(options=pb.ProveOptions(timeout_seconds=0)), grpc.StatusCode.INVALID_ARGUMENT,
     "options.timeout_seconds"),
]


@pytest.fixture(scope="module")
def stub():
    """A real loopback server (the BadRequest details travel in trailing metadata)."""
    from cli.rpc.raabb.v1 import raabb_pb2_grpc as pb_grpc

    server, port = create_server("127.0.0.1:0", max_concurrent=4)
    server.start(warm_up=False)
    yield pb_grpc.VerifierStub(grpc.insecure_channel(f"127.0.0.1:{port}"))
    server.stop(0)


def _invoke(stub, name: str, request) -> grpc.RpcError:
    with pytest.raises(grpc.RpcError) as e:
        if name == "Check":
            stub.Check(iter(request), timeout=20)
        elif name == "Sweep":
            list(stub.Sweep(request, timeout=20))
        else:
            getattr(stub, name)(request, timeout=20)
    return e.value


@pytest.mark.parametrize(("call", "status", "field"), GRPC,
                         ids=[f"{c[0]}-{f or s.name}" for c, s, f in GRPC])
def test_grpc_bad_input(stub, call: list, status: grpc.StatusCode, field: str) -> None:
    """A bad request gets its status; INVALID_ARGUMENT names the field in the message and
    in a BadRequest field violation."""
    from grpc_status import rpc_status

    err = _invoke(stub, *call)
    assert err.code() == status, err.details()
    if status == grpc.StatusCode.INVALID_ARGUMENT:
        assert field in err.details()
        st = rpc_status.from_call(err)
        br = error_details_pb2.BadRequest()
        assert st.details[0].Unpack(br) and br.field_violations[0].field == field


def test_malformed_request_bytes_are_invalid_argument() -> None:
    """Bytes that are not a request message get INVALID_ARGUMENT naming `request`, on a
    real server (grpc itself would say INTERNAL)."""
    server, port = create_server("127.0.0.1:0", max_concurrent=2)
    server.start()
    try:
        ch = grpc.insecure_channel(f"127.0.0.1:{port}")
        for method in ("Prove", "ListAlgorithms"):
            raw = ch.unary_unary(f"/raabb.v1.Verifier/{method}",
                                 request_serializer=lambda b: b,
                                 response_deserializer=lambda b: b)
            with pytest.raises(grpc.RpcError) as e:
                raw(b"\xff\xff\xff\xff not protobuf", timeout=10)
            assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT, e.value.details()
            assert "request" in e.value.details()
    finally:
        server.stop(0)
