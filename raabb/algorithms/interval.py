"""The interval slabs test of Chatzianastasiou & Constantinides (FPL 2018), and variants.

One definition, :func:`interval_axis`, parametrised by ``variant``:

``authors``
    What the authors' MPFR C model computes (their repository, and the paper's text):
    in the negative direction with the origin beyond the box maximum,
    ``txmin = RTN(sub2 * idUP)``.
``printed``
    The paper's printed pseudocode, which uses ``sub1 * idUP`` in that branch. Over the
    reals already this overestimates t_min (proofs/ N3 fails): a false miss at every width.
``robust``
    ``authors`` with the two smallest changes that make it provable whatever the
    hardware semantics (NaN policy of min/max, 0*inf, flush-to-zero mode):

    1. *Non-strict origin split* (``x1LOW >= x0UP``, ``x0LOW >= x2UP``). With the strict
       split, an origin exactly on the slab (x1LOW = x0UP, so sub1 = 0) and a reciprocal
       whose RTP bound overflowed (idUP = +inf) give ``0 * inf = NaN`` as t_near; it is
       harmless only if the min/max units ignore NaN. With ``>=`` that case multiplies by
       the finite idLOW instead (proofs/ L6): no NaN on an axis the ray can hit.
       Removes the counterexamples in ``tests/cases.py`` named ``nan-propagate-*``.
    2. *Directed flush*, only where the datapath flushes to zero (an elaboration-time
       choice, like a generate parameter of the RTL: it depends on ``fmt`` and ``sem``,
       never on a value): a zero result of a directed operation whose sign says it may
       have been flushed from a tiny value on the unsafe side is replaced by the least
       normal of that sign (RTP: +0 -> +2^emin; RTN: -0 -> -2^emin). This restores
       RTP(x) >= x and RTN(x) <= x under plain flush-to-zero (proofs/ F1). Converters get
       it when ``sem.ftz_convert == "zero"``, subtractors and multipliers when
       ``sem.ftz_ops == "zero"``; with IEEE subnormals or directed flush it is not needed
       and not built (it would only widen exact zeros: measured +10..18 % false hits at
       E8, M = 1..10 on ``uniform``, from origins in the same rounding cell as a face).
       Removes ``ftz-*`` counterexamples (a tiny reciprocal flushed to +0 takes the wrong
       branch, and t_max = 0 fails the strict t_max > 0).
``ge`` / ``nudge``
    Each change of ``robust`` alone, so the estimator can price them separately
    (``nudge`` applies the directed flush everywhere, whatever the semantics).
"""

from __future__ import annotations

from raabb.arith import Arith, AxisInput, Round, Slab

D, U = Round.DOWN, Round.UP
VARIANTS = ("authors", "printed", "robust", "ge", "nudge")


def _directed_flush(ar: Arith, v, rnd: Round, exact_zero=None):
    """Change 2 of ``robust``: a zero that may stand for a tiny value on the unsafe side
    becomes the least normal of that side.

    RTP must not return less than the exact value. A +0 from RTP is an exact zero or a
    flushed tiny positive, so it becomes +2^emin (>= either). A -0 from RTP comes from a
    negative value and is already >= it. Mirror image for RTN and -0. ``exact_zero``
    (equal operands of a subtraction, a zero factor of a product) marks zeros that are
    exact and keeps them; a converter's zero cannot be told from a flushed tiny input, so
    it is widened (sound, a few false hits).
    """
    least = ar.const(float(ar.fmt.min_normal))
    zero = ar.is_zero(v)
    if exact_zero is not None:
        # a zero the operands make exact (a - a, or a zero factor) was not flushed
        zero = ar.and_(zero, ar.not_(exact_zero))
    if rnd is U:
        unsafe_zero = ar.and_(zero, ar.not_(ar.sign_bit(v)))
        return ar.select(unsafe_zero, least, v)
    unsafe_zero = ar.and_(zero, ar.sign_bit(v))
    return ar.select(unsafe_zero, ar.neg(least), v)


def interval_axis(ar: Arith, a: AxisInput, *, variant: str = "authors") -> Slab:
    """One axis of the interval test. Lemma names refer to proofs/no_false_miss.md."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")
    non_strict = variant in ("robust", "ge")
    # robust builds the directed flush only where the datapath flushes to zero
    plain_flush = ar.fmt.ftz and variant == "robust"
    nudge_cvt = variant == "nudge" or (plain_flush and ar.sem.ftz_convert == "zero")
    nudge_ops = variant == "nudge" or (plain_flush and ar.sem.ftz_ops == "zero")

    def cvt(x, rnd):
        v = ar.convert(x, rnd=rnd)
        return _directed_flush(ar, v, rnd) if nudge_cvt else v

    def sub(x, y, rnd):
        v = ar.sub(x, y, rnd=rnd)
        # x - y is exactly zero iff x == y (both finite here or the result is not zero)
        return _directed_flush(ar, v, rnd, ar.eq(x, y)) if nudge_ops else v

    def mul(x, y, rnd):
        v = ar.mul(x, y, rnd=rnd)
        return _directed_flush(ar, v, rnd, ar.or_(ar.is_zero(x), ar.is_zero(y))) if nudge_ops else v

    # Phase 1: every input becomes an interval [RTN, RTP] (L1). The box needs only its
    # outer bounds: x1LOW <= x1 and x2UP >= x2. A binary64 input beyond Omega gives
    # RTN = -inf or RTP = +inf (IEEE §7.4); RTN never gives +inf, RTP never -inf.
    x0_lo, x0_up = cvt(a.origin, D), cvt(a.origin, U)
    x1_lo, x2_up = cvt(a.lo, D), cvt(a.hi, U)
    id_lo, id_up = cvt(a.inv_dir, D), cvt(a.inv_dir, U)

    # Phase 2: the two subtractions, directed outward (L2, F1): sub1 <= x1 - x0 and
    # sub2 >= x2 - x0. They cannot be NaN: RTN never gives +inf and RTP never -inf, so
    # inf - inf of one sign cannot occur (L2). An exact zero is -0 under RTN (IEEE §6.3).
    sub1 = sub(x1_lo, x0_up, D)
    sub2 = sub(x2_up, x0_lo, U)

    # Phase 4 decisions. idUP > 0 <=> id > 0 for a non-zero binary64 id (L3: RTP keeps
    # the sign of a positive value; a tiny negative id gives idUP = -0, and -0 > 0 is
    # false, so the negative branch is taken -- correctly).
    pos = ar.gt(id_up, ar.const(0.0))
    if non_strict:
        beyond_min = ar.ge(x1_lo, x0_up)   # robust change 1 (L6)
        beyond_max = ar.ge(x0_lo, x2_up)
    else:
        beyond_min = ar.gt(x1_lo, x0_up)   # origin surely below the slab
        beyond_max = ar.gt(x0_lo, x2_up)   # origin surely above the slab

    # Phase 3: the multiplications (N1..N6). All candidates are computed, as in the RTL's
    # 18 multipliers; the muxes below pick.
    # positive direction
    t_far_pos = mul(sub2, id_up, U)          # N5: sub2 > 0 under hyp, so times the upper id
    t_near_below = mul(sub1, id_lo, D)       # N1: sub1 >= 0 when the origin is below
    # N2: sub1 <= 0 otherwise, so the upper id gives the lower product. Here a strict
    # split lets sub1 = 0 meet idUP = +inf: 0 * inf = NaN (or 0, per sem.zero_times_inf);
    # the fold decides what a NaN t_near does (sem.nan_minmax).
    t_near_inside_pos = mul(sub1, id_up, D)
    # negative direction (id < 0, so the larger difference gives the smaller t)
    t_far_neg = mul(sub1, id_lo, U)          # N6: sub1 < 0 and idLOW < 0 under hyp
    if variant == "printed":
        t_near_above = mul(sub1, id_up, D)   # the printed pseudocode (N3 fails)
    else:
        t_near_above = mul(sub2, id_up, D)   # N3: sub2 <= 0 when the origin is above
    t_near_inside_neg = mul(sub2, id_lo, D)  # N4: sub2 >= 0, idLOW may be -inf: NaN as N2

    t_near = ar.select(pos, ar.select(beyond_min, t_near_below, t_near_inside_pos),
                       ar.select(beyond_max, t_near_above, t_near_inside_neg))
    t_far = ar.select(pos, t_far_pos, t_far_neg)

    # Parallel axis (L8): miss if the origin is surely outside the slab; otherwise the
    # axis constrains nothing (the RTL skips it in the fold): t-values -inf / +inf.
    outside = ar.or_(ar.lt(x0_up, x1_lo), ar.gt(x0_lo, x2_up))
    par = a.parallel
    return Slab(t_near=ar.select(par, ar.const(float("-inf")), t_near),
                t_far=ar.select(par, ar.const(float("inf")), t_far),
                miss=ar.and_(par, outside))
