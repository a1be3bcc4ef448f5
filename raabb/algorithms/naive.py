"""The plain slabs test in the format, rounding to nearest everywhere.

Kay & Kajiya's slabs method with reciprocals, as a float pipeline of the format would
compute it: no intervals, no directed rounding. Rounding can move t_min above t_max for
a ray that grazes the box, and underflow can flush a t-value to zero: false misses
(``tests/cases.py`` keeps literal ones).
"""

from __future__ import annotations

from raabb.arith import Arith, AxisInput, Round, Slab

N = Round.NEAREST


def naive_axis(ar: Arith, a: AxisInput) -> Slab:
    """One axis: t1 = (lo - o) * inv, t2 = (hi - o) * inv, both rounded to nearest."""
    x0 = ar.convert(a.origin, rnd=N)
    x1 = ar.convert(a.lo, rnd=N)
    x2 = ar.convert(a.hi, rnd=N)
    inv = ar.convert(a.inv_dir, rnd=N)  # |inv| beyond the RNE threshold becomes +-inf
    t1 = ar.mul(ar.sub(x1, x0, rnd=N), inv, rnd=N)  # 0 * inf (origin on the face,
    t2 = ar.mul(ar.sub(x2, x0, rnd=N), inv, rnd=N)  # inv overflowed) is NaN per sem
    # min/max units: a NaN t1 or t2 is handled as sem.nan_minmax says
    t_near = ar.min(t1, t2)
    t_far = ar.max(t1, t2)
    outside = ar.or_(ar.lt(x0, x1), ar.gt(x0, x2))
    par = a.parallel
    return Slab(t_near=ar.select(par, ar.const(float("-inf")), t_near),
                t_far=ar.select(par, ar.const(float("inf")), t_far),
                miss=ar.and_(par, outside))
