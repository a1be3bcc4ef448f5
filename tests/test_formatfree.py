"""Format-free lemmas (issue 10): symbolic format constants, their relations, reuse.

proofs/no_false_miss.md §8c is the argument these tests check pieces of: the relations hold
at every format of the class; the per-format query is the symbolic one with the format's
constants substituted; format-free verdicts agree with per-format ones; a broken design is
not proved format-free and still gets its counterexample; the cache is reused; formats
outside the class are proved per format and the verdict says so.
"""

from __future__ import annotations

import json

import pytest
import z3

from raabb import algorithms
from raabb.backends.abstract import (FORMAT_CONSTANTS, FORMAT_RELATIONS, SYMBOL_PREFIX,
                                     AbstractArith, FormatConstants, format_free_class,
                                     failing_relations)
from raabb.errors import InvalidParameter
from raabb.formats import FLOAT16, FLOAT64, Format, Semantics
from proofs import prover
from proofs.prover import prove
from proofs.statements import Contract, axis_query
from tests.mutants import mutant

FAST = dict(jobs=2, crosscheck=0.0, search_budget=15.0, format_free=True)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize("sub", ["ieee", "ftz"])
def test_relations_hold_at_every_format_of_the_class(sub):
    """Every relation of class ieee (ftz) holds, in exact rationals, at each IEEE (FTZ)
    format E = 2..11, M = 1..52 with binary64 inputs, and each such format is in the class
    (under either flush mode)."""
    sems = [Semantics()] if sub == "ieee" else [
        Semantics(), Semantics(ftz_convert="directed", ftz_ops="directed")]
    for e in range(2, 12):
        for m in range(1, 53):
            fmt = Format(e, m, sub)
            for sem in sems:
                assert format_free_class(fmt, sem, FLOAT64) == (sub, ""), fmt
            assert failing_relations(sub, fmt, FLOAT64) == [], fmt


def test_a_relation_that_fails_is_reported():
    """Inputs narrower than the format are outside the class, and a relation that fails at
    a format (binary16 inputs against E8M7: q_in > q_sub) is named."""
    assert format_free_class(Format(8, 7), Semantics(), FLOAT16)[0] is None
    assert "q_in <= q_sub" in failing_relations("ieee", Format(8, 7), FLOAT16)


@pytest.mark.parametrize("fmt,sem", [
    (Format(5, 3, "flopoco"), Semantics(overflow="inf", convert="phase1", zero_sign="rne")),
    (Format(5, 3, "ftz"), Semantics(convert="phase1")),
    (Format(8, 7), Semantics(overflow="inf")),
], ids=["flopoco", "ftz-phase1", "overflow-inf"])
def test_formats_outside_the_class_are_refused_symbolically(fmt, sem):
    """FloPoCo's datapath, the phase-1 converters and overflow to infinity read other
    constants: no class, and a symbolic model of them is refused naming the reason."""
    cls, why = format_free_class(fmt, sem, FLOAT64)
    assert cls is None and why
    with pytest.raises(InvalidParameter, match="symbolic"):
        AbstractArith(fmt, sem, FLOAT64, symbolic=True)


FTZ_DIRECTED = Semantics(ftz_convert="directed", ftz_ops="directed")


@pytest.mark.parametrize("fmt,sem", [
    (Format(5, 3), Semantics()), (Format(2, 1), Semantics()), (Format(11, 52), Semantics()),
    (Format(5, 3, "ftz"), Semantics()), (Format(11, 52, "ftz"), Semantics()),
    (Format(2, 1, "ftz"), FTZ_DIRECTED)], ids=str)
def test_the_per_format_query_is_an_instance_of_the_symbolic_one(fmt, sem):
    """Substituting the format's constants for the symbols in the symbolic A-far query gives
    exactly (term for term) the per-format query: the instance step of §8c (IEEE, and FTZ
    under plain and directed flush: robust builds its directed-flush muxes there)."""
    alg, c = algorithms.get("robust"), Contract("weak")
    q_sym = axis_query(alg, fmt, sem, FLOAT64, c, "A-far", symbolic=True)
    q_fmt = axis_query(alg, fmt, sem, FLOAT64, c, "A-far")
    k = FormatConstants(fmt, FLOAT64)
    subst = [(z3.Real(SYMBOL_PREFIX + n), k(n)) for n in FORMAT_CONSTANTS]
    got = [z3.substitute(a, *subst) for a in q_sym.assertions]
    assert len(got) == len(q_fmt.assertions)
    for a, b in zip(got, q_fmt.assertions):
        if not a.eq(b):
            # the same term but for the orientation of a comparison: z3's Python operators
            # write a numeral bound c as (>= c r) for r <= c (Python tries the subclass
            # RatNumRef's reflected method first), a symbol as (<= r s); equal as formulas
            s = z3.Solver()
            s.add(a != b)
            assert s.check() == z3.unsat, (a.sexpr()[:200], b.sexpr()[:200])
    # and the symbolic query really is symbolic: no format constant left in it
    names = {SYMBOL_PREFIX + n for n in FORMAT_CONSTANTS}
    text = "\n".join(a.sexpr() for a in q_sym.assertions)
    assert any(n in text for n in names)


def test_format_free_proof_is_reused_at_the_next_format():
    """robust proved at E8M7 proves its 21 base lemmas format-free; at E5M3 all 21 are reused
    from the cache (no format-free query solved) and the verdict says so."""
    alg = algorithms.get("robust")
    v1 = prove(alg, Format(8, 7), **FAST)
    assert v1.verdict == "proved"
    assert v1.format_free["class"] == "ieee" and v1.format_free["proved_now"] == 21
    v2 = prove(alg, Format(5, 3), **FAST)
    assert v2.verdict == "proved"
    assert v2.format_free["reused"] == 21 and v2.format_free["proved_now"] == 0
    axis = [x for x in v2.lemmas if x.lemma.startswith("A-")]
    assert len(axis) == 21 and all(x.scope == "format-free" for x in axis)
    assert all(x["scope"] in ("format-free", "format") for x in v2.as_dict()["lemmas"])
    from cli.cmd_prove import render_verdict
    assert "scope: format-free lemmas (class ieee" in render_verdict(v2)


def test_outside_the_class_every_lemma_is_per_format_and_said_so():
    """With inputs narrower than the format the format-free step changes nothing and the
    verdict names the reason."""
    p = prover._Proof(algorithms.get("robust"), Format(8, 7), Semantics(), FLOAT16,
                      deadline=1e18, jobs=1, crosscheck=0.0, search_budget=0.0,
                      export_smt2=None, should_stop=None, on_progress=None, format_free=True)
    tasks = p.lemma_tasks(Contract("weak"), Contract("weak").axis_lemmas, prover.CASES, "base")
    assert not p.format_free_applies()
    assert p.format_free(tasks) == tasks
    assert p.ff["class"] is None and "narrower than E8M7" in p.ff["text"]
    assert len(p.ff["format"]) == 21 and p.ff["format_free"] == []


def test_a_broken_design_is_not_proved_format_free_and_keeps_its_counterexample():
    """interval with sub1 rounded up: its failing lemmas are not format-free (they fall back
    to the per-format queries, cached as not format-free), and the verdict is the
    per-format counterexample, replayed."""
    from proofs.search import replay

    alg = mutant(algorithms.get("interval"), "flip-sub", 0)
    v = prove(alg, Format(5, 3), **FAST)
    assert v.verdict == "counterexample", v.reason
    exact, hit, _ = replay(alg, v.fmt, v.sem, v.inputs, v.counterexample.vectors)
    assert exact and not hit
    assert v.format_free["format"], v.format_free          # some lemma per format
    per_format = {f"{x.lemma.split('[')[0]} {x.case}" for x in v.lemmas
                  if x.lemma.startswith("A-") and x.scope == "format"}
    assert set(v.format_free["format"]) <= per_format


@pytest.mark.slow
@pytest.mark.parametrize("name", ["robust", "interval"])
@pytest.mark.parametrize("fmt", [Format(5, 3), Format(8, 7), Format(11, 23)], ids=str)
def test_format_free_verdicts_agree_with_per_format_ones(name, fmt):
    """The verdict and contract with format-free lemmas (cold, then warm cache) equal those
    of the per-format proof (format_free=False)."""
    alg = algorithms.get(name)
    ref = prove(alg, fmt, use_cache=False, **FAST)
    cold = prove(alg, fmt, **FAST)
    assert (cold.verdict, cold.contract) == (ref.verdict, ref.contract)
    assert all(x.scope == "format" for x in ref.lemmas)
    assert cold.format_free["class"] == "ieee"
    other = Format(fmt.exp_bits, fmt.frac_bits + 1)
    warm = prove(alg, other, **FAST)
    ref2 = prove(alg, other, use_cache=False, **FAST)
    assert (warm.verdict, warm.contract) == (ref2.verdict, ref2.contract)


TINY = {"ieee": (Format(2, 1), Format(2, 2), Semantics(nan_minmax="propagate")),
        "ftz-plain": (Format(3, 1, "ftz"), Format(3, 2), Semantics()),
        "ftz-directed": (Format(3, 1, "ftz"), Format(3, 2), FTZ_DIRECTED)}


@pytest.mark.parametrize("name,tiny", [
    ("robust", "ieee"), ("robust", "ftz-plain"), ("interval", "ftz-plain"),
    pytest.param("robust", "ftz-directed", marks=pytest.mark.slow),
    pytest.param("interval-as-printed", "ieee", marks=pytest.mark.slow)])
def test_format_free_lemmas_agree_with_exhaustive_enumeration(name, tiny):
    """At E2M1 with E2M2 inputs (class ieee), and E3M1-ftz with E3M2 inputs (class ftz,
    under both flush modes), every single-axis input is enumerated: a lemma proved
    format-free has no concrete violation, and one with a violation is not proved
    format-free (it fell back to its per-format query). interval under plain flush is
    unsafe there (tests/test_prove.py): its violated lemmas must not be format-free."""
    from tests.test_prove import _enumerate_axis

    fmt, inputs, sem = TINY[tiny]
    alg = algorithms.get(name)
    v = prove(alg, fmt, sem, inputs, jobs=2, crosscheck=0.0, search_budget=2.0,
              format_free=True)
    assert v.format_free["class"] == fmt.subnormals, v.format_free
    counts = _enumerate_axis(alg, fmt, sem, inputs)
    ff = [x for x in v.lemmas if x.scope == "format-free"]
    assert ff and all(x.status == "proved" for x in ff)
    # the enumeration counts violations per lemma (all cases together): a lemma whose seven
    # cases are all format-free has none, and one that has some is not all format-free
    cases: dict = {}
    for x in ff:
        cases.setdefault(x.lemma, set()).add(x.case)
    asked = {x.lemma for x in v.lemmas if x.lemma.startswith("A-") and x.facts == "base"}
    assert asked
    violated = set()
    for lemma in asked:
        key = "A-miss" if lemma.startswith("A-miss") else lemma
        assert not (len(cases.get(lemma, ())) == 7 and counts[key] > 0), (lemma, counts)
        if counts[key] > 0:
            violated.add(lemma)
    if name != "robust":
        assert violated, counts
        assert v.verdict == "counterexample" and v.format_free["format"]


def test_a_datapath_outside_the_class_is_proved_per_format():
    """robust on FloPoCo's datapath (tiny inputs, where it is proved) is proved with every
    lemma per format, said so."""
    from raabb.formats import DATAPATHS

    sem = Semantics(**{k: v for k, v in DATAPATHS["flopoco"].items() if k != "subnormals"})
    v = prove(algorithms.get("robust"), Format(3, 2, "flopoco"), sem, Format(2, 1), **FAST)
    assert v.verdict == "proved", v.reason
    assert v.format_free["class"] is None and "not used" in v.format_free["text"]
    assert all(x.scope == "format" for x in v.lemmas)


@pytest.mark.parametrize("sem", [Semantics(), FTZ_DIRECTED], ids=["ftz-plain", "ftz-directed"])
def test_ftz_formats_are_a_class_of_their_own(sem):
    """Under FTZ (either flush) robust's 21 base lemmas are format-free (class ftz): proved
    at E8M7, reused at E8M4, and the verdict equals the per-format one. Under plain flush
    the directed-flush muxes hold the constant 2^emin, pinned to the symbol nrm, so E11
    gets queries of its own (other relations, another key: proved format-free again, never
    a wrong reuse)."""
    alg = algorithms.get("robust")
    v1 = prove(alg, Format(8, 7, "ftz"), sem, **FAST)
    assert v1.verdict == "proved" and v1.format_free["class"] == "ftz", v1.format_free
    assert v1.format_free["proved_now"] == 21
    v2 = prove(alg, Format(8, 4, "ftz"), sem, **FAST)
    ref = prove(alg, Format(8, 4, "ftz"), sem, use_cache=False, **FAST)
    assert (v2.verdict, v2.contract) == (ref.verdict, ref.contract) == ("proved", "weak")
    assert v2.format_free["reused"] == 21 and v2.format_free["proved_now"] == 0
    v3 = prove(alg, Format(11, 4, "ftz"), sem, **FAST)
    assert v3.verdict == "proved"
    if sem == FTZ_DIRECTED:      # no muxes, no constant: the E8 proofs serve E11 too
        assert v3.format_free["reused"] == 21
    else:
        assert v3.format_free["reused"] == 0 and v3.format_free["proved_now"] == 21


def test_an_algorithm_constant_equal_to_a_format_constant_is_pinned():
    """robust under plain flush writes 2^emin as a constant: the symbolic query pins nrm
    (and q_pos, equal under FTZ) to it, and without the pin the relations admit an nrm
    above the constant, where the directed flush is wrong: the symbolic query alone is sat,
    with the pin unsat (so the pin is what makes the lemma format-free, and it is true at
    the format by construction)."""
    from fractions import Fraction
    from raabb.backends.abstract import _q, format_relations

    fmt, alg, c = Format(8, 7, "ftz"), algorithms.get("robust"), Contract("weak")
    q = axis_query(alg, fmt, Semantics(), FLOAT64, c, "A-far", symbolic=True)
    assert q.pinned == {"nrm": Fraction(2) ** -126, "q_pos": Fraction(2) ** -126}
    pins = [z3.Real(SYMBOL_PREFIX + n) == _q(v) for n, v in q.pinned.items()]
    case = prover._case_constraint("pos-below", q.inputs[0])
    answers = []
    for extra in ([], pins):
        s = z3.Solver()
        s.set(timeout=60000)
        s.add(*q.assertions, case, *format_relations("ftz"), *extra)
        answers.append(s.check())
    assert answers == [z3.sat, z3.unsat]
    # IEEE: no algorithm constant stands for a format constant
    assert axis_query(alg, Format(8, 7), Semantics(), FLOAT64, c, "A-far",
                      symbolic=True).pinned == {}


def test_relations_table_names_only_known_constants():
    """Each relation of each class reads only constants that FormatConstants defines (and
    holds at a format of its class)."""
    seen = {}

    class Probe(dict):
        def __missing__(self, key):
            raise AssertionError(f"unknown constant {key}")

    for cls, rels in FORMAT_RELATIONS.items():
        vals = Probe({n: FormatConstants(Format(8, 7, cls)).value(n) for n in FORMAT_CONSTANTS})
        for text, rel in rels:
            seen[(cls, text)] = rel(vals)
    assert all(seen.values())


def test_the_cli_proves_format_free_only_when_asked(tmp_path, monkeypatch):
    """--format-free: a scope line naming the format-free lemmas; without it (the default)
    no format-free query and an empty format_free field; with --cluster it is refused."""
    from click.testing import CliRunner

    from cli.main import main

    monkeypatch.setenv("RAABB_CACHE", str(tmp_path))
    args = ["prove", "--mant", "3", "--exp", "5", "--algorithm", "robust", "--crosscheck", "0"]
    r = CliRunner().invoke(main, [*args, "--format-free"])
    assert r.exit_code == 0, r.output
    assert "scope: format-free lemmas (class ieee" in r.output
    r = CliRunner().invoke(main, [*args, "--no-cache", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["format_free"] == {} and all(x["scope"] == "format" for x in d["lemmas"])
    r = CliRunner().invoke(main, [*args, "--format-free", "--cluster", "local:1"])
    assert r.exit_code == 2 and "--format-free" in r.output
