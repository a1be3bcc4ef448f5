"""The sweep engine: false-hit and false-miss counts per format and algorithm.

:func:`run_sweep` streams a workload in chunks (so memory does not grow with n), computes
the exact reference once per chunk and reuses it for every format and algorithm, and
emulates each algorithm bit-exactly with the numpy estimator. Chunks are independent
(each is a run of whole workload shards, seeded by ``SeedSequence([seed, shard])``), so a
process pool over chunks (``jobs``) gives the same numbers as one process.

**Width skipping** (``skip=True``). For the widths of one exponent width and subnormal
mode, taken in increasing order, the engine evaluates :mod:`raabb.backends.bounds` at a
few of them (:func:`plan_bounds`): a vector decided by the bound at width M0 has that
decision at every width M >= M0, so from then on only the still-undecided vectors are
emulated. ``skip=False`` emulates every vector at every width; both give identical
counts (``tests/test_sweep.py``).

**Rows** (:class:`Row`, and the JSON schema ``raabb.sweep/1``): one per (format,
algorithm), in the order formats x algorithms were given.

=====================  ===============================================================
``algorithm``           the algorithm's name (``interval``, or ``file.py:function``)
``exp_bits``,           the format: E, M (FloPoCo's wE, wF) and ``ieee`` / ``ftz``
``frac_bits``,
``subnormals``
``n``                   vectors tested
``true_hits``,          the exact reference's hits and misses
``true_misses``
``false_hits``          exact miss, the format's test reports a hit
``false_misses``        exact hit, the format's test reports a miss
``false_hit_rate``      false_hits / true_misses (the paper's definition; null if no miss)
``false_hit_rate_lo``,  its 95 % Wilson score interval
``false_hit_rate_hi``
``false_miss_kinds``    for workloads with kinds (``hard``): false misses per sub-generator
``emulated``            vectors emulated bit-exactly for this row (the rest were decided
                        by the bound; = n with ``skip=False``)
``seconds``             CPU seconds spent deciding this row (bounds and emulation)
``tests_per_second``    n / seconds: the row's decision throughput (with ``skip=False``,
                        the emulator's own throughput)
``ops_<kind>``          primitive operations per test, by :mod:`raabb.backends.count`
                        kind (``ops_fp`` = converters + add/sub + multipliers)
``slice_luts``,         for E = 11 and the authors' design (``interval``,
``slice_registers``,    ``interval-as-printed``): the authors' RTL synthesis estimate at
``min_period_ns``       that wF (``raabb/data/``); null otherwise or where not measured
``ecp5_luts``,          raabb's own synthesis of this design at this format (Lattice ECP5,
``ecp5_ffs``,           yosys; ``raabb rtl cost``): LUT4s + 2 per carry cell, flip-flops,
``ecp5_dsps``,          MULT18X18D blocks, and nextpnr's fmax where placed. From the table
``ecp5_fmax_mhz``       that ships in ``raabb/data/rtl_cost_ecp5.json`` (narrow FloPoCo
                        ports, combinational); null where it has no record
=====================  ===============================================================

Timing fields (``seconds``, ``tests_per_second``) vary run to run; every other field is
a deterministic function of (formats, algorithms, workload, n, seed, semantics).
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import functools
import importlib.resources
import json
import math
import pathlib
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from raabb import __version__
from raabb import algorithms as algorithms_mod
from raabb import vectors as vectors_mod
from raabb.arith import Algorithm
from raabb.backends.count import KINDS as OP_KINDS
from raabb.backends.count import count_ops
from raabb.errors import Cancelled, ClusterError, InvalidParameter
from raabb.executors import Executor, InProcess, ProcessPool, Stop, WorkerLost
from raabb.formats import DEFAULT_SEMANTICS, Format, Semantics
from raabb.reference import exact_hits
from raabb.vectors import SHARD_SIZE, Vectors

SCHEMA = "raabb.sweep/1"
#: vectors per chunk (a multiple of the shard size, so no shard is generated twice)
DEFAULT_CHUNK = 8 * SHARD_SIZE
#: vectors per numpy call inside a chunk (operands stay in cache: about 2x faster than
#: whole chunks). 32768 measured 3-5 % faster than 16384 for the estimator at every M
#: (benchmarks/bench_estimator.py --chunk, same run, with the backend's allocator tuning)
BLOCK = 32768
#: false-miss vectors kept per row (the count is always exact)
FALSE_MISS_CAP = 1000
#: the largest n a sweep accepts (and how messages write it)
N_MAX = 10**11
N_MAX_TEXT = "1e11"
#: z for a 95 % two-sided interval
Z95 = 1.959963984540054
#: the algorithms the authors' RTL implements (the synthesis data describe them)
RTL_ALGORITHMS = ("interval", "interval-as-printed")
#: the device of the synthesis rows used (every width has one; wF = 52 also has a 7z010 row)
RTL_DEVICE = "7z020clg484-3"
RTL_FIELDS = ("slice_luts", "slice_registers", "min_period_ns")
#: raabb's own ECP5 synthesis (``raabb/data/rtl_cost_ecp5.json``), by row field: record field
ECP5_FIELDS = {"ecp5_luts": "luts", "ecp5_ffs": "ffs", "ecp5_dsps": "dsps",
               "ecp5_fmax_mhz": "fmax_mhz"}
ECP5_TABLE = "data/rtl_cost_ecp5.json"        # = raabb.hdl.cost.SHIPPED
OP_FIELDS = tuple(f"ops_{k}" for k in OP_KINDS) + ("ops_fp",)


def wilson(k: int, n: int, z: float = Z95) -> tuple[float | None, float | None]:
    """The Wilson score interval of a binomial proportion k/n (None, None if n = 0).

    >>> lo, hi = wilson(0, 1000)
    >>> lo, round(hi, 5)
    (0.0, 0.00383)
    """
    if n == 0:
        return None, None
    p = k / n
    den = 1 + z * z / n
    center = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # the bounds are exactly 0 at k = 0 and 1 at k = n (rounding would leave a few ulps)
    lo = 0.0 if k == 0 else max(0.0, center - half)
    hi = 1.0 if k == n else min(1.0, center + half)
    return lo, hi


@functools.cache
def synthesis() -> dict[int, dict[str, float | int | None]]:
    """The authors' RTL synthesis estimates by wF (E = 11), from ``raabb/data``."""
    text = importlib.resources.files("raabb").joinpath("data/raabb_fpl18_synthesis.csv").read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    out: dict[int, dict[str, float | int | None]] = {}
    for r in rows:
        if r["device"] != RTL_DEVICE:
            continue
        out[int(r["mantissa_bits_wF"])] = {
            "slice_luts": int(r["slice_luts"]) if r["slice_luts"] else None,
            "slice_registers": int(r["slice_registers"]) if r["slice_registers"] else None,
            "min_period_ns": float(r["min_period_ns"]) if r["min_period_ns"] else None,
        }
    return out


@functools.cache
def ecp5_records() -> tuple[dict[str, Any], ...]:
    """The ECP5 cost records that ship with raabb (``benchmarks/bench_rtl.py --table`` writes
    them; :func:`raabb.hdl.cost.shipped_costs` reads the same file). Read as plain JSON, so
    the sweep needs neither Amaranth nor yosys."""
    try:
        text = importlib.resources.files("raabb").joinpath(ECP5_TABLE).read_text()
    except FileNotFoundError:
        return ()
    return tuple(json.loads(text).get("records", []))


@functools.cache
def _ecp5_by_key() -> dict[tuple, dict[str, Any]]:
    return {(r["algorithm"], r["exp_bits"], r["frac_bits"], r["subnormals"]): r
            for r in ecp5_records()}


def rtl_costs(alg_name: str, fmt: Format) -> dict[str, Any]:
    """The RTL cost fields of a row: the authors' synthesis (None unless E = 11 and the
    authors' design) and raabb's ECP5 synthesis (None where the shipped table has no record
    of this design at this format)."""
    out: dict[str, Any] = dict.fromkeys(RTL_FIELDS)
    if fmt.exp_bits == 11 and alg_name in RTL_ALGORITHMS:
        out.update(synthesis().get(fmt.frac_bits) or {})
    rec = _ecp5_by_key().get((alg_name, fmt.exp_bits, fmt.frac_bits, fmt.subnormals), {})
    out.update({f: rec.get(k) for f, k in ECP5_FIELDS.items()})
    return out


def plan_bounds(widths: Sequence[int], *, min_remaining: int = 3) -> list[int]:
    """The widths (of one exponent width) at which the skipping bound is evaluated.

    Geometric: at the first width >= 2, then whenever the width has doubled since the
    last evaluation, and only while at least ``min_remaining`` widths are left to use it
    (the bound costs more than one emulation; it pays off over later widths).

    >>> plan_bounds(range(1, 53))
    [2, 4, 8, 16, 32]
    >>> plan_bounds([23])
    []
    """
    ws = sorted(set(widths))
    plan: list[int] = []
    for i, m in enumerate(ws):
        if m >= max(2, 2 * (plan[-1] if plan else 1)) and len(ws) - i >= min_remaining:
            plan.append(m)
    return plan


@dataclasses.dataclass
class Row:
    """One sweep row; see the module docstring for the fields."""

    algorithm: str
    exp_bits: int
    frac_bits: int
    subnormals: str
    n: int = 0
    true_hits: int = 0
    true_misses: int = 0
    false_hits: int = 0
    false_misses: int = 0
    false_miss_kinds: dict[str, int] = dataclasses.field(default_factory=dict)
    emulated: int = 0
    seconds: float = 0.0
    ops: dict[str, int] = dataclasses.field(default_factory=dict)
    rtl: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def fmt(self) -> Format:
        return Format(self.exp_bits, self.frac_bits, self.subnormals)

    @property
    def false_hit_rate(self) -> float | None:
        return self.false_hits / self.true_misses if self.true_misses else None

    def as_dict(self) -> dict[str, Any]:
        lo, hi = wilson(self.false_hits, self.true_misses)
        d = {"algorithm": self.algorithm, "exp_bits": self.exp_bits,
             "frac_bits": self.frac_bits, "subnormals": self.subnormals, "n": self.n,
             "true_hits": self.true_hits, "true_misses": self.true_misses,
             "false_hits": self.false_hits, "false_misses": self.false_misses,
             "false_hit_rate": self.false_hit_rate, "false_hit_rate_lo": lo,
             "false_hit_rate_hi": hi,
             "false_miss_kinds": dict(sorted(self.false_miss_kinds.items())),
             "emulated": self.emulated, "seconds": self.seconds,
             "tests_per_second": (self.n / self.seconds) if self.seconds > 0 else None}
        d.update({f"ops_{k}": self.ops.get(k) for k in OP_KINDS})
        d["ops_fp"] = (sum(self.ops[k] for k in ("convert", "add_sub", "mul"))
                       if self.ops else None)
        d.update({f: self.rtl.get(f) for f in (*RTL_FIELDS, *ECP5_FIELDS)})
        return d


#: the CSV columns (the JSON row fields, false_miss_kinds written as kind=count;...)
CSV_FIELDS = tuple(Row("", 11, 1, "ieee").as_dict())


@dataclasses.dataclass
class FalseMisses:
    """The first false-miss vectors of one row: stream indices and the vectors."""

    index: np.ndarray
    vectors: Vectors


@dataclasses.dataclass
class SweepResult:
    """A finished sweep: rows, and the kept false-miss vectors per row."""

    workload: str
    n: int
    seed: int
    semantics: Semantics
    skip: bool
    rows: list[Row]
    false_misses: list[FalseMisses]
    elapsed: float = 0.0
    #: stopped early (Ctrl-C, SIGTERM, cancelled): each row counts the first ``done``
    #: vectors of the stream only
    partial: bool = False
    done: int | None = None

    def as_dict(self) -> dict[str, Any]:
        """The stable JSON object (schema ``raabb.sweep/1``)."""
        return {"schema": SCHEMA, "raabb_version": __version__, "workload": self.workload,
                "n": self.n, "seed": self.seed, "semantics": self.semantics.as_dict(),
                "skip": self.skip, "elapsed_seconds": self.elapsed,
                "partial": self.partial,
                "n_done": self.n if self.done is None else self.done,
                "rows": [r.as_dict() for r in self.rows]}

    def total_false_misses(self) -> int:
        return sum(r.false_misses for r in self.rows)

    def save_false_misses(self, path: str | pathlib.Path) -> int:
        """Write the kept false-miss vectors to an ``.npz`` :func:`raabb.vectors.load`
        reads; extra arrays say where each came from: ``index`` (position in the
        workload's stream), ``row`` (into ``row_algorithm``, ``row_exp_bits``,
        ``row_frac_bits``, ``row_subnormals``) and, for ``hard``, ``kind``. Returns the
        number of vectors written."""
        parts = [fm.vectors for fm in self.false_misses]
        index = np.concatenate([fm.index for fm in self.false_misses] + [np.zeros(0, np.int64)])
        row = np.concatenate([np.full(len(fm.index), i, np.int32)
                              for i, fm in enumerate(self.false_misses)] + [np.zeros(0, np.int32)])
        extra: dict[str, np.ndarray] = {
            "index": index.astype(np.int64), "row": row,
            "row_algorithm": np.array([r.algorithm for r in self.rows], dtype=str),
            "row_exp_bits": np.array([r.exp_bits for r in self.rows], dtype=np.int32),
            "row_frac_bits": np.array([r.frac_bits for r in self.rows], dtype=np.int32),
            "row_subnormals": np.array([r.subnormals for r in self.rows], dtype=str),
            "workload": np.array(self.workload), "seed": np.array(self.seed, dtype=np.uint64),
        }
        kinds = vectors_mod.kinds_at(self.workload, index)
        if kinds is not None:
            extra["kind"] = kinds.astype(str)
        vectors_mod.save(path, Vectors.concat(parts), **extra)
        return len(index)


# --- the work of one chunk (runs in a worker process) -----------------------------------------
@dataclasses.dataclass(frozen=True)
class _Task:
    start: int
    stop: int
    workload: str
    seed: int
    algorithms: tuple[Any, ...]       # Algorithm objects, or portable Refs (see _portable)
    groups: tuple[tuple[int, str, tuple[int, ...]], ...]   # (E, subnormals, widths)
    sem: Semantics
    skip: bool
    cap: int
    #: run the chunk in an isolated process of the worker (plug-ins on a Dask worker)
    isolate: bool = False


def _portable(alg: Algorithm, *, source: bool = False) -> Any:
    """A picklable stand-in (a :data:`raabb.isolation.Ref`): the built-in's name, or the
    plug-in's file (``source``: its text, for workers on other machines); None: neither
    (an Algorithm made in this process from functions)."""
    if algorithms_mod.BUILTINS.get(alg.name) is alg:
        return ("builtin", alg.name)
    path, _, fn = alg.name.rpartition(":")
    if path.endswith(".py") and pathlib.Path(path).is_file() and fn.isidentifier():
        return _portable_ref(("file", alg.name), source=source)
    return None


def _portable_ref(ref: tuple, *, source: bool) -> tuple:
    """A Ref as a worker can load it: a file Ref becomes its source text with ``source``
    (the name and proof-cache key stay those of the file: load_plugin is load_source)."""
    if ref[0] == "file" and source:
        from raabb.errors import PluginError

        path, _, fn = ref[1].rpartition(":")
        try:
            text = pathlib.Path(path).read_text()
        except OSError as e:
            raise PluginError(f"cannot read plug-in file {path!r}: {e}") from None
        return ("source", text, fn, path)
    return ref


#: plug-ins loaded in this (worker) process, by their Ref: loaded once, not once a chunk
_LOADED: dict[tuple, Algorithm] = {}


def _resolve(spec: Any) -> Algorithm:
    if isinstance(spec, Algorithm):
        return spec
    from raabb.isolation import resolve

    if spec[0] == "plugin":                     # the Ref form of earlier versions
        spec = ("file", spec[1])
    if spec not in _LOADED:
        _LOADED[spec] = resolve(spec)           # a plug-in's failures are PluginFailed too
    return _LOADED[spec]


def _emulate(alg: Algorithm, fmt: Format, v: Vectors, sem: Semantics) -> np.ndarray:
    from raabb.run import decide
    return decide(alg, fmt, v, sem)


#: should_stop turned true inside a chunk (caught by run_sweep / check_stream)
_Stop = Stop


def _blocks(fn: Callable[[Vectors], Any], v: Vectors,
            should_stop: Callable[[], bool] | None = None) -> Any:
    """fn over v in blocks of :data:`BLOCK` vectors, results concatenated (numpy is
    fastest on operands that stay in cache); ``should_stop`` is polled before each block."""
    parts = []
    for s in range(0, len(v), BLOCK):
        if should_stop is not None and should_stop():
            raise _Stop()
        parts.append(fn(v[s:s + BLOCK]))
    if parts and isinstance(parts[0], tuple):
        return tuple(np.concatenate(p) for p in zip(*parts))
    return np.concatenate(parts) if parts else np.zeros(0, bool)


def _count_kinds(kinds: np.ndarray | None, idx: np.ndarray) -> dict[str, int]:
    if kinds is None or not len(idx):
        return {}
    names, counts = np.unique(kinds[idx].astype(str), return_counts=True)
    return {str(k): int(c) for k, c in zip(names, counts)}


def _run_task(task: _Task, should_stop: Callable[[], bool] | None = None
              ) -> dict[tuple[str, int, int, str], dict[str, Any]]:
    """Counts for every (group width, algorithm) on vectors start..stop-1; ``should_stop``
    (in-process runs) is polled before every block of every width (raises _Stop)."""
    from raabb.backends.bounds import decide_bounds

    v = vectors_mod.stream(task.workload, task.seed, task.start, task.stop)
    exact = _blocks(exact_hits, v, should_stop)
    kinds = vectors_mod.kinds(task.workload, task.start, task.stop)
    n = len(v)
    n_hits = int(exact.sum())
    out: dict[tuple[str, int, int, str], dict[str, Any]] = {}
    for spec in task.algorithms:
        alg = _resolve(spec)
        for e, sub, widths in task.groups:
            # the bound assumes one definition at every width; a design whose constants
            # are computed from M (a widening 1 + k 2^-M) is emulated at every width
            plan = (set(plan_bounds(widths)) if task.skip and alg.width_independent
                    else set())
            undecided = np.arange(n)      # and v_und = v[undecided], the vectors to emulate
            v_und = v
            # vectors decided by the bound keep their decision: their counts are fixed
            fixed_false_hits = 0
            fixed_fm = np.zeros(0, np.intp)
            for m in widths:
                fmt = Format(e, m, sub)
                t0 = time.process_time()
                if m in plan and len(undecided):
                    # decided here: the same decision at every width >= m (bounds.py)
                    d, h = _blocks(lambda w: decide_bounds(alg, fmt, w, task.sem), v_und,
                                   should_stop)
                    newly, h, ex = undecided[d], h[d], exact[undecided[d]]
                    fixed_false_hits += int(np.count_nonzero(h & ~ex))
                    fixed_fm = np.union1d(fixed_fm, newly[ex & ~h])
                    undecided = undecided[~d]
                    v_und = v_und[~d]
                hit = _blocks(lambda w: _emulate(alg, fmt, w, task.sem), v_und, should_stop)
                seconds = time.process_time() - t0
                ex = exact[undecided]
                fm_idx = np.union1d(fixed_fm, undecided[ex & ~hit])
                out[(alg.name, e, m, sub)] = {
                    "n": n, "true_hits": n_hits, "true_misses": n - n_hits,
                    "false_hits": fixed_false_hits + int(np.count_nonzero(hit & ~ex)),
                    "false_misses": len(fm_idx),
                    "false_miss_kinds": _count_kinds(kinds, fm_idx),
                    "emulated": len(undecided), "seconds": seconds,
                    "fm_index": fm_idx[:task.cap] + task.start,
                    "fm_vectors": v[fm_idx[:task.cap]],
                }
    return out


# --- the engine --------------------------------------------------------------------------------
def _check_n(n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= N_MAX:
        raise InvalidParameter("--n", f"an integer in 1..{N_MAX_TEXT}", n)
    return int(n)


def _chunk(task: _Task, should_stop: Callable[[], bool] | None = None
           ) -> dict[tuple[str, int, int, str], dict[str, Any]]:
    """One chunk, as an executor runs it: in an isolated process of the worker when the
    task says so (a plug-in on a Dask worker: its crash cannot take the worker down)."""
    if not task.isolate:
        return _run_task(task, should_stop)
    from raabb.isolation import ref_name, run

    plugins = [ref_name(a) for a in task.algorithms
               if not isinstance(a, Algorithm) and a[0] != "builtin"]
    return run(_chunk_target, (dataclasses.replace(task, isolate=False),),
               should_stop=should_stop, plugin=", ".join(plugins) or None,
               name="raabb-sweep-chunk")


def _chunk_target(task: _Task, *, should_stop: Callable[[], bool],
                  on_progress: Callable[..., None]) -> dict:
    try:
        return _run_task(task, should_stop)
    except _Stop:
        raise Cancelled("sweep chunk stopped") from None


def _row_info(item: tuple) -> dict[tuple[int, int, str], dict[str, Any]]:
    """The operation counts of one algorithm at each format (counting runs the algorithm
    on a counting backend: a plug-in's counts are taken where plug-ins may run)."""
    spec, fmts, sem = item
    alg = _resolve(spec)
    return {(f.exp_bits, f.frac_bits, f.subnormals): count_ops(alg, f, sem) for f in fmts}


def _row_info_task(item: tuple, should_stop: Callable[[], bool] | None = None) -> dict:
    spec = item[0]
    if isinstance(spec, Algorithm) or spec[0] == "builtin":
        return _row_info(item)
    from raabb.isolation import ref_name, run

    return run(_row_info_target, (item,), plugin=ref_name(spec), name="raabb-sweep-ops")


def _row_info_target(item: tuple, *, should_stop: Callable[[], bool],
                     on_progress: Callable[..., None]) -> dict:
    return _row_info(item)


def _alg_name(a: Any) -> str:
    if isinstance(a, Algorithm):
        return a.name
    from raabb.isolation import ref_name

    return ref_name(a)


def run_sweep(formats: Iterable[Format], algorithms: Iterable[Algorithm | str | tuple],
              workload: str, n: int, seed: int, sem: Semantics = DEFAULT_SEMANTICS, *,
              jobs: int = 1, executor: Executor | None = None,
              chunk: int | None = None, skip: bool = True,
              should_stop: Callable[[], bool] | None = None,
              on_progress: Callable[[int, int], None] | None = None,
              false_miss_cap: int = FALSE_MISS_CAP) -> SweepResult:
    """Sweep formats x algorithms over n vectors of a seeded workload.

    Args:
        formats: the formats (rows come out in this order, times ``algorithms``).
        algorithms: :class:`~raabb.arith.Algorithm` objects, names/plug-in specs, or
            :data:`raabb.isolation.Ref` tuples (a plug-in Ref is never loaded in this
            process when ``executor`` runs tasks elsewhere).
        workload: a name in :data:`raabb.vectors.WORKLOADS`.
        n: vectors, 1..:data:`N_MAX`. seed: the workload seed (0..2^64-1).
        sem: the hardware semantics.
        jobs: worker processes of a local pool (1: in this process), when no
            ``executor`` is given. The numbers do not depend on it.
        executor: where the chunks run (:mod:`raabb.executors`: this process, a local
            pool, a Dask cluster); the numbers do not depend on it either.
        chunk: vectors per unit of work; memory grows with it, not with n. None:
            :data:`DEFAULT_CHUNK`, or smaller (whole shards) so that every worker gets
            about two chunks.
        skip: use the width-skipping bound (identical numbers, less work).
        should_stop: polled between chunks; when it returns true the sweep raises
            :class:`~raabb.errors.Cancelled`.
        on_progress: called as ``on_progress(done, n)`` after each chunk.
        false_miss_cap: false-miss vectors kept per row.

    Raises:
        InvalidParameter: n, seed, jobs, chunk or workload out of range; no formats or
            algorithms.
        Cancelled: ``should_stop()`` returned true.
    """
    fmts = list(formats)
    algs: list[Any] = []
    for a in algorithms:
        if isinstance(a, tuple):            # a Ref: built-ins by name; plug-ins stay Refs
            a = algorithms_mod.BUILTINS[a[1]] if a[0] == "builtin" else a
        elif not isinstance(a, Algorithm):
            a = algorithms_mod.get(a)
        algs.append(a)
    if not fmts:
        raise InvalidParameter("formats", "at least one format", fmts)
    if not algs:
        raise InvalidParameter("--algorithm", "at least one algorithm", algs)
    names = [_alg_name(a) for a in algs]
    if len(set(names)) != len(names):
        raise InvalidParameter("--algorithm", "distinct algorithms", names)
    n = _check_n(n)
    seed = vectors_mod.check_seed(seed)
    vectors_mod.get_workload(workload)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= 1024:
        raise InvalidParameter("--jobs", "an integer in 1..1024", jobs)
    own = executor is None
    if executor is None:
        executor = ProcessPool(jobs) if jobs > 1 else InProcess()
    dask = executor.kind == "dask"
    specs: list[Any] = []
    if executor.remote:
        for a in algs:
            spec = _portable(a, source=dask) if isinstance(a, Algorithm) else \
                _portable_ref(a, source=dask)
            specs.append(spec)
        if any(s is None for s in specs):
            # an algorithm made from functions in this process cannot be sent to a worker
            executor, own, dask = InProcess(), True, False
    local_algs = [a if isinstance(a, Algorithm) else _resolve(a) for a in algs] \
        if not executor.remote else None
    workers = executor.workers
    if chunk is None:
        per_worker = -(-n // (2 * workers * SHARD_SIZE)) * SHARD_SIZE
        chunk = DEFAULT_CHUNK if workers == 1 else max(SHARD_SIZE, min(DEFAULT_CHUNK, per_worker))
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise InvalidParameter("chunk", "a positive integer", chunk)
    fmts = list(dict.fromkeys(fmts))
    groups_d: dict[tuple[int, str], set[int]] = collections.defaultdict(set)
    for f in fmts:
        groups_d[(f.exp_bits, f.subnormals)].add(f.frac_bits)
    groups = tuple((e, s, tuple(sorted(ms))) for (e, s), ms in groups_d.items())
    task_algs = tuple(specs) if executor.remote else tuple(local_algs)
    plugin_names = [nm for nm, a in zip(names, algs)
                    if not (isinstance(a, Algorithm) and algorithms_mod.BUILTINS.get(nm) is a)]
    isolate = dask and bool(plugin_names)
    tasks = [_Task(s, min(n, s + chunk), workload, seed, task_algs, groups, sem, skip,
                   false_miss_cap, isolate) for s in range(0, n, chunk)]

    # the rows' operation counts: here, unless a plug-in is only known as a Ref
    ops: dict[str, dict] = {}
    try:
        for nm, a, spec in zip(names, algs, task_algs):
            if isinstance(a, Algorithm):
                ops[nm] = {(f.exp_bits, f.frac_bits, f.subnormals): count_ops(a, f, sem)
                           for f in fmts}
            else:
                info: dict = {}
                executor.run(_row_info_task, [(spec, fmts, sem)],
                             lambda i, r, info=info: info.update(r), label="ops")
                ops[nm] = info
    except ClusterError:
        if own:
            executor.close()
        raise
    rows = {(nm, f.exp_bits, f.frac_bits, f.subnormals):
            Row(nm, f.exp_bits, f.frac_bits, f.subnormals,
                ops=ops[nm][(f.exp_bits, f.frac_bits, f.subnormals)], rtl=rtl_costs(nm, f))
            for f in fmts for nm in names}
    kept: dict[tuple, list[FalseMisses]] = {k: [] for k in rows}
    kept_n = dict.fromkeys(rows, 0)
    done = 0
    t_start = time.perf_counter()

    def merge(i: int, res: dict[str, Any]) -> None:
        nonlocal done
        for key, c in res.items():
            r = rows[key]
            for f in ("n", "true_hits", "true_misses", "false_hits", "false_misses", "emulated"):
                setattr(r, f, getattr(r, f) + c[f])
            r.seconds += c["seconds"]
            for k, cnt in c["false_miss_kinds"].items():
                r.false_miss_kinds[k] = r.false_miss_kinds.get(k, 0) + int(cnt)
            room = false_miss_cap - kept_n[key]
            if room > 0 and len(c["fm_index"]):
                kept[key].append(FalseMisses(c["fm_index"][:room], c["fm_vectors"][:room]))
                kept_n[key] += min(room, len(c["fm_index"]))
        done += next(iter(res.values()))["n"]
        if on_progress is not None:
            on_progress(done, n)

    def stop_requested() -> bool:
        return should_stop is not None and bool(should_stop())

    def result(partial: bool) -> SweepResult:
        ordered = [rows[(nm, f.exp_bits, f.frac_bits, f.subnormals)]
                   for f in fmts for nm in names]
        fms = []
        for a_row in ordered:
            key = (a_row.algorithm, a_row.exp_bits, a_row.frac_bits, a_row.subnormals)
            parts = kept[key]
            fms.append(FalseMisses(np.concatenate([p.index for p in parts]
                                                  + [np.zeros(0, np.int64)]),
                                   Vectors.concat([p.vectors for p in parts])))
        return SweepResult(workload, n, seed, sem, skip, ordered, fms,
                           elapsed=time.perf_counter() - t_start, partial=partial, done=done)

    try:
        # merged in task order: the kept false-miss vectors are the first ones of the stream
        executor.run(_chunk, tasks, merge, should_stop=stop_requested, ordered=True,
                     label="sweep-chunk")
    except _Stop:
        # the rows over the chunks finished so far (a prefix of the stream), marked partial
        raise Cancelled(f"sweep stopped after {done} of {n} vectors",
                        partial=result(True)) from None
    except KeyboardInterrupt as e:       # Ctrl-C, or SIGTERM in the CLI: the same rows
        e.partial = result(True)         # type: ignore[attr-defined]
        raise
    except (WorkerLost, ClusterError) as e:
        if plugin_names:
            from raabb.errors import PluginFailed

            raise PluginFailed(f"a sweep worker running plug-in {', '.join(plugin_names)} "
                               f"died without an answer ({e})") from None
        raise
    finally:
        if own:
            executor.close()
    return result(False)


@dataclasses.dataclass
class PickedVectors:
    """The vectors of some rows of a longer set, looked up by row index: what a streamed
    check keeps (its false misses, the rows asked for) to report them.

    ``len()`` is the length of the whole set; ``picked[i]`` is row i as a one-vector
    :class:`~raabb.vectors.Vectors` (KeyError for a row not kept); ``row_hex(i)`` as
    :meth:`Vectors.row_hex`.
    """

    n: int
    index: np.ndarray
    vectors: Vectors

    def __len__(self) -> int:
        return self.n

    def __contains__(self, i: int) -> bool:
        k = int(np.searchsorted(self.index, i))
        return k < len(self.index) and int(self.index[k]) == int(i)

    def __getitem__(self, i: int) -> Vectors:
        k = int(np.searchsorted(self.index, i))
        if k >= len(self.index) or int(self.index[k]) != int(i):
            raise KeyError(f"row {i} was not kept")
        return self.vectors[k]

    def row(self, i: int) -> dict:
        return self[i].row(0)

    def row_hex(self, i: int) -> dict:
        return self[i].row_hex(0)

    @classmethod
    def every(cls, v: Vectors) -> "PickedVectors":
        return cls(len(v), np.arange(len(v)), v)


@dataclasses.dataclass
class CheckResult:
    """``raabb check``: the counts of a sweep row and the per-vector decisions.

    ``picked`` holds the vectors of the false-miss rows (and of any rows the caller asked
    to keep); :func:`check_vectors` keeps every row.
    """

    row: Row
    exact: np.ndarray
    hit: np.ndarray
    picked: PickedVectors | None = None

    @property
    def false_miss_rows(self) -> np.ndarray:
        return np.flatnonzero(self.exact & ~self.hit)


def check_vectors(alg: Algorithm | str, fmt: Format, vectors: Vectors,
                  sem: Semantics = DEFAULT_SEMANTICS) -> CheckResult:
    """Every vector through ``alg`` at ``fmt`` (numpy emulation) and the exact reference."""
    res = check_stream(alg, fmt, [vectors], sem)
    res.picked = PickedVectors.every(vectors)
    return res


def check_stream(alg: Algorithm | str, fmt: Format, batches: Iterable[Vectors],
                 sem: Semantics = DEFAULT_SEMANTICS, *, rtl: np.ndarray | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 on_progress: Callable[[int, int], None] | None = None) -> CheckResult:
    """:func:`check_vectors` over batches of vectors, in order (memory: one batch, plus a
    byte per vector for the decisions and the kept rows' vectors).

    Args:
        batches: e.g. :func:`raabb.vectors.iter_load` or :func:`raabb.rtl.iter_vector_set`.
        rtl: an RTL simulation's decisions (a bool per row): the vectors of the rows where
            the model's decision differs, or the RTL falsely misses, are kept in ``picked``
            beside the model's false misses (rows past its end are not compared).
        should_stop: polled before each block: raises :class:`~raabb.errors.Cancelled`.
        on_progress: called as ``(done, 0)`` after each batch (the total is not known).
    """
    if not isinstance(alg, Algorithm):
        alg = algorithms_mod.get(alg)
    hits: list[np.ndarray] = []
    exacts: list[np.ndarray] = []
    kept_idx: list[np.ndarray] = []
    kept_vec: list[Vectors] = []
    seconds = 0.0
    n = 0
    try:
        for v in batches:
            t0 = time.process_time()
            hit = _blocks(lambda w: _emulate(alg, fmt, w, sem), v, should_stop)
            seconds += time.process_time() - t0
            exact = _blocks(exact_hits, v, should_stop)
            want = exact & ~hit
            if rtl is not None:
                part = np.asarray(rtl[n:n + len(v)], bool)
                m = len(part)
                want[:m] |= (part != hit[:m]) | (exact[:m] & ~part)
            idx = np.flatnonzero(want)
            if len(idx):
                kept_idx.append(idx + n)
                kept_vec.append(v[idx])
            hits.append(hit)
            exacts.append(exact)
            n += len(v)
            if on_progress is not None:
                on_progress(n, 0)
    except _Stop:
        raise Cancelled(f"check stopped after {n} vectors") from None
    hit = np.concatenate(hits) if hits else np.zeros(0, bool)
    exact = np.concatenate(exacts) if exacts else np.zeros(0, bool)
    n_hits = int(exact.sum())
    row = Row(alg.name, fmt.exp_bits, fmt.frac_bits, fmt.subnormals, n=n, true_hits=n_hits,
              true_misses=n - n_hits, false_hits=int(np.count_nonzero(hit & ~exact)),
              false_misses=int(np.count_nonzero(exact & ~hit)), emulated=n, seconds=seconds,
              ops=count_ops(alg, fmt, sem), rtl=rtl_costs(alg.name, fmt))
    picked = PickedVectors(n, np.concatenate(kept_idx) if kept_idx else np.zeros(0, np.int64),
                           Vectors.concat(kept_vec))
    return CheckResult(row, exact, hit, picked)


__all__ = ["CSV_FIELDS", "CheckResult", "DEFAULT_CHUNK", "FalseMisses", "PickedVectors", "Row",
           "SCHEMA", "SweepResult", "check_stream", "check_vectors", "plan_bounds", "run_sweep",
           "rtl_costs", "synthesis", "wilson"]
