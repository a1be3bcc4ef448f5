"""The fast exact reference equals the plain Fraction definition (raabb/reference.py).

Rows the binary64 filter leaves to the rationals (seed 0, measured with
``exact_hits(..., return_undecided=True)``): uniform 0 of 10^6, raabb 0 of 10^6, hard
30,747 of 200,000 (15 %, near-ties and t-values beyond 2^1020 by construction).
"""

from __future__ import annotations

import numpy as np
import pytest

from raabb import reference as R
from raabb import vectors as V


def _fraction(v: V.Vectors) -> np.ndarray:
    return np.array([R.exact_hit_scalar(*(getattr(v, f)[i] for f in V.FIELDS))
                     for i in range(len(v))], dtype=bool)


def _near_ties(rng: np.random.Generator, m: int) -> V.Vectors:
    """Rays aimed at a box edge or corner, then moved by a few ulps: exact answers hinge
    on the last bits, on both sides of the tie."""
    lo = rng.uniform(-1, 1, (m, 3)) * np.exp2(rng.integers(-30, 30, (m, 1)))
    hi = lo + np.abs(lo) * np.exp2(rng.uniform(-20, 1, (m, 3))) + 2.0**-1000
    p = np.where(rng.random((m, 3)) < 0.5, lo, hi)
    free = rng.integers(0, 3, m)
    p[np.arange(m), free] = (lo + (hi - lo) * rng.random((m, 3)))[np.arange(m), free]
    d = np.where(rng.random((m, 3)) < 0.5, -1.0, 1.0) * np.exp2(rng.uniform(-10, 3, (m, 3)))
    o = p - np.exp2(rng.uniform(-3, 3, (m, 1))) * d
    for _ in range(3):
        step = rng.integers(-1, 2, (m, 3))
        o = np.where(step > 0, np.nextafter(o, np.inf),
                     np.where(step < 0, np.nextafter(o, -np.inf), o))
    return V.Vectors(o, 1.0 / d, lo, hi, np.zeros((m, 3), bool))


@pytest.mark.parametrize("name,n", [("uniform", 2000), ("raabb", 2000), ("hard", 6000)])
def test_exact_hits_equals_fraction_on_workloads(name, n):
    """exact_hits agrees with the Fraction implementation on every workload."""
    v = V.generate(name, n, 17)
    assert np.array_equal(R.exact_hits(v), _fraction(v))


@pytest.mark.parametrize("seed", range(4))
def test_exact_hits_equals_fraction_on_near_ties(seed):
    """Grazing rays a few ulps off an edge: the filter defers them and the rationals agree."""
    v = _near_ties(np.random.default_rng(seed), 1500)
    got, undecided = R.exact_hits(v, return_undecided=True)
    assert undecided > 0
    assert np.array_equal(got, _fraction(v))


def test_exact_ties_are_decided_by_the_filter_and_correct():
    """Dyadic rays through an edge exactly (exact t-value ties) are decided in binary64."""
    v = V.generate("hard", 13 * 800, 3)
    k = V.kinds("hard", 0, len(v))
    g = v[np.flatnonzero((k == "graze-edge-exact") | (k == "graze-corner-exact"))]
    got, undecided = R.exact_hits(g, return_undecided=True)
    assert undecided == 0 and got.all()
    assert np.array_equal(got, _fraction(g))


def test_hard_rows_left_to_the_rationals_agree():
    """The rows the filter cannot decide (huge t-values, near-ties) are right too."""
    v = V.generate("hard", 13 * 1500, 8)
    o, inv, lo, hi, par = v.origin, v.inv_dir, v.box_min, v.box_max, v.parallel
    decided, _ = R._filter(o, inv, lo, hi, par, find_exact=True)
    rest = v[np.flatnonzero(~decided)]
    assert len(rest) > 100
    assert np.array_equal(R.exact_hits(rest), _fraction(rest))
    mpq = np.array([R.exact_hit_mpq(*(getattr(rest, f)[i] for f in V.FIELDS))
                    for i in range(len(rest))])
    assert np.array_equal(mpq, _fraction(rest))


def test_parallel_axes_ignore_inv_dir():
    """A flagged axis's inv_dir (0, inf, anything) does not change the answer."""
    v = V.generate("uniform", 500, 4)
    v.parallel[:, 1] = True
    want = R.exact_hits(v)
    for junk in (0.0, -0.0, np.inf, -np.inf, 1e300):
        v.inv_dir[:, 1] = junk
        assert np.array_equal(R.exact_hits(v), want)
    assert np.array_equal(want, _fraction(v))


def test_closed_box_and_strict_t_max():
    """Touching the box is a hit; a box wholly behind the origin, or touched only at t = 0,
    is a miss."""
    rows = [  # (origin, inv_dir, box_min, box_max, exact)
        ((0, 0, 0), (1, 1, 1), (1, -1, -1), (1, 1, 1), True),      # flat box, head on
        ((0, 0, 0), (1, 1, 1), (1, 1, 1), (2, 2, 2), True),        # through a corner
        ((0, 0, 0), (1, 1, 1), (-2, -2, -2), (0, 0, 0), False),     # touched only at t = 0
        ((0, 0, 0), (-1, 1, 1), (1, -1, -1), (2, 1, 1), False),     # behind
        ((0, 2, 0), (1, 1, 1), (1, -1, -1), (2, 1, 1), False),      # beside
    ]
    v = V.Vectors.from_rows([{"origin": o, "inv_dir": i, "box_min": a, "box_max": b,
                              "parallel": [False] * 3} for o, i, a, b, _ in rows])
    assert list(R.exact_hits(v)) == [r[-1] for r in rows]
    assert list(_fraction(v)) == [r[-1] for r in rows]


def test_empty_input():
    """No vectors, no answers."""
    assert R.exact_hits(V.Vectors.empty()).shape == (0,)


def test_error_free_transformations():
    """two_prod's residual is exact, and the exactness predicates say so only when true."""
    rng = np.random.default_rng(5)
    x, y = rng.standard_normal(1000), rng.standard_normal(1000)
    p, e = R.two_prod(x, y)
    from fractions import Fraction
    assert all(Fraction(a) * Fraction(b) == Fraction(pp) + Fraction(ee)
               for a, b, pp, ee in zip(x[:200], y[:200], p, e))
    assert R.mul_is_exact(np.array([3.0, 0.1, 0.0]), np.array([0.5, 0.1, 1e300]),
                          np.array([1.5, 0.1 * 0.1, 0.0])).tolist() == [True, False, True]
    assert R.sub_is_exact(np.array([1.0, 1.0]), np.array([0.25, 1e-30]),
                          np.array([0.75, 1.0 - 1e-30])).tolist() == [True, False]
