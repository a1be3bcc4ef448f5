"""``prove()``: the no-false-miss theorem for one algorithm, format and semantics.

The verdict has three values (:class:`Verdict` ``.verdict``):

``proved``
    Every lemma query of proofs/statements.py is unsat (abstract interpretation over the
    reals, QF_NRA; see proofs/no_false_miss.md for why that proves the theorem).
``counterexample``
    A concrete input vector that the exact reference calls HIT and the gmpy2 model at the
    format calls MISS -- found from the solver's witnesses or by structured search, and
    always replayed through the gmpy2 model and a plain Fraction reference first.
``unknown``
    A query timed out, or a lemma failed abstractly and no concrete counterexample was
    found in the search budget. Never shown as proved.

Bit-precise cross-checks (z3 FP at the format: special values on an axis the ray can hit)
run beside the lemmas, each time-boxed. They cannot prove anything on their own here;
they must not contradict the lemmas (a contradiction is a :class:`SolverError`, loudly),
and a satisfiable one yields a concrete witness directly.

Queries run in worker processes (``jobs`` at a time) so a timeout or a cancellation
stops them at once (the workers are terminated). Results are cached on disk, keyed by a
hash of the algorithm definition, the format, the semantics, the input format, the
options, the solver version and this package's prover code.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import json
import math
import multiprocessing
import os
import pathlib
import tempfile
import time
from collections.abc import Callable
from fractions import Fraction
from typing import Any

import z3

from raabb.arith import Algorithm
from raabb.backends.z3 import z3_sort_trusted
from raabb.errors import Cancelled, InvalidParameter, SolverError
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics
from raabb.vectors import Vectors

SCHEMA = "raabb.prove/1"
CASES = ("parallel", "pos-below", "pos-inside", "pos-above", "neg-below", "neg-inside",
         "neg-above")
CROSS_GOALS = ("miss", "nan-near", "nan-far", "far-nonpositive", "near-plus-inf")
#: the cross-checks run by default. X[miss] is the one the theorem is about (an alive axis
#: raising its miss flag) and it usually finishes in 0.4-2 s. The four special-value goals
#: are corroboration of the NaN/sign reasoning the lemmas already prove; measured at 21
#: formats (robust, E = 5, 8, 11, M = 1..23, 10 s boxes) each finished at only some
#: formats, in 1-10 s, and in 2 s boxes they cost 3-5 s per proof for mostly "unknown".
#: They run with --crosscheck-goals all.
DEFAULT_CROSS_GOALS = ("miss",)


def parse_cross_goals(spec) -> tuple[str, ...]:
    """``miss``, ``all`` or a comma list of CROSS_GOALS (InvalidParameter otherwise)."""
    if isinstance(spec, (tuple, list)):
        goals = tuple(spec)
    elif spec == "all":
        goals = CROSS_GOALS
    else:
        goals = tuple(g.strip() for g in str(spec).split(",") if g.strip())
    if not goals or any(g not in CROSS_GOALS for g in goals):
        raise InvalidParameter("--crosscheck-goals", "all, or a comma list of "
                               + ", ".join(CROSS_GOALS), spec)
    return tuple(g for g in CROSS_GOALS if g in goals)


def solver_version() -> str:
    return "z3 " + z3.get_version_string()


# --- results ------------------------------------------------------------------------------
@dataclasses.dataclass
class LemmaResult:
    """One query's outcome: ``proved`` (unsat), ``violated`` (sat), ``unknown``."""

    lemma: str
    case: str
    status: str
    seconds: float
    kind: str = "abstract"          # abstract (QF_NRA) | bit-precise (QF_FP)
    detail: str = ""
    second: str = ""                # the second solver's answer, if one was asked
    facts: str = ""                 # the rounding model's level: base | rich
    premises: str = ""              # vacuity: sat (non-vacuous) | unknown (undecided)
    #: format-free (an instance of a lemma proved with symbolic format constants, for every
    #: format of a class whose constants satisfy its relations) | format (at this format)
    scope: str = "format"

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Counterexample:
    vectors: Vectors
    found_by: str
    trace: list[tuple[str, str]]

    def as_dict(self) -> dict:
        r = self.vectors.row_hex(0)
        d = self.vectors.row(0)
        return {"origin": r["origin"], "inv_dir": r["inv_dir"], "box_min": r["box_min"],
                "box_max": r["box_max"], "parallel": r["parallel"],
                "decimal": {k: d[k] for k in ("origin", "inv_dir", "box_min", "box_max")},
                "exact_hit": True, "model_hit": False, "found_by": self.found_by,
                "trace": [f"{op}: {text}" for op, text in self.trace]}


@dataclasses.dataclass
class Verdict:
    verdict: str
    algorithm: str
    fmt: Format
    sem: Semantics
    inputs: Format
    seconds: float
    lemmas: list[LemmaResult]
    contract: str = ""
    counterexample: Counterexample | None = None
    reason: str = ""
    cached: bool = False
    route: str = ""
    solver: str = dataclasses.field(default_factory=lambda: solver_version())
    #: how the step from the lemmas to the theorem was checked (G, W; see _glue_text)
    glue: dict = dataclasses.field(default_factory=dict)
    #: the check that the engines run what the proof covers (proofs/conformance.py)
    conformance: dict = dataclasses.field(default_factory=dict)
    #: which base per-axis lemmas were format-free instances and which per format, and why
    #: (_Proof.format_free; {} for a proof that did not consider it)
    format_free: dict = dataclasses.field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        return {"proved": 0, "counterexample": 1}.get(self.verdict, 3)

    def as_dict(self) -> dict:
        d = {"schema": SCHEMA, "verdict": self.verdict, "algorithm": self.algorithm,
             "exp_bits": self.fmt.exp_bits, "frac_bits": self.fmt.frac_bits,
             "subnormals": self.fmt.subnormals, "semantics": self.sem.relevant(self.fmt),
             "inputs": self.inputs.name if self.inputs != FLOAT64 else "float64",
             "seconds": round(self.seconds, 4), "solver": self.solver,
             "contract": self.contract, "route": self.route, "cached": self.cached,
             "glue": self.glue, "conformance": self.conformance,
             "format_free": self.format_free,
             "vacuity": self.vacuity, "lemmas": [x.as_dict() for x in self.lemmas]}
        if self.counterexample is not None:
            d["counterexample"] = self.counterexample.as_dict()
        if self.reason:
            d["reason"] = self.reason
        return d

    @classmethod
    def from_dict(cls, d: dict, alg_name: str, fmt: Format, sem: Semantics,
                  inputs: Format) -> "Verdict":
        cx = None
        if "counterexample" in d:
            c = d["counterexample"]
            v = Vectors.from_rows([{k: ([float.fromhex(x) for x in c[k]] if k != "parallel"
                                        else c[k]) for k in
                                    ("origin", "inv_dir", "box_min", "box_max", "parallel")}])
            cx = Counterexample(v, c["found_by"], [tuple(t.split(": ", 1)) for t in c["trace"]])
        return cls(d["verdict"], alg_name, fmt, sem, inputs, d["seconds"],
                   [LemmaResult(**x) for x in d["lemmas"]], d.get("contract", ""), cx,
                   d.get("reason", ""), True, d.get("route", ""),
                   d.get("solver", solver_version()), d.get("glue", {}),
                   d.get("conformance", {}), d.get("format_free", {}))

    @property
    def vacuity(self) -> dict:
        """How many abstract queries had their premises shown satisfiable (a vacuous one is
        an error, so never part of a verdict)."""
        asked = [x for x in self.lemmas if x.premises]
        return {"checked": len(asked), "satisfiable": sum(x.premises == "sat" for x in asked),
                "empty_cases": sum(x.premises == "empty" for x in asked),
                "undecided": sum(x.premises == "unknown" for x in asked)}


# --- worker side ------------------------------------------------------------------------------
#: in a worker process: the tasks of the proof that forked it (set by _init_worker; the
#: parent never shares one list between proofs, so concurrent prove() calls do not race)
_TASKS: list[dict] = []


def _init_worker(tasks: list[dict]) -> None:
    global _TASKS
    _TASKS = tasks
    import signal

    # a worker is stopped with SIGTERM (pool.terminate): the default action, not the
    # handler a front installed in the process it was forked from (that printed tracebacks)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the parent's to handle
    from raabb.isolation import die_with_parent

    die_with_parent()        # a query worker never outlives the proof (SIGKILL included)


def _case_constraint(case: str, h: dict) -> Any:
    o, inv, lo, hi, par = (h["origin"].r, h["inv_dir"].r, h["lo"].r, h["hi"].r, h["parallel"])
    if case == "parallel":
        return par
    sign, where = case.split("-")
    sc = inv > 0 if sign == "pos" else inv < 0
    if where == "any":
        return z3.And(z3.Not(par), sc)
    oc = {"below": o < lo, "inside": z3.And(lo <= o, o <= hi), "above": o > hi}[where]
    return z3.And(z3.Not(par), sc, oc)


#: the second axis of an A-pair query is split by direction only
PAIR_B_CASES = ("parallel", "pos-any", "neg-any")


def _model_inputs(m: z3.ModelRef, handles: dict) -> dict:
    out = {}
    for k in ("origin", "inv_dir", "lo", "hi"):
        v = m.eval(handles[k].r, model_completion=True)
        out[k] = str(Fraction(v.as_fraction())) if z3.is_rational_value(v) else "0"
    out["parallel"] = z3.is_true(m.eval(handles["parallel"], model_completion=True))
    return out


def _run_task(i: int) -> dict:
    """Build and solve task i (in a worker). Returns a plain dict (picklable)."""
    task = _TASKS[i]
    t0 = time.monotonic()
    try:
        solve = {"axis": _solve_axis, "pair": _solve_pair, "cross": _solve_cross,
                 "whole": _solve_whole}[task["kind"]]
        return solve(task, t0)
    except z3.Z3Exception as e:
        return {"status": "unknown", "seconds": time.monotonic() - t0, "detail": f"z3 error: {e}"}


#: staged solving of the queries that fail as often as they hold (abstract_solver): the
#: SMT core, then nlsat, each with this share of the time left (at most STAGE_MAX s), then
#: the SMT core with the rest
STAGE_SHARE, STAGE_MAX = 0.25, 8.0


def _fresh(assertions: list) -> tuple[z3.Context, list]:
    """The assertions copied into a new z3 context.

    z3's heuristics follow the ids of the terms, and the ids of a query built in a worker
    depend on what that worker built before (which of the two workers took which task
    first: a scheduling race). Measured on robust at E11M1 under ftz-plain, the same proof
    run twice from a fresh process took 12.2 s and 8.1 s (abstract queries' CPU 17.6 s and
    12.5 s). Copied into a fresh context, a query's ids depend on the query alone, so its
    time is repeatable and does not depend on the order the pool ran the tasks in.
    """
    ctx = z3.Context()
    return ctx, [a.translate(ctx) for a in assertions]


def _staged_check(q_assertions: list, left: float, staged: bool, race: bool = False):
    """(status, solver): the SMT core alone, or staged SMT / nlsat / SMT (abstract_solver),
    on a copy of the assertions in a fresh context (_fresh): the solver and its model are in
    that context (translate a model back before evaluating the caller's terms in it)."""
    t0 = time.monotonic()
    ctx, q_assertions = _fresh(q_assertions)
    stages = [("smt", left)]
    if race:
        # both cores at once (the caller's query is the only one running): measured on W of
        # the whole-test robust at E11M10, unsat in 87.9 s raced against 83.2 s for the SMT
        # core alone, where staging (8 s SMT, 8 s nlsat, then SMT again) did not finish in
        # the 100 s the proof leaves W
        stages = [("race", left)]
    elif staged:
        box = min(STAGE_MAX, STAGE_SHARE * left)
        stages = [("smt", box), ("nlsat", box), ("smt", None)]
    status, s = "unknown", None
    for core, box in stages:
        rest = left - (time.monotonic() - t0)
        box = rest if box is None else min(box, rest)
        if box <= 0.05:
            break
        s = abstract_solver(race=core == "race", core=core, ctx=ctx)
        s.set(timeout=max(1, int(box * 1000)))
        s.add(*q_assertions)
        status = _check(s)
        if status != "unknown":
            break
    return status, s


def abstract_solver(race: bool = False, core: str = "smt",
                    ctx: z3.Context | None = None) -> z3.Solver:
    """The solver for abstract (QF_NRA + booleans) queries.

    Preprocessing first -- constant propagation, solving the many defining equations of
    the abstract values, eliminating unconstrained terms -- then z3's SMT core with its
    nonlinear arithmetic. Measured on robust's A-near at E11M23: 1.9 s -> 0.34 s for two
    cases. Models are translated back through the tactics' model converters.

    ``core``: ``smt`` (z3's SMT core) or ``nlsat``. Measured on A-pair queries of a widened
    round-to-nearest design (E8M4): where the lemma fails, nlsat answers sat in under a
    second and the SMT core not in 120 s; where it holds, the SMT core answers unsat in
    seconds and nlsat not in 120 s. The queries that fail as often as they hold (the rich
    model, A-pair, W) are staged (_staged_check); the base per-axis lemmas of
    directed-rounding designs hold, and the SMT core alone answers them fastest. ``race``
    runs both in parallel threads: for the vacuity checks, which are satisfiable and short,
    and for W when it is the proof's only query (the whole-test route, two workers). On two
    busy cores it starves the SMT core, so the lemmas are staged instead.
    """
    ctx = ctx or z3.main_ctx()
    core = (z3.ParOr("smt", "qfnra-nlsat", ctx=ctx) if race else
            {"smt": "smt", "nlsat": "qfnra-nlsat"}[core])
    return z3.Then("simplify", "propagate-values", "solve-eqs", "elim-uncnstr", core,
                   ctx=ctx).solver()


def _check(solver: z3.Solver) -> str:
    r = solver.check()
    if r == z3.unsat:
        return "proved"
    if r == z3.sat:
        return "violated"
    return "unknown"


def _second(task: dict, solver: z3.Solver, status: str, kind: str, name: str) -> dict:
    """Ask the second solver (if any) about the same query; record its answer."""
    from proofs import second

    other = task.get("second")
    if not other or status == "unknown" or not second.supports(other, kind):
        return {}
    t0 = time.monotonic()
    answer, text = second.opinion(other, list(solver.assertions()), task.get("second_timeout", 30.0),
                                  kind=kind)
    out = {"second": answer, "second_seconds": time.monotonic() - t0}
    if answer != "unknown" and answer != status:
        d = _evidence_dir(task, "raabb-disagreement-")
        path = d / f"{name}.{other}.smt2"
        path.write_text(text)
        (d / f"{name}.z3.smt2").write_text(solver.to_smt2())
        out["disagreement"] = str(path)
    return out


def _evidence_dir(task: dict, prefix: str) -> pathlib.Path:
    """Where queries a SolverError points to are kept: the --export-smt2 directory, else a
    fresh temporary one."""
    d = pathlib.Path(task.get("export") or tempfile.mkdtemp(prefix=prefix))
    d.mkdir(parents=True, exist_ok=True)
    return d


def _export(task: dict, name: str, text: str) -> None:
    d = task.get("export")
    if d:
        p = pathlib.Path(d)
        p.mkdir(parents=True, exist_ok=True)
        (p / f"{name}.smt2").write_text(text)


#: the time box of a vacuity check (the premises alone: satisfiable in well under a second
#: for every built-in; "unknown" is reported as undecided, never as non-vacuous)
VACUITY_SECONDS = 5.0
#: per worker: built queries, keyed by what they depend on (the seven cases of a lemma share
#: one query; building it is a large part of a small query's time)
_BUILT: dict = {}


def _built(key: tuple, build: Callable[[], Any]) -> Any:
    if key not in _BUILT:
        _BUILT[key] = build()
    return _BUILT[key]


def _solve_abstract(task: dict, q: Any, extra: list, name: str, t0: float) -> tuple[dict, Any]:
    """Vacuity, then the lemma: (result dict, the model if violated)."""
    left = task["timeout"]
    if task.get("premises_of"):
        # the premises are those of another query of the proof (checked there)
        premises = "shared"
    else:
        premises = _vacuity(task, q, extra, name, t0, left)
        if isinstance(premises, dict):
            return premises, None
    staged = task.get("facts") == "rich" or task.get("kind") in ("pair", "whole")
    if task.get("export"):
        from proofs.second import smt2_text

        _export(task, name, smt2_text([*q.assertions, *extra]))
    status, s = _staged_check([*q.assertions, *extra], left - (time.monotonic() - t0), staged,
                              race=task.get("race", False))
    out = {"status": status, "seconds": time.monotonic() - t0, "detail": q.statement,
           "premises": premises}
    if s is None:
        out["detail"] = "timeout"
        return out, None
    out.update(_second(task, s, status, "abstract", name))
    if status == "unknown":
        out["detail"] = s.reason_unknown() or "timeout"
    return out, (s.model().translate(z3.main_ctx()) if status == "violated" else None)


def _vacuity(task: dict, q: Any, extra: list, name: str, t0: float, left: float) -> str | dict:
    """Whether the premises are satisfiable: ``sat``, ``unknown``, ``empty`` (no input has
    the case: then the result dict of a lemma proved for the empty set), or the result
    dict of a vacuous query (an error the parent raises)."""
    ctx, premises_ = _fresh([*q.premises, *extra])
    vac = abstract_solver(race=True, ctx=ctx)
    vac.set(timeout=max(1, int(min(VACUITY_SECONDS, left) * 1000)))
    vac.add(*premises_)
    premises = {"proved": "unsat", "violated": "sat", "unknown": "unknown"}[_check(vac)]
    if premises == "unsat":
        ctx, domain = _fresh([*q.domain, *extra])
        dom = abstract_solver(race=True, ctx=ctx)
        dom.set(timeout=max(1, int(min(VACUITY_SECONDS, left) * 1000)))
        dom.add(*domain)
        if _check(dom) == "proved":
            # no input has this case (a positive direction with the box behind the origin
            # is never alive): the lemma holds for the empty set, by the exact definition
            return {"status": "proved", "seconds": time.monotonic() - t0, "premises": "empty",
                    "detail": "no input has this case"}
        path = _evidence_dir(task, "raabb-vacuous-") / f"{name}.premises.smt2"
        path.write_text(vac.to_smt2())
        return {"status": "unknown", "seconds": time.monotonic() - t0, "premises": "unsat",
                "vacuous": str(path), "detail": "the premises are unsatisfiable"}
    return premises


def _solve_axis(task: dict, t0: float) -> dict:
    from proofs.statements import Contract, axis_query

    c = Contract.parse(task["contract"])
    key = ("axis", task["lemma"], task["contract"], task["facts"])
    # a format-free task carries its symbolic query (built in the parent, which hashed it
    # for the cache key; the fork hands it over) and the relations of its class
    q = task.get("query") or _built(key, lambda: axis_query(
        task["alg"], task["fmt"], task["sem"], task["inputs"], c, task["lemma"],
        facts=task["facts"]))
    h = q.inputs[0]
    name = f"{q.name}-{task['contract']}-{task['facts']}-{task['case']}"
    if task.get("query") is not None:
        name += "-format-free"
    extra = [_case_constraint(task["case"], h), *task.get("relations", ())]
    out, m = _solve_abstract(task, q, extra, name, t0)
    if m is not None:
        out["witness"] = _model_inputs(m, h)
    return out


def _solve_pair(task: dict, t0: float) -> dict:
    from proofs.statements import Contract, pair_query

    c = Contract.parse(task["contract"])
    key = ("pair", task["contract"], task["facts"])
    q = _built(key, lambda: pair_query(task["alg"], task["fmt"], task["sem"], task["inputs"], c,
                                       facts=task["facts"]))
    ha, hb = q.inputs
    extra = [_case_constraint(task["case"], ha), _case_constraint(task["case_b"], hb)]
    name = f"A-pair-{task['contract']}-{task['facts']}-{task['case']}-{task['case_b']}"
    out, m = _solve_abstract(task, q, extra, name, t0)
    if m is not None:
        out["witness_axes"] = [_model_inputs(m, ha), _model_inputs(m, hb)]
    return out


def _solve_whole(task: dict, t0: float) -> dict:
    from proofs.statements import whole_query

    q = whole_query(task["alg"], task["fmt"], task["sem"], task["inputs"], facts=task["facts"])
    out, m = _solve_abstract(task, q, [], f"W-{task['facts']}", t0)
    if m is not None:
        out["witness_axes"] = [_model_inputs(m, h) for h in q.inputs]
    return out


def _solve_cross(task: dict, t0: float) -> dict:
    """A bit-precise special-value query on one axis at the format (z3 FP)."""
    from raabb.arith import AxisInput
    from raabb.backends.z3 import Z3FPArith, ZBool, ZIn, fp_to_float

    fmt, sem, inputs = task["fmt"], task["sem"], task["inputs"]
    ar = Z3FPArith(fmt, sem, inputs)
    srt = ar.in_sort
    o, inv, lo, hi = (z3.FP(n, srt) for n in ("o", "inv", "lo", "hi"))
    par = z3.Bool("parallel_flag")  # not "par": a reserved word of SMT-LIB 2.6
    pre = [z3.Not(z3.fpIsNaN(v)) for v in (o, inv, lo, hi)]
    pre += [z3.Not(z3.fpIsInf(v)) for v in (o, lo, hi)]
    pre += [z3.Or(par, z3.Not(z3.fpIsInf(inv)))]      # a parallel axis's 1/(+-0) = +-inf
    pre += [z3.fpLEQ(lo, hi), z3.Or(par, z3.Not(z3.fpIsZero(inv)))]
    zero = z3.FPVal(0.0, srt)
    # alive (exact): comparisons of the inputs only, so exact in the input sort
    alive = z3.If(par, z3.And(z3.fpLEQ(lo, o), z3.fpLEQ(o, hi)),
                  z3.If(z3.fpGT(inv, zero), z3.fpGT(hi, o), z3.fpLT(lo, o)))
    slab = task["alg"].axis_slab(ar, AxisInput(ZIn(o), ZIn(inv), ZIn(lo), ZIn(hi), ZBool(par)))
    tn, tf = slab.t_near.t, slab.t_far.t
    goal = task["goal"]
    bad = {"miss": slab.miss.b,
           "nan-near": z3.fpIsNaN(tn),
           "nan-far": z3.fpIsNaN(tf),
           "far-nonpositive": z3.And(z3.Not(z3.fpIsNaN(tf)), z3.fpLEQ(tf, z3.FPVal(0.0, ar.sort))),
           "near-plus-inf": z3.And(z3.fpIsInf(tn), z3.Not(z3.fpIsNegative(tn)))}[goal]
    s = z3.Solver()
    s.set(timeout=max(1, int(task["timeout"] * 1000)))
    s.add(*pre, alive, bad)
    _export(task, f"X-{goal}", s.to_smt2())
    status = _check(s)
    out = {"status": status, "seconds": time.monotonic() - t0,
           "detail": f"bit-precise: an alive axis can give {goal}"}
    out.update(_second(task, s, status, "bit-precise", f"X-{goal}"))
    if status == "violated":
        m = s.model()
        out["witness"] = {k: fp_to_float(m.eval(v, model_completion=True))
                          for k, v in (("origin", o), ("inv_dir", inv), ("lo", lo), ("hi", hi))}
        out["witness"]["parallel"] = z3.is_true(m.eval(par, model_completion=True))
        # a model is evidence only once replayed: by z3's own evaluator, and through the
        # gmpy2 model of the same axis (z3's bit-blasting has been caught wrong: see
        # raabb/backends/z3.py); a model failing either is a solver bug, not a witness
        holds = z3.is_true(m.eval(z3.And(*s.assertions()), model_completion=True))
        if not (holds and _cross_replays(task, goal, out["witness"])):
            path = _evidence_dir(task, "raabb-bad-model-") / f"X-{goal}.z3.smt2"
            path.write_text(s.to_smt2())
            out["bad_model"] = str(path)
            out["detail"] = ("z3's model fails replay ("
                             + ("gmpy2 model disagrees" if holds else "z3's evaluator rejects it")
                             + ")")
    elif status == "unknown":
        out["detail"] = s.reason_unknown() or "timeout"
    return out


def _cross_replays(task: dict, goal: str, w: dict) -> bool:
    """Whether the gmpy2 model of the axis, on the witness, is alive and shows the goal."""
    from raabb.arith import AxisInput
    from raabb.backends.mpfr import MpfrArith, to_float

    ar = MpfrArith(task["fmt"], task["sem"], task["inputs"])
    o, inv, lo, hi, par = w["origin"], w["inv_dir"], w["lo"], w["hi"], w["parallel"]
    alive = (lo <= o <= hi) if par else (hi > o if inv > 0 else lo < o)
    slab = task["alg"].axis_slab(ar, AxisInput(ar.input(o), ar.input(inv), ar.input(lo),
                                          ar.input(hi), ar.flag(par)))
    tn, tf = to_float(slab.t_near), to_float(slab.t_far)
    shows = {"miss": bool(slab.miss.b), "nan-near": math.isnan(tn), "nan-far": math.isnan(tf),
             "far-nonpositive": tf <= 0, "near-plus-inf": tn == math.inf}[goal]
    return alive and shows


# --- parent side -------------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _prover_code_hash() -> str:
    h = hashlib.sha256()
    here = pathlib.Path(__file__).parent
    root = here.parent / "raabb"
    for p in sorted([*here.glob("*.py"), root / "arith.py", root / "reference.py",
                     root / "backends" / "abstract.py", root / "backends" / "z3.py",
                     root / "backends" / "mpfr.py", root / "formats.py"]):
        if p.exists():
            h.update(p.read_bytes())
    return h.hexdigest()


def cache_dir() -> pathlib.Path:
    d = os.environ.get("RAABB_CACHE")
    if d:
        return pathlib.Path(d)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "raabb" / "proofs"


def algorithm_key(alg: Algorithm) -> str | None:
    """What identifies alg's definition for the cache: its source_key (built-ins, plug-in
    files: a hash of their text), else a hash of its functions' source code; None (never
    cached) when neither exists. A plug-in's key covers its own file, not modules it
    imports: after editing those, prove with --no-cache."""
    if alg.source_key:
        return alg.source_key
    h = hashlib.sha256(alg.name.encode())
    for f in (alg.axis, alg.whole, alg.combine):
        if f is None:
            continue
        if isinstance(f, functools.partial):           # its bound arguments matter too
            h.update(repr((f.args, sorted(f.keywords.items()))).encode())
            f = f.func
        try:
            h.update(inspect.getsource(f).encode())
        except (OSError, TypeError):
            return None
    return h.hexdigest()


def cache_key(alg_key: str, fmt: Format, sem: Semantics, inputs: Format, options: dict) -> str:
    """The cache entry's name, for an algorithm whose algorithm_key is alg_key."""
    blob = json.dumps({"alg": alg_key, "fmt": fmt.as_dict(),
                       "sem": sem.relevant(fmt), "inputs": inputs.as_dict(), "options": options,
                       "solver": solver_version(), "code": _prover_code_hash()},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _cache_path(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, *,
                crosscheck: float, second_solver: str | None,
                crosscheck_goals=DEFAULT_CROSS_GOALS) -> pathlib.Path | None:
    alg_key = algorithm_key(alg)
    if alg_key is None:
        return None                                    # an unidentifiable definition
    options = {"crosscheck": crosscheck > 0, "second_solver": second_solver}
    goals = parse_cross_goals(crosscheck_goals)
    if crosscheck > 0 and goals != DEFAULT_CROSS_GOALS:
        # entries written before the default became X[miss] alone ran all five goals (a
        # superset): they stay valid for the default, and a wider set gets its own key
        options["crosscheck_goals"] = list(goals)
    return cache_dir() / f"{cache_key(alg_key, fmt, sem, inputs, options)}.json"


def cached(alg: Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
           inputs: Format = FLOAT64, *, crosscheck: float = 2.0,
           second_solver: str | None = None,
           crosscheck_goals=DEFAULT_CROSS_GOALS) -> "Verdict | None":
    """The verdict prove() would return from its cache, or None (no entry, or unreadable)."""
    path = _cache_path(alg, fmt, sem, inputs, crosscheck=crosscheck, second_solver=second_solver,
                       crosscheck_goals=crosscheck_goals)
    return _read_cache(path, alg, fmt, sem, inputs)


def _read_cache(path: pathlib.Path | None, alg: Algorithm, fmt: Format, sem: Semantics,
                inputs: Format) -> "Verdict | None":
    t0 = time.monotonic()
    if path is None:
        return None
    try:
        v = Verdict.from_dict(json.loads(path.read_text()), alg.name, fmt, sem, inputs)
    except (OSError, ValueError, KeyError, TypeError):
        return None  # a damaged entry is ignored (prove() rewrites it)
    v.seconds = time.monotonic() - t0
    return v


# --timeout bounds the whole proof: a query never gets less than this (z3 needs a moment to
# answer "timeout"), and the parent waits this long past the deadline for those answers
MIN_QUERY_SECONDS = 0.05
COLLECT_GRACE = 0.25


def _submit_rank(task: dict) -> int:
    """Submission order of a round's queries (expected cost, longest first)."""
    if task["kind"] in ("whole", "cross"):
        return 0
    return {"A-far": 1, "A-near": 2}.get(task.get("lemma", ""), 3)


class _Pool:
    """A fork pool over one proof's tasks that can be terminated at once.

    With the fork start method the initializer's arguments reach the workers through the
    fork itself: the tasks (which hold the algorithm, possibly a plug-in's functions) are
    never pickled.
    """

    def __init__(self, jobs: int, tasks: list[dict]) -> None:
        ctx = multiprocessing.get_context("fork")
        self._pool = ctx.Pool(processes=jobs, initializer=_init_worker, initargs=(tasks,))

    def submit(self, i: int):
        return self._pool.apply_async(_run_task, (i,))

    def close(self, *, terminate: bool) -> None:
        if terminate:
            self._pool.terminate()
        else:
            self._pool.close()
        self._pool.join()


def _wait(pending: dict, deadline: float, should_stop, on_progress, done_count: list,
          total: int, enough: Callable[[dict], bool] | None = None) -> dict:
    """Collect results as they finish; honours the deadline and should_stop. ``enough``:
    called with the results so far; true stops the wait (the rest is marked not run)."""
    results = {}
    while pending:
        if should_stop is not None and should_stop():
            raise Cancelled("the proof was cancelled")
        for key in list(pending):
            ar = pending[key]
            if ar.ready():
                results[key] = ar.get()
                del pending[key]
                done_count[0] += 1
                if on_progress:
                    on_progress(done_count[0], total)
        if pending and enough is not None and enough(results):
            for key in pending:
                results[key] = {"status": "unknown", "seconds": 0.0, "detail": NOT_NEEDED}
            pending.clear()
            break
        if pending:
            if time.monotonic() > deadline:
                for key in pending:
                    results[key] = {"status": "unknown", "seconds": 0.0, "detail": "timeout"}
                pending.clear()
                break
            time.sleep(0.01)
    return results


def prove(alg: Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
          inputs: Format = FLOAT64, *, timeout: float = 120.0, jobs: int = 1,
          crosscheck: float = 2.0, search_budget: float = 20.0,
          export_smt2: str | None = None, use_cache: bool = True,
          second_solver: str | None = None, second_timeout: float = 30.0,
          glue_timeout: float = 0.0, route: str = "auto",
          crosscheck_goals=DEFAULT_CROSS_GOALS, format_free: bool = False,
          should_stop: Callable[[], bool] | None = None,
          on_progress: Callable[[int, int], None] | None = None) -> Verdict:
    """Prove no false miss for ``alg`` at ``fmt`` and ``sem``, or find a counterexample.

    Args:
        timeout: seconds for the whole proof (lemma queries, cross-checks and search).
        jobs: queries solved in parallel (worker processes).
        crosscheck: time box per bit-precise cross-check query, seconds (0: none).
        crosscheck_goals: which cross-checks: ``("miss",)`` (default), ``"all"`` or a
            comma list of CROSS_GOALS (see DEFAULT_CROSS_GOALS for why).
        search_budget: seconds of counterexample search after an abstract failure.
        export_smt2: a directory to write every query to (SMT-LIB 2).
        use_cache: read and write the proof cache.
        second_solver: ``cvc5`` or ``bitwuzla``: also ask this solver every query it can
            answer; a disagreement with z3 raises :class:`SolverError` (queries saved).
        second_timeout: its time box per query, seconds.
        glue_timeout: time box of W, the whole theorem in one query, run beside the lemmas of
            a decomposed algorithm as a second mechanical check of the glue (0, the default:
            not run; G checks the glue mechanically either way). Measured: robust's W did
            not finish in 10 s at any of 21 formats (E = 5, 8, 11, M = 1..23), so a few
            seconds' box only cost time. A whole-test plug-in's proof is W (--timeout).
        route: ``auto`` (the contracts in order: exact, format-value, relative slack, pair)
            or ``rn`` (after the base-model lemmas, straight to the relative-slack contract,
            then the search: for round-to-nearest designs, which the exact and format
            contracts cannot prove; the pair contract's slow queries are not tried).
        format_free: prove the base per-axis lemmas format-free where (fmt, sem, inputs) is
            in a class of raabb.backends.abstract.FORMAT_RELATIONS, and reuse those results
            from the cache at every format of the class (with use_cache only: without the
            store a format-free proof would be redone at every format). See
            :meth:`_Proof.format_free`. Off by default (``--format-free`` turns it on) until
            its cost on designs whose base lemmas fail is measured: those pay a failed
            format-free attempt before their per-format queries (pbrt at E8M4, binary64
            inputs: 3.2 s against 1.8 s).
        should_stop: polled; when it returns true the work stops (raises Cancelled).
        on_progress: called as (queries done, queries planned).
    """
    if not (isinstance(jobs, int) and 1 <= jobs <= 64):
        raise InvalidParameter("--jobs", "an integer in 1..64", jobs)
    if not (isinstance(timeout, (int, float)) and 0 < timeout <= 86400 and math.isfinite(timeout)):
        raise InvalidParameter("--timeout", "seconds in (0, 86400]", timeout)
    if not (0 <= crosscheck <= 3600):
        raise InvalidParameter("--crosscheck", "seconds in 0..3600", crosscheck)
    if not (0 <= glue_timeout <= 3600):
        raise InvalidParameter("--glue-timeout", "seconds in 0..3600", glue_timeout)
    if route not in ("auto", "rn"):
        raise InvalidParameter("route", "auto or rn", route)
    from proofs.second import SOLVERS
    if second_solver is not None and second_solver not in SOLVERS:
        raise InvalidParameter("--solver", "one of " + ", ".join(SOLVERS), second_solver)
    t_start = time.monotonic()
    deadline = t_start + timeout
    goals = parse_cross_goals(crosscheck_goals)
    cpath = _cache_path(alg, fmt, sem, inputs, crosscheck=crosscheck, second_solver=second_solver,
                        crosscheck_goals=goals)
    if use_cache:
        v = _read_cache(cpath, alg, fmt, sem, inputs)
        if v is not None:
            return v
    # the proved object is the run object: the engines' composition of the algorithm must
    # be what the lemmas cover (DefinitionMismatch otherwise: an error, never a verdict)
    from proofs.conformance import check_conformance

    verdict = _prove_uncached(alg, fmt, sem, inputs, deadline=deadline, jobs=jobs,
                              crosscheck=crosscheck, search_budget=search_budget,
                              export_smt2=export_smt2, should_stop=should_stop,
                              on_progress=on_progress, second_solver=second_solver,
                              second_timeout=second_timeout, glue_timeout=glue_timeout,
                              route=route, crosscheck_goals=goals,
                              format_free=format_free and use_cache,
                              conformance=lambda: check_conformance(alg, fmt, sem,
                                                                    inputs).as_dict())
    verdict.seconds = time.monotonic() - t_start
    if use_cache and cpath is not None and verdict.verdict != "unknown":
        write_cache_entry(cpath, verdict.as_dict())
    return verdict


def write_cache_entry(path: pathlib.Path, doc: dict) -> None:
    """One JSON document of the proof cache (a verdict, a format-free result), replaced
    atomically (raabb.outputs.write_text: a reader never sees half an entry, a failed write
    leaves no temporary file); a read-only cache only costs time."""
    from raabb.outputs import write_text

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text(path, json.dumps(doc))
    except OSError:
        pass


ROUTES = {
    "exact": "abstract per-axis lemmas A-miss/A-near/A-far over the reals (QF_NRA, 7 input "
             "cases each) + combine lemma C + glue G",
    "format": "abstract per-axis lemmas A-miss/A-near/A-far over the reals (QF_NRA, 7 input "
              "cases each; a format-value contract on {side}) + combine lemma C + glue G",
    "rel": "abstract per-axis lemmas A-miss/A-near/A-far over the reals (QF_NRA, 7 input "
           "cases each; a relative-slack contract t_near <= e + c|e| <= t_far, c from the "
           "design's round-to-nearest steps) + combine lemma C + glue G",
    "pair": "abstract lemmas A-miss/A-near+/A-far+ per axis and A-pair over two axes (QF_NRA) "
            "+ combine lemma C + glue G",
    "whole": "one abstract three-axis query W over the reals (QF_NRA)",
}


def rounding_model_basis(fmt: Format, sem: Semantics) -> str:
    """How the facts the lemmas assume about each rounding are established for fmt."""
    if not fmt.ftz:
        base = "IEEE 754-2019 correct rounding (RTN <= x <= RTP, §7.4 overflow, exact zeros)"
    else:
        base = ("flush-to-zero after unbounded-exponent rounding, converters flush "
                f"'{sem.ftz_convert}', sub/mul flush '{sem.ftz_ops}'")
    if fmt.flopoco:
        base += ", FloPoCo's exponent range"
    if sem.overflow == "inf":
        base += "; overflow to infinity in every direction (F2')"
    if sem.convert == "phase1":
        base += "; phase-1 converters (truncation, one ulp outward even when exact, zeros +0: P1-P4)"
    if sem.zero_sign == "rne":
        base += "; exact zero differences +0 in every direction"
    extra = "; 0*inf := 0" if sem.zero_times_inf == "zero" else ""
    m1 = "; M = 1 needs no FP sort (the lemmas are precision-generic)" if fmt.frac_bits == 1 else ""
    return base + extra + m1


RICH_NOTE = ("; rich facts where needed (error bounds, monotonicity, rounded values are "
             "format values)")


#: the schema of a format-free cache entry, and the time box of one format-free query (it is
#: solved once per class; robust's take 0.3-3 s; a box ran out falls back per format)
FORMAT_FREE_SCHEMA = "raabb.formatfree/1"
FORMAT_FREE_SECONDS = 30.0


def format_free_key(alg_key: str, sem: Semantics, fmt: Format, cls: str, task: dict,
                    query_texts: list[str], extra: list) -> str:
    """The key of a format-free result: the algorithm, the semantics, the class, the
    contract, lemma, case and facts, and a hash of the query itself (its assertions, the
    case and the relations, as a sorted set of SMT-LIB texts: a conjunction's order does
    not matter, and the rich facts' order varies with the hash seed), the solver and this
    package's prover code."""
    h = hashlib.sha256()
    for text in sorted({*query_texts, *(e.sexpr() for e in extra)}):
        h.update(text.encode())
        h.update(b"\0")
    blob = json.dumps({"alg": alg_key, "sem": sem.relevant(fmt), "class": cls,
                       "contract": task["contract"], "lemma": task["lemma"],
                       "case": task["case"], "facts": task["facts"], "query": h.hexdigest(),
                       "solver": solver_version(), "code": _prover_code_hash()},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def format_free_dir() -> pathlib.Path:
    """Where format-free results are kept: beside the proof cache."""
    return cache_dir() / "formatfree"


def _read_format_free(key: str) -> dict | None:
    try:
        d = json.loads((format_free_dir() / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None            # no entry, or a damaged one (rewritten when solved again)
    return d if isinstance(d, dict) and d.get("schema") == FORMAT_FREE_SCHEMA else None


def _write_format_free(key: str, entry: dict) -> None:
    write_cache_entry(format_free_dir() / f"{key}.json", entry)


def _ff_result(task: dict, cls: str, entry: dict, seconds: float, *, cached: bool) -> LemmaResult:
    how = (f"reused (proved at {entry['first_format']} in {entry['seconds']:.2f} s)" if cached
           else "proved now")
    return LemmaResult(f"{task['lemma']}[{task['contract']}]", task["case"], "proved", seconds,
                       detail=f"format-free, class {cls}, {how}: {entry.get('detail', '')}",
                       facts=task["facts"], premises=entry.get("premises", ""),
                       scope="format-free")


def _names(tasks: list[dict]) -> list[str]:
    return [f"{t['lemma']} {t['case']}" for t in tasks]


def _prove_uncached(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, *,
                    conformance: Callable[[], dict], **kw) -> Verdict:
    """The proof, after the conformance check (a DefinitionMismatch there is an error,
    never a verdict); the check's result goes into the verdict."""
    return _Proof(alg, fmt, sem, inputs, **kw).run(conformance)


class _Background:
    """The cross-checks of a format-free proof, started before the conformance check.

    Once the base lemmas are format-free results, what is left at a format is the
    conformance check, C, the format-free keys (building the symbolic queries: Python
    work in this process) and G, 0.3-0.5 s together (measured at E5..E11), and X[miss],
    one bit-precise query of 0.2 s to its 2 s box in a worker. Run one after the other
    they add up; here X[miss] runs in its own worker from the start, beside that Python
    work. Only format-free proofs do this:
    a per-format proof solves the cross-checks in the lemmas' round as before (its two
    workers are busy with the lemmas; a third process would only share the cores).
    """

    def __init__(self, proof: "_Proof", tasks: list[dict]) -> None:
        self.tasks = tasks
        for t in tasks:
            t["timeout"] = min(t.get("timeout", math.inf), proof.left())
        proof.planned += len(tasks)
        self.pool = _Pool(min(proof.jobs, len(tasks)), tasks)
        self.pending = {i: self.pool.submit(i) for i in range(len(tasks))}
        self.closed = False

    def collect(self, proof: "_Proof", needed: bool) -> list[dict]:
        """The results in task order; ``needed`` false: not waited for (NOT_NEEDED)."""
        if needed:
            results = _wait(self.pending, proof.query_deadline + COLLECT_GRACE,
                            proof.should_stop, proof.on_progress, proof.done, proof.planned)
        else:
            results = {i: {"status": "unknown", "seconds": 0.0, "detail": NOT_NEEDED}
                       for i in self.pending}
        self.pending = {}
        self.close()
        return [results.get(i, {"status": "unknown", "seconds": 0.0, "detail": "not run"})
                for i in range(len(self.tasks))]

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.pool.close(terminate=True)


class _Proof:
    """One uncached proof: the rounds of queries, the route, the verdict."""

    def __init__(self, alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, *,
                 deadline: float, jobs: int, crosscheck: float, search_budget: float,
                 export_smt2: str | None, should_stop, on_progress,
                 second_solver: str | None = None, second_timeout: float = 30.0,
                 glue_timeout: float = 0.0, route: str = "auto",
                 crosscheck_goals: tuple = DEFAULT_CROSS_GOALS,
                 format_free: bool = False) -> None:
        self.route_hint = route
        self.use_format_free = format_free
        #: the verdict's format_free field (set by format_free())
        self.ff: dict = {}
        self.cross_goals = crosscheck_goals
        self.alg, self.fmt, self.sem, self.inputs = alg, fmt, sem, inputs
        self.deadline, self.jobs, self.crosscheck = deadline, jobs, crosscheck
        # the queries stop early enough to leave the counterexample search its budget (at
        # most a quarter of the time): a design the lemmas cannot settle is still searched
        self.query_deadline = deadline - min(search_budget,
                                             0.25 * max(0.0, deadline - time.monotonic()))
        self.search_budget, self.export = search_budget, export_smt2
        self.should_stop, self.on_progress = should_stop, on_progress
        self.second = second_solver
        self.glue_timeout = glue_timeout
        self.base = dict(alg=alg, fmt=fmt, sem=sem, inputs=inputs, export=export_smt2,
                         second=second_solver, second_timeout=second_timeout)
        self.lemmas: list[LemmaResult] = []
        self.done = [0]
        self.planned = 0
        self.unfinished: list[str] = []
        self.rich_used = False
        self._cross: list = []
        self.searched = 0.0
        #: the cross-checks started early (run(): format-free proofs only)
        self._bg: _Background | None = None

    # --- solving ------------------------------------------------------------------------
    def left(self) -> float:
        return max(MIN_QUERY_SECONDS, self.query_deadline - time.monotonic())

    def solve_here(self, q, name: str) -> tuple[str, float]:
        """An abstract query in this process (C, G: small), vacuity first; the second
        solver (if any) is asked too, and a disagreement is an error."""
        task = dict(self.base, timeout=self.left())
        t = time.monotonic()
        out, _ = _solve_abstract(task, q, [], name, t)
        self._raise_on(out)
        self.lemmas.append(LemmaResult(name.split("-")[0] + f"[{name.split('-', 1)[1]}]"
                                       if "-" in name else name, "-", out["status"],
                                       out["seconds"], detail=out["detail"],
                                       second=out.get("second", ""), premises=out["premises"]))
        return out["status"], out["seconds"]

    def _raise_on(self, r: dict) -> None:
        if r.get("vacuous"):
            raise SolverError(f"a lemma's premises are unsatisfiable ({r['vacuous']}): it would "
                              "be proved vacuously; the rounding model or the algorithm's "
                              "constraints contradict each other. No verdict",
                              saved=[r["vacuous"]])
        if r.get("bad_model"):
            raise SolverError(f"{solver_version()} answered sat with a model that fails replay "
                              f"({r['detail']}); no verdict", saved=[r["bad_model"]])
        if r.get("disagreement"):
            raise SolverError(f"z3 and {self.second} disagree on a query (z3: {r['status']}, "
                              f"{self.second}: {r['second']}); no verdict",
                              saved=[r["disagreement"]])

    def run_round(self, tasks: list[dict], enough=None, raise_on: bool = True) -> list[dict]:
        """Solve tasks in worker processes; results in task order (timeouts: unknown).
        ``enough(results by index)`` true ends the round early (see _wait). ``raise_on``
        false: a vacuous or bad result is returned, not raised (format-free queries: such a
        result only sends the lemma back to its per-format query)."""
        if not tasks:
            return []
        for t in tasks:
            t["timeout"] = min(t.get("timeout", math.inf), self.left())
        self.planned += len(tasks)
        pool = _Pool(min(self.jobs, len(tasks)), tasks)
        terminate = True
        try:
            # longest first, so the two workers finish together (measured per query:
            # a cross-check runs out a 2 s box where it does not finish, A-far's cases
            # take the longest of the lemmas, A-miss's the shortest); results stay in
            # task order
            order = sorted(range(len(tasks)), key=lambda i: _submit_rank(tasks[i]))
            pending = {i: pool.submit(i) for i in order}
            results = _wait(pending, self.query_deadline + COLLECT_GRACE, self.should_stop,
                            self.on_progress, self.done, self.planned, enough)
            terminate = any(r.get("detail") in ("timeout", NOT_NEEDED) for r in results.values())
        finally:
            pool.close(terminate=terminate)
        out = [results.get(i, {"status": "unknown", "seconds": 0.0, "detail": "not run"})
               for i in range(len(tasks))]
        for r in out:
            if raise_on:
                self._raise_on(r)
        return out

    def record(self, task: dict, r: dict) -> None:
        kind = task["kind"]
        if kind == "cross":
            self.lemmas.append(LemmaResult(f"X[{task['goal']}]", "-", r["status"], r["seconds"],
                                           kind="bit-precise", detail=r.get("detail", ""),
                                           second=r.get("second", "")))
            return
        name = {"axis": task.get("lemma"), "pair": "A-pair", "whole": "W"}[kind]
        if kind != "whole":
            name += f"[{task['contract']}]"
        case = task.get("case", "-") + (f"/{task['case_b']}" if kind == "pair" else "")
        self.lemmas.append(LemmaResult(name, case, r["status"], r["seconds"],
                                       detail=r.get("detail", ""), second=r.get("second", ""),
                                       facts=task.get("facts", ""),
                                       premises=r.get("premises", "")))
        if r["status"] == "unknown":
            self.unfinished.append(f"{name} {case} ({r.get('detail') or 'timeout'})")

    def solve(self, tasks: list[dict], enough=None) -> list[dict]:
        results = self.run_round(tasks, enough)
        for t, r in zip(tasks, results):
            if r.get("detail") != NOT_NEEDED:
                self.record(t, r)
        return results

    def lemma_tasks(self, c, lemmas, cases, facts: str) -> list[dict]:
        out = []
        for lm in lemmas:
            for case in cases:
                t = dict(self.base, kind="axis", lemma=lm, case=case, contract=c.name,
                         facts=facts)
                if "A-miss" in lemmas and lm in SHARED_PREMISES:
                    # no hypothesis of its own: the premises are A-miss's, checked there
                    t["premises_of"] = "A-miss"
                out.append(t)
        return out

    def refine(self, tasks: list[dict], results: list[dict]) -> tuple[list[dict], list[dict]]:
        """Re-ask the violated base-fact queries with the rich rounding model."""
        # each with its own vacuity check: the rich facts are new premises
        again = [dict(t, facts="rich", premises_of="") for t, r in zip(tasks, results)
                 if r["status"] == "violated" and t.get("facts") == "base"]
        if not again:
            return tasks, results
        self.rich_used = True
        for x in self.lemmas:       # superseded: the verdict's reason names the rich answers
            if x.status == "violated" and x.facts == "base":
                x.detail = (x.detail + "; " if x.detail else "") + "re-asked with rich facts"
        res2 = self.solve(again)
        merged_t, merged_r, k = [], [], 0
        for t, r in zip(tasks, results):
            if r["status"] == "violated" and t.get("facts") == "base":
                merged_t.append(again[k])
                merged_r.append(res2[k])
                k += 1
            else:
                merged_t.append(t)
                merged_r.append(r)
        return merged_t, merged_r

    def combine_holds(self, c) -> str:
        from proofs.statements import combine_query

        st, _ = self.solve_here(combine_query(self.alg, self.fmt, self.sem, c), f"C-{c.name}")
        return st

    # --- format-free lemmas (issue 10) ---------------------------------------------------
    def format_free_class(self) -> tuple[str | None, str]:
        """(the format-free class, "") where format_free() can settle lemmas here: (fmt,
        sem, inputs) is in a class, its relations hold and the algorithm has a cache key;
        else (None or the class, why not)."""
        from raabb.backends.abstract import failing_relations, format_free_class

        cls, why = format_free_class(self.fmt, self.sem, self.inputs)
        failing = failing_relations(cls, self.fmt, self.inputs) if cls is not None else []
        if failing:
            why = f"the relations of class {cls} fail at {self.fmt.name}: " + ", ".join(failing)
        elif cls is not None and algorithm_key(self.alg) is None:
            why = "the algorithm's definition has no cache key (algorithm_key)"
        return cls, why

    def format_free_applies(self) -> bool:
        """Whether format_free() can settle lemmas here (format_free_class)."""
        return not self.format_free_class()[1]

    def format_free(self, tasks: list[dict]) -> list[dict]:
        """Settle the base per-axis lemma tasks that are instances of format-free lemmas;
        return the others (to be solved at this format, as before).

        Where (fmt, sem, inputs) is in a class of FORMAT_RELATIONS and the class's
        relations hold at this format (exact rationals), each task's query is built with
        the format constants symbolic (axis_query(symbolic=True)) and keyed by a hash of
        its text (format_free_key): a cached unsat is reused; else the symbolic query plus
        the relations is solved (with its own vacuity check) and the answer cached. Why an
        unsat there proves the per-format lemma: proofs/no_false_miss.md, "Format-free
        lemmas". Edge cases:

        * a format-free sat/unknown/vacuous answer never becomes a verdict: the lemma's
          per-format query runs as before (a sat answer is cached, so later formats go
          straight to their own query; unknown is not cached, it may be the box);
        * the key hashes the query itself, so an algorithm whose construction depends on
          the format beyond the symbols (a constant ar.const(2^-M), a structure chosen by
          frac_bits, inputs that convert exactly because inputs == fmt) simply gets a
          different key at such formats: never a wrong reuse, only fewer reuses;
        * a per-format A-near/A-far whose A-miss was format-free checks its own premises
          (premises_of names a query of this proof that then did not run).
        """
        from proofs.statements import Contract, axis_query
        from raabb.backends.abstract import FORMAT_RELATIONS, SYMBOL_PREFIX, format_relations
        from raabb.backends.abstract import _q as _rational

        if not tasks or not self.use_format_free:
            return tasks        # not asked (the default): the verdict's format_free is {}
        cls, why = self.format_free_class()
        alg_key = algorithm_key(self.alg)
        if why:
            self.ff = {"class": None, "format_free": [], "format": _names(tasks),
                       "text": f"format-free lemmas not used: {why}; every lemma per format"}
            return tasks
        relations = format_relations(cls)
        built: dict = {}
        todo, settled, cached_n = [], set(), 0
        for t in tasks:
            lm = t["lemma"]
            if lm not in built:
                q = axis_query(self.alg, self.fmt, self.sem, self.inputs,
                               Contract.parse(t["contract"]), lm, facts=t["facts"],
                               symbolic=True)
                built[lm] = (q, sorted({a.sexpr() for a in q.assertions}))
            q, texts = built[lm]
            case_c = _case_constraint(t["case"], q.inputs[0])
            # the format constants an algorithm constant equals here (robust's 2^emin under
            # plain flush): pinned to that value, which holds at this format by construction
            # and is part of the key (a format where the constant means something else
            # builds other relations, hence another key)
            pins = [z3.Real(SYMBOL_PREFIX + n) == _rational(v) for n, v in sorted(q.pinned.items())]
            key = format_free_key(alg_key, self.sem, self.fmt, cls, t, texts,
                                  [case_c, *relations, *pins])
            entry = _read_format_free(key)
            if entry is not None and entry.get("status") == "proved":
                settled.add((lm, t["case"]))
                cached_n += 1
                self.lemmas.append(_ff_result(t, cls, entry, 0.0, cached=True))
            elif entry is None:
                # its own vacuity check: the symbolic premises (with the relations) are
                # not those of any per-format query
                todo.append(dict(t, query=q, relations=[*relations, *pins], ff_key=key,
                                 premises_of="", timeout=FORMAT_FREE_SECONDS))
            # else: cached sat: not format-free; the per-format query decides
        if todo:
            results = self.run_round(todo, raise_on=False)
            for t, r in zip(todo, results):
                ok = (r["status"] == "proved" and not r.get("vacuous")
                      and r.get("premises") in ("sat", "empty", "unknown"))
                if ok or r["status"] == "violated":
                    entry = {"schema": FORMAT_FREE_SCHEMA, "status": r["status"] if ok else
                             "violated", "premises": r.get("premises", ""),
                             "seconds": round(r["seconds"], 4), "first_format": self.fmt.name,
                             "class": cls, "relations": [x for x, _ in FORMAT_RELATIONS[cls]],
                             "lemma": t["lemma"], "contract": t["contract"],
                             "case": t["case"], "facts": t["facts"],
                             "detail": r.get("detail", "")}
                    _write_format_free(t["ff_key"], entry)
                if ok:
                    settled.add((t["lemma"], t["case"]))
                    self.lemmas.append(_ff_result(t, cls, entry, r["seconds"], cached=False))
        rest = []
        for t in tasks:
            if (t["lemma"], t["case"]) in settled:
                continue
            if t.get("premises_of") and (t["premises_of"], t["case"]) in settled:
                t = dict(t, premises_of="")
            rest.append(t)
        ff_names = sorted({f"{lm} {cs}" for lm, cs in settled})
        text = (f"format-free lemmas (class {cls}; its {len(FORMAT_RELATIONS[cls])} relations "
                f"hold at {self.fmt.name}): {len(settled)} of {len(tasks)} base per-axis "
                f"queries are instances of format-free proofs ({cached_n} reused, "
                f"{len(settled) - cached_n} proved now)")
        text += ("; per format: " + ", ".join(_names(rest))) if rest else "; none per format"
        self.ff = {"class": cls, "format_free": ff_names, "format": _names(rest),
                   "reused": cached_n, "proved_now": len(settled) - cached_n, "text": text}
        return rest

    # --- the route ----------------------------------------------------------------------
    def run(self, conformance: Callable[[], dict] | None = None) -> Verdict:
        """The proof; ``conformance`` (the engines-against-proof check) runs first and its
        result goes into the verdict. A format-free proof starts its cross-checks before
        it (_Background); every other proof runs it before anything else."""
        try:
            if self.alg.decomposed and self.use_format_free and self.format_free_applies():
                side = self.side_tasks()
                if side:
                    self._bg = _Background(self, side)
            checked = conformance() if conformance is not None else {}
            v = self.run_decomposed() if self.alg.decomposed else self.run_whole()
            v.conformance = checked
            return v
        finally:
            if self._bg is not None:
                self._bg.close()

    def verdict(self, verdict: str, contract: str = "", route: str = "", **kw) -> Verdict:
        model = rounding_model_basis(self.fmt, self.sem) + (RICH_NOTE if self.rich_used else "")
        return Verdict(verdict, self.alg.name, self.fmt, self.sem, self.inputs, 0.0,
                       self.lemmas, contract, route=f"{route}; rounding model: {model}",
                       format_free=self.ff, **kw)

    def run_whole(self) -> Verdict:
        route = ROUTES["whole"]
        # W is one large query; an unsafe whole test is usually refuted sooner by a short
        # concrete search (structured vectors) than by the solver
        found = self.find([], [], [], min(QUICK_SEARCH, self.search_budget))
        if found is not None:
            return self.counterexample(found, route)
        # W is the proof's only query here: with two workers, race the SMT core and nlsat
        # in two threads (abstract_solver) instead of staging them in one
        task = dict(self.base, kind="whole", facts="base", race=self.jobs >= 2)
        # the search time kept back for after the queries (query_deadline) is for a failed
        # lemma's witness; here the quick search has run, and W is the whole proof: it may
        # use all but WHOLE_RESERVE s of the budget (a W that fails late then ends in a
        # shorter search, or unknown, never a verdict that was not replayed)
        self.query_deadline = max(self.query_deadline, self.deadline - WHOLE_RESERVE)
        (r,) = self.solve([task])
        if r["status"] == "violated":
            (task,), (r,) = self.refine([task], [r])
        glue = {"mechanical": True, "text": "none needed: W is the theorem itself"}
        if r["status"] == "proved":
            return self.verdict("proved", route=route, glue=glue)
        if r["status"] == "unknown":
            return self.verdict("unknown", route=route, glue={},
                                reason=f"W (the whole theorem) did not finish "
                                f"({r.get('detail') or 'timeout'})")
        return self.search_or_unknown([], [], route, witness_rows=[_rows3(r["witness_axes"])])

    def run_decomposed(self) -> Verdict:
        from proofs.statements import Contract

        # 1. the contract the combine step accepts: NaN-tolerant first, then NaN-free
        c0 = None
        for nan in NAN_ORDER:
            st = self.combine_holds(Contract(nan))
            if st == "proved":
                c0 = Contract(nan)
                break
            if st == "unknown":
                return self.verdict("unknown", route=ROUTES["exact"],
                                    reason="the combine lemma C did not finish (timeout)")
        if c0 is None:
            return self.search_or_unknown([], _realise_combine(self.alg, self.fmt, self.sem,
                                                                self.inputs), ROUTES["exact"])
        # 2. the per-axis lemmas under it (base facts), the cross-checks and W beside them;
        # those that are instances of format-free lemmas first (only the rest run here)
        tasks = self.format_free(self.lemma_tasks(c0, c0.axis_lemmas, CASES, "base"))
        n = len(tasks)

        def lemmas_failed(res: dict) -> bool:
            # every lemma answered and one failed: the corroboration (cross-checks, W) of a
            # proof that may not come is not waited for; the search is tried first
            return (all(i in res for i in range(n))
                    and any(res[i]["status"] != "proved" for i in range(n)))

        if self._bg is None:
            side = self.side_tasks()
            results = self.solve(tasks + side, enough=lemmas_failed)
        else:
            # the cross-checks started before the conformance check (_Background)
            side = self._bg.tasks
            results = self.solve(tasks, enough=lemmas_failed)
            side_res = self._bg.collect(self, needed=not lemmas_failed(dict(enumerate(results))))
            for t, r in zip(side, side_res):
                if r.get("detail") != NOT_NEEDED:
                    self.record(t, r)
            results = results + side_res
        side_results = results[n:]
        self._cross = [(t, r) for t, r in zip(side, side_results)
                       if t["kind"] == "cross" and r["status"] == "violated"]
        results = results[:n]
        if any(r["status"] == "violated" for r in results):
            # a short concrete search before the rich model and the other contracts
            found = self.find([_axis_witness(t, r) for t, r in zip(tasks, results)
                               if r["status"] == "violated"], [], [],
                              min(QUICK_SEARCH, self.search_budget))
            if found is not None:
                return self.counterexample(found, ROUTES["exact"])
        if self.route_hint == "rn" and any(r["status"] != "proved" for r in results):
            # a round-to-nearest design: the exact and format contracts cannot hold; the
            # relative-slack contract, then the search (the pair route is left out: slow)
            failed_a_miss = any(t["lemma"] == "A-miss" and r["status"] != "proved"
                                for t, r in zip(tasks, results))
            if not failed_a_miss:
                cr, rw = self.rel_route(c0)
                if cr is not None:
                    glue = self.glue(cr, side, side_results)
                    self.check_cross(cr, side, side_results)
                    return self.verdict("proved", cr.name, ROUTES["rel"], glue=glue)
                witnesses = [_axis_witness(t, r) for t, r in zip(tasks, results)
                             if r["status"] == "violated"] + rw
            else:
                witnesses = [_axis_witness(t, r) for t, r in zip(tasks, results)
                             if r["status"] == "violated"]
            return self.search_or_unknown(witnesses, [], ROUTES["rel"])
        tasks, results = self.refine(tasks, results)
        contract, route, fixed = c0, ROUTES["exact"], True
        failed = {(t["lemma"], t["case"]): r["status"] for t, r in zip(tasks, results)
                  if r["status"] != "proved"}
        witnesses = [_axis_witness(t, r) for t, r in zip(tasks, results)
                     if r["status"] == "violated"]
        pair_rows: list[dict] = []
        if failed:
            fixed = False
            near = sorted(cs for lm, cs in failed if lm == "A-near")
            far = sorted(cs for lm, cs in failed if lm == "A-far")
            miss = any(lm == "A-miss" for lm, _ in failed)
            # 3. a format-value contract on the one failing side (exact implies format, so
            # the cases already proved stand), if the combine step accepts it
            if not miss and bool(near) != bool(far):
                sidek = "near" if near else "far"
                cf = dataclasses.replace(c0, **{sidek: "format"})
                if self.combine_holds(cf) == "proved":
                    self.rich_used = True
                    fr = self.solve(self.lemma_tasks(cf, (f"A-{sidek}",), near or far, "rich"))
                    if all(r["status"] == "proved" for r in fr):
                        contract, fixed = cf, True
                        route = ROUTES["format"].format(side="t_" + sidek)
            # 4. the relative-slack contract (round to nearest, widened t_far)
            if not fixed and not miss:
                cr, rw = self.rel_route(c0)
                witnesses += rw
                if cr is not None:
                    contract, fixed, route = cr, True, ROUTES["rel"]
            # 5. the pair contract
            if not fixed and not miss:
                cp, pw, pr = self.pair_route(c0)
                witnesses += pw
                pair_rows += pr
                if cp is not None:
                    contract, fixed, route = cp, True, ROUTES["pair"]
        if not fixed:
            return self.search_or_unknown(witnesses, [], route, witness_rows=pair_rows)
        # proved: the glue, then the consistency of the cross-checks
        glue = self.glue(contract, side, side_results)
        self.check_cross(contract, side, side_results)
        return self.verdict("proved", contract.name, route, glue=glue)

    def side_tasks(self) -> list[dict]:
        """The bit-precise cross-checks, and W as a confirmation of the glue."""
        out = []
        if self.crosscheck > 0 and z3_sort_trusted(self.inputs.exp_bits, self.inputs.precision):
            out += [dict(self.base, kind="cross", goal=g, timeout=self.crosscheck)
                    for g in self.cross_goals]
        elif self.crosscheck > 0:
            # the lemmas do not need z3's FP sorts; the corroboration would, and z3 gets
            # this input format's subnormals wrong (raabb/backends/z3.py)
            self.lemmas.append(LemmaResult("X[*]", "-", "unknown", 0.0, kind="bit-precise",
                                           detail=f"skipped: {solver_version()} mishandles the "
                                           f"subnormals of the input sort {self.inputs.name}"))
        if self.glue_timeout > 0:
            out.append(dict(self.base, kind="whole", facts="base", timeout=self.glue_timeout,
                            role="glue"))
        return out

    def rel_route(self, c0):
        """(the relative-slack contract if its lemmas are all proved else None, witnesses).
        Its slack is the first-order bound of the design's round-to-nearest steps on t_near
        (statements.rel_slack); C must accept it."""
        from proofs.statements import Contract, rel_slack

        c = rel_slack(self.alg, self.fmt, self.sem, self.inputs)
        if c is None:
            return None, []
        cr = Contract(c0.nan, rel=c)
        if self.combine_holds(cr) != "proved":
            return None, []
        self.rich_used = True
        tasks = self.lemma_tasks(cr, ("A-near", "A-far"), CASES, "rich")

        def one_failed(res: dict) -> bool:
            return any(r["status"] != "proved" for r in res.values())

        results = self.solve(tasks, enough=one_failed)
        ws = [_axis_witness(t, r) for t, r in zip(tasks, results) if r["status"] == "violated"]
        ok = all(r["status"] == "proved" for r in results)
        return (cr if ok else None), ws

    def pair_route(self, c0):
        """(the pair contract if every pair-route lemma is proved else None, axis
        witnesses, pair witness rows)."""
        from proofs.statements import Contract

        cp = None
        for nan in NAN_ORDER[NAN_ORDER.index(c0.nan):]:
            st = self.combine_holds(Contract(nan, pair=True))
            if st == "proved":
                cp = Contract(nan, pair=True)
                break
            if st == "unknown":
                return None, [], []
        if cp is None:
            return None, [], []
        self.rich_used = True
        tasks = self.lemma_tasks(cp, ("A-near+", "A-far+"), CASES, "base")
        tasks += [dict(self.base, kind="pair", case=a, case_b=b, contract=cp.name, facts="rich")
                  for a in CASES for b in PAIR_B_CASES]
        results = self.solve(tasks)
        tasks, results = self.refine(tasks, results)
        ws = [_axis_witness(t, r) for t, r in zip(tasks, results)
              if r["status"] == "violated" and t["kind"] == "axis"]
        rows = [_rows3([*r["witness_axes"], None]) for t, r in zip(tasks, results)
                if r["status"] == "violated" and t["kind"] == "pair"]
        ok = all(r["status"] == "proved" for r in results)
        return (cp if ok else None), ws, rows

    def glue(self, contract, side: list[dict], side_results: list[dict]) -> dict:
        """G (mechanical, always) and W (where it finished in its box)."""
        from proofs.statements import glue_query

        st, secs = self.solve_here(glue_query(self.alg, self.fmt, self.sem, self.inputs,
                                              contract), f"G-{contract.name}")
        if st == "violated":
            raise SolverError(f"the combine lemma C holds for {contract.name} but its instance G "
                              "at exact input values does not: an encoding is wrong; no verdict")
        w = [r for t, r in zip(side, side_results) if t.get("role") == "glue"]
        w_status = w[0]["status"] if w else "not run"
        if w_status == "violated" and not self.rich_used:
            raise SolverError("every lemma is proved with the base rounding model, but the whole "
                              "theorem W over the same model is satisfiable: the decomposition "
                              "or an encoding is wrong; no verdict")
        g_text = (f"G (exact HIT and the {contract.name} contract give the combine step's HIT) "
                  + {"proved": "unsat", "unknown": "not finished"}[st])
        if w_status == "proved":
            w_text = f"W (the whole theorem in one query) unsat in {w[0]['seconds']:.1f} s"
        elif w_status == "violated":
            w_text = "W with the base rounding model is satisfiable (the lemmas needed rich facts)"
        elif w_status == "unknown":
            w_text = f"W did not finish in its {self.glue_timeout:g} s box"
        else:
            w_text = "W not run (--glue-timeout 0)"
        mechanical = st == "proved" or w_status == "proved"
        rest = ("checked mechanically" if mechanical else
                "rests on the written argument (proofs/no_false_miss.md, Theorem 3.1)")
        return {"mechanical": mechanical, "G": st, "W": w_status,
                "text": f"{rest}: {g_text}; {w_text}"}

    def check_cross(self, contract, side: list[dict], side_results: list[dict]) -> None:
        """A bit-precise witness of something the lemmas exclude is a contradiction."""
        excluded = {"miss", "far-nonpositive", "near-plus-inf"}
        if contract.nan == "strong":
            excluded |= {"nan-near", "nan-far"}
        bad = [t["goal"] for t, r in zip(side, side_results)
               if t["kind"] == "cross" and r["status"] == "violated" and t["goal"] in excluded]
        if bad:
            raise SolverError(f"the abstract lemmas prove {self.alg.name} at {self.fmt} but a "
                              f"bit-precise query finds {', '.join(bad)} on an alive axis: the "
                              "abstraction or an encoding is wrong",
                              saved=[self.export] if self.export else [])

    def cross_witnesses(self) -> list:
        from proofs.search import AxisWitness

        out = []
        for t, r in self._cross:
            w = r["witness"]
            inv = w["inv_dir"] if math.isfinite(w["inv_dir"]) else 0.0
            out.append(AxisWitness(f"X[{t['goal']}]", "bit-precise", Fraction(w["origin"]),
                                   Fraction(inv), Fraction(w["lo"]), Fraction(w["hi"]),
                                   w["parallel"]))
        return out

    def find(self, witnesses: list, combine_rows: list[dict], witness_rows: list[dict],
             budget: float):
        """A replayed false miss from the witnesses or structured search, or None."""
        from proofs.search import search

        budget = max(0.0, min(budget, self.deadline - time.monotonic()))
        self.searched += budget
        return search(self.alg, self.fmt, self.sem, self.inputs,
                      self.cross_witnesses() + witnesses, combine_rows=combine_rows,
                      witness_rows=witness_rows, budget=budget, should_stop=self.should_stop)

    def counterexample(self, found, route: str) -> Verdict:
        from proofs.search import replay

        exact, hit, trace = replay(self.alg, self.fmt, self.sem, self.inputs, found.vectors)
        if not (exact and not hit):  # search() replays already; this cannot differ
            raise SolverError("a counterexample failed its final replay")
        return self.verdict("counterexample", "", route,
                            counterexample=Counterexample(found.vectors, found.found_by, trace))

    def search_or_unknown(self, witnesses: list, rows: list[dict], route: str, *,
                          witness_rows: list[dict] | None = None) -> Verdict:
        """A replayed counterexample from the witnesses (or structured search), else unknown
        with the reason: which queries did not finish, or which fail over the reals."""
        budget = max(0.0, self.search_budget - self.searched)
        found = self.find(witnesses, rows, witness_rows or [], budget)
        if found is not None:
            return self.counterexample(found, route)
        why = []
        if self.unfinished:
            what = "; ".join(self.unfinished[:3]) + (" ..." if len(self.unfinished) > 3 else "")
            why.append(f"a query did not finish: {what}")
        failing = sorted({f"{x.lemma} {x.case}" for x in self.lemmas
                          if x.status == "violated" and x.kind == "abstract"
                          and (x.facts in ("rich", "") or not self.rich_used)})
        if failing:
            model = " with the rich rounding model" if self.rich_used else ""
            more = " ..." if len(failing) > 4 else ""
            why.append(f"fails over the reals{model}: {', '.join(failing[:4])}{more}")
        return self.verdict("unknown", "", route,
                            reason="; ".join(why) + f"; no concrete counterexample was found in "
                            f"{self.searched:.0f} s of search")

#: seconds of counterexample search as soon as a base-model lemma fails, before the rich
#: model and the other contracts are tried
QUICK_SEARCH = 3.0
#: on the whole-test route: seconds of the budget W leaves for what follows a failed W
WHOLE_RESERVE = 5.0
#: the detail of a query a round stopped waiting for (its answer could not change the route)
NOT_NEEDED = "not needed: the lemmas failed first"
#: lemmas whose premises are A-miss's (the same axis, case and preconditions; an exact
#: contract adds no hypothesis)
SHARED_PREMISES = ("A-near", "A-far", "A-near+", "A-far+")
#: the combine step's NaN contracts, tried in this order (weak: a NaN t-value is ignored)
NAN_ORDER = ("weak", "strong")


def _axis_witness(t: dict, r: dict):
    from proofs.search import AxisWitness

    w = r["witness"]
    return AxisWitness(f"{t['lemma']}", t["case"], Fraction(w["origin"]), Fraction(w["inv_dir"]),
                       Fraction(w["lo"]), Fraction(w["hi"]), w["parallel"])


def _rows3(axes: list) -> dict:
    """A three-axis candidate row from witness axes (None: a parallel axis, origin inside)."""
    from proofs.search import PARALLEL_INSIDE

    ax = [a if a is not None else {k: str(v) if k != "parallel" else v
                                   for k, v in PARALLEL_INSIDE.items()} for a in axes]
    return {k: [float(Fraction(a[kk])) if kk != "parallel" else a[kk] for a in ax]
            for k, kk in (("origin", "origin"), ("inv_dir", "inv_dir"), ("box_min", "lo"),
                          ("box_max", "hi"), ("parallel", "parallel"))}


def _realise_combine(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format) -> list[dict]:
    """Clean-axis vectors realising a combine-lemma witness (t-values = exact values, small
    integers or infinities), or [] if there is none."""
    from proofs.statements import Contract, combine_query

    vals = [-2, -1, 0, 1, 2, 3]

    def restrict(ex: dict) -> Any:
        cons = []
        for i in range(3):
            tn, tf = ex[f"t_near{i}"], ex[f"t_far{i}"]
            par = ex[f"par{i}"]
            cons += [z3.Not(tn.nan), z3.Not(tf.nan),
                     z3.Implies(par, z3.And(tn.ninf, tf.pinf)),
                     z3.Implies(z3.Not(par), z3.And(tn.finite, tf.finite, tn.r == ex[f"e_near{i}"],
                                                     tf.r == ex[f"e_far{i}"],
                                                     z3.Or(*[tn.r == v for v in vals]),
                                                     z3.Or(*[tf.r == v for v in vals])))]
        return z3.And(*cons)

    rows = []
    q = combine_query(alg, fmt, sem, Contract("strong"), extra_constraints=restrict)
    s = z3.Solver()
    s.set(timeout=5000)
    s.add(*q.assertions)
    if s.check() == z3.sat:
        m = s.model()
        axes = []
        for i in range(3):
            par = z3.is_true(m.eval(q.extra[f"par{i}"], model_completion=True))
            if par:
                axes.append(dict(origin=0.0, inv_dir=1.0, lo=-1.0, hi=1.0, parallel=True))
            else:
                a = float(Fraction(m.eval(q.extra[f"e_near{i}"], model_completion=True).as_fraction()))
                b = float(Fraction(m.eval(q.extra[f"e_far{i}"], model_completion=True).as_fraction()))
                axes.append(dict(origin=0.0, inv_dir=1.0, lo=a, hi=b, parallel=False))
        rows.append({"origin": [a["origin"] for a in axes], "inv_dir": [a["inv_dir"] for a in axes],
                     "box_min": [a["lo"] for a in axes], "box_max": [a["hi"] for a in axes],
                     "parallel": [a["parallel"] for a in axes]})
    return rows
