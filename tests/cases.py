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
