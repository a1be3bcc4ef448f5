"""Benchmark: what accuracy costs in proof time, and the prover's latency targets.

Measured in one run (2 cores; numbers are wall-clock seconds on this machine):

* ``robust`` proved (uncached) for M = 1..23 at E = 5, 8, 11 under several semantics, and
  for a spread of M up to 52 (targets: <= 10 s per format for M <= 23, <= 60 s up to 52);
* a cached re-proof (target <= 50 ms);
* the time from a stop request to prove() returning (target <= 1 s).

* ``--suite``: the plug-in suite of tests/mutants.py (>= 30 variants, safe and unsafe, each
  with its true verdict) at E8M4 and E11M10 (and the FTZ formats some cases name): every
  unsafe one must give a replayed counterexample, every safe one PROVED, no UNKNOWN, no
  wrong PROVED. With ``--algorithms robust,interval``: those at M = 1..23, E = 5, 8, 11
  under the five semantics, with the median and slowest time per group.

Usage: python benchmarks/bench_prove.py [--quick] [--every-m] [--only NAMES] [--json out.json]
       python benchmarks/bench_prove.py --suite [--formats E8M4,E11M10] [--timeout S]
       python benchmarks/bench_prove.py --algorithms robust,interval [--mant 1..23]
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


def _prove_kw(**kw) -> dict:
    """Keep only the options this version of prove() takes (the suite is also run on the
    previous prover, for the README's before/after table)."""
    import inspect
    names = inspect.signature(prove).parameters
    return {k: v for k, v in kw.items() if k in names}


def run_suite(formats: list[str] | None, timeout: float, out: list) -> dict:
    """Every suite case at every format it names (restricted to ``formats`` if given)."""
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
    from raabb.formats import Format as F
    from tests.mutants import SUITE

    def parse(name: str):
        ftz = name.endswith("-ftz")
        e, m = name.removesuffix("-ftz")[1:].split("M")
        return F(int(e), int(m), "ftz" if ftz else "ieee")

    tally = {"cases": 0, "right": 0, "unknown": 0, "wrong_proved": 0, "missed_cx": 0,
             "errors": 0}
    for case in SUITE:
        for fname, want in case.verdict.items():
            if formats and fname not in formats:
                continue
            fmt = parse(fname)
            t = time.perf_counter()
            try:
                alg = case.build()
                v = prove(alg, fmt, Semantics(), **_prove_kw(
                    jobs=2, use_cache=False, timeout=timeout))
                got, reason = v.verdict, v.reason
            except Exception as e:   # a suite case the prover rejects: recorded, not hidden
                got, reason = "error", f"{type(e).__name__}: {e}"
            secs = time.perf_counter() - t
            tally["cases"] += 1
            tally["right"] += got == want
            tally["unknown"] += got == "unknown"
            tally["wrong_proved"] += got == "proved" and want == "counterexample"
            tally["missed_cx"] += got == "counterexample" and want == "proved"
            tally["errors"] += got == "error"
            out.append({"case": case.name, "format": fname, "expected": want, "verdict": got,
                        "seconds": round(secs, 2), "reason": reason[:300]})
            print(f"{case.name:42s} {fname:10s} {want:15s} {got:15s} {secs:7.2f} s"
                  + ("" if got == want else f"   <-- {reason[:120]}"), flush=True)
    return tally


def run_builtins(names: list[str], mants: list[int], out: list, only: set | None = None,
                 exps: tuple = (5, 8, 11)) -> dict:
    """Each built-in at every (E, M, semantics): verdicts, median and slowest per group."""
    groups: dict = {}
    for name in names:
        alg = algorithms.get(name)
        for sub, sems in (("ieee", SEMANTICS), ("ftz", FTZ_SEMANTICS)):
            for sname, sem in sems.items():
                if only and sname not in only:
                    continue
                for e in exps:
                    for m in mants:
                        fmt = Format(e, m, sub)
                        v, secs = timed_prove(alg, fmt, sem)
                        worst = max(v.lemmas, key=lambda lm: lm.seconds, default=None)
                        out.append({"algorithm": name, "format": fmt.name, "semantics": sname,
                                    "verdict": v.verdict, "seconds": round(secs, 3),
                                    # the slowest query: where an outlier's time went
                                    "slowest_query": None if worst is None else
                                    f"{worst.lemma} {worst.case} {worst.status} "
                                    f"{worst.seconds:.2f} s"})
                        groups.setdefault((name, sname, e), []).append(secs)
                        print(f"{name:10s} {fmt.name:12s} {sname:16s} {v.verdict:14s} "
                              f"{secs:7.2f} s", flush=True)
    return {f"{k[0]} {k[1]} E{k[2]}": {"median": round(statistics.median(v), 2),
                                        "max": round(max(v), 2)} for k, v in groups.items()}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--suite", action="store_true", help="the plug-in suite (tests/mutants.py)")
    ap.add_argument("--formats", default=None, help="with --suite: only these formats")
    ap.add_argument("--timeout", type=float, default=120.0, help="with --suite: per proof")
    ap.add_argument("--algorithms", default=None,
                    help="built-ins at every (E, M, semantics), e.g. robust,interval")
    ap.add_argument("--mant", default="1..23", help="with --algorithms: the widths")
    ap.add_argument("--exp", default="5,8,11", help="with --algorithms: the exponent widths")
    ap.add_argument("--quick", action="store_true", help="a few formats only")
    ap.add_argument("--json", default=None)
    ap.add_argument("--every-m", action="store_true",
                    help="every M (1..23 and a spread to 52) for every semantics, not only "
                    "the default one")
    ap.add_argument("--only", default=None,
                    help="comma-separated semantics names to run (default: all of "
                    + ", ".join([*SEMANTICS, *FTZ_SEMANTICS]) + ")")
    args = ap.parse_args()
    if args.suite or args.algorithms:
        os.environ.setdefault("RAABB_CACHE", tempfile.mkdtemp(prefix="raabb-bench-cache-"))
        rows: list = []
        if args.suite:
            summary = run_suite(args.formats.split(",") if args.formats else None,
                                args.timeout, rows)
        else:
            from raabb.formats import parse_int_list
            summary = run_builtins(args.algorithms.split(","),
                                   parse_int_list(args.mant, "--mant", 1, 52), rows,
                                   set(args.only.split(",")) if args.only else None,
                                   tuple(parse_int_list(args.exp, "--exp", 2, 11)))
        print(json.dumps(summary, indent=2))
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"rows": rows, "summary": summary}, f, indent=2)
        return 0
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
