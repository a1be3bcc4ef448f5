"""Hardware benchmarks: emit time, simulation time, and the synthesis cost table.

    python benchmarks/bench_rtl.py                 # emit E11M23 and simulate 10^4 vectors
    python benchmarks/bench_rtl.py --table         # + the M = 1..23, E = 11 cost table
    python benchmarks/bench_rtl.py --table --jobs 2 --mant 1..23 --algorithm interval,robust,naive
    python benchmarks/bench_rtl.py --only-formal  # netlists proved equal to z3's FP ops

Targets (issue 11): ``raabb rtl emit`` for E11M23 in < 30 s; one simulation of 10^4
vectors in < 60 s on 2 cores; the cost table (synthesis only, ``interval``, ``robust``,
``naive``, M = 1..23 at E = 11) in <= 30 minutes on 2 cores. ``--table`` writes the
records to ``raabb/data/rtl_cost_ecp5.json`` (what ``raabb sweep``'s ``ecp5_*`` columns
and ``raabb.hdl.cost.shipped_costs`` read) unless ``--no-ship``. Wall-clock times on a
shared machine: the JSON records the load average before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from raabb import algorithms, rtl  # noqa: E402
from raabb.formats import Format, Semantics, parse_int_list  # noqa: E402
from raabb.hdl import cost, design, sim, verify  # noqa: E402


def bench_emit(fmt: Format, alg: str) -> dict:
    spec = design.DesignSpec(algorithms.get(alg), fmt, Semantics(), "flopoco", "wide", 0)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        c0 = time.process_time()
        k0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        doc = design.emit(spec, tmp)
        wall = time.perf_counter() - t0
        k1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        size = (pathlib.Path(tmp) / doc["verilog"]).stat().st_size
    parent = time.process_time() - c0
    child = (k1.ru_utime + k1.ru_stime) - (k0.ru_utime + k0.ru_stime)
    # on a shared machine the wall time is the load's; the CPU time (this process's
    # Amaranth netlist plus yosys in its child) is what one free core would take
    return {"what": f"raabb rtl emit {alg} {fmt.name} (wide FloPoCo ports)", "seconds": wall,
            "parent_cpu_seconds": parent, "yosys_cpu_seconds": child,
            "cpu_seconds": parent + child, "verilog_bytes": size, "load_before": load0,
            "load_after": os.getloadavg(), "target_seconds": 30, "met": wall < 30}


def bench_sim(fmt: Format, alg: str, n: int, simulator: str) -> dict:
    spec = design.DesignSpec(algorithms.get(alg), fmt, Semantics(), "flopoco", "wide", 0)
    vs = rtl.build_vector_set(spec.algorithm, fmt, "hard", n, 0, spec.sem, tiny="flush")
    comp = design.design(spec)
    text = design.verilog_text(comp, "dut")
    t0 = time.perf_counter()
    res = verify.check_design(spec, vs, simulator=simulator, component=comp, verilog_text=text)
    wall = time.perf_counter() - t0
    return {"what": f"simulate {n} vectors of {alg} {fmt.name} on {res.simulator}",
            "seconds": wall, "build_seconds": res.build_seconds, "run_seconds": res.run_seconds,
            "mismatches": len(res.mismatch_rows), "target_seconds": 60, "met": wall < 60}


def bench_table(mants: list[int], algs: list[str], jobs: int, ship: bool,
                ports: str) -> dict:
    specs = [design.DesignSpec(algorithms.get(a), Format(11, m), Semantics(), "flopoco", ports, 0)
             for m in mants for a in algs]
    t0 = time.perf_counter()
    load0 = os.getloadavg()

    def show(rec: cost.CostRecord) -> None:
        print(f"  {rec.algorithm:9s} E{rec.exp_bits}M{rec.frac_bits:<2d} {rec.luts:6d} LUTs "
              f"{rec.ffs:5d} FFs {rec.dsps:3d} DSPs  {rec.synth_seconds or 0:.0f} s"
              + (" (cached)" if rec.cached else ""), flush=True)
        if ship:
            _ship(done + [rec])
        done.append(rec)

    done: list[cost.CostRecord] = []
    recs = cost.cost_table(specs, jobs=jobs, on_record=show)
    wall = time.perf_counter() - t0
    if ship:
        _ship(recs)
    return {"what": f"cost table {','.join(algs)} E11 M={mants[0]}..{mants[-1]} ({ports} ports), "
            f"{jobs} jobs", "seconds": wall, "records": len(recs),
            "cached": sum(r.cached for r in recs), "load_before": load0,
            "load_after": os.getloadavg(), "target_seconds": 1800, "met": wall <= 1800,
            "synth_cpu_seconds": sum(r.synth_seconds or 0 for r in recs if not r.cached)}


def bench_formal() -> dict:
    """Every IEEE operator of E3M2 and E4M3 (sub, mul, convert from E+1 M+2 in each
    direction; lt, le) proved equal to z3's FP operation (raabb.hdl.formal)."""
    from raabb.arith import Round
    from raabb.hdl import formal

    out = []
    t0 = time.perf_counter()
    for fmt in (Format(3, 2), Format(4, 3)):
        specs = [verify.OpSpec(op, r) for op in ("sub", "mul", "convert") for r in Round]
        specs += [verify.OpSpec("mul", Round.UP, zero_times_inf="zero"),
                  verify.OpSpec("lt"), verify.OpSpec("le")]
        for s in specs:
            r = formal.prove_operator(s, fmt, timeout_s=600)
            print(f"  {fmt.name} {s.name}: {r.verdict} in {r.seconds:.1f} s", flush=True)
            out.append(r.as_dict())
    return {"what": "netlist == z3 FP operation (yosys write_smt2 + z3)", "seconds":
            time.perf_counter() - t0, "results": out,
            "proved": sum(r["verdict"] == "proved" for r in out), "queries": len(out)}


def _ship(recs: list[cost.CostRecord]) -> None:
    path = ROOT / "raabb" / cost.SHIPPED
    doc = {"schema": cost.SCHEMA, "family": "ecp5",
           "command": "python benchmarks/bench_rtl.py --table",
           "records": [r.as_dict() for r in sorted(recs, key=lambda r: (r.algorithm, r.frac_bits))]}
    path.write_text(json.dumps(doc, indent=1) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", action="store_true", help="also synthesize the cost table")
    ap.add_argument("--only-table", action="store_true")
    ap.add_argument("--only-formal", action="store_true")
    ap.add_argument("--mant", default="1..23")
    ap.add_argument("--algorithm", default="interval,robust,naive")
    ap.add_argument("--ports", default="narrow")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--simulator", default=None)
    ap.add_argument("--no-ship", action="store_true")
    ap.add_argument("--formal", action="store_true",
                    help="prove operators equal to z3's FP operations (E3M2, E4M3)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    results = []
    if a.only_formal:
        a.formal, a.only_table = True, True
    if not a.only_table:
        results.append(bench_emit(Format(11, 23), "robust"))
        print(json.dumps(results[-1]), flush=True)
        results.append(bench_sim(Format(11, 23), "robust", a.n, a.simulator or sim.pick()))
        print(json.dumps(results[-1]), flush=True)
    if a.formal:
        results.append(bench_formal())
        print(json.dumps(results[-1]), flush=True)
    if a.table or (a.only_table and not a.only_formal):
        results.append(bench_table(parse_int_list(a.mant, "--mant", 1, 52),
                                   a.algorithm.split(","), a.jobs, not a.no_ship, a.ports))
        print(json.dumps(results[-1]), flush=True)
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0 if all(r.get("met", True) and not r.get("mismatches") for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
