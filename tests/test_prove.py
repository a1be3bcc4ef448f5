"""The prover: verdicts, replayed counterexamples, mutants, enumeration, cache, CLI."""

from __future__ import annotations

import itertools
import json
import math
import pathlib

import numpy as np
import pytest
from click.testing import CliRunner

from tests.mutants import mutant
from tests.slowdown import slow_queries
from raabb import algorithms
from raabb.arith import AxisInput
from raabb.backends.numpy import NIn, NumpyArith
from raabb.errors import Cancelled, InvalidParameter
from raabb.formats import FLOAT16, FLOAT64, Format, Semantics
from proofs import prover
from proofs.prover import prove
from proofs.search import replay

IGNORE = Semantics()
PROPAGATE = Semantics(nan_minmax="propagate")
FTZ_PLAIN = Semantics()
FTZ_DIRECTED = Semantics(ftz_convert="directed", ftz_ops="directed")

FAST = dict(jobs=2, crosscheck=0.0, search_budget=15.0)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))


def _prove(name, fmt, sem=IGNORE, inputs=FLOAT64, **kw):
    opts = dict(FAST, **kw)
    alg = name if not isinstance(name, str) else algorithms.get(name)
    return prove(alg, fmt, sem, inputs, **opts)


def _assert_replayed(v):
    assert v.verdict == "counterexample", v.reason
    alg = algorithms.BUILTINS.get(v.algorithm)
    if alg is not None:  # re-replay independently of the prover's own replay
        exact, hit, trace = replay(alg, v.fmt, v.sem, v.inputs, v.counterexample.vectors)
        assert exact and not hit
        assert trace


# --- verdicts the literature and the design sketch lead us to expect --------------------------
@pytest.mark.parametrize("fmt,sem", [
    (Format(8, 7), IGNORE), (Format(5, 3), IGNORE), (Format(8, 1), IGNORE),
    (Format(5, 3, "ftz"), FTZ_DIRECTED),
    (Format(11, 52), PROPAGATE),   # Omega = DBL_MAX: idUP cannot overflow, no NaN
], ids=lambda x: str(x) if isinstance(x, Format) else x.nan_minmax + "/" + x.ftz_ops)
def test_interval_is_proved_where_nan_is_ignored_or_unreachable(fmt, sem):
    """The authors' interval test is proved when a NaN t-value is ignored, under directed
    flush, and at E11M52 even with NaN propagation."""
    v = _prove("interval", fmt, sem)
    assert v.verdict == "proved", v.reason
    assert v.counterexample is None
    assert {lm.lemma.split("[")[0] for lm in v.lemmas} >= {"C", "A-miss", "A-near", "A-far"}


def test_interval_with_nan_propagation_falsely_misses_at_e8():
    """With NaN-propagating min/max units, binary64 inputs beyond Omega give idUP = +inf and
    0 * inf = NaN for an origin on the slab: a replayed false miss at E8M23."""
    v = _prove("interval", Format(8, 23), PROPAGATE)
    _assert_replayed(v)
    assert v.contract == "" or v.contract == "strong"


def test_interval_with_nan_propagation_and_half_precision_inputs():
    """With binary16 inputs NaN needs idUP to overflow the format: unreachable at E5M10
    (inputs are format values), reachable at E5M3 (Omega < 65504)."""
    assert _prove("interval", Format(5, 10), PROPAGATE, FLOAT16).verdict == "proved"
    _assert_replayed(_prove("interval", Format(5, 3), PROPAGATE, FLOAT16))


def test_interval_under_plain_flush_to_zero_falsely_misses():
    """Plain flush-to-zero turns a tiny reciprocal's RTP bound into +0: the wrong branch and
    t_max = 0 -- a replayed false miss at E5M3."""
    _assert_replayed(_prove("interval", Format(5, 3, "ftz"), FTZ_PLAIN))


@pytest.mark.parametrize("fmt", [Format(8, 7), Format(5, 2)], ids=str)
def test_printed_pseudocode_falsely_misses(fmt):
    """The paper's printed sub1*idUP branch overestimates t_min over the reals."""
    _assert_replayed(_prove("interval-as-printed", fmt))


@pytest.mark.parametrize("fmt", [Format(5, 5), Format(8, 7), Format(11, 1)], ids=str)
def test_naive_falsely_misses(fmt):
    """Round-to-nearest everywhere loses hits (underflow, grazing rays)."""
    _assert_replayed(_prove("naive", fmt))


@pytest.mark.parametrize("fmt,sem", [
    (Format(8, 7), PROPAGATE), (Format(5, 3, "ftz"), FTZ_PLAIN), (Format(8, 23), PROPAGATE),
    (Format(5, 1), Semantics(nan_minmax="ternary")), (Format(11, 4), Semantics(zero_times_inf="zero")),
    (Format(8, 7, "ftz"), Semantics(nan_minmax="propagate", ftz_convert="zero", ftz_ops="directed")),
], ids=lambda x: str(x) if isinstance(x, Format) else "-".join(x.as_dict().values()))
def test_robust_is_proved_under_every_semantics(fmt, sem):
    """robust is proved where interval is not: NaN propagation, plain FTZ, ternary min/max."""
    v = _prove("robust", fmt, sem)
    assert v.verdict == "proved", v.reason


def test_robust_removes_the_interval_counterexamples():
    """Every counterexample the prover finds for interval is a hit for robust (replayed)."""
    for fmt, sem in ((Format(8, 23), PROPAGATE), (Format(5, 3, "ftz"), FTZ_PLAIN)):
        v = _prove("interval", fmt, sem)
        _assert_replayed(v)
        exact, hit, _ = replay(algorithms.get("robust"), fmt, sem, FLOAT64, v.counterexample.vectors)
        assert exact and hit


# --- mutants ---------------------------------------------------------------------------------
MUTANTS = [
    ("flip-sub", 0, "axis"),       # sub1 rounded up instead of down
    ("flip-sub", 1, "axis"),       # sub2 rounded down instead of up
    ("flip-convert", 4, "axis"),   # idLOW computed with RTP: idLOW/idUP swapped
    ("flip-convert", 1, "axis"),   # x0UP computed with RTN
    ("flip-mul", 0, "axis"),       # t_far (positive direction) rounded down
    ("drop-select", 5, "axis"),    # the parallel axis's t_far mux dropped
    ("strict-le", 0, "combine"),   # t_max >= t_min turned into t_max > t_min
]


@pytest.mark.parametrize("kind,index,where", MUTANTS, ids=lambda x: str(x))
def test_seeded_mutants_are_caught_with_a_replayed_counterexample(kind, index, where):
    """Each seeded mutant of interval yields a counterexample that the gmpy2 model of the
    mutant and the exact reference confirm."""
    alg = mutant(algorithms.get("interval"), kind, index, where=where)
    v = _prove(alg, Format(5, 3), IGNORE, use_cache=False)
    assert v.verdict == "counterexample", (kind, index, v.reason)
    exact, hit, _ = replay(alg, v.fmt, v.sem, v.inputs, v.counterexample.vectors)
    assert exact and not hit


def test_a_safe_mutant_is_not_called_a_counterexample():
    """Dropping the parallel axis's t_near mux is safe (an inside origin gives t_near <= 0):
    the prover proves it rather than inventing a counterexample."""
    alg = mutant(algorithms.get("interval"), "drop-select", 4)
    assert _prove(alg, Format(5, 3), IGNORE, use_cache=False).verdict == "proved"


# --- verdicts agree with exhaustive enumeration --------------------------------------------------
def _values(fmt: Format) -> np.ndarray:
    """Every finite value of fmt, -0 and +0 both (keyed by bit pattern: a set of floats
    would merge them, as the independent review found)."""
    vals = {}
    for sign, e, f in itertools.product((1.0, -1.0), range(2 ** fmt.exp_bits - 1),
                                        range(2 ** fmt.frac_bits)):
        m = (f / 2 ** fmt.frac_bits) if e == 0 else 1 + f / 2 ** fmt.frac_bits
        x = math.copysign(m * 2.0 ** (max(e, 1) - fmt.bias), sign)
        vals[x.hex()] = x
    return np.array(sorted(vals.values()))


def _enumerate_axis(alg, fmt, sem, inputs):
    """Every single-axis input of the input format: the concrete contract violations."""
    v = _values(inputs)
    o, inv, lo, hi = (a.reshape(-1) for a in np.meshgrid(v, v, v, v, indexing="ij"))
    keep = lo <= hi
    o, inv, lo, hi = o[keep], inv[keep], lo[keep], hi[keep]
    out = {}
    for par in (False, True):
        sel = np.ones(o.shape, bool) if par else inv != 0
        oo, ii, ll, hh = o[sel], inv[sel], lo[sel], hi[sel]
        if par:   # a parallel axis's inverse direction may also be 1/(+-0) = +-inf
            # distinct boxes by bit pattern (so -0 and +0 stay apart)
            box = np.unique(np.stack([oo, ll, hh]).view(np.int64), axis=1).view(np.float64)
            n = box.shape[1]
            oo, ll, hh = (np.concatenate([a, b, b]) for a, b in zip((oo, ll, hh), box))
            ii = np.concatenate([ii, np.full(n, np.inf), np.full(n, -np.inf)])
        ar = NumpyArith(fmt, sem, inputs)
        flag = np.full(oo.shape, par)
        s = alg.axis_slab(ar, AxisInput(NIn(oo), NIn(ii), NIn(ll), NIn(hh), ar.flag(flag)))
        tn, tf, miss = (np.broadcast_to(x.a, oo.shape) for x in (s.t_near, s.t_far, s.miss))
        with np.errstate(invalid="ignore"):        # 0 * inf on parallel axes: unused there
            t1, t2 = (ll - oo) * ii, (hh - oo) * ii   # exact: tiny dyadic values
        e_near, e_far = np.minimum(t1, t2), np.maximum(t1, t2)
        alive = ((ll <= oo) & (oo <= hh)) if par else (e_far > 0)
        near_fin = np.isfinite(tn) & ((tn <= 0) | (~np.bool_(par) & (tn <= e_near)))
        near_ok_strong = (tn == -np.inf) | near_fin
        far_ok_strong = (tf == np.inf) | (np.isfinite(tf) & ~np.bool_(par) & (tf >= e_far) & (tf > 0))
        out.setdefault("A-miss", []).append(alive & miss)
        for c in ("weak", "strong"):
            nok = near_ok_strong | (np.isnan(tn) if c == "weak" else False)
            fok = far_ok_strong | (np.isnan(tf) if c == "weak" else False)
            out.setdefault(f"A-near[{c}]", []).append(alive & ~nok)
            out.setdefault(f"A-far[{c}]", []).append(alive & ~fok)
    return {k: int(np.count_nonzero(np.concatenate(v))) for k, v in out.items()}


@pytest.mark.parametrize("name,fmt,sem", [
    ("interval", Format(2, 1), IGNORE), ("interval", Format(3, 1), PROPAGATE),
    ("robust", Format(2, 1), PROPAGATE), ("robust", Format(3, 1, "ftz"), FTZ_PLAIN),
    ("interval", Format(3, 1, "ftz"), FTZ_PLAIN), ("naive", Format(3, 1), IGNORE),
    ("interval-as-printed", Format(2, 1), IGNORE),
], ids=lambda x: str(x) if not isinstance(x, Semantics) else x.nan_minmax)
def test_lemma_verdicts_agree_with_exhaustive_enumeration(name, fmt, sem):
    """At a tiny format with a tiny input format, every single-axis input is enumerated: a
    lemma the prover proves has no concrete violation, and a concrete violation means the
    prover did not prove that lemma."""
    inputs = Format(2, 2)
    alg = algorithms.get(name)
    v = _prove(alg, fmt, sem, inputs, crosscheck=0.0, search_budget=2.0)
    counts = _enumerate_axis(alg, fmt, sem, inputs)
    proved = {}
    for lm in v.lemmas:
        if lm.lemma.startswith("A-"):
            proved.setdefault(lm.lemma, True)
            proved[lm.lemma] &= lm.status == "proved"
    assert proved, v.lemmas
    for lemma, ok in proved.items():
        key = "A-miss" if lemma.startswith("A-miss") else lemma
        if ok:
            assert counts[key] == 0, (lemma, counts)
    if v.verdict == "proved":
        assert all(proved.values())


# --- cache, options, cancellation -----------------------------------------------------------------
def test_a_repeat_proof_comes_from_the_cache():
    """The second identical proof is a cache hit with the same verdict and lemmas."""
    a = _prove("robust", Format(5, 4))
    b = _prove("robust", Format(5, 4))
    assert not a.cached and b.cached
    assert a.verdict == b.verdict == "proved"
    assert [x.status for x in a.lemmas] == [x.status for x in b.lemmas]


def test_cancellation_stops_the_proof(monkeypatch):
    """should_stop returning true stops the workers and raises Cancelled."""
    slow_queries(monkeypatch)
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 2

    with pytest.raises(Cancelled):
        _prove("robust", Format(8, 23), use_cache=False, should_stop=stop)


def test_a_timeout_gives_unknown_never_proved(monkeypatch):
    """A proof whose budget ends before its queries do is unknown, with the reason."""
    slow_queries(monkeypatch)
    v = _prove("robust", Format(11, 52, "ftz"), FTZ_PLAIN, timeout=0.5, use_cache=False)
    assert v.verdict == "unknown"
    assert "timeout" in v.reason or "did not finish" in v.reason
    assert v.exit_code == 3


@pytest.mark.parametrize("kw,param", [({"jobs": 0}, "--jobs"), ({"timeout": -1}, "--timeout"),
                                      ({"crosscheck": -2}, "--crosscheck")])
def test_bad_prover_options_name_the_parameter(kw, param):
    """Out-of-range options raise InvalidParameter naming the option."""
    with pytest.raises(InvalidParameter, match=param):
        _prove("robust", Format(5, 3), **kw)


def test_export_smt2_writes_every_query(tmp_path):
    """--export-smt2 writes the combine, per-case and cross-check queries as SMT-LIB 2."""
    _prove("robust", Format(5, 3), export_smt2=str(tmp_path / "q"), use_cache=False,
           crosscheck=0.5)
    files = sorted(p.name for p in (tmp_path / "q").iterdir())
    assert "C-weak.smt2" in files
    assert sum(f.startswith("A-near-weak-") for f in files) == 7
    assert any(f.startswith("X-") for f in files)
    assert "(check-sat)" in (tmp_path / "q" / "C-weak.smt2").read_text()


# --- CLI ------------------------------------------------------------------------------------------
def _cli(*args):
    from cli.main import main

    return CliRunner().invoke(main, ["prove", *args])


def test_cli_proved_exit_code_and_json():
    """A proof exits 0 and its JSON carries the documented fields."""
    r = _cli("--mant", "4", "--exp", "5", "--algorithm", "robust", "--json", "--crosscheck", "0")
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    for k in ("verdict", "algorithm", "exp_bits", "frac_bits", "subnormals", "seconds",
              "semantics", "lemmas", "solver", "route"):
        assert k in d
    assert d["verdict"] == "proved" and d["frac_bits"] == 4 and d["exp_bits"] == 5


def test_the_default_cross_check_is_x_miss_and_all_runs_the_five():
    """By default one bit-precise cross-check (X[miss]) and no W; --crosscheck-goals all
    adds the four special-value goals, and the two settings are cached apart."""
    r = _cli("--mant", "3", "--exp", "5", "--algorithm", "robust", "--json", "--no-cache")
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert [lm["lemma"] for lm in d["lemmas"] if lm["kind"] == "bit-precise"] == ["X[miss]"]
    assert d["glue"]["W"] == "not run" and d["glue"]["mechanical"]
    r = _cli("--mant", "3", "--exp", "5", "--algorithm", "robust", "--json", "--no-cache",
             "--crosscheck-goals", "all", "--crosscheck", "0.5")
    assert r.exit_code == 0, r.output
    xs = [lm["lemma"] for lm in json.loads(r.output)["lemmas"] if lm["kind"] == "bit-precise"]
    assert xs == [f"X[{g}]" for g in prover.CROSS_GOALS]
    alg = algorithms.get("robust")
    keys = {prover._cache_path(alg, Format(5, 3), Semantics(), FLOAT64, crosscheck=2.0,
                               second_solver=None, crosscheck_goals=g)
            for g in ("miss", ("miss",), "all", "miss,nan-far")}
    assert len(keys) == 3


def test_cli_counterexample_exit_code_and_hex_fields():
    """A counterexample exits 1; its vector is given as float.hex() strings that round-trip."""
    r = _cli("--mant", "5", "--exp", "5", "--algorithm", "naive", "--json")
    assert r.exit_code == 1, r.output
    cx = json.loads(r.output)["counterexample"]
    for k in ("origin", "inv_dir", "box_min", "box_max"):
        assert len(cx[k]) == 3 and all(isinstance(float.fromhex(x), float) for x in cx[k])
    assert len(cx["parallel"]) == 3 and cx["exact_hit"] and not cx["model_hit"]


def test_cli_text_shows_semantics_and_intermediates():
    """The text verdict names the semantics and prints the model's intermediates."""
    r = _cli("--mant", "7", "--exp", "8", "--algorithm", "interval-as-printed")
    assert r.exit_code == 1
    assert "semantics: min/max units" in r.output and "0 * inf" in r.output
    assert "COUNTEREXAMPLE" in r.output and "mul[rtn]" in r.output


@pytest.mark.parametrize("args,needle", [
    (("--mant", "0"), "--mant must be in 1..52"),
    (("--mant", "53"), "--mant must be in 1..52"),
    (("--mant", "3", "--exp", "12"), "--exp must be in 2..11"),
    (("--mant", "3", "--algorithm", "bogus"), "--algorithm must be one of"),
    (("--mant", "3", "--inputs", "float128"), "--inputs must be"),
    (("--mant", "3", "--jobs", "0"), "--jobs must be"),
    (("--mant", "3", "--algorithm", "no/such/file.py:f"), "does not exist"),
])
def test_cli_bad_input_is_a_one_line_error_with_exit_2(args, needle):
    """Bad input exits 2 with a message naming the parameter, never a traceback."""
    r = _cli(*args)
    assert r.exit_code == 2, r.output
    assert needle in r.output
    assert "Traceback" not in r.output


def test_cli_table_lists_one_line_per_format():
    """--table prints one line per (E, M) with its verdict."""
    r = _cli("--mant", "2..3", "--exp", "5", "--algorithm", "robust", "--table", "--crosscheck", "0")
    assert r.exit_code == 0, r.output
    lines = [x for x in r.output.splitlines() if x.startswith("robust")]
    assert len(lines) == 2 and all("proved" in x for x in lines)


def test_plugin_algorithm_is_proved_from_a_file(tmp_path):
    """A user's per-axis variant in a file (file.py:function) is proved like a built-in."""
    src = tmp_path / "mine.py"
    src.write_text(
        "from raabb.algorithms.interval import interval_axis\n"
        "def my_axis(ar, axis):\n"
        "    '''The robust variant, re-exported by a user.'''\n"
        "    return interval_axis(ar, axis, variant='robust')\n")
    r = _cli("--mant", "3", "--exp", "5", "--algorithm", f"{src}:my_axis", "--json",
             "--crosscheck", "0")
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["verdict"] == "proved"


# --- a second solver ----------------------------------------------------------------------------
def test_bitwuzla_agrees_on_the_bit_precise_cross_checks():
    """With --solver bitwuzla every cross-check z3 answered is asked again; they agree."""
    v = _prove("robust", Format(5, 3), crosscheck=20.0, use_cache=False,
               second_solver="bitwuzla", second_timeout=20.0)
    assert v.verdict == "proved"
    asked = [lm for lm in v.lemmas if lm.second]
    assert asked and all(lm.kind == "bit-precise" for lm in asked)
    assert all(lm.second in (lm.status, "unknown") for lm in asked)


def test_a_solver_disagreement_is_an_error_with_the_queries_saved(monkeypatch, tmp_path):
    """If the second solver contradicts z3 the prover raises SolverError, saving both
    queries, and reports no verdict."""
    from proofs import second
    from raabb.errors import SolverError

    def contrary(name, assertions, timeout, *, kind):
        return "violated", "(check-sat)\n"

    monkeypatch.setattr(second, "opinion", contrary)
    with pytest.raises(SolverError) as e:
        _prove("robust", Format(5, 3), use_cache=False, second_solver="cvc5",
               export_smt2=str(tmp_path / "q"))
    assert e.value.saved and all(p.endswith(".smt2") for p in e.value.saved)
    assert (tmp_path / "q").exists()


def test_an_unknown_second_solver_is_a_bad_parameter():
    """--solver must name a supported solver."""
    with pytest.raises(InvalidParameter, match="--solver"):
        _prove("robust", Format(5, 3), second_solver="yices")


def test_a_cross_check_model_that_fails_replay_is_an_error(monkeypatch, tmp_path):
    """A bit-precise sat whose model the gmpy2 replay does not confirm is a solver bug:
    SolverError with the query saved, never a witness or a verdict. The cross-check is
    solved on its own (in a whole proof of a design whose lemmas fail first, it is
    abandoned as not needed before its model arrives), then handed to the check every
    query result of a proof goes through."""
    import time as _time

    from proofs import prover
    from raabb.errors import SolverError

    monkeypatch.setattr(prover, "_cross_replays", lambda task, goal, w: False)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    task = dict(alg=algorithms.get("interval"), fmt=Format(8, 23), sem=PROPAGATE,
                inputs=FLOAT64, goal="nan-near", timeout=120.0)
    out = prover._solve_cross(task, _time.monotonic())
    assert out["status"] == "violated" and "fails replay" in out["detail"], out
    with pytest.raises(SolverError, match="fails replay") as e:
        prover._Proof._raise_on(None, out)
    assert e.value.saved and all(pathlib.Path(p).is_file() for p in e.value.saved)


def test_genuine_cross_check_models_replay_through_gmpy2():
    """The real replay accepts the models z3 gives where the special value is reachable:
    interval under propagate, X[nan-near] (0 * inf on an alive axis). The query is solved
    on its own with a generous time box (inside a whole proof its 5 s box once ran out on
    a loaded machine, which made this test fail for a reason it is not about)."""
    import time as _time

    from proofs import prover

    task = dict(alg=algorithms.get("interval"), fmt=Format(8, 23), sem=PROPAGATE,
                inputs=FLOAT64, goal="nan-near", timeout=120.0)
    out = prover._solve_cross(task, _time.monotonic())
    assert out["status"] == "violated", out
    assert "bad_model" not in out
    assert prover._cross_replays(task, "nan-near", out["witness"])


def test_an_input_format_z3_mishandles_skips_only_the_cross_checks():
    """--inputs E3M20 (subnormals z3 bit-blasts wrongly): the lemmas still decide, and the
    skipped corroboration is named in the verdict rather than run on a wrong encoding."""
    v = _prove("robust", Format(3, 3), inputs=Format(3, 20), crosscheck=1.0, use_cache=False)
    assert v.verdict == "proved"
    skipped = [lm for lm in v.lemmas if lm.kind == "bit-precise"]
    assert len(skipped) == 1 and skipped[0].detail.startswith("skipped") and "E3M20" in skipped[0].detail


def test_editing_a_plugin_that_exports_an_algorithm_invalidates_the_cache(tmp_path):
    """Review finding: a plug-in exporting an Algorithm object was cached under its name
    alone, so an edit that broke it still came back proved from the cache."""
    plugin = tmp_path / "mine.py"
    text = ("import functools\nfrom raabb.arith import Algorithm\n"
            "from raabb.algorithms.interval import interval_axis\n"
            "mine = Algorithm(name='mine', axis=functools.partial(interval_axis, "
            "variant='{v}'))\n")
    plugin.write_text(text.format(v="robust"))
    first = _prove(algorithms.get(f"{plugin}:mine"), Format(5, 3))
    assert first.verdict == "proved" and not first.cached
    assert _prove(algorithms.get(f"{plugin}:mine"), Format(5, 3)).cached
    plugin.write_text(text.format(v="printed"))
    _assert_replayed(_prove(algorithms.get(f"{plugin}:mine"), Format(5, 3)))


def test_algorithms_built_in_python_are_keyed_by_their_code():
    """Two Algorithm objects with one name but different functions never share an entry;
    one whose code cannot be read is never cached."""
    from proofs.prover import algorithm_key
    from raabb.algorithms.interval import interval_axis
    from raabb.algorithms.naive import naive_axis
    from raabb.arith import Algorithm

    a, b = Algorithm(name="x", axis=interval_axis), Algorithm(name="x", axis=naive_axis)
    assert algorithm_key(a) and algorithm_key(b) and algorithm_key(a) != algorithm_key(b)
    import functools
    r, pr = (Algorithm(name="x", axis=functools.partial(interval_axis, variant=v))
             for v in ("robust", "printed"))
    assert algorithm_key(r) != algorithm_key(pr)
    made = Algorithm(name="x", axis=eval("lambda ar, a: a"))      # no source to read
    assert algorithm_key(made) is None


INF_ONLY_BUG = '''
from raabb.algorithms.interval import interval_axis
from raabb.arith import Round, Slab


def axis(ar, a):
    s = interval_axis(ar, a, variant="robust")
    inf = ar.is_inf(ar.convert(a.inv_dir, rnd=Round.DOWN))
    return Slab(t_near=s.t_near, t_far=s.t_far, miss=ar.or_(s.miss, ar.and_(a.parallel, inf)))
'''


def test_a_parallel_axis_with_infinite_inverse_direction_is_in_the_theorem(tmp_path):
    """Review finding: vectors accept 1/(+-0) = +-inf on a parallel axis, so the theorem
    must cover it. A variant that misses exactly then (at E11M52 no finite binary64
    converts to inf) is refuted with a replayed counterexample whose inv_dir is infinite."""
    plugin = tmp_path / "infbug.py"
    plugin.write_text(INF_ONLY_BUG)
    v = _prove(algorithms.get(f"{plugin}:axis"), Format(11, 52))
    _assert_replayed(v)
    vec = v.counterexample.vectors
    assert np.isinf(vec.inv_dir[vec.parallel]).any()
    assert _prove("robust", Format(11, 52), use_cache=False).verdict == "proved"


def test_the_second_solver_is_asked_about_the_combine_lemma_too():
    """Review finding: C was never sent to --solver; now every abstract query is."""
    v = _prove("robust", Format(5, 3), use_cache=False, second_solver="cvc5", second_timeout=20.0)
    assert v.verdict == "proved"
    c = [lm for lm in v.lemmas if lm.lemma.startswith("C[")]
    assert c and all(lm.second in (lm.status, "unknown") for lm in c)
    assert any(lm.second == lm.status for lm in c)
