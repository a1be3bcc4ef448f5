"""Throughput of the numpy estimator against the gmpy2 model and plain float64 numpy.

Measures, in one run and on one core, tests per second of ``raabb.run.decide`` for one
algorithm (default ``interval``) at M = 4, 10, 23, 52 and E = 11, 8, against

* the gmpy2 model (``raabb.run.decide_scalar``, one vector at a time, on a small sample),
* a plain float64 numpy slabs test: no emulation, the limit of what numpy can do.

Vectors are the ``uniform`` workload (origin and direction in [-1, 1]^3, box min in
[-1, 1], extent in (0, 1], inv_dir = 1/d), streamed to ``decide`` in chunks as a sweep
does. Each timing is the best of ``--repeat`` runs. The numpy decisions are checked
against the gmpy2 model on the sample before anything is timed.

    python benchmarks/bench_estimator.py [--n 262144] [--chunk 16384] [--json out.json]

Targets (issue 2): >= 3 M tests/s per format on one core, within 10x of plain float64.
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

from raabb import vectors as vectors_mod  # noqa: E402
from raabb.algorithms import get as get_algorithm  # noqa: E402
from raabb.backends import numpy as numpy_backend  # noqa: E402
from raabb.formats import Format  # noqa: E402
from raabb.run import decide, decide_scalar  # noqa: E402
from raabb.vectors import Vectors  # noqa: E402

TARGET_TESTS_PER_S = 3e6
TARGET_SLOWDOWN = 10.0


def plain_slabs(v: Vectors) -> np.ndarray:
    """The slabs test in plain float64 (round-to-nearest, no format emulation)."""
    t_min = t_max = miss = None
    for i in range(3):
        o, inv = v.origin[:, i], v.inv_dir[:, i]
        lo, hi, par = v.box_min[:, i], v.box_max[:, i], v.parallel[:, i]
        t1 = (lo - o) * inv
        t2 = (hi - o) * inv
        t_near, t_far = np.fmin(t1, t2), np.fmax(t1, t2)
        if par.any():
            t_near = np.where(par, -np.inf, t_near)
            t_far = np.where(par, np.inf, t_far)
            m = par & ((o < lo) | (o > hi))
            miss = m if miss is None else miss | m
        t_min = t_near if t_min is None else np.fmax(t_min, t_near)
        t_max = t_far if t_max is None else np.fmin(t_max, t_far)
    hit = (t_max >= t_min) & (t_max > 0)
    return hit if miss is None else hit & ~miss


def best_rate(fn, n: int, repeat: int) -> tuple[float, float]:
    """n / best time of ``repeat`` calls of fn: (by this process's CPU time, by wall time).

    The CPU time of the one (pinned) thread is what the work costs on one core; the wall
    time equals it on an otherwise idle machine and exceeds it when other processes
    compete for the core.
    """
    cpu = wall = float("inf")
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - w0)
    return n / cpu, n / wall


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def pin_to_one_core(cpu: int | None) -> int | None:
    if not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    core = allowed[0] if cpu is None else cpu
    os.sched_setaffinity(0, {core})
    return core


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algorithm", default="interval")
    ap.add_argument("--n", type=int, default=1 << 18, help="vectors per timed run")
    ap.add_argument("--chunk", type=int, default=1 << 14,
                    help="vectors per decide() call (raabb.sweep uses 16384)")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs; the best counts")
    ap.add_argument("--scalar-n", type=int, default=300, help="vectors for the gmpy2 model")
    ap.add_argument("--mant", default="4,10,23,52")
    ap.add_argument("--exp", default="11,8")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cpu", type=int, default=None, help="the core to pin to")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args(argv)

    core = pin_to_one_core(args.cpu)
    load0 = _load()
    alg = get_algorithm(args.algorithm)
    allocator = numpy_backend.tune_allocator()
    vec = vectors_mod.generate("uniform", args.n, args.seed)
    chunks = [vec[i:i + args.chunk] for i in range(0, args.n, args.chunk)]
    sample = vec[: args.scalar_n]

    def run_plain() -> None:
        for c in chunks:
            plain_slabs(c)

    plain_rate, plain_wall = best_rate(run_plain, args.n, args.repeat)
    rows = []
    for e in (int(x) for x in args.exp.split(",")):
        for m in (int(x) for x in args.mant.split(",")):
            fmt = Format(e, m)
            # correctness first: the estimator's decisions are the gmpy2 model's
            t0 = time.process_time()
            ref = np.array([decide_scalar(alg, fmt, sample, i)[0] for i in range(len(sample))])
            scalar_rate = len(sample) / (time.process_time() - t0)
            got = decide(alg, fmt, sample)
            if not np.array_equal(got, ref):
                print(f"{fmt}: numpy and gmpy2 disagree on rows "
                      f"{np.flatnonzero(got != ref)[:10].tolist()}", file=sys.stderr)
                return 1

            def run_numpy(fmt=fmt) -> None:
                for c in chunks:
                    decide(alg, fmt, c)

            run_numpy()  # warm-up
            rate, wall = best_rate(run_numpy, args.n, args.repeat)
            rows.append({
                "format": fmt.name, "exp_bits": e, "frac_bits": m, "subnormals": fmt.subnormals,
                "numpy_tests_per_s": rate, "numpy_tests_per_s_wall": wall,
                "gmpy2_tests_per_s": scalar_rate,
                "plain_float64_tests_per_s": plain_rate,
                "speedup_vs_gmpy2": rate / scalar_rate, "slowdown_vs_plain": plain_rate / rate,
                "meets_3M": rate >= TARGET_TESTS_PER_S,
                "within_10x_of_plain": plain_rate / rate <= TARGET_SLOWDOWN,
            })

    print(f"algorithm {alg.name}; uniform workload, n = {args.n} in chunks of {args.chunk}; "
          f"best of {args.repeat}; core {core}; glibc allocator tuned: {allocator}")
    print(f"numpy {np.__version__}, Python {platform.python_version()}, "
          f"{platform.processor() or platform.machine()}")
    print(f"load average before: {load0}, after: {_load()}")
    print("rates are per CPU second of this process (wall-clock rates in brackets)")
    print(f"plain float64 numpy slabs: {plain_rate / 1e6:.2f} M tests/s "
          f"[{plain_wall / 1e6:.2f}]\n")
    head = ("format", "numpy M/s", "[wall]", "gmpy2 k/s", "x gmpy2", "plain/numpy", ">=3M",
            "<=10x")
    print("{:<8} {:>10} {:>7} {:>10} {:>9} {:>12} {:>5} {:>6}".format(*head))
    for r in rows:
        print("{:<8} {:>10.2f} {:>7.2f} {:>10.1f} {:>9.0f} {:>12.1f} {:>5} {:>6}".format(
            r["format"], r["numpy_tests_per_s"] / 1e6, r["numpy_tests_per_s_wall"] / 1e6,
            r["gmpy2_tests_per_s"] / 1e3,
            r["speedup_vs_gmpy2"], r["slowdown_vs_plain"], "yes" if r["meets_3M"] else "NO",
            "yes" if r["within_10x_of_plain"] else "NO"))
    if args.json:
        out = {"algorithm": alg.name, "workload": "uniform", "n": args.n, "chunk": args.chunk,
               "repeat": args.repeat, "scalar_n": args.scalar_n, "seed": args.seed,
               "core": core, "allocator_tuned": allocator, "numpy": np.__version__,
               "python": platform.python_version(),
               "load_average": [load0, _load()], "rates": "per CPU second of this process",
               "plain_float64_tests_per_s": plain_rate,
               "plain_float64_tests_per_s_wall": plain_wall, "rows": rows}
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
