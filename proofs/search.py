"""Turning abstract witnesses into concrete, replayed counterexamples.

A satisfiable lemma query gives an *abstract* witness: real inputs for which the rounding
model allows a violation. It may not be realisable by the actual format. This module
looks for a concrete input vector that the gmpy2 model at the format decides MISS while
the exact reference says HIT, starting from the witnesses and falling back to structured
random search:

1. **Completion** of a per-axis witness. Snap the witness's inputs to nearby values of
   the input format and of the target format, evaluate that axis concretely, and pair it
   with *clean* axes (origin 0, inverse direction 1, box ends on the format's grid, so
   the algorithm computes them exactly) that expose its defect: a miss flag, a NaN, a
   t_far <= 0 need only parallel axes with the origin inside; a t_near above the exact
   one needs an axis leaving the box at a grid point g between them; a t_far below the
   exact one needs an axis entering at such a g.
2. **Realisation** of a combine witness: re-solve the combine query with t-values equal to
   the exact ones and drawn from a few small integers and infinities, then build each
   axis as a clean axis (a parallel axis with the origin inside for the infinities).
3. **Structured search**: near-touching rays (two axes whose exact entry and exit
   parameters differ by a relative 2^-45, the configuration where rounding to nearest
   loses a hit), plus the ``hard`` workload, rounded into the input format.

Every candidate is checked by the numpy estimator and the exact reference in bulk; the
one reported is then replayed one more time through the gmpy2 model and a plain
``Fraction`` reference (:func:`replay`): a candidate that fails replay is never reported.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import struct
import sys
import time
from collections.abc import Callable
from fractions import Fraction
from typing import Any

import numpy as np

from raabb.arith import Algorithm, AxisInput
from raabb.formats import FLOAT64, Format, Semantics
from raabb.reference import FractionField, exact_axis, exact_hit_scalar
from raabb.vectors import Vectors

PARALLEL_INSIDE = dict(origin=0.0, inv_dir=1.0, lo=-1.0, hi=1.0, parallel=True)


@dataclasses.dataclass
class AxisWitness:
    """An abstract per-axis witness: the lemma it breaks and real input values."""

    goal: str
    case: str
    origin: Fraction
    inv_dir: Fraction
    lo: Fraction
    hi: Fraction
    parallel: bool


@dataclasses.dataclass
class Found:
    """A concrete false miss and how it was found."""

    vectors: Vectors   # one row
    found_by: str


# --- rounding helpers (exact, via the gmpy2 model) ---------------------------------------
def _rounder(fmt: Format):
    from raabb.arith import Round
    from raabb.backends.mpfr import MIn, MpfrArith

    ar = MpfrArith(fmt)

    def rnd(x: float, r: Round) -> float:
        return float(ar.convert(MIn(x), rnd=r).v)

    return rnd, Round


def _neighbours(x: Fraction, fmt: Format, inputs: Format) -> list[float]:
    """Input-format values near x: its roundings to the input format and to fmt."""
    if abs(x) > Fraction(inputs.max_finite):
        x = Fraction(inputs.max_finite) * (1 if x > 0 else -1)
    f = float(x)
    rin, R = _rounder(inputs)
    rfm, _ = _rounder(fmt)
    out = {rin(f, R.NEAREST), rin(f, R.DOWN), rin(f, R.UP)}
    for r in (R.NEAREST, R.DOWN, R.UP):
        v = rfm(f, r)
        if math.isfinite(v) and rin(v, R.NEAREST) == v:
            out.add(v)
    if x == 0:
        out |= {0.0, -0.0}
    return _distinct(v for v in out if math.isfinite(v))


def _float(x: Fraction) -> float:
    """x as a binary64, +-inf beyond its range (float() raises there)."""
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def _omega(fmt: Format) -> float:
    """The format's Omega as a binary64 input value: DBL_MAX where Omega exceeds binary64
    (FloPoCo's E = 11 range reaches (2 - 2^-M) 2^1024)."""
    return float(min(fmt.max_finite, Fraction(sys.float_info.max)))


def _distinct(values) -> list[float]:
    """Sorted values, one per bit pattern: -0.0 and +0.0 are both kept (a set of floats
    would merge them, and a false miss that needs -0 would never be built)."""
    by_bits = {struct.pack("<d", v): v for v in values}
    return sorted(by_bits.values(), key=lambda v: (v, math.copysign(1.0, v)))


def special_values(fmt: Format, inputs: Format) -> list[float]:
    """Input values where formats misbehave: both zeros, the least subnormals and normals
    of the format and of the input format, the neighbours of Omega (a difference of two of
    them overflows, or saturates in a design that clamps), the round-to-nearest overflow
    threshold, the largest input values, and a few plain values."""
    rin, R = _rounder(inputs)
    om = _omega(fmt)
    vals = [0.0, 1.0, 2.0, 0.5, 3.0, float(fmt.min_subnormal), 2 * float(fmt.min_subnormal),
            float(fmt.min_normal), float(inputs.min_positive), float(inputs.max_finite), om,
            om / 2, _float(fmt.rne_overflow_threshold)]
    near = [math.nextafter(om, math.inf), math.nextafter(om, 0.0),
            math.nextafter(float(fmt.min_normal), 0.0)]
    out = []
    for v in vals + near:
        if not math.isfinite(v) or v == 0:
            continue
        w = rin(v, R.NEAREST)
        if math.isfinite(w) and w != 0:
            out += [w, -w]
    return _distinct([0.0, -0.0, *out])


def special_vectors(rng: np.random.Generator, fmt: Format, inputs: Format, n: int) -> Vectors:
    """Vectors whose every coordinate is drawn from :func:`special_values` (a third of the
    axes parallel, their inverse direction sometimes +-inf), boxes sorted per axis."""
    vals = np.array(special_values(fmt, inputs))
    pick = lambda: vals[rng.integers(0, len(vals), (n, 3))]  # noqa: E731
    o, inv, a, b = pick(), pick(), pick(), pick()
    # keep -0 where a box end is it: np.minimum keeps the first operand of equal values
    lo, hi = np.where(a <= b, a, b), np.where(a <= b, b, a)
    par = rng.random((n, 3)) < 0.3
    inv = np.where(par & (rng.random((n, 3)) < 0.3), np.copysign(np.inf, inv), inv)
    inv = np.where(~par & (inv == 0), 1.0, inv)
    return Vectors(o, inv, lo, hi, par)


def _grid_between(lo: Fraction | None, hi: float, fmt: Format, *, include_hi: bool) -> list[float]:
    """Up to a few values g of fmt with lo <= g < hi (or <= hi), g > 0."""
    rfm, R = _rounder(fmt)
    out = []
    start = max(Fraction(lo) if lo is not None else Fraction(0), Fraction(fmt.min_positive))
    g = rfm(float(start), R.UP)
    if Fraction(g) < start:  # float(start) rounded below start
        g = float(np.nextafter(g, math.inf))
        g = rfm(g, R.UP)
    for _ in range(3):
        if not math.isfinite(g) or g <= 0:
            break
        if g < hi or (include_hi and g == hi):
            out.append(g)
        g = rfm(float(np.nextafter(g, math.inf)), R.UP)
    top = rfm(float(np.nextafter(hi, -math.inf)) if not include_hi else hi, R.DOWN)
    if math.isfinite(top) and top > 0 and (lo is None or Fraction(top) >= Fraction(lo)) \
            and (top < hi or (include_hi and top == hi)):
        out.append(top)
    return sorted(set(out))


# --- concrete evaluation ---------------------------------------------------------------
def _axis_scalar(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, ax: dict):
    from raabb.backends.mpfr import MpfrArith

    ar = MpfrArith(fmt, sem, inputs)
    s = alg.axis_slab(ar, AxisInput(ar.input(ax["origin"]), ar.input(ax["inv_dir"]),
                               ar.input(ax["lo"]), ar.input(ax["hi"]), ar.flag(ax["parallel"])))
    return float(s.t_near.v), float(s.t_far.v), s.miss.b


def _vec(axes3: list[dict]) -> dict:
    return {"origin": [a["origin"] for a in axes3], "inv_dir": [a["inv_dir"] for a in axes3],
            "box_min": [a["lo"] for a in axes3], "box_max": [a["hi"] for a in axes3],
            "parallel": [a["parallel"] for a in axes3]}


def false_miss_rows(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
                    vectors: Vectors) -> np.ndarray:
    """Indices of the rows that are exact HITs the algorithm misses (numpy + reference)."""
    from raabb.reference import exact_hits
    from raabb.run import decide

    if len(vectors) == 0:
        return np.zeros(0, dtype=np.int64)
    exact = exact_hits(vectors)
    hit = decide(alg, fmt, vectors, sem, inputs=inputs)
    return np.flatnonzero(exact & ~hit)


def replay(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, vectors: Vectors,
           i: int = 0) -> tuple[bool, bool, list]:
    """Replay row i through the gmpy2 model and a plain Fraction reference.

    Returns (exact_hit, model_hit, trace).
    """
    from raabb.run import decide_scalar

    r = vectors.row(i)
    exact = exact_hit_scalar(r["origin"], r["inv_dir"], r["box_min"], r["box_max"], r["parallel"])
    hit, trace = decide_scalar(alg, fmt, vectors, i, sem, inputs=inputs, trace=True)
    return exact, hit, trace


def valid_inputs(vectors: Vectors, inputs: Format) -> np.ndarray:
    """Rows whose every value is a finite value of the input format (and well formed), but
    for a parallel axis's inverse direction, which may also be +-inf."""
    ok = np.ones(len(vectors), dtype=bool)
    for f in ("origin", "inv_dir", "box_min", "box_max"):
        a = getattr(vectors, f)
        fine = np.isfinite(a)
        if f == "inv_dir":
            fine |= np.isinf(a) & vectors.parallel
        ok &= fine.all(axis=1)
    ok &= (vectors.box_min <= vectors.box_max).all(axis=1)
    ok &= ((vectors.inv_dir != 0) | vectors.parallel).all(axis=1)
    if inputs != FLOAT64:
        for f in ("origin", "inv_dir", "box_min", "box_max"):
            a = getattr(vectors, f)
            with np.errstate(invalid="ignore"):
                ok &= (_round_array(np.where(np.isfinite(a), a, 0.0), inputs) == a).all(axis=1)
    return ok


# --- candidate builders ---------------------------------------------------------------------
def completions(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
                w: AxisWitness, limit: int = 400) -> list[dict]:
    """Three-axis candidate vectors built around a per-axis witness."""
    fd = FractionField()
    cand_axes = []
    pools = [_neighbours(v, fmt, inputs) for v in (w.origin, w.inv_dir, w.lo, w.hi)]
    if w.parallel:   # the theorem lets a parallel axis's inverse direction be 1/(+-0) too
        pools[1] += [math.inf, -math.inf]
    for o, inv, lo, hi in itertools.islice(itertools.product(*pools), 256):
        if lo > hi or (not w.parallel and inv == 0):
            continue
        cand_axes.append(dict(origin=o, inv_dir=inv, lo=lo, hi=hi, parallel=w.parallel))
    out: list[dict] = []
    for ax in cand_axes:
        inv_q = Fraction(ax["inv_dir"]) if math.isfinite(ax["inv_dir"]) else Fraction(0)
        en, ef, alive = exact_axis(fd, Fraction(ax["origin"]), inv_q,     # (unused if parallel)
                                   Fraction(ax["lo"]), Fraction(ax["hi"]), ax["parallel"])
        if not alive:
            continue
        tn, tf, miss = _axis_scalar(alg, fmt, sem, inputs, ax)
        par = ax["parallel"]
        if miss or math.isnan(tn) or math.isnan(tf) or tf <= 0 or tn == math.inf or tf == -math.inf:
            out.append(_vec([ax, PARALLEL_INSIDE, PARALLEL_INSIDE]))
            continue
        if math.isfinite(tn) and tn > 0 and (par or Fraction(tn) > en):
            for g in _grid_between(None if par else en, tn, fmt, include_hi=False):
                out.append(_vec([ax, dict(origin=0.0, inv_dir=1.0, lo=0.0, hi=g, parallel=False),
                                 PARALLEL_INSIDE]))
        if math.isfinite(tf) and (par or Fraction(tf) < ef):
            top = _omega(fmt) if par else min(_float(ef), _omega(fmt))
            for g in _grid_between(Fraction(tf), top, fmt, include_hi=True):
                if g <= tf:
                    continue
                for big in (2 * g, _omega(fmt)):
                    out.append(_vec([ax, dict(origin=0.0, inv_dir=1.0, lo=g, hi=big,
                                              parallel=False), PARALLEL_INSIDE]))
        if len(out) >= limit:
            break
    return out


def near_touching(rng: np.random.Generator, n: int) -> Vectors:
    """Rays that enter one slab where they leave another, up to a relative 2^-45.

    Axis 0 is entered at T (exactly, up to binary64 rounding of the box end), axis 1 is
    left at T(1 + 2^-45): an exact HIT, by a margin far below any reduced format's ulp.
    """
    T = np.exp2(rng.uniform(-20, 20, n))
    inv0 = np.exp2(rng.uniform(-30, 30, n)) * rng.choice([-1.0, 1.0], n)
    inv1 = np.exp2(rng.uniform(-30, 30, n)) * rng.choice([-1.0, 1.0], n)
    o = rng.uniform(-1, 1, (n, 3)) * np.exp2(rng.integers(-10, 10, (n, 1)))
    d0 = T / inv0                        # signed distance to the entry plane on axis 0
    d1 = T * (1 + 2.0 ** -45) / inv1     # ... to the exit plane on axis 1
    lo = np.empty((n, 3))
    hi = np.empty((n, 3))
    # axis 0: entry plane at o + d0; the far side beyond
    e0 = o[:, 0] + d0
    f0 = o[:, 0] + 4 * d0
    lo[:, 0], hi[:, 0] = np.minimum(e0, f0), np.maximum(e0, f0)
    # axis 1: exit plane at o + d1; the near side before the origin
    x1 = o[:, 1] + d1
    b1 = o[:, 1] - d1
    lo[:, 1], hi[:, 1] = np.minimum(x1, b1), np.maximum(x1, b1)
    lo[:, 2], hi[:, 2] = o[:, 2] - 1, o[:, 2] + 1
    inv = np.stack([inv0, inv1, np.ones(n)], axis=1)
    par = np.zeros((n, 3), bool)
    par[:, 2] = rng.random(n) < 0.5
    perm = rng.permuted(np.tile(np.arange(3), (n, 1)), axis=1)
    take = lambda a: np.take_along_axis(a, perm, axis=1)  # noqa: E731
    return Vectors(take(o), take(inv), take(lo), take(hi), take(par))


def _round_array(a: np.ndarray, fmt: Format, rnd=None) -> np.ndarray:
    """Every element rounded in fmt (to nearest unless ``rnd`` says otherwise), with the
    numpy estimator's exact converter."""
    from raabb.arith import Round
    from raabb.backends.numpy import NIn, NumpyArith

    ar = NumpyArith(fmt)
    flat = np.ascontiguousarray(a, dtype=np.float64).reshape(-1)
    return ar.convert(NIn(flat), rnd=rnd or Round.NEAREST).a.reshape(np.shape(a))


def round_into(vectors: Vectors, inputs: Format) -> Vectors:
    """Round every value into the input format (to nearest); binary64 is left as is."""
    if inputs == FLOAT64:
        return vectors
    return Vectors(*(_round_array(getattr(vectors, f), inputs) for f in
                     ("origin", "inv_dir", "box_min", "box_max")), vectors.parallel)


# --- the search ------------------------------------------------------------------------------
def search(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
           axis_witnesses: list[AxisWitness], *, combine_rows: list[dict] | None = None,
           witness_rows: list[dict] | None = None, budget: float = 10.0, seed: int = 0,
           should_stop: Callable[[], bool] | None = None) -> Found | None:
    """Look for a replayed false miss; None when the budget runs out."""
    t_end = time.monotonic() + budget
    rng = np.random.default_rng(seed)

    def check(rows: list[dict], how: str) -> Found | None:
        if not rows:
            return None
        v = Vectors.from_rows(rows)
        v = v[valid_inputs(v, inputs)]
        for i in false_miss_rows(alg, fmt, sem, inputs, v):
            one = v[int(i)]
            exact, hit, _ = replay(alg, fmt, sem, inputs, one)
            if exact and not hit:
                return Found(one, how)
        return None

    for rows, how in ((combine_rows or [], "combine witness, clean axes"),
                      (witness_completions(fmt, inputs, witness_rows or []),
                       "multi-axis witness (A-pair or W), snapped to the input format")):
        found = check(rows, how)
        if found:
            return found
    for w in axis_witnesses:
        if time.monotonic() > t_end or (should_stop and should_stop()):
            return None
        found = check(completions(alg, fmt, sem, inputs, w), f"{w.goal} witness ({w.case}), completed")
        if found:
            return found
    # structured search
    from raabb import vectors as vec_mod

    k = 0
    kinds = ("near-touching rays", "special values: zeros, subnormals, near Omega",
             "tight pairs on the input grid", "hard workload",
             "a single axis screened on special values, completed")
    while time.monotonic() < t_end and not (should_stop and should_stop()):
        what = kinds[k % len(kinds)]
        k += 1
        if what == kinds[4]:
            if not alg.decomposed:          # a whole-test function has no single axis
                continue
            for w in screened_axes(rng, alg, fmt, sem, inputs, 20000):
                if time.monotonic() > t_end:
                    break
                found = check(completions(alg, fmt, sem, inputs, w, limit=60), what)
                if found:
                    return found
            continue
        if what == kinds[0]:
            batch = near_touching(rng, 20000)
        elif what == kinds[1]:
            batch = special_vectors(rng, fmt, inputs, 20000)
        elif what == kinds[2]:
            batch = tight_pairs(rng, fmt, inputs, 20000)
        else:
            batch = vec_mod.generate("hard", 20000, seed + k)
        batch = round_into(batch, inputs)
        batch = batch[valid_inputs(batch, inputs)]
        idx = false_miss_rows(alg, fmt, sem, inputs, batch)
        for i in idx[:5]:
            one = batch[int(i)]
            exact, hit, _ = replay(alg, fmt, sem, inputs, one)
            if exact and not hit:
                return Found(one, f"structured search ({what})")
    return None


def tight_pairs(rng: np.random.Generator, fmt: Format, inputs: Format, n: int) -> Vectors:
    """Rays that leave one slab exactly where (or just after) they enter another, with
    every coordinate a value of the input format: axis a is entered at T = (lo - o) * inv,
    axis b's exit plane is the least input value putting its exit at or after T. Where the
    input format is inside the datapath's (no conversion error), only the arithmetic's
    rounding can lose such a hit: the case that decides round-to-nearest designs with a
    widening (near_touching's binary64 margin does not survive rounding into a narrow
    input format)."""
    from raabb.arith import Round

    def up(a):
        return _round_array(a, inputs, Round.UP)

    p = min(inputs.frac_bits, fmt.frac_bits) + 1
    span = max(4, min(12, inputs.emax // 2))

    def grid(shape) -> np.ndarray:
        # values with p significant bits and moderate exponents: no over/underflow
        m = rng.integers(2 ** (p - 1), 2 ** p, shape)
        e = rng.integers(-span, span, shape)
        return np.ldexp(m.astype(np.float64), e - (p - 1)) * rng.choice([-1.0, 1.0], shape)

    o = grid((n, 3))
    inv = np.abs(grid((n, 3)))
    lo_a = o[:, 0] + np.abs(grid(n))                 # entry plane of axis a (positive dir)
    lo_a = up(lo_a)
    T = (lo_a - o[:, 0]) * inv[:, 0]                 # binary64, near the exact entry
    hi_b = up(o[:, 1] + T / inv[:, 1])
    lo = np.stack([lo_a, o[:, 1] - np.abs(grid(n)), o[:, 2] - 1.0], axis=1)
    hi = np.stack([lo_a + np.abs(grid(n)) * 4, hi_b, o[:, 2] + 1.0], axis=1)
    hi[:, 0] = up(hi[:, 0])
    lo[:, 1] = _round_array(lo[:, 1], inputs, Round.DOWN)
    par = np.zeros((n, 3), bool)
    par[:, 2] = True
    # mirror some axes (negative directions) and shuffle the axes
    flip = rng.random((n, 3)) < 0.5
    o, inv = np.where(flip, -o, o), np.where(flip, -inv, inv)
    lo, hi = np.where(flip, -hi, lo), np.where(flip, -lo, hi)
    perm = rng.permuted(np.tile(np.arange(3), (n, 1)), axis=1)
    take = lambda a: np.take_along_axis(a, perm, axis=1)  # noqa: E731
    return Vectors(take(o), take(inv), take(lo), take(hi), take(par))


def screened_axes(rng: np.random.Generator, alg: Algorithm, fmt: Format, sem: Semantics,
                  inputs: Format, n: int, keep: int = 24) -> list[AxisWitness]:
    """Single axes from the special values (and plain ones) whose slab, evaluated by the
    estimator, is visibly wrong on its own: a miss flag, a NaN or a t_far <= 0 on an alive
    axis, or a t_near above / a t_far below the exact one by more than binary64 noise.
    They are completed with clean axes like solver witnesses (:func:`completions`). This
    finds defects that need particular operand values (a difference of two values near
    +-Omega that a saturating subtractor clamps) which a solver witness rarely pins down."""
    from raabb.backends.numpy import NIn, NumpyArith

    vals = np.array(special_values(fmt, inputs))
    pick = lambda: vals[rng.integers(0, len(vals), n)]  # noqa: E731
    o, inv, a, b = pick(), pick(), pick(), pick()
    lo, hi = np.where(a <= b, a, b), np.where(a <= b, b, a)
    par = rng.random(n) < 0.2
    inv = np.where(inv == 0, 1.0, inv)
    ar = NumpyArith(fmt, sem, inputs)
    s = alg.axis_slab(ar, AxisInput(NIn(o), NIn(inv), NIn(lo), NIn(hi), ar.flag(par)))
    tn, tf = (np.broadcast_to(x.a, (n,)) for x in (s.t_near, s.t_far))
    miss = np.broadcast_to(s.miss.a, (n,))
    with np.errstate(all="ignore"):
        t1, t2 = (lo - o) * inv, (hi - o) * inv      # binary64: good to 2^-52 unless huge
        # a difference beyond binary64's range (E = 11, operands near +-Omega): distribute
        t1 = np.where(np.isfinite(t1), t1, lo * inv - o * inv)
        t2 = np.where(np.isfinite(t2), t2, hi * inv - o * inv)
        en, ef = np.fmin(t1, t2), np.fmax(t1, t2)
        alive = np.where(par, (lo <= o) & (o <= hi), ef > 0)
        noise = 2.0 ** -40 * (np.abs(en) + np.abs(ef))
        bad = alive & (miss | np.isnan(tn) | np.isnan(tf) | (tf <= 0)
                       | (~par & np.isfinite(ef) & (tf < ef - noise))
                       | (~par & np.isfinite(en) & (tn > en + noise) & (tn > 0)))
    out = []
    for i in np.flatnonzero(bad)[:keep]:
        out.append(AxisWitness("screened", "special values", Fraction(o[i]), Fraction(inv[i]),
                               Fraction(lo[i]), Fraction(hi[i]), bool(par[i])))
    return out


def witness_completions(fmt: Format, inputs: Format, rows: list[dict],
                        limit: int = 600) -> list[dict]:
    """Candidate vectors around multi-axis witnesses (exact rationals as floats): each
    coordinate snapped to its input-format neighbours, one coordinate varied at a time
    around the nearest snapping, so the witness's own pattern survives."""
    out: list[dict] = []
    fields = ("origin", "inv_dir", "box_min", "box_max")
    for row in rows:
        base = {f: [float(x) for x in row[f]] for f in fields}
        near = {f: [_neighbours(Fraction(x), fmt, inputs) if math.isfinite(x) else [x]
                    for x in base[f]] for f in fields}
        first = {f: [(ns[len(ns) // 2] if ns else x) for ns, x in zip(near[f], base[f])]
                 for f in fields}
        out.append(dict(first, parallel=list(row["parallel"])))
        for f in fields:
            for i in range(len(base[f])):
                for v in near[f][i]:
                    cand = {g: list(first[g]) for g in fields}
                    cand[f][i] = v
                    out.append(dict(cand, parallel=list(row["parallel"])))
        if len(out) >= limit:
            break
    # box ends may have crossed when snapped: keep each axis ordered
    for c in out:
        for i in range(len(c["box_min"])):
            if c["box_min"][i] > c["box_max"][i]:
                c["box_min"][i], c["box_max"][i] = c["box_max"][i], c["box_min"][i]
    return out[:limit]
