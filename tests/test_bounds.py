"""The width-skipping bound is honest (raabb/backends/bounds.py).

The claim the sweep relies on: where decide_bounds(alg, Format(E, M0, s)) says "decided",
the numpy emulation gives that decision at every width M >= M0. These tests check it
width by width against the emulation, for several algorithms, formats and semantics, on
uniform, raabb and hard vectors.
"""

from __future__ import annotations

import numpy as np
import pytest

from raabb import algorithms
from raabb import vectors as V
from raabb.arith import Round
from raabb.backends.bounds import BoundsArith, decide_bounds
from raabb.formats import Format, Semantics
from raabb.run import decide

M0S = (1, 2, 4, 9, 20, 44)
SEMANTICS = {
    "default": Semantics(),
    "propagate-zero": Semantics(nan_minmax="propagate", zero_times_inf="zero"),
    "ternary-directed": Semantics(nan_minmax="ternary", ftz_convert="directed", ftz_ops="directed"),
}


def _check(alg_name: str, e: int, sub: str, sem: Semantics, v: V.Vectors,
           widths=range(1, 53), m0s=M0S) -> tuple[int, int]:
    """Assert the claim for every M0 in m0s; return (decided lanes, lanes)."""
    alg = algorithms.get(alg_name)
    hits = {m: decide(alg, Format(e, m, sub), v, sem) for m in widths}
    decided_total = 0
    for m0 in m0s:
        d, h = decide_bounds(alg, Format(e, m0, sub), v, sem)
        decided_total += int(d.sum())
        for m in widths:
            if m < m0:
                continue
            bad = np.flatnonzero(d & (hits[m] != h))
            assert not len(bad), (f"{alg_name} E={e} {sub} {sem}: decided at M0={m0} but the "
                                  f"emulation differs at M={m} for rows {bad[:5]}: "
                                  f"{v.row_hex(int(bad[0]))}")
    return decided_total, len(v) * len(m0s)


@pytest.fixture(scope="module")
def mixed() -> V.Vectors:
    """uniform, raabb and hard vectors (every hard kind), 2600 in all."""
    return V.Vectors.concat([V.generate("uniform", 600, 21), V.generate("raabb", 600, 21),
                             V.generate("hard", 1400, 21)])


@pytest.mark.parametrize("alg", ["interval", "naive", "robust"])
@pytest.mark.parametrize("e,sub", [(5, "ieee"), (8, "ftz"), (11, "ieee")])
@pytest.mark.parametrize("sem", ["default", "propagate-zero"])
def test_decided_vectors_keep_their_decision_at_every_wider_width(mixed, alg, e, sub, sem):
    """Every vector the bound decides at M0 has that decision at every M >= M0."""
    decided, total = _check(alg, e, sub, SEMANTICS[sem], mixed, widths=range(1, 53, 3))
    assert decided > 0.3 * total      # not vacuous


@pytest.mark.parametrize("alg,e", [("interval", 11), ("interval", 8), ("robust", 5)])
def test_decided_vectors_keep_their_decision_under_flopoco(mixed, alg, e):
    """The claim under FloPoCo's datapath (its range, overflow to inf, phase-1 converter)."""
    sem = Semantics(overflow="inf", convert="phase1", zero_sign="rne")
    decided, total = _check(alg, e, "flopoco", sem, mixed, widths=range(1, 53, 3))
    assert decided > 0.3 * total


@pytest.mark.slow
@pytest.mark.parametrize("alg", [n for n, a in algorithms.BUILTINS.items()
                                 if a.width_independent])
@pytest.mark.parametrize("e,sub", [(2, "ieee"), (3, "ftz"), (5, "ftz"), (8, "ieee"), (10, "ieee"),
                                   (11, "ftz")])
@pytest.mark.parametrize("sem", list(SEMANTICS))
def test_decided_vectors_keep_their_decision_exhaustive(alg, e, sub, sem):
    """The same claim at every width 1..52, every built-in algorithm whose operations do
    not depend on the width (the sweep uses the bound only for those: pbrt's gamma, Ize's
    ulps and Embree's widened reciprocals change with M, so a decision at M0 need not hold
    at M > M0; test_width_dependent_designs_are_emulated_at_every_width)."""
    v = V.Vectors.concat([V.generate("uniform", 1000, 5), V.generate("hard", 3000, 5)])
    _check(alg, e, sub, SEMANTICS[sem], v, m0s=(1, 3, 6, 12, 30, 52))


def test_uniform_vectors_are_mostly_decided():
    """On uniform vectors the bound decides almost everything from M0 = 8 on (skipping pays)."""
    v = V.generate("uniform", 20000, 1)
    d, _ = decide_bounds(algorithms.get("interval"), Format(11, 8), v)
    assert d.mean() > 0.99


def test_a_too_narrow_bound_is_caught(monkeypatch, mixed):
    """Mutation: a bound that assumes four more bits than M0 is caught by the check."""
    orig = BoundsArith.__init__

    def narrow(self, fmt, *a, **k):
        orig(self, fmt, *a, **k)
        self._rel = 2.0 ** -(fmt.frac_bits + 4)

    monkeypatch.setattr(BoundsArith, "__init__", narrow)
    with pytest.raises(AssertionError, match="decided at M0"):
        _check("interval", 11, "ieee", SEMANTICS["default"], V.generate("uniform", 3000, 2),
               widths=range(1, 12), m0s=(1, 2, 4))


def test_representable_values_are_fixed_points():
    """representable(x) is true exactly for the values of F(E, M0) (and +-inf)."""
    ar = BoundsArith(Format(5, 3))
    # E=5, M=3: 1.0, 1.125 (1.001b), 2^-14 (least normal), 2^-17 (least subnormal), Omega 61440
    x = np.array([1.0, 1.125, 1.0625, 2.0**-14, 2.0**-17, 3 * 2.0**-17, 2.0**-18, 61440.0,
                  65536.0, np.inf, -0.0, 1e-300])
    assert ar.representable(x).tolist() == [True, True, False, True, True, True, False, True,
                                            False, True, True, False]
    ftz = BoundsArith(Format(5, 3, "ftz"))
    assert ftz.representable(np.array([2.0**-14, 2.0**-17])).tolist() == [True, False]


def test_constants_and_nan_constant():
    """Constant operands give exact points; a NaN constant is surely NaN and compares false."""
    ar = BoundsArith(Format(8, 4))
    nan, one, half = ar.const(float("nan")), ar.const(1.0), ar.const(0.5)
    c = ar.lt(one, nan)
    assert not c.t and c.f
    p = ar.is_nan(ar.mul(nan, one, rnd=Round.UP))
    assert p.t and not p.f
    d = ar.sub(one, half, rnd=Round.DOWN)
    m = ar.mul(one, half, rnd=Round.UP)
    assert (d.lo, d.hi, m.lo, m.hi) == (0.5, 0.5, 0.5, 0.5)


def test_width_dependent_designs_are_emulated_at_every_width():
    """The sweep never lets the bound decide for a width-dependent design: with and without
    skipping it gives the same counts, and every vector of such a row is emulated."""
    from raabb.sweep import run_sweep

    widths = [Format(8, m) for m in (2, 5, 9)]
    for name in ("embree-robust", "pbrt"):
        assert not algorithms.get(name).width_independent
        a = run_sweep(widths, [name], "hard", 3000, 4, skip=True)
        b = run_sweep(widths, [name], "hard", 3000, 4, skip=False)
        assert [r.false_hits for r in a.rows] == [r.false_hits for r in b.rows]
        assert [r.false_misses for r in a.rows] == [r.false_misses for r in b.rows]
        assert all(r.emulated == r.n for r in a.rows)
