"""Shared seeded generators of hard inputs: format values, binary64 inputs, vectors.

Every generator takes a ``numpy.random.Generator`` (tests seed one per trial) and favours
the cases where rounding code breaks: log-uniform magnitudes over the whole range, exact
grid points and ties with their binary64 neighbours, the subnormal/normal boundary,
Omega and the round-to-nearest overflow threshold, values far below the least
subnormal, signed zeros, infinities and NaN. They build values from integers and powers
of two only (no rounding anywhere), so they share no code with the backends.
"""

from __future__ import annotations

import numpy as np

from raabb.formats import Format
from raabb.vectors import Vectors

#: the formats the random bit-exactness tests cover: every E of the brief (2, 3, 5, 8, 10,
#: 11) and every M (1, 2, 3, 7, 10, 23, 26, 27, 51, 52) appears, each with both
#: subnormal modes somewhere
FORMATS = [
    Format(2, 1), Format(2, 2, "ftz"), Format(2, 3), Format(3, 1, "ftz"), Format(3, 2),
    Format(3, 7), Format(5, 2, "ftz"), Format(5, 3), Format(5, 10), Format(5, 10, "ftz"),
    Format(5, 27), Format(8, 1), Format(8, 7), Format(8, 7, "ftz"), Format(8, 23),
    Format(8, 26, "ftz"), Format(8, 52), Format(10, 3, "ftz"), Format(10, 26), Format(10, 27),
    Format(10, 51, "ftz"), Format(11, 1), Format(11, 3, "ftz"), Format(11, 10),
    Format(11, 23), Format(11, 26), Format(11, 27, "ftz"), Format(11, 51), Format(11, 52),
    Format(11, 52, "ftz"), Format(3, 52), Format(2, 51, "ftz"),
]

SPECIALS = np.array([0.0, -0.0, np.inf, -np.inf, np.nan])


def next_up(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return np.nextafter(x, np.inf)


def next_down(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return np.nextafter(x, -np.inf)


def _signs(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.where(rng.random(n) < 0.5, -1.0, 1.0)


def boundary_values(fmt: Format) -> np.ndarray:
    """The format's landmark magnitudes (positive): least subnormal, least normal,
    largest subnormal, 1, Omega, and powers of two at the ends of the range."""
    p = fmt.frac_bits
    v = [float(fmt.min_normal), float(fmt.max_finite), 1.0, 2.0 ** fmt.emax,
         2.0 ** fmt.emin * (1 + 2.0 ** -p)]
    if not fmt.ftz:
        v += [float(fmt.min_subnormal), float(fmt.min_normal - fmt.min_subnormal),
              2 * float(fmt.min_subnormal)]
    return np.array(v)


def format_values(fmt: Format, rng: np.random.Generator, n: int, *,
                  specials: bool = True) -> np.ndarray:
    """n values of ``fmt``: log-uniform exponents over the whole range (subnormals with
    IEEE), random significands, landmarks, and (optionally) +-0, +-inf, NaN."""
    M = fmt.frac_bits
    lo = fmt.emin if fmt.ftz else fmt.emin - M
    e = rng.integers(lo, fmt.emax + 1, n)
    sig = rng.integers(1 << M, 1 << (M + 1), n, dtype=np.int64)
    # short significands too: exact differences and products, ties later
    short = rng.random(n) < 0.3
    keep = rng.integers(0, M + 1, n)
    sig = np.where(short, (sig >> (M - keep)) << (M - keep), sig)
    sub = e < fmt.emin                       # a subnormal: fewer significant bits
    sig = np.where(sub, sig >> np.minimum(fmt.emin - e, M + 1), sig)
    e = np.where(sub, fmt.emin, e)
    v = np.ldexp(sig.astype(np.float64), (e - M).astype(np.int64))
    v = np.where((v == 0) & sub, float(fmt.min_positive), v)
    v *= _signs(rng, n)
    marks = boundary_values(fmt)
    k = min(n // 4, 2 * len(marks))
    idx = rng.choice(n, k, replace=False)
    v[idx] = np.resize(marks, k) * _signs(rng, k)
    if specials:
        idx = rng.choice(n, min(n // 10, 5 * len(SPECIALS)), replace=False)
        v[idx] = np.resize(SPECIALS, len(idx))
    return v


def grid_points(fmt: Format, rng: np.random.Generator, n: int) -> np.ndarray:
    """Positive values of the format's grid with unbounded exponent at precision p, from
    far below the least subnormal to far above Omega (the rounding candidates)."""
    M = fmt.frac_bits
    e = rng.integers(max(fmt.emin - M - 6, -1080), min(fmt.emax + 4, 1024), n)
    sig = rng.integers(1 << M, 1 << (M + 1), n, dtype=np.int64)
    with np.errstate(over="ignore", under="ignore"):
        v = np.ldexp(sig.astype(np.float64), (e - M).astype(np.int64))
    return np.where(np.isfinite(v), v, float(fmt.max_finite))


def binary64_inputs(fmt: Format, rng: np.random.Generator, n: int) -> np.ndarray:
    """n binary64 inputs for ``convert``: grid points, exact ties (midpoints, also of the
    subnormal grid and at Q/2), each +-1 binary64 ulp; log-uniform values over all of
    binary64; Omega and the RNE overflow threshold +- ulp; binary64 subnormals; specials."""
    M = fmt.frac_bits
    m = n // 6
    g = grid_points(fmt, rng, m)
    step = np.ldexp(1.0, (np.frexp(g)[1] - 1 - M).astype(np.int64))
    mids = g + step / 2                           # exact: p + 1 <= 53 bits
    with np.errstate(over="ignore"):
        # the subnormal grid's midpoints: odd multiples of Q/2 below the least normal
        q = float(fmt.min_subnormal)
        sub_mids = (2 * rng.integers(0, 1 << min(M, 20), m) + 1) * (q / 2)
        logu = np.ldexp(1 + rng.random(m), rng.integers(-1074, 1024, m))
    omega = float(fmt.max_finite)
    # the RNE overflow threshold is a binary64 unless it lies above DBL_MAX (E11M52)
    thr = float(fmt.rne_overflow_threshold) if not (fmt.exp_bits == 11 and fmt.frac_bits == 52) \
        else omega
    marks = np.concatenate([boundary_values(fmt),
                            [omega, thr, q / 2, q / 4, 3 * q / 4, 5e-324, 2.0 ** -1022,
                             2.0 ** -1023, np.finfo(float).max, float(fmt.min_normal) * 0.75]])
    base = np.concatenate([g, mids, sub_mids, logu, marks])
    with np.errstate(over="ignore"):
        v = np.concatenate([base, next_up(base), next_down(base)])
    v = v[np.isfinite(v)]
    v = rng.permutation(v)[: n - len(SPECIALS)] * _signs(rng, min(len(v), n - len(SPECIALS)))
    return np.concatenate([SPECIALS, v])


def operand_pairs(fmt: Format, rng: np.random.Generator, n: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) pairs of format values for sub and mul that favour hard results: random
    pairs; a - a and a + (-a); neighbours (a, a +- ulp); a tiny b against a large a
    (ties and sticky bits of a - b, also far below a binary64 ulp of a); products near
    Omega, at the RNE threshold, a hair off powers of two (2^emin above all), within a few
    units of a grid point or a midpoint of the format, and far below the least
    subnormal; specials against everything."""
    k = n // 10
    a = format_values(fmt, rng, n)
    b = format_values(fmt, rng, n)
    # a - a, a - (-a)
    b[:k] = a[:k]
    b[k:2 * k] = -a[k:2 * k]
    # neighbours: a and the next value of the format (one ulp of the format apart)
    M = fmt.frac_bits
    s = slice(2 * k, 3 * k)
    ea = np.frexp(np.abs(a[s]))[1] - 1
    ulp = np.ldexp(1.0, (np.maximum(ea, fmt.emin) - M).astype(np.int64))
    with np.errstate(invalid="ignore", over="ignore"):
        b[s] = np.where(np.isfinite(a[s]) & (a[s] != 0), a[s] + ulp * _signs(rng, k), b[s])
    # sub: large a, small b near half an ulp of a (exact ties, just above, just below)
    s = slice(3 * k, 4 * k)
    ea = np.frexp(np.abs(a[s]))[1] - 1
    j = rng.integers(-2, 3, k)
    b[s] = np.where(np.isfinite(a[s]) & (a[s] != 0),
                    np.ldexp(1.0 + (rng.random(k) < 0.5) * 0.5, (ea - M - 1 + j).astype(np.int64))
                    * _signs(rng, k), b[s])
    # mul: products near Omega (b = Omega / a rounded to a power of two, times 1 +- ulp)
    s = slice(4 * k, 5 * k)
    with np.errstate(all="ignore"):
        ea = np.frexp(np.abs(a[s]))[1] - 1
        b[s] = np.where(np.isfinite(a[s]) & (a[s] != 0),
                        np.ldexp(1.0, (fmt.emax - ea + rng.integers(-1, 2, k)).astype(np.int64))
                        * _signs(rng, k), b[s])
    # mul: products far below the least subnormal (tiny times tiny) and at Q/2
    s = slice(5 * k, 6 * k)
    lo = fmt.emin if fmt.ftz else fmt.emin - M
    a[s] = np.ldexp(1.0 + rng.integers(0, 2, k) * 0.5, rng.integers(lo, fmt.emin + 3, k)) \
        * _signs(rng, k)
    b[s] = np.ldexp(1.0 + rng.integers(0, 2, k) * 0.5, rng.integers(-4, 3, k)) * _signs(rng, k)
    # mul: products a hair off a power of two, especially 2^emin, 2^emax and the
    # subnormal/normal boundary: (1 - 2^-p or 1 + j 2^-M) * 2^t (1 + j' 2^-M) round (in
    # binary64) to the power of two with an error of either sign
    s = slice(6 * k, 7 * k)
    near1 = rng.choice([1 - 2.0 ** -(M + 1), 1 + 2.0 ** -M, 1 - 2.0 ** -M, 1 + 2.0 ** (1 - M),
                        1.0], (2, k))
    t = rng.choice([fmt.emin, fmt.emin, fmt.emax, fmt.emin - 1, fmt.emin + 1, 0], k)
    ea = rng.integers(fmt.emin, fmt.emax + 1, k)
    eb = np.clip(t - ea, fmt.emin, fmt.emax)
    with np.errstate(over="ignore"):
        a[s] = np.ldexp(near1[0], ea) * _signs(rng, k)
        b[s] = np.ldexp(near1[1], eb) * _signs(rng, k)
    # sub: a midpoint or grid point of the format minus a b that binary64 cannot hold in
    # full: b = half an ulp of a times (1 +- 2^-M), or b far below a binary64 ulp of a
    s = slice(7 * k, 8 * k)
    ea = np.frexp(np.abs(a[s]))[1] - 1
    jb = rng.integers(0, 12, k)
    mant = np.where(rng.random(k) < 0.5, rng.choice([1 - 2.0 ** -(M + 1), 1 + 2.0 ** -M], k), 1.0)
    eb = np.where(mant != 1.0, ea - M - 1, ea - 53 - jb)
    with np.errstate(all="ignore"):
        b[s] = np.where(np.isfinite(a[s]) & (a[s] != 0),
                        np.ldexp(mant, eb.astype(np.int64)) * _signs(rng, k), b[s])
    # mul: products whose exact value lies within a few units (of 2^-2p relative) of a
    # grid point or a midpoint of the format: B = A^-1 L mod 2^p for odd A and small L
    # (or L near 2^(p-1)), so binary64's fl(a*b) sits on the point and e is tiny
    s = slice(8 * k, 9 * k)
    a[s], b[s] = _near_points(fmt, rng, k)
    ok = _is_value(fmt, a) & _is_value(fmt, b)
    return a[ok], b[ok]


def near_points(fmt: Format, rng: np.random.Generator, k: int,
                t_range: tuple[int, int] | None = None, balanced: bool = False
                ) -> tuple[np.ndarray, np.ndarray]:
    """k pairs of format values whose exact product lies within a few units (of
    2^-2p relative) of a grid point or a midpoint of the format, near 2^t for t in
    ``t_range`` (default: the normal range and a little below); ``balanced``: both
    factors near 2^(t/2) (otherwise the split of exponents is random)."""
    return _near_points(fmt, rng, k, t_range, balanced)


def _near_points(fmt: Format, rng: np.random.Generator, k: int,
                 t_range: tuple[int, int] | None = None, balanced: bool = False
                 ) -> tuple[np.ndarray, np.ndarray]:
    p = fmt.precision
    mod = 1 << p
    half = 1 << (p - 1)
    xs, ys = [], []
    for _ in range(k):
        A = int(rng.integers(1 << (p - 1), mod)) | 1
        L = int(rng.choice([1, -1, 2, -2, 3, half, half + 1, half - 1, half // 2 + 1, 0]))
        B = (pow(A, -1, mod) * L) % mod or 1
        # the product A*B*2^(ka+kb) lands near 2^t, t over the normal range and below
        t = int(rng.integers(*(t_range or (fmt.emin - 2, fmt.emax + 1))))
        top = (A * B).bit_length() - 1
        ka = (t // 2 if balanced else int(rng.integers(fmt.emin, fmt.emax + 1))) - (p - 1)
        kb = t - top - ka
        xs.append(float(np.ldexp(float(A), ka)))
        ys.append(float(np.ldexp(float(B), kb)) if -1074 <= kb + B.bit_length() < 1024 else 1.0)
    sa, sb = _signs(rng, k), _signs(rng, k)
    return np.array(xs) * sa, np.array(ys) * sb


def _is_value(fmt: Format, v: np.ndarray) -> np.ndarray:
    """Which entries are values of ``fmt`` (by integer significand arithmetic)."""
    out = ~np.isfinite(v) | (v == 0)
    fin = np.isfinite(v) & (v != 0)
    mag = np.abs(v[fin])
    mant, ex = np.frexp(mag)
    e = ex.astype(np.int64) - 1                     # mag in [2^e, 2^(e+1))
    qe = (e if fmt.ftz else np.maximum(e, fmt.emin)) - fmt.frac_bits
    n = np.ldexp(mag, -qe)                          # exact: a power-of-two scaling
    ok = (n == np.floor(n)) & (mag <= float(fmt.max_finite))
    if fmt.ftz:
        ok &= mag >= float(fmt.min_normal)
    out[fin] = ok
    return out


def all_values(fmt: Format) -> np.ndarray:
    """Every value of a small format: both zeros, every finite value (subnormals with
    IEEE), both infinities and NaN."""
    M = fmt.frac_bits
    pos = [0.0]
    if not fmt.ftz:
        pos += [s * float(fmt.min_subnormal) for s in range(1, 1 << M)]
    for e in range(fmt.emin, fmt.emax + 1):
        pos += [float(np.ldexp(float(s), e - M)) for s in range(1 << M, 1 << (M + 1))]
    pos = np.array(pos)
    return np.concatenate([pos, -pos, [np.inf, -np.inf, np.nan]])


def dense_binary64(fmt: Format, extra_bits: int = 3) -> np.ndarray:
    """Every binary64 with at most p + extra_bits significant bits from 2^(emin-M-4) to
    2^(emax+2) (both signs): every grid point, midpoint and quarter point of the format,
    each with its two binary64 neighbours; plus the specials."""
    M = fmt.frac_bits
    w = M + extra_bits
    sig = np.arange(1 << w, 1 << (w + 1), dtype=np.float64)
    vals = [np.ldexp(sig, e - w) for e in range(fmt.emin - M - 4, fmt.emax + 3)]
    base = np.concatenate(vals)
    with np.errstate(over="ignore"):
        pos = np.unique(np.concatenate([base, next_up(base), next_down(base)]))
    pos = pos[np.isfinite(pos)]
    return np.concatenate([SPECIALS, pos, -pos])


# --- vectors -------------------------------------------------------------------------------
def uniform_vectors(rng: np.random.Generator, n: int) -> Vectors:
    """Origin and direction in [-1, 1]^3, box min in [-1, 1], extent in (0, 1]."""
    o = rng.uniform(-1, 1, (n, 3))
    d = rng.uniform(-1, 1, (n, 3))
    lo = rng.uniform(-1, 1, (n, 3))
    hi = lo + (1.0 - rng.random((n, 3)))
    return Vectors(o, 1.0 / d, lo, hi, np.zeros((n, 3), bool))


def adversarial_vectors(fmt: Format, rng: np.random.Generator, n: int) -> Vectors:
    """Vectors that stress the format: grazing rays (through box edges and corners),
    origins exactly on faces, axis-parallel rays (flagged, inside and outside the slab),
    huge and tiny coordinates, reciprocals near the format's overflow (Omega, the RNE
    threshold, +- ulp) and subnormal inputs."""
    with np.errstate(all="ignore"):
        o = rng.uniform(-1, 1, (n, 3))
        lo = rng.uniform(-1, 1, (n, 3))
        hi = lo + (1.0 - rng.random((n, 3)))
        d = rng.uniform(-1, 1, (n, 3))
        par = np.zeros((n, 3), bool)
        kind = rng.integers(0, 8, n)
        rows = np.arange(n)
        ax = rng.integers(0, 3, n)
        # 0: a ray from the origin through a corner of the box (grazes two or three faces)
        sel = kind == 0
        corner = np.where(rng.random((n, 3)) < 0.5, lo, hi)
        d[sel] = (corner - o)[sel]
        # 1: origin exactly on a face of the box (lo or hi of one axis)
        sel = kind == 1
        face = np.where(rng.random(n) < 0.5, lo[rows, ax], hi[rows, ax])
        o[rows[sel], ax[sel]] = face[sel]
        # 2: axis-parallel on one axis (flagged), origin inside or outside that slab
        sel = kind == 2
        par[rows[sel], ax[sel]] = True
        # 3: huge coordinates (near the format's Omega) and tiny boxes
        sel = kind == 3
        scale = float(fmt.max_finite) * rng.choice([0.25, 0.5, 1.0], n)
        o[sel] *= scale[sel, None]
        lo[sel] *= scale[sel, None]
        hi[sel] = lo[sel] + (hi - lo)[sel] * scale[sel, None]
        # 4: subnormal / tiny coordinates of the format
        sel = kind == 4
        tiny = float(fmt.min_normal) * rng.choice([2.0 ** -3, 0.5, 1.0, 4.0], n)
        o[sel] *= tiny[sel, None]
        lo[sel] *= tiny[sel, None]
        hi[sel] = lo[sel] + (hi - lo)[sel] * tiny[sel, None]
        # 5: directions near zero: reciprocals near the format's overflow
        sel = kind == 5
        omega = float(fmt.max_finite)
        thr = float(min(fmt.rne_overflow_threshold, fmt.max_finite * 2 if fmt.exp_bits < 11
                        else fmt.max_finite))
        big = rng.choice([omega, next_up(np.array(omega))[()], next_down(np.array(omega))[()],
                          thr, next_down(np.array(thr))[()], 2 * omega], n)
        inv = np.where(np.isfinite(d), 1.0 / np.where(d == 0, 1.0, d), 1.0)
        inv[rows[sel], ax[sel]] = (big * np.sign(rng.uniform(-1, 1, n)))[sel]
        # 6: grazing along a face: the ray is parallel-ish to one face and just touches it
        sel = kind == 6
        d[rows[sel], ax[sel]] = np.ldexp(1.0, -rng.integers(20, 60, n))[sel]
        o[rows[sel], ax[sel]] = np.where(rng.random(n) < 0.5, lo[rows, ax], hi[rows, ax])[sel]
        # 7: flat box (lo == hi on one axis) hit head-on
        sel = kind == 7
        hi[rows[sel], ax[sel]] = lo[rows[sel], ax[sel]]
        inv_d = 1.0 / d
        keep_inv = kind == 5
        inv = np.where(keep_inv[:, None], inv, inv_d)
        inv = np.where(np.isfinite(inv) & (inv != 0), inv, 1.0)
        hi = np.maximum(hi, lo)
        ok = np.isfinite(o).all(1) & np.isfinite(lo).all(1) & np.isfinite(hi).all(1)
        return Vectors(o[ok], inv[ok], lo[ok], hi[ok], par[ok])
