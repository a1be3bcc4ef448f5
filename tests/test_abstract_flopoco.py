"""The abstract backend's rounding model is sound under FloPoCo's datapath choices.

The same claim as tests/test_abstract.py (every concrete result of the gmpy2 model is
admitted by the abstract constraints), for the facts that change with
``Semantics.overflow="inf"`` (F2'), ``zero_sign="rne"``, ``convert="phase1"`` (P1..P4) and
FloPoCo's exponent range (``subnormals="flopoco"``): exhaustively over every pair of values
of tiny FloPoCo formats, and on samples of larger ones, E = 11 included.
"""

from __future__ import annotations

import itertools
import math
import random
from fractions import Fraction

import gmpy2
import pytest
import z3

from raabb.arith import Round
from raabb.backends.abstract import AbstractArith
from raabb.backends.mpfr import MIn, MpfrArith, MVal, exact
from raabb.formats import DATAPATHS, FLOAT64, Format, Semantics
from tests.test_abstract import OpTemplate, _bind, image

FLOPOCO = Semantics(**{k: v for k, v in DATAPATHS["flopoco"].items() if k != "subnormals"})
#: FloPoCo's preset, and each of its choices undone (or changed) alone: every combination
#: the abstract model claims to cover
SEMS = {
    "flopoco": [FLOPOCO,
                Semantics(overflow="ieee", convert="phase1", zero_sign="rne"),
                Semantics(overflow="inf", convert="ieee", zero_sign="rne"),
                Semantics(overflow="inf", convert="phase1", zero_sign="ieee"),
                Semantics(overflow="inf", convert="phase1", zero_sign="rne", ftz_ops="directed"),
                Semantics(overflow="inf", convert="ieee", ftz_convert="directed",
                          ftz_ops="directed")],
    "ieee": [Semantics(overflow="inf"), Semantics(overflow="inf", zero_sign="rne")],
    "ftz": [Semantics(overflow="inf", convert="phase1", zero_sign="rne"),
            Semantics(overflow="inf", zero_sign="rne", ftz_ops="directed")],
}


def flopoco_values(fmt: Format) -> list[float]:
    """Every value of a FloPoCo format (all exponent fields normal binades; both zeros,
    both infinities and NaN kept in FloPoCo's exception bits), from the fields."""
    assert fmt.flopoco
    out = {math.nan, math.inf, -math.inf, 0.0, -0.0}
    for sign, e, f in itertools.product((1, -1), range(2 ** fmt.exp_bits), range(2 ** fmt.frac_bits)):
        v = (1 + Fraction(f, 2 ** fmt.frac_bits)) * Fraction(2) ** (e - fmt.bias)
        out.add(math.copysign(float(v), sign))
    return sorted(out, key=lambda x: (math.isnan(x), x, math.copysign(1, x)))


def values(fmt: Format) -> list[float]:
    if fmt.flopoco:
        return flopoco_values(fmt)
    from tests.test_abstract import format_values
    return format_values(fmt)


def test_flopoco_values_are_the_format():
    """The enumeration has 2 * 2^E * 2^M finite non-zero values, from 2^emin to Omega."""
    fmt = Format(3, 2, "flopoco")
    vals = [v for v in flopoco_values(fmt) if math.isfinite(v) and v != 0]
    assert len(vals) == 2 * 8 * 4
    assert max(vals) == float(fmt.max_finite) and min(v for v in vals if v > 0) == float(fmt.min_normal)


def as_float(m) -> float | None:
    """An mpfr result as a float, or None when it is a finite FloPoCo E = 11 value beyond
    binary64 (float() would call it infinite; the E <= 10 formats test that range)."""
    f = float(m)
    return None if math.isinf(f) and gmpy2.is_finite(m) else f


def check_pairs(fmt: Format, sem: Semantics, pairs, facts: str) -> tuple[int, int]:
    """Every concrete sub/mul result in every direction is admitted; returns (checked,
    opposite-direction results rejected)."""
    mp = MpfrArith(fmt, sem)
    checked = rejected = 0
    temps = {(op, rnd): OpTemplate(fmt, sem, facts, op, rnd)
             for op, rnd in itertools.product(("sub", "mul"), Round)}
    for a, b in pairs:
        for (op, rnd), t in temps.items():
            r = as_float(getattr(mp, op)(MVal(exact(a)), MVal(exact(b)), rnd=rnd).v)
            checked += 1
            if r is None:
                continue
            assert t.allows(a, b, r), (fmt, sem, facts, op, rnd, a, b, r)
            if rnd is not Round.NEAREST:
                other = as_float(getattr(mp, op)(MVal(exact(a)), MVal(exact(b)), rnd=rnd.flipped()).v)
                if other is not None and not (other == r or (math.isnan(other) and math.isnan(r))):
                    rejected += not t.allows(a, b, other)
    return checked, rejected


@pytest.mark.parametrize("fmt", [Format(2, 1, "flopoco"), Format(2, 1),
                                 pytest.param(Format(2, 1, "flopoco"), marks=pytest.mark.slow,
                                              id="E2M1-flopoco-every-semantics"),
                                 pytest.param(Format(2, 2, "flopoco"), marks=pytest.mark.slow),
                                 pytest.param(Format(3, 1, "flopoco"), marks=pytest.mark.slow),
                                 pytest.param(Format(3, 2, "flopoco"), marks=pytest.mark.slow),
                                 pytest.param(Format(3, 1, "ftz"), marks=pytest.mark.slow)],
                         ids=str)
@pytest.mark.parametrize("facts", [pytest.param("base", marks=pytest.mark.slow), "rich"])
def test_flopoco_rounding_model_admits_every_result_exhaustively(fmt, facts, request):
    """For every pair of values of a tiny format, every sub/mul result under each FloPoCo
    datapath choice (overflow to infinity in both directions -- the E2 formats overflow
    often --, RNE zero signs, plain or directed flush) is admitted, and a result of the
    opposite direction is rejected somewhere. (The rich model includes the base one: by
    default only it is checked.)"""
    vals = values(fmt)
    # by default FloPoCo's preset, IEEE overflow, and directed flush; every combination slow
    slow = request.node.get_closest_marker("slow") is not None
    sems = SEMS[fmt.subnormals] if slow else [SEMS[fmt.subnormals][i] for i in (0, 1, -1)
                                              if i < len(SEMS[fmt.subnormals])]
    for sem in dict.fromkeys(sems):
        checked, rejected = check_pairs(fmt, sem, itertools.product(vals, vals), facts)
        assert checked == len(vals) ** 2 * 6
        assert rejected > 0


@pytest.mark.parametrize("fmt", [Format(5, 3, "flopoco"), Format(11, 4, "flopoco"),
                                 pytest.param(Format(8, 7, "flopoco"), marks=pytest.mark.slow),
                                 pytest.param(Format(11, 23, "flopoco"), marks=pytest.mark.slow),
                                 pytest.param(Format(5, 10), marks=pytest.mark.slow)], ids=str)
def test_flopoco_rounding_model_admits_sampled_results(fmt):
    """On sampled pairs of larger formats (zeros, Omega, the least normal, overflowing
    products and tiny ones included) every result is admitted."""
    rng = random.Random(fmt.exp_bits * 100 + fmt.frac_bits + 7)
    specials = [0.0, -0.0, math.inf, -math.inf, math.nan, float(fmt.min_normal),
                -float(fmt.min_normal), 1.0, -2.0]
    if fmt.max_finite < 2 ** 1000:
        specials += [float(fmt.max_finite), -float(fmt.max_finite)]

    def draw() -> float:
        if rng.random() < 0.3:
            return rng.choice(specials)
        # a value of the format held by binary64: E11 FloPoCo values beyond DBL_MAX and
        # below 2^-1022 are left to the E <= 8 formats (their ranges are binary64's)
        lo, hi = max(fmt.emin, -1022), min(fmt.emax, 1023)
        k = rng.randint(lo, hi)
        m = 1 + Fraction(rng.randrange(2 ** fmt.frac_bits), 2 ** fmt.frac_bits)
        return rng.choice((1, -1)) * float(m * Fraction(2) ** k)

    pairs = [(draw(), draw()) for _ in range(20)]
    for sem in SEMS[fmt.subnormals][:3]:
        for facts in ("base", "rich"):
            checked, _ = check_pairs(fmt, sem, pairs, facts)
            assert checked == len(pairs) * 6


def _binary64_sample(rng: random.Random, fmt: Format, n: int) -> list[float]:
    """Binary64 inputs: zeros, tiny ones (subnormal at E = 11), powers of two and format
    values (exact: phase 1 pushes them outward), Omega and beyond, random magnitudes."""
    om = fmt.max_finite
    xs = [0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0, float(fmt.min_normal), -float(fmt.min_normal),
          float(fmt.min_normal) * 0.75, -float(fmt.min_normal) * 0.75, 1e308, -1e308,
          1.7976931348623157e308, -1.7976931348623157e308]
    if om < 2 ** 1020:
        xs += [float(om), -float(om), float(om) * 1.25, -float(om) * 1.25, float(2 * om),
               -float(2 * om), float(om) * 4, float(om) * 1.99]
    for _ in range(n):
        k = rng.randint(-1074, 1023)
        x = rng.choice((1, -1)) * rng.random() * 2.0 ** k
        if rng.random() < 0.3:   # a value on the format's grid
            x = float(MpfrArith(fmt, Semantics())._rtz.plus(exact(x)))
        xs.append(x)
    return xs


@pytest.mark.parametrize("fmt,inputs", [
    (Format(2, 1, "flopoco"), Format(4, 3)), (Format(11, 4, "flopoco"), FLOAT64),
    pytest.param(Format(3, 2, "flopoco"), Format(5, 4), marks=pytest.mark.slow),
    pytest.param(Format(5, 3, "flopoco"), FLOAT64, marks=pytest.mark.slow),
    pytest.param(Format(11, 23, "flopoco"), FLOAT64, marks=pytest.mark.slow),
    pytest.param(Format(3, 1, "ftz"), Format(4, 3), marks=pytest.mark.slow)], ids=str)
def test_phase1_conversion_model_admits_every_result(fmt, inputs):
    """Every phase-1 (and plain, with overflow to infinity) conversion of every finite value
    of a tiny input format, or of sampled binary64 values (tiny, exact, huge), is admitted
    for every direction; the phase-1 result of an exact input pushed outward is admitted
    and the exact value itself rejected (the converter really is not exact there)."""
    if inputs == FLOAT64:
        xs = _binary64_sample(random.Random(fmt.exp_bits * 7 + fmt.frac_bits), fmt, 70)
    else:
        from tests.test_abstract import format_values
        xs = [x for x in format_values(inputs) if math.isfinite(x)]
    pushed_rejected = 0
    for sem in SEMS[fmt.subnormals]:
        mp = MpfrArith(fmt, sem, inputs)
        for facts, rnd in itertools.product(("rich",) if fmt.exp_bits == 2 else ("base", "rich"),
                                            Round):
            t = OpTemplate(fmt, sem, facts, "convert", rnd, inputs)
            for x in xs:
                r = as_float(mp.convert(MIn(x), rnd=rnd).v)
                if r is None:
                    continue
                assert t.allows(x, 0.0, r), (fmt, sem, facts, rnd, x, r)
                if (sem.convert == "phase1" and rnd is not Round.NEAREST and math.isfinite(r)
                        and r != x and x != 0 and abs(x) >= fmt.min_normal
                        and float(mp._rtz.plus(exact(x))) == x):
                    pushed_rejected += not t.allows(x, 0.0, x)
    if any(s.convert == "phase1" for s in SEMS[fmt.subnormals]):
        assert pushed_rejected > 0


def test_phase1_results_of_opposite_sign_zero_are_rejected():
    """Non-vacuity of P1: the phase-1 converter's zero is +0 (a -0 from a tiny negative or
    from -0 is rejected), and a tiny input cannot give a non-zero result."""
    fmt = Format(3, 2, "flopoco")
    for rnd in Round:
        t = OpTemplate(fmt, FLOPOCO, "base", "convert", rnd, FLOAT64)
        for x in (-0.0, -0.1, 0.1):
            assert t.allows(x, 0.0, 0.0)
            assert not t.allows(x, 0.0, -0.0)
            assert not t.allows(x, 0.0, float(fmt.min_normal))


def test_overflow_to_infinity_is_the_only_round_down_above_two_omega():
    """F2': under overflow="inf" RTN of a product >= 2^(emax+1) is admitted only as +inf,
    under IEEE overflow only as Omega (and the mirrored RTP)."""
    fmt = Format(3, 2, "flopoco")        # Omega = 1.75 * 2^4 = 28, 2^(emax+1) = 32
    big = 16.0                           # 16 * 4 = 64 >= 32
    for sem, want in ((FLOPOCO, math.inf), (Semantics(convert="phase1", zero_sign="rne"), 28.0)):
        t = OpTemplate(fmt, sem, "rich", "mul", Round.DOWN)
        assert t.allows(big, 4.0, want)
        for wrong in {math.inf, 28.0} - {want}:
            assert not t.allows(big, 4.0, wrong)
        t = OpTemplate(fmt, sem, "rich", "mul", Round.UP)
        assert t.allows(-big, 4.0, -want)
        assert not t.allows(-big, 4.0, -({math.inf, 28.0} - {want}).pop())
    # between Omega and 2^(emax+1) the round-down saturates in both semantics
    t = OpTemplate(fmt, FLOPOCO, "rich", "mul", Round.DOWN)
    assert t.allows(15.0, 2.0, 28.0) and not t.allows(15.0, 2.0, math.inf)   # 30 in [28, 32)


def test_rne_zero_sign_of_an_exact_difference():
    """zero_sign="rne": x - x is +0 under RTN too (IEEE's -0 is rejected), and (-0) - (+0)
    is still -0."""
    fmt = Format(3, 2, "flopoco")
    t = OpTemplate(fmt, FLOPOCO, "base", "sub", Round.DOWN)
    assert t.allows(1.5, 1.5, 0.0) and not t.allows(1.5, 1.5, -0.0)
    assert t.allows(-0.0, 0.0, -0.0) and not t.allows(-0.0, 0.0, 0.0)
    ieee = OpTemplate(fmt, Semantics(convert="phase1", overflow="inf"), "base", "sub", Round.DOWN)
    assert ieee.allows(1.5, 1.5, -0.0) and not ieee.allows(1.5, 1.5, 0.0)


@pytest.mark.parametrize("fmt", [Format(3, 2, "flopoco"),
                                 pytest.param(Format(2, 2, "flopoco"), marks=pytest.mark.slow)],
                         ids=str)
def test_facts_between_two_flopoco_results_hold(fmt):
    """Monotonicity (one rounding function, or ordered directions of one kind: phase-1
    conversions among themselves) and the format-value facts (rounding fixes format values
    -- weakened for phase 1, which pushes them --, spacing) hold for the concrete results
    of every pair drawn from conversions, subtractions and products, across directions."""
    from raabb.backends.abstract import AIn
    from tests.z3eval import compile_expr

    rng = random.Random(13)
    vals = [v for v in flopoco_values(fmt) if math.isfinite(v)]
    xs = vals + [v * 1.1 for v in vals] + [v * 0.9 for v in vals] + [float(fmt.min_normal) * 0.5,
                                                                      -float(fmt.min_normal) * 0.5]
    ops = [(op, rnd) for op in ("convert", "sub", "mul") for rnd in Round]
    n = 0
    for sem in (FLOPOCO, Semantics(overflow="ieee", convert="phase1", zero_sign="rne")):
        mp = MpfrArith(fmt, sem)
        for trial in range(45):
            ar = AbstractArith(fmt, sem, facts="rich")
            results, concrete = [], []
            for k in range(2):
                op, rnd = rng.choice(ops)
                if op == "convert":
                    x = rng.choice(xs)
                    q = Fraction(x)
                    res = ar.convert(AIn(z3.RealVal(f"{q.numerator}/{q.denominator}"),
                                         z3.BoolVal(math.copysign(1, x) < 0)), rnd=rnd)
                    c = float(mp.convert(MIn(x), rnd=rnd).v)
                else:
                    a, b = rng.choice(vals), rng.choice(vals)
                    res = getattr(ar, op)(image(a), image(b), rnd=rnd)
                    c = float(getattr(mp, op)(MVal(exact(a)), MVal(exact(b)), rnd=rnd).v)
                results.append(res)
                concrete.append(c)
            facts = (ar.monotone_facts(*results) + ar.format_value_facts([results[0]], [results[1]]))
            env: dict = {}
            for fv, c in zip(ar.fresh, concrete):
                _bind(env, str(fv.r), c)
            memo: dict = {}
            for f in facts:
                assert compile_expr(f, memo)(env), (sem, trial, concrete, f)
                n += 1
    assert n > 300
