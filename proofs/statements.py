"""The theorem and its lemmas, as z3 queries built from the one algorithm definition.

**Theorem (no false miss).** For a format F = (E, M, subnormals), hardware semantics S
and input format I (binary64 by default): for every input vector of I -- finite values;
box min <= box max per axis; a non-parallel axis has a non-zero inverse direction; a
parallel axis has its flag set and any inverse direction (finite or +-inf) -- if the exact
slabs test (:func:`raabb.reference.exact_hit`) says HIT, the algorithm at (F, S) says HIT.

The queries here are about the **abstract** interpretation
(:class:`raabb.backends.abstract.AbstractArith`), whose executions include every
concrete execution at (F, S) (proofs/no_false_miss.md, §2). Each query is *premises* and
the *negation of a lemma*: unsat proves the lemma, sat gives an abstract witness, and
the premises alone must be satisfiable (else the lemma is vacuous: an error).

An algorithm with per-axis slabs is proved against a **contract** (:class:`Contract`):
what each alive axis's slab (t_near, t_far, miss) promises, and what the combine step
needs. The axis lemmas (one axis function, so one lemma covers x, y and z):

* **A-miss**: an alive axis (exact: a parallel ray inside the slab, or t_far > 0) does not
  raise its miss flag.
* **A-near**: t_near is a lower bound: -inf, or finite and <= 0 or below the exact entry.
  *exact* contract: <= the exact t_near; *format* contract: <= every format value that is
  >= the exact t_near (so a t_near rounded to nearest, never past the next format value,
  is enough when every t_far is a format value >= the exact t_far).
* **A-far**: t_far is +inf, or finite, > 0 and >= the exact t_far (*exact*), or >= every
  format value <= the exact t_far (*format*).
* **A-pair** (the *pair* contract, for designs whose error bounds only balance across two
  axes, such as round-to-nearest slabs with a widened t_far): for two axes a and b,
  alive, whose exact intervals overlap (e_near(a) <= e_far(b) and e_near(b) <= e_far(a),
  or either parallel), t_near(a) <= t_far(b); with **A-near+** (t_near is not +inf) and
  **A-far+** (t_far is +inf or > 0) per axis.
* **C** (combine): for any three slabs meeting the contract whose exact intervals
  overlap, the combine step says HIT.
* **G** (glue): the contract, instantiated at the exact values of three real input axes
  with exact HIT, makes the combine step say HIT: the step from the lemmas to the theorem
  as one mechanical query (Theorem 3.1 of proofs/no_false_miss.md).

Theorem <= A-miss, A-near(c), A-far(c) [or A-near+, A-far+, A-pair], C(c), G(c).

**W**, the theorem itself over three abstract axes in one query, is the route for a
whole-test plug-in and a mechanical confirmation for the others where it finishes.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from typing import Any

import z3

from raabb.arith import Algorithm, AxisInput, Slab, ray_box
from raabb.backends.abstract import ABool, AbstractArith, AIn, AVal, ext_le
from raabb.formats import FLOAT64, Format, Semantics
from raabb.reference import exact_axis, exact_hit

NAN_POLICIES = ("weak", "strong")


@dataclasses.dataclass(frozen=True)
class Contract:
    """What an alive axis's slab promises (module docstring).

    Attributes:
        nan: ``weak`` (a NaN t-value is allowed: the combine step ignores it) or
            ``strong`` (no NaN on an alive axis).
        near, far: ``exact`` or ``format`` bound on t_near / t_far (ignored with pair).
        pair: the two-axis contract (A-near+, A-far+, A-pair).
        rel: the relative-slack contract with slack c (a Fraction, 0 <= c < 1): t_near <=
            phi(e_near) and t_far >= phi(e_far), phi(e) = e + c |e| (monotone), for designs
            whose round-to-nearest errors a widening of t_far makes up.
    """

    nan: str = "weak"
    near: str = "exact"
    far: str = "exact"
    pair: bool = False
    rel: Fraction | None = None

    @property
    def name(self) -> str:
        """``weak``, ``strong``, ``weak+near-format``, ``strong+pair``, ``weak+rel=1/16``..."""
        if self.pair:
            return f"{self.nan}+pair"
        if self.rel is not None:
            return f"{self.nan}+rel={self.rel}"
        extra = [f"{side}-format" for side, k in (("near", self.near), ("far", self.far))
                 if k == "format"]
        return "+".join([self.nan, *extra])

    @classmethod
    def parse(cls, name: str) -> "Contract":
        parts = name.split("+")
        kw: dict = {"nan": parts[0]}
        for p in parts[1:]:
            if p == "pair":
                kw["pair"] = True
            elif p.startswith("rel="):
                kw["rel"] = Fraction(p[4:])
            else:
                kw[p.split("-")[0]] = "format"
        return cls(**kw)

    def phi(self, e: Any) -> Any:
        """The relative-slack bound e + c |e| (z3 term)."""
        c = z3.RealVal(f"{self.rel.numerator}/{self.rel.denominator}")
        return z3.If(e >= 0, e * (1 + c), e * (1 - c))

    @property
    def axis_lemmas(self) -> tuple[str, ...]:
        return ("A-miss", "A-near+", "A-far+") if self.pair else ("A-miss", "A-near", "A-far")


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


class _FreeProducts(Z3RealField):
    """The exact field with every product a fresh real: the glue lemma G needs only how the
    reference combines t1 = (lo - o) * inv and t2 = (hi - o) * inv (min, max, signs,
    pairwise order), not their values, so G over free products is more general than over
    the real ones (its unsat implies theirs) and linear."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.products: dict = {}

    def mul(self, a: Any, b: Any) -> Any:
        # one name per product term (z3 shares equal terms, so their ids are equal; the
        # terms are kept alive here, else a freed id could be reused by another term)
        key = (a.get_id(), b.get_id())
        if key not in self.products:
            self.products[key] = (a, b, z3.Real(f"{self.prefix}_prod{len(self.products)}"))
        return self.products[key][2]


@dataclasses.dataclass
class Query:
    """One solver query: premises and the negation of a lemma, plus handles for a witness.

    Attributes:
        name: the lemma's name (``A-near``, ``C``, ...).
        statement: one line saying what unsat proves.
        premises: the formulas a witness must satisfy besides the negated lemma (the
            algorithm's constraints, the preconditions, the lemma's hypotheses).
        goal: the negated lemma.
        domain: the premises that speak of inputs (or exact values) alone: if they are
            unsatisfiable the lemma's case is empty by definition, not vacuous.
        inputs: for axis and whole queries, per axis a dict of the input terms.
        extra: other named terms worth reading from a model.
        pinned: for a symbolic query, the format constants an algorithm constant equals at
            the format it was built at (AbstractArith.pinned): the prover adds
            ``fmt_<name> == value`` to the query's relations.
    """

    name: str
    statement: str
    premises: list[Any]
    goal: Any
    domain: list[Any] = dataclasses.field(default_factory=list)
    inputs: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)
    pinned: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def assertions(self) -> list[Any]:
        return [*self.premises, self.goal]

    def smt2(self) -> str:
        s = z3.Solver()
        s.add(*self.assertions)
        return f"; raabb query {self.name}: unsat proves: {self.statement}\n" + s.to_smt2()


# --- the contract as formulas ----------------------------------------------------------------
def _weak(ok: Any, t: AVal, c: Contract) -> Any:
    return z3.Or(ok, t.nan) if c.nan == "weak" else ok


def near_ok(t: AVal, parallel: Any, c: Contract, below: Any) -> Any:
    """t_near of an alive axis meets the contract: -inf, or finite and <= 0 or (not
    parallel) ``below`` its bound (t.r <= the exact t_near, or <= a format value >= it).
    A t_near <= 0 cannot exclude a hit: the combine step needs t_max > 0 anyway."""
    ok = z3.Or(t.ninf, z3.And(t.finite, z3.Or(t.r <= 0, z3.And(z3.Not(parallel), below))))
    return _weak(ok, t, c)


def far_ok(t: AVal, parallel: Any, c: Contract, above: Any) -> Any:
    """t_far of an alive axis meets the contract: +inf, or (not parallel) finite, > 0 and
    ``above`` its bound (t.r >= the exact t_far, or >= a format value <= it)."""
    ok = z3.Or(t.pinf, z3.And(z3.Not(parallel), t.finite, above, t.r > 0))
    return _weak(ok, t, c)


def near_plus(t: AVal, c: Contract) -> Any:
    """A-near+: t_near is not +inf."""
    return _weak(z3.Or(t.ninf, t.finite), t, c)


def far_plus(t: AVal, c: Contract) -> Any:
    """A-far+: t_far is +inf or positive."""
    return _weak(z3.Or(t.pinf, z3.And(t.finite, t.r > 0)), t, c)


def pair_le(tn: AVal, tf: AVal, c: Contract) -> Any:
    """A-pair's conclusion: t_near(a) <= t_far(b) (either may be NaN under weak)."""
    ok = z3.And(z3.Not(tn.nan), z3.Not(tf.nan), ext_le(tn, tf))
    return z3.Or(ok, tn.nan, tf.nan) if c.nan == "weak" else ok


def _axis_inputs(ar: AbstractArith, tag: str) -> tuple[dict[str, Any], AxisInput, list[Any]]:
    par = z3.Bool(f"{ar.prefix}_{tag}par")
    # a parallel axis's inverse direction is arbitrary: finite, or the 1/(+-0) = +-inf a
    # renderer computes (raabb.vectors accepts it there); the other inputs are finite
    o, lo, hi = (ar.fresh_input(f"{tag}{n}") for n in ("o", "lo", "hi"))
    inv = ar.fresh_input(f"{tag}inv", may_be_inf=par)
    pre = [lo.r <= hi.r, z3.Or(par, inv.r != 0)]
    handles = {"origin": o, "inv_dir": inv, "lo": lo, "hi": hi, "parallel": par}
    return handles, AxisInput(o, inv, lo, hi, ABool(par)), pre


def _exact(h: dict) -> tuple[Any, Any, Any]:
    return exact_axis(Z3RealField(), h["origin"].r, h["inv_dir"].r, h["lo"].r, h["hi"].r,
                      h["parallel"])


# --- per-axis lemmas ---------------------------------------------------------------------------
AXIS_STATEMENTS = {
    "A-miss": "an alive axis never raises its miss flag",
    "A-near": "t_near of an alive axis is a lower bound ({c} contract)",
    "A-far": "t_far of an alive axis is an upper bound > 0 ({c} contract)",
    "A-near+": "t_near of an alive axis is not +inf ({c} contract)",
    "A-far+": "t_far of an alive axis is +inf or > 0 ({c} contract)",
}


def axis_query(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, c: Contract,
               lemma: str, *, facts: str = "base", symbolic: bool = False) -> Query:
    """One per-axis lemma (A-miss, A-near, A-far, A-near+, A-far+) under contract c.
    ``symbolic``: the format constants are symbols (AbstractArith; a format-free query:
    the caller adds the relations of the class)."""
    assert alg.axis is not None
    ar = AbstractArith(fmt, sem, inputs, facts=facts, prefix="a", symbolic=symbolic)
    h, axis_in, pre = _axis_inputs(ar, "")
    slab: Slab = alg.axis_slab(ar, axis_in)
    e_near, e_far, alive = _exact(h)
    par = h["parallel"]
    extra = {"t_near": slab.t_near, "t_far": slab.t_far, "miss": slab.miss.b,
             "e_near": e_near, "e_far": e_far}
    hyp: list[Any] = []
    if lemma == "A-miss":
        bad = slab.miss.b
    elif lemma == "A-near+":
        bad = z3.Not(near_plus(slab.t_near, c))
    elif lemma == "A-far+":
        bad = z3.Not(far_plus(slab.t_far, c))
    elif lemma == "A-near":
        below = slab.t_near.r <= (e_near if c.rel is None else c.phi(e_near))
        if c.near == "format":
            # the negation: some format value v >= e_near lies below t_near
            v = ar.format_value("vnear")
            hyp.append(v.r >= e_near)
            ar.constraints += ar.format_value_facts([v], [slab.t_near])
            below, extra["bound"] = slab.t_near.r <= v.r, v
        bad = z3.Not(near_ok(slab.t_near, par, c, below))
    elif lemma == "A-far":
        above = slab.t_far.r >= (e_far if c.rel is None else c.phi(e_far))
        if c.far == "format":
            w = ar.format_value("wfar")
            hyp.append(w.r <= e_far)
            ar.constraints += ar.format_value_facts([w], [slab.t_far])
            above, extra["bound"] = slab.t_far.r >= w.r, w
        bad = z3.Not(far_ok(slab.t_far, par, c, above))
    else:
        raise ValueError(lemma)
    st = AXIS_STATEMENTS[lemma].format(c=c.name)
    ar.enrich([bad, *hyp])
    return Query(lemma, st, [*ar.sliced([bad, *hyp]), *pre, alive, *hyp], bad,
                 [*ar.input_constraints, *pre, alive], [h], extra, dict(ar.pinned))


def rel_slack(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format) -> Fraction | None:
    """The slack c of the relative-slack contract to try: (1 + u')^n - 1 with u' = u/(1+u),
    u = 2^-(M+1), n the most round-to-nearest operations on one path into t_near -- the
    first-order bound on how far above the exact entry n roundings to nearest can put it.
    None when t_near has no such operation (the exact or format contracts apply) or c >= 1.
    A candidate only: the lemmas decide whether the design meets it."""
    ar = AbstractArith(fmt, sem, inputs, prefix="r")
    _, axis_in, _ = _axis_inputs(ar, "")
    n = ar.nearest_steps(alg.axis_slab(ar, axis_in).t_near)
    if n == 0:
        return None
    u = Fraction(1, 2 ** (fmt.frac_bits + 1))
    c = (1 + u / (1 + u)) ** n - 1
    return c if c < 1 else None


def pair_query(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, c: Contract,
               *, facts: str = "rich") -> Query:
    """A-pair: two alive axes whose exact intervals overlap: t_near(a) <= t_far(b)."""
    assert alg.axis is not None
    ar = AbstractArith(fmt, sem, inputs, facts=facts, prefix="p")
    ha, in_a, pre_a = _axis_inputs(ar, "a")
    hb, in_b, pre_b = _axis_inputs(ar, "b")
    sa = alg.axis_slab(ar, in_a)
    sb = alg.axis_slab(ar, in_b)
    en_a, ef_a, alive_a = _exact(ha)
    en_b, ef_b, alive_b = _exact(hb)
    # the two exact intervals overlap (both ways: any exact HIT has both, so the lemma
    # need not hold for a pair no HIT contains)
    overlap = z3.Or(ha["parallel"], hb["parallel"], z3.And(en_a <= ef_b, en_b <= ef_a))
    # every rounding result of each axis is a format value: the facts between the values
    # feeding t_near(a) and those feeding t_far(b) (x <= w => R(x) <= w, spacing)
    ar.constraints += ar.format_value_facts([sa.t_near], [sb.t_far])
    bad = z3.Not(pair_le(sa.t_near, sb.t_far, c))
    ar.enrich([bad])
    return Query("A-pair", f"t_near(a) <= t_far(b) for two alive axes whose exact "
                 f"intervals overlap ({c.name} contract)",
                 [*ar.sliced([bad]), *pre_a, *pre_b, alive_a, alive_b, overlap], bad,
                 [*ar.input_constraints, *pre_a, *pre_b, alive_a, alive_b, overlap], [ha, hb],
                 {"t_near": sa.t_near, "t_far": sb.t_far, "e_near": en_a, "e_far": ef_b})


# --- the combine step ------------------------------------------------------------------------
def _slab_premises(c: Contract, slabs: list[Slab], e_near: list, e_far: list, par: list,
                   alive: list) -> list[Any]:
    """What contract c promises about three slabs, given their exact values (C and G)."""
    n = len(slabs)
    out = []
    for i, s in enumerate(slabs):
        if c.pair:
            ok = z3.And(near_plus(s.t_near, c), far_plus(s.t_far, c))
        else:
            below, above = s.t_near.r <= e_near[i], s.t_far.r >= e_far[i]
            if c.rel is not None:
                below, above = s.t_near.r <= c.phi(e_near[i]), s.t_far.r >= c.phi(e_far[i])
            if c.near == "format":
                # "t_near <= every format value >= e_near", instantiated at the values the
                # combine step compares it with: every t_far (a format value) and 0. The
                # instances are implied by the contract, so C with them is sound.
                inst = [z3.Implies(z3.And(slabs[j].t_far.finite, slabs[j].t_far.r >= e_near[i]),
                                   s.t_near.r <= slabs[j].t_far.r) for j in range(n)]
                below = z3.And(*inst, z3.Implies(e_near[i] <= 0, s.t_near.r <= 0))
            if c.far == "format":
                inst = [z3.Implies(z3.And(slabs[j].t_near.finite, slabs[j].t_near.r <= e_far[i]),
                                   s.t_far.r >= slabs[j].t_near.r) for j in range(n)]
                above = z3.And(*inst)
            ok = z3.And(near_ok(s.t_near, par[i], c, below), far_ok(s.t_far, par[i], c, above))
        out.append(z3.Implies(alive[i], z3.And(z3.Not(s.miss.b), ok)))
    if c.pair:
        for i in range(n):
            for j in range(n):
                ov = z3.Or(par[i], par[j], z3.And(e_near[i] <= e_far[j], e_near[j] <= e_far[i]))
                out.append(z3.Implies(z3.And(alive[i], alive[j], ov),
                                      pair_le(slabs[i].t_near, slabs[j].t_far, c)))
    return out


def _free_slabs(ar: AbstractArith, n: int) -> tuple[list[Slab], dict]:
    slabs, extra = [], {}
    for i in range(n):
        t_near, t_far = ar.fresh_value(f"tn{i}_"), ar.fresh_value(f"tf{i}_")
        miss = z3.Bool(f"{ar.prefix}_miss{i}")
        slabs.append(Slab(t_near, t_far, ABool(miss)))
        extra.update({f"miss{i}": miss, f"t_near{i}": t_near, f"t_far{i}": t_far})
    return slabs, extra


def combine_query(alg: Algorithm, fmt: Format, sem: Semantics, c: Contract, *, axes: int = 3,
                  extra_constraints: Any = None) -> Query:
    """C(c): three contract-meeting slabs with overlapping exact intervals -> HIT."""
    ar = AbstractArith(fmt, sem, prefix="c")
    slabs, extra = _free_slabs(ar, axes)
    pars = [z3.Bool(f"c_par{i}") for i in range(axes)]
    alive = [z3.Bool(f"c_alive{i}") for i in range(axes)]
    e_nears = [z3.Real(f"c_enear{i}") for i in range(axes)]
    e_fars = [z3.Real(f"c_efar{i}") for i in range(axes)]
    exact = []
    for i in range(axes):
        exact.append(z3.Implies(z3.Not(pars[i]), z3.And(e_nears[i] <= e_fars[i],
                                                        alive[i] == (e_fars[i] > 0))))
        exact.append(alive[i])
        for j in range(axes):
            if i != j:
                exact.append(z3.Or(pars[i], pars[j], e_nears[i] <= e_fars[j]))
        extra.update({f"par{i}": pars[i], f"e_near{i}": e_nears[i], f"e_far{i}": e_fars[i]})
    cons = _slab_premises(c, slabs, e_nears, e_fars, pars, alive)
    hit = alg.combined(ar, slabs)
    premises = [*ar.constraints, *cons, *exact]
    if extra_constraints is not None:
        premises.append(extra_constraints(extra))
    return Query("C", f"the combine step says HIT for slabs meeting the {c.name} contract "
                 "whose exact intervals overlap", premises, z3.Not(hit.b), exact, [], extra)


def glue_query(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format,
               c: Contract) -> Query:
    """G(c): for three real input axes with exact HIT, slabs meeting contract c at their
    exact values make the combine step say HIT (the lemmas-to-theorem step, mechanically)."""
    ar = AbstractArith(fmt, sem, inputs, prefix="g")
    handles, pre = [], []
    for i in "xyz":
        h, _, p = _axis_inputs(ar, i)
        handles.append(h)
        pre += p
    fd = _FreeProducts("g")
    ex = [exact_axis(fd, h["origin"].r, h["inv_dir"].r, h["lo"].r, h["hi"].r, h["parallel"])
          for h in handles]
    par = [h["parallel"] for h in handles]
    slabs, extra = _free_slabs(ar, 3)
    cons = _slab_premises(c, slabs, [e[0] for e in ex], [e[1] for e in ex], par,
                          [e[2] for e in ex])
    hit = alg.combined(ar, slabs)
    exact = exact_hit(fd, [h["origin"].r for h in handles], [h["inv_dir"].r for h in handles],
                      [h["lo"].r for h in handles], [h["hi"].r for h in handles], par)
    return Query("G", f"exact HIT and three slabs meeting the {c.name} contract at their "
                 "exact values give the combine step's HIT", [*ar.constraints, *pre, *cons, exact],
                 z3.Not(hit.b), [*ar.input_constraints, *pre, exact], handles, extra)


def whole_query(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format = FLOAT64,
                *, facts: str = "base") -> Query:
    """W: the theorem itself over three abstract axes (for whole-test plug-ins)."""
    ar = AbstractArith(fmt, sem, inputs, facts=facts, prefix="w")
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
    ar.enrich([z3.Not(hit.b)])
    return Query("W", "exact HIT implies the algorithm's HIT (three axes, one query)",
                 [*ar.constraints, *pre, exact], z3.Not(hit.b),
                 [*ar.input_constraints, *pre, exact], handles, {})


def input_value(model: z3.ModelRef, h: AIn) -> Any:
    """An input's value in a model, as a Fraction (or None if unconstrained)."""
    from fractions import Fraction
    v = model.eval(h.r, model_completion=True)
    return Fraction(v.as_fraction()) if z3.is_rational_value(v) else None
