"""The bit-precise z3 backend: its composed encodings equal the gmpy2 model, and it never
hands z3 a sort whose subnormals z3 gets wrong.

z3 (4.13.4 .. 5.5.0 measured) bit-blasts the subnormals of sorts with a narrow exponent
for their precision wrongly: e.g. it finds a binary64 x with RTP(x) < x at FPSort(5, 53),
and a model its own evaluator then rejects. The backend routes such formats through a
wide-exponent sort with explicit gradual underflow (raabb/backends/z3.py).
"""

from __future__ import annotations

import math
import random

import pytest
import z3

from raabb.arith import Round
from raabb.backends.mpfr import MpfrArith, to_float
from raabb.backends.z3 import Z3FPArith, ZIn, fp_to_float, z3_sort_trusted
from raabb.formats import Format, Semantics

FTZ_DIRECTED = Semantics(ftz_convert="directed", ftz_ops="directed")
FLOPOCO = Semantics(overflow="inf", convert="phase1", zero_sign="rne")
DIRS = (Round.UP, Round.DOWN, Round.NEAREST)

# native sorts, p < E subtraction, M = 1, flush-to-zero, and formats z3 is not trusted with
FORMATS = [(Format(8, 7), Semantics()), (Format(11, 4), Semantics()), (Format(5, 1), Semantics()),
           (Format(5, 3, "ftz"), Semantics()), (Format(5, 3, "ftz"), FTZ_DIRECTED),
           (Format(5, 52), Semantics()), (Format(3, 20), Semantics()), (Format(2, 9), Semantics()),
           (Format(2, 1), Semantics()), (Format(4, 30, "ftz"), FTZ_DIRECTED),
           # FloPoCo's datapath: its range, overflow to inf, RNE zero signs, phase 1 as built
           (Format(5, 3, "flopoco"), FLOPOCO), (Format(8, 1, "flopoco"), FLOPOCO),
           (Format(8, 7), Semantics(overflow="inf", zero_sign="rne"))]


def _inputs(fmt: Format, rng: random.Random, n: int) -> list[float]:
    """binary64 values around the format's normal, subnormal and overflow ranges."""
    e_lo = fmt.emin - fmt.frac_bits - 3
    out = [0.0, -0.0, float(fmt.min_normal), float(fmt.min_subnormal), float(fmt.max_finite)]
    for _ in range(n):
        e = rng.choice([rng.randint(e_lo, fmt.emin + 1), rng.randint(fmt.emin, fmt.emax + 1)])
        out.append(rng.choice([-1, 1]) * rng.uniform(1, 2) * 2.0 ** e)
    return out


def _same(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1, a) == math.copysign(1, b)


def _z3(term) -> float:
    return fp_to_float(z3.simplify(term.t))


@pytest.mark.parametrize("fmt,sem", FORMATS, ids=lambda v: getattr(v, "name", None) or str(v))
def test_every_operation_equals_the_gmpy2_model(fmt, sem):
    """convert, sub and mul in each direction, bit for bit (incl. signed zeros, overflow)."""
    rng = random.Random(fmt.exp_bits * 100 + fmt.frac_bits)
    za, ma = Z3FPArith(fmt, sem), MpfrArith(fmt, sem)
    xs = _inputs(fmt, rng, 25)
    for x in xs:
        for d in DIRS:
            want = to_float(ma.convert(ma.input(x), rnd=d))
            got = _z3(za.convert(za.input(x), rnd=d))
            assert _same(got, want), (fmt, sem, "convert", d, x.hex(), got, want)
    vals = [to_float(ma.convert(ma.input(x), rnd=rng.choice(DIRS))) for x in xs]
    for _ in range(60):
        a, b = rng.choice(vals), rng.choice(vals)
        for d in DIRS:
            for op in ("sub", "mul"):
                want = to_float(getattr(ma, op)(ma.const(a), ma.const(b), rnd=d))
                got = _z3(getattr(za, op)(za.const(a), za.const(b), rnd=d))
                assert _same(got, want), (fmt, sem, op, d, a.hex(), b.hex(), got, want)


def _convert_breaks_direction(ar_convert, in_sort, rnd: Round, timeout_ms: int = 60000):
    """Ask z3 for a finite x whose conversion breaks its direction, both compared in a sort
    wide enough to hold them exactly (and one z3 is trusted with)."""
    wide = z3.FPSort(16, 120)
    assert z3_sort_trusted(16, 120)
    x = z3.FP("x", in_sort)
    y = ar_convert(x)
    s = z3.Solver()
    s.set(timeout=timeout_ms)
    yw, xw = z3.fpToFP(z3.RNE(), y, wide), z3.fpToFP(z3.RNE(), x, wide)
    s.add(z3.Not(z3.fpIsNaN(x)), z3.Not(z3.fpIsInf(x)),
          z3.fpLT(yw, xw) if rnd is Round.UP else z3.fpGT(yw, xw))
    return s.check(), s


@pytest.mark.parametrize("e,p", [(5, 53), (3, 20), (2, 10)])
def test_z3_raw_sort_is_wrong_where_we_do_not_trust_it(e, p):
    """The z3 bug this backend works around, kept visible: wherever z3's raw directed
    conversion is caught breaking its direction, z3_sort_trusted says so. (If a future z3
    fixes the bug this test still passes; the predicate then is merely conservative.)"""
    r, s = _convert_breaks_direction(lambda x: z3.fpToFP(z3.RTP(), x, z3.FPSort(e, p)),
                                     z3.Float64(), Round.UP)
    if r == z3.sat:                       # a model z3's own evaluator rejects: the bug
        assert z3.is_false(s.model().eval(z3.And(*s.assertions()), model_completion=True))
    assert not z3_sort_trusted(e, p)


# (5, 53): the one slow query (a minute and more on 2 cores), in the slow set
@pytest.mark.parametrize("e,p", [pytest.param(5, 53, marks=pytest.mark.slow), (3, 20), (2, 10),
                                 (8, 24), (11, 53)])
def test_backend_conversion_keeps_its_direction_bit_precisely(e, p):
    """Symbolically, over every binary64 input: the backend's RTP conversion is >= x and its
    RTN conversion <= x, also where z3's own sort for the format would be wrong."""
    fmt = Format(e, p - 1)
    ar = Z3FPArith(fmt)
    for rnd in (Round.UP, Round.DOWN):
        r, _ = _convert_breaks_direction(lambda x: ar.convert(ZIn(x), rnd=rnd).t, ar.in_sort, rnd)
        assert r == z3.unsat, (fmt, rnd, r)


def test_trust_predicate_covers_every_measured_failure():
    """Untrusted at every failure measured (conversion, and fp.mul at (5, 33), where the
    prover's benchmark met a NaN z3 invented in X[nan-far] of robust E5M32); trusted for
    the sorts the prover meets most: the standard formats and the wide rounding sorts."""
    for e, p in [(5, 52), (5, 53), (4, 30), (3, 16), (2, 8), (5, 33), (3, 8), (2, 5)]:
        assert not z3_sort_trusted(e, p)
    for e, p in [(5, 11), (8, 8), (8, 24), (8, 53), (11, 53), (11, 3), (12, 55), (16, 120)]:
        assert z3_sort_trusted(e, p)


def test_z3_multiplies_subnormals_wrongly_where_we_do_not_trust_it():
    """The bench_prove failure, reduced: at FPSort(5, 33) z3 finds a product of two finite
    values that is NaN -- impossible -- with a model its own evaluator rejects."""
    srt = z3.FPSort(5, 33)
    a, b = z3.FP("a", srt), z3.FP("b", srt)
    s = z3.Solver()
    s.set(timeout=60000)
    s.add(z3.fpIsSubnormal(a), z3.fpIsSubnormal(b), z3.fpIsNaN(z3.fpMul(z3.RTP(), a, b)))
    r = s.check()
    if r == z3.sat:
        assert z3.is_false(s.model().eval(z3.And(*s.assertions()), model_completion=True))
    assert not z3_sort_trusted(5, 33)


def test_flopoco_datapath_literals():
    """z3 encodes FloPoCo's datapath as the model does: x - x is +0 under RTN, an overflow
    toward zero is inf, FloPoCo's extra top binade holds 2^(bias+1), the phase-1 converter
    adds an ulp to an exact input and maps -0 to +0."""
    fmt = Format(5, 2, "flopoco")
    za = Z3FPArith(fmt, FLOPOCO)
    z = _z3(za.sub(za.const(1.5), za.const(1.5), rnd=Round.DOWN))
    assert z == 0 and math.copysign(1, z) == 1
    assert _z3(za.mul(za.const(65536.0), za.const(2.0), rnd=Round.DOWN)) == math.inf
    assert _z3(za.convert(za.input(1.0), rnd=Round.UP)) == 1.25
    assert _z3(za.convert(za.input(1.0), rnd=Round.DOWN)) == 1.0
    m = _z3(za.convert(za.input(-0.0), rnd=Round.DOWN))
    assert m == 0 and math.copysign(1, m) == 1
