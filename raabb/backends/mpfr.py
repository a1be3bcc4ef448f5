"""The exact scalar model: gmpy2 (MPFR) contexts with the format's precision and range.

Each rounded operation is one MPFR call in a context with precision p = M + 1 and the
format's exponent range. With IEEE subnormals the context has ``subnormalize=True``, so
MPFR rounds once, correctly, into the subnormal grid (it uses the ternary value of the
operation; no double rounding). With flush-to-zero the context's emin is unbounded below,
so the result is rounded with an unbounded exponent at precision p, and then flushed as
``Semantics.ftz_convert`` / ``ftz_ops`` say -- flushing after rounding, as an operator
without subnormals that detects exponent underflow on its rounded result.

The datapath choices of :class:`~raabb.formats.Semantics` (FloPoCo's, for the authors'
RTL) are applied here, each where the comment on its line says: FloPoCo's exponent range
comes with the format (its emin/emax); ``overflow="inf"`` rounds with an unbounded exponent
and then maps any result beyond Omega to infinity of its sign; ``zero_sign="rne"`` gives an
exact zero difference the round-to-nearest sign; ``convert="phase1"`` is
:meth:`MpfrArith._phase1`.

Hazard handled here: an ``mpfr`` *created* inside a subnormalizing context is already
rounded to it, so a later rounding would be a double rounding (wrong near ties). Inputs
are therefore made exact first, in :data:`EXACT` (precision 53, unbounded exponent, no
subnormalization), and every format rounding is a single context method call on exact
operands.

Values are :class:`MVal` wrappers (no truth value, no operators); ``trace=True`` records
every operation, which counterexample reports print as the low-precision intermediates.
"""

from __future__ import annotations

import math
from typing import Any

try:
    import gmpy2
except ImportError as e:  # pragma: no cover - gmpy2 is a core dependency
    from raabb.errors import BackendUnavailable
    raise BackendUnavailable("the gmpy2 backend needs gmpy2: pip install gmpy2") from e

from raabb.arith import Arith, Round, StrictValue
from raabb.errors import InvalidParameter
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

_RND = {Round.NEAREST: gmpy2.RoundToNearest, Round.UP: gmpy2.RoundUp, Round.DOWN: gmpy2.RoundDown}

#: exact context for inputs: binary64 values convert exactly into it
EXACT = gmpy2.context(precision=53, emin=gmpy2.get_emin_min(), emax=gmpy2.get_emax_max(),
                      subnormalize=False)
#: emin for flush-to-zero contexts: far below any product of two binary64 values
_FTZ_EMIN = -(1 << 20)


class MVal(StrictValue):
    """A format value (or ±inf/NaN) held as an exact mpfr."""

    __slots__ = ("v",)

    def __init__(self, v: Any) -> None:
        self.v = v

    def __repr__(self) -> str:
        return f"MVal({_fmt(self.v)})"


class MBool(StrictValue):
    __slots__ = ("b",)

    def __init__(self, b: bool) -> None:
        self.b = bool(b)

    def __repr__(self) -> str:
        return f"MBool({self.b})"


class MIn(StrictValue):
    """A raw binary64 input; only ``convert`` accepts it."""

    __slots__ = ("x",)

    def __init__(self, x: float) -> None:
        self.x = float(x)

    def __repr__(self) -> str:
        return f"MIn({self.x!r})"


def _fmt(v: Any) -> str:
    if gmpy2.is_nan(v):
        return "nan"
    if gmpy2.is_infinite(v):
        return "inf" if v > 0 else "-inf"
    f = float(v)
    return f"{f!r} ({f.hex()})"


def exact(x: float) -> Any:
    """The binary64 value x as an exact mpfr (made in :data:`EXACT`, never a format context)."""
    return EXACT.plus(gmpy2.mpfr(float(x), 53))


class MpfrArith(Arith):
    """The gmpy2 backend: one scalar (ray, box) test at a time, exact for every format."""

    EXACT = True
    VECTORISED = False
    SYMBOLIC = False
    NAME = "mpfr"
    VALUE = (MVal,)
    BOOL = (MBool,)

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64, *, trace: bool = False) -> None:
        super().__init__(fmt, sem, inputs)
        sem.check_format(fmt)
        p = fmt.precision
        # MPFR's exponent convention: x = m * 2^e with m in [1/2, 1). With IEEE overflow the
        # context's emax does §7.4 itself (RTN of a positive overflow gives Omega); with
        # overflow="inf" the exponent is unbounded and _overflow maps |r| > Omega to inf.
        emax = fmt.emax + 1 if sem.overflow == "ieee" else gmpy2.get_emax_max()
        if fmt.ftz:
            emin, subnormalize = _FTZ_EMIN, False
        else:
            emin, subnormalize = 2 - fmt.bias - fmt.frac_bits, True  # least subnormal 2^(emin-1)
        self._ctx = {r: gmpy2.context(precision=p, emin=emin, emax=emax,
                                      subnormalize=subnormalize, round=m)
                     for r, m in _RND.items()}
        self._min_normal = gmpy2.mul_2exp(gmpy2.mpfr(1), fmt.emin)    # exact: a power of two
        # Omega may exceed binary64 (FloPoCo's E = 11: (2 - 2^-M) 2^1024): made exactly
        self._omega = gmpy2.mul_2exp(gmpy2.mpfr(2 ** (fmt.frac_bits + 1) - 1, 53),
                                     fmt.emax - fmt.frac_bits)
        self._rtz = gmpy2.context(precision=p, emin=gmpy2.get_emin_min(),
                                  emax=gmpy2.get_emax_max(), round=gmpy2.RoundToZero)
        self.trace: list[tuple[str, str]] | None = [] if trace else None

    # --- helpers ----------------------------------------------------------------------
    def _flush(self, r: Any, rnd: Round, mode: str) -> Any:
        """Flush-to-zero of a result rounded with an unbounded exponent (edge cases here)."""
        if not self.fmt.ftz or gmpy2.is_nan(r) or gmpy2.is_infinite(r) or r == 0:
            return r
        if abs(r) >= self._min_normal:
            return r
        negative = r < 0
        if mode == "directed" and rnd is Round.UP and not negative:
            return self._min_normal            # RTP of a tiny positive: the least normal
        if mode == "directed" and rnd is Round.DOWN and negative:
            return -self._min_normal           # RTN of a tiny negative: minus the least normal
        return -gmpy2.mpfr(0) if negative else gmpy2.mpfr(0)  # a zero of the result's sign

    def _overflow(self, r: Any, rnd: Round) -> Any:
        """``overflow="inf"``: a finite result beyond Omega (rounded with an unbounded
        exponent, as FloPoCo's rounded exponent field) is infinity of its sign, in every
        direction. With ``ieee`` the context did §7.4 already."""
        if self.sem.overflow == "inf" and gmpy2.is_finite(r) and abs(r) > self._omega:
            return gmpy2.copy_sign(gmpy2.inf(), r)
        return r

    def _phase1(self, x: float, rnd: Round) -> Any:
        """The authors' phase-1 converter as built (``convert="phase1"``; Semantics).

        Edge cases, each as the RTL does it: NaN and +-inf pass (FPAdd's exception table);
        the port holds the top bits of the binary64 FloPoCo word, so the value is first
        truncated toward zero onto the format's grid (exact exponent); a truncated value
        below the least normal cannot be held (FloPoCo words have no subnormals) and, like
        both zeros, comes out of the adder as +0 (x + 0 with sign rule "-0 + +0 = +0");
        otherwise the adder adds one ulp to the magnitude when the direction points away
        from zero (RTP of a positive, RTN of a negative), exact input or not, with a carry
        into the next binade; RNE adds nothing. A result beyond Omega (only for E < 11:
        a binary64 input never truncates above FloPoCo's E = 11 Omega) overflows per
        ``sem.overflow`` (IEEE's rule taken as for RTZ when rnd is RNE).
        """
        if math.isnan(x):
            return gmpy2.nan()
        if math.isinf(x):
            return exact(x)
        t = self._rtz.plus(exact(x))                      # the port: truncation
        if gmpy2.is_zero(t) or abs(t) < self._min_normal:
            return gmpy2.mpfr(0)                          # -0, +0 and tiny values -> +0
        away = (rnd is Round.UP and t > 0) or (rnd is Round.DOWN and t < 0)
        if away:
            # one ulp of the magnitude, 2^(e - M) for |t| in [2^e, 2^(e+1)); t + ulp has at
            # most p bits (or is a power of two), so EXACT holds it exactly
            ulp = gmpy2.mul_2exp(gmpy2.mpfr(1), gmpy2.get_exp(t) - 1 - self.fmt.frac_bits)
            t = EXACT.add(t, ulp) if t > 0 else EXACT.sub(t, ulp)
        if gmpy2.is_finite(t) and abs(t) > self._omega:
            if self.sem.overflow == "inf" or rnd is Round.UP and t > 0 or rnd is Round.DOWN and t < 0:
                return gmpy2.copy_sign(gmpy2.inf(), t)
            return gmpy2.copy_sign(self._omega, t)        # IEEE toward zero: +-Omega
        return t

    def _log(self, op: str, args: tuple, out: Any) -> Any:
        if self.trace is not None:
            self.trace.append((op, ", ".join(_fmt(a.v) if isinstance(a, MVal) else repr(a)
                                             for a in args) + " -> " + _fmt(out)))
        return out

    def note(self, text: str) -> None:
        if self.trace is not None:
            self.trace.append(("--", text))

    # --- inputs -------------------------------------------------------------------------
    def input(self, x: float) -> MIn:
        return MIn(x)

    def flag(self, p: bool) -> MBool:
        return MBool(bool(p))

    # --- the basis ----------------------------------------------------------------------
    def convert(self, x: MIn, *, rnd: Round) -> MVal:
        if not isinstance(x, MIn):
            raise TypeError("convert() takes a raw input (ar.input(x)), not a format value")
        if self.sem.convert == "phase1":
            return MVal(self._log(f"convert[{rnd.value}]", (x.x,), self._phase1(x.x, rnd)))
        v = exact(x.x)
        r = self._flush(self._overflow(self._ctx[rnd].plus(v), rnd), rnd, self.sem.ftz_convert)
        return MVal(self._log(f"convert[{rnd.value}]", (x.x,), r))

    def convert_recip(self, x: MIn, *, rnd: Round) -> MVal:
        if not isinstance(x, MIn):
            raise TypeError("convert_recip() takes a raw input (ar.input(x)), not a format value")
        r = recip_input(x.x, rnd)
        out = self.convert(MIn(r), rnd=rnd)
        if self.trace is not None:     # name the step: the converter's line shows 1/x
            self.trace[-1] = (f"convert_recip[{rnd.value}]", f"1/{x.x!r} -> " + _fmt(out.v))
        return out

    def sub(self, a: MVal, b: MVal, *, rnd: Round) -> MVal:
        # IEEE 754: inf - inf of one sign is NaN; x - x is +0, or -0 under RTN (§6.3);
        # MPFR follows both rules.
        x, y = a.v, b.v
        if self.sem.zero_sign == "rne" and gmpy2.is_finite(x) and gmpy2.is_finite(y) and x == y:
            # zero_sign="rne" (FloPoCo): the exact zero takes RNE's sign in every direction
            r = self._ctx[Round.NEAREST].sub(x, y)
        else:
            r = self._flush(self._overflow(self._ctx[rnd].sub(x, y), rnd), rnd, self.sem.ftz_ops)
        return MVal(self._log(f"sub[{rnd.value}]", (a, b), r))

    def mul(self, a: MVal, b: MVal, *, rnd: Round) -> MVal:
        x, y = a.v, b.v
        if self.sem.zero_times_inf == "zero" and (
                (gmpy2.is_zero(x) and gmpy2.is_infinite(y))
                or (gmpy2.is_infinite(x) and gmpy2.is_zero(y))):
            # the multiplier defines 0 * inf := 0, sign = xor of the operand signs
            neg = gmpy2.is_signed(x) != gmpy2.is_signed(y)
            r = -gmpy2.mpfr(0) if neg else gmpy2.mpfr(0)
        else:
            r = self._flush(self._overflow(self._ctx[rnd].mul(x, y), rnd),   # 0*inf: NaN
                            rnd, self.sem.ftz_ops)
        return MVal(self._log(f"mul[{rnd.value}]", (a, b), r))

    def neg(self, a: MVal) -> MVal:
        return MVal(-a.v)

    def lt(self, a: MVal, b: MVal) -> MBool:
        return MBool(not gmpy2.is_nan(a.v) and not gmpy2.is_nan(b.v) and a.v < b.v)

    def le(self, a: MVal, b: MVal) -> MBool:
        return MBool(not gmpy2.is_nan(a.v) and not gmpy2.is_nan(b.v) and a.v <= b.v)

    def select(self, c: MBool, a: Any, b: Any) -> Any:
        if not isinstance(c, MBool):
            raise TypeError("select's condition must be a boolean of this backend")
        return a if c.b else b

    def is_nan(self, a: MVal) -> MBool:
        return MBool(gmpy2.is_nan(a.v))

    def is_inf(self, a: MVal) -> MBool:
        return MBool(gmpy2.is_infinite(a.v))

    def is_zero(self, a: MVal) -> MBool:
        return MBool(gmpy2.is_zero(a.v))

    def sign_bit(self, a: MVal) -> MBool:
        return MBool(gmpy2.is_signed(a.v))

    def and_(self, p: MBool, q: MBool) -> MBool:
        return MBool(p.b and q.b)

    def or_(self, p: MBool, q: MBool) -> MBool:
        return MBool(p.b or q.b)

    def not_(self, p: MBool) -> MBool:
        return MBool(not p.b)

    def const(self, value: float) -> MVal:
        value = float(value)
        if math.isnan(value):
            # gmpy2.nan() may return a recycled object with either sign bit: set it from
            # the bits of the value given (a NaN's sign is observable only via sign_bit)
            return MVal(gmpy2.copy_sign(gmpy2.nan(), gmpy2.mpfr(math.copysign(1.0, value))))
        v = exact(value)
        if math.isfinite(value) and value != 0:
            for r in (Round.UP, Round.DOWN):
                if self._flush(self._ctx[r].plus(v), r, "zero") != v or abs(v) > self._omega:
                    raise InvalidParameter("constant", f"a value of {self.fmt.name}", value)
        return MVal(v)

    def const_bool(self, value: bool) -> MBool:
        return MBool(value)


def recip_input(x: float, rnd: Round) -> float:
    """1/x rounded once to binary64 in direction ``rnd``: the per-ray reciprocal of
    :meth:`~raabb.arith.Arith.convert_recip` (the authors' 53-bit ``mpfr_div``), whatever
    the theorem's input format, made in binary64's precision and exponent range (IEEE
    subnormals, overflow per IEEE 754 §7.4: RTN of a positive overflow is Omega, RTP is
    +inf). 1/±0 = ±inf and 1/±inf = ±0 are exact; NaN stays NaN."""
    if math.isnan(x):
        return x
    if x == 0:
        return math.copysign(math.inf, x)
    if math.isinf(x):
        return math.copysign(0.0, x)
    return float(_RECIP_CTX[rnd].div(gmpy2.mpfr(1), exact(x)))


# MPFR's convention x = m 2^e, m in [1/2, 1): binary64's emax 1023 is 1024 here and its
# least subnormal 2^-1074 is 2^(emin - 1) with emin = -1073
_RECIP_CTX = {r: gmpy2.context(precision=53, emin=-1073, emax=1024, subnormalize=True, round=m)
              for r, m in _RND.items()}


def to_float(v: MVal) -> float:
    """A format value as a Python float (exact: every IEEE-range format value is a binary64;
    FloPoCo's E = 11 range holds values beyond binary64: those are not exact here)."""
    return float(v.v)
