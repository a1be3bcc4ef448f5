"""The exact answer: the slabs test in exact arithmetic on the binary64 inputs.

The definition is written once, :func:`exact_axis` and :func:`exact_hit`, over a tiny
*exact field* interface (``const``, ``sub``, ``mul``, ``lt``, ``le``, ``select``,
``and_``, ``or_``, ``not_``). It is interpreted by :class:`FractionField` (plain
``fractions.Fraction``, the scalar oracle) and by the prover's z3 real field, so the
theorem's exact side and the reference the estimator checks against are one definition.

The box is closed; a parallel axis (flagged, its inv_dir ignored) constrains nothing if
the origin is inside [lo, hi] and misses otherwise. With t1 = (lo - o) * inv and
t2 = (hi - o) * inv on a non-parallel axis, t_near = min(t1, t2), t_far = max(t1, t2),
and the ray hits iff ``max t_near <= min t_far`` and ``min t_far > 0``. No infinity is
needed: the test is "every axis is alive, and t_near_i <= t_far_j for every pair of
non-parallel axes".

>>> hit = exact_hit(FractionField(), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (1.0, -1.0, -1.0),
...                 (2.0, 1.0, 1.0), (False, False, False))
>>> hit
True
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any, Sequence


class FractionField:
    """The exact field on Python ``Fraction`` (the plain scalar oracle)."""

    def const(self, v: Any) -> Fraction:
        return Fraction(v)

    def sub(self, a: Fraction, b: Fraction) -> Fraction:
        return Fraction(a) - Fraction(b)

    def mul(self, a: Fraction, b: Fraction) -> Fraction:
        return Fraction(a) * Fraction(b)

    def lt(self, a: Fraction, b: Fraction) -> bool:
        return Fraction(a) < Fraction(b)

    def le(self, a: Fraction, b: Fraction) -> bool:
        return Fraction(a) <= Fraction(b)

    def select(self, c: bool, a: Any, b: Any) -> Any:
        return a if c else b

    def and_(self, p: bool, q: bool) -> bool:
        return bool(p) and bool(q)

    def or_(self, p: bool, q: bool) -> bool:
        return bool(p) or bool(q)

    def not_(self, p: bool) -> bool:
        return not p


def exact_axis(fd: Any, origin: Any, inv_dir: Any, lo: Any, hi: Any,
               parallel: Any) -> tuple[Any, Any, Any]:
    """One axis in exact arithmetic: (t_near, t_far, alive).

    ``alive`` is the axis's own necessary condition for a hit: for a parallel axis the
    origin lies in [lo, hi]; otherwise t_far > 0 (the slab is not wholly behind the
    origin). t_near/t_far are meaningful only on a non-parallel axis.
    """
    t1 = fd.mul(fd.sub(lo, origin), inv_dir)
    t2 = fd.mul(fd.sub(hi, origin), inv_dir)
    t_near = fd.select(fd.lt(t2, t1), t2, t1)
    t_far = fd.select(fd.lt(t2, t1), t1, t2)
    inside = fd.and_(fd.le(lo, origin), fd.le(origin, hi))
    alive = fd.select(parallel, inside, fd.lt(fd.const(0), t_far))
    return t_near, t_far, alive


def exact_hit(fd: Any, origin: Sequence[Any], inv_dir: Sequence[Any], p_min: Sequence[Any],
              p_max: Sequence[Any], parallel: Sequence[Any]) -> Any:
    """HIT in exact arithmetic (closed box): every axis alive and the intervals overlap."""
    k = len(origin)
    ax = [exact_axis(fd, origin[i], inv_dir[i], p_min[i], p_max[i], parallel[i]) for i in range(k)]
    out = ax[0][2]
    for i in range(1, k):
        out = fd.and_(out, ax[i][2])
    for i in range(k):
        for j in range(k):
            if i != j:
                ok = fd.or_(fd.or_(parallel[i], parallel[j]), fd.le(ax[i][0], ax[j][1]))
                out = fd.and_(out, ok)
    return out


def exact_hit_scalar(origin: Sequence[float], inv_dir: Sequence[float], p_min: Sequence[float],
                     p_max: Sequence[float], parallel: Sequence[bool]) -> bool:
    """The plain-Fraction reference of one vector."""
    return bool(exact_hit(FractionField(), [Fraction(x) for x in origin],
                          [Fraction(x) if not p else Fraction(0) for x, p in zip(inv_dir, parallel)],
                          [Fraction(x) for x in p_min], [Fraction(x) for x in p_max],
                          [bool(p) for p in parallel]))
