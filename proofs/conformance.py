"""Before a verdict: the algorithm the engines run is the composition the proof covers.

The prover proves lemmas about the pieces of an :class:`~raabb.arith.Algorithm`: its axis
function, each axis on its own (a fresh backend per lemma), and its combine step on three
slabs. The engines (the gmpy2 model, the numpy estimator, ``check``, ``sweep``,
``vectors``) run ``Algorithm.intersects``: the three axes one after another on one backend
object, then the combine step. The two are the same object only if the pieces are pure:
no state carried from call to call, no dependence on which backend or which backend
object runs them. Python cannot forbid state, so this module tests for it on real input
vectors (at least 10^4, the ``hard`` workload among them) before any verdict:

1. **as run vs as proved**: the decisions of ``intersects`` against those of the axis
   function run on a fresh backend per axis and the combine step on another;
2. **repetition**: every axis function evaluated again on one backend object, in reverse
   and in forward order (calls 4 to 9 of that object), and the combine step twice, must
   give the same bits as the first fresh evaluation;
3. **engines agree**: the gmpy2 model's decisions on a sample equal the estimator's.

A difference in any is :class:`DefinitionMismatch` naming what differed and the first
vector: a clear error, never a verdict. A whole-test function is checked the same way
(items 2 and 3; item 1 is the identity for it).

What this cannot show (proofs/no_false_miss.md states it as an assumption): state that
changes nothing on these vectors, or only after many more calls.
"""

from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np

from raabb.arith import Algorithm, axes, ray_box
from raabb.errors import PluginError
from raabb.formats import Format, Semantics

#: vectors per workload (three workloads: >= 10^4 in all)
PER_WORKLOAD = 3584
#: vectors replayed through the gmpy2 model as well
SCALAR_SAMPLE = 96


class DefinitionMismatch(PluginError):
    """The algorithm as the engines run it is not what the proof would cover."""


@dataclasses.dataclass
class ConformanceReport:
    vectors: int
    scalar_vectors: int
    seconds: float
    checks: tuple[str, ...]

    def as_dict(self) -> dict:
        return {"vectors": self.vectors, "scalar_vectors": self.scalar_vectors,
                "seconds": round(self.seconds, 4), "checks": list(self.checks),
                "result": "agree"}


def conformance_vectors(inputs: Format, seed: int = 0):
    """The vectors of the check: uniform, raabb and hard, valid inputs of ``inputs``.

    They depend on (inputs, seed) alone, so a process that proves many formats (a
    campaign worker, the service, ``raabb widen``, a benchmark) builds them once: measured
    0.2-0.5 s of each proof's 0.3-1.0 s check. The arrays are read-only, so no caller can
    change what the next proof checks.
    """
    return _conformance_vectors(inputs, seed)


@functools.lru_cache(maxsize=4)
def _conformance_vectors(inputs: Format, seed: int):
    from proofs.search import round_into, valid_inputs
    from raabb import vectors as vec_mod

    parts = [vec_mod.generate(w, PER_WORKLOAD, seed) for w in ("uniform", "raabb", "hard")]
    v = round_into(vec_mod.Vectors.concat(parts), inputs)
    v = v[valid_inputs(v, inputs)]
    for f in vec_mod.FIELDS:
        getattr(v, f).setflags(write=False)
    return v


def _cols(a: np.ndarray) -> tuple:
    return tuple(np.ascontiguousarray(a.T))


def _wrap(ar, v):
    return ray_box(ar, _cols(v.origin), _cols(v.inv_dir), _cols(v.box_min), _cols(v.box_max),
                   _cols(v.parallel))


def _bits(x, n: int) -> np.ndarray:
    """A value's lanes as comparable integers (every NaN alike: payloads are not modelled)."""
    a = np.broadcast_to(np.asarray(x.a, dtype=np.float64), (n,))
    out = a.view(np.int64).copy()
    out[np.isnan(a)] = 0x7FF8000000000000
    return out


def _bools(x, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(x.a, dtype=bool), (n,))


def _first(diff: np.ndarray) -> int:
    return int(np.flatnonzero(diff)[0])


def _vector_text(v, i: int) -> str:
    r = v.row_hex(i)
    return (f"origin {r['origin']}, inv_dir {r['inv_dir']}, box_min {r['box_min']}, "
            f"box_max {r['box_max']}, parallel {r['parallel']}")


def check_conformance(alg: Algorithm, fmt: Format, sem: Semantics, inputs: Format, *,
                      seed: int = 0) -> ConformanceReport:
    """Raise :class:`DefinitionMismatch` unless ``alg`` as the engines run it equals the
    composition the proof covers on the conformance vectors (module docstring)."""
    from raabb.backends.numpy import NumpyArith
    from raabb.run import decide_scalar

    t0 = time.monotonic()
    v = conformance_vectors(inputs, seed)
    n = len(v)

    def fresh():
        return NumpyArith(fmt, sem, inputs)

    def fail(what: str, diff: np.ndarray) -> None:
        i = _first(diff)
        raise DefinitionMismatch(
            f"{alg.name}: {what} on {int(np.count_nonzero(diff))} of {n} vectors (first: "
            f"{_vector_text(v, i)}). The algorithm the engines run is not the one the proof "
            "would cover: its functions keep state or depend on which backend runs them. No "
            "verdict; make the functions pure (every value through ar, nothing remembered "
            "between calls)")

    ar_run = fresh()
    ray, box = _wrap(ar_run, v)
    as_run = _bools(alg.intersects(ar_run, ray, box), n)
    checks = []
    if alg.decomposed:
        alone = []
        for k in range(3):
            ar_k = fresh()
            alone.append(alg.axis_slab(ar_k, axes(*_wrap(ar_k, v))[k]))
        proved = _bools(alg.combined(fresh(), alone), n)
        if (as_run != proved).any():
            fail("the decision of intersects() differs from the combine step applied to each "
                 "axis evaluated on its own backend", as_run != proved)
        checks.append("intersects = combine(axis on a fresh backend, for each axis)")
        ar_rep = fresh()
        axes_rep = axes(*_wrap(ar_rep, v))
        for call, k in enumerate((2, 1, 0, 0, 1, 2, 2, 1, 0)):
            s = alg.axis_slab(ar_rep, axes_rep[k])
            for field in ("t_near", "t_far"):
                diff = _bits(getattr(s, field), n) != _bits(getattr(alone[k], field), n)
                if diff.any():
                    fail(f"call {call + 1} of the axis function on one backend (axis "
                         f"{'xyz'[k]}) gives another {field} than its first call", diff)
            diff = _bools(s.miss, n) != _bools(alone[k].miss, n)
            if diff.any():
                fail(f"call {call + 1} of the axis function on one backend (axis "
                     f"{'xyz'[k]}) gives another miss flag than its first call", diff)
        ar_c = fresh()
        for _ in range(2):
            diff = _bools(alg.combined(ar_c, alone), n) != proved
            if diff.any():
                fail("a repeated combine step on one backend decides otherwise", diff)
        checks.append("axis function and combine step repeat bit for bit (9 calls, 2 orders)")
    else:
        ar_rep = fresh()
        ray_r, box_r = _wrap(ar_rep, v)
        for call in range(2, 4):
            diff = _bools(alg.intersects(ar_rep, ray_r, box_r), n) != as_run
            if diff.any():
                fail(f"call {call} of the whole-test function on one backend decides otherwise",
                     diff)
        checks.append("whole-test function repeats bit for bit (3 calls)")
    # the gmpy2 model must agree too: a sample spread over the three workloads
    idx = np.linspace(0, n - 1, min(SCALAR_SAMPLE, n)).astype(int)
    scalar = np.array([decide_scalar(alg, fmt, v, int(i), sem, inputs=inputs)[0] for i in idx])
    diff = np.zeros(n, bool)
    diff[idx] = scalar != as_run[idx]
    if diff.any():
        fail("the gmpy2 model and the numpy estimator decide differently", diff)
    checks.append(f"gmpy2 model = numpy estimator on {len(idx)} vectors")
    return ConformanceReport(n, len(idx), time.monotonic() - t0, tuple(checks))
