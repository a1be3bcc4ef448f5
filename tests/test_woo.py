"""woo (raabb/algorithms/woo.py) and the reciprocal converter it needs (convert_recip)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from click.testing import CliRunner

from raabb import algorithms
from raabb import vectors as vectors_mod
from raabb.arith import Round, ray_box
from raabb.backends import mpfr as mpfr_mod
from raabb.backends import numpy as numpy_mod
from raabb.backends.count import count_ops, uses_direction
from raabb.formats import Format, Semantics
from raabb.reference import exact_hits
from raabb.run import decide, decide_scalar
from tests import strategies as st

WOO = algorithms.get("woo")
FLOPOCO = Semantics(overflow="inf", convert="phase1", zero_sign="rne")


def _recip_inputs(rng: np.random.Generator) -> np.ndarray:
    """Log-uniform magnitudes over all of binary64 (both signs), with the edge values."""
    mags = 2.0 ** rng.uniform(-1074, 1023, 3000)
    signs = rng.choice([-1.0, 1.0], mags.size)
    edge = [0.0, -0.0, np.inf, -np.inf, 1.0, -1.0, 3.0, 2.0 ** -1022, 2.0 ** -1074,
            -(2.0 ** -1074), 2.0 ** -1024 * 3, np.finfo(np.float64).max, 2.0 ** 990,
            2.0 ** -990, np.nextafter(2.0 ** 990, np.inf), np.nextafter(2.0 ** -990, 0.0)]
    return np.concatenate([mags * signs, edge, rng.standard_normal(3000)])


@pytest.mark.parametrize("rnd", list(Round), ids=lambda r: r.value)
def test_numpy_reciprocal_is_bit_exact_with_gmpy2(rnd):
    """The estimator's 1/x (Dekker residual, gmpy2 outside the safe range) has the bits of
    the model's one MPFR division in binary64, in every direction."""
    x = _recip_inputs(np.random.default_rng(91))
    got = numpy_mod.recip_input(x, rnd)
    want = np.array([mpfr_mod.recip_input(float(v), rnd) for v in x])
    bad = np.flatnonzero(got.view(np.int64) != want.view(np.int64))
    assert bad.size == 0, f"x = {x[bad[:3]].tolist()}: {got[bad[:3]]} != {want[bad[:3]]}"


def test_reciprocal_is_directed():
    """RTN(1/x) <= 1/x <= RTP(1/x) exactly, one binary64 ulp apart at most."""
    x = np.random.default_rng(5).standard_normal(500) * 10.0 ** 3
    lo = numpy_mod.recip_input(x, Round.DOWN)
    hi = numpy_mod.recip_input(x, Round.UP)
    for a, b, v in zip(lo, hi, x):
        assert Fraction(a) <= 1 / Fraction(v) <= Fraction(b)
        assert b == a or np.nextafter(a, np.inf) == b


def test_z3_fp_backend_decides_as_the_model():
    """woo on the z3 floating-point backend (its reciprocal is fp.div in the input sort)
    decides as the gmpy2 model on a handful of concrete vectors."""
    import z3

    from raabb.backends.z3 import Z3FPArith

    fmt = Format(5, 3)
    v = vectors_mod.Vectors.concat([vectors_mod.generate("hard", 6, seed=2),
                                    vectors_mod.generate("uniform", 6, seed=2)])
    for i in range(len(v)):
        ar = Z3FPArith(fmt)
        r = v.row(i)
        ray, box = ray_box(ar, r["origin"], r["inv_dir"], r["box_min"], r["box_max"],
                           r["parallel"])
        got = z3.is_true(z3.simplify(WOO.intersects(ar, ray, box).b))
        assert got == decide_scalar(WOO, fmt, v, i)[0], v.row_hex(i)


def test_the_abstract_backend_builds_the_whole_theorem():
    """The prover's W query (z3 reals) interprets woo, convert_recip included."""
    from proofs.statements import whole_query

    q = whole_query(WOO, Format(8, 4), Semantics())
    assert q.name == "W" and len(q.premises) > 0


def test_prove_refuses_woo_under_the_phase1_converter():
    """No sound fact covers phase 1 on binary64's 1/x: prove says so (exit 2, naming
    --convert), from its proof processes too (the error must survive pickling)."""
    import pickle

    from cli.main import main
    from raabb.errors import InvalidParameter

    e = pickle.loads(pickle.dumps(InvalidParameter("--convert", "ieee", "phase1", "why")))
    assert (e.parameter, e.allowed, e.value, str(e)) == (
        "--convert", "ieee", "phase1", "--convert must be ieee; got 'phase1' (why)")
    r = CliRunner().invoke(main, ["prove", "--algorithm", "woo", "--mant", "3", "--exp", "5",
                                 "--datapath", "flopoco", "--timeout", "20", "--no-cache"])
    assert r.exit_code == 2, r.output
    assert "--convert must be ieee" in r.output and "Traceback" not in r.output


def test_counts_and_direction():
    """Per test: 24 converters (6 an axis: origin, box, inv_dir and the direction, each
    UP and LOW), 12 adders, 12 multipliers; woo needs the direction, interval does not."""
    c = count_ops(WOO, Format(8, 7))
    assert (c["convert"], c["add_sub"], c["mul"]) == (24, 12, 12)
    assert uses_direction(WOO, Format(8, 7))
    assert not uses_direction(algorithms.get("interval"), Format(8, 7))


@pytest.mark.parametrize("fmt,sem", [
    (Format(8, 1), Semantics()), (Format(8, 4, "ftz"), Semantics()),
    (Format(5, 3), Semantics(nan_minmax="propagate", zero_times_inf="zero")),
    (Format(3, 1), Semantics(nan_minmax="ternary")), (Format(5, 3, "flopoco"), FLOPOCO),
    (Format(8, 7, "ftz"), Semantics(ftz_convert="directed", ftz_ops="directed")),
], ids=lambda c: c.name if isinstance(c, Format) else "-".join(c.as_dict().values()))
def test_no_false_miss_on_a_seeded_mix(fmt, sem):
    """No exact hit is missed on hard, adversarial and uniform vectors, whatever the
    datapath semantics (the stress mix that found the phase-1 converter hazard)."""
    rng = np.random.default_rng(11)
    v = vectors_mod.Vectors.concat([vectors_mod.generate("hard", 3000, seed=5),
                                    st.adversarial_vectors(fmt, rng, 3000),
                                    st.uniform_vectors(rng, 1000)])
    ex = exact_hits(v)
    hit = decide(WOO, fmt, v, sem)
    bad = np.flatnonzero(ex & ~hit)
    assert bad.size == 0, v.row_hex(int(bad[0]))
    assert (hit & ~ex).any() and (~hit).any()       # it decides: not a constant HIT


@pytest.mark.parametrize("cmd", [
    ["rtl", "emit", "--algorithm", "woo", "--mant", "4", "--exp", "8"],
    ["vectors", "--algorithm", "woo", "--mant", "4", "--exp", "8"]], ids=["rtl", "vectors"])
def test_rtl_and_vectors_refuse_a_design_needing_the_direction(cmd, tmp_path):
    """The RTL ports and vector files carry no direction: exit 2 naming --algorithm, and
    nothing is written."""
    from cli.main import main

    out = tmp_path / "out"
    r = CliRunner().invoke(main, [*cmd, "--out", str(out)], catch_exceptions=False)
    assert r.exit_code == 2
    assert "--algorithm" in r.output and "direction" in r.output and "'woo'" in r.output
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("workload", ["uniform", "raabb", "hard"])
@pytest.mark.parametrize("fmt", [Format(8, 1), Format(8, 4), Format(8, 10), Format(8, 23),
                                 Format(11, 10)], ids=lambda f: f.name)
def test_no_false_miss_on_1e5_vectors(fmt, workload):
    """10^5 vectors of each workload: woo never misses an exact hit (the README's numbers)."""
    v = vectors_mod.generate(workload, 100_000, seed=1)
    ex = exact_hits(v)
    assert not (ex & ~decide(WOO, fmt, v)).any()


def test_narrow_inputs_model_and_estimator_agree():
    """With the theorem's narrow inputs (E5M4 values, as bench_designs proves over) the
    reciprocal is still binary64's, and the estimator decides as the model."""
    fmt, inputs = Format(8, 4), Format(5, 4)
    v = vectors_mod.generate("hard", 400, seed=3)
    from raabb.backends.numpy import NumpyArith
    with np.errstate(over="ignore", under="ignore"):
        r = lambda a: np.array([inputs.round(x) if np.isfinite(x) else x   # noqa: E731
                                for x in a.ravel()], dtype=np.float64).reshape(a.shape)
        v = vectors_mod.Vectors(r(v.origin), r(v.inv_dir), r(v.box_min), r(v.box_max),
                                v.parallel)
    assert NumpyArith(fmt, inputs=inputs).inputs == inputs
    got = decide(WOO, fmt, v, inputs=inputs)
    want = [decide_scalar(WOO, fmt, v, i, inputs=inputs)[0] for i in range(len(v))]
    assert np.array_equal(got, want)
