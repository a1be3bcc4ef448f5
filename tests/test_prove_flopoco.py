"""The prover under FloPoCo's datapath (``--datapath flopoco``): its verdicts agree with
exhaustive enumeration at tiny FloPoCo formats, a seeded broken variant is refuted with a
replayed counterexample, the CLI accepts the datapath and prints it, and the cache keys it.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from cli.main import main as cli
from proofs import prover
from proofs.prover import prove
from proofs.search import replay
from raabb import algorithms
from raabb.formats import DATAPATHS, FLOAT64, Format, Semantics
from tests.enumeration import false_miss
from tests.mutants import mutant

FLOPOCO = Semantics(**{k: v for k, v in DATAPATHS["flopoco"].items() if k != "subnormals"})
FAST = dict(jobs=2, crosscheck=0.0, search_budget=10.0, timeout=240.0)
E2M1, E2M2 = Format(2, 1), Format(2, 2)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))


def _agrees(alg, fmt: Format, inputs: Format, model: str, want: str) -> None:
    """The prover's verdict is decided (never unknown here) and agrees with enumeration:
    proved <=> no false miss among every single-axis input (and pair) of the input format;
    a counterexample is replayed through the gmpy2 model and the exact reference."""
    v = prove(alg, fmt, FLOPOCO, inputs, use_cache=False, **FAST)
    found = false_miss(alg, fmt, FLOPOCO, inputs, model=model)
    assert v.verdict == want, (v.verdict, v.reason)
    if v.verdict == "proved":
        assert found is None, found.row(0)
    else:
        assert found is not None
        exact, hit, trace = replay(alg, fmt, FLOPOCO, inputs, v.counterexample.vectors)
        assert exact and not hit and trace


@pytest.mark.parametrize("name,fmt,inputs,model,want", [
    # no input below FloPoCo's least normal 2^-3 (E2M1 inputs: >= 0.5): robust is safe
    ("robust", Format(3, 2, "flopoco"), E2M1, "numpy", "proved"),
    # E2M2 inputs reach 0.25 < 2^-1: the phase-1 converter's +0 for a tiny negative
    ("robust", Format(2, 1, "flopoco"), E2M2, "numpy", "counterexample"),
    # interval: a tiny product flushed to +0 (t_far = 0, plain flush)
    ("interval", Format(3, 2, "flopoco"), E2M2, "numpy", "counterexample"),
    # the same through the gmpy2 model's axis table (independent of the estimator)
    pytest.param("robust", Format(3, 2, "flopoco"), E2M1, "mpfr", "proved",
                 marks=pytest.mark.slow),
    pytest.param("robust", Format(3, 1, "flopoco"), E2M2, "numpy", "proved",
                 marks=pytest.mark.slow),
    pytest.param("robust", Format(2, 1, "flopoco"), E2M1, "mpfr", "proved",
                 marks=pytest.mark.slow),
    pytest.param("interval", Format(3, 2, "flopoco"), E2M2, "mpfr", "counterexample",
                 marks=pytest.mark.slow),
], ids=lambda x: str(x))
def test_flopoco_verdicts_agree_with_exhaustive_enumeration(name, fmt, inputs, model, want):
    """At tiny FloPoCo formats with tiny input formats the verdict is the enumerated truth."""
    _agrees(algorithms.get(name), fmt, inputs, model, want)


@pytest.mark.slow
def test_a_flipped_rounding_is_refuted_under_flopoco():
    """robust with x0UP rounded down instead of up (the origin's interval collapsed to its
    lower end), where robust itself is proved under FloPoCo's datapath: the prover gives a
    replayed counterexample and enumeration through the gmpy2 model finds a false miss."""
    alg = mutant(algorithms.get("robust"), "flip-convert", 1)
    _agrees(alg, Format(3, 2, "flopoco"), E2M1, "mpfr", "counterexample")


def test_a_flipped_product_rounding_is_safe_under_phase1():
    """robust's t_far (positive direction) rounded down instead of up is *safe* under
    FloPoCo's datapath at E3M2 (E2M1 inputs): the phase-1 converter has pushed sub2 and
    idUP an ulp outward already. Enumeration finds no false miss and the prover proves it
    (it must not invent a counterexample)."""
    alg = mutant(algorithms.get("robust"), "flip-mul", 0)
    _agrees(alg, Format(3, 2, "flopoco"), E2M1, "numpy", "proved")


@pytest.mark.parametrize("mant", [1, 4, 10, 23])
@pytest.mark.slow
def test_interval_falsely_misses_under_flopoco_at_e11(mant):
    """Under the authors' datapath at their E = 11, interval falsely misses at every width
    asked (a t-value below 2^-1023 flushed to +0, or a tiny input truncated to +0): the
    counterexample is replayed through the gmpy2 model and the exact reference."""
    fmt = Format(11, mant, "flopoco")
    v = prove(algorithms.get("interval"), fmt, FLOPOCO, FLOAT64, use_cache=False,
              jobs=2, timeout=600.0)
    assert v.verdict == "counterexample", v.reason
    exact, hit, _ = replay(algorithms.get("interval"), fmt, FLOPOCO, FLOAT64,
                           v.counterexample.vectors)
    assert exact and not hit


@pytest.mark.parametrize("mant", [1, 4, 10, 23])
@pytest.mark.slow
def test_robust_falsely_misses_under_flopoco_at_e11(mant):
    """robust's directed flush widens -0 from a round-down, but the phase-1 converter maps
    a tiny negative to +0: robust falsely misses under FloPoCo's datapath too (replayed)."""
    fmt = Format(11, mant, "flopoco")
    v = prove(algorithms.get("robust"), fmt, FLOPOCO, FLOAT64, use_cache=False,
              jobs=2, timeout=900.0)
    assert v.verdict == "counterexample", v.reason
    exact, hit, _ = replay(algorithms.get("robust"), fmt, FLOPOCO, FLOAT64,
                           v.counterexample.vectors)
    assert exact and not hit


def test_cli_prove_accepts_flopoco_and_prints_the_datapath():
    """raabb prove --datapath flopoco gives a verdict (exit 1: a replayed counterexample
    for interval at E5M3), prints FloPoCo's semantics and records them in the JSON."""
    r = CliRunner().invoke(cli, ["prove", "--mant", "3", "--exp", "5", "--datapath", "flopoco",
                                 "--algorithm", "interval", "--crosscheck", "0", "--jobs", "2"])
    assert r.exit_code == 1, r.output
    assert "E5M3-flopoco" in r.output
    assert "overflow: infinity in every rounding direction (FloPoCo)" in r.output
    assert "converters: phase 1 as built" in r.output
    assert "replayed: exact reference HIT, gmpy2 model MISS" in r.output
    r = CliRunner().invoke(cli, ["prove", "--mant", "3", "--exp", "5", "--datapath", "flopoco",
                                 "--algorithm", "interval", "--crosscheck", "0", "--jobs", "2",
                                 "--json"])
    doc = json.loads(r.output)
    assert doc["subnormals"] == "flopoco"
    assert doc["semantics"]["overflow"] == "inf" and doc["semantics"]["convert"] == "phase1"


def test_an_unmodelled_choice_is_refused_naming_the_option(monkeypatch):
    """A datapath choice the abstract model has no facts for is a one-line exit-2 error
    naming the option (--datapath when the preset selected it)."""
    from raabb.backends import abstract

    monkeypatch.setitem(abstract.MODELLED, "convert", ("ieee",))
    base = ["prove", "--mant", "3", "--exp", "5"]
    r = CliRunner().invoke(cli, base + ["--datapath", "flopoco"])
    assert r.exit_code == 2
    assert "--datapath must be a datapath whose choices are modelled for raabb prove" in r.output
    assert "--convert must be one of ieee" in r.output
    r = CliRunner().invoke(cli, base + ["--subnormals", "flopoco", "--convert", "phase1"])
    assert r.exit_code == 2 and "--convert must be one of ieee for the prover" in r.output


def test_the_cache_key_includes_the_datapath():
    """The proof cache tells FloPoCo's datapath from IEEE's, choice by choice."""
    alg = algorithms.get("robust")
    keys = {prover._cache_path(alg, Format(8, 4, sub), sem, FLOAT64, crosscheck=2.0,
                               second_solver=None)
            for sub, sem in (("ftz", Semantics()), ("flopoco", FLOPOCO),
                             ("flopoco", Semantics()), ("ftz", Semantics(overflow="inf")),
                             ("ftz", Semantics(convert="phase1")),
                             ("ftz", Semantics(zero_sign="rne")))}
    assert len(keys) == 6


def test_a_campaign_names_the_flopoco_datapath():
    """raabb campaign --semantics flopoco (and flopoco:choice=value) selects FloPoCo's
    value set and datapath; a phase-1 converter with IEEE subnormals is refused."""
    from proofs.campaign import parse_semantics
    from raabb.errors import InvalidParameter

    ((name, sub, sem),) = parse_semantics("flopoco")
    assert (name, sub, sem) == ("flopoco", "flopoco", FLOPOCO)
    ((_, sub, sem),) = parse_semantics("flopoco:overflow=inf+zero_sign=rne")
    assert sub == "flopoco" and sem.overflow == "inf" and sem.convert == "ieee"
    with pytest.raises(InvalidParameter, match="--subnormals"):
        parse_semantics("convert=phase1")
