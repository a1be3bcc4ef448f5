"""Recorded run: the prover's verdicts under FloPoCo's datapath (issue 13), per width.

For each algorithm, E and M: ``prove()`` uncached under ``--datapath flopoco`` (FloPoCo's
exponent range, overflow to infinity in every direction, the phase-1 converter as built,
RNE zero signs, plain flush), binary64 inputs. A counterexample is replayed through the
gmpy2 model and the exact reference by the prover before it is reported; this script
replays it once more (proofs.search.replay) and prints its x-axis inputs.

Usage: python benchmarks/bench_prove_flopoco.py [--algorithms interval,robust]
           [--exp 11] [--mant 1..23] [--timeout S] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

from raabb import algorithms
from raabb.formats import DATAPATHS, Format, Semantics, parse_int_list
from proofs.prover import prove
from proofs.search import replay

FLOPOCO = Semantics(**{k: v for k, v in DATAPATHS["flopoco"].items() if k != "subnormals"})


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algorithms", default="interval,robust")
    p.add_argument("--exp", default="11")
    p.add_argument("--mant", default="1..23")
    p.add_argument("--timeout", type=float, default=600.0)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    os.environ["RAABB_CACHE"] = tempfile.mkdtemp(prefix="raabb-bench-flopoco-")
    rows = []
    print(f"{'algorithm':10} {'format':16} {'verdict':15} {'seconds':>8}  evidence")
    for name in a.algorithms.split(","):
        alg = algorithms.get(name)
        for e in parse_int_list(a.exp, "--exp", 2, 11):
            for m in parse_int_list(a.mant, "--mant", 1, 52):
                fmt = Format(e, m, "flopoco")
                t0 = time.monotonic()
                v = prove(alg, fmt, FLOPOCO, timeout=a.timeout, jobs=a.jobs, use_cache=False)
                dt = time.monotonic() - t0
                ev = v.reason
                row = {"algorithm": name, "format": fmt.name, "verdict": v.verdict,
                       "seconds": round(dt, 2)}
                if v.verdict == "counterexample":
                    exact, hit, _ = replay(alg, fmt, FLOPOCO, v.inputs, v.counterexample.vectors)
                    assert exact and not hit, "a reported counterexample failed replay"
                    r = v.counterexample.as_dict()
                    row["counterexample"] = r
                    ev = (f"replayed (exact HIT, model MISS); {r['found_by']}; x axis: "
                          f"o={r['decimal']['origin'][0]!r} id={r['decimal']['inv_dir'][0]!r} "
                          f"box=[{r['decimal']['box_min'][0]!r}, {r['decimal']['box_max'][0]!r}]")
                rows.append(row)
                print(f"{name:10} {fmt.name:16} {v.verdict:15} {dt:8.1f}  {ev}", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
