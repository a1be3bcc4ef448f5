"""The sweep engine (raabb/sweep.py) and the operation counter (raabb/backends/count.py)."""

from __future__ import annotations

import math
import pathlib

import numpy as np

import pytest

from raabb import algorithms
from raabb import sweep as S
from raabb import vectors as V
from raabb.backends.count import KINDS, count_ops
from raabb.errors import Cancelled, InvalidParameter
from raabb.formats import Format, Semantics
from raabb.run import decide_scalar

TIMING = ("seconds", "tests_per_second", "emulated")


def _rows(res: S.SweepResult) -> list[dict]:
    """The rows without the fields that vary run to run (or with skipping)."""
    return [{k: v for k, v in r.as_dict().items() if k not in TIMING} for r in res.rows]


# --- operation counts ----------------------------------------------------------------------------
def test_interval_uses_the_papers_operators():
    """interval: 18 converters, 6 subtractors, 18 multipliers per test, as the RTL."""
    c = count_ops(algorithms.get("interval"), Format(11, 23))
    assert (c["convert"], c["add_sub"], c["mul"]) == (18, 6, 18)
    assert set(c) == set(KINDS)


def test_naive_and_every_builtin_are_counted():
    """naive: 12 converters, 6 subtractors, 6 multipliers; every built-in has counts."""
    c = count_ops(algorithms.get("naive"), Format(8, 7))
    assert (c["convert"], c["add_sub"], c["mul"]) == (12, 6, 6)
    for alg in algorithms.BUILTINS.values():
        c = count_ops(alg, Format(5, 3))
        assert c["convert"] >= 12 and c["compare"] > 0 and c["select"] > 0


# --- correctness of the numbers ----------------------------------------------------------------
FORMATS_NO_FM = ([Format(11, m) for m in (1, 2, 5, 10, 23, 52)]
                 + [Format(8, m) for m in (1, 7, 23)] + [Format(5, m) for m in (1, 3, 10)])


@pytest.mark.parametrize("workload", ["uniform", "raabb"])
def test_interval_has_no_false_miss_on_uniform_and_raabb(workload):
    """interval (and robust) never falsely misses on uniform and raabb, M = 1 included."""
    res = S.run_sweep(FORMATS_NO_FM, ["interval", "robust"], workload, 20000, 0)
    assert all(r.false_misses == 0 for r in res.rows)
    assert all(r.false_hits > 0 for r in res.rows if r.frac_bits <= 5)


def test_naive_falsely_misses_at_small_widths():
    """naive has false misses at M = 1..4 on uniform; the kept vectors replay as misses."""
    res = S.run_sweep([Format(11, m) for m in (1, 2, 3, 4)], ["naive"], "uniform", 20000, 0)
    assert all(r.false_misses > 0 for r in res.rows)
    fm = res.false_misses[0]
    alg = algorithms.get("naive")
    for i in range(min(5, len(fm.index))):
        assert decide_scalar(alg, Format(11, 1), fm.vectors, i)[0] is False
        assert V.stream("uniform", 0, int(fm.index[i]), int(fm.index[i]) + 1).equals(fm.vectors[i])


def test_counts_add_up_and_match_check():
    """Each row's counts partition n, and check_vectors gives the same counts."""
    fmt = Format(8, 3)
    res = S.run_sweep([fmt], ["interval", "naive"], "uniform", 5000, 2)
    v = V.generate("uniform", 5000, 2)
    for r in res.rows:
        assert r.true_hits + r.true_misses == r.n == 5000
        assert r.false_hits <= r.true_misses and r.false_misses <= r.true_hits
        c = S.check_vectors(r.algorithm, fmt, v).row
        assert (c.true_hits, c.false_hits, c.false_misses) == (r.true_hits, r.false_hits,
                                                              r.false_misses)


# --- skipping, chunks and jobs do not change the numbers ---------------------------------------
@pytest.mark.parametrize("workload,emulated", [("uniform", 0.3), ("hard", 0.7)])
def test_skipping_gives_identical_tables(workload, emulated):
    """--no-skip and width skipping give the same rows and the same false-miss vectors."""
    fmts = ([Format(11, m) for m in list(range(1, 13)) + [23, 52]]
            + [Format(5, m) for m in (2, 4, 8, 16)])
    sem = Semantics(nan_minmax="propagate")
    a = S.run_sweep(fmts, ["interval", "naive"], workload, 15000, 4, sem, skip=True)
    b = S.run_sweep(fmts, ["interval", "naive"], workload, 15000, 4, sem, skip=False)
    assert _rows(a) == _rows(b)
    assert sum(r.emulated for r in a.rows) < emulated * sum(r.emulated for r in b.rows)
    for x, y in zip(a.false_misses, b.false_misses):
        assert np.array_equal(x.index, y.index) and x.vectors.equals(y.vectors)


def test_jobs_and_chunks_give_identical_results():
    """--jobs 1 and --jobs 2, and any chunk size, give identical rows and false misses."""
    fmts = [Format(11, m) for m in (1, 2, 3, 8)]
    base = S.run_sweep(fmts, ["naive", "interval"], "hard", 30000, 9, jobs=1)
    for kw in ({"jobs": 2, "chunk": 7000}, {"jobs": 1, "chunk": 4096}):
        other = S.run_sweep(fmts, ["naive", "interval"], "hard", 30000, 9, **kw)
        assert _rows(other) == _rows(base)
        for x, y in zip(base.false_misses, other.false_misses):
            assert np.array_equal(x.index, y.index) and x.vectors.equals(y.vectors)


def test_false_miss_vectors_are_capped_but_counted():
    """At most false_miss_cap vectors are kept per row; the count stays exact."""
    res = S.run_sweep([Format(11, 1)], ["naive"], "hard", 13000, 0, false_miss_cap=10, chunk=5000)
    assert res.rows[0].false_misses > 10 and len(res.false_misses[0].index) == 10
    assert np.all(np.diff(res.false_misses[0].index) > 0)


def test_progress_and_cancellation():
    """on_progress sees done grow to n; should_stop raises Cancelled carrying the rows
    over the chunks finished so far, marked partial."""
    seen = []
    S.run_sweep([Format(8, 4)], ["interval"], "uniform", 10000, 0, chunk=3000,
                on_progress=lambda d, t: seen.append((d, t)))
    assert seen == [(3000, 10000), (6000, 10000), (9000, 10000), (10000, 10000)]
    done = []
    with pytest.raises(Cancelled, match="stopped after 6000 of 10000") as e:
        S.run_sweep([Format(8, 4)], ["interval"], "uniform", 10000, 0, chunk=3000,
                    on_progress=lambda d, t: done.append(d), should_stop=lambda: 6000 in done)
    part = e.value.partial
    assert part.partial and part.done == 6000 and part.rows[0].n == 6000
    full = S.run_sweep([Format(8, 4)], ["interval"], "uniform", 6000, 0, chunk=3000)
    assert part.rows[0].false_hits == full.rows[0].false_hits
    doc = part.as_dict()
    assert doc["partial"] is True and doc["n_done"] == 6000 and doc["n"] == 10000


def test_stop_inside_a_chunk_is_prompt():
    """should_stop is polled inside a chunk (before each block), not only between chunks."""
    calls = []

    def stop() -> bool:
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(Cancelled, match="stopped after 0 of") as e:
        S.run_sweep([Format(8, 4), Format(8, 5)], ["interval"], "uniform", 200_000, 0,
                    should_stop=stop)
    assert e.value.partial.rows[0].n == 0


# --- output -------------------------------------------------------------------------------
REQUIRED = ("algorithm", "exp_bits", "frac_bits", "subnormals", "n", "true_hits", "true_misses",
            "false_hits", "false_misses", "false_hit_rate", "false_hit_rate_lo",
            "false_hit_rate_hi", "tests_per_second", "ops_add_sub", "ops_mul", "ops_compare",
            "slice_luts", "slice_registers", "min_period_ns", "ecp5_luts", "ecp5_ffs",
            "ecp5_dsps", "ecp5_fmax_mhz")


def test_json_object_has_the_documented_fields():
    """The sweep object carries the schema name, the run's parameters and every row field."""
    res = S.run_sweep([Format(11, 10), Format(5, 10)], ["interval", "naive"], "uniform", 3000, 7,
                      Semantics(nan_minmax="ternary"))
    doc = res.as_dict()
    assert doc["schema"] == "raabb.sweep/1" and doc["workload"] == "uniform"
    assert doc["n"] == 3000 and doc["seed"] == 7 and doc["semantics"]["nan_minmax"] == "ternary"
    assert [(r["algorithm"], r["exp_bits"]) for r in doc["rows"]] == [
        ("interval", 11), ("naive", 11), ("interval", 5), ("naive", 5)]
    for r in doc["rows"]:
        assert set(REQUIRED) <= set(r) and tuple(r) == S.CSV_FIELDS
        lo, hi = r["false_hit_rate_lo"], r["false_hit_rate_hi"]
        assert lo <= r["false_hit_rate"] <= hi
    assert doc["rows"][0]["slice_luts"] == 12016 and doc["rows"][0]["min_period_ns"] == 3.058
    assert doc["rows"][1]["slice_luts"] is None and doc["rows"][2]["slice_luts"] is None


def test_rtl_data_join():
    """E = 11 rows of the authors' design get the 7z020 synthesis numbers; others none."""
    assert S.rtl_costs("interval", Format(11, 52))["slice_luts"] == 46162
    assert {k: S.rtl_costs("interval", Format(11, 1))[k] for k in S.RTL_FIELDS} == {
        "slice_luts": 4764, "slice_registers": 3309,
        "min_period_ns": 2.931}
    assert S.rtl_costs("interval", Format(11, 30))["slice_luts"] is None     # not synthesised
    assert S.rtl_costs("naive", Format(11, 10))["slice_luts"] is None
    assert S.rtl_costs("interval", Format(8, 10))["slice_luts"] is None


def test_ecp5_join():
    """Rows get raabb's own ECP5 synthesis wherever the shipped table has the design at the
    format (every design, not only the authors'), and null where it has none."""
    import json

    recs = json.loads((pathlib.Path(S.__file__).parent / S.ECP5_TABLE).read_text())["records"]
    assert recs, "the shipped ECP5 table is empty"
    for r in recs:
        got = S.rtl_costs(r["algorithm"], Format(r["exp_bits"], r["frac_bits"], r["subnormals"]))
        assert got["ecp5_luts"] == r["luts"] > 0 and got["ecp5_dsps"] == r["dsps"]
        assert got["ecp5_ffs"] == r["ffs"]
    assert S.rtl_costs("interval", Format(8, 10))["ecp5_luts"] is None     # E = 8: not built
    res = S.run_sweep([Format(11, 1)], ["naive"], "uniform", 500, 1)
    row = res.rows[0].as_dict()
    want = next(r for r in recs if (r["algorithm"], r["frac_bits"]) == ("naive", 1))
    assert row["ecp5_luts"] == want["luts"] and row["slice_luts"] is None


def test_wilson_interval():
    """The Wilson interval: known values, k = 0, and no interval without trials."""
    lo, hi = S.wilson(10, 100)
    assert math.isclose(lo, 0.05523, abs_tol=1e-5) and math.isclose(hi, 0.17437, abs_tol=1e-5)
    assert S.wilson(0, 50)[0] == 0.0 and S.wilson(50, 50)[1] == 1.0
    assert S.wilson(0, 0) == (None, None)


def test_saved_false_misses_replay(tmp_path):
    """save_false_misses writes a vector file load() reads, with index, row and kind arrays."""
    res = S.run_sweep([Format(11, 1), Format(11, 2)], ["naive"], "hard", 13000, 1)
    path = tmp_path / "fm.npz"
    k = res.save_false_misses(path)
    v = V.load(path)
    with np.load(path) as f:
        z = dict(f)
    assert k == len(v) == sum(len(f.index) for f in res.false_misses) > 0
    assert list(z["row_frac_bits"]) == [1, 2] and set(z["row"]) == {0, 1}
    assert set(z["kind"]) <= set(V.HARD_KINDS)
    assert V.stream("hard", 1, int(z["index"][0]), int(z["index"][0]) + 1).equals(v[0])


def test_bad_parameters():
    """n, jobs, chunk, empty or duplicate lists and unknown names are clear errors."""
    f = [Format(8, 4)]
    for kw, match in (({"n": 0}, "--n"), ({"n": 10**12}, "--n"), ({"jobs": 0}, "--jobs"),
                      ({"chunk": 0}, "chunk")):
        args = {"n": 10, **kw}
        n = args.pop("n")
        with pytest.raises(InvalidParameter, match=match):
            S.run_sweep(f, ["interval"], "uniform", n, 0, **args)
    with pytest.raises(InvalidParameter, match="--algorithm"):
        S.run_sweep(f, ["interval", "interval"], "uniform", 10, 0)
    with pytest.raises(InvalidParameter, match="--algorithm"):
        S.run_sweep(f, ["nope"], "uniform", 10, 0)
    with pytest.raises(InvalidParameter, match="formats"):
        S.run_sweep([], ["interval"], "uniform", 10, 0)
    with pytest.raises(InvalidParameter, match="--workload"):
        S.run_sweep(f, ["interval"], "nope", 10, 0)


def test_plan_bounds():
    """The bound is evaluated at doubling widths, and not when too few widths remain."""
    assert S.plan_bounds(range(1, 53)) == [2, 4, 8, 16, 32]
    assert S.plan_bounds([4, 10, 23]) == [4]
    assert S.plan_bounds([1, 2]) == []


# --- hard: every false miss of interval is explained by special values ---------------------
def _events(alg, fmt: Format, sem: Semantics, v: V.Vectors, i: int) -> set[str]:
    """Special-value events in the gmpy2 trace of vector i: a NaN result, or (FTZ) a
    rounding that flushed a non-zero exact value to zero."""
    hit, trace = decide_scalar(alg, fmt, v, i, sem, trace=True)
    assert hit is False
    events = set()
    for op, text in trace:
        if op == "--":  # an axis/combine marker, not an operation
            continue
        args, _, out = text.rpartition(" -> ")
        res = float(out.split()[0])
        ins = [float(a.split()[0]) for a in args.split(", ")]
        if math.isnan(res):
            events.add("nan")
        if fmt.ftz and res == 0 and all(math.isfinite(x) for x in ins):
            if (op.startswith("convert") and ins[0] != 0
                    or op.startswith("sub") and ins[0] != ins[1]
                    or op.startswith("mul") and ins[0] != 0 and ins[1] != 0):
                events.add("flush")
    return events


HARD_SEMANTICS = [
    ("ieee", Semantics(nan_minmax="propagate")),
    ("ieee", Semantics(nan_minmax="ternary")),
    ("ftz", Semantics()),
    ("ftz", Semantics(ftz_ops="directed")),
]


@pytest.mark.parametrize("sub,sem", HARD_SEMANTICS, ids=lambda x: str(x))
def test_interval_false_misses_on_hard_are_special_values(sub, sem):
    """On hard vectors, each false miss of interval comes with a NaN t-value or a flush to
    zero; with IEEE subnormals and NaN-ignoring min/max there is none at all."""
    fmts = [Format(e, m, sub) for e, m in ((5, 2), (8, 4), (11, 1), (11, 23))]
    alg = algorithms.get("interval")
    res = S.run_sweep(fmts, [alg], "hard", 26000, 0, sem, false_miss_cap=60)
    for row, fm in zip(res.rows, res.false_misses):
        for i in range(len(fm.index)):
            ev = _events(alg, row.fmt, sem, fm.vectors, i)
            assert ev & {"nan", "flush"}, (row.fmt, sem, fm.vectors.row_hex(i))
    clean = S.run_sweep(fmts, [alg, "robust"], "hard", 26000, 0, Semantics())
    assert all(r.false_misses == 0 for r in clean.rows if r.subnormals == "ieee"
               or r.algorithm == "robust")


def test_plugin_algorithm_runs_in_worker_processes(tmp_path):
    """A plug-in file:function sweeps the same with --jobs 2 as in-process, and as the
    built-in it copies."""
    path = tmp_path / "myslab.py"
    path.write_text("from raabb.algorithms.naive import naive_axis\n\n"
                    "def my_axis(ar, a):\n    \"\"\"naive, as a user's file\"\"\"\n"
                    "    return naive_axis(ar, a)\n")
    spec = f"{path}:my_axis"
    fmts = [Format(8, m) for m in (1, 3)]
    one = S.run_sweep(fmts, [spec], "uniform", 12000, 3, chunk=5000)
    two = S.run_sweep(fmts, [spec], "uniform", 12000, 3, chunk=5000, jobs=2)
    ref = S.run_sweep(fmts, ["naive"], "uniform", 12000, 3)
    assert _rows(one) == _rows(two)
    strip = [{k: v for k, v in r.items() if not k.startswith("ops_") and k != "algorithm"}
             for r in _rows(one)]
    assert strip == [{k: v for k, v in r.items() if not k.startswith("ops_") and k != "algorithm"}
                     for r in _rows(ref)]
