"""Which floating-point effects a scene's box tests can meet at a format, and why.

The box test is interpreted once more, by :class:`ProbeArith`: a backend whose values are
*summaries* of a whole batch of tests -- "may be zero", the least and the greatest
non-zero magnitude, "may be infinite", "may be NaN" -- and whose booleans are three-valued
(may be true / may be false). The summaries of the inputs come from the value ranges of
the rays actually generated (per ray type and axis: origin coordinates and reciprocal
directions) and of the BVH's boxes. Running the algorithm on them bounds every
intermediate of every lane, whatever the data-dependent selects do (a select of unknown
condition is the union of its operands), so constants the algorithm injects (robust's
least normal, the fold's infinities) are covered too.

The effects, decided at each operation:

``reciprocal overflow``
    converting an inverse direction: RTP/RNE give inf, RTN gives Omega, iff |id| > Omega
    (RNE: |id| >= (2 - 2^-(M+1)) 2^emax; flagged from |id| > 2^emax).
``overflow``
    a coordinate, difference or t-value whose exact magnitude may exceed 2^emax (the
    rounded value may then be Omega or inf).
``underflow``
    an exact non-zero result below 2^emin: a subnormal (``subnormals = "ieee"``) or a
    flush (``"ftz"``, reported as ``flush-to-zero``). A non-zero difference of two format
    values is a multiple of the quantum 2^(floor(log2 m) - M) of the smaller non-zero
    magnitude m in play, which bounds differences away from zero.
``NaN from 0*inf``
    a multiplication whose operands may be a zero and an infinity.
``non-finite operand``
    an infinity or NaN reaching a subtraction or multiplication (a consequence of the
    above; listed so the fast path's precondition is explicit).

Rounding moves a magnitude by at most a factor 1 +- 2^-M (p = M + 1 bits, no under- or
overflow) and never across a power of two (powers of two in range are format values and
rounding is monotone). The bounds' own float64 arithmetic rounds outward: an inexact
product, sum or difference of bounds moves one ulp the safe way (exactness is checked
with ``fractions.Fraction``), so exact boundary cases such as 2^emin * 1 stay exact.

A batch with none of these effects satisfies the precondition of
:class:`raabb.scenes.fastarith.RangeArith`: every operand finite, every result zero or of
magnitude in [2^emin, 2^emax] (for E = 11 and p >= 27 also inside Dekker's binary64 domain,
:data:`DEKKER_MAX` / :data:`DEKKER_MIN`), where rounding is the constant-shift kernel alone.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from typing import Any

import numpy as np

from raabb.arith import Algorithm, Arith, Round, StrictValue, ray_box
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

#: Dekker's product (p >= 27) splits operands by bit patterns: both below 2^995 and the
#: product above 2^-960 keep every partial product and the error term exact in binary64
DEKKER_MAX = 2.0**995
DEKKER_MIN = 2.0**-960

EFFECTS = ("reciprocal overflow", "overflow", "underflow", "NaN from 0*inf",
           "non-finite operand", "fast-kernel domain")


class PVal(StrictValue):
    """A summary of many values: may be zero, the non-zero magnitudes lie in the union of
    the intervals ``ivs`` (at most :data:`MAX_INTERVALS`, disjoint, sorted), may be
    infinite, may be NaN. ``tag`` names the input a converted value came from."""

    __slots__ = ("zero", "ivs", "inf", "nan", "tag")

    def __init__(self, zero: bool, ivs: list[tuple[float, float]], inf: bool, nan: bool,
                 tag: str = "") -> None:
        self.zero, self.ivs, self.inf, self.nan, self.tag = zero, _merge(ivs), inf, nan, tag

    @property
    def nonzero(self) -> bool:
        return bool(self.ivs)

    @property
    def lo(self) -> float:
        return self.ivs[0][0] if self.ivs else math.inf

    @property
    def hi(self) -> float:
        return self.ivs[-1][1] if self.ivs else 0.0

    def __repr__(self) -> str:
        iv = " u ".join(f"[{a:.3g}, {b:.3g}]" for a, b in self.ivs)
        return f"PVal(zero={self.zero}, {iv or '{}'}, inf={self.inf}, nan={self.nan})"


#: intervals kept per summary; beyond, the closest neighbours are merged (a cover)
MAX_INTERVALS = 8


def _merge(ivs: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted(ivs):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    while len(out) > MAX_INTERVALS:
        k = min(range(len(out) - 1), key=lambda i: out[i + 1][0] / out[i][1])
        out[k][1] = out[k + 1][1]
        del out[k + 1]
    return [(a, b) for a, b in out]


class PBool(StrictValue):
    """A three-valued boolean: may be true ``t``, may be false ``f``."""

    __slots__ = ("t", "f")

    def __init__(self, t: bool, f: bool) -> None:
        self.t, self.f = t, f


def _down(x: float, exact: Fraction) -> float:
    """x if it equals ``exact``, else the next float64 toward zero (x is a rounding of it)."""
    return x if Fraction(x) == exact else math.nextafter(x, 0.0)


def _up(x: float, exact: Fraction) -> float:
    return x if Fraction(x) == exact else math.nextafter(x, math.inf)


def mul_down(a: float, b: float) -> float:
    """A float64 <= a * b (a, b >= 0, finite): the product, or one ulp below if inexact."""
    return _down(a * b, Fraction(a) * Fraction(b))


def mul_up(a: float, b: float) -> float:
    p = a * b
    return p if math.isinf(p) else _up(p, Fraction(a) * Fraction(b))


def sub_down(a: float, b: float) -> float:
    """A float64 <= a - b (a >= b >= 0)."""
    return _down(a - b, Fraction(a) - Fraction(b))


def add_up(a: float, b: float) -> float:
    p = a + b
    return p if math.isinf(p) else _up(p, Fraction(a) + Fraction(b))


def floor_log2(x: float) -> int:
    """floor(log2 x) for a positive finite float64, exactly."""
    return math.frexp(x)[1] - 1


def ceil_log2(x: float) -> int:
    m, e = math.frexp(x)
    return e - 1 if m == 0.5 else e


def summarize(x: np.ndarray, tag: str = "") -> PVal:
    """The summary of an array of binary64 values (one interval: [min, max] magnitude)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    a = np.abs(x)
    fin = np.isfinite(x)
    nz = a[fin & (a != 0)]
    ivs = [(float(nz.min()), float(nz.max()))] if len(nz) else []
    return PVal(bool((a == 0).any()), ivs, bool(np.isinf(x).any()), bool(np.isnan(x).any()), tag)


def _union(a: PVal, b: PVal) -> PVal:
    return PVal(a.zero or b.zero, a.ivs + b.ivs, a.inf or b.inf, a.nan or b.nan,
                a.tag if a.tag == b.tag else "")


class ProbeArith(Arith):
    """Interprets an algorithm over batch summaries and records the effects met.

    ``events`` maps each effect of :data:`EFFECTS` to the reasons found (empty: the
    effect cannot occur on inputs within the summaries).
    """

    NAME = "probe"

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64) -> None:
        super().__init__(fmt, sem, inputs)
        self.u = 2.0 ** -fmt.frac_bits
        self.emin = 2.0 ** fmt.emin
        self.emax = 2.0 ** fmt.emax
        self.dekker = fmt.exp_bits == 11 and fmt.precision >= 27
        self.events: dict[str, list[str]] = {e: [] for e in EFFECTS}

    def _note(self, effect: str, why: str) -> None:
        if why not in self.events[effect]:
            self.events[effect].append(why)

    def _rounded(self, zero: bool, ivs: list[tuple[float, float]], inf: bool, nan: bool,
                 what: str, tag: str = "") -> PVal:
        """Check exact non-zero magnitudes ``ivs`` against the format; summarise their
        rounding."""
        out = []
        for lo_x, hi_x in _merge(ivs):
            if lo_x < self.emin:
                self._note("underflow", f"{what}: |exact| may be {lo_x:.3g} < 2^{self.fmt.emin}")
                zero = True
            if hi_x > self.emax:
                effect = "reciprocal overflow" if tag == "inv_dir" else "overflow"
                self._note(effect, f"{what}: |exact| may be {hi_x:.3g} > 2^{self.fmt.emax}")
                inf = True
            if self.dekker and (hi_x > DEKKER_MAX or lo_x < DEKKER_MIN):
                self._note("fast-kernel domain", f"{what}: outside [2^-960, 2^995]")
            # rounding moves a magnitude by a factor 1 +- 2^-M at most, is monotone, and
            # powers of two in range are format values: it never crosses one, so the
            # result stays within [2^floor(log2 lo), 2^ceil(log2 hi)]
            if lo_x > 0:
                lo_r = max(mul_down(lo_x, 1 - self.u), 2.0 ** floor_log2(lo_x))
            else:
                lo_r = 0.0
            lo_r = lo_r if lo_x >= self.emin else min(lo_r, float(self.fmt.min_positive))
            hi_r = min(mul_up(hi_x, 1 + self.u), 2.0 ** ceil_log2(hi_x) if hi_x > 0 else 0.0,
                       float(self.fmt.max_finite))
            out.append((lo_r, max(hi_r, lo_r)))
        return PVal(zero, out, inf, nan, tag)

    # --- inputs --------------------------------------------------------------------------
    def input(self, x: Any) -> PVal:
        if not isinstance(x, PVal):
            raise TypeError("the probe takes summaries (effects.summarize) as inputs")
        return x

    def flag(self, p: Any) -> PBool:
        if isinstance(p, PBool):
            return p
        a = np.asarray(p, dtype=bool)
        return PBool(bool(a.any()), bool((~a).any()))

    # --- the basis -----------------------------------------------------------------------
    def convert(self, x: PVal, *, rnd: Round) -> PVal:
        what = f"convert({x.tag or 'input'})"
        return self._rounded(x.zero, x.ivs, x.inf, x.nan, what, x.tag)

    def convert_recip(self, x: PVal, *, rnd: Round) -> PVal:
        """The ray direction 1/x (woo): magnitudes [a, b] become [1/b, 1/a] (outward in
        float64), a zero gives infinity and an infinity zero; then the converter. The
        constant-shift kernels have no reciprocal, so such a design is never fast."""
        self._note("fast-kernel domain", "convert_recip: the fast kernels have no reciprocal")
        ivs, inf = [], x.inf or x.zero
        limit = Fraction(2) ** 1024                  # beyond binary64: 1/x is inf there
        for a, b in x.ivs:
            lo_q, hi_q = 1 / Fraction(b), 1 / Fraction(a)
            if lo_q >= limit:
                inf = True
                continue
            lo = _down(float(lo_q), lo_q)
            if hi_q >= limit:
                inf, hi = True, float(np.finfo(np.float64).max)
            else:
                hi = _up(float(hi_q), hi_q)
            ivs.append((lo, max(lo, hi)))
        return self._rounded(x.inf, ivs, inf, x.nan, f"convert_recip({x.tag or 'input'})", "dir")

    def _operands(self, op: str, a: PVal, b: PVal) -> None:
        for v in (a, b):
            if v.inf or v.nan:
                self._note("non-finite operand",
                           f"{op}: an operand may be {'NaN' if v.nan else 'infinite'}")

    def sub(self, a: PVal, b: PVal, *, rnd: Round) -> PVal:
        self._operands("sub", a, b)
        nan = a.nan or b.nan or (a.inf and b.inf)
        inf = a.inf or b.inf
        pa = a.ivs + ([(0.0, 0.0)] if a.zero else [])
        pb = b.ivs + ([(0.0, 0.0)] if b.zero else [])
        zero = False
        ivs = []
        for la, ha in pa:
            for lb, hb in pb:
                hi = ha + hb
                if hi == 0:
                    zero = True                   # 0 - 0
                    continue
                # a non-zero difference of format values is a multiple of the quantum of
                # the smaller non-zero magnitude
                m = min(x for x in (la, lb) if x > 0)
                lo = 2.0 ** (floor_log2(m) - self.fmt.frac_bits)
                hi = add_up(ha, hb)
                if lb > ha or la > hb:
                    # disjoint: |a - b| >= ||a| - |b||
                    lo = max(lo, sub_down(lb, ha) if lb > ha else sub_down(la, hb))
                else:
                    zero = True                     # overlapping magnitudes: a - b may be 0
                ivs.append((lo, hi))
        return self._rounded(zero, ivs, inf, nan, "sub")

    def mul(self, a: PVal, b: PVal, *, rnd: Round) -> PVal:
        self._operands("mul", a, b)
        zi = (a.zero and b.inf) or (a.inf and b.zero)
        if zi:
            self._note("NaN from 0*inf", "mul: a zero operand may meet an infinite one")
        nan = a.nan or b.nan or (zi and self.sem.zero_times_inf == "nan")
        inf = (a.inf and (b.nonzero or b.inf)) or (b.inf and (a.nonzero or a.inf))
        zero = a.zero or b.zero
        if self.dekker and max(a.hi, b.hi) > DEKKER_MAX:
            self._note("fast-kernel domain", "mul: an operand above 2^995")
        ivs = [(mul_down(la, lb), mul_up(ha, hb)) for la, ha in a.ivs for lb, hb in b.ivs]
        return self._rounded(zero, ivs, inf, nan, "mul")

    def neg(self, a: PVal) -> PVal:
        return a

    def lt(self, a: PVal, b: PVal) -> PBool:
        return PBool(True, True)

    def le(self, a: PVal, b: PVal) -> PBool:
        return PBool(True, True)

    def select(self, c: PBool, a: Any, b: Any) -> Any:
        if isinstance(a, PBool):
            if c.t and c.f:
                return PBool(a.t or b.t, a.f or b.f)
            return a if c.t else b
        if c.t and c.f:
            return _union(a, b)
        return a if c.t else b

    def is_nan(self, a: PVal) -> PBool:
        return PBool(a.nan, True)

    def is_inf(self, a: PVal) -> PBool:
        return PBool(a.inf, a.zero or a.nonzero or a.nan)

    def is_zero(self, a: PVal) -> PBool:
        return PBool(a.zero, a.nonzero or a.inf or a.nan)

    def sign_bit(self, a: PVal) -> PBool:
        return PBool(True, True)

    def and_(self, p: PBool, q: PBool) -> PBool:
        return PBool(p.t and q.t, p.f or q.f)

    def or_(self, p: PBool, q: PBool) -> PBool:
        return PBool(p.t or q.t, p.f and q.f)

    def not_(self, p: PBool) -> PBool:
        return PBool(p.f, p.t)

    def const(self, value: float) -> PVal:
        return summarize(np.array([value]))

    def const_bool(self, value: bool) -> PBool:
        return PBool(bool(value), not value)


@dataclasses.dataclass
class Ranges:
    """Per-axis value ranges of a batch of box tests (the inputs of :class:`ProbeArith`).

    ``origin``, ``inv_dir``: rays; ``box``: the BVH's node bounds (min and max alike).
    ``parallel[i]``: whether some ray of the batch is parallel to axis i (inv_dir ignored
    there); those rays are left out of ``inv_dir``.
    """

    origin: list[PVal]
    inv_dir: list[PVal]
    box: list[PVal]
    parallel: list[bool]
    n_rays: int

    @classmethod
    def of(cls, origin: np.ndarray, inv_dir: np.ndarray, parallel: np.ndarray,
           box_lo: np.ndarray, box_hi: np.ndarray) -> "Ranges":
        o = [summarize(origin[:, i], "origin") for i in range(3)]
        inv = [summarize(inv_dir[~parallel[:, i], i], "inv_dir") for i in range(3)]
        box = [summarize(np.concatenate([box_lo[:, i], box_hi[:, i]]), "box") for i in range(3)]
        return cls(o, inv, box, [bool(parallel[:, i].any()) for i in range(3)], len(origin))

    def describe(self) -> list[str]:
        out = []
        for name, vals in (("origin", self.origin), ("inv_dir", self.inv_dir), ("box", self.box)):
            parts = []
            for ax, v in zip("xyz", vals):
                if not v.nonzero:
                    parts.append(f"{ax}: {'0' if v.zero else '-'}")
                else:
                    parts.append(f"{ax}: [{v.lo:.3g}, {v.hi:.3g}]{' or 0' if v.zero else ''}")
            out.append(f"|{name}| " + ", ".join(parts))
        return out


@dataclasses.dataclass
class Analysis:
    """The effects a batch can meet at a format, each with its reasons."""

    fmt: Format
    algorithm: str
    events: dict[str, list[str]]

    @property
    def effects(self) -> list[str]:
        """The effects that may occur (``underflow`` spelled by the subnormal mode)."""
        out = []
        for e in EFFECTS:
            if self.events[e]:
                out.append(("flush-to-zero" if self.fmt.ftz else "subnormals")
                           if e == "underflow" else e)
        return out

    @property
    def fast(self) -> bool:
        """No effect can occur: the constant-shift kernels (RangeArith) are exact here."""
        return not any(self.events.values())


def analyse(alg: Algorithm, fmt: Format, ranges: Ranges,
            sem: Semantics = DEFAULT_SEMANTICS) -> Analysis:
    """Run ``alg`` over the summaries of ``ranges`` at ``fmt``; return the effects met.

    Rays with a parallel axis make the analysis include that axis's parallel flag and
    an inverse direction of +-inf (1/+-0 in binary64, what the scene feeds the RTL there).
    """
    ar = ProbeArith(fmt, sem)
    inv = []
    for i in range(3):
        v = ranges.inv_dir[i]
        if ranges.parallel[i]:
            v = PVal(v.zero, v.ivs, True, v.nan, v.tag)
        inv.append(v)
    par = [PBool(p, True) for p in ranges.parallel]
    ray, box = ray_box(ar, ranges.origin, inv, ranges.box, ranges.box, par)
    alg.intersects(ar, ray, box)
    return Analysis(fmt, alg.name, ar.events)
