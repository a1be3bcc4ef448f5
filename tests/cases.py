"""Named literal cases: (vector, format, semantics, algorithm) -> the expected decision.

One shared corpus: every case runs on every concrete backend (``tests/test_cases.py``),
and its exact answer is checked against the reference. Append real bugs and
counterexamples here as literal regression cases, each with a one-line ``why``.
Floats are written as ``float.fromhex`` strings or exact decimals, so a case is
bit-exact.
"""

from __future__ import annotations

import dataclasses

from raabb.formats import DEFAULT_SEMANTICS, Format, Semantics
from raabb.vectors import Vectors


@dataclasses.dataclass(frozen=True)
class Case:
    """A literal test case.

    Attributes:
        name: a unique descriptive name (``naive-m1-corner-graze-rne-shrinks-box``).
        vector: the five fields, each three values (floats or hex strings; flags bool).
        fmt: the format. sem: the semantics. algorithm: a registry name.
        expected_hit: the algorithm's decision at ``fmt`` under ``sem``.
        why: one sentence on what the case shows.
        exact_hit: the exact reference's answer (None: not stated).
    """

    name: str
    vector: dict
    fmt: Format
    sem: Semantics
    algorithm: str
    expected_hit: bool
    why: str
    exact_hit: bool | None = None

    def vectors(self) -> Vectors:
        def num(x):
            return float.fromhex(x) if isinstance(x, str) else float(x)

        row = {f: ([bool(p) for p in v] if f == "parallel" else [num(x) for x in v])
               for f, v in self.vector.items()}
        return Vectors.from_rows([row])


def vec(origin, inv_dir, box_min, box_max, parallel=(False, False, False)) -> dict:
    return {"origin": list(origin), "inv_dir": list(inv_dir), "box_min": list(box_min),
            "box_max": list(box_max), "parallel": list(parallel)}


CASES: list[Case] = [
    Case(
        name="naive-m1-corner-graze-rne-shrinks-box",
        vector=vec((-8.0, 11.0, -3.0), (-0.125, -0.125, -4.0), (-24.0, -5.0, -8.0),
                   (1.0, -1.375, -3.5)),
        fmt=Format(11, 1), sem=DEFAULT_SEMANTICS, algorithm="naive", expected_hit=False,
        exact_hit=True,
        why="the ray touches the box at t = 2 where the x-slab ends and the z-slab begins; at "
            "M = 1 (p = 2) box_max.z = -3.5 rounds to nearest-even -4, so the z-slab starts at "
            "t = 4 > t_far,x = 2: a false miss (found by `raabb sweep --workload hard`, kind "
            "graze-corner-exact)"),
    Case(
        name="interval-m1-corner-graze-kept",
        vector=vec((-8.0, 11.0, -3.0), (-0.125, -0.125, -4.0), (-24.0, -5.0, -8.0),
                   (1.0, -1.375, -3.5)),
        fmt=Format(11, 1), sem=DEFAULT_SEMANTICS, algorithm="interval", expected_hit=True,
        exact_hit=True,
        why="the same grazing ray through the interval test: box_max.z rounds up (RTP) to -3, "
            "so the slabs still overlap"),
]

# --- prover counterexamples, kept as regression vectors (`raabb prove` found each one and
# replayed it; robust's changes in raabb/algorithms/interval.py remove them) -------------------
PROPAGATE = Semantics(nan_minmax="propagate")


def _pair(name, vector, fmt, sem, why_interval, why_robust, broken="interval"):
    return [
        Case(name=f"{name}-{broken}", vector=vector, fmt=fmt, sem=sem, algorithm=broken,
             expected_hit=False, exact_hit=True, why=why_interval),
        Case(name=f"{name}-robust", vector=vector, fmt=fmt, sem=sem, algorithm="robust",
             expected_hit=True, exact_hit=True, why=why_robust),
    ]


CASES += _pair(
    "nan-propagate-e8m23-reciprocal-overflows",
    vec(("0x1p+0", "0x0p+0", "0x0p+0"), ("-0x1.fffffffffffffp+1023", "0x1p+0", "0x1p+0"),
        ("0x1.8p-1", "-0x1p+0", "-0x1p+0"), ("0x1p+0", "0x1p+0", "0x1p+0"),
        (False, True, True)),
    Format(8, 23), PROPAGATE,
    "id = -DBL_MAX is below -Omega, so idLOW = -inf; the origin sits on the box maximum "
    "(x0LOW = x2UP), the strict split takes sub2 * idLOW = 0 * -inf = NaN as t_near, and "
    "NaN-propagating max units make t_min NaN: a false miss (raabb prove, E8M23, binary64 "
    "inputs)",
    "robust's non-strict split (x0LOW >= x2UP) multiplies by the finite idUP instead: no NaN")

CASES += _pair(
    "nan-propagate-e5m3-half-inputs",
    vec(("-0x1.ap-13", "0x0p+0", "0x0p+0"), ("0x1.fp+15", "0x1p+0", "0x1p+0"),
        ("-0x1.ap-13", "-0x1p+0", "-0x1p+0"), ("-0x1p-17", "0x1p+0", "0x1p+0"),
        (False, True, True)),
    Format(5, 3), PROPAGATE,
    "binary16 inputs: id = 63488 exceeds E5M3's Omega = 61440, so idUP = +inf; the origin is on "
    "the box minimum, sub1 = 0 and 0 * inf = NaN under NaN propagation: a false miss",
    "robust's non-strict split uses idLOW (finite) for the origin on the face")

CASES += _pair(
    "ftz-plain-e5m3-product-flushed",
    vec(("0x1.cad7a8963c788p+7", "-0x1.3b090a275d228p+5", "-0x1.a177ec0ef41f0p+4"),
        ("-0x1.56d2c1aa793d5p+11", "0x1.979914716ec87p-18", "0x1p+0"),
        ("0x1.cad7a8961742cp+7", "-0x1.3ef288971ac42p+5", "-0x1.b177ec0ef41f0p+4"),
        ("0x1.cad7a896332b1p+7", "-0x1.371f8bb79f80ep+5", "-0x1.9177ec0ef41f0p+4")),
    Format(5, 3, "ftz"), DEFAULT_SEMANTICS,
    "plain flush-to-zero: a tiny reciprocal's RTP bound and the tiny products flush to +0, "
    "below the exact values, so t_far falls under another axis's t_near: a false miss",
    "robust's directed flush turns a +0 from RTP into the least normal: RTP >= x again")

CASES += _pair(
    "printed-pseudocode-e8m7-origin-above",
    vec(("0x1p+0", "0x0p+0", "0x0p+0"), ("-0x1.fep+127", "0x1p+0", "0x1p+0"),
        ("0x1.5p-2", "0x0p+0", "-0x1p+0"), ("0x1.6p-2", "0x1.5p+127", "0x1p+0"),
        (False, False, True)),
    Format(8, 7), DEFAULT_SEMANTICS,
    "negative direction, origin above the box: the printed sub1 * idUP overestimates t_near "
    "(it is the far plane's parameter), so t_min > t_max: a false miss at every width",
    "the authors' sub2 * idUP (kept by robust) is a lower bound", broken="interval-as-printed")

CASES += [
    Case(name="naive-e8m7-reciprocal-underflows", algorithm="naive", expected_hit=False,
         exact_hit=True, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec(("0x1p+0", "0x0p+0", "0x0p+0"), ("0x1p-135", "0x1p+0", "0x1p+0"),
                    ("0x1p+1", "-0x1p+0", "-0x1p+0"), ("0x1.fep+127", "0x1p+0", "0x1p+0"),
                    (False, True, True)),
         why="inv_dir = 2^-135 rounds to nearest to a subnormal and the product (x2 - x0)*inv "
             "underflows to 0 at E8M7, so t_far = 0 fails t_far > 0: a false miss"),
    Case(name="naive-e8m7-grazing-ray", algorithm="naive", expected_hit=False, exact_hit=True,
         fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec(("-0x1.2b98523c31604p+8", "0x1.d93c60b80c570p+7", "0x1.ae24a19fa73c8p+7"),
                    ("0x1p+0", "0x1.5b868bd113bb3p+4", "0x1.23544dbf4441ap+5"),
                    ("-0x1.2c98523c31604p+8", "0x1.d91853271db44p+7", "0x1.ae3a229475df6p+7"),
                    ("-0x1.2a98523c31604p+8", "0x1.d9606e48faf9cp+7", "0x1.ae7aa572e1c81p+7"),
                    (True, False, False)),
         why="a ray that enters the z-slab where it leaves the y-slab (relative margin 2^-45): "
             "rounding to nearest moves the two parameters past each other (raabb prove's "
             "near-touching search)"),
    Case(name="interval-e8m7-grazing-ray-kept", algorithm="interval", expected_hit=True,
         exact_hit=True, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec(("-0x1.2b98523c31604p+8", "0x1.d93c60b80c570p+7", "0x1.ae24a19fa73c8p+7"),
                    ("0x1p+0", "0x1.5b868bd113bb3p+4", "0x1.23544dbf4441ap+5"),
                    ("-0x1.2c98523c31604p+8", "0x1.d91853271db44p+7", "0x1.ae3a229475df6p+7"),
                    ("-0x1.2a98523c31604p+8", "0x1.d9606e48faf9cp+7", "0x1.ae7aa572e1c81p+7"),
                    (True, False, False)),
         why="the same grazing ray through the interval test: directed rounding keeps the hit"),
]

# woo (Woo's candidate planes on intervals, raabb/algorithms/woo.py): its steps, and the
# FloPoCo converter hazard its phase-1 widening removes
_WOO_BOX = (("0x0p+0",) * 3, ("0x1p+0",) * 3)
CASES += [
    Case(name="woo-e8m7-enters-through-the-x-plane", algorithm="woo", expected_hit=True,
         exact_hit=True, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec((-1.0, 0.5, 0.5), (1.0, 4.0, 8.0), *_WOO_BOX),
         why="below the box on x, d = (1, 1/4, 1/8): maxT = 1 on the x plane, hit point "
             "(0, 0.75, 0.625) inside: HIT"),
    Case(name="woo-e8m7-moving-away-is-a-miss", algorithm="woo", expected_hit=False,
         exact_hit=False, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec((-1.0, 0.5, 0.5), (-1.0, 4.0, 8.0), *_WOO_BOX),
         why="below the box on x but d_x < 0: maxT = -1 < 0, Woo's first rejection"),
    Case(name="woo-e8m7-hit-point-outside-is-a-miss", algorithm="woo", expected_hit=False,
         exact_hit=False, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec((-1.0, 0.5, 0.5), (1.0, 1.0, 8.0), *_WOO_BOX),
         why="maxT = 1 on the x plane, but the hit point's y is 1.5 > 1: the coordinate check"),
    Case(name="woo-e8m7-flat-box-head-on", algorithm="woo", expected_hit=True,
         exact_hit=True, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec((-1.0, 0.5, 0.5), (1.0, 4.0, 8.0), ("0x0p+0",) * 3,
                    ("0x0p+0", "0x1p+0", "0x1p+0")),
         why="a flat box (x1 = x2 = 0) is closed: the hit point on its plane is kept"),
    Case(name="woo-e8m7-parallel-axis-outside", algorithm="woo", expected_hit=False,
         exact_hit=False, fmt=Format(8, 7), sem=DEFAULT_SEMANTICS,
         vector=vec((-1.0, 2.0, 0.5), (1.0, "inf", 8.0), *_WOO_BOX, (False, True, False)),
         why="a flagged axis with the origin surely outside its slab is a miss"),
    Case(name="woo-e5m3-flopoco-phase1-tiny-negative-inv-dir", algorithm="woo",
         expected_hit=True, exact_hit=True, fmt=Format(5, 3, "flopoco"),
         sem=Semantics(overflow="inf", convert="phase1", zero_sign="rne"),
         vector=vec(("0x1.a8p+5", "-0x1.bp+1", "-0x1.2p+2"), ("-0x1p-16", "0x1p+6", "0x1p+11"),
                    ("-0x1.48p+2", "-0x1.7p+3", "-0x1.08p+3"), ("0x1.9p+4", "0x1.48p+5", "0x0p+0")),
         why="the phase-1 converter gives +0 for the tiny negative inv_dir_x in both "
             "directions, so idLOW = +0 > id: taken as a bound, maxT_x's interval missed the "
             "exact value (a false miss found by the stress mix; fixed by widening every "
             "phase-1 zero on the unsafe side)"),
]
