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

:func:`exact_hits` is the same test for many vectors at once, fast: a binary64 filter with
rigorous error bounds decides almost every vector, and the rest are evaluated by
:func:`exact_hit` itself over :class:`MpqField` (gmpy2 rationals). Tests check it equal to
:func:`exact_hit_scalar` (plain ``Fraction``).
"""

from __future__ import annotations

from fractions import Fraction
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from raabb.eft import two_prod  # also imported from here by raabb.vectors

if TYPE_CHECKING:
    from raabb.vectors import Vectors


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


class MpqField(FractionField):
    """The exact field on gmpy2 rationals (the same semantics, several times faster)."""

    def __init__(self) -> None:
        import gmpy2
        self._mpq = gmpy2.mpq

    def const(self, v: Any) -> Any:
        return self._mpq(v)

    def sub(self, a: Any, b: Any) -> Any:
        return a - b

    def mul(self, a: Any, b: Any) -> Any:
        return a * b

    def lt(self, a: Any, b: Any) -> bool:
        return a < b

    def le(self, a: Any, b: Any) -> bool:
        return a <= b


def exact_hit_mpq(origin: Sequence[float], inv_dir: Sequence[float], p_min: Sequence[float],
                  p_max: Sequence[float], parallel: Sequence[bool]) -> bool:
    """:func:`exact_hit_scalar` over gmpy2 rationals (a parallel axis's inv_dir is ignored)."""
    fd = MpqField()
    q = fd.const
    return bool(exact_hit(fd, [q(x) for x in origin],
                          [q(x) if not p else q(0) for x, p in zip(inv_dir, parallel)],
                          [q(x) for x in p_min], [q(x) for x in p_max],
                          [bool(p) for p in parallel]))


#: |fl(fl(lo - o) * inv) - (lo - o) * inv| <= REL_ERR * |t| + ABS_ERR: two roundings of
#: relative error 2^-53 each, plus one underflow of at most 2^-1075 (the bound is taken
#: relative to the computed t, with a factor 2 to spare)
REL_ERR = 2.0**-51
ABS_ERR = 2.0**-1073
#: a pair is decided when the computed gap exceeds the sum of the two t-values' margins,
#: GAP_REL * |t| + GAP_ABS for an inexact t (four times REL_ERR/ABS_ERR, which also covers
#: the rounding of the gap and of the margins) and 0 for an exact one
GAP_REL = 4 * REL_ERR
GAP_ABS = 8 * ABS_ERR
#: t-values at least this large go to the exact path (the gap could overflow)
T_LIMIT = 2.0**1020


# --- error-free transformations (binary64, numpy) -------------------------------------------
def two_prod_valid(x: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Where Dekker's product is exact: no overflow in the split, no underflow of e."""
    return (np.abs(x) < 2.0**995) & (np.abs(y) < 2.0**995) & (np.abs(p) >= 2.0**-960)


def sub_is_exact(x: np.ndarray, y: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Whether s = fl(x - y) is exact: Knuth's TwoSum error of x + (-y) is zero (false
    where s overflowed: the error is then NaN)."""
    bp = s - x
    ap = s - bp
    return ((x - ap) + (-y - bp)) == 0


def mul_is_exact(x: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Whether p = fl(x * y) is exact: a zero factor, or a zero Dekker error where valid."""
    _, e = two_prod(x, y)
    return (x == 0) | (y == 0) | (two_prod_valid(x, y, p) & (e == 0))


def _filter(o: np.ndarray, inv: np.ndarray, lo: np.ndarray, hi: np.ndarray, par: np.ndarray,
            *, find_exact: bool) -> tuple[np.ndarray, np.ndarray]:
    """(decided, hit) per row by the binary64 filter; see :func:`exact_hits`."""
    with np.errstate(all="ignore"):
        a = lo - o
        b = hi - o
        pos = inv > 0
        # alive, exactly: a parallel axis needs the origin inside the closed slab; any other
        # needs t_far > 0, i.e. hi > o (inv > 0) or lo < o (inv < 0)
        alive = np.where(par, (lo <= o) & (o <= hi), np.where(pos, b > 0, a < 0)).all(axis=1)
        near_d, far_d = np.where(pos, a, b), np.where(pos, b, a)
        t_near = near_d * inv
        t_far = far_d * inv
        m_near = np.abs(t_near) * GAP_REL + GAP_ABS
        m_far = np.abs(t_far) * GAP_REL + GAP_ABS
        if find_exact:
            # an exact t has no error: its margin is 0, so exact ties are decided too
            near_x = np.where(pos, sub_is_exact(lo, o, a), sub_is_exact(hi, o, b))
            far_x = np.where(pos, sub_is_exact(hi, o, b), sub_is_exact(lo, o, a))
            m_near = np.where(near_x & mul_is_exact(near_d, inv, t_near), 0.0, m_near)
            m_far = np.where(far_x & mul_is_exact(far_d, inv, t_far), 0.0, m_far)
        big = (~par & ~((np.abs(t_near) < T_LIMIT) & (np.abs(t_far) < T_LIMIT))).any(axis=1)
        # rigorous enclosures: the margins are 4x the error, which covers these roundings
        # (below T_LIMIT nothing overflows); a parallel axis constrains nothing
        near_up = np.where(par, -np.inf, t_near + m_near)
        far_down = np.where(par, np.inf, t_far - m_far)
        near_down = np.where(par, -np.inf, t_near - m_near).max(axis=1)
        far_up = np.where(par, np.inf, t_far + m_far).min(axis=1)
    # hit: t_near_i <= t_far_j for every pair i != j (the pair i = j holds exactly, since
    # lo <= hi, and is left out: on a flat box its enclosures overlap)
    sure_hit = np.ones(len(o), bool)
    for j in range(3):
        others = np.maximum(near_up[:, (j + 1) % 3], near_up[:, (j + 2) % 3])
        sure_hit &= others <= far_down[:, j]
    # miss: some pair fails. max t_near > min t_far is enough: its two axes differ, as
    # near_down_i <= t_near_i <= t_far_i <= far_up_i on every axis
    sure_miss = near_down > far_up
    decided = ~alive | (~big & (sure_hit | sure_miss))
    return decided, alive & ~big & sure_hit


def exact_hits(vectors: "Vectors", *, return_undecided: bool = False):
    """The exact HIT of every vector (bool (n,)), as :func:`exact_hit` defines it.

    A binary64 filter decides almost every vector. Per non-parallel axis, a = fl(lo - o)
    and b = fl(hi - o) have the exact signs of lo - o and hi - o (a difference of binary64
    values rounds to zero only if it is zero), so whether the axis is alive (t_far > 0) and
    which of t1, t2 is the near one are decided exactly: t_near = a*inv and t_far = b*inv
    if inv > 0, the other way round if inv < 0 (equal when lo = hi). Since
    t_near_i <= t_far_i on every axis, the pairwise condition is max t_near <= min t_far,
    which the filter decides where enclosures of the t-values (:data:`GAP_REL` margins)
    do not overlap. A second pass over the undecided rows gives exact t-values (zero
    TwoSum/Dekker residuals) a zero margin, which decides exact ties. Near-ties, and
    t-values beyond :data:`T_LIMIT`, go to :func:`exact_hit_mpq` (gmpy2 rationals).

    Rows left to the rationals (seed 0): ``uniform`` 0 of 10^6, ``raabb`` 0 of 10^6,
    ``hard`` 30,747 of 200,000 (15 %: its grazing rays and flat boxes are near-ties built
    on purpose, and reciprocals near 2^1023 give t-values beyond :data:`T_LIMIT`).

    Args:
        vectors: the vectors (assumed valid: see :meth:`Vectors.validate`).
        return_undecided: also return how many vectors went to the rationals.
    """
    o, inv, lo, hi, par = (vectors.origin, vectors.inv_dir, vectors.box_min, vectors.box_max,
                           vectors.parallel)
    decided, out = _filter(o, inv, lo, hi, par, find_exact=False)
    rest = np.flatnonzero(~decided)
    if len(rest):
        d2, h2 = _filter(o[rest], inv[rest], lo[rest], hi[rest], par[rest], find_exact=True)
        out[rest[d2]] = h2[d2]
        rest = rest[~d2]
    for r in rest:
        out[r] = exact_hit_mpq(o[r], inv[r], lo[r], hi[r], par[r])
    if return_undecided:
        return out, len(rest)
    return out
