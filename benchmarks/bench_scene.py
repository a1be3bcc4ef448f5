"""A 256x256 Cornell box, primary rays only, one format: the scene pipeline end to end.

Times, in one process (numpy single-threaded), for the shipped ``cornell`` scene:

* loading the scene and building the BVH;
* generating the primary rays;
* the exact traversal (every box test through ``raabb.reference.exact_hits``);
* the traversal at the format (every box test ``alg.intersects`` through the numpy
  backend; ``--path auto`` uses the fast path where the effect analysis allows it,
  ``--path full`` NumpyArith everywhere), and the effect analysis itself;
* of each traversal, the part spent in box tests (the rest is triangle tests and
  frontier bookkeeping).

    python benchmarks/bench_scene.py [--size 256] [--mant 7] [--exp 8] [--algorithm robust]
                                     [--path auto|full|both] [--json out.json]

Target (issue 5): <= 30 s on 2 cores for the whole run at 256x256, E8M7, robust.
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

from raabb import algorithms  # noqa: E402
from raabb.formats import Format  # noqa: E402
from raabb.scenes import scene as scene_mod  # noqa: E402
from raabb.scenes import trace  # noqa: E402

TARGET_SECONDS = 30.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--mant", type=int, default=7)
    ap.add_argument("--exp", type=int, default=8)
    ap.add_argument("--algorithm", default="robust")
    ap.add_argument("--path", choices=["auto", "full", "both"], default="both")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    fmt = Format(a.exp, a.mant)
    alg = algorithms.get(a.algorithm)
    t_all = time.perf_counter()
    t0 = time.perf_counter()
    sc = scene_mod.load("cornell")
    geo = trace.Geometry.of(sc)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    rays = trace.primary_rays(geo, a.size, a.size)
    t_rays = time.perf_counter() - t0
    ex = trace.traverse(geo, rays)
    out = {"scene": sc.name, "size": a.size, "rays": len(rays), "format": fmt.name,
           "algorithm": alg.name, "triangles": int(len(sc.triangles)),
           "bvh_nodes": geo.bvh.n_nodes, "load_and_build_s": t_build, "rays_s": t_rays,
           "exact": {"seconds": ex.seconds, "box_test_seconds": ex.box_seconds,
                     "box_tests": int(ex.box_tests.sum())},
           "python": sys.version.split()[0], "machine": platform.machine(),
           "cpus": os.cpu_count()}
    paths = ["auto", "full"] if a.path == "both" else [a.path]
    for p in paths:
        test = trace.ReducedTest(alg, fmt, fast=p == "auto")
        t0 = time.perf_counter()
        plan = test.plan(geo, rays)
        t_plan = time.perf_counter() - t0
        red = trace.traverse(geo, rays, test, exact=ex)
        holes = int(((red.tri != ex.tri) & (ex.tri >= 0) & ~red.watched).sum())
        out[p] = {"seconds": red.seconds, "box_test_seconds": red.box_seconds,
                  "analysis_seconds": t_plan, "fast_path": bool(plan["fast_ok"]),
                  "box_tests": int(red.box_tests.sum()), "false_hits": int(red.false_hits.sum()),
                  "extra_visits_pct": 100.0 * (red.visits.sum() - ex.visits.sum())
                  / ex.visits.sum(), "holes": holes}
    total = time.perf_counter() - t_all
    out["total_seconds"] = total
    print(f"bench_scene: {sc.name}, {a.size}x{a.size} primary rays ({len(rays)}), "
          f"{out['triangles']} triangles, {out['bvh_nodes']} BVH nodes, {fmt.name} {alg.name}")
    print(f"  load + BVH build      {t_build:7.3f} s")
    print(f"  primary rays          {t_rays:7.3f} s")
    print(f"  exact traversal       {ex.seconds:7.3f} s  (box tests {ex.box_seconds:.3f} s, "
          f"{out['exact']['box_tests']} tests)")
    for p in paths:
        r = out[p]
        print(f"  {fmt.name} traversal ({p:4s}) {r['seconds']:7.3f} s  (box tests "
              f"{r['box_test_seconds']:.3f} s, {r['box_tests']} tests; analysis "
              f"{r['analysis_seconds']:.3f} s; fast path {'yes' if r['fast_path'] else 'no'}; "
              f"false hits {r['false_hits']}, extra visits {r['extra_visits_pct']:+.2f}%, "
              f"holes {r['holes']})")
    ok = total <= TARGET_SECONDS
    print(f"  total                 {total:7.3f} s  (target <= {TARGET_SECONDS:.0f} s: "
          f"{'met' if ok else 'NOT met'})")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
