"""The abstract backend: the algorithm over the extended reals, rounding as a relation.

This is the interpretation the prover's lemmas are stated in (proofs/no_false_miss.md).
A value is a record of z3 terms ``(nan, pinf, ninf, r, neg)``: NaN, +inf, -inf, else the
finite real ``r``; ``neg`` is the sign bit. Comparisons, selects, predicates, negation
and the special-value rules of IEEE 754 (§6.1, §6.3, §7.2) are exact. A *rounded*
operation on finite operands returns a fresh value constrained only by the format's
**rounding model** :func:`rounding_model` -- facts every correctly rounded result obeys
(F1, F2 and the zero facts of proofs/), not its exact value. Every concrete execution at
the format (gmpy2, numpy, z3 FP: they agree bit for bit) is therefore a model of these
constraints, so an unsatisfiable query about the abstract algorithm proves the same
statement for the concrete one. The model is sound for each hardware semantics
(:class:`~raabb.formats.Semantics`); the facts that hold only for some (the zero fact of
IEEE subtraction, RTP >= x under plain flush-to-zero) are switched on or off here, each
with the reason next to it.

The model does not depend on the significand precision except through the format's
constants (Omega, the least normal and the least positive value), so M = 1 needs no
floating-point sort at all.

Precision axioms (``|r - x| <= 2^-M |x| + q``) are *not* part of the proof model; with
``precise=True`` they are added to steer the search for concrete counterexamples.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction
from typing import Any

try:
    import z3
except ImportError as e:  # pragma: no cover
    from raabb.errors import BackendUnavailable
    raise BackendUnavailable("the abstract backend needs z3: pip install z3-solver") from e

from raabb.arith import Arith, Round, StrictValue
from raabb.errors import InvalidParameter
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

_FALSE = z3.BoolVal(False)
_TRUE = z3.BoolVal(True)


def _q(x: Fraction | int) -> z3.ArithRef:
    x = Fraction(x)
    return z3.RealVal(f"{x.numerator}/{x.denominator}")


class AVal(StrictValue):
    """An abstract format value: NaN / +inf / -inf flags, a real and a sign bit."""

    __slots__ = ("nan", "pinf", "ninf", "r", "neg", "_fin")

    def __init__(self, nan: Any, pinf: Any, ninf: Any, r: Any, neg: Any) -> None:
        self.nan, self.pinf, self.ninf, self.r, self.neg = nan, pinf, ninf, r, neg
        self._fin = None

    @property
    def finite(self) -> Any:
        if self._fin is None:  # built once: z3 term construction dominates query building
            self._fin = z3.Not(z3.Or(self.nan, self.pinf, self.ninf))
        return self._fin

    def __repr__(self) -> str:
        return f"AVal(r={self.r})"


class ABool(StrictValue):
    __slots__ = ("b",)

    def __init__(self, b: Any) -> None:
        self.b = b

    def __repr__(self) -> str:
        return f"ABool({self.b})"


class AIn(StrictValue):
    """A raw input: a finite real of the input format (``r``) and its sign bit, or (where
    the theorem allows it: a parallel axis's inverse direction, 1/±0) an infinity."""

    __slots__ = ("r", "neg", "pinf", "ninf")

    def __init__(self, r: Any, neg: Any, pinf: Any = None, ninf: Any = None) -> None:
        self.r, self.neg = r, neg
        self.pinf = _FALSE if pinf is None else pinf
        self.ninf = _FALSE if ninf is None else ninf


def rounding_model(fmt: Format, rnd: Round, x: Any, r: Any, pinf: Any, ninf: Any, *,
                   flush: str, kind: str, precise: bool = False) -> Any:
    """The facts a result (pinf, ninf, finite r) of rounding the exact real x obeys.

    Args:
        flush: the flush mode in force (``zero`` or ``directed``; ignored without FTZ).
        kind: ``convert``, ``sub`` or ``mul`` (sub has the extra zero fact of IEEE).
        precise: add the (unneeded for proofs) error bounds, to steer searches.

    Returns a z3 formula. Each conjunct is a fact of IEEE 754 rounding (§4.3.2 directed
    rounding, §7.4 overflow) or of the flush rule, named as in proofs/.
    """
    om = _q(fmt.max_finite)          # Omega
    q = _q(fmt.min_positive)         # least positive value (least normal under FTZ)
    nrm = _q(fmt.min_normal)
    fin = z3.And(z3.Not(pinf), z3.Not(ninf))
    facts = [z3.Not(z3.And(pinf, ninf))]
    plain_ftz = fmt.ftz and flush == "zero"
    if rnd is Round.UP:
        facts += [pinf == (x > om), z3.Not(ninf)]                  # F2, §7.4
        if plain_ftz:
            # a tiny positive may be flushed to +0 < x: RTP >= x fails there (the
            # hazard robust's directed flush removes)
            direction = z3.Or(r >= x, z3.And(r == 0, x > 0, x < nrm))
        else:
            direction = r >= x                                       # F1
        facts.append(z3.Implies(fin, z3.And(direction, z3.Implies(x <= 0, r <= 0),  # F1 sign half
                                            r <= om, r >= -om)))
        # zero fact: RTP gives a zero only for x in (-q, 0] (or a flushed tiny positive)
        zero_ok = z3.And(x <= 0, x > -q)
        if plain_ftz:
            zero_ok = z3.Or(zero_ok, z3.And(x > 0, x < nrm))
    elif rnd is Round.DOWN:
        facts += [ninf == (x < -om), z3.Not(pinf)]
        if plain_ftz:
            direction = z3.Or(r <= x, z3.And(r == 0, x < 0, x > -nrm))
        else:
            direction = r <= x
        facts.append(z3.Implies(fin, z3.And(direction, z3.Implies(x >= 0, r >= 0),
                                            r <= om, r >= -om)))
        zero_ok = z3.And(x >= 0, x < q)
        if plain_ftz:
            zero_ok = z3.Or(zero_ok, z3.And(x < 0, x > -nrm))
    else:
        thr = _q(fmt.rne_overflow_threshold)
        facts += [pinf == (x >= thr), ninf == (x <= -thr)]          # §7.4 for RNE
        facts.append(z3.Implies(fin, z3.And(z3.Implies(x >= 0, r >= 0), z3.Implies(x <= 0, r <= 0),
                                            r <= om, r >= -om)))
        # RNE rounds to zero only values within half the least positive value (IEEE), or
        # anything below the least normal under FTZ (RNE always flushes to zero)
        zero_ok = z3.And(x < nrm, x > -nrm) if fmt.ftz else z3.And(x <= q / 2, x >= -q / 2)
    if kind == "sub" and not fmt.ftz:
        # IEEE with subnormals: a - b of format values is a multiple of q, so it is zero
        # only when exact, and then exact in every direction (no underflow to zero)
        zero_ok = x == 0
    facts.append(z3.Implies(z3.And(fin, r == 0), zero_ok))
    facts.append(z3.Implies(z3.And(fin, x == 0), r == 0))           # exact zeros are exact
    if precise:
        u = _q(Fraction(1, 2 ** fmt.frac_bits))
        absx = z3.If(x >= 0, x, -x)
        err = u * absx + (q if rnd is not Round.NEAREST else q / 2)
        if rnd is Round.NEAREST:
            err = u / 2 * absx + q / 2
        facts.append(z3.Implies(z3.And(fin, absx <= om), z3.And(r - x <= err, x - r <= err)))
    return z3.And(*facts)


class AbstractArith(Arith):
    """The abstract backend. Constraints accumulate in :attr:`constraints`.

    Args:
        fmt, sem, inputs: the format, hardware semantics and input format.
        precise: add error-bound axioms (for counterexample search, not for proofs).
        prefix: a name prefix for the fresh constants (several instances in one query).
    """

    EXACT = False
    VECTORISED = False
    SYMBOLIC = True
    NAME = "abstract"

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64, *, precise: bool = False, prefix: str = "v") -> None:
        super().__init__(fmt, sem, inputs)
        self.precise = precise
        self.prefix = prefix
        self.constraints: list[Any] = []
        #: the fresh results of rounded operations, in evaluation order (tests substitute
        #: concrete images for them)
        self.fresh: list[AVal] = []
        self._ids = itertools.count()
        self._qpos = _q(fmt.min_positive)
        self._om = _q(fmt.max_finite)
        # inputs of a format inside the target format convert exactly (RTN = RTP = x)
        self.exact_inputs = fmt.contains(inputs)

    # --- construction -------------------------------------------------------------------
    def _name(self, what: str) -> str:
        return f"{self.prefix}_{what}{next(self._ids)}"

    def fresh_value(self, what: str = "t") -> AVal:
        """An unconstrained well-formed value (used by the combine lemma)."""
        n = self._name(what)
        v = AVal(z3.Bool(n + "_nan"), z3.Bool(n + "_pinf"), z3.Bool(n + "_ninf"),
                 z3.Real(n), z3.Bool(n + "_neg"))
        self._well_formed(v)
        return v

    def _well_formed(self, v: AVal) -> None:
        fin, r = v.finite, v.r
        self.constraints += [
            z3.Not(z3.And(v.pinf, v.ninf)),
            z3.Implies(v.nan, z3.Not(z3.Or(v.pinf, v.ninf))),
            z3.Implies(v.pinf, z3.Not(v.neg)), z3.Implies(v.ninf, v.neg),
            z3.Implies(fin, z3.And(
                z3.Implies(r > 0, z3.Not(v.neg)), z3.Implies(r < 0, v.neg),
                # the value set has a gap around zero: a finite value is 0 or at least the
                # least positive value in magnitude (the least normal under FTZ)
                z3.Or(r == 0, r >= self._qpos, r <= -self._qpos),
                r <= self._om, r >= -self._om)),
        ]

    def fresh_input(self, what: str, may_be_inf: Any = None) -> AIn:
        """A free input value of the input format: finite, its magnitude at most Omega_in;
        or, where the z3 boolean ``may_be_inf`` holds, also +inf or -inf."""
        n = self._name(what)
        r, neg = z3.Real(n), z3.Bool(n + "_neg")
        om = _q(self.inputs.max_finite)
        self.constraints += [r <= om, r >= -om, z3.Implies(r > 0, z3.Not(neg)),
                             z3.Implies(r < 0, neg)]
        if self.inputs.min_positive > 0:
            q = _q(self.inputs.min_positive)
            # an input is zero or at least the input format's least positive value
            self.constraints.append(z3.Or(r == 0, r >= q, r <= -q))
        if may_be_inf is None:
            return AIn(r, neg)
        pinf, ninf = z3.Bool(n + "_pinf"), z3.Bool(n + "_ninf")
        # an infinite input: its r is a don't-care fixed to 0, its sign bit is its sign
        self.constraints += [z3.Not(z3.And(pinf, ninf)),
                             z3.Implies(z3.Or(pinf, ninf), z3.And(may_be_inf, r == 0)),
                             z3.Implies(pinf, z3.Not(neg)), z3.Implies(ninf, neg)]
        return AIn(r, neg, pinf, ninf)

    def _rounded(self, x: Any, rnd: Round, *, flush: str, kind: str, zero_neg: Any,
                 guard: Any = _TRUE) -> AVal:
        """A fresh result of rounding the exact real x; constrained only where ``guard``
        holds (the operands are finite: elsewhere x is meaningless)."""
        n = self._name(f"{kind}{rnd.value}")
        r, pinf, ninf, neg = z3.Real(n), z3.Bool(n + "_pinf"), z3.Bool(n + "_ninf"), z3.Bool(n + "_neg")
        v = AVal(_FALSE, pinf, ninf, r, neg)
        self._well_formed(v)
        self.fresh.append(v)
        model = rounding_model(self.fmt, rnd, x, r, pinf, ninf, flush=flush, kind=kind,
                               precise=self.precise)
        # the sign of a zero result: zero_neg when exact, else the sign of x (underflow
        # and flush keep the sign, IEEE §6.3 and the flush rule)
        zsign = z3.Implies(z3.And(v.finite, r == 0), neg == z3.If(x == 0, zero_neg, x < 0))
        self.constraints.append(z3.Implies(guard, z3.And(model, zsign)))
        return v

    # --- the basis ----------------------------------------------------------------------
    def input(self, x: Any) -> AIn:
        if isinstance(x, AIn):
            return x
        raise TypeError("abstract inputs are made with fresh_input()")

    def flag(self, p: Any) -> ABool:
        return p if isinstance(p, ABool) else ABool(p)

    def convert(self, x: AIn, *, rnd: Round) -> AVal:
        if not isinstance(x, AIn):
            raise TypeError("convert() takes a raw input")
        finite = z3.Not(z3.Or(x.pinf, x.ninf))
        if self.exact_inputs:
            # exact: the input is a format value (and an infinity converts to itself)
            return AVal(_FALSE, x.pinf, x.ninf, x.r, x.neg)
        fin = self._rounded(x.r, rnd, flush=self.sem.ftz_convert, kind="convert", zero_neg=x.neg,
                            guard=finite)
        # IEEE §5.4.2: converting an infinity is exact, with no exception
        return self._merge(_FALSE, finite, fin, x.pinf, x.ninf)

    def sub(self, a: AVal, b: AVal, *, rnd: Round) -> AVal:
        # IEEE §7.2: inf - inf of one sign is NaN; NaN propagates
        nan = z3.Or(a.nan, b.nan, z3.And(a.pinf, b.pinf), z3.And(a.ninf, b.ninf))
        both_fin = z3.And(a.finite, b.finite)
        # exact zero difference: +0, or -0 under RTN (§6.3); (-0) - (+0) = -0, (+0) - (-0) = +0
        a_zero, b_zero = z3.And(a.finite, a.r == 0), z3.And(b.finite, b.r == 0)
        zero_neg = z3.If(z3.And(a_zero, b_zero, a.neg != b.neg), a.neg,
                         _TRUE if rnd is Round.DOWN else _FALSE)
        fin = self._rounded(a.r - b.r, rnd, flush=self.sem.ftz_ops, kind="sub", zero_neg=zero_neg,
                            guard=both_fin)
        pinf = z3.And(z3.Not(nan), z3.Or(a.pinf, b.ninf))   # inf - finite, finite - (-inf): exact
        ninf = z3.And(z3.Not(nan), z3.Or(a.ninf, b.pinf))
        return self._merge(nan, both_fin, fin, pinf, ninf)

    def mul(self, a: AVal, b: AVal, *, rnd: Round) -> AVal:
        a_inf, b_inf = z3.Or(a.pinf, a.ninf), z3.Or(b.pinf, b.ninf)
        a_zero, b_zero = z3.And(a.finite, a.r == 0), z3.And(b.finite, b.r == 0)
        zero_inf = z3.Or(z3.And(a_inf, b_zero), z3.And(a_zero, b_inf))
        sign = z3.Xor(a.neg, b.neg)
        # IEEE §7.2: 0 * inf is NaN -- unless the multiplier defines it as a signed zero
        nan_zi = zero_inf if self.sem.zero_times_inf == "nan" else _FALSE
        nan = z3.Or(a.nan, b.nan, nan_zi)
        both_fin = z3.And(a.finite, b.finite)
        fin = self._rounded(a.r * b.r, rnd, flush=self.sem.ftz_ops, kind="mul", zero_neg=sign,
                            guard=both_fin)
        # a non-NaN product has the xor sign, zeros and infinities included
        self.constraints.append(z3.Implies(z3.And(both_fin, z3.Not(nan)), fin.neg == sign))
        inf = z3.And(z3.Not(nan), z3.Or(a_inf, b_inf), z3.Not(zero_inf))
        out = self._merge(nan, both_fin, fin, z3.And(inf, z3.Not(sign)), z3.And(inf, sign))
        if self.sem.zero_times_inf == "zero":
            zi = z3.And(z3.Not(a.nan), z3.Not(b.nan), zero_inf)
            out = AVal(out.nan, z3.And(out.pinf, z3.Not(zi)), z3.And(out.ninf, z3.Not(zi)),
                       z3.If(zi, z3.RealVal(0), out.r), z3.If(zi, sign, out.neg))
        return out

    def _merge(self, nan: Any, both_fin: Any, fin: AVal, pinf: Any, ninf: Any) -> AVal:
        """Combine the finite-operand result with the special-value cases."""
        inf_case = z3.And(z3.Not(nan), z3.Not(both_fin))
        return AVal(nan,
                    z3.If(nan, _FALSE, z3.If(both_fin, fin.pinf, pinf)),
                    z3.If(nan, _FALSE, z3.If(both_fin, fin.ninf, ninf)),
                    fin.r,
                    z3.If(inf_case, ninf, fin.neg))

    def neg(self, a: AVal) -> AVal:
        return AVal(a.nan, a.ninf, a.pinf, -a.r, z3.Not(a.neg))

    def lt(self, a: AVal, b: AVal) -> ABool:
        ordered = z3.And(z3.Not(a.nan), z3.Not(b.nan))
        return ABool(z3.And(ordered, z3.Or(z3.And(a.ninf, z3.Not(b.ninf)),
                                           z3.And(z3.Not(a.pinf), b.pinf),
                                           z3.And(a.finite, b.finite, a.r < b.r))))

    def le(self, a: AVal, b: AVal) -> ABool:
        ordered = z3.And(z3.Not(a.nan), z3.Not(b.nan))
        return ABool(z3.And(ordered, z3.Or(a.ninf, b.pinf, z3.And(a.finite, b.finite, a.r <= b.r))))

    def select(self, c: ABool, a: Any, b: Any) -> Any:
        if not isinstance(c, ABool):
            raise TypeError("select's condition must be a boolean of this backend")
        cb = c.b
        if isinstance(a, ABool) and isinstance(b, ABool):
            return ABool(z3.If(cb, a.b, b.b))
        if isinstance(a, AVal) and isinstance(b, AVal):
            return AVal(z3.If(cb, a.nan, b.nan), z3.If(cb, a.pinf, b.pinf),
                        z3.If(cb, a.ninf, b.ninf), z3.If(cb, a.r, b.r), z3.If(cb, a.neg, b.neg))
        raise TypeError("select needs two values or two booleans of this backend")

    def is_nan(self, a: AVal) -> ABool:
        return ABool(a.nan)

    def is_inf(self, a: AVal) -> ABool:
        return ABool(z3.Or(a.pinf, a.ninf))

    def is_zero(self, a: AVal) -> ABool:
        return ABool(z3.And(a.finite, a.r == 0))

    def sign_bit(self, a: AVal) -> ABool:
        return ABool(a.neg)

    def and_(self, p: ABool, q: ABool) -> ABool:
        return ABool(z3.And(p.b, q.b))

    def or_(self, p: ABool, q: ABool) -> ABool:
        return ABool(z3.Or(p.b, q.b))

    def not_(self, p: ABool) -> ABool:
        return ABool(z3.Not(p.b))

    def const(self, value: float) -> AVal:
        value = float(value)
        if value != value:
            return AVal(_TRUE, _FALSE, _FALSE, z3.RealVal(0), _FALSE)
        if value == float("inf"):
            return AVal(_FALSE, _TRUE, _FALSE, z3.RealVal(0), _FALSE)
        if value == float("-inf"):
            return AVal(_FALSE, _FALSE, _TRUE, z3.RealVal(0), _TRUE)
        neg = _TRUE if math.copysign(1.0, value) < 0 else _FALSE
        f = Fraction(value)
        if f != 0 and not _representable(f, self.fmt):
            raise InvalidParameter("constant", f"a value of {self.fmt.name}", value)
        return AVal(_FALSE, _FALSE, _FALSE, _q(f), neg)

    def const_bool(self, value: bool) -> ABool:
        return ABool(_TRUE if value else _FALSE)


def _representable(f: Fraction, fmt: Format) -> bool:
    a = abs(f)
    if a > fmt.max_finite or a < fmt.min_positive:
        return False
    e = a.numerator.bit_length() - a.denominator.bit_length()
    if Fraction(2) ** e > a:
        e -= 1
    qe = max(e, fmt.emin) - fmt.frac_bits
    return (a / Fraction(2) ** qe).denominator == 1
