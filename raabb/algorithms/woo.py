"""Woo's candidate-plane ray/box test on intervals: the authors' second method.

Source: A. Woo, "Fast Ray-Box Intersection", Graphics Gems (A. Glassner, ed.), Academic
Press, 1990, pp. 395-396; in the interval style of ``Fast_Ray_Box_Intersection.c`` in
constantinides/RAABB (``Intersect_LowPrec``), the authors' MPFR model of it beside the
slabs test of FPL 2018.

Woo's algorithm, per axis: the candidate plane is the box's minimum if the origin is below
it (LEFT), its maximum if above (RIGHT), else none (MIDDLE). An origin inside on every axis
is a hit. Otherwise ``maxT[i] = (plane[i] - origin[i]) / dir[i]`` for each axis with a
plane; the largest is where the ray enters the box if it hits; a negative largest is a
miss; else the hit point's other coordinates ``origin[j] + maxT * dir[j]`` must lie in the
box. It uses both the reciprocal ``1/d`` (for maxT) and the direction ``d`` itself (for
the hit point): raabb's ray carries ``inv_dir``, so the direction is its reciprocal,
:meth:`~raabb.arith.Arith.convert_recip` (a per-ray precomputation, as the authors' 53-bit
``mpfr_div(divx, one, xd)``; here in reverse: the reference takes ``inv_dir`` as exact).

This definition (sound: no false miss by construction, at every format and semantics the
engines name). Every input becomes an interval [RTN, RTP]; the box is taken at its outer
bounds B' = [x1LOW, x2UP] (as the authors do: their planes are x1LOW and x2UP), so the
test is Woo's on B', which contains the box:

1. Quadrants: *surely below* x0UP < x1LOW, *surely above* x0LOW > x2UP, else MIDDLE (the
   origin may be inside). No axis surely outside: HIT (the authors' ``inside``). A
   parallel axis (raabb's flag) surely outside: MISS; a parallel axis never has a plane.
2. maxT per planed axis on intervals, the plane and the operands picked by muxes:
   below: [RTN(sub_lo * idLOW), RTP(sub_up * idUP)], above: [RTN(sub_up * idUP),
   RTP(sub_lo * idLOW)], with sub_lo = RTN(plane - x0UP), sub_up = RTP(plane - x0LOW). These
   are bounds of the exact maxT' (the time the exact ray crosses the plane of B') whenever
   the exact test says HIT: a hit from below needs d > 0, from above d < 0 (the signs the
   products assume). A NaN bound (0 * inf) becomes -inf (lower) / +inf (upper), so the
   max units' NaN policy does not matter. MIDDLE axes: -inf, as Woo's "no plane".
3. T_LOW = max(lower bounds, +0), T_UP = max(upper bounds): the exact t' = max maxT' is in
   [T_LOW, T_UP] (max is monotone; t' > 0 on a hit). MISS if T_UP < 0 (Woo's maxT < 0).
4. The hit-point check on **every** axis j with no parallel flag: [RTN(x0LOW + p_lo),
   RTP(x0UP + p_up)] must meet [x1LOW, x2UP], with p_up = RTP(t * dUP), t = T_UP if dUP >= 0
   else T_LOW, and p_lo = RTN(t * dLOW), t = T_LOW if dLOW >= 0 else T_UP (t >= 0).

Why no false miss (the lemma a proof needs): if the exact ray hits the box at some
h > 0, then every surely-outside axis has 0 < maxT'_i <= h, so 0 < t' <= h; on every
axis the exact coordinate at t' lies in B' (between the plane, or the origin, and the
coordinate at h, by convexity), or, on an axis whose origin is outside B' but not
surely so, the interval's upper end is >= x0UP >= x1LOW (mirror: lower end <= x2UP)
while the other end is bounded by the coordinate at h. So step 4 passes on every axis,
and step 3 does not reject. The exact Woo test skips the coordinate of the plane's own
axis (it is on the plane); checking it too costs one coordinate more per test but needs
no choice of *which* axis holds the max, so the authors' disagreement of the UP and LOW
selections (below) cannot arise, and it can only reject non-hits.

Datapath choices, each built only where the datapath needs it (an elaboration-time choice,
like ``robust``): where the format flushes subnormals with plain flush
(``sem.ftz_convert`` / ``sem.ftz_ops == "zero"``) a directed result that may have been
flushed on the unsafe side is replaced by the least normal of its sign (``robust``'s
directed flush); the phase-1 converter (``sem.convert == "phase1"``), whose +0 also
stands for a tiny *negative* input, has every zero widened to the least normal on the
unsafe side; with ``sem.overflow == "inf"`` a directed result that overflowed to the
unsafe infinity (RTN to +inf, RTP to -inf) from finite operands becomes +-Omega.
Signed zeros: only values are compared (-0 = +0); NaN: step 2 removes NaN from the
t-bounds; a NaN coordinate compares false, so it never rejects (the safe side).
No constant depends on M: the only constants are 0, +-inf, the least normal and Omega.

A literal transcription of ``Intersect_LowPrec`` (kept here as notes, not shipped):

* the plane flags x/y/z are set by both the UP and the LOW max selections, so two may be
  set at once; the ``if (x) .. else if (y)`` chain then checks the coordinates for the
  first one (only a false-hit question: by the lemma above every axis passes on a hit);
* ``divxUP`` and ``divyUP`` are never rounded to the precision (``divzUP`` is rounded
  twice), so two of the six reciprocal bounds stay at 53 bits;
* the hit point's upper product uses ``finalmaxTLOW * ydUP`` whenever ``ydLOW <= 0``,
  also when ``ydLOW`` is +0 and ``ydUP`` > 0 (a tiny positive direction): then it is not an
  upper bound -- the only unsound step we found;
* MIDDLE / zero-direction axes get maxT = -100000, a finite sentinel an exact maxT can
  be below (harmless: such a maxT is negative, a miss either way);
* ``Intersect_HighPrec``, their reference, itself rounds (``divx`` = RTP(1/xd), sums to
  nearest): raabb's reference is exact (raabb/reference.py).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from raabb.algorithms.interval import _directed_flush
from raabb.arith import Arith, Box, Ray, Round

D, U = Round.DOWN, Round.UP


class _Ops:
    """The directed operations with the safety fixes the semantics need (module docstring)."""

    def __init__(self, ar: Arith) -> None:
        self.ar = ar
        plain = ar.fmt.ftz
        self.flush_cvt = plain and ar.sem.ftz_convert == "zero"
        self.flush_ops = plain and ar.sem.ftz_ops == "zero"
        self.clamp = ar.sem.overflow == "inf"
        # the phase-1 converter gives +0 for -0, +0 and every tiny input of either sign
        self.phase1 = ar.sem.convert == "phase1"

    def _overflow(self, v: Any, rnd: Round, *operands: Any) -> Any:
        """overflow="inf": RTN to +inf (RTP to -inf) from finite operands -> +Omega (-Omega)
        (no operands: a converted input, finite on a non-parallel axis)."""
        ar = self.ar
        if not self.clamp:
            return v
        finite = ar.all_(*(ar.is_finite(x) for x in operands))
        # +-Omega, or (FloPoCo's E = 11, whose Omega is beyond binary64, where constants
        # live) the largest format value binary64 holds: below any overflowed exact value
        m = ar.fmt.frac_bits
        om = ar.const(float(min(ar.fmt.max_finite, Fraction(2 ** (m + 1) - 1, 2 ** m) * 2 ** 1023)))
        if rnd is D:
            bad = ar.and_(finite, ar.and_(ar.is_inf(v), ar.not_(ar.sign_bit(v))))
            return ar.select(bad, om, v)
        bad = ar.and_(finite, ar.and_(ar.is_inf(v), ar.sign_bit(v)))
        return ar.select(bad, ar.neg(om), v)

    def cvt(self, x: Any, rnd: Round, *, recip: bool = False) -> Any:
        ar = self.ar
        v = ar.convert_recip(x, rnd=rnd) if recip else ar.convert(x, rnd=rnd)
        v = self._overflow(v, rnd)
        if self.phase1:
            # a +0 may stand for a tiny value of either sign: widen it on the unsafe side
            least = ar.const(float(ar.fmt.min_normal))
            return ar.select(ar.is_zero(v), least if rnd is U else ar.neg(least), v)
        return _directed_flush(ar, v, rnd) if self.flush_cvt else v

    def sub(self, a: Any, b: Any, rnd: Round) -> Any:
        ar = self.ar
        v = ar.sub(a, b, rnd=rnd)
        v = self._overflow(v, rnd, a, b)
        return _directed_flush(ar, v, rnd, ar.eq(a, b)) if self.flush_ops else v

    def add(self, a: Any, b: Any, rnd: Round) -> Any:
        return self.sub(a, self.ar.neg(b), rnd)              # negation is exact

    def mul(self, a: Any, b: Any, rnd: Round) -> Any:
        ar = self.ar
        v = ar.mul(a, b, rnd=rnd)
        v = self._overflow(v, rnd, a, b)
        if self.flush_ops:
            v = _directed_flush(ar, v, rnd, ar.or_(ar.is_zero(a), ar.is_zero(b)))
        return v


def woo(ar: Arith, ray: Ray, box: Box) -> Any:
    """Woo's candidate-plane test on intervals (module docstring: steps 1-4)."""
    op = _Ops(ar)
    ninf, pinf, zero = ar.const(float("-inf")), ar.const(float("inf")), ar.const(0.0)
    axes = []
    for i, name in enumerate("xyz"):
        ar.note(f"axis {name}")
        o, inv, par = ray.origin[i], ray.inv_dir[i], ray.parallel[i]
        # step 1: inputs as intervals; the box at its outer bounds B'
        x0_lo, x0_up = op.cvt(o, D), op.cvt(o, U)
        x1_lo, x2_up = op.cvt(box.p_min[i], D), op.cvt(box.p_max[i], U)
        id_lo, id_up = op.cvt(inv, D), op.cvt(inv, U)
        d_lo, d_up = op.cvt(inv, D, recip=True), op.cvt(inv, U, recip=True)
        below = ar.lt(x0_up, x1_lo)                 # the origin surely below B' (LEFT)
        above = ar.gt(x0_lo, x2_up)                 # surely above (RIGHT)
        outside = ar.or_(below, above)
        planed = ar.and_(outside, ar.not_(par))     # a parallel axis has no plane
        # step 2: maxT on the plane, operands muxed by the quadrant
        plane = ar.select(below, x1_lo, x2_up)
        sub_lo = op.sub(plane, x0_up, D)            # <= plane - x0
        sub_up = op.sub(plane, x0_lo, U)            # >= plane - x0
        # below (hit: d > 0): sub >= 0, id > 0; above (hit: d < 0): sub <= 0, id < 0
        t_lo = op.mul(ar.select(below, sub_lo, sub_up), ar.select(below, id_lo, id_up), D)
        t_up = op.mul(ar.select(below, sub_up, sub_lo), ar.select(below, id_up, id_lo), U)
        t_lo = ar.select(ar.or_(ar.not_(planed), ar.is_nan(t_lo)), ninf, t_lo)
        t_up = ar.select(ar.not_(planed), ninf, ar.select(ar.is_nan(t_up), pinf, t_up))
        axes.append(dict(x0_lo=x0_lo, x0_up=x0_up, x1_lo=x1_lo, x2_up=x2_up, d_lo=d_lo,
                         d_up=d_up, par=par, outside=outside, t_lo=t_lo, t_up=t_up))
    ar.note("combine")
    # step 3: the largest maxT, as an interval (no NaN here: step 2 removed it)
    t_low, t_upp = zero, ninf
    for a in axes:
        t_low = ar.select(ar.gt(a["t_lo"], t_low), a["t_lo"], t_low)
        t_upp = ar.select(ar.gt(a["t_up"], t_upp), a["t_up"], t_upp)
    ahead = ar.not_(ar.lt(t_upp, zero))             # Woo: maxT < 0 is a miss
    # step 4: the hit point on every non-parallel axis against B'
    on_box = ar.const_bool(True)
    par_miss = ar.const_bool(False)
    for a in axes:
        p_up = op.mul(ar.select(ar.ge(a["d_up"], zero), t_upp, t_low), a["d_up"], U)
        p_lo = op.mul(ar.select(ar.ge(a["d_lo"], zero), t_low, t_upp), a["d_lo"], D)
        c_up = op.add(a["x0_up"], p_up, U)
        c_lo = op.add(a["x0_lo"], p_lo, D)
        # NaN compares false: a NaN coordinate never rejects (the safe side)
        off = ar.or_(ar.lt(c_up, a["x1_lo"]), ar.gt(c_lo, a["x2_up"]))
        on_box = ar.and_(on_box, ar.or_(a["par"], ar.not_(off)))
        par_miss = ar.or_(par_miss, ar.and_(a["par"], a["outside"]))
    inside = ar.not_(ar.any_(*(a["outside"] for a in axes)))   # Woo: origin inside -> hit
    return ar.and_(ar.not_(par_miss), ar.or_(inside, ar.and_(ahead, on_box)))
