"""Load benchmark of ``raabb serve`` on loopback: latency of cached Prove and small Check calls.

Starts ``raabb serve`` on 127.0.0.1 (a free port, a temporary proof cache), proves one
format once so it is cached, then runs ``--clients`` concurrent clients (default 50, each
with its own channel) for two phases:

1. baseline (``--baseline-seconds``, default 10): cached Prove and small Check calls only;
2. load (``--seconds``, default 60): the same, while one slow uncached proof (binary64,
   long bit-precise cross-checks) runs on the server the whole time.

Each client alternates a cached Prove and a Check of ``--check-vectors`` vectors (default
64), paced at ``--rate`` calls per second (default 10; 0: as fast as it can, closed loop).
Reported per phase and call kind: calls, failed calls (by status code), p50/p99/max latency
(send to answer). Targets: 0 failed; p99 of a cached Prove < 50 ms; the slow proof still in
flight at the end (then cancelled) and the load phase's p99 close to the baseline's.

Measured here (2 cores, server, clients and the slow proof on the same machine; defaults:
50 clients x 10 calls/s, 64-vector Checks): baseline, cached Prove p50 1.45 ms / p99 18 ms,
Check p50 2.2 ms / p99 16 ms; with the slow proof in flight for 60 s, cached Prove p50
1.5 ms / p99 38 ms (max 129 ms), Check p50 2.3 ms / p99 42 ms; 0 failed of 30 000 calls; the
server busy 0.67 cores. Closed loop (--rate 0) saturates near 650 calls/s with the server at
about one core (the Python gRPC server is GIL-bound): latency is then queueing, ~70 ms p50.

Bounded: loopback only, at most ``--clients`` x ``--max-calls`` calls, and every phase ends
after its time; the server is stopped (SIGTERM) at the end.

Usage: python benchmarks/bench_service.py [--seconds 60] [--clients 50] [--rate 10] [--json F]
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

import grpc

from cli import wire
from cli.rpc.raabb.v1 import raabb_pb2 as pb
from cli.rpc.raabb.v1 import raabb_pb2_grpc as pb_grpc
from raabb import vectors as vectors_mod
from raabb.formats import Format

HOST = "127.0.0.1"                      # loopback only
CACHED = pb.ProveRequest(format=wire.format_to_pb(Format(5, 3)),
                         algorithm=pb.Algorithm(name="robust"),
                         options=pb.ProveOptions(crosscheck_seconds=0.0))
SLOW = pb.ProveRequest(format=pb.Format(exp_bits=11, frac_bits=52),
                       algorithm=pb.Algorithm(name="robust"),
                       options=pb.ProveOptions(timeout_seconds=3600, crosscheck_seconds=3600,
                                               search_seconds=3600, no_cache=True, jobs=1))
CALL_TIMEOUT = 10.0


def start_server(cache: str, clients: int) -> tuple[subprocess.Popen, str]:
    env = dict(os.environ, RAABB_CACHE=cache)
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "serve", "--host", HOST,
                             "--port", "0", "--max-concurrent", str(clients + 8),
                             "--drain-delay", "0"], stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stderr is not None
    for line in proc.stderr:
        m = re.search(r"listening on (\S+)", line)
        if m:
            return proc, m.group(1)
    raise SystemExit(f"raabb serve did not start (exit code {proc.wait()})")


def percentile(xs: list[float], q: float) -> float:
    if not xs:
        return float("nan")
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, round(q * (len(s) - 1))))]


async def client(addr: str, k: int, stop_at: float, rate: float, max_calls: int,
                 check: pb.CheckRequest, lat: dict, fails: dict) -> None:
    async with grpc.aio.insecure_channel(addr) as ch:
        stub = pb_grpc.VerifierStub(ch)
        period = 1.0 / rate if rate > 0 else 0.0
        next_t = time.monotonic() + (k % 50) * period / 50     # spread the clients' phases
        for i in range(max_calls):
            if period:
                await asyncio.sleep(max(0.0, next_t - time.monotonic()))
                next_t += period
            if time.monotonic() >= stop_at:
                break
            kind = "prove" if (i + k) % 2 == 0 else "check"
            t0 = time.perf_counter()
            try:
                if kind == "prove":
                    r = await stub.Prove(CACHED, timeout=CALL_TIMEOUT)
                    if not r.cached:
                        fails[kind]["NOT_CACHED"] += 1
                        continue
                else:
                    await stub.Check(iter([check]), timeout=CALL_TIMEOUT)
            except grpc.aio.AioRpcError as e:
                fails[kind][e.code().name] += 1
                continue
            lat[kind].append(time.perf_counter() - t0)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (Linux /proc), children not included."""
    fields = open(f"/proc/{pid}/stat").read().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def phase(addr: str, seconds: float, args: argparse.Namespace,
                check: pb.CheckRequest) -> dict:
    lat: dict[str, list[float]] = {"prove": [], "check": []}
    fails: dict[str, collections.Counter] = {"prove": collections.Counter(),
                                             "check": collections.Counter()}
    stop_at = time.monotonic() + seconds
    t0, c0, s0 = time.perf_counter(), time.process_time(), cpu_seconds(args.server_pid)
    await asyncio.gather(*(client(addr, k, stop_at, args.rate, args.max_calls, check, lat, fails)
                           for k in range(args.clients)))
    wall = time.perf_counter() - t0
    out = {"seconds": round(wall, 1),
           "server_cpu": round((cpu_seconds(args.server_pid) - s0) / wall, 2),
           "clients_cpu": round((time.process_time() - c0) / wall, 2)}
    for kind in ("prove", "check"):
        xs = lat[kind]
        out[kind] = {"calls": len(xs) + sum(fails[kind].values()), "failed": dict(fails[kind]),
                     "p50_ms": round(percentile(xs, 0.50) * 1e3, 2),
                     "p99_ms": round(percentile(xs, 0.99) * 1e3, 2),
                     "max_ms": round(max(xs, default=float("nan")) * 1e3, 2),
                     "per_second": round(len(xs) / wall, 1)}
    return out


async def run(addr: str, args: argparse.Namespace) -> dict:
    vec = vectors_mod.generate("uniform", args.check_vectors, 0)
    check = pb.CheckRequest(config=pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=7),
                                                  algorithm=pb.Algorithm(name="interval")),
                            vectors=wire.vectors_to_batch(vec))
    async with grpc.aio.insecure_channel(addr) as ch:
        stub = pb_grpc.VerifierStub(ch)
        t0 = time.perf_counter()
        first = await stub.Prove(CACHED, timeout=300)        # prove once: cached from now on
        print(f"proved {first.algorithm} at E5M3 in {time.perf_counter() - t0:.1f} s "
              f"(verdict {pb.Verdict.Name(first.verdict)}); cached from now on", flush=True)
        result: dict = {"clients": args.clients, "rate_per_client": args.rate,
                        "check_vectors": args.check_vectors}
        if args.baseline_seconds > 0:
            print(f"baseline: {args.clients} clients for {args.baseline_seconds:.0f} s", flush=True)
            result["baseline"] = await phase(addr, args.baseline_seconds, args, check)
        slow = stub.Prove(SLOW, timeout=args.seconds + 120)
        await asyncio.sleep(2.0)                              # the slow proof is running now
        if slow.done():
            raise SystemExit("the slow proof ended before the load started: "
                             f"{await slow.code()}")
        print(f"load: {args.clients} clients for {args.seconds:.0f} s, one slow proof in flight",
              flush=True)
        result["load"] = await phase(addr, args.seconds, args, check)
        still = not slow.done()
        slow.cancel()
        code = await slow.code()
        result["slow_proof"] = {"in_flight_throughout": still, "ended_with": code.name}
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="load phase length (s)")
    ap.add_argument("--baseline-seconds", type=float, default=10.0,
                    help="baseline phase length without the slow proof (s); 0: none")
    ap.add_argument("--clients", type=int, default=50, help="concurrent clients, 1..200")
    ap.add_argument("--rate", type=float, default=10.0,
                    help="calls per second per client (0: closed loop, as fast as possible)")
    ap.add_argument("--max-calls", type=int, default=100_000, help="calls per client per phase")
    ap.add_argument("--check-vectors", type=int, default=64, help="vectors per Check call")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args()
    if not (1 <= args.clients <= 200 and 0 < args.seconds <= 600 and args.max_calls >= 1
            and 0 <= args.baseline_seconds <= 600 and args.rate >= 0):
        ap.error("out of bounds: 1 <= --clients <= 200, 0 < --seconds <= 600, "
                 "0 <= --baseline-seconds <= 600, --rate >= 0, --max-calls >= 1")
    with tempfile.TemporaryDirectory(prefix="raabb-bench-service-") as cache:
        proc, addr = start_server(cache, args.clients)
        args.server_pid = proc.pid
        try:
            result = asyncio.run(run(addr, args))
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            if proc.stderr is not None:
                proc.stderr.close()
    for name in ("baseline", "load"):
        if name in result:
            r = result[name]
            print(f"{name:8s} {r['seconds']:.0f} s; CPU cores busy: server {r['server_cpu']:.2f}, "
                  f"clients {r['clients_cpu']:.2f}")
            for kind in ("prove", "check"):
                k = r[kind]
                print(f"  {kind:5s} calls {k['calls']:7d}  failed {sum(k['failed'].values()):3d}"
                      f"  p50 {k['p50_ms']:7.2f} ms  p99 {k['p99_ms']:7.2f} ms  max "
                      f"{k['max_ms']:7.2f} ms  {k['per_second']:7.1f}/s")
    print(f"slow proof in flight throughout: {result['slow_proof']['in_flight_throughout']} "
          f"(then cancelled: {result['slow_proof']['ended_with']})")
    load = result["load"]
    failed = sum(sum(load[k]["failed"].values()) for k in ("prove", "check"))
    ok = (failed == 0 and load["prove"]["p99_ms"] < 50
          and result["slow_proof"]["in_flight_throughout"])
    print("targets (0 failed, cached Prove p99 < 50 ms, slow proof in flight): "
          + ("met" if ok else "NOT met"))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
