"""The bit-precise backend: the algorithm in z3's IEEE floating-point theory.

Values are FP terms. Where the SMT-LIB theory computes exactly what the hardware does
(IEEE subnormals, M >= 2, and for subtraction p >= E) each operation is the theory's own
correctly rounded operation, so the encoding *is* IEEE 754 by the theory's definition.
Elsewhere it composes theory operations with explicit, documented steps:

* **p < E subtraction** (z3 refuses ``fp.sub`` when ebits > sbits): subtract in a sort
  with more significand bits and the same exponent range, then round to the format.
  For RTP/RTN this is exact (directed roundings compose: RTN_F(RTN_G(x)) = RTN_F(x) for
  F inside G). For RNE, which does not compose, the wide result is rounded *to odd*
  (truncate, then set the last bit if inexact) with >= 2 extra bits; RNE after
  round-to-odd is correct (Boldo & Melquiond 2008).
* **M = 1** (z3's sorts need at least 3 significand bits): values live in FPSort(E, 3)
  on the 1-fraction-bit grid; results are computed as above in a wider sort and rounded
  to the grid by integer steps on the bit pattern (the pattern order is the magnitude
  order; carries into the exponent and into infinity are IEEE's overflow, §7.4).
* **Flush-to-zero**: round with an unbounded exponent (a sort with a wider exponent),
  clamp overflow per §7.4, then flush a nonzero result below 2^emin as the semantics
  say; then convert (exactly) into the format's sort.
* **0 * inf := 0**: a mux on the operands' classes.
* **FloPoCo's datapath** (:class:`~raabb.formats.Semantics`): FloPoCo's exponent range
  lives in the wide-exponent sort (the format's own sort cannot hold its extra binades) and
  takes the flush-to-zero route with the format's emin/emax; ``overflow="inf"`` clamps
  every overflow to infinity; ``zero_sign="rne"`` is a mux on x = y; ``convert="phase1"``
  truncates the input's binary64 pattern and adds one unit of the kept last place when the
  direction points away from zero (:meth:`Z3FPArith._phase1`).
* **z3's subnormals in sorts whose exponent is narrow for their precision** are wrong
  (measured, z3 4.13.4 to 5.5.0: ``fpToFP``, ``fp.mul``, ``fp.sub`` and even exact
  widen-and-narrow round trips of a subnormal: FPSort(5, 53), (4, 30), (3, 16), (2, 8),
  and ``fp.mul`` of subnormals of FPSort(5, 33), give values the theory forbids --
  bit-blasted models that z3's own evaluator rejects; the normalised exponent of the
  smallest subnormal, or of a product of two, overflows the bit-blaster's exponent word).
  Such formats (:func:`z3_sort_trusted` false, with a margin) are never given to z3 as a
  sort: their values live in a sort with a wider exponent, and every operation takes the
  unbounded-exponent route of flush-to-zero with IEEE gradual underflow done explicitly:
  a tiny result is rounded to the subnormal grid as q * roundToIntegral(x / q), q the
  least subnormal (scaling by a power of two is exact there). ``tests/test_z3_backend.py``
  holds the z3 bug and the workaround side by side.

Every operation, composed or not, is checked against the gmpy2 model on concrete values
(tests/test_z3_backend.py); the prover uses this backend for its bit-precise
cross-checks (proofs/prover.py), whose models are replayed through the gmpy2 model.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

try:
    import z3
except ImportError as e:  # pragma: no cover
    from raabb.errors import BackendUnavailable
    raise BackendUnavailable("the z3 backend needs z3: pip install z3-solver") from e

from raabb.arith import Arith, Round, StrictValue
from raabb.errors import InvalidParameter
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

_RM = {Round.NEAREST: z3.RNE, Round.UP: z3.RTP, Round.DOWN: z3.RTN}


class ZVal(StrictValue):
    __slots__ = ("t",)

    def __init__(self, t: Any) -> None:
        self.t = t


class ZBool(StrictValue):
    __slots__ = ("b",)

    def __init__(self, b: Any) -> None:
        self.b = b


class ZIn(StrictValue):
    __slots__ = ("t",)

    def __init__(self, t: Any) -> None:
        self.t = t


def _sort(e: int, p: int) -> z3.FPSortRef:
    return z3.FPSort(e, p)


def _exact(v: Fraction, srt: z3.FPSortRef) -> Any:
    """The constant v (a power of two the sort holds exactly) as an FP numeral."""
    return z3.simplify(z3.fpRealToFP(z3.RNE(), z3.RealVal(Fraction(v)), srt))


def z3_sort_trusted(e: int, p: int) -> bool:
    """Whether z3's bit-blasting can be trusted with the subnormals of FPSort(e, p).

    Measured (z3 4.13.4 .. 5.5.0; tests/test_z3_backend.py keeps the cases): conversion
    is wrong from p >= 8 at e = 2, p >= 16 at e = 3, p >= 30 at e = 4, p >= 52 at e = 5,
    i.e. once the least subnormal's normalised exponent emin - (p - 1) leaves an (e + 2)-bit
    signed word; multiplication is wrong already at (5, 33) and (3, 8), where only the
    *product* of two subnormals, exponent 2 (emin - (p - 1)), leaves it. So we demand that
    the product fits, with 8 to spare. Directed-rounding queries on fp.mul at, e.g.,
    (5, 15) or (4, 7) do not finish in 120 s, so the boundary inside this predicate is not
    verified exhaustively: it is the measured pattern, applied with a margin.
    """
    emin = 2 - 2 ** (e - 1)
    return 2 * ((p - 1) - emin) <= 2 ** (e + 1) - 8


class Z3FPArith(Arith):
    """The z3 floating-point backend (bit-precise)."""

    EXACT = True
    VECTORISED = False
    SYMBOLIC = True
    NAME = "z3"
    VALUE = (ZVal,)
    BOOL = (ZBool,)

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64) -> None:
        super().__init__(fmt, sem, inputs)
        sem.check_format(fmt)
        self.p = fmt.precision
        if not z3_sort_trusted(inputs.exp_bits, inputs.precision):
            raise InvalidParameter("--inputs", "an input format whose subnormals z3 handles "
                                   "(z3_sort_trusted; e.g. float16, float32, float64)",
                                   inputs.name)
        self.in_sort = _sort(inputs.exp_bits, inputs.precision)
        # the exponent width for "unbounded exponent" rounding: wide enough for every
        # product of two format values and for every input value, with no underflow
        e_w = max(fmt.exp_bits + 2, inputs.exp_bits + 1)
        while not z3_sort_trusted(e_w, max(self.p + 2, e_w, 4)):
            e_w += 1
        self.e_wide = e_w
        # the same-exponent-range route (the theory's own subnormals) needs z3 to be right
        # about them in the format's sort and in the wider-significand sort it rounds from
        # (overflow="inf" takes the unbounded route, whose overflow clamp is explicit)
        self.same_range = (not fmt.ftz and sem.overflow == "ieee"
                           and z3_sort_trusted(fmt.exp_bits, max(self.p, 3))
                           and z3_sort_trusted(fmt.exp_bits, max(self.p + 2, fmt.exp_bits, 4)))
        self.native = self.p >= 3 and self.same_range             # theory ops are the format's
        # where values live: the format's sort, or (values of the format, exactly) a sort
        # with the wide exponent when z3 cannot be trusted with the format's subnormals
        # (FloPoCo's range needs the wide exponent too: it has a binade beyond each end)
        self.sort = _sort(fmt.exp_bits if self.same_range or (fmt.ftz and not fmt.flopoco)
                          else e_w, max(self.p, 3))

    # --- the rounding pipeline -----------------------------------------------------------
    def _op_wide(self, kind: str, rnd: Round, args: tuple, e_out: int, p_out: int) -> Any:
        """Compute op(args) rounded to FPSort(e_out, p_out) in direction rnd, or rounded to
        odd there when rnd is RNE (the caller then rounds to nearest)."""
        w = _sort(e_out, p_out)
        if kind == "convert":
            (x,) = args

            def f(rm):
                return z3.fpToFP(rm, x, w)
        else:
            a, b = (z3.fpToFP(z3.RNE(), t, w) for t in args)      # exact: w contains them

            def f(rm):
                return z3.fpSub(rm, a, b) if kind == "sub" else z3.fpMul(rm, a, b)
        if rnd is not Round.NEAREST:
            return f(_RM[rnd]())
        # round to odd: truncate, and set the last bit when the result is inexact
        rz, ru, rd = f(z3.RTZ()), f(z3.RTP()), f(z3.RTN())
        inexact = z3.Not(z3.fpEQ(ru, rd))
        bits = z3.fpToIEEEBV(rz)
        odd = z3.fpBVToFP(bits | z3.BitVecVal(1, bits.size()), w)
        return z3.If(z3.Or(z3.fpIsNaN(rz), z3.Not(inexact)), rz, odd)

    def _round_pattern(self, y: Any, rnd: Round, e_y: int, p_y: int) -> Any:
        """Round y (in FPSort(e_y, p_y), p_y - 1 > M fraction bits) to M fraction bits by
        integer steps on its bit pattern; the result stays in FPSort(e_y, p_y)."""
        m = self.fmt.frac_bits
        k = (p_y - 1) - m
        width = e_y + p_y
        bits = z3.fpToIEEEBV(y)
        sign = z3.Extract(width - 1, width - 1, bits)
        mag = z3.Extract(width - 2, 0, bits)
        n = width - 1
        keep = z3.LShR(mag, k)
        low = mag & z3.BitVecVal((1 << k) - 1, n)
        negative = sign == z3.BitVecVal(1, 1)
        if rnd is Round.NEAREST:
            half = z3.BitVecVal(1 << (k - 1), n)
            odd = (keep & z3.BitVecVal(1, n)) == z3.BitVecVal(1, n)
            up = z3.Or(z3.UGT(low, half), z3.And(low == half, odd))
        else:
            # away from zero in magnitude: RTP of a positive, RTN of a negative
            away = negative if rnd is Round.DOWN else z3.Not(negative)
            up = z3.And(away, low != z3.BitVecVal(0, n))
        keep2 = z3.If(up, keep + z3.BitVecVal(1, n), keep)
        out = z3.fpBVToFP(z3.Concat(sign, keep2 << k), _sort(e_y, p_y))
        return z3.If(z3.Or(z3.fpIsNaN(y), z3.fpIsInf(y)), y, out)   # specials are exact

    def _rounded(self, kind: str, rnd: Round, args: tuple, flush: str) -> Any:
        fmt, p = self.fmt, self.p
        if self.same_range:
            if self.native and not (kind == "sub" and p < fmt.exp_bits):
                x = args
                if kind == "convert":
                    return z3.fpToFP(_RM[rnd](), x[0], self.sort)
                if kind == "sub":
                    return z3.fpSub(_RM[rnd](), x[0], x[1])
                return z3.fpMul(_RM[rnd](), x[0], x[1])
            # same exponent range (same subnormal grid), >= 2 extra significand bits
            p_w = max(p + 2, fmt.exp_bits, 4)
            y = self._op_wide(kind, rnd, args, fmt.exp_bits, p_w)
            if p >= 3:
                return z3.fpToFP(_RM[rnd](), y, self.sort)
            r = self._round_pattern(y, rnd, fmt.exp_bits, p_w)
            return z3.fpToFP(z3.RNE(), r, self.sort)             # exact: r is on the grid
        # flush-to-zero, or IEEE subnormals z3 cannot be trusted with: unbounded-exponent
        # rounding at precision p, then clamp overflow, then flush or round to the subnormals
        e_w = self.e_wide
        p_w = max(p + 2, e_w, 4)
        y = self._op_wide(kind, rnd, args, e_w, p_w)
        if p >= 3:
            r = z3.fpToFP(_RM[rnd](), y, _sort(e_w, p))
            rs = _sort(e_w, p)
        else:
            r = self._round_pattern(y, rnd, e_w, p_w)
            rs = _sort(e_w, p_w)
        om = _exact(fmt.max_finite, rs)          # exact (beyond binary64 for FloPoCo's E = 11)
        nrm = _exact(fmt.min_normal, rs)
        pinf, ninf = z3.fpPlusInfinity(rs), z3.fpMinusInfinity(rs)
        # §7.4 overflow: the unbounded result beyond Omega is infinity, or Omega for the
        # direction toward zero (RTN of a positive, RTP of a negative)
        if self.sem.overflow == "inf":
            big_pos, big_neg = pinf, ninf                         # FloPoCo: inf whatever rnd
        elif rnd is Round.UP:
            big_pos, big_neg = pinf, z3.fpNeg(om)
        elif rnd is Round.DOWN:
            big_pos, big_neg = om, ninf
        else:
            big_pos, big_neg = pinf, ninf
        # (an infinite r here came from an infinite operand -- e_w is wide enough that no
        # product of format values overflows it -- and is exact: it is not clamped)
        finite = z3.Not(z3.fpIsInf(r))
        r = z3.If(z3.And(finite, z3.fpGT(r, om)), big_pos,
                  z3.If(z3.And(finite, z3.fpLT(r, z3.fpNeg(om))), big_neg, r))
        if not fmt.ftz:
            # IEEE gradual underflow, from y (directed, or to odd with >= 3 bits to spare on
            # the subnormal grid, so RNE after it is correct): q * roundToIntegral(y / q), q
            # the least subnormal; both scalings are exact in the wide sort. y below the least
            # normal <=> the exact result is (y's rounding is monotone and the least normal is
            # a value of its sort; at equality both branches give the least normal). Signed
            # zeros: roundToIntegral keeps the sign, so -tiny rounded toward zero is -0.
            ws = _sort(e_w, y.sort().sbits())
            q = Fraction(fmt.min_subnormal)
            scaled = z3.fpMul(z3.RNE(), y, _exact(1 / q, ws))
            grid = z3.fpMul(z3.RNE(), z3.fpRoundToIntegral(_RM[rnd](), scaled), _exact(q, ws))
            tiny_y = z3.fpLT(z3.fpAbs(y), _exact(fmt.min_normal, ws))
            return z3.fpToFP(z3.RNE(), z3.If(tiny_y, grid, z3.fpToFP(z3.RNE(), r, ws)), self.sort)
        # flush a nonzero result below the least normal
        tiny = z3.And(z3.fpLT(z3.fpAbs(r), nrm), z3.Not(z3.fpIsZero(r)))
        zero = z3.If(z3.fpIsNegative(r), z3.fpMinusZero(rs), z3.fpPlusZero(rs))
        if flush == "directed" and rnd is Round.UP:
            flushed = z3.If(z3.fpIsNegative(r), zero, nrm)        # RTP of a tiny positive
        elif flush == "directed" and rnd is Round.DOWN:
            flushed = z3.If(z3.fpIsNegative(r), z3.fpNeg(nrm), zero)
        else:
            flushed = zero                                        # a zero of the same sign
        r = z3.If(tiny, flushed, r)
        return z3.fpToFP(z3.RNE(), r, self.sort)                  # exact: r is a format value

    # --- the basis -------------------------------------------------------------------
    def input(self, x: Any) -> ZIn:
        if isinstance(x, ZIn):
            return x
        if isinstance(x, (int, float)):
            return ZIn(z3.FPVal(float(x), self.in_sort))
        return ZIn(x)

    def flag(self, p: Any) -> ZBool:
        if isinstance(p, ZBool):
            return p
        return ZBool(z3.BoolVal(bool(p)) if isinstance(p, bool) else p)

    def _phase1(self, x: Any, rnd: Round) -> Any:
        """The phase-1 converter as built (the edge cases of
        :meth:`raabb.backends.mpfr.MpfrArith._phase1`): truncate x's pattern in a sort with
        the wide exponent and binary64's significand (x converts into it exactly), add one
        unit of the kept last place to the magnitude when rnd points away from zero, +0 for
        a truncation below the least normal (and for both zeros), overflow per
        ``sem.overflow``; NaN and infinities pass."""
        fmt = self.fmt
        e_w, p_w = self.e_wide, 53
        ws = _sort(e_w, p_w)
        y = z3.fpToFP(z3.RNE(), x, ws)                            # exact
        width = e_w + p_w
        bits = z3.fpToIEEEBV(y)
        sign = z3.Extract(width - 1, width - 1, bits)
        mag = z3.Extract(width - 2, 0, bits)
        n = width - 1
        k = (p_w - 1) - fmt.frac_bits
        trunc = mag & z3.BitVecVal(((1 << n) - 1) ^ ((1 << k) - 1), n)
        negative = sign == z3.BitVecVal(1, 1)
        if rnd is Round.NEAREST:
            bumped = trunc                                        # RNE of an exact value
        else:
            away = negative if rnd is Round.DOWN else z3.Not(negative)
            bumped = z3.If(away, trunc + z3.BitVecVal(1 << k, n), trunc)
        t = z3.fpBVToFP(z3.Concat(sign, trunc), ws)
        r = z3.fpBVToFP(z3.Concat(sign, bumped), ws)
        om, nrm = _exact(fmt.max_finite, ws), _exact(fmt.min_normal, ws)
        pinf, ninf = z3.fpPlusInfinity(ws), z3.fpMinusInfinity(ws)
        if self.sem.overflow == "inf" or rnd is Round.UP:
            big_pos = pinf
        else:
            big_pos = om                                          # IEEE toward zero (RTZ: RNE)
        if self.sem.overflow == "inf" or rnd is Round.DOWN:
            big_neg = ninf
        else:
            big_neg = z3.fpNeg(om)
        r = z3.If(z3.fpGT(r, om), big_pos, z3.If(z3.fpLT(r, z3.fpNeg(om)), big_neg, r))
        r = z3.If(z3.fpLT(z3.fpAbs(t), nrm), z3.fpPlusZero(ws), r)   # zeros and tiny -> +0
        r = z3.If(z3.Or(z3.fpIsNaN(y), z3.fpIsInf(y)), y, r)        # specials pass
        return z3.fpToFP(z3.RNE(), r, self.sort)                  # exact: a format value

    def convert(self, x: ZIn, *, rnd: Round) -> ZVal:
        if not isinstance(x, ZIn):
            raise TypeError("convert() takes a raw input")
        if self.sem.convert == "phase1":
            return ZVal(self._phase1(x.t, rnd))
        return ZVal(self._rounded("convert", rnd, (x.t,), self.sem.ftz_convert))

    def convert_recip(self, x: ZIn, *, rnd: Round) -> ZVal:
        if not isinstance(x, ZIn):
            raise TypeError("convert_recip() takes a raw input")
        # 1/x in binary64, rounded once in rnd (IEEE division: 1/±0 = ±inf, 1/±inf = ±0),
        # then the converter in the same direction; the converter's wide sort must hold
        # every binary64 value exactly (it does for binary64 inputs)
        if self.e_wide < 12 and (self.inputs.exp_bits, self.inputs.frac_bits) != (11, 52):
            raise InvalidParameter("--inputs", "float64 for a design using the reciprocal "
                                   "converter (convert_recip) on the z3 FP backend",
                                   self.inputs.name)
        f64 = _sort(11, 53)
        r = z3.fpDiv(_RM[rnd](), z3.FPVal(1.0, f64), z3.fpToFP(z3.RNE(), x.t, f64))
        return self.convert(ZIn(r), rnd=rnd)

    def sub(self, a: ZVal, b: ZVal, *, rnd: Round) -> ZVal:
        r = self._rounded("sub", rnd, (a.t, b.t), self.sem.ftz_ops)
        if self.sem.zero_sign == "rne" and rnd is Round.DOWN:
            # zero_sign="rne": x - x is exactly zero with RNE's sign (inf - inf stays NaN)
            r = z3.If(z3.fpEQ(a.t, b.t), z3.fpSub(z3.RNE(), a.t, b.t), r)
        return ZVal(r)

    def mul(self, a: ZVal, b: ZVal, *, rnd: Round) -> ZVal:
        r = self._rounded("mul", rnd, (a.t, b.t), self.sem.ftz_ops)
        if self.sem.zero_times_inf == "zero":
            x, y = a.t, b.t
            zi = z3.Or(z3.And(z3.fpIsZero(x), z3.fpIsInf(y)), z3.And(z3.fpIsInf(x), z3.fpIsZero(y)))
            neg = z3.Xor(z3.fpIsNegative(x), z3.fpIsNegative(y))
            zero = z3.If(neg, z3.fpMinusZero(self.sort), z3.fpPlusZero(self.sort))
            r = z3.If(zi, zero, r)                                # 0 * inf := 0 (sign xor)
        return ZVal(r)

    def neg(self, a: ZVal) -> ZVal:
        return ZVal(z3.fpNeg(a.t))

    def lt(self, a: ZVal, b: ZVal) -> ZBool:
        return ZBool(z3.fpLT(a.t, b.t))

    def le(self, a: ZVal, b: ZVal) -> ZBool:
        return ZBool(z3.fpLEQ(a.t, b.t))

    def select(self, c: ZBool, a: Any, b: Any) -> Any:
        if not isinstance(c, ZBool):
            raise TypeError("select's condition must be a boolean of this backend")
        if isinstance(a, ZBool) and isinstance(b, ZBool):
            return ZBool(z3.If(c.b, a.b, b.b))
        return ZVal(z3.If(c.b, a.t, b.t))

    def is_nan(self, a: ZVal) -> ZBool:
        return ZBool(z3.fpIsNaN(a.t))

    def is_inf(self, a: ZVal) -> ZBool:
        return ZBool(z3.fpIsInf(a.t))

    def is_zero(self, a: ZVal) -> ZBool:
        return ZBool(z3.fpIsZero(a.t))

    def sign_bit(self, a: ZVal) -> ZBool:
        # fp.isNegative is false for NaN; the sign bit of a NaN is not observable in
        # SMT-LIB. raabb's algorithms never branch on the sign of a NaN.
        return ZBool(z3.fpIsNegative(a.t))

    def and_(self, p: ZBool, q: ZBool) -> ZBool:
        return ZBool(z3.And(p.b, q.b))

    def or_(self, p: ZBool, q: ZBool) -> ZBool:
        return ZBool(z3.Or(p.b, q.b))

    def not_(self, p: ZBool) -> ZBool:
        return ZBool(z3.Not(p.b))

    def const(self, value: float) -> ZVal:
        value = float(value)
        if math.isnan(value):
            return ZVal(z3.fpNaN(self.sort))
        if math.isinf(value):
            return ZVal(z3.fpPlusInfinity(self.sort) if value > 0 else z3.fpMinusInfinity(self.sort))
        if value == 0:
            return ZVal(z3.fpMinusZero(self.sort) if math.copysign(1, value) < 0
                        else z3.fpPlusZero(self.sort))
        from raabb.backends.abstract import _representable
        from fractions import Fraction
        if not _representable(Fraction(value), self.fmt):
            raise InvalidParameter("constant", f"a value of {self.fmt.name}", value)
        return ZVal(z3.FPVal(value, self.sort))

    def const_bool(self, value: bool) -> ZBool:
        return ZBool(z3.BoolVal(bool(value)))


def fp_to_float(v: Any) -> float:
    """A concrete z3 FP numeral (after simplify or from a model) as a Python float."""
    v = z3.simplify(v)
    if z3.is_fp_value(v):
        if v.isNaN():
            return math.nan
        if v.isInf():
            return math.inf if v.isPositive() else -math.inf
        if v.isZero():
            return -0.0 if v.isNegative() else 0.0
        from fractions import Fraction
        r = z3.simplify(z3.fpToReal(v))
        return float(Fraction(r.as_fraction()))
    raise ValueError(f"not a concrete FP value: {v}")
