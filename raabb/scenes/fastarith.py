"""The scene's fast path: the numpy backend without its special-value machinery.

:class:`RangeArith` is :class:`~raabb.backends.numpy.NumpyArith` with ``convert``, ``sub``
and ``mul`` replaced by the constant-shift rounding kernel alone: no range test per lane,
no general path. It is exact -- bit for bit the same as ``NumpyArith`` -- under one
precondition, which :func:`raabb.scenes.effects.analyse` establishes for a batch of box
tests before this class is used on it (``tests/test_scenes.py`` checks both):

    every operand is finite, and every exact result is zero or has a magnitude in
    [2^emin, 2^emax] (for E = 11 and p >= 27 also within Dekker's domain).

Why the kernel is exact there. Inside one binade of normal binary64 numbers the format's
grid is "the int64 patterns whose low ``sh = 52 - M`` bits are zero" (the format's normal
range lies inside binary64's, E <= 11). The exact result is a binary64 ``s`` (convert, and
products of p <= 26 bits) or an unevaluated pair ``s + e`` with ``|e| <= ulp(s)/2`` exact
(Knuth's TwoSum; Dekker's TwoProduct for p >= 27). With the pattern ``m`` of ``s``:

* round toward zero is ``m & ~mask``; away from zero is ``(m + mask + [|X| > |s|]) & ~mask``
  after ``m -> m - [|X| < |s|]``; a carry into the next binade gives its power of two, which
  is on the grid; the sign bit rides along, so RTP is "away" for positive and "toward" for
  negative lanes (RTN is computed as -RTP(-X), which is also IEEE's sign rule for exact
  zeros of a difference);
* nearest-even is ``(m' + half - 1 + (odd | sticky)) & ~mask`` with ``m' = m - [|X| < |s|]``:
  the exact value lies in [m', m' + 1) pattern units and ``sticky`` says it is not m';
* zeros: ``s = +-0`` has ``e = 0`` and every formula returns it unchanged;
* nothing overflows (results <= 2^emax) and nothing is subnormal (results >= 2^emin).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from raabb.eft import two_prod

from raabb.arith import Round
from raabb.backends.numpy import NIn, NumpyArith, NVal
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

I64 = np.int64
F64 = np.float64
SIGN = I64(-(1 << 63))
UP, DOWN, NEAREST = Round.UP, Round.DOWN, Round.NEAREST


class RangeArith(NumpyArith):
    """``NumpyArith`` for batches without special values (see the module docstring).

    The comparisons, selects, predicates, constants and min/max are ``NumpyArith``'s.
    Using it outside the precondition gives wrong results silently: callers decide with
    :func:`raabb.scenes.effects.analyse` first.
    """

    NAME = "numpy-range"

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64) -> None:
        super().__init__(fmt, sem, inputs)
        self._sh = sh = 52 - fmt.frac_bits
        self._mask = I64((1 << sh) - 1)
        self._notmask = I64(~((1 << sh) - 1))
        self._half_m1 = I64((1 << (sh - 1)) - 1) if sh else I64(0)
        self._exact_products = fmt.precision <= 26     # p x p bits fit in 53

    # --- kernels ---------------------------------------------------------------------------
    def _exact(self, x: np.ndarray, rnd: Round) -> np.ndarray:
        """Round binary64 values (exact results) to the grid."""
        bs = np.ascontiguousarray(x, dtype=F64).view(I64)
        if not self._sh:
            return bs.view(F64).copy()
        if rnd is NEAREST:
            t = np.right_shift(bs, self._sh)
            np.bitwise_and(t, I64(1), out=t)           # the last kept bit: ties to even
            np.add(t, self._half_m1, out=t)
        else:
            t = np.right_shift(bs, 63)                 # -1 on negative lanes, 0 on positive
            np.bitwise_and(t, self._mask, out=t)       # RTN: away from zero on negative lanes
            if rnd is UP:
                np.bitwise_xor(t, self._mask, out=t)   # RTP: away from zero on positive lanes
        np.add(t, bs, out=t)
        np.bitwise_and(t, self._notmask, out=t)
        return t.view(F64)

    def _sticky(self, s: np.ndarray, e: np.ndarray, rnd: Round) -> np.ndarray:
        """Round X = s + e (s = fl64(X), e exact) to the grid; ``rnd`` is UP or NEAREST."""
        bs = s.view(I64)
        if rnd is UP:
            pe = np.greater(e, 0.0).astype(I64)        # [X > s]
            neg = np.right_shift(bs, 63)               # -1 / 0
            u = np.add(pe, self._mask)                 # positive: m + mask + [X > s]
            np.bitwise_and(u, np.invert(neg), out=u)
            np.subtract(u, np.bitwise_and(pe, neg), out=u)  # negative: m - [X > s]
            np.add(u, bs, out=u)
            np.bitwise_and(u, self._notmask, out=u)
            return u.view(F64)
        if not self._sh:
            return s.copy()                            # M = 52: fl64 is the format's RNE
        nz = np.not_equal(e, 0.0)                      # the sticky bit
        dec = np.less(np.bitwise_xor(e.view(I64), bs), 0)
        np.logical_and(dec, nz, out=dec)               # |X| < |s|
        mp = np.subtract(bs, dec, dtype=I64)           # m'
        t = np.right_shift(mp, self._sh)
        np.bitwise_and(t, I64(1), out=t)
        np.bitwise_or(t, nz, out=t)                    # odd | sticky
        np.add(t, self._half_m1, out=t)
        np.add(t, mp, out=t)
        np.bitwise_and(t, self._notmask, out=t)
        return t.view(F64)

    # --- the basis -------------------------------------------------------------------------
    def convert(self, x: NIn, *, rnd: Round) -> NVal:
        if not isinstance(x, NIn):
            raise TypeError("convert() takes a raw input (ar.input(x)), not a format value")
        key = ("range", self.fmt, rnd)
        hit = x._cache.get(key)
        if hit is None:
            hit = x._cache[key] = self._exact(x.a, rnd)
        return NVal(hit)

    def sub(self, a: NVal, b: NVal, *, rnd: Round) -> NVal:
        if rnd is DOWN:
            # RTN(a - b) = -RTP(b - a); also IEEE's -0 for an exact zero under RTN
            return NVal(np.negative(self._sub(b.a, a.a, UP)))
        return NVal(self._sub(a.a, b.a, rnd))

    def _sub(self, x: np.ndarray, y: np.ndarray, rnd: Round) -> np.ndarray:
        s = np.subtract(x, y)                          # Knuth's TwoSum: x - y = s + e
        z = np.subtract(s, x)
        e = np.subtract(x, np.subtract(s, z))
        np.subtract(e, np.add(y, z), out=e)
        return self._sticky(s, e, rnd)

    def mul(self, a: NVal, b: NVal, *, rnd: Round) -> NVal:
        x, y = np.broadcast_arrays(a.a, b.a)
        p = np.multiply(x, y)
        if self._exact_products:
            return NVal(self._exact(p, rnd))           # p is exact: no error term
        e = _dekker_error(x, y, p)
        if rnd is DOWN:
            # RTN(X) = -RTP(-X); the zero of a product keeps the xor of the signs either way
            return NVal(np.negative(self._sticky(np.negative(p), np.negative(e), UP)))
        return NVal(self._sticky(p, e, rnd))


def _dekker_error(x: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """e = x*y - p exactly (raabb.eft.two_prod's error; p is fl(x*y)), in its domain."""
    return two_prod(x, y)[1]


def arith_for(fast: bool, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS) -> Any:
    """The backend for a batch: :class:`RangeArith` if the analysis allows, else NumpyArith."""
    return (RangeArith if fast else NumpyArith)(fmt, sem)
