"""The theorem and its lemmas, as z3 queries built from the one algorithm definition.

**Theorem (no false miss).** For a format F = (E, M, subnormals), hardware semantics S
and input format I (binary64 by default): for every input vector of I -- finite values;
box min <= box max per axis; a non-parallel axis has a non-zero inverse direction; a
parallel axis has its flag set and any inverse direction (finite or +-inf) -- if the exact slabs test
(:func:`raabb.reference.exact_hit`) says HIT, the algorithm at (F, S) says HIT.

The queries here are about the **abstract** interpretation
(:class:`raabb.backends.abstract.AbstractArith`), whose executions include every
concrete execution at (F, S) (proofs/no_false_miss.md, §2). Each query asserts the
negation of a lemma: *unsat* proves the lemma, *sat* gives an abstract witness.

Lemmas for an algorithm with per-axis slabs (one axis function, so one lemma covers x,
y and z):

* **A-miss**: an alive axis (exact: a parallel ray inside the slab, or t_far > 0) does not
  raise its miss flag.
* **A-near** (*contract c*): on an alive axis, t_near is -inf or a finite value that is
  <= the exact t_near or <= 0 (parallel: -inf or <= 0); under the *weak* contract it may
  also be NaN.
* **A-far** (*contract c*): on an alive axis, t_far is +inf or a finite value >= the exact
  t_far and > 0 (parallel: +inf); weak: or NaN.
* **C** (*contract c*): for any three slabs meeting contract c whose exact intervals
  overlap, the algorithm's combine step says HIT.

Theorem <= A-miss, A-near(c), A-far(c), C(c) for one contract c (§3). The prover first
tries C(weak) (true when the min/max units ignore NaN), else C(strong).

A whole-test plug-in (no per-axis split) gets one query: **W**, the theorem itself over
three abstract axes.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import z3

from raabb.arith import Algorithm, AxisInput, Slab, ray_box
from raabb.backends.abstract import ABool, AbstractArith, AIn, AVal
from raabb.formats import FLOAT64, Format, Semantics
from raabb.reference import exact_axis, exact_hit

CONTRACTS = ("weak", "strong")


class Z3RealField:
    """The exact field of :mod:`raabb.reference` on z3 reals and booleans."""

    def const(self, v: Any) -> Any:
        return z3.RealVal(v)

    def sub(self, a: Any, b: Any) -> Any:
        return a - b

    def mul(self, a: Any, b: Any) -> Any:
        return a * b

    def lt(self, a: Any, b: Any) -> Any:
        return a < b

    def le(self, a: Any, b: Any) -> Any:
        return a <= b

    def select(self, c: Any, a: Any, b: Any) -> Any:
        return z3.If(c, a, b)

    def and_(self, p: Any, q: Any) -> Any:
        return z3.And(p, q)

    def or_(self, p: Any, q: Any) -> Any:
        return z3.Or(p, q)

    def not_(self, p: Any) -> Any:
        return z3.Not(p)


@dataclasses.dataclass
class Query:
    """One solver query: the negation of a lemma, plus handles to read a witness.

    Attributes:
        name: the lemma's name (``A-near``, ``C``, ...).
        statement: one line saying what unsat proves.
        assertions: the z3 formulas (their conjunction is the lemma's negation).
        inputs: for axis and whole queries, per axis a dict of the input terms.
        extra: other named terms worth reading from a model.
    """

    name: str
    statement: str
    assertions: list[Any]
    inputs: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)

    def smt2(self) -> str:
        s = z3.Solver()
        s.add(*self.assertions)
        return f"; raabb query {self.name}: unsat proves: {self.statement}\n" + s.to_smt2()


def near_ok(t: AVal, e_near: Any, parallel: Any, contract: str) -> Any:
    """The contract on t_near of an alive axis: -inf, or finite and either <= the exact
    t_near or <= 0 (a t_near <= 0 cannot exclude a hit: the combine step needs t_max > 0
    anyway; this lets a parallel axis give a t_near <= 0 instead of -inf)."""
    ok = z3.Or(t.ninf, z3.And(t.finite, z3.Or(t.r <= 0, z3.And(z3.Not(parallel), t.r <= e_near))))
    return z3.Or(ok, t.nan) if contract == "weak" else ok


def far_ok(t: AVal, e_far: Any, parallel: Any, contract: str) -> Any:
    """The contract on t_far of an alive axis."""
    ok = z3.Or(t.pinf, z3.And(z3.Not(parallel), t.finite, t.r >= e_far, t.r > 0))
    return z3.Or(ok, t.nan) if contract == "weak" else ok


def _axis_inputs(ar: AbstractArith, tag: str) -> tuple[dict[str, Any], AxisInput, list[Any]]:
    par = z3.Bool(f"{ar.prefix}_{tag}par")
    # a parallel axis's inverse direction is arbitrary: finite, or the 1/(+-0) = +-inf a
    # renderer computes (raabb.vectors accepts it there); the other inputs are finite
    o, lo, hi = (ar.fresh_input(f"{tag}{n}") for n in ("o", "lo", "hi"))
    inv = ar.fresh_input(f"{tag}inv", may_be_inf=par)
    pre = [lo.r <= hi.r, z3.Or(par, inv.r != 0)]
    handles = {"origin": o, "inv_dir": inv, "lo": lo, "hi": hi, "parallel": par}
    return handles, AxisInput(o, inv, lo, hi, ABool(par)), pre


def axis_queries(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format = FLOAT64,
                 contract: str = "weak", *, precise: bool = False,
                 goals: tuple[str, ...] = ("A-miss", "A-near", "A-far")) -> list[Query]:
    """A-miss, A-near(contract), A-far(contract) (or the ``goals`` asked for)."""
    assert alg.axis is not None
    out = []
    for goal in goals:
        ar = AbstractArith(fmt, sem, inputs, precise=precise, prefix="a")
        handles, axis_in, pre = _axis_inputs(ar, "")
        slab: Slab = alg.axis(ar, axis_in)
        fd = Z3RealField()
        e_near, e_far, alive = exact_axis(fd, handles["origin"].r, handles["inv_dir"].r,
                                          handles["lo"].r, handles["hi"].r, handles["parallel"])
        par = handles["parallel"]
        if goal == "A-miss":
            bad, st = slab.miss.b, "an alive axis never raises its miss flag"
        elif goal == "A-near":
            bad = z3.Not(near_ok(slab.t_near, e_near, par, contract))
            st = f"t_near of an alive axis is a lower bound ({contract} contract)"
        else:
            bad = z3.Not(far_ok(slab.t_far, e_far, par, contract))
            st = f"t_far of an alive axis is an upper bound > 0 ({contract} contract)"
        q = Query(goal, st, ar.constraints + pre + [alive, bad], [handles],
                  {"t_near": slab.t_near, "t_far": slab.t_far, "miss": slab.miss.b,
                   "e_near": e_near, "e_far": e_far})
        out.append(q)
    return out


def combine_query(alg: Algorithm, fmt: Format, sem: Semantics, contract: str = "weak",
                  *, axes: int = 3, extra_constraints: Any = None) -> Query:
    """C(contract): three contract-meeting slabs with overlapping exact intervals -> HIT."""
    ar = AbstractArith(fmt, sem, prefix="c")
    slabs, cons, extra = [], [], {}
    exact_ok = []
    pars, e_nears, e_fars = [], [], []
    for i in range(axes):
        par = z3.Bool(f"c_par{i}")
        alive = z3.Bool(f"c_alive{i}")
        e_near, e_far = z3.Real(f"c_enear{i}"), z3.Real(f"c_efar{i}")
        t_near, t_far = ar.fresh_value(f"tn{i}_"), ar.fresh_value(f"tf{i}_")
        miss = z3.Bool(f"c_miss{i}")
        cons += [z3.Implies(z3.Not(par), z3.And(e_near <= e_far, alive == (e_far > 0))),
                 z3.Implies(alive, z3.And(z3.Not(miss), near_ok(t_near, e_near, par, contract),
                                          far_ok(t_far, e_far, par, contract)))]
        slabs.append(Slab(t_near, t_far, ABool(miss)))
        exact_ok.append(alive)
        pars.append(par)
        e_nears.append(e_near)
        e_fars.append(e_far)
        extra.update({f"par{i}": par, f"miss{i}": miss, f"e_near{i}": e_near,
                      f"e_far{i}": e_far, f"t_near{i}": t_near, f"t_far{i}": t_far})
    for i in range(axes):
        for j in range(axes):
            if i != j:
                exact_ok.append(z3.Or(pars[i], pars[j], e_nears[i] <= e_fars[j]))
    hit = alg.combine(ar, slabs)
    assertions = ar.constraints + cons + exact_ok + [z3.Not(hit.b)]
    if extra_constraints is not None:
        assertions.append(extra_constraints(extra))
    return Query("C", f"the combine step says HIT for slabs meeting the {contract} contract "
                 "whose exact intervals overlap", assertions, [], extra)


def whole_query(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format = FLOAT64,
                *, precise: bool = False) -> Query:
    """W: the theorem itself over three abstract axes (for whole-test plug-ins)."""
    ar = AbstractArith(fmt, sem, inputs, precise=precise, prefix="w")
    handles, pre = [], []
    for i in "xyz":
        h, _, p = _axis_inputs(ar, i)
        handles.append(h)
        pre += p
    ray, box = ray_box(ar, [h["origin"] for h in handles], [h["inv_dir"] for h in handles],
                       [h["lo"] for h in handles], [h["hi"] for h in handles],
                       [ABool(h["parallel"]) for h in handles])
    hit = alg.intersects(ar, ray, box)
    fd = Z3RealField()
    exact = exact_hit(fd, [h["origin"].r for h in handles], [h["inv_dir"].r for h in handles],
                      [h["lo"].r for h in handles], [h["hi"].r for h in handles],
                      [h["parallel"] for h in handles])
    return Query("W", "exact HIT implies the algorithm's HIT (three axes, one query)",
                 ar.constraints + pre + [exact, z3.Not(hit.b)], handles, {})


def input_value(model: z3.ModelRef, h: AIn) -> Any:
    """An input's value in a model, as a Fraction (or None if unconstrained)."""
    from fractions import Fraction
    v = model.eval(h.r, model_completion=True)
    return Fraction(v.as_fraction()) if z3.is_rational_value(v) else None
