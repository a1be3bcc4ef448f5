"""The vectorised estimator: numpy, bit-exact with the gmpy2 model for every format.

Every value of every format (E <= 11, M <= 52) is a binary64, so values are float64
arrays. An operation computes its exact result as an unevaluated pair and rounds that
pair once into the format:

``X = (-1)^neg * (S + eps) * 2^k``, with ``S`` a binary64, ``eps`` exact and
``|eps| <= ulp(S)/2``; the rounding only needs the sign ``r`` of ``|X| - S*2^k``.

* convert: ``S = x``, ``eps = 0``.
* sub: Knuth's TwoSum gives ``s = fl(a - b)`` and the exact error (valid with gradual
  underflow; an overflowing or intermediate-overflowing TwoSum is redone on ``a/2, b/2``,
  which is exact there because both operands are then >= 2^969).
* mul: the mantissas of ``frexp`` (in [0.5, 1)) are multiplied with Dekker's TwoProduct,
  so the exponent ``k = ka + kb`` may lie far outside binary64's range (E >= 10).

Rounding ``(S, r, k)`` to the format works on the int64 bit pattern ``m`` of ``S``:
inside one binade of binary64 the format's grid is "clear the low ``sh`` bits", with
``sh = 52 - M + max(0, emin - exponent)`` (FTZ: ``sh = 52 - M``, unbounded exponent).
``m' = m - [r < 0]`` and the sticky bit ``[r != 0]`` place the exact value in
``[m', m' + 1)``: truncation, ``(m' + mask + sticky) & ~mask`` (up) and
``(m' + half - 1 + (odd | sticky)) & ~mask`` (nearest-even) are then exact, also when
a carry crosses into the next binade. Values below half the least subnormal quantum
(``sh >= 53``), overflow (IEEE 754 §7.4) and the FTZ flush are classes of their own.

Two paths compute this. :func:`_general_*` handles every lane, for every format and
semantics (frexp-normalised, per-lane ``sh``). The fast paths of :class:`NumpyArith`
apply where ``sh`` is one constant: a cheap test on the binary64 result's exponent
field (two reductions) picks the lanes (usually all) where the fast formula is provably
the same, and the rest (subnormals, huge, tiny, NaN, inf; zeros where they may hide an
underflow) go through the general path. Tests check both paths against gmpy2 bit for
bit (``paths="general"`` forces the general one).

Shortcuts that change no result: every value carries magnitude bounds (``NVal.bounds``,
from the statistics of its inputs) that can prove, for a whole array, that a difference
is exact in binary64 (no TwoSum) or that every lane is inside the fast range (no test);
a product rounded in two directions is computed once (memoised on its operands, with
the Dekker splits); each input is gathered and analysed once for both directions.

**Datapath semantics** (:class:`~raabb.formats.Semantics`): ``overflow="inf"`` is a
property of the grid (:func:`_grid`), used where the general path clamps an overflow (the
fast paths never overflow toward zero: their ranges end below the top binade, or, at
E = 11, a carry into the infinity pattern is the away-from-zero overflow both policies
agree on); ``zero_sign="rne"`` re-signs exact zero differences under RTN
(:meth:`NumpyArith.sub`); ``convert="phase1"`` is :func:`_phase1_convert`.

**FloPoCo's E = 11 range** holds values no binary64 holds: the binade [2^1024, 2^1025)
and, at M = 52, the odd multiples of 2^-1075 in [2^-1023, 2^-1022). The fast paths leave
both binades to the general path, which writes :data:`ESCAPE` (a NaN with a payload) for
such a result; :class:`NumpyArith` records the lanes that produced one
(:attr:`NumpyArith.escaped`), and :func:`raabb.run.decide` decides those vectors again
with the gmpy2 model. Every other lane is exact as usual.

Allocation: an operation allocates its result and a few temporaries. With glibc's
default thresholds, arrays of 256 KiB and more are mmapped or trimmed away when freed,
and every new one page-faults (measured: decide() on 32768-vector chunks ran at 5.6
instead of 7.5 M tests/s, 65536-vector chunks at 4.6 instead of 7.2; no change at
16384); the first :class:`NumpyArith` therefore raises glibc's trim and mmap
thresholds (:func:`tune_allocator`; set ``RAABB_NO_MALLOPT=1`` to keep the defaults).
It changes no result.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import platform
import struct
from typing import Any

import numpy as np

from raabb.eft import two_prod, two_sum
from raabb.arith import Arith, Round, StrictValue
from raabb.errors import InvalidParameter
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

I64 = np.int64
F64 = np.float64
U64 = np.uint64
ABS = I64((1 << 63) - 1)          # everything but the sign bit
FRAC = I64((1 << 52) - 1)         # the 52 fraction bits
_ONE = I64(1)


def _k(v: Any, dtype: Any = I64) -> np.ndarray:
    """A 0-d array constant: ufuncs take it faster than a Python or numpy scalar."""
    return np.array(v, dtype=dtype)


ABS_A, ONE_A, S63 = _k(ABS), _k(1), _k(63)
ZERO_F = _k(0.0, F64)
SPLIT_ADD, SPLIT_MASK = _k(1 << 26), _k(~((1 << 27) - 1))
UP, DOWN, NEAREST = Round.UP, Round.DOWN, Round.NEAREST


# --- the allocator ------------------------------------------------------------------------
_TUNED = False


def tune_allocator() -> bool:
    """Keep freed memory in the heap (glibc ``mallopt``) so new arrays do not page-fault.

    Raises ``M_TRIM_THRESHOLD`` to 512 MiB and ``M_MMAP_THRESHOLD`` to 32 MiB (the
    largest glibc accepts). Results are unchanged; peak memory is what it was, but up to
    512 MiB of freed memory may stay with the process. Does nothing (and returns False)
    off glibc or with ``RAABB_NO_MALLOPT=1``.
    """
    global _TUNED
    if _TUNED:
        return True
    if os.environ.get("RAABB_NO_MALLOPT", "") not in ("", "0"):
        return False
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3
    ok = mallopt(m_mmap_threshold, 32 << 20) == 1 and mallopt(m_trim_threshold, 512 << 20) == 1
    _TUNED = bool(ok)
    return _TUNED


# --- values -------------------------------------------------------------------------------
class NVal(StrictValue):
    """Format values: ``a`` is a float64 ndarray, shape (n,) or 0-d (constants).

    Treated as immutable: derived arrays (the Dekker split, products with other values)
    are memoised on it, keyed by the other operand (which the memo keeps alive).
    """

    __slots__ = ("a", "_memo", "bounds")

    def __init__(self, a: np.ndarray, bounds: tuple[int, int] | None = None) -> None:
        # ufuncs return numpy scalars for 0-d input
        self.a = a if type(a) is np.ndarray and a.dtype == F64 else np.asarray(a, dtype=F64)
        self._memo: dict | None = None
        #: (lo, hi): every lane is +-0 or finite with 2^lo <= |v| <= 2^hi (ZEROS: only
        #: zeros); None: unknown. Lets an operation prove its fast path covers every lane.
        self.bounds = bounds

    def memo(self) -> dict:
        if self._memo is None:
            self._memo = {}
        return self._memo

    def split(self) -> tuple[np.ndarray, np.ndarray]:
        """(hi, lo) with a = hi + lo, hi of <= 26 significant bits, |lo| <= 2^26 units in
        the last place of a (so lo has <= 26 bits): the pattern rounded to a multiple of
        2^27 (ties away; a carry into the exponent is a correct rounding up)."""
        memo = self.memo()
        hit = memo.get("split")
        if hit is None:
            hi = np.add(self.a.view(I64), SPLIT_ADD, out=np.empty(self.a.shape, I64))
            np.bitwise_and(hi, SPLIT_MASK, out=hi)
            hi = hi.view(F64)
            with np.errstate(all="ignore"):
                hit = memo["split"] = (hi, np.subtract(self.a, hi))
        return hit

    def __repr__(self) -> str:
        return f"NVal({self.a!r})"


class NBool(StrictValue):
    """Booleans: ``a`` is a bool ndarray, shape (n,) or 0-d."""

    __slots__ = ("a",)

    def __init__(self, a: np.ndarray) -> None:
        self.a = np.asarray(a, dtype=bool)

    def __repr__(self) -> str:
        return f"NBool({self.a!r})"


ZEROS = (1 << 30, -(1 << 30))      # the bounds of an array of zeros
#: the bit pattern (sign cleared) of the NaN that stands for a FloPoCo E = 11 value no
#: binary64 holds (module docstring); a lane holding it is decided again by gmpy2
ESCAPE_BITS = 0x7FF80000E5CA9E11
ESCAPE = np.array(ESCAPE_BITS, I64).view(F64)[()]


def _bounds_union(p: tuple[int, int] | None, q: tuple[int, int] | None
                  ) -> tuple[int, int] | None:
    if p is None or q is None:
        return None
    return min(p[0], q[0]), max(p[1], q[1])


def _rounded_bounds(g: "_Grid", lo: int, hi: int) -> tuple[int, int] | None:
    """The bounds of the rounded values of exact magnitudes in [2^lo, 2^hi] (or zero):
    rounding keeps a non-zero result >= 2^lo (2^lo is on the grid, or every non-zero
    result is above it) and <= 2^hi, except that a magnitude below the least positive
    value may become that value; None if the result may overflow to inf."""
    hi = max(hi, g.e_minpos)
    if g.escapes and (hi > 1023 or lo < -1022):
        return None       # FloPoCo E = 11: the lane may hold ESCAPE (not a finite binary64)
    return (lo, hi) if hi <= g.emax else None


def _exponents(least: float, top: float) -> tuple[int, int]:
    """(floor(log2 least), ceil(log2 top)) of positive finite floats."""
    m, e = math.frexp(top)
    return math.frexp(least)[1] - 1, e - 1 if m == 0.5 else e


class NIn(StrictValue):
    """A raw binary64 input array; only ``convert`` accepts it.

    It is treated as immutable: conversions of it are cached on it (keyed by format,
    flush mode and direction), since a test converts each input in two directions.
    """

    __slots__ = ("a", "_cache")

    def __init__(self, a: np.ndarray) -> None:
        self.a = a
        self._cache: dict = {}

    def __repr__(self) -> str:
        return f"NIn({self.a!r})"


# --- per-format constants -----------------------------------------------------------------
class _Grid:
    """Constants of one format for the rounding kernels (see the module docstring)."""

    def __init__(self, fmt: Format, overflow: str = "ieee") -> None:
        self.fmt = fmt
        #: every overflow gives infinity (Semantics.overflow == "inf", FloPoCo)
        self.ovf_inf = overflow == "inf"
        self.M = fmt.frac_bits
        self.E = fmt.exp_bits
        self.ftz = fmt.ftz
        self.emin, self.emax = fmt.emin, fmt.emax
        self.sh = 52 - self.M                            # grid step in a normal binade
        self.mask = I64((1 << self.sh) - 1)
        self.notmask = I64(~((1 << self.sh) - 1))
        self.half_m1 = I64((1 << (self.sh - 1)) - 1) if self.sh else I64(0)
        # the same as 0-d arrays, for the fast kernels
        self.sh_a, self.mask_a, self.notmask_a = _k(self.sh), _k(self.mask), _k(self.notmask)
        self.half_m1_a = _k(self.half_m1)
        #: FloPoCo's E = 11 range: results may leave binary64 (module docstring)
        self.escapes = fmt.flopoco and self.E == 11
        # Omega; at FloPoCo's E = 11 it is beyond binary64, so an overflow toward zero
        # (IEEE policy) gives ESCAPE
        self.omega = ESCAPE if self.escapes else float(fmt.max_finite)
        self.min_normal = float(fmt.min_normal)
        self.q_min = float(fmt.min_subnormal)            # 2^(emin - M)
        self.e11 = self.E == 11
        self.ieee64 = self.e11 and not self.ftz          # the grid is uniform in bit patterns
        self.binary64 = self.ieee64 and self.M == 52     # the format is binary64 itself
        self.exact_products = self.M + 1 <= 26           # p-bit x p-bit fits in 53 bits
        # E <= 9: |a*b| >= Q^2 >= 2^-612 for non-zero format values, so a zero product is
        # an exact one (a zero operand), never an underflow of binary64
        self.zero_products_exact = self.E <= 9
        # the fast-path ranges of |s| (int64 patterns of binary64 magnitudes): [lo, hi)
        lo_normal = _pat(2.0 ** self.emin)
        hi_normal = _pat(2.0 ** self.emax) if not self.e11 else _pat(np.inf)
        if self.escapes:
            # FloPoCo E = 11: the bottom binade [2^-1023, 2^-1022) is binary64-subnormal (a
            # different pattern grid) and a carry out of [2^1023, 2^1024) is a finite value
            # beyond binary64: both go to the general path
            lo_normal, hi_normal = _pat(2.0 ** -1022), _pat(2.0 ** 1023)
        # r = 0 (convert, exact products): the format's normal binades below the top one
        # (E < 11: a carry out of the top binade must become inf), E11: up to DBL_MAX
        self.range_exact = _range(lo_normal, hi_normal)
        # r != 0 also needs m' = m - 1 in range: exclude |s| = 2^emin itself
        self.range_sticky = _range(lo_normal + 1, hi_normal if not self.e11 else _pat(2.0 ** 1023))
        # Dekker on raw E11 operands: no underflow of the partial products, no overflow
        self.range_dekker11 = _range(_pat(2.0 ** -900), _pat(2.0 ** 1000))
        # a magnitude <= 2^hi rounds to at most 2^hi, or to the least positive value when
        # 2^hi is below it (RTP of a tiny value gives the least subnormal; FTZ's directed
        # flush gives 2^emin): the exponent of that value
        self.e_minpos = self.emin if self.ftz else self.emin - self.M
        # the same ranges as exponents (lo, hi) of magnitude bounds 2^lo <= |s| <= 2^hi
        # (NVal.bounds) that imply every lane is inside: hi < the exclusive upper ends
        big = 1 << 30
        if self.ieee64:
            self.exp_exact = (-big, 1023)
            self.exp_sticky = (-big, 1022)       # and no overflow inside TwoSum
        elif self.escapes:
            self.exp_exact, self.exp_sticky = (-1022, 1022), (-1021, 1022)
        elif self.e11:
            self.exp_exact, self.exp_sticky = (-1022, 1023), (-1021, 1022)
        else:
            self.exp_exact = (self.emin, self.emax - 1)
            self.exp_sticky = (self.emin + 1, self.emax - 1)
        # products: exact ones must also be normal in binary64
        self.exp_product = (max(self.exp_exact[0], -1022), self.exp_exact[1])
        self.exp_dekker = (-900, 999) if self.e11 else self.exp_sticky


def _pat(x: float) -> int:
    return int(np.array(x, F64).view(I64))


def _range(lo: int, hi: int) -> tuple[Any, Any]:
    return I64(lo), U64(hi - lo)


@functools.lru_cache(maxsize=None)
def _grid(fmt: Format, overflow: str = "ieee") -> _Grid:
    return _Grid(fmt, overflow)


_NO_NONZERO = 1 << 64


def _mag_stats(bits: np.ndarray) -> tuple[np.ndarray, int, int]:
    """(t = |bits| - 1, the largest magnitude pattern, the least non-zero one) by two
    reductions: a zero becomes t = -1, which no int64 max and no uint64 min sees.
    The least is 2^64 when every lane is a zero."""
    t = np.bitwise_and(bits, ABS_A)
    np.subtract(t, ONE_A, out=t)
    if t.size == 0:
        return t, 0, _NO_NONZERO
    return t, int(np.maximum.reduce(t)) + 1, int(np.minimum.reduce(t.view(U64))) + 1


_INF_PAT = 0x7FF0000000000000


def _stats_bounds(top: int, least: int) -> tuple[int, int] | None:
    """NVal.bounds of an array from its magnitude statistics (None: inf or NaN lanes)."""
    if top >= _INF_PAT:
        return None
    if least == _NO_NONZERO:
        return ZEROS
    return _exponents(*struct.unpack("<2d", struct.pack("<2q", least, top)))


def _hard_lanes(bits: np.ndarray, rng: tuple[Any, Any], zero_ok: bool = False,
                stats: tuple[np.ndarray, int, int] | None = None) -> np.ndarray | None:
    """The lanes whose magnitude pattern lies outside [lo, lo + span) (zeros excepted if
    ``zero_ok``), or None if there are none (the usual case costs two reductions)."""
    lo, span = rng
    t, top, least = _mag_stats(bits) if stats is None else stats
    if t.size == 0:
        return None
    zeros_fine = zero_ok or int(np.minimum.reduce(t)) >= 0
    if zeros_fine and (least == _NO_NONZERO or (least >= lo and top - int(lo) < int(span))):
        return None
    hard = np.greater_equal(np.add(t, _k(_ONE - lo)).view(U64), span)   # |bits| - lo
    if zero_ok:
        hard &= np.not_equal(np.bitwise_and(bits, ABS_A), 0)
    return hard


def _nonfinite_lanes(v: np.ndarray) -> np.ndarray | None:
    """The lanes holding inf or NaN, or None if there are none."""
    fin = np.isfinite(v)
    return None if np.logical_and.reduce(fin, axis=None) else ~fin


# --- the general path: every lane, every format --------------------------------------------
def _round_general(g: _Grid, neg: np.ndarray, S: np.ndarray, r: np.ndarray, k: np.ndarray,
                   rnd: Round, flush_directed: bool) -> np.ndarray:
    """Round ``X = (-1)^neg * S' * 2^k`` to the format, with ``S`` in [0.5, 1) and ``r``
    the sign of ``|X| - S * 2^k`` (int, -1/0/1). Returns float64 values (sign applied)."""
    m = S.view(I64) - (r < 0)               # m' = m - [r<0]: the pattern at or below |X|
    sticky = r != 0
    ue = (m >> 52) - 1023 + k               # the unbiased exponent of |X|
    if g.ftz:
        sh = np.full(m.shape, g.sh, I64)    # FTZ: unbounded exponent, p bits everywhere
    else:
        sh = g.sh + np.maximum(0, g.emin - ue)   # gradual underflow: the subnormal grid
    tiny = sh >= 53                         # |X| < 2^(emin-M), the least subnormal quantum
    shc = np.minimum(sh, 52)
    mask = (_ONE << shc) - 1
    low = m & mask
    trunc = m & ~mask
    if rnd is NEAREST:
        mag_up = None
        # the last kept bit; at sh = 52 it is the hidden bit (the cell is [Q, 2Q): Q is odd)
        odd = np.where(shc == 52, 1, (m >> shc) & 1)
        half = np.where(shc > 0, _ONE << np.maximum(shc - 1, 0), 0)
        inc = (low + (odd | sticky)) > half
        # sh = 0 (M = 52, normal): S = fl64(X) is already the nearest; undo m' = m - 1
        inc = np.where(shc == 0, r < 0, inc)
    else:
        mag_up = ~neg if rnd is UP else neg     # RTP rounds positive magnitudes up
        inc = mag_up & ((low != 0) | sticky)
    R = trunc + (inc.astype(I64) << shc)
    rue = (R >> 52) - 1023 + k              # the unbiased exponent of the rounded value
    over = rue > g.emax
    with np.errstate(over="ignore", under="ignore"):
        out = np.ldexp(R.view(F64), np.where(over | tiny, 0, k))
    # overflow (IEEE 754 §7.4): magnitude rounded down -> Omega, up or to nearest -> inf
    # (nearest reaches 2^(emax+1) exactly when |X| >= Format.rne_overflow_threshold);
    # overflow="inf" (FloPoCo): inf in every direction
    ovf = np.inf if mag_up is None or g.ovf_inf else np.where(mag_up, np.inf, g.omega)
    out = np.where(over, ovf, out)
    if g.escapes:
        # FloPoCo E = 11: a finite result in [2^1024, 2^1025), or at M = 52 an odd
        # multiple of 2^-1075 in [2^-1023, 2^-1022), is no binary64 (module docstring)
        esc = (rue > 1023) & ~over
        if g.M == 52:
            esc |= (rue == -1023) & ((R & 1) != 0)
        out = np.where(esc, ESCAPE, out)
    if g.ftz:
        # flush-to-zero after rounding with an unbounded exponent: a non-zero result below
        # 2^emin becomes a zero of its sign, or (directed flush) the least normal when the
        # magnitude was rounded up (RTP of a positive, RTN of a negative); RNE: zero
        small = rue < g.emin
        if flush_directed and mag_up is not None:
            fl = np.where(mag_up, g.min_normal, 0.0)
        else:
            fl = 0.0
        out = np.where(small & ~over, fl, out)
    else:
        # below the least subnormal quantum Q: down -> 0, up -> Q, nearest -> Q iff |X| > Q/2
        # (|X| = Q/2 exactly is a tie between 0 and Q, and 0 is even)
        if mag_up is None:
            above_half = (sh == 53) & (((m & FRAC) != 0) | sticky)
            tv = np.where(above_half, g.q_min, 0.0)
        else:
            tv = np.where(mag_up, g.q_min, 0.0)
        out = np.where(tiny, tv, out)
    # the sign of the exact value; a result rounded to zero keeps it (IEEE 754 §6.3)
    return np.where(neg, -out, out)


def _frexp_abs(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m, e = np.frexp(np.abs(x))
    return m, e.astype(I64)


def _phase1_convert(g: _Grid, x: np.ndarray, rnd: Round) -> np.ndarray:
    """The phase-1 converter as built (``Semantics.convert == "phase1"``; the edge cases
    are those of :meth:`raabb.backends.mpfr.MpfrArith._phase1`, line by line below)."""
    x = np.asarray(x, F64)
    out = np.where(np.isfinite(x), 0.0, x)  # NaN and +-inf pass; zeros (and tiny) -> +0
    nz = np.isfinite(x) & (x != 0)
    if not nz.any():
        return out
    v = x[nz]
    S, k = _frexp_abs(v)                    # |v| = S 2^k, S in [0.5, 1): binary64 subnormals too
    neg = np.signbit(v)
    m = S.view(I64) & g.notmask             # the port: truncation onto the format's grid
    te = k - 1                              # |t| in [2^te, 2^(te + 1))
    if rnd is NEAREST:
        away = np.zeros(v.shape, bool)      # an exact input: RNE adds nothing
    else:
        away = ~neg if rnd is UP else neg   # RTP of a positive, RTN of a negative ...
    m = m + (away.astype(I64) << g.sh)      # ... get one ulp more, exact input or not
    rue = (m >> 52) - 1023 + k              # the result's exponent (a carry included)
    with np.errstate(over="ignore", under="ignore"):
        r = np.ldexp(m.view(F64), k)
    over = rue > g.emax                     # only for E < 11 (binary64 inputs)
    if g.ovf_inf:
        ovf = np.inf
    else:                                   # IEEE: away from zero -> inf, else +-Omega
        ovf = np.where(away, np.inf, g.omega)
    r = np.where(over, ovf, r)
    if g.escapes:
        esc = (rue > 1023) & ~over          # 2^1024: FloPoCo holds it, binary64 does not
        if g.M == 52:
            esc |= (rue == -1023) & ((m & 1) != 0)
        r = np.where(esc, ESCAPE, r)
    r = np.where(neg, -r, r)
    out[nz] = np.where(te < g.emin, 0.0, r)  # below the least normal: the port holds +0
    return out


def _general_convert(g: _Grid, x: np.ndarray, rnd: Round, fd: bool) -> np.ndarray:
    x = np.asarray(x, F64)
    out = x.copy()                          # NaN -> NaN, +-inf -> +-inf, +-0 -> +-0: exact
    fin = np.isfinite(x) & (x != 0)
    if fin.any():
        v = x[fin]
        S, k = _frexp_abs(v)
        out[fin] = _round_general(g, np.signbit(v), S, np.zeros(v.shape, np.int8), k, rnd, fd)
    return out


_two_sum = two_sum    # s = fl(a - b), e exact (Knuth), barring overflow


def _general_sub(g: _Grid, a: np.ndarray, b: np.ndarray, rnd: Round, fd: bool) -> np.ndarray:
    a, b = np.broadcast_arrays(np.asarray(a, F64), np.asarray(b, F64))
    with np.errstate(all="ignore"):
        # inf - inf (same sign) is NaN (IEEE §7.2); inf - finite and finite - inf are exact
        # infinities; NaN propagates: the binary64 difference gets all of these right.
        out = a - b
        fin = np.isfinite(a) & np.isfinite(b)
        s, e = _two_sum(a, b)
        # Exact zeros (IEEE §6.3): x - x = +0 in RNE/RTP, -0 in RTN; (-0) - (+0) = -0 and
        # (+0) - (-0) = +0 in every direction. numpy's RNE difference has the RNE/RTP sign;
        # under RTN the mirror -(b - a) has the RTN sign.
        zero = fin & (s == 0)
        if rnd is DOWN and zero.any():
            out[zero] = -(b[zero] - a[zero])
        nz = fin & (s != 0)
        if nz.any():
            av, bv = a[nz], b[nz]
            sv, ev = s[nz], e[nz]
            k = np.zeros(sv.shape, I64)
            # overflow of fl(a - b) or of TwoSum's s - a (possible for M = 52 near DBL_MAX):
            # redo on halves, exact since both operands are then >= 2^969
            bad = ~np.isfinite(ev)
            if bad.any():
                sh_, eh_ = _two_sum(av[bad] * 0.5, bv[bad] * 0.5)
                sv[bad], ev[bad], k[bad] = sh_, eh_, 1
            neg = sv < 0
            S, ks = _frexp_abs(sv)                   # s may be a binary64 subnormal: exact
            r = np.where(ev == 0, 0, np.where((ev > 0) != neg, 1, -1)).astype(np.int8)
            out[nz] = _round_general(g, neg, S, r, k + ks, rnd, fd)
    return out


# p = fl(x*y), e exact (Dekker), for mantissas x, y in [0.5, 1): nothing over- or underflows
_two_prod_mant = two_prod


def _general_mul(g: _Grid, a: np.ndarray, b: np.ndarray, rnd: Round, fd: bool,
                 zero_times_inf: str) -> np.ndarray:
    a, b = np.broadcast_arrays(np.asarray(a, F64), np.asarray(b, F64))
    with np.errstate(all="ignore"):
        # NaN propagates; 0 * inf is NaN (IEEE §7.2); inf * non-zero is inf and 0 * finite
        # is 0, both with the xor of the signs: the binary64 product gets these right.
        out = a * b
        if zero_times_inf == "zero":
            # the multiplier defines 0 * inf := 0, a zero with the xor of the signs (no flush)
            zi = ((a == 0) & np.isinf(b)) | (np.isinf(a) & (b == 0))
            if zi.any():
                out[zi] = np.where(np.signbit(a[zi]) != np.signbit(b[zi]), -0.0, 0.0)
        nz = np.isfinite(a) & np.isfinite(b) & (a != 0) & (b != 0)
        if nz.any():
            av, bv = a[nz], b[nz]
            ma, ka = _frexp_abs(av)
            mb, kb = _frexp_abs(bv)
            p, e = _two_prod_mant(ma, mb)            # p in [0.25, 1)
            S, kp = _frexp_abs(p)
            r = np.sign(e).astype(np.int8)           # p > 0, so sign(e) is the sign of r
            neg = np.signbit(av) != np.signbit(bv)
            out[nz] = _round_general(g, neg, S, r, ka + kb + kp, rnd, fd)
    return out


# --- fast kernels: one constant sh -----------------------------------------------------------
def _k_exact(g: _Grid, bs: np.ndarray, rnd: Round) -> np.ndarray:
    """Round exact binary64 values (patterns ``bs``, signed) to the grid with step 2^sh.

    Valid where the value and its rounding lie in binades with the same grid (checked by
    the caller). The sign bit rides along: truncation of the pattern is rounding of the
    magnitude toward zero; adding ``mask`` first rounds it away from zero.
    """
    if g.sh == 0:
        return bs.copy()                            # M = 52: every binary64 in range is on it
    if rnd is NEAREST:
        t = np.right_shift(bs, g.sh_a)
        np.bitwise_and(t, ONE_A, out=t)             # the last kept bit (ties to even)
        np.add(t, g.half_m1_a, out=t)
        np.add(t, bs, out=t)
    else:
        t = np.right_shift(bs, S63)                 # -1 for negative, 0 for positive
        np.bitwise_and(t, g.mask_a, out=t)          # mask for negative lanes
        if rnd is UP:
            np.bitwise_xor(t, g.mask_a, out=t)      # RTP: away from zero for positive lanes
        np.add(t, bs, out=t)                        # RTN: away from zero for negative lanes
    np.bitwise_and(t, g.notmask_a, out=t)
    return t


def _k_directed(g: _Grid, bs: np.ndarray, neg_mask: np.ndarray, rnd: Round) -> np.ndarray:
    """RTP/RTN of exact values, given ``neg_mask`` = mask on negative lanes, 0 elsewhere.

    Truncating the pattern rounds the magnitude toward zero; adding mask first rounds it
    away: RTN adds it on negative lanes, RTP on positive lanes. Signed zeros stay.
    """
    if rnd is UP:
        t = np.bitwise_xor(neg_mask, g.mask_a)
        np.add(t, bs, out=t)
    else:
        t = np.add(neg_mask, bs)
    np.bitwise_and(t, g.notmask_a, out=t)
    return t


def _k_sticky(g: _Grid, bs: np.ndarray, e: np.ndarray, rnd: Round) -> np.ndarray:
    """Round X = s + e (s = fl(X), patterns ``bs``; e exact, |e| <= ulp(s)/2) to the grid
    with step 2^sh.

    With sigma = -1 on negative lanes: RTP rounds the magnitude up from m' = m with the
    sticky bit [e > 0] on positive lanes (``m + mask + [e > 0]``) and down from
    m' = m - [e > 0] on negative lanes; RTN is the mirror image. RNE: m' = m - [|X| < |s|]
    and the sticky bit [e != 0] break the ties that the low bits of m alone cannot. An
    exact zero keeps the sign of s (callers: products' zeros are the xor of the signs;
    sub computes RTN as -RTP(b - a)).
    """
    if rnd is NEAREST:
        nz = np.not_equal(e, ZERO_F)                # the sticky bit
        t = np.bitwise_xor(e.view(I64), bs)
        dec = np.less(t, 0)                         # sign(e) != sign(s) ...
        np.logical_and(dec, nz, out=dec)            # ... and e != 0: |X| < |s|
        mp = np.subtract(bs, dec, dtype=I64)        # m'
        np.right_shift(mp, g.sh_a, out=t)
        np.bitwise_and(t, ONE_A, out=t)             # the last kept bit of m'
        np.bitwise_or(t, nz, out=t)                 # odd | sticky
        np.add(t, g.half_m1_a, out=t)
        np.add(t, mp, out=t)
        np.bitwise_and(t, g.notmask_a, out=t)
        return t
    neg = np.right_shift(bs, S63)                   # sigma: -1 on negative lanes, else 0
    # pi = [X beyond s in the direction of rounding]: e > 0 for RTP, e < 0 for RTN
    pi = (np.greater if rnd is UP else np.less)(e, ZERO_F).view(np.int8)
    t = np.bitwise_xor(neg, pi)
    np.subtract(t, neg, out=t)                      # +pi on positive lanes, -pi on negative
    if rnd is UP:
        # add mask + pi on positive lanes (magnitude up), -pi on negative lanes (down)
        if g.sh:
            u = np.bitwise_and(neg, g.mask_a)
            np.bitwise_xor(u, g.mask_a, out=u)      # mask on positive lanes
            np.add(t, u, out=t)
        np.add(t, bs, out=t)
    else:
        # add -pi on positive lanes (magnitude down), mask + pi on negative lanes (up)
        if g.sh:
            u = np.bitwise_and(neg, g.mask_a)       # mask on negative lanes
            np.subtract(u, t, out=t)
        else:
            np.negative(t, out=t)
        np.add(t, bs, out=t)
    if g.sh:
        np.bitwise_and(t, g.notmask_a, out=t)
    return t


def _fix(out: np.ndarray, hard: np.ndarray | None, fn, *arrays) -> np.ndarray:
    """Recompute the lanes ``hard`` with the general path ``fn`` (if there are any)."""
    if hard is not None and np.logical_or.reduce(hard, axis=None):
        idx = np.flatnonzero(hard)
        shape = out.shape
        flat = out.reshape(-1)
        flat[idx] = fn(*(np.broadcast_to(x, shape).reshape(-1)[idx] for x in arrays))
    return out


def _as_result(t: np.ndarray) -> np.ndarray:
    return t.view(F64)


#: validated constants per format: (read-only 0-d array, bounds), keyed by format and bits
_CONSTS: dict = {}


class NumpyArith(Arith):
    """The numpy backend: one call evaluates a whole array of tests, bit-exact with gmpy2.

    Args:
        fmt: the format. sem: the hardware semantics. inputs: the input format (inputs
            are binary64 arrays; recorded as for the other backends).
        paths: ``"auto"`` (fast paths where provably equal, else the general path) or
            ``"general"`` (every lane through the general path; for tests).
    """

    EXACT = True
    VECTORISED = True
    SYMBOLIC = False
    NAME = "numpy"
    VALUE = (NVal,)
    BOOL = (NBool,)

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64, *, paths: str = "auto") -> None:
        super().__init__(fmt, sem, inputs)
        if paths not in ("auto", "general"):
            raise InvalidParameter("paths", "auto or general", paths)
        tune_allocator()
        sem.check_format(fmt)
        self._g = _grid(fmt, sem.overflow)
        self._phase1 = sem.convert == "phase1"
        self._zero_rne = sem.zero_sign == "rne"
        #: (n,) bool: lanes that produced ESCAPE (FloPoCo E = 11 only), or None
        self.escaped: np.ndarray | None = None
        self._general = paths == "general"
        self._fd_cvt = fmt.ftz and sem.ftz_convert == "directed"
        self._fd_ops = fmt.ftz and sem.ftz_ops == "directed"
        self._zti = sem.zero_times_inf

    # --- inputs -------------------------------------------------------------------------
    def input(self, x: Any) -> NIn:
        return NIn(np.asarray(x, dtype=F64))

    def flag(self, p: Any) -> NBool:
        return NBool(np.asarray(p, dtype=bool))

    def to_numpy(self, b: NBool) -> np.ndarray:
        """The decisions as a bool ndarray (0-d for a constant)."""
        return np.asarray(b.a, dtype=bool)

    def _note(self, out: np.ndarray) -> np.ndarray:
        """Record the lanes of a result holding ESCAPE (FloPoCo E = 11 only)."""
        if self._g.escapes and out.ndim:
            esc = np.equal(np.bitwise_and(out.view(I64), ABS_A), ESCAPE_BITS)
            if esc.any():
                self.escaped = esc if self.escaped is None else self.escaped | esc
        return out

    # --- convert --------------------------------------------------------------------------
    def convert(self, x: NIn, *, rnd: Round) -> NVal:
        if not isinstance(x, NIn):
            raise TypeError("convert() takes a raw input (ar.input(x)), not a format value")
        key = (self._g, self._fd_cvt, rnd, self._general, self._phase1)
        hit = x._cache.get(key)
        if hit is None:
            hit = x._cache[key] = self._convert(x, rnd)
            self._note(hit[0])
        elif self._g.escapes:
            self._note(hit[0])               # another backend instance may read the cache
        return NVal(*hit)

    def _convert(self, x: NIn, rnd: Round) -> tuple[np.ndarray, tuple[int, int] | None]:
        """(the converted array, its bounds)."""
        g, a = self._g, x.a
        if a.ndim == 0:                              # a scalar input: as a 1-vector
            out, bounds = self._convert(NIn(a.reshape(1)), rnd)
            return out.reshape(()), bounds
        if self._phase1:
            # bounds: truncation keeps a magnitude >= the power of two below it, and one ulp
            # more reaches at most the next one (or a tiny value becomes +0): as rounding
            st = _mag_stats(np.ascontiguousarray(a).view(I64))
            b = _stats_bounds(st[1], st[2])
            if b is not None and b != ZEROS:
                b = _rounded_bounds(g, *b)
            return _phase1_convert(g, a, rnd), None if self._general else b
        if self._general:
            return _general_convert(g, a, rnd, self._fd_cvt), None
        # shared by the directions of one input: the pattern, its magnitude statistics
        # (bounds), the negative lanes' mask and the lanes the fast formula cannot take
        pre = x._cache.get(g)
        if pre is None:
            a = np.ascontiguousarray(a)             # one gather of a strided column
            bs = a.view(I64)
            stats = _mag_stats(bs)
            bounds = _stats_bounds(stats[1], stats[2])
            # rounding moves a magnitude to at most the next power of two; it may reach
            # inf (so no bounds) unless that power is at most 2^emax
            if bounds is not None and bounds != ZEROS:
                bounds = _rounded_bounds(g, *bounds)
            if g.binary64:
                neg_mask = hard = None
            else:
                neg_mask = np.right_shift(bs, S63)
                np.bitwise_and(neg_mask, g.mask_a, out=neg_mask)  # mask on negative lanes
                if g.ieee64:
                    # one grid from 0 to inf in pattern space: only NaN needs care (a carry
                    # from an all-ones payload would reach the sign bit)
                    hard = np.isnan(a) if stats[1] > _INF_PAT else None
                else:
                    hard = _hard_lanes(bs, g.range_exact, zero_ok=True, stats=stats)  # +-0
            pre = x._cache[g] = (bs, neg_mask, hard, bounds)
        bs, neg_mask, hard, bounds = pre
        a = bs.view(F64)
        if g.binary64:
            return a, bounds                         # every binary64 is a value: exact
        if g.sh == 0:
            out = np.array(a, F64)                   # M = 52: exact inside the range
        elif rnd is NEAREST:
            out = _as_result(_k_exact(g, bs, rnd))
        else:
            out = _as_result(_k_directed(g, bs, neg_mask, rnd))
        return _fix(out, hard, lambda v: _general_convert(g, v, rnd, self._fd_cvt), a), bounds

    def convert_recip(self, x: NIn, *, rnd: Round) -> NVal:
        if not isinstance(x, NIn):
            raise TypeError("convert_recip() takes a raw input (ar.input(x)), not a format value")
        key = ("recip", rnd)
        r = x._cache.get(key)
        if r is None:
            r = x._cache[key] = NIn(recip_input(x.a, rnd))
        return self.convert(r, rnd=rnd)

    # --- sub --------------------------------------------------------------------------------
    def sub(self, a: NVal, b: NVal, *, rnd: Round) -> NVal:
        g, x, y = self._g, a.a, b.a
        if x.ndim == 0 and y.ndim == 0:              # constants: as 1-vectors
            return NVal(self.sub(NVal(x.reshape(1)), NVal(y.reshape(1)), rnd=rnd).a.reshape(()))
        if self._general:
            out, bounds = _general_sub(g, x, y, rnd, self._fd_ops), None
        else:
            exact, safe, bounds = self._sub_plan(a.bounds, b.bounds)
            if rnd is DOWN:
                # RTN(a - b) = -RTP(b - a): also the IEEE signs of exact zeros (x - x = -0
                # under RTN; (-0) - (+0) = -0), the FTZ flush (RTN of a tiny negative ->
                # -2^emin) and overflow (RTN of a positive overflow -> +Omega) mirror RTP's.
                out = self._sub(y, x, UP, exact, safe)
                out = np.negative(out, out=out)
            else:
                out = self._sub(x, y, rnd, exact, safe)
        if rnd is DOWN and self._zero_rne:
            # zero_sign="rne" (FloPoCo): x - y with x = y is exactly zero and takes RNE's
            # sign, which numpy's difference has (+0; -0 for (-0) - (+0)); inf - inf (equal
            # too) is NaN in every direction. RTP and RNE already give these signs.
            eq = np.equal(x, y)
            if eq.any():
                with np.errstate(all="ignore"):
                    out = np.where(eq, np.subtract(x, y), out)
        return NVal(self._note(out), bounds)

    def _sub_plan(self, p: tuple[int, int] | None, q: tuple[int, int] | None
                  ) -> tuple[bool, bool, tuple[int, int] | None]:
        """From the operands' bounds: (every difference is exact in binary64, no lane
        needs the general path, the result's bounds)."""
        if p is None or q is None:
            return False, False, None
        g = self._g
        lo, hi = min(p[0], q[0]), max(p[1], q[1])
        if lo > hi:
            return True, True, ZEROS                 # zeros minus zeros
        # a, b are multiples of 2^(lo - M) below 2^(hi + 1): a - b is such a multiple below
        # 2^(hi + 2), exact in 53 bits if hi + 2 - (lo - M) <= 53 (subnormals: coarser)
        exact = g.M <= 51 and hi - lo <= 51 - g.M
        lo_r, hi_r = lo - g.M, hi + 1                # |a - b| <= 2^(hi + 1)
        rng = g.exp_exact if exact else g.exp_sticky
        safe = lo_r >= rng[0] and hi_r <= rng[1]
        return exact, safe, _rounded_bounds(g, lo_r, hi_r)

    def _sub(self, x: np.ndarray, y: np.ndarray, rnd: Round, exact: bool = False,
             safe: bool = False) -> np.ndarray:
        g = self._g
        gen = lambda p, q: _general_sub(g, p, q, rnd, self._fd_ops)  # noqa: E731
        with np.errstate(all="ignore"):
            if exact:
                # the operands' bounds prove x - y exact (M <= 51): round it like an input
                s = np.subtract(x, y)
                bs = s.view(I64)
                if rnd is NEAREST:
                    out = _as_result(_k_exact(g, bs, rnd))
                else:
                    neg_mask = np.right_shift(bs, S63)
                    np.bitwise_and(neg_mask, g.mask_a, out=neg_mask)
                    out = _as_result(_k_directed(g, bs, neg_mask, rnd))
                if safe:
                    return out
                # an exact zero (x - x) has numpy's RNE/RTP sign: exact
                hard = _nonfinite_lanes(s) if g.ieee64 else \
                    _hard_lanes(bs, g.range_exact, zero_ok=True)
                return _fix(out, hard, gen, x, y)
            s, e = _two_sum(x, y)
            if g.binary64 and rnd is NEAREST:
                return s                             # fl64 is the format's RNE, zeros too
            bs = s.view(I64)
            out = s if g.sh == 0 and rnd is NEAREST else _as_result(_k_sticky(g, bs, e, rnd))
            if safe:
                return out
            if g.ieee64:
                # the grid is uniform from 0 to inf (zeros and subnormals included; an exact
                # zero has e = 0 and keeps numpy's RNE/RTP sign); e is not finite exactly
                # when an operand is NaN/inf, fl(x - y) overflows, or TwoSum's s - x
                # overflows (M = 52 near DBL_MAX)
                hard = _nonfinite_lanes(e)
            else:
                # an exact zero (x - x) has e = 0 and numpy's RNE/RTP sign: exact
                hard = _hard_lanes(bs, g.range_sticky, zero_ok=True)
        return _fix(out, hard, gen, x, y)

    # --- mul --------------------------------------------------------------------------------
    def mul(self, a: NVal, b: NVal, *, rnd: Round) -> NVal:
        g, x, y = self._g, a.a, b.a
        if x.ndim == 0 and y.ndim == 0:              # constants: as 1-vectors
            return NVal(self.mul(NVal(x.reshape(1)), NVal(y.reshape(1)), rnd=rnd).a.reshape(()))
        if self._general:
            return NVal(self._note(_general_mul(g, x, y, rnd, self._fd_ops, self._zti)))
        gen = lambda p, q: _general_mul(g, p, q, rnd, self._fd_ops, self._zti)  # noqa: E731
        if g.binary64 and rnd is NEAREST:
            # fl64 is the format's RNE (gradual underflow, §7.4 overflow, signs); only
            # 0 * inf may differ (zero_times_inf = zero): it is NaN here
            bounds = self._product_plan(a.bounds, b.bounds)[1]
            with np.errstate(all="ignore"):
                s = np.multiply(x, y)
            if self._zti == "zero" and (a.bounds is None or b.bounds is None):
                s = _fix(s, _nonfinite_lanes(s), gen, x, y)   # bounds: no inf operand
            return NVal(s, bounds)
        entry = self._product(a, b)
        s, e, hard, bounds = entry[1:5]
        bs = s.view(I64)
        if e is None and rnd is not NEAREST:
            # p <= 26: s is the exact product; the negative lanes' mask is shared by the
            # two directions a product is usually rounded in
            if entry[5] is None:
                entry[5] = np.bitwise_and(np.right_shift(bs, S63), g.mask_a)
            out = _as_result(_k_directed(g, bs, entry[5], rnd))
        elif e is None:
            out = _as_result(_k_exact(g, bs, rnd))
        elif g.sh == 0 and rnd is NEAREST:
            out = s.copy()
        else:
            out = _as_result(_k_sticky(g, bs, e, rnd))
        return NVal(self._note(_fix(out, hard, gen, x, y)), bounds)

    def _product_plan(self, p: tuple[int, int] | None, q: tuple[int, int] | None
                      ) -> tuple[bool, tuple[int, int] | None]:
        """From the operands' bounds: (no lane needs the general path, the result's
        bounds). Non-zero |a*b| lies in [2^(lo_a + lo_b), 2^(hi_a + hi_b)], so inside the
        fast range a zero product is an exact one (never an underflow)."""
        if p is None or q is None:
            return False, None
        if p == ZEROS or q == ZEROS:
            return True, ZEROS
        g = self._g
        lo, hi = p[0] + q[0], p[1] + q[1]
        rng = g.exp_product if g.exact_products else g.exp_dekker
        # E11 Dekker: the split of an operand near DBL_MAX would overflow
        safe = lo >= rng[0] and hi <= rng[1] and (
            g.exact_products or not g.e11 or max(p[1], q[1]) <= 1022)
        return safe, _rounded_bounds(g, lo, hi)

    def _product(self, a: NVal, b: NVal) -> list:
        """[b, fl(a*b), its exact error (None: the product is exact), the lanes the fast
        formulas cannot take, the result's bounds, the negative lanes' mask (filled by
        mul)]. Cached on the operands: a test rounds one product in both directions
        (sub2 * idUP for t_far and t_near, sub1 * idLOW likewise)."""
        g = self._g
        memo = a.memo()
        hit = memo.get((g, id(b)))                  # the entry keeps b alive: ids are unique
        if hit is not None and hit[0] is b:
            return hit
        hit = b.memo().get((g, id(a)))              # a * b after b * a
        if hit is not None and hit[0] is a:
            return hit
        safe, bounds = self._product_plan(a.bounds, b.bounds)
        with np.errstate(all="ignore"):
            s = np.multiply(a.a, b.a)
            bs = s.view(I64)
            if g.exact_products:
                # p <= 26: the product of two format values is exact in binary64 unless it
                # under- or overflows binary64 (E = 10, 11), which the range excludes
                e = None
                hard = None if safe else _hard_lanes(bs, g.range_exact,
                                                     zero_ok=g.zero_products_exact)
            else:
                # p >= 27: Dekker's TwoProduct with a bit-pattern split (hi keeps 26 bits,
                # rounded; |lo| <= 2^26 units, so every partial product is exact)
                e = _dekker_error(a.split(), b.split(), s)
                if safe:
                    hard = None
                elif g.e11:
                    # [2^-900, 2^1000) lies inside the normal range of E = 11 (both modes);
                    # a split of an operand near DBL_MAX overflows and leaves e non-finite
                    hard = _hard_lanes(bs, g.range_dekker11)
                    bad = _nonfinite_lanes(e)
                    hard = bad if hard is None else hard if bad is None else hard | bad
                else:
                    hard = _hard_lanes(bs, g.range_sticky, zero_ok=g.zero_products_exact)
        entry = memo[(g, id(b))] = [b, s, e, hard, bounds, None]
        return entry

    # --- the rest of the basis: one numpy call each ------------------------------------------
    def neg(self, a: NVal) -> NVal:
        return NVal(np.negative(a.a), a.bounds)      # flips the sign of zeros and NaN too

    def lt(self, a: NVal, b: NVal) -> NBool:
        return NBool(np.less(a.a, b.a))              # false with NaN; -0 < +0 is false

    def le(self, a: NVal, b: NVal) -> NBool:
        return NBool(np.less_equal(a.a, b.a))        # false with NaN; -0 <= +0 is true

    def select(self, c: NBool, a: Any, b: Any) -> Any:
        if not isinstance(c, NBool):
            raise TypeError("select's condition must be a boolean of this backend")
        if isinstance(a, NBool) and isinstance(b, NBool):
            return NBool(_select_bool(c.a, a.a, b.a))
        if not (isinstance(a, NVal) and isinstance(b, NVal)):
            raise TypeError("select takes two values or two booleans of this backend")
        return NVal(_blend(c.a, a.a, b.a), _bounds_union(a.bounds, b.bounds))

    def is_nan(self, a: NVal) -> NBool:
        return NBool(np.isnan(a.a))

    def is_inf(self, a: NVal) -> NBool:
        return NBool(np.isinf(a.a))

    def is_zero(self, a: NVal) -> NBool:
        return NBool(np.equal(a.a, ZERO_F))          # true for -0 and +0

    def sign_bit(self, a: NVal) -> NBool:
        return NBool(np.signbit(a.a))                # the bit: -0 and negative NaN too

    def and_(self, p: NBool, q: NBool) -> NBool:
        return NBool(np.logical_and(p.a, q.a))

    def or_(self, p: NBool, q: NBool) -> NBool:
        return NBool(np.logical_or(p.a, q.a))

    def not_(self, p: NBool) -> NBool:
        return NBool(np.logical_not(p.a))

    def const(self, value: float) -> NVal:
        v = float(value)
        key = (self._g, struct.pack("<d", v))        # the bits: -0 and +0 differ
        hit = _CONSTS.get(key)
        if hit is None:
            if np.isfinite(v) and v != 0:
                # representable: rounding it up and down (FTZ: flushing to zero) gives itself
                x = np.array([v])
                for r in (UP, DOWN):
                    if _general_convert(self._g, x, r, False)[0] != v:
                        raise InvalidParameter("constant", f"a value of {self.fmt.name}", value)
            arr = np.array(v, F64)                   # +-0, +-inf, NaN: as given
            arr.flags.writeable = False
            if v == 0:
                bounds = ZEROS
            elif not np.isfinite(v):
                bounds = None                        # +-inf, NaN: no bounds
            else:
                bounds = _exponents(abs(v), abs(v))
            hit = _CONSTS[key] = (arr, bounds)
        return NVal(*hit)                            # a fresh NVal: memos are not shared

    def const_bool(self, value: bool) -> NBool:
        return NBool(np.array(bool(value)))

    # --- sugar overrides (speed only; tests compare each to Arith's definition) -------------
    def max(self, a: NVal, b: NVal) -> NVal:
        x, y = a.a, b.a
        bounds = _bounds_union(a.bounds, b.bounds)   # the result is one of the operands
        policy = self.sem.nan_minmax
        if policy == "ternary":
            return NVal(_blend(np.greater(x, y), x, y), bounds)   # a > b ? a : b (NaN: b)
        # ignore: fmax returns the non-NaN operand; propagate: maximum returns NaN
        out = (np.fmax if policy == "ignore" else np.maximum)(x, y)
        return NVal(_zero_tie(out, x, y), bounds)

    def min(self, a: NVal, b: NVal) -> NVal:
        x, y = a.a, b.a
        bounds = _bounds_union(a.bounds, b.bounds)
        policy = self.sem.nan_minmax
        if policy == "ternary":
            return NVal(_blend(np.less(x, y), x, y), bounds)      # a < b ? a : b (NaN: b)
        out = (np.fmin if policy == "ignore" else np.minimum)(x, y)
        return NVal(_zero_tie(out, x, y), bounds)


def _dekker_error(xs: tuple[np.ndarray, np.ndarray], ys: tuple[np.ndarray, np.ndarray],
                  p: np.ndarray) -> np.ndarray:
    """The exact error e = x*y - p of p = fl(x*y) (Dekker), from the splits of x and y.

    Valid when no partial product under- or overflows (the caller's range check).
    """
    xh, xl = xs
    yh, yl = ys
    e = np.multiply(xh, yh)
    np.subtract(e, p, out=e)
    t = np.multiply(xh, yl)
    np.add(e, t, out=e)
    np.multiply(xl, yh, out=t)
    np.add(e, t, out=e)
    np.multiply(xl, yl, out=t)
    np.add(e, t, out=e)
    return e


def _blend(c: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x where c else y, bit for bit (NaN payloads, signed zeros), without branches.

    np.where mispredicts on random masks (about 10x slower than one pass); the int64
    blend y ^ ((x ^ y) & -c) costs four passes whatever the mask. Uniform masks (the
    parallel flags, mostly all false) cost one any() or all().
    """
    if c.ndim == 0 or (x.ndim == 0 and y.ndim == 0):
        return np.where(c, x, y)
    if not np.logical_or.reduce(c):
        return y                                     # broadcasts like the full result
    if np.logical_and.reduce(c):
        return x
    m = c.astype(I64)
    np.negative(m, out=m)
    yi = y.view(I64)
    t = np.bitwise_xor(x.view(I64), yi)
    np.bitwise_and(t, m, out=t)
    np.bitwise_xor(t, yi, out=t)
    return t.view(F64)


def _select_bool(c: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p where c else q on bools, by logic (np.where mispredicts on random masks)."""
    if c.ndim == 0:
        return np.where(c, p, q)
    return np.logical_or(np.logical_and(c, p), np.logical_and(np.logical_not(c), q))


def _zero_tie(out: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """On -0 vs +0 Arith's min/max return the first operand; np.fmax/maximum may not."""
    z = np.equal(out, ZERO_F)
    if z.any():
        shape = out.shape
        xb, yb = np.broadcast_to(x, shape), np.broadcast_to(y, shape)
        tie = z & np.equal(xb, 0.0) & np.equal(yb, 0.0)
        if tie.any():
            out = np.array(out, F64)                  # a fresh copy: operands stay intact
            out[tie] = xb[tie]
    return out


__all__ = ["NBool", "NIn", "NVal", "NumpyArith", "tune_allocator"]


#: |x| inside [2^-RECIP_SAFE, 2^RECIP_SAFE]: Dekker's product of x and 1/x neither
#: overflows in a split nor underflows in a partial product, and 1/x is normal
RECIP_SAFE = 990


def recip_input(x: np.ndarray, rnd: Round) -> np.ndarray:
    """1/x rounded once to binary64 in direction ``rnd``, bit-exact with
    :func:`raabb.backends.mpfr.recip_input`.

    q = fl(1/x) (round to nearest), and the sign of the exact 1/x - q is that of
    (1 - x q) x, where x q = p + e exactly (Dekker) and 1 - p is exact (Sterbenz: p is
    within an ulp of 1), so fl((1 - p) - e) has the sign of 1 - x q (a difference of
    binary64 values is zero only if exact). A directed result is q, or its neighbour on
    the side of the exact value when q is on the wrong side. Lanes outside the safe range
    (tiny, huge, zero, infinite or NaN x) go through the gmpy2 model.
    """
    from raabb.backends import mpfr
    x = np.asarray(x, dtype=F64)
    shape = x.shape
    x = x.reshape(-1)
    with np.errstate(all="ignore"):
        q = 1.0 / x
        ax = np.abs(x)
        ok = (ax >= 2.0 ** -RECIP_SAFE) & (ax <= 2.0 ** RECIP_SAFE)
        p, e = two_prod(np.where(ok, x, 1.0), np.where(ok, q, 1.0))
        res = (1.0 - p) - e                     # sign of 1 - x q
        above = np.where(x > 0, res < 0, res > 0)   # the exact 1/x is below q
        below = np.where(x > 0, res > 0, res < 0)   # the exact 1/x is above q
        if rnd is Round.UP:
            out = np.where(below, np.nextafter(q, np.inf), q)
        elif rnd is Round.DOWN:
            out = np.where(above, np.nextafter(q, -np.inf), q)
        else:
            out = q
    for i in np.flatnonzero(~ok):
        out[i] = mpfr.recip_input(float(x[i]), rnd)
    return out.reshape(shape)
