"""The abstract backend's rounding model and special-value rules are sound.

proofs/no_false_miss.md §2 claims that the image of every concrete result satisfies the
constraints the abstract operation adds. These tests check that claim operation by
operation: exhaustively over every pair of values of tiny formats, and on samples of
larger ones, with the gmpy2 model as the concrete side.
"""

from __future__ import annotations

import itertools
import math
import random
from fractions import Fraction

import pytest
import z3

from raabb.arith import Round
from raabb.backends.abstract import AbstractArith, AVal
from raabb.backends.mpfr import MIn, MpfrArith, MVal, exact
from raabb.formats import FLOAT64, Format, Semantics

SEMS = {
    "ieee": [Semantics(), Semantics(zero_times_inf="zero")],
    "ftz": [Semantics(ftz_convert=c, ftz_ops=o) for c in ("zero", "directed")
            for o in ("zero", "directed")],
}


def format_values(fmt: Format) -> list[float]:
    """Every value of fmt (both zeros, both infinities, one NaN), from the bit patterns."""
    out = {math.nan}
    for sign, e, f in itertools.product((1, -1), range(2 ** fmt.exp_bits), range(2 ** fmt.frac_bits)):
        if e == 2 ** fmt.exp_bits - 1:
            if f == 0:
                out.add(sign * math.inf)
            continue
        if e == 0:
            if fmt.ftz and f != 0:
                continue
            v = Fraction(f, 2 ** fmt.frac_bits) * Fraction(2) ** fmt.emin
        else:
            v = (1 + Fraction(f, 2 ** fmt.frac_bits)) * Fraction(2) ** (e - fmt.bias)
        out.add(math.copysign(float(v), sign))
    return sorted(out, key=lambda x: (math.isnan(x), x, math.copysign(1, x)))


def image(v: float) -> AVal:
    """The abstract image of a concrete value (constants)."""
    f = z3.BoolVal(False)
    t = z3.BoolVal(True)
    if math.isnan(v):
        return AVal(t, f, f, z3.RealVal(0), f)
    if math.isinf(v):
        return AVal(f, t if v > 0 else f, f if v > 0 else t, z3.RealVal(0), f if v > 0 else t)
    q = Fraction(v)
    return AVal(f, f, f, z3.RealVal(f"{q.numerator}/{q.denominator}"),
                t if math.copysign(1, v) < 0 else f)


def allows(solver: z3.Solver | None, ar: AbstractArith, res: AVal, r: float) -> bool:
    """Whether the abstract constraints admit r as the result ``res``.

    The fresh symbols of the (single) rounded operation are given the image of r and
    every constraint is evaluated; the result's terms must then equal the image.
    """
    img = image(r)
    subst = []
    for fv in ar.fresh:
        finite = not (math.isnan(r) or math.isinf(r))
        subst += [(fv.r, img.r if finite else z3.RealVal(0)), (fv.pinf, img.pinf),
                  (fv.ninf, img.ninf), (fv.neg, img.neg if not math.isnan(r) else z3.BoolVal(False))]

    def ev(t):
        return z3.simplify(z3.substitute(t, *subst) if subst else t)

    if not all(z3.is_true(ev(c)) for c in ar.constraints):
        return False
    if z3.is_true(ev(res.nan)) != math.isnan(r):
        return False
    if math.isnan(r):
        return True
    if z3.is_true(ev(res.pinf)) != (r == math.inf) or z3.is_true(ev(res.ninf)) != (r == -math.inf):
        return False
    if math.isinf(r):
        return True
    return z3.is_true(ev(res.r == img.r)) and z3.is_true(ev(res.neg == img.neg))


def check_pairs(fmt: Format, sem: Semantics, pairs, ops=("sub", "mul")) -> tuple[int, int]:
    """Every concrete result of each op is admitted; returns (checked, wrong-rejected)."""
    mp = MpfrArith(fmt, sem)
    solver = z3.Solver()
    checked = rejected = 0
    for a, b in pairs:
        for op, rnd in itertools.product(ops, Round):
            r = float(getattr(mp, op)(MVal(exact(a)), MVal(exact(b)), rnd=rnd).v)
            ar = AbstractArith(fmt, sem)
            res = getattr(ar, op)(image(a), image(b), rnd=rnd)
            assert allows(solver, ar, res, r), (fmt, sem, op, rnd, a, b, r)
            checked += 1
            # non-vacuity: the opposite directed rounding's result, when it differs
            if rnd is not Round.NEAREST and checked % 3 == 0:
                other = float(getattr(mp, op)(MVal(exact(a)), MVal(exact(b)), rnd=rnd.flipped()).v)
                if not (other == r or (math.isnan(other) and math.isnan(r))):
                    ar2 = AbstractArith(fmt, sem)
                    res2 = getattr(ar2, op)(image(a), image(b), rnd=rnd)
                    rejected += not allows(solver, ar2, res2, other)
    return checked, rejected


@pytest.mark.parametrize("fmt", [Format(2, 1), Format(2, 1, "ftz"),
                                 pytest.param(Format(3, 1), marks=pytest.mark.slow),
                                 pytest.param(Format(3, 1, "ftz"), marks=pytest.mark.slow)],
                         ids=str)
def test_rounding_model_admits_every_result_exhaustively(fmt):
    """For every pair of values of a tiny format, every sub/mul result in every direction and
    semantics is admitted by the abstract constraints, and a wrong direction is rejected."""
    vals = format_values(fmt)
    for sem in SEMS[fmt.subnormals]:
        checked, rejected = check_pairs(fmt, sem, itertools.product(vals, vals))
        assert checked == len(vals) ** 2 * 6
        assert rejected > 0


@pytest.mark.parametrize("fmt", [Format(3, 2), Format(5, 3), Format(8, 7), Format(11, 52),
                                 Format(5, 10, "ftz"), Format(8, 23, "ftz")], ids=str)
def test_rounding_model_admits_sampled_results(fmt):
    """On sampled pairs of larger formats (special values, zeros, tiny and huge values
    included) every result is admitted."""
    rng = random.Random(fmt.exp_bits * 100 + fmt.frac_bits)
    mp = MpfrArith(fmt)
    specials = [0.0, -0.0, math.inf, -math.inf, math.nan, float(fmt.max_finite),
                float(fmt.min_positive), -float(fmt.min_normal)]

    def draw() -> float:
        if rng.random() < 0.25:
            return rng.choice(specials)
        k = rng.randint(fmt.emin - fmt.frac_bits - 2, fmt.emax)
        x = rng.choice((1, -1)) * rng.random() * 2.0 ** max(k, -1070)
        return float(mp.convert(MIn(x), rnd=Round.NEAREST).v)

    pairs = [(draw(), draw()) for _ in range(25)]
    for sem in SEMS[fmt.subnormals]:
        checked, _ = check_pairs(fmt, sem, pairs)
        assert checked == len(pairs) * 6


@pytest.mark.parametrize("fmt,inputs", [(Format(3, 1), Format(4, 3)), (Format(2, 1, "ftz"), Format(4, 3)),
                                        (Format(5, 3), FLOAT64), (Format(8, 7, "ftz"), FLOAT64),
                                        (Format(5, 10), Format(5, 10))], ids=str)
def test_conversion_model_admits_every_result(fmt, inputs):
    """Every converted input (all finite values of a tiny input format, or sampled binary64
    values) is admitted by the conversion model, for every direction and flush mode."""
    if inputs == FLOAT64:
        rng = random.Random(7)
        xs = [0.0, -0.0, 5e-324, -1e308, 1e308] + [
            rng.choice((1, -1)) * rng.random() * 2.0 ** rng.randint(-1070, 1020) for _ in range(120)]
    else:
        xs = [x for x in format_values(inputs) if math.isfinite(x)]
        if len(xs) > 200:  # binary16 inputs: a seeded sample (the exhaustive ones are tiny)
            xs = random.Random(3).sample(xs, 200)
    for sem in SEMS[fmt.subnormals]:
        mp = MpfrArith(fmt, sem, inputs)
        solver = z3.Solver()
        for x, rnd in itertools.product(xs, Round):
            r = float(mp.convert(MIn(x), rnd=rnd).v)
            ar = AbstractArith(fmt, sem, inputs)
            q = Fraction(x)
            from raabb.backends.abstract import AIn
            xin = AIn(z3.RealVal(f"{q.numerator}/{q.denominator}"),
                      z3.BoolVal(math.copysign(1, x) < 0))
            res = ar.convert(xin, rnd=rnd)
            assert allows(solver, ar, res, r), (fmt, sem, rnd, x, r)


def test_comparisons_and_predicates_are_exact():
    """lt, le, the special-value predicates and neg on images agree with the concrete ones."""
    fmt = Format(3, 1)
    vals = format_values(fmt)
    mp = MpfrArith(fmt)
    ar = AbstractArith(fmt)
    for a, b in itertools.product(vals, vals):
        A, B = image(a), image(b)
        ma, mb = MVal(exact(a)) if not math.isnan(a) else mp.const(math.nan), \
            MVal(exact(b)) if not math.isnan(b) else mp.const(math.nan)
        for op in ("lt", "le"):
            got = z3.is_true(z3.simplify(getattr(ar, op)(A, B).b))
            assert got == getattr(mp, op)(ma, mb).b, (op, a, b)
    for a in vals:
        A = image(a)
        ma = MVal(exact(a)) if not math.isnan(a) else mp.const(math.nan)
        for op in ("is_nan", "is_inf", "is_zero"):
            assert z3.is_true(z3.simplify(getattr(ar, op)(A).b)) == getattr(mp, op)(ma).b
        if not math.isnan(a):
            assert z3.is_true(z3.simplify(ar.sign_bit(A).b)) == mp.sign_bit(ma).b
            n = ar.neg(A)
            assert z3.is_true(z3.simplify(ar.sign_bit(n).b)) == mp.sign_bit(mp.neg(ma)).b


def test_backend_values_refuse_python_control_flow():
    """An `if` or Python arithmetic on an abstract value raises, as on every backend."""
    from raabb.errors import AlgorithmStyleError

    ar = AbstractArith(Format(5, 3))
    v = ar.const(1.0)
    with pytest.raises(AlgorithmStyleError):
        bool(ar.lt(v, v))
    with pytest.raises(AlgorithmStyleError):
        v - v  # noqa: B018
