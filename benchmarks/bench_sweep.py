"""Sweep cost: one width against M = 1..52 (with and without width skipping), the
exact reference's throughput, and a large-n sweep for peak-memory measurement.

    python benchmarks/bench_sweep.py [--n 2097152] [--algorithm interval] [--workload uniform]
    /usr/bin/time -v python benchmarks/bench_sweep.py --memory 10000000   # peak RSS

(a) ``sweep``: wall time of ``run_sweep`` (jobs = 1) for one width (M = 23, E = 11) and for
    M = 1..52 with skipping and without; the issue's target is M = 1..52 <= 3x one width.
    Each is the best of ``--repeat`` runs; the rows are checked identical with and without
    skipping before anything is reported.
(b) ``reference``: exact_hits throughput (vectors/s) per workload, in the sweep's blocks,
    with the number of vectors left to the rationals.
(c) ``--memory N``: one sweep of N vectors (M = 1..23, the given algorithm) and nothing else,
    so that ``/usr/bin/time -v`` reports the peak resident set of a large-n sweep.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from raabb import vectors as V  # noqa: E402
from raabb.formats import Format  # noqa: E402
from raabb.reference import exact_hits  # noqa: E402
from raabb.sweep import BLOCK, run_sweep  # noqa: E402

TIMING = ("seconds", "tests_per_second", "emulated")


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def bench_sweep(n: int, alg: str, workload: str, repeat: int, jobs: int) -> dict:
    one = [Format(11, 23)]
    full = [Format(11, m) for m in range(1, 53)]
    run_sweep(one, [alg], workload, min(n, 20000), 0)            # warm-up (imports, caches)
    t_one, _ = _best(lambda: run_sweep(one, [alg], workload, n, 0, jobs=jobs), repeat)
    t_one_m1, _ = _best(lambda: run_sweep([Format(11, 1)], [alg], workload, n, 0, jobs=jobs),
                        repeat)
    t_skip, r_skip = _best(lambda: run_sweep(full, [alg], workload, n, 0, jobs=jobs), repeat)
    t_noskip, r_noskip = _best(lambda: run_sweep(full, [alg], workload, n, 0, jobs=jobs,
                                                 skip=False), 1)
    strip = [[{k: v for k, v in r.as_dict().items() if k not in TIMING} for r in res.rows]
             for res in (r_skip, r_noskip)]
    if strip[0] != strip[1]:
        sys.exit("skipping changed the sweep's rows: not benchmarking a wrong result")
    emulated = sum(r.emulated for r in r_skip.rows)
    return {"n": n, "algorithm": alg, "workload": workload, "jobs": jobs,
            "one_width_M23_s": t_one, "one_width_M1_s": t_one_m1,
            "M1_52_skip_s": t_skip, "M1_52_noskip_s": t_noskip,
            "ratio_skip_vs_one_width": t_skip / t_one,
            "ratio_noskip_vs_one_width": t_noskip / t_one,
            "emulated_fraction_with_skip": emulated / (52 * n)}


def bench_reference(n: int, repeat: int) -> list[dict]:
    out = []
    for w in V.WORKLOADS:
        v = V.generate(w, n, 0)

        def run(v=v):
            und = 0
            for s in range(0, len(v), BLOCK):
                _, u = exact_hits(v[s:s + BLOCK], return_undecided=True)
                und += u
            return und

        t, und = _best(run, repeat)
        out.append({"workload": w, "n": n, "vectors_per_s": n / t, "undecided": und})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2**21)
    ap.add_argument("--algorithm", default="interval")
    ap.add_argument("--workload", default="uniform")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--memory", type=int, default=None, metavar="N",
                    help="run one M = 1..23 sweep of N vectors only (for /usr/bin/time -v)")
    ap.add_argument("--json", default=None, help="also write the results to this file")
    a = ap.parse_args()
    if a.memory:
        t = time.perf_counter()
        res = run_sweep([Format(11, m) for m in range(1, 24)], [a.algorithm], a.workload,
                        a.memory, 0, jobs=a.jobs)
        print(json.dumps({"memory_run_n": a.memory, "jobs": a.jobs,
                          "seconds": time.perf_counter() - t,
                          "false_misses": res.total_false_misses()}))
        return
    doc = {"machine": {"python": platform.python_version(), "numpy": np.__version__,
                       "cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
           "sweep": bench_sweep(a.n, a.algorithm, a.workload, a.repeat, a.jobs),
           "reference": bench_reference(min(a.n, 2**20), a.repeat)}
    print(json.dumps(doc, indent=2))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(doc, fh, indent=2)


if __name__ == "__main__":
    main()
