"""The true verdict of a per-axis algorithm at a tiny format, by enumeration.

Every single-axis input of a tiny input format is evaluated (numpy, bit-exact with gmpy2)
together with its exact values (tiny dyadic inputs: binary64 products are exact). A false
miss of the standard fold -- and of any combine step whose MISS is witnessed by one axis or
by two -- is then a vector of one defective axis, or of a pair of axes, padded with
parallel axes whose origin is inside (they add no constraint). So the oracle builds:

* every alive axis that shows a defect on its own (a miss flag, a NaN, t_far <= 0,
  t_near = +inf), at each of the three positions;
* every pair of alive axes whose exact intervals overlap both ways, grouped by their exact
  (t_near, t_far) so the pair with the largest t_near(a) and the smallest t_far(b) of
  each group is tried, in both orders;

(ties t_near = t_far included: a combine step may be strict), and a seeded sample of alive
axes alone and in pairs, and decides each candidate with the algorithm itself (any
combine step) and the exact reference.

Every datapath is enumerated the same way (FloPoCo's: ``subnormals="flopoco"`` and the
Semantics' overflow, convert and zero_sign choices). ``model="mpfr"`` builds the axis table
through the gmpy2 model, one scalar axis at a time (the numpy estimator is bit-exact with
it, tests/test_datapath.py; this makes the oracle independent of that claim), and a false
miss found is decided again by the gmpy2 model before it is returned. ``false_miss`` is exact for axis functions under
the standard fold or a fold whose MISS is witnessed by at most two axes (pbrt's early
exits); for a mutated combine step only the sample speaks, and a test says so.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from raabb.arith import Algorithm, AxisInput
from raabb.backends.numpy import NIn, NumpyArith
from raabb.formats import Format, Semantics
from raabb.reference import exact_hits
from raabb.run import decide, decide_scalar
from raabb.vectors import Vectors

FILLER = (0.0, 1.0, -1.0, 1.0)      # a parallel axis, origin inside: no constraint


def values(fmt: Format) -> np.ndarray:
    """Every finite value of fmt, both zeros (keyed by bit pattern). FloPoCo's format: every
    exponent field is a normal binade (2^(e - bias)), plus the two zeros."""
    vals = {"0x0.0p+0": 0.0, "-0x0.0p+0": -0.0} if fmt.flopoco else {}
    fields = 2 ** fmt.exp_bits if fmt.flopoco else 2 ** fmt.exp_bits - 1
    for sign, e, f in itertools.product((1.0, -1.0), range(fields), range(2 ** fmt.frac_bits)):
        if fmt.flopoco:
            x = math.copysign((1 + f / 2 ** fmt.frac_bits) * 2.0 ** (e - fmt.bias), sign)
            vals[x.hex()] = x
            continue
        if fmt.ftz and e == 0 and f != 0:
            continue
        m = (f / 2 ** fmt.frac_bits) if e == 0 else 1 + f / 2 ** fmt.frac_bits
        x = math.copysign(m * 2.0 ** (max(e, 1) - fmt.bias), sign)
        vals[x.hex()] = x
    return np.array(sorted(vals.values()))


def _mpfr_slabs(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
                t: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_near, t_far, miss) of every row of t, each axis through the gmpy2 model."""
    from raabb.backends.mpfr import MpfrArith, to_float

    ar = MpfrArith(fmt, sem, inputs)
    m = len(t["origin"])
    tn, tf, miss = np.empty(m), np.empty(m), np.empty(m, bool)
    for i in range(m):
        s = alg.axis_slab(ar, AxisInput(ar.input(t["origin"][i]), ar.input(t["inv_dir"][i]),
                                        ar.input(t["lo"][i]), ar.input(t["hi"][i]),
                                        ar.flag(bool(t["parallel"][i]))))
        tn[i], tf[i], miss[i] = to_float(s.t_near), to_float(s.t_far), s.miss.b
    return tn, tf, miss


def axis_table(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
               model: str = "numpy") -> dict:
    """Every single-axis input (parallel ones with inv_dir in {1, +inf, -inf}) with its slab
    and exact values, as arrays; the slabs from the numpy estimator or the gmpy2 model."""
    v = values(inputs)
    o, inv, lo, hi = (a.reshape(-1) for a in np.meshgrid(v, v, v, v, indexing="ij"))
    keep = (lo <= hi) & (inv != 0)
    o, inv, lo, hi = o[keep], inv[keep], lo[keep], hi[keep]
    bo, blo, bhi = (a.reshape(-1) for a in np.meshgrid(v, v, v, indexing="ij"))
    kb = blo <= bhi
    bo, blo, bhi = bo[kb], blo[kb], bhi[kb]
    n = len(bo)
    par_inv = np.concatenate([np.full(n, 1.0), np.full(n, np.inf), np.full(n, -np.inf)])
    t = {"origin": np.concatenate([o, np.tile(bo, 3)]),
         "inv_dir": np.concatenate([inv, par_inv]),
         "lo": np.concatenate([lo, np.tile(blo, 3)]),
         "hi": np.concatenate([hi, np.tile(bhi, 3)]),
         "parallel": np.concatenate([np.zeros(len(o), bool), np.ones(3 * n, bool)])}
    m = len(t["origin"])
    if model == "mpfr":
        t["t_near"], t["t_far"], t["miss"] = _mpfr_slabs(alg, fmt, sem, inputs, t)
    else:
        ar = NumpyArith(fmt, sem, inputs)
        s = alg.axis_slab(ar, AxisInput(NIn(t["origin"]), NIn(t["inv_dir"]), NIn(t["lo"]),
                                        NIn(t["hi"]), ar.flag(t["parallel"])))
        t["t_near"] = np.broadcast_to(s.t_near.a, (m,)).copy()
        t["t_far"] = np.broadcast_to(s.t_far.a, (m,)).copy()
        t["miss"] = np.broadcast_to(s.miss.a, (m,)).copy()
    with np.errstate(invalid="ignore"):
        t1 = (t["lo"] - t["origin"]) * t["inv_dir"]
        t2 = (t["hi"] - t["origin"]) * t["inv_dir"]
    t["e_near"], t["e_far"] = np.fmin(t1, t2), np.fmax(t1, t2)
    par = t["parallel"]
    inside = (t["lo"] <= t["origin"]) & (t["origin"] <= t["hi"])
    t["alive"] = np.where(par, inside, t["e_far"] > 0)
    return t


def _rows(t: dict, idx: list[tuple]) -> Vectors:
    """Three-axis vectors from axis indices (None: the filler axis)."""
    out = {f: [] for f in ("origin", "inv_dir", "box_min", "box_max", "parallel")}
    for combo in idx:
        row = {f: [] for f in out}
        for i in combo:
            if i is None:
                o, inv, lo, hi, par = *FILLER, True
            else:
                o, inv, lo, hi, par = (t["origin"][i], t["inv_dir"][i], t["lo"][i], t["hi"][i],
                                       bool(t["parallel"][i]))
            for f, x in zip(out, (o, inv, lo, hi, par)):
                row[f].append(x)
        for f in out:
            out[f].append(row[f])
    return Vectors(*(np.array(out[f], dtype=bool if f == "parallel" else np.float64)
                     for f in out))


def false_miss(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
               limit: int = 200_000, model: str = "numpy") -> Vectors | None:
    """A vector the exact reference calls HIT and the algorithm MISS, or None (module
    docstring: complete for combines witnessed by at most two axes)."""
    t = axis_table(alg, fmt, sem, inputs, model)
    alive = t["alive"]
    tn, tf = t["t_near"], t["t_far"]
    with np.errstate(invalid="ignore"):
        # ties too (t_near = t_far): a combine step may treat them wrongly
        alone = alive & (t["miss"] | np.isnan(tn) | np.isnan(tf) | (tf <= 0) | (tn == np.inf)
                         | (tn >= tf))
    cand: list[tuple] = []
    for i in np.flatnonzero(alone)[: limit // 3]:
        cand += [(int(i), None, None), (None, int(i), None), (None, None, int(i))]
    # pairs: group the alive non-parallel axes by their exact interval
    nonpar = np.flatnonzero(alive & ~t["parallel"] & ~np.isnan(tn) & ~np.isnan(tf))
    keys = np.stack([t["e_near"][nonpar], t["e_far"][nonpar]], axis=1)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    k = len(uniq)
    best_tn = np.full(k, -np.inf)
    best_tf = np.full(k, np.inf)
    np.maximum.at(best_tn, inv, tn[nonpar])
    np.minimum.at(best_tf, inv, tf[nonpar])
    arg_tn = np.full(k, -1)
    arg_tf = np.full(k, -1)
    for j, g in enumerate(inv):            # an axis of each group that attains the extreme
        i = nonpar[j]
        if arg_tn[g] < 0 and tn[i] == best_tn[g]:
            arg_tn[g] = i
        if arg_tf[g] < 0 and tf[i] == best_tf[g]:
            arg_tf[g] = i
    en, ef = uniq[:, 0], uniq[:, 1]
    for start in range(0, k, 512):
        a = slice(start, start + 512)
        bad = ((best_tn[a, None] >= best_tf[None, :]) & (en[a, None] <= ef[None, :])
               & (en[None, :] <= ef[a, None]))
        for ga, gb in zip(*np.nonzero(bad)):
            ia, ib = int(arg_tn[start + ga]), int(arg_tf[gb])
            cand += [(ia, ib, None), (ib, ia, None)]
            if len(cand) >= limit:
                break
        if len(cand) >= limit:
            break
    # pairs with a parallel axis (no exact interval: it overlaps everything)
    par = np.flatnonzero(alive & t["parallel"] & ~np.isnan(tn) & ~np.isnan(tf))
    if len(par):
        p_tn, p_tf = int(par[np.argmax(tn[par])]), int(par[np.argmin(tf[par])])
        others = [(int(arg_tn[g]), int(arg_tf[g])) for g in range(k)] + [(p_tn, p_tf)]
        for i_tn, i_tf in others:
            if tn[p_tn] >= tf[i_tf]:
                cand += [(p_tn, i_tf, None), (i_tf, p_tn, None)]
            if tn[i_tn] >= tf[p_tf]:
                cand += [(i_tn, p_tf, None), (p_tf, i_tn, None)]
    # and a seeded sample of alive axes at each position, alone and in pairs: a combine step
    # that misreads one slab is caught by those (the sample makes no completeness claim)
    rng = np.random.default_rng(0)
    live = np.flatnonzero(alive)
    for i in rng.choice(live, min(2000, len(live)), replace=False):
        cand += [(int(i), None, None), (None, int(i), None), (None, None, int(i))]
    for i, j in rng.choice(live, (min(4000, len(live)), 2)):
        cand.append((int(i), int(j), None))
    for start in range(0, len(cand), 20_000):
        vec = _rows(t, cand[start:start + 20_000])
        misses = np.flatnonzero(exact_hits(vec) & ~decide(alg, fmt, vec, sem, inputs=inputs))
        if len(misses):
            one = vec[int(misses[0]):int(misses[0]) + 1]
            if model == "mpfr":   # the estimator's MISS, confirmed by the gmpy2 model
                assert not decide_scalar(alg, fmt, one, 0, sem, inputs=inputs)[0], one
            return one
    return None
