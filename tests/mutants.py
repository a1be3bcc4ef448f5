"""Seeded mutants of an algorithm, made at the arithmetic interface.

A mutant wraps the backend the algorithm receives in a :class:`Mutator` that changes one
operation -- the k-th call of one kind -- and passes everything else through. Because the
mutation lives in the interface, not in a copy of the algorithm, every backend (gmpy2,
numpy, z3 FP, the abstract one) sees the same mutant.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from raabb.arith import Algorithm, Arith, AxisInput, Round


class Mutator(Arith):
    """Delegates the basis to ``inner``; mutates call number ``index`` of ``kind``.

    kinds: ``flip-<op>`` (convert/sub/mul: the rounding direction flipped), ``swap-<op>``
    (sub/mul: operands swapped), ``drop-select`` (the select returns its else branch),
    ``strict-le`` (``le`` becomes ``lt``).
    """

    def __init__(self, inner: Arith, kind: str, index: int) -> None:
        super().__init__(inner.fmt, inner.sem, inner.inputs)
        self.inner, self.kind, self.index = inner, kind, index
        self.counts: dict[str, int] = {}

    def _hit(self, op: str) -> bool:
        n = self.counts.get(op, 0)
        self.counts[op] = n + 1
        return n == self.index

    def _rounded(self, op: str, args: tuple, rnd: Round) -> Any:
        fn = getattr(self.inner, op)
        if self.kind == f"flip-{op}" and self._hit(op):
            rnd = rnd.flipped()
        elif self.kind == f"swap-{op}" and self._hit(op):
            args = args[::-1]
        return fn(*args, rnd=rnd)

    def convert(self, x, *, rnd):
        return self._rounded("convert", (x,), rnd)

    def sub(self, a, b, *, rnd):
        return self._rounded("sub", (a, b), rnd)

    def mul(self, a, b, *, rnd):
        return self._rounded("mul", (a, b), rnd)

    def le(self, a, b):
        if self.kind == "strict-le" and self._hit("le"):
            return self.inner.lt(a, b)
        return self.inner.le(a, b)

    def select(self, c, a, b):
        if self.kind == "drop-select" and self._hit("select"):
            return b
        return self.inner.select(c, a, b)

    def neg(self, a):
        return self.inner.neg(a)

    def lt(self, a, b):
        return self.inner.lt(a, b)

    def is_nan(self, a):
        return self.inner.is_nan(a)

    def is_inf(self, a):
        return self.inner.is_inf(a)

    def is_zero(self, a):
        return self.inner.is_zero(a)

    def sign_bit(self, a):
        return self.inner.sign_bit(a)

    def and_(self, p, q):
        return self.inner.and_(p, q)

    def or_(self, p, q):
        return self.inner.or_(p, q)

    def not_(self, p):
        return self.inner.not_(p)

    def const(self, value):
        return self.inner.const(value)

    def const_bool(self, value):
        return self.inner.const_bool(value)

    def input(self, x):
        return self.inner.input(x)

    def flag(self, p):
        return self.inner.flag(p)

    def __getattr__(self, name: str) -> Any:  # backend extras (to_numpy, constraints, ...)
        return getattr(self.inner, name)


def mutant(alg: Algorithm, kind: str, index: int, *, where: str = "axis") -> Algorithm:
    """``alg`` with one operation of its axis function (or its combine step) mutated."""
    name = f"{alg.name}~{kind}#{index}@{where}"
    if where == "axis":
        def axis(ar: Arith, a: AxisInput):
            return alg.axis(Mutator(ar, kind, index), a)
        return dataclasses.replace(alg, name=name, axis=axis, source_key=alg.source_key + name)

    def combine(ar: Arith, slabs):
        return alg.combine(Mutator(ar, kind, index), slabs)
    return dataclasses.replace(alg, name=name, combine=combine, source_key=alg.source_key + name)
