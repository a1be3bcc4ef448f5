"""Benchmark: what accuracy costs in proof time, and the prover's latency targets.

Measured in one run (2 cores; numbers are wall-clock seconds on this machine):

* ``robust`` proved (uncached) for M = 1..23 at E = 5, 8, 11 under several semantics, and
  for a spread of M up to 52 (targets: <= 10 s per format for M <= 23, <= 60 s up to 52);
* a cached re-proof (target <= 50 ms);
* the time from a stop request to prove() returning (target <= 1 s).

Usage: python benchmarks/bench_prove.py [--quick] [--every-m] [--only NAMES] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import threading
import time

from raabb import algorithms
from raabb.errors import Cancelled
from raabb.formats import Format, Semantics
from proofs.prover import prove

SEMANTICS = {
    "default": Semantics(),
    "propagate": Semantics(nan_minmax="propagate"),
    "ternary+0*inf=0": Semantics(nan_minmax="ternary", zero_times_inf="zero"),
}
FTZ_SEMANTICS = {
    "ftz-plain": Semantics(),
    "ftz-directed": Semantics(ftz_convert="directed", ftz_ops="directed"),
}


def timed_prove(alg, fmt, sem, **kw):
    t = time.perf_counter()
    v = prove(alg, fmt, sem, jobs=2, use_cache=False, **kw)
    return v, time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="a few formats only")
    ap.add_argument("--json", default=None)
    ap.add_argument("--every-m", action="store_true",
                    help="every M (1..23 and a spread to 52) for every semantics, not only "
                    "the default one")
    ap.add_argument("--only", default=None,
                    help="comma-separated semantics names to run (default: all of "
                    + ", ".join([*SEMANTICS, *FTZ_SEMANTICS]) + ")")
    args = ap.parse_args()
    only = set(args.only.split(",")) if args.only else None
    if only and not only <= {*SEMANTICS, *FTZ_SEMANTICS}:
        ap.error(f"--only: unknown semantics {sorted(only - {*SEMANTICS, *FTZ_SEMANTICS})}")
    os.environ.setdefault("RAABB_CACHE", tempfile.mkdtemp(prefix="raabb-bench-cache-"))
    robust = algorithms.get("robust")
    rows = []
    subset = [1, 2, 4, 7, 10, 16, 23, 32, 52]
    full = subset if args.quick else list(range(1, 24)) + [28, 32, 36, 40, 44, 48, 52]
    for sub, sems in (("ieee", SEMANTICS), ("ftz", FTZ_SEMANTICS)):
        for sname, sem in sems.items():
            if only and sname not in only:
                continue
            for e in (5, 8, 11):
                # every M for the default semantics (all of them with --every-m), a spread
                # for the others
                for m in (full if sname == "default" or args.every_m else subset):
                    fmt = Format(e, m, sub)
                    v, secs = timed_prove(robust, fmt, sem)
                    rows.append({"algorithm": "robust", "format": fmt.name, "semantics": sname,
                                 "exp_bits": e, "frac_bits": m, "verdict": v.verdict,
                                 "seconds": round(secs, 3)})
                    print(f"{fmt.name:12s} {sname:16s} {v.verdict:14s} {secs:7.2f} s", flush=True)
    # cached re-proof
    fmt = Format(8, 23)
    prove(robust, fmt, Semantics())
    cached = []
    for _ in range(20):
        t = time.perf_counter()
        v = prove(robust, fmt, Semantics())
        cached.append(time.perf_counter() - t)
        assert v.cached
    # interruption: a long search (naive at a wide format, big budget), stopped after 2 s
    stop_at = [None]

    def should_stop():
        return stop_at[0] is not None

    def trigger():
        time.sleep(2.0)
        stop_at[0] = time.perf_counter()

    threading.Thread(target=trigger, daemon=True).start()
    try:
        prove(algorithms.get("robust"), Format(11, 52, "ftz"), Semantics(), jobs=2,
              use_cache=False, timeout=600, should_stop=should_stop)
        latency = None
    except Cancelled:
        latency = time.perf_counter() - stop_at[0]

    def worst(pred):
        xs = [r["seconds"] for r in rows if pred(r)]
        return max(xs) if xs else None

    summary = {
        "max_seconds_M_le_23": worst(lambda r: r["frac_bits"] <= 23),
        "max_seconds_M_le_23_ieee_default": worst(lambda r: r["frac_bits"] <= 23
                                                  and r["semantics"] == "default"),
        "max_seconds_M_le_52": worst(lambda r: True),
        "not_proved": [r for r in rows if r["verdict"] != "proved"],
        "cached_reproof_median_ms": round(1000 * statistics.median(cached), 2),
        "cached_reproof_max_ms": round(1000 * max(cached), 2),
        "stop_latency_s": None if latency is None else round(latency, 3),
    }
    print(json.dumps(summary, indent=2))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "summary": summary}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
