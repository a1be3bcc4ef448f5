"""CI steps against a running ``raabb serve``: wait for it, Prove (gate), Check the DUT.

    python hwci.py wait  (--server HOST:PORT | --log serve.log) [--timeout 60]
    python hwci.py prove --server HOST:PORT --mant 7 --exp 8 --subnormals ftz --algorithm robust
    python hwci.py check --server HOST:PORT VECTORS_DIR HIT_MISS_FILE

``wait`` prints the address once health (grpc.health.v1) says SERVING; with ``--log`` it
first reads the address from the "listening on" line ``raabb serve --port 0`` writes.
``prove`` prints the verdict as JSON, the same object ``raabb prove --json`` prints
(schema raabb.prove/1), and exits 0 proved, 1 counterexample, 3 unknown: an unknown
verdict fails the gate too. ``check`` sends the decoded port values to the server's
Check RPC, scores the DUT's decisions against the server's with
:func:`raabb.rtl.compare`, and exits 0 / 1 (false miss) / 5 (mismatch) as
``raabb check --rtl-results`` does.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import sys
import time

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc

from cli.client import Client
from raabb import rtl
from raabb.formats import Format, Semantics


def wait(server: str | None, log: pathlib.Path | None, timeout: float) -> str:
    """The server's address, once it answers health checks with SERVING."""
    deadline = time.monotonic() + timeout
    while server is None:
        text = log.read_text() if log is not None and log.is_file() else ""
        m = re.search(r"listening on (\S+)", text)
        if m:
            server = m.group(1)
        elif time.monotonic() > deadline:
            raise SystemExit(f"no 'listening on' line in {log} after {timeout} s:\n{text}")
        else:
            time.sleep(0.1)
    with grpc.insecure_channel(server) as ch:
        stub = health_pb2_grpc.HealthStub(ch)
        while True:
            try:
                r = stub.Check(health_pb2.HealthCheckRequest(service="raabb.v1.Verifier"),
                               timeout=2)
                if r.status == health_pb2.HealthCheckResponse.SERVING:
                    return server
            except grpc.RpcError:
                pass
            if time.monotonic() > deadline:
                raise SystemExit(f"{server} not SERVING after {timeout} s")
            time.sleep(0.2)


def prove(server: str, fmt: Format, algorithm: str, timeout: float) -> int:
    with Client(server) as c:
        v = c.prove(algorithm, fmt, Semantics(), timeout=timeout)
    print(json.dumps(v.as_dict(), indent=2))
    return v.exit_code


def check(server: str, vdir: pathlib.Path, results: pathlib.Path) -> int:
    doc, vec = rtl.read_vector_set(vdir)
    fmt, sem = rtl.manifest_format(doc), rtl.manifest_semantics(doc)
    with Client(server) as c:
        res = c.check(doc["algorithm"], fmt, vec, sem)
    cmp = rtl.compare(rtl.read_rtl_results(results, len(vec)), res.hit, res.exact)
    d = cmp.as_dict()
    print(f"server check: {doc['algorithm']} at {fmt.name}, {d['n']} vectors: {d['agree']} "
          f"agree with the server's model; false misses {d['false_misses'][:20]}, "
          f"mismatches {d['mismatches'][:20]}")
    for i in (d["false_misses"] + [i for i in d["mismatches"] if i not in d["false_misses"]])[:20]:
        print(f"  row {i}: {cmp.kind(i)}; "
              + rtl.row_words(vec, i, rtl.manifest_format(doc, "ports"), doc["encoding"]))
    return cmp.exit_code


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("wait")
    w.add_argument("--server")
    w.add_argument("--log", type=pathlib.Path)
    w.add_argument("--timeout", type=float, default=60.0)
    p = sub.add_parser("prove")
    p.add_argument("--server", required=True)
    p.add_argument("--mant", type=int, required=True)
    p.add_argument("--exp", type=int, default=11)
    p.add_argument("--subnormals", choices=["ieee", "ftz"], default="ieee")
    p.add_argument("--algorithm", default="robust")
    p.add_argument("--timeout", type=float, default=300.0)
    c = sub.add_parser("check")
    c.add_argument("--server", required=True)
    c.add_argument("vectors", type=pathlib.Path)
    c.add_argument("results", type=pathlib.Path)
    a = ap.parse_args(argv)
    if a.cmd == "wait":
        if (a.server is None) == (a.log is None):
            ap.error("wait takes one of --server and --log")
        print(wait(a.server, a.log, a.timeout))
        return 0
    if a.cmd == "prove":
        return prove(a.server, Format(a.exp, a.mant, a.subnormals), a.algorithm, a.timeout)
    return check(a.server, a.vectors, a.results)


if __name__ == "__main__":
    sys.exit(main())
