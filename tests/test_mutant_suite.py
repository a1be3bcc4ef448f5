"""The prover on the suite of plug-in classes (tests/mutants.py): verdicts agree with
enumeration at tiny formats, what the prover cannot see whole is refused, and the new
routes (format contract, pair contract, W, vacuity, the search's special values) work."""

from __future__ import annotations

import math

import numpy as np
import pytest

from proofs.prover import prove
from proofs.search import replay
from raabb import algorithms
from raabb.arith import AxisInput
from raabb.errors import PluginError, SolverError
from raabb.formats import Format, Semantics
from tests import mutants
from tests.enumeration import false_miss

DEFAULT = Semantics()
TINY, TINY_INPUTS = Format(3, 1), Format(2, 2)
QUICK = dict(jobs=2, crosscheck=0.0, glue_timeout=0.0, search_budget=15.0, use_cache=False)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))


def _case(name: str) -> mutants.Case:
    (c,) = [c for c in mutants.SUITE if c.name == name]
    return c


def _assert_replayed(v, alg):
    assert v.verdict == "counterexample", v.reason
    exact, hit, trace = replay(alg, v.fmt, v.sem, v.inputs, v.counterexample.vectors)
    assert exact and not hit and trace


def test_the_suite_names_robusts_calls_in_order():
    """The mutants are made at the interface by call number: the order the suite's comments
    and indices assume is the order robust makes its calls."""
    from raabb.backends.mpfr import MpfrArith

    class Tracer(mutants.Mutator):
        def __init__(self, inner):
            super().__init__(inner, "none", 0)
            self.log = []

        def _rounded(self, op, args, rnd):
            self.log.append(f"{op}#{sum(x.startswith(op) for x in self.log)}({rnd.value})")
            return super()._rounded(op, args, rnd)

        def lt(self, a, b):
            self.log.append(f"lt#{sum(x.startswith('lt') for x in self.log)}")
            return self.inner.lt(a, b)

        def le(self, a, b):
            self.log.append(f"le#{sum(x.startswith('le') for x in self.log)}")
            return self.inner.le(a, b)

    ar = MpfrArith(Format(8, 4))
    t = Tracer(ar)
    algorithms.get("robust").axis(t, AxisInput(ar.input(0.0), ar.input(1.0), ar.input(1.0),
                                               ar.input(2.0), ar.flag(False)))
    assert " ".join(t.log) == mutants.ROBUST_CALLS


def test_the_suite_has_thirty_cases_of_both_kinds():
    """At least 30 cases, safe and unsafe ones, each with its argument."""
    kinds = {v for c in mutants.SUITE for v in c.verdict.values()}
    assert len(mutants.SUITE) >= 30 and kinds == {"proved", "counterexample"}
    assert all(c.why for c in mutants.SUITE)


# --- verdicts against enumeration --------------------------------------------------------------
ENUMERATED = ["sub2 rounded down", "t_far (neg) rounded down", "parallel t_far mux dropped",
              "-0 origin", "parallel test x0LOW < x1LOW", "one RN product on t_near (pos, below)",
              "t_max > t_min (strict)", "robust"]
SLOW_ENUMERATED = [c.name for c in mutants.SUITE if c.name not in ENUMERATED]


def _agrees_with_enumeration(name: str) -> None:
    case = _case(name)
    alg = case.build()
    if not alg.decomposed:
        pytest.skip("whole-test functions are not enumerated per axis")
    truth = false_miss(alg, TINY, DEFAULT, TINY_INPUTS)
    v = prove(alg, TINY, DEFAULT, TINY_INPUTS, **QUICK)
    if truth is None:
        assert v.verdict == "proved", (name, v.reason)
    else:
        _assert_replayed(v, alg)


@pytest.mark.parametrize("name", ENUMERATED)
def test_verdict_agrees_with_enumeration(name):
    """At E3M1 with every E2M2 input, the prover's verdict is the enumerated truth: a
    replayed counterexample exactly where one exists, PROVED elsewhere (never UNKNOWN)."""
    _agrees_with_enumeration(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW_ENUMERATED)
def test_verdict_agrees_with_enumeration_for_every_case(name):
    """The same for every other decomposed case of the suite."""
    _agrees_with_enumeration(name)


# --- what the prover cannot see whole is refused --------------------------------------------
@pytest.mark.parametrize("source,needle", [(mutants.ALGORITHM_SUBCLASS, "cannot be subclassed"),
                                           (mutants.SLAB_SUBCLASS, "cannot be subclassed")],
                         ids=["Algorithm subclass", "Slab subclass"])
def test_subclasses_are_refused_when_the_plugin_loads(source, needle):
    """A subclass could make the engines run other code than the prover proves: loading the
    plug-in fails with a clear error, never a verdict."""
    with pytest.raises(PluginError, match=needle):
        algorithms.load_source(source, "mine", label="mine.py")


def test_a_stateful_axis_function_is_refused_before_a_verdict():
    """The third call per backend object differs: the conformance check finds the engines'
    composition differs from the proof's and raises, naming a vector."""
    from proofs.conformance import DefinitionMismatch

    alg = algorithms.load_source(mutants.STATEFUL, "axis", label="stateful.py")
    with pytest.raises(DefinitionMismatch, match="keep state or depend on which backend"):
        prove(alg, Format(5, 3), DEFAULT, **QUICK)


def test_a_plugin_may_declare_a_dataclass():
    """The loaded module is in sys.modules, so dataclasses work in a plug-in."""
    alg = _case("plug-in with a dataclass").build()
    assert prove(alg, Format(5, 3), DEFAULT, **QUICK).verdict == "proved"


# --- routes ----------------------------------------------------------------------------------
def test_whole_test_plugins_are_proved_by_w_and_refuted_too():
    """W is a first-class route: robust as one whole-test function is PROVED (W unsat, no
    glue needed), the printed variant refuted with a replayed counterexample."""
    robust = _case("whole test: robust").build()
    # W alone carries this proof: about 20 s of z3 quiet, past the 120 s default box on a
    # machine at load 5 (seen once in CI), so a wider box here
    v = prove(robust, Format(5, 2), DEFAULT, **QUICK, timeout=600)
    assert v.verdict == "proved", v.reason
    assert [lm.lemma for lm in v.lemmas] == ["W"] and v.glue["mechanical"]
    printed = _case("whole test: printed").build()
    _assert_replayed(prove(printed, Format(5, 2), DEFAULT, **QUICK), printed)


def test_a_safe_rn_product_is_proved_by_the_format_contract():
    """t_near rounded to nearest is beyond the exact contract but within the format-value
    one: PROVED, and the verdict says which contract and that the rich model was used."""
    alg = _case("one RN product on t_near (pos, below)").build()
    v = prove(alg, Format(8, 4), DEFAULT, **QUICK)
    assert v.verdict == "proved", v.reason
    assert v.contract == "weak+near-format"
    assert any(lm.facts == "rich" and lm.status == "proved" for lm in v.lemmas)
    assert "rich facts" in v.route


def test_a_monotone_simplification_is_proved_by_the_rich_model():
    """x0LOW < x1LOW for the parallel test is safe only by monotonicity of RTN, which the
    base model does not know: the base query fails, the rich one proves it."""
    alg = _case("parallel test x0LOW < x1LOW").build()
    v = prove(alg, Format(8, 4), DEFAULT, **QUICK)
    assert v.verdict == "proved", v.reason
    miss = [lm for lm in v.lemmas if lm.lemma.startswith("A-miss") and lm.case == "parallel"]
    assert [lm.facts for lm in miss] == ["base", "rich"]
    assert [lm.status for lm in miss] == ["violated", "proved"]


def test_every_verdict_states_its_glue_and_vacuity():
    """A decomposed proof checks G mechanically, says what W did, and shows that every
    query's premises are satisfiable or an empty input case."""
    v = prove(algorithms.get("robust"), Format(5, 3), DEFAULT, **dict(QUICK, glue_timeout=2.0))
    assert v.verdict == "proved"
    assert v.glue["G"] == "proved" and v.glue["mechanical"]
    assert v.glue["W"] in ("proved", "unknown")
    vac = v.vacuity
    assert vac["satisfiable"] > 0 and vac["empty_cases"] == 2   # pos-above, neg-below
    assert all(lm.premises in ("sat", "empty", "shared", "") for lm in v.lemmas)
    assert v.conformance["vectors"] >= 10_000


def test_a_vacuous_lemma_is_an_error(monkeypatch):
    """If the rounding model contradicted itself every lemma would be proved vacuously; the
    vacuity check turns that into an error with the premises saved."""
    import z3

    from raabb.backends import abstract

    real = abstract.rounding_model

    def contradictory(*a, **k):
        return z3.And(real(*a, **k), z3.BoolVal(False))

    monkeypatch.setattr(abstract, "rounding_model", contradictory)
    with pytest.raises(SolverError, match="premises are unsatisfiable") as e:
        prove(algorithms.get("robust"), Format(5, 3), DEFAULT, **QUICK)
    assert e.value.saved and all(p.endswith(".smt2") for p in e.value.saved)


# --- the search reaches signed zeros and the range's ends --------------------------------------
def test_a_false_miss_that_needs_minus_zero_is_found():
    """The search keeps -0 and +0 apart: the -0 origin case is refuted with a vector whose
    origin is -0 on a parallel axis."""
    alg = _case("-0 origin").build()
    v = prove(alg, Format(8, 4), DEFAULT, **QUICK)
    _assert_replayed(v, alg)
    vec = v.counterexample.vectors
    o = vec.origin[vec.parallel]
    assert any(x == 0 and math.copysign(1, x) < 0 for x in o)


@pytest.mark.slow           # one to two minutes of z3 on 2 cores
def test_a_saturating_subtractor_is_refuted_near_omega():
    """x2UP - x0LOW saturating at Omega loses a hit only for operands near +-Omega; the
    search's special values reach them at E11M10."""
    alg = _case("saturating subtractor").build()
    v = prove(alg, Format(11, 10), DEFAULT, **QUICK)
    _assert_replayed(v, alg)
    cx = v.counterexample.vectors
    # the lost hit needs an operand of the saturating difference near +-Omega
    assert max(np.abs(cx.box_max).max(), np.abs(cx.origin).max()) \
        > float(Format(11, 10).max_finite) / 4


@pytest.mark.slow           # one to two minutes of z3 on 2 cores
def test_the_idup_fallback_is_proved_at_e11_and_refuted_at_e8():
    """Safe by the format's precision at E11M10 (the far-format contract with the spacing
    facts), unsafe at E8M4 where binary64 reciprocals reach far beyond Omega."""
    alg = _case("idUP overflow -> idLOW").build()
    v = prove(alg, Format(11, 10), DEFAULT, **QUICK)
    assert v.verdict == "proved", v.reason
    assert v.contract == "weak+far-format"
    _assert_replayed(prove(alg, Format(8, 4), DEFAULT, **QUICK), alg)


def test_conformance_vectors_are_built_once_and_read_only():
    """The check's vectors depend on (inputs, seed) only: a second proof in the process
    reuses them, and no caller can change them (a write raises)."""
    from proofs.conformance import PER_WORKLOAD, conformance_vectors
    from raabb.formats import FLOAT64

    a, b = conformance_vectors(FLOAT64, 0), conformance_vectors(FLOAT64, 0)
    assert a is b and len(a) >= 10_000 and len(a) <= 3 * PER_WORKLOAD
    assert conformance_vectors(FLOAT64, 1) is not a
    with pytest.raises(ValueError):
        a.origin[0, 0] = 1.0
    assert not np.shares_memory(a.origin, conformance_vectors(FLOAT64, 1).origin)
