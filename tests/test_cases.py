"""Every literal case of tests/cases.py, on every concrete backend, and its exact answer."""

from __future__ import annotations

import pytest

from raabb import algorithms
from raabb.arith import ray_box
from raabb.reference import exact_hits

from tests.cases import CASES


def test_case_names_are_unique():
    """Case names identify regressions, so each is used once."""
    names = [c.name for c in CASES]
    assert len(names) == len(set(names))


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_case(backend, case):
    """The backend gives the case's expected decision; the reference its exact answer."""
    v = case.vectors().validate(case.name)
    ar = backend(case.fmt, case.sem)
    r = v.row(0)
    if ar.VECTORISED:
        cols = [tuple(getattr(v, f).T) for f in ("origin", "inv_dir", "box_min", "box_max",
                                                 "parallel")]
        ray, box = ray_box(ar, *cols)
    else:
        ray, box = ray_box(ar, r["origin"], r["inv_dir"], r["box_min"], r["box_max"],
                           r["parallel"])
    out = algorithms.get(case.algorithm).intersects(ar, ray, box)
    got = bool(ar.to_numpy(out).reshape(-1)[0]) if ar.VECTORISED else out.b
    assert got is case.expected_hit, case.why
    if case.exact_hit is not None:
        assert bool(exact_hits(v)[0]) is case.exact_hit
