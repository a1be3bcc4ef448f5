"""Benchmark (issue 10): the per-format proof time once the format-free lemmas are cached.

Warms a fresh proof cache with one proof outside the measured set (its format-free lemmas
are proved and stored), then proves the algorithm at E = 5, 8, 11 and M = 1..23 (each
format's own verdict is not cached yet: only the format-free results are reused), with
prove()'s defaults except ``--crosscheck`` (the default X[miss] box is 2 s). Prints each
time, the median and the slowest; the issue's target is median <= 1 s, slowest <= 5 s.

Usage: python benchmarks/bench_formatfree.py [--algorithm robust] [--crosscheck 2]
           [--exp 5,8,11] [--mant 1..23] [--warm E6M7] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time


def _range(spec: str) -> list[int]:
    if ".." in spec:
        a, b = spec.split("..")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in spec.split(",")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algorithm", default="robust")
    ap.add_argument("--crosscheck", type=float, default=2.0)
    ap.add_argument("--exp", default="5,8,11")
    ap.add_argument("--mant", default="1..23")
    ap.add_argument("--warm", default="6,7", help="E,M of the warming proof")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    os.environ["RAABB_CACHE"] = tempfile.mkdtemp(prefix="raabb-bench-ff-")
    from raabb import algorithms
    from raabb.formats import Format
    from proofs.prover import prove

    alg = algorithms.get(a.algorithm)
    we, wm = (int(x) for x in a.warm.split(","))
    t = time.monotonic()
    v = prove(alg, Format(we, wm), crosscheck=a.crosscheck, format_free=True)
    print(f"warm E{we}M{wm}: {v.verdict} in {time.monotonic() - t:.2f} s; "
          f"{v.format_free.get('text', '')}", flush=True)
    rows = []
    for e in _range(a.exp):
        for m in _range(a.mant):
            fmt = Format(e, m)
            t = time.monotonic()
            v = prove(alg, fmt, crosscheck=a.crosscheck, format_free=True)
            dt = time.monotonic() - t
            ff = v.format_free
            rows.append({"format": fmt.name, "verdict": v.verdict, "seconds": round(dt, 3),
                         "reused": ff.get("reused", 0), "proved_now": ff.get("proved_now", 0),
                         "per_format": len(ff.get("format", [])),
                         "conformance_vectors": v.conformance.get("vectors")})
            print(f"{fmt.name:8s} {v.verdict:9s} {dt:6.2f} s  format-free reused "
                  f"{ff.get('reused', 0)}, proved now {ff.get('proved_now', 0)}, per format "
                  f"{len(ff.get('format', []))}", flush=True)
    secs = [r["seconds"] for r in rows]
    summary = {"algorithm": a.algorithm, "crosscheck": a.crosscheck, "n": len(rows),
               "median": round(statistics.median(secs), 3), "max": round(max(secs), 3),
               "slowest": max(rows, key=lambda r: r["seconds"])["format"],
               "all_proved": all(r["verdict"] == "proved" for r in rows)}
    print(json.dumps(summary))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"summary": summary, "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
