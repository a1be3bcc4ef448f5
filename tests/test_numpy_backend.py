"""The numpy backend against the gmpy2 model (bit for bit), an exact-rational oracle and
numpy's own correctly rounded casts; its sugar overrides against Arith's definitions;
decide() against decide_scalar() for every built-in algorithm."""

from __future__ import annotations

import itertools
import zlib
from fractions import Fraction

import numpy as np
import pytest

from raabb import vectors as vectors_mod
from raabb.algorithms import BUILTINS
from raabb.arith import SUGAR, Arith, Round
from raabb.backends.mpfr import MIn, MpfrArith, MVal, exact, to_float
from raabb.backends.numpy import NBool, NIn, NumpyArith, NVal
from raabb.errors import AlgorithmStyleError, InvalidParameter
from raabb.formats import Format, Semantics
from raabb.run import decide, decide_scalar
from raabb.vectors import Vectors
from tests import strategies as st
from tests.oracle import round_exact

SEED = 20261214
PATHS = ("auto", "general")
DEFAULT = Semantics()


def rng_for(*key) -> np.random.Generator:
    """One seeded generator per trial, from the test's own key."""
    return np.random.default_rng([SEED, *(zlib.crc32(str(k).encode()) for k in key)])


def fmt_id(fmt: Format) -> str:
    return fmt.name


# --- the gmpy2 model, one scalar at a time ---------------------------------------------------
def mpfr_convert(fmt: Format, sem: Semantics, x: np.ndarray, rnd: Round) -> np.ndarray:
    ar = MpfrArith(fmt, sem)
    return np.array([to_float(ar.convert(MIn(v), rnd=rnd)) for v in x.tolist()])


def mpfr_binop(fmt: Format, sem: Semantics, op: str, a: np.ndarray, b: np.ndarray,
               rnd: Round) -> np.ndarray:
    ar = MpfrArith(fmt, sem)
    f = getattr(ar, op)
    return np.array([to_float(f(MVal(exact(x)), MVal(exact(y)), rnd=rnd))
                     for x, y in zip(a.tolist(), b.tolist())])


def assert_same(got: np.ndarray, ref: np.ndarray, what: str, *operands: np.ndarray) -> None:
    """Bit-for-bit equality (signed zeros told apart); any NaN matches any NaN."""
    got = np.asarray(got, np.float64)
    ref = np.asarray(ref, np.float64)
    assert got.shape == ref.shape, what
    ok = (got.view(np.uint64) == ref.view(np.uint64)) | (np.isnan(got) & np.isnan(ref))
    if not ok.all():
        bad = np.flatnonzero(~ok)[:5]
        rows = ["  " + ", ".join(float(o[i]).hex() for o in operands)
                + f" -> {float(got[i]).hex()}, expected {float(ref[i]).hex()}" for i in bad]
        raise AssertionError(f"{what}: {int((~ok).sum())} of {ok.size} differ\n" + "\n".join(rows))


def convert_sems(fmt: Format) -> list[Semantics]:
    return [DEFAULT, Semantics(ftz_convert="directed")] if fmt.ftz else [DEFAULT]


def sub_sems(fmt: Format) -> list[Semantics]:
    return [DEFAULT, Semantics(ftz_ops="directed")] if fmt.ftz else [DEFAULT]


def mul_sems(fmt: Format) -> list[Semantics]:
    out = [DEFAULT, Semantics(zero_times_inf="zero")]
    if fmt.ftz:
        out += [Semantics(ftz_ops="directed"),
                Semantics(zero_times_inf="zero", ftz_ops="directed")]
    return out


def check_convert(fmt: Format, x: np.ndarray) -> None:
    for sem in convert_sems(fmt):
        for rnd in Round:
            ref = mpfr_convert(fmt, sem, x, rnd)
            for paths in PATHS:
                ar = NumpyArith(fmt, sem, paths=paths)
                got = ar.convert(ar.input(x), rnd=rnd).a
                assert_same(got, ref, f"convert {fmt} {sem} {rnd} {paths}", x)


def check_binop(fmt: Format, op: str, a: np.ndarray, b: np.ndarray) -> None:
    for sem in (sub_sems if op == "sub" else mul_sems)(fmt):
        for rnd in Round:
            ref = mpfr_binop(fmt, sem, op, a, b, rnd)
            for paths in PATHS:
                ar = NumpyArith(fmt, sem, paths=paths)
                got = getattr(ar, op)(NVal(a), NVal(b), rnd=rnd).a
                assert_same(got, ref, f"{op} {fmt} {sem} {rnd} {paths}", a, b)


# --- random hard cases, many formats ------------------------------------------------------------
@pytest.mark.parametrize("fmt", st.FORMATS, ids=fmt_id)
def test_convert_matches_mpfr(fmt):
    """convert() equals the gmpy2 model bit for bit on hard binary64 inputs, in every
    direction, flush mode and path."""
    check_convert(fmt, st.binary64_inputs(fmt, rng_for("convert", fmt), 3000))


@pytest.mark.parametrize("fmt", st.FORMATS, ids=fmt_id)
def test_sub_matches_mpfr(fmt):
    """sub() equals the gmpy2 model bit for bit on hard pairs of format values, in every
    direction, flush mode and path."""
    a, b = st.operand_pairs(fmt, rng_for("sub", fmt), 3000)
    check_binop(fmt, "sub", a, b)


@pytest.mark.parametrize("fmt", st.FORMATS, ids=fmt_id)
def test_mul_matches_mpfr(fmt):
    """mul() equals the gmpy2 model bit for bit on hard pairs of format values, in every
    direction, flush mode, 0*inf semantics and path."""
    a, b = st.operand_pairs(fmt, rng_for("mul", fmt), 2000)
    check_binop(fmt, "mul", a, b)


# --- exhaustive at tiny formats ------------------------------------------------------------------
TINY = [Format(2, 1), Format(2, 1, "ftz"), Format(3, 1), Format(3, 1, "ftz"), Format(3, 2),
        Format(3, 2, "ftz")]


@pytest.mark.parametrize("fmt", TINY, ids=fmt_id)
def test_exhaustive_sub_mul(fmt):
    """For every pair of values of a tiny format (zeros, infinities, NaN included), sub
    and mul equal the gmpy2 model in every direction and semantics."""
    v = st.all_values(fmt)
    a, b = (x.ravel() for x in np.meshgrid(v, v))
    check_binop(fmt, "sub", a, b)
    check_binop(fmt, "mul", a, b)


@pytest.mark.parametrize("fmt", TINY + [Format(5, 2), Format(5, 3, "ftz")], ids=fmt_id)
def test_exhaustive_convert(fmt):
    """convert() equals the gmpy2 model on every binary64 with at most p + 3 significant
    bits across the format's range and beyond, and on their binary64 neighbours."""
    check_convert(fmt, st.dense_binary64(fmt, extra_bits=3))


# --- fast path = general path on many more values -----------------------------------------------
@pytest.mark.parametrize("fmt", st.FORMATS, ids=fmt_id)
def test_fast_path_equals_general_path(fmt):
    """On 20000 random hard inputs per operation, the fast paths give the general path's
    bits (the general path itself is checked against gmpy2 above)."""
    rng = rng_for("paths", fmt)
    x = st.binary64_inputs(fmt, rng, 20000)
    a, b = st.operand_pairs(fmt, rng, 20000)
    sems = [DEFAULT, Semantics(zero_times_inf="zero", ftz_convert="directed", ftz_ops="directed")]
    for sem, rnd in itertools.product(sems, Round):
        fast, gen = NumpyArith(fmt, sem), NumpyArith(fmt, sem, paths="general")
        assert_same(fast.convert(fast.input(x), rnd=rnd).a, gen.convert(gen.input(x), rnd=rnd).a,
                    f"convert {fmt} {sem} {rnd}", x)
        for op in ("sub", "mul"):
            assert_same(getattr(fast, op)(NVal(a), NVal(b), rnd=rnd).a,
                        getattr(gen, op)(NVal(a), NVal(b), rnd=rnd).a, f"{op} {fmt} {sem} {rnd}",
                        a, b)


# --- the shortcuts that magnitude bounds allow -------------------------------------------------
BOUNDS_FORMATS = [Format(3, 2), Format(5, 10), Format(5, 10, "ftz"), Format(8, 23),
                  Format(8, 30), Format(10, 20), Format(11, 4), Format(11, 23, "ftz"),
                  Format(11, 40), Format(11, 52)]


def windowed_inputs(fmt: Format, rng: np.random.Generator, n: int, width: int) -> np.ndarray:
    """n binary64 inputs whose exponents lie in a random window of ``width`` binades
    somewhere in (or just outside) the format's range, with zeros, both signs and exact
    grid points, ties and neighbours (so bounds are narrow enough to prove shortcuts)."""
    lo_e = int(rng.integers(max(fmt.emin - fmt.frac_bits - 2, -1070), min(fmt.emax, 1020)))
    e = rng.integers(lo_e, lo_e + width + 1, n)
    with np.errstate(over="ignore"):
        v = np.ldexp(1.0 + rng.random(n), e)
        g = st.grid_points(fmt, rng, n)
        g = np.ldexp(np.frexp(g)[0] * 2, e)                   # grid-like significands
    v = np.where(rng.random(n) < 0.4, g, v)
    v = np.where(rng.random(n) < 0.2, st.next_up(v), v)
    v = np.where(rng.random(n) < 0.05, 0.0, v) * np.where(rng.random(n) < 0.5, -1.0, 1.0)
    return v[np.isfinite(v)]


@pytest.mark.parametrize("fmt", BOUNDS_FORMATS, ids=fmt_id)
def test_bounds_shortcuts_match_mpfr(fmt):
    """Values converted from inputs in narrow exponent windows carry bounds that prove
    differences exact or products in range; sub and mul then take the shortcuts and
    still equal the general path and the gmpy2 model bit for bit."""
    rng = rng_for("bounds", fmt)
    taken = {"exact": 0, "safe_sub": 0, "safe_mul": 0}
    for trial in range(12):
        width = int(rng.choice([2, 6, 20, 40]))
        x = windowed_inputs(fmt, rng, 400, width)
        y = windowed_inputs(fmt, rng, len(x), width) if trial % 3 else \
            x * np.ldexp(1.0, int(rng.integers(-3, 4)))          # overlapping windows
        y = y[: len(x)]
        x = x[: len(y)]
        fast, gen = NumpyArith(fmt), NumpyArith(fmt, paths="general")
        for rx, ry in itertools.product(Round, Round):
            a, b = fast.convert(fast.input(x), rnd=rx), fast.convert(fast.input(y), rnd=ry)
            exact, safe, _ = fast._sub_plan(a.bounds, b.bounds)
            taken["exact"] += exact
            taken["safe_sub"] += safe
            taken["safe_mul"] += fast._product_plan(a.bounds, b.bounds)[0]
            for rnd in Round:
                for op in ("sub", "mul"):
                    got = getattr(fast, op)(a, b, rnd=rnd).a
                    ref = getattr(gen, op)(NVal(a.a), NVal(b.a), rnd=rnd).a
                    assert_same(got, ref, f"{op} {fmt} {rnd} width {width}", a.a, b.a)
                    if rx is ry is Round.NEAREST:
                        idx = rng.choice(len(x), 40, replace=False)
                        assert_same(got[idx], mpfr_binop(fmt, DEFAULT, op, a.a[idx], b.a[idx],
                                                         rnd), f"{op} {fmt} {rnd} vs gmpy2",
                                    a.a[idx], b.a[idx])
    if fmt.exp_bits >= 8:                    # tiny ranges rarely allow the shortcuts
        assert taken["safe_mul"] > 0 and taken["safe_sub"] > 0, taken
        if fmt.frac_bits <= 40:
            assert taken["exact"] > 0, taken


@pytest.mark.parametrize("fmt", [Format(8, 10), Format(8, 23), Format(11, 30), Format(11, 45),
                                 Format(10, 40, "ftz")], ids=fmt_id)
def test_bounds_shortcuts_at_their_limits(fmt):
    """At the limits the bounds are checked against (operand spreads of 51 - M .. 54 - M
    binades, whose extreme differences need 53 .. 56 bits; E11 products between 2^-1000
    and 2^-940, where Dekker's partial products underflow), sub and mul equal the
    general path in every direction."""
    rng = rng_for("bounds-limits", fmt)
    M = fmt.frac_bits
    fast, gen = NumpyArith(fmt), NumpyArith(fmt, paths="general")
    top = 2 - 2.0 ** -M
    for d in range(max(51 - M, 0), 55 - M):
        hi = int(rng.integers(fmt.emin + d + 1, fmt.emax))
        # the widest differences: a just below 2^hi against b just above 2^(hi - d)
        sig = 1 + rng.integers(0, 1 << M, 300) * 2.0 ** -M
        x = np.ldexp(np.where(rng.random(300) < 0.5, top, sig), hi - 1)
        y = np.ldexp(np.where(rng.random(300) < 0.5, 1 + 2.0 ** -M, sig), hi - d)
        x[0], y[0] = 2.0 ** (hi - d), 2.0 ** hi              # the bounds reach both ends
        x *= np.where(rng.random(300) < 0.5, -1.0, 1.0)
        # 2^hi against -(1 + 2^-M) 2^(hi - d): the difference needs d + M + 2 bits
        x[1:20], y[1:20] = 2.0 ** hi, -(1 + 2.0 ** -M) * 2.0 ** (hi - d)
        x[20:40], y[20:40] = -(1 + 2.0 ** -M) * 2.0 ** (hi - d), 2.0 ** hi
        a, b = fast.convert(fast.input(x), rnd=Round.NEAREST), \
            fast.convert(fast.input(y), rnd=Round.NEAREST)
        for rnd in Round:
            for p, q in ((a, b), (b, a)):
                got = fast.sub(p, q, rnd=rnd).a
                assert_same(got, gen.sub(NVal(p.a), NVal(q.a), rnd=rnd).a,
                            f"sub {fmt} spread {d} {rnd}", p.a, q.a)
    if fmt.exp_bits == 11:
        for t in range(-1000, -930, 7):
            e1 = rng.integers(t // 2 - 3, t // 2 + 3, 300)
            x = np.ldexp(1 + rng.integers(0, 1 << M, 300) * 2.0 ** -M, e1)
            y = np.ldexp(1 + rng.integers(0, 1 << M, 300) * 2.0 ** -M, t - e1)
            # products within a unit of 2^-2p of a grid point: a lost bit of Dekker's
            # error flips the directed rounding
            x[:100], y[:100] = st.near_points(fmt, rng, 100, (t, t + 1), balanced=True)
            a, b = fast.convert(fast.input(x), rnd=Round.UP), \
                fast.convert(fast.input(y), rnd=Round.DOWN)
            for rnd in Round:
                assert_same(fast.mul(a, b, rnd=rnd).a, gen.mul(NVal(a.a), NVal(b.a), rnd=rnd).a,
                            f"mul {fmt} near 2^{t} {rnd}", a.a, b.a)


@pytest.mark.parametrize("fmt", BOUNDS_FORMATS, ids=fmt_id)
def test_bounds_hold(fmt):
    """Every value's bounds hold: each lane is +-0 or finite with 2^lo <= |v| <= 2^hi,
    through random chains of convert, sub, mul, neg, select, min and max (both flushes)."""
    rng = rng_for("bounds-hold", fmt)
    for trial in range(16):
        flush = "directed" if trial % 2 else "zero"
        ar = NumpyArith(fmt, Semantics(nan_minmax=["ignore", "propagate", "ternary"][trial % 3],
                                       ftz_convert=flush, ftz_ops=flush))
        width = int(rng.choice([2, 10, 60]))
        vals = [ar.convert(ar.input(windowed_inputs(fmt, rng, 300, width)[:250]), rnd=r)
                for r in Round for _ in range(2)]
        vals = [v for v in vals if v.a.shape == (250,)] + [ar.const(0.0), ar.const(1.0)]
        # neighbours at the bottom of a window: their difference is the least quantum
        lo = int(rng.integers(max(fmt.emin - 2, -1000), fmt.emax - 2))
        k = rng.integers(0, 8, 250)
        base = np.ldexp(1 + k * 2.0 ** -fmt.frac_bits, lo)
        vals += [ar.convert(ar.input(base), rnd=Round.NEAREST),
                 ar.convert(ar.input(base * (1 + 2.0 ** -fmt.frac_bits)), rnd=Round.NEAREST),
                 ar.convert(ar.input(np.ldexp(1 + (k + 1) * 2.0 ** -fmt.frac_bits, lo)),
                            rnd=Round.NEAREST)]
        for _ in range(40):
            p, q = (vals[i] for i in rng.integers(0, len(vals), 2))
            op = rng.choice(["sub", "mul", "neg", "select", "min", "max"])
            rnd = list(Round)[int(rng.integers(0, 3))]
            if op in ("sub", "mul"):
                v = getattr(ar, op)(p, q, rnd=rnd)
            elif op == "neg":
                v = ar.neg(p)
            elif op == "select":
                v = ar.select(ar.lt(p, q), p, q)
            else:
                v = getattr(ar, op)(p, q)
            vals.append(v)
            if v.bounds is None:
                continue
            mag = np.abs(v.a)
            nz = mag[mag != 0]
            assert np.isfinite(v.a).all(), (op, v.bounds)
            lo, hi = v.bounds
            if lo > hi:                           # only zeros
                assert nz.size == 0, (op, v.bounds)
                continue
            with np.errstate(over="ignore", under="ignore"):
                assert (nz >= np.ldexp(1.0, lo)).all() and (nz <= np.ldexp(1.0, hi)).all(), \
                    (op, v.bounds, nz.min(), nz.max())


# --- literal regression cases ---------------------------------------------------------------------
DBL_MAX = float(np.finfo(float).max)
REGRESSIONS = [
    # TwoSum's s - a overflows although s = fl(a - b) is finite (binary64 format only)
    ("sub", Format(11, 52), -(2.0 ** 1023 - 5 * 2.0 ** 970), -DBL_MAX),
    ("sub", Format(11, 52), 2.0 ** 1023 - 5 * 2.0 ** 970, DBL_MAX),
    ("sub", Format(11, 52), DBL_MAX, 2.0 ** 1023 - 5 * 2.0 ** 970),
    ("sub", Format(11, 52), -DBL_MAX, -(2.0 ** 1023 - 5 * 2.0 ** 970)),
    ("sub", Format(11, 52), DBL_MAX, -(2.0 ** 1023 - 5 * 2.0 ** 970)),
    # fl(a - b) overflows binary64: the direction decides between inf and Omega
    ("sub", Format(11, 52), DBL_MAX, -DBL_MAX),
    ("sub", Format(11, 20), -float(Format(11, 20).max_finite), float(Format(11, 20).max_finite)),
    # a tie between the least subnormal Q (odd: the hidden bit) and 2Q, at sh = 52
    ("mul", Format(3, 1), 1.5, -0.125),
    ("mul", Format(2, 1), -1.5, 0.5),
    # a product far below the least subnormal, and one a hair below Q/2
    ("mul", Format(11, 52), 5e-324, 0.5),
    ("mul", Format(11, 52), 5e-324, 0.5 + 2.0 ** -52),
    ("mul", Format(11, 52), 2.0 ** -600, 2.0 ** -600),
    # RTN of x - x is -0; (-0) - (+0) is -0 in every direction
    ("sub", Format(8, 7), 1.5, 1.5),
    ("sub", Format(8, 7), -0.0, 0.0),
    ("sub", Format(11, 52), 0.0, -0.0),
]


@pytest.mark.parametrize("op,fmt,x,y", REGRESSIONS)
def test_regressions(op, fmt, x, y):
    """Literal cases that broke (or could break) an implementation equal the gmpy2 model."""
    check_binop(fmt, op, np.array([x]), np.array([y]))


def test_convert_nan_payloads():
    """NaN inputs with any payload (all-ones too: a carry could reach the sign bit) stay
    NaN in every direction."""
    x = np.array([0x7FFFFFFFFFFFFFFF, 0xFFFFFFFFFFFFFFFF, 0x7FF0000000000001,
                  0x7FF8000000000000], dtype=np.uint64).view(np.float64)
    for fmt in (Format(11, 4), Format(8, 10), Format(11, 23, "ftz")):
        check_convert(fmt, x)


# --- an independent oracle: exact rationals ---------------------------------------------
ORACLE_FORMATS = [Format(2, 1), Format(3, 2, "ftz"), Format(5, 10), Format(8, 23, "ftz"),
                  Format(10, 27), Format(11, 7), Format(11, 52), Format(11, 51, "ftz")]
_ROUND = {Round.NEAREST: "rne", Round.UP: "rtp", Round.DOWN: "rtn"}


@pytest.mark.parametrize("fmt", ORACLE_FORMATS, ids=fmt_id)
def test_matches_exact_rational_oracle(fmt):
    """On finite operands, convert/sub/mul equal tests/oracle.round_exact applied to the
    exact rational result (IEEE signs of exact zeros, both flush modes)."""
    rng = rng_for("oracle", fmt)
    x = st.binary64_inputs(fmt, rng, 300)
    x = x[np.isfinite(x)]
    a, b = st.operand_pairs(fmt, rng, 300)
    fin = np.isfinite(a) & np.isfinite(b)
    a, b = a[fin], b[fin]
    for flush in ("zero", "directed") if fmt.ftz else ("zero",):
        sem = Semantics(ftz_convert=flush, ftz_ops=flush)
        ar = NumpyArith(fmt, sem)
        for rnd, name in _ROUND.items():
            got = ar.convert(ar.input(x), rnd=rnd).a
            ref = [round_exact(Fraction(v), fmt, name, zero_sign=bool(np.signbit(v)), flush=flush)
                   for v in x.tolist()]
            assert_same(got, np.array(ref), f"convert {fmt} {flush} {rnd}", x)
            got = ar.sub(NVal(a), NVal(b), rnd=rnd).a
            # IEEE §6.3: an exact zero difference is -0 only for (-0) - (+0), or under RTN
            # (except (+0) - (-0))
            zs = [(np.signbit(p) and not np.signbit(q)) if rnd is not Round.DOWN
                  else not (p == 0 and q == 0 and not np.signbit(p) and np.signbit(q))
                  for p, q in zip(a.tolist(), b.tolist())]
            ref = [round_exact(Fraction(p) - Fraction(q), fmt, name, zero_sign=bool(z), flush=flush)
                   for p, q, z in zip(a.tolist(), b.tolist(), zs)]
            assert_same(got, np.array(ref), f"sub {fmt} {flush} {rnd}", a, b)
            got = ar.mul(NVal(a), NVal(b), rnd=rnd).a
            ref = [round_exact(Fraction(p) * Fraction(q), fmt, name,
                               zero_sign=bool(np.signbit(p) != np.signbit(q)), flush=flush)
                   for p, q in zip(a.tolist(), b.tolist())]
            assert_same(got, np.array(ref), f"mul {fmt} {flush} {rnd}", a, b)


@pytest.mark.parametrize("fmt,dtype", [(Format(5, 10), np.float16), (Format(8, 23), np.float32)],
                         ids=["E5M10-float16", "E8M23-float32"])
def test_nearest_convert_equals_numpy_cast(fmt, dtype):
    """Round-to-nearest convert equals numpy's correctly rounded cast to float16/float32
    on 300000 values (grid points, ties, neighbours, overflow, subnormals)."""
    rng = rng_for("cast", fmt)
    x = np.concatenate([st.binary64_inputs(fmt, rng, 100000) for _ in range(3)])
    with np.errstate(over="ignore"):
        ref = x.astype(dtype).astype(np.float64)
    ar = NumpyArith(fmt)
    assert_same(ar.convert(ar.input(x), rnd=Round.NEAREST).a, ref, f"convert {fmt}", x)


# --- algorithms: decide() = decide_scalar() ------------------------------------------------------
ALGO_CONFIGS = [
    (Format(11, 52), DEFAULT),
    (Format(11, 4), Semantics(nan_minmax="ternary", zero_times_inf="zero")),
    (Format(8, 23, "ftz"), DEFAULT),
    (Format(8, 7), Semantics(nan_minmax="propagate")),
    (Format(5, 10), DEFAULT),
    (Format(5, 3, "ftz"), Semantics(ftz_convert="directed", ftz_ops="directed")),
    (Format(3, 1), Semantics(nan_minmax="propagate", zero_times_inf="zero")),
    (Format(10, 30), Semantics(nan_minmax="ternary")),
]


@pytest.fixture(scope="module")
def hard_workload() -> Vectors:
    return vectors_mod.generate("hard", 4000, seed=7)


@pytest.mark.parametrize("fmt,sem", ALGO_CONFIGS, ids=lambda c: str(c) if isinstance(c, Format)
                         else "-".join(v for v in c.as_dict().values()))
@pytest.mark.parametrize("name", list(BUILTINS))
def test_decide_equals_decide_scalar(name, fmt, sem, hard_workload):
    """decide() (numpy, vectorised) equals decide_scalar() (gmpy2) on every vector of a
    seeded mix: uniform, adversarial for the format, and the `hard` workload."""
    rng = rng_for("decide", name, fmt, sem)
    hard = hard_workload[rng.choice(len(hard_workload), 60, replace=False)]
    v = Vectors.concat([st.uniform_vectors(rng, 40), st.adversarial_vectors(fmt, rng, 160), hard])
    alg = BUILTINS[name]
    got = decide(alg, fmt, v, sem)
    ref = np.array([decide_scalar(alg, fmt, v, i, sem)[0] for i in range(len(v))])
    bad = np.flatnonzero(got != ref)
    assert bad.size == 0, f"{name} {fmt} {sem}: rows {bad[:5].tolist()} differ, e.g. " \
        f"{v.row_hex(int(bad[0])) if bad.size else ''}"


# --- sugar overrides against Arith's definitions ------------------------------------------------
OVERRIDES = [n for n in SUGAR if getattr(NumpyArith, n) is not getattr(Arith, n)]
SUGAR_VALUES = np.array([0.0, -0.0, 1.0, -1.0, 2.5, -2.5, np.inf, -np.inf, np.nan, -np.nan])


def test_overrides_are_listed():
    """The backend overrides min and max (the fold's hot path) and nothing unexpected."""
    assert set(OVERRIDES) <= {"min", "max", "gt", "ge", "eq", "abs", "is_finite", "add"}
    assert {"min", "max"} <= set(OVERRIDES)


@pytest.mark.parametrize("policy", Semantics.CHOICES["nan_minmax"])
@pytest.mark.parametrize("name", OVERRIDES)
def test_sugar_override_equals_definition(name, policy):
    """Each overridden sugar method gives the bits of Arith's definition (zeros, NaN,
    infinities; arrays long enough for SIMD loops; 0-d constants on either side)."""
    ar = NumpyArith(Format(11, 52), Semantics(nan_minmax=policy))
    a, b = (x.ravel() for x in np.meshgrid(SUGAR_VALUES, SUGAR_VALUES))
    a, b = np.tile(a, 20), np.tile(b, 20)
    cases = [(a, b), (b, a), (np.array(-np.inf), a), (a, np.array(np.inf)),
             (np.array(0.0), np.array(-0.0))]
    for x, y in cases:
        if name in ("add",):
            args, kw = (NVal(x), NVal(y)), {"rnd": Round.UP}
        elif name in ("abs", "is_finite"):
            args, kw = (NVal(x),), {}
        else:
            args, kw = (NVal(x), NVal(y)), {}
        got = getattr(ar, name)(*args, **kw)
        ref = getattr(Arith, name)(ar, *args, **kw)
        if isinstance(ref, NBool):
            assert np.array_equal(got.a, ref.a), name
        else:
            assert_same(np.broadcast_to(got.a, np.broadcast(x, y).shape),
                        np.broadcast_to(ref.a, np.broadcast(x, y).shape), f"{name} {policy}", x, y)


def test_select_blend_is_bit_exact():
    """select() returns the chosen operand's bits (NaN payloads, signed zeros) for random,
    all-false, all-true and 0-d conditions, and for booleans."""
    ar = NumpyArith(Format(8, 7))
    rng = rng_for("select")
    x = rng.standard_normal(1000)
    x[::7] = -0.0
    y = np.full(1000, np.nan)
    y[::3] = 0.0
    for c in (rng.random(1000) < 0.5, np.zeros(1000, bool), np.ones(1000, bool),
              np.array(True), np.array(False)):
        got = ar.select(NBool(c), NVal(x), NVal(y)).a
        ref = np.where(c, x, y)
        assert np.array_equal(np.broadcast_to(got, ref.shape).view(np.uint64),
                              ref.view(np.uint64))
        got_b = ar.select(NBool(c), NBool(x > 0), NBool(y == 0)).a
        assert np.array_equal(np.broadcast_to(got_b, ref.shape), np.where(c, x > 0, y == 0))
    got = ar.select(NBool(rng.random(1000) < 0.5), ar.const(-np.inf), NVal(x)).a
    assert got.shape == (1000,)


@pytest.mark.parametrize("fmt", [Format(3, 1), Format(11, 52, "ftz")], ids=fmt_id)
def test_predicates_and_comparisons_match_mpfr(fmt):
    """lt, le, neg and the special-value predicates equal the gmpy2 model on every pair
    of special and landmark values (NaN compares false, -0 == +0, sign bits as stored)."""
    v = np.concatenate([st.SPECIALS, [-np.nan], st.boundary_values(fmt),
                        -st.boundary_values(fmt)])
    a, b = (x.ravel() for x in np.meshgrid(v, v))
    nar, mar = NumpyArith(fmt), MpfrArith(fmt)
    for op in ("lt", "le"):
        got = getattr(nar, op)(NVal(a), NVal(b)).a
        ref = [getattr(mar, op)(MVal(exact(x)), MVal(exact(y))).b for x, y in zip(a, b)]
        assert got.tolist() == ref, op
    for op in ("is_nan", "is_inf", "is_zero", "sign_bit"):
        got = getattr(nar, op)(NVal(v)).a
        ref = [getattr(mar, op)(MVal(exact(x))).b for x in v]
        if op == "sign_bit":
            # the sign of a NaN is outside the contract (gmpy2's is arbitrary, see below)
            got, ref = got[~np.isnan(v)], np.array(ref)[~np.isnan(v)]
        assert got.tolist() == list(ref), op
    assert_same(nar.neg(NVal(v)).a, np.array([to_float(mar.neg(MVal(exact(x)))) for x in v]),
                "neg", v)


def test_mpfr_nan_constant_keeps_its_sign():
    """MpfrArith.const(-nan) has its sign bit set and const(nan) has it clear, whatever
    values were made before (the numpy backend keeps the given bits)."""
    mar = MpfrArith(Format(8, 7))
    seen = []
    for i in range(200):
        exact([-0.0, 1.0, -3.0, np.inf, -np.inf][i % 5])   # recycle gmpy2's objects
        seen.append((mar.sign_bit(mar.const(-np.nan)).b, mar.sign_bit(mar.const(np.nan)).b))
    assert set(seen) == {(True, False)}


# --- constants, discipline, plumbing --------------------------------------------------
@pytest.mark.parametrize("fmt", [Format(5, 10), Format(5, 10, "ftz"), Format(11, 52), Format(2, 1)],
                         ids=fmt_id)
def test_const_accepts_what_mpfr_accepts(fmt):
    """const() accepts exactly the values gmpy2's const() accepts (representable values,
    +-0, +-inf, NaN) and raises InvalidParameter for the rest."""
    rng = rng_for("const", fmt)
    vals = np.concatenate([st.binary64_inputs(fmt, rng, 300), st.format_values(fmt, rng, 100)])
    nar, mar = NumpyArith(fmt), MpfrArith(fmt)
    for v in vals.tolist():
        try:
            ref = to_float(mar.const(v))
        except InvalidParameter:
            with pytest.raises(InvalidParameter):
                nar.const(v)
            continue
        assert_same(np.array([nar.const(v).a]), np.array([ref]), f"const {fmt}", np.array([v]))


def test_values_refuse_python_truth_and_operators():
    """bool() of an NVal, NBool or NIn raises AlgorithmStyleError, as do operators."""
    ar = NumpyArith(Format(8, 7))
    v = ar.convert(ar.input(np.array([1.0, 2.0])), rnd=Round.UP)
    for obj in (v, ar.lt(v, v), ar.input(np.array([1.0]))):
        with pytest.raises(AlgorithmStyleError):
            bool(obj)
    with pytest.raises(AlgorithmStyleError):
        v - v  # noqa: B018
    with pytest.raises(AlgorithmStyleError):
        v < v  # noqa: B018


@pytest.mark.parametrize("fmt", [Format(8, 7), Format(11, 52), Format(10, 40, "ftz")], ids=fmt_id)
def test_constants_and_broadcasting(fmt):
    """sub, mul and convert on 0-d operands (constants, scalar inputs), alone or against
    vectors, equal the gmpy2 model and keep the broadcast shape."""
    rng = rng_for("shapes", fmt)
    a, b = st.operand_pairs(fmt, rng, 60)
    ar = NumpyArith(fmt)
    for rnd in Round:
        for op in ("sub", "mul"):
            f = getattr(ar, op)
            for i in range(0, len(a), 7):
                got = f(ar.const(a[i]), ar.const(b[i]), rnd=rnd).a
                assert got.shape == ()
                ref = mpfr_binop(fmt, DEFAULT, op, a[i:i + 1], b[i:i + 1], rnd)
                assert_same(got.reshape(1), ref, f"{op} const {fmt} {rnd}", a[i:i + 1], b[i:i + 1])
            got = f(ar.const(a[0]), NVal(b), rnd=rnd).a
            assert_same(got, mpfr_binop(fmt, DEFAULT, op, np.full(len(b), a[0]), b, rnd),
                        f"{op} const-vector {fmt} {rnd}", b)
            got = f(NVal(a), ar.const(b[1]), rnd=rnd).a
            assert_same(got, mpfr_binop(fmt, DEFAULT, op, a, np.full(len(a), b[1]), rnd),
                        f"{op} vector-const {fmt} {rnd}", a)
        for v in (0.1, -3e-300, 1e300, -0.0):
            got = ar.convert(ar.input(v), rnd=rnd).a
            assert got.shape == ()
            assert_same(got.reshape(1), mpfr_convert(fmt, DEFAULT, np.array([v]), rnd),
                        f"convert scalar {fmt} {rnd}", np.array([v]))


def test_memoised_products_and_conversions_are_exact():
    """Reusing one NVal pair (both orders, every direction) or one NIn across two formats
    gives the same bits as fresh operands: the memos are keyed by format and operand."""
    rng = rng_for("memo")
    fa, fb = Format(8, 23), Format(11, 30)
    a, b = st.operand_pairs(Format(8, 23), rng, 2000)
    x = st.binary64_inputs(fa, rng, 2000)
    va, vb, xin = NVal(a), NVal(b), NIn(x)
    for fmt in (fa, fb, fa):
        ar = NumpyArith(fmt)
        for rnd in (Round.UP, Round.DOWN, Round.NEAREST, Round.UP):
            for p, q in ((va, vb), (vb, va)):
                assert_same(ar.mul(p, q, rnd=rnd).a, ar.mul(NVal(p.a), NVal(q.a), rnd=rnd).a,
                            f"mul {fmt} {rnd}", p.a, q.a)
            assert_same(ar.convert(xin, rnd=rnd).a, ar.convert(NIn(x), rnd=rnd).a,
                        f"convert {fmt} {rnd}", x)


def test_capabilities_and_contract():
    """The class declares its capabilities; convert takes only raw inputs; to_numpy gives
    a bool array; conversions of one input are cached per direction."""
    assert (NumpyArith.EXACT, NumpyArith.VECTORISED, NumpyArith.SYMBOLIC, NumpyArith.NAME) == \
        (True, True, False, "numpy")
    ar = NumpyArith(Format(5, 3))
    x = ar.input(np.array([0.3, -0.3]))
    assert isinstance(x, NIn)
    up, down = ar.convert(x, rnd=Round.UP), ar.convert(x, rnd=Round.DOWN)
    assert np.array_equal(up.a, [0.3125, -0.28125]) and np.array_equal(down.a, [0.28125, -0.3125])
    assert ar.convert(x, rnd=Round.UP).a is up.a
    with pytest.raises(TypeError):
        ar.convert(up, rnd=Round.UP)
    b = ar.to_numpy(ar.lt(down, up))
    assert b.dtype == bool and b.tolist() == [True, True]
    with pytest.raises(InvalidParameter):
        NumpyArith(Format(5, 3), paths="fast")
