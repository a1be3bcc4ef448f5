"""The operation counter: interprets an algorithm once and counts its primitives by kind.

It answers "how many FP operators does one test take" from the same definition every
other backend runs, as written: every candidate the muxes choose between is counted (the
RTL computes them all), and nothing is folded (``max(-inf, t)`` is still a comparator and
a mux). Sugar is counted through the basis it expands to.

>>> from raabb import algorithms
>>> from raabb.formats import Format
>>> c = count_ops(algorithms.get("interval"), Format(11, 23))
>>> c["convert"], c["add_sub"], c["mul"]
(18, 6, 18)
"""

from __future__ import annotations

import collections
from typing import Any

from raabb.arith import Algorithm, Arith, Round, StrictValue, ray_box
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

#: the kinds counted, in report order
KINDS = ("convert", "add_sub", "mul", "compare", "select", "special", "neg", "bool")

#: basis method -> kind
_KIND = {"convert": "convert", "sub": "add_sub", "mul": "mul", "neg": "neg",
         "lt": "compare", "le": "compare", "select": "select",
         "is_nan": "special", "is_inf": "special", "is_zero": "special", "sign_bit": "special",
         "and_": "bool", "or_": "bool", "not_": "bool"}


class CVal(StrictValue):
    """A placeholder value: the counter never computes."""

    __slots__ = ()


class CBool(StrictValue):
    __slots__ = ()


class CountArith(Arith):
    """Counts each primitive the algorithm performs; ``counts`` is a Counter by kind."""

    EXACT = False
    VECTORISED = False
    SYMBOLIC = False
    NAME = "count"
    VALUE = (CVal,)
    BOOL = (CBool,)

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64) -> None:
        super().__init__(fmt, sem, inputs)
        self.counts: collections.Counter[str] = collections.Counter()
        #: how many converters take the reciprocal of an input (counted under "convert")
        self.recips = 0

    def _op(self, name: str, out: Any) -> Any:
        self.counts[_KIND[name]] += 1
        return out

    def input(self, x: Any) -> CVal:
        return CVal()

    def flag(self, p: Any) -> CBool:
        return CBool()

    def convert(self, x: Any, *, rnd: Round) -> CVal:
        return self._op("convert", CVal())

    def convert_recip(self, x: Any, *, rnd: Round) -> CVal:
        # the reciprocal itself is a per-ray precomputation, outside the box unit (as
        # inv_dir is for every design); the unit converts it: one converter
        self.recips += 1
        return self._op("convert", CVal())

    def sub(self, a: Any, b: Any, *, rnd: Round) -> CVal:
        return self._op("sub", CVal())

    def mul(self, a: Any, b: Any, *, rnd: Round) -> CVal:
        return self._op("mul", CVal())

    def neg(self, a: Any) -> CVal:
        return self._op("neg", CVal())

    def lt(self, a: Any, b: Any) -> CBool:
        return self._op("lt", CBool())

    def le(self, a: Any, b: Any) -> CBool:
        return self._op("le", CBool())

    def select(self, c: Any, a: Any, b: Any) -> Any:
        if not isinstance(c, CBool):
            raise TypeError("select's condition must be a boolean of this backend")
        return self._op("select", a)

    def is_nan(self, a: Any) -> CBool:
        return self._op("is_nan", CBool())

    def is_inf(self, a: Any) -> CBool:
        return self._op("is_inf", CBool())

    def is_zero(self, a: Any) -> CBool:
        return self._op("is_zero", CBool())

    def sign_bit(self, a: Any) -> CBool:
        return self._op("sign_bit", CBool())

    def and_(self, p: Any, q: Any) -> CBool:
        return self._op("and_", CBool())

    def or_(self, p: Any, q: Any) -> CBool:
        return self._op("or_", CBool())

    def not_(self, p: Any) -> CBool:
        return self._op("not_", CBool())

    def const(self, value: float) -> CVal:
        return CVal()   # a wired constant: no operator

    def const_bool(self, value: bool) -> CBool:
        return CBool()


def uses_direction(alg: Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS) -> bool:
    """Whether ``alg`` needs the ray direction (``convert_recip``), which the RTL ports and
    vector files do not carry (they hold origin, box and inv_dir)."""
    ar = CountArith(fmt, sem)
    ray, box = ray_box(ar, (0.0,) * 3, (1.0,) * 3, (0.0,) * 3, (1.0,) * 3, (False,) * 3)
    alg.intersects(ar, ray, box)
    return ar.recips > 0


def refuse_direction(alg: Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                     *, what: str) -> None:
    """Raise InvalidParameter(--algorithm) if ``alg`` needs the ray direction: ``what``
    (RTL, vector files) has no port for it."""
    if uses_direction(alg, fmt, sem):
        from raabb.errors import InvalidParameter
        raise InvalidParameter(
            "--algorithm", f"a design whose inputs {what} carry (origin, box, inv_dir); "
            "this one also needs the ray direction 1/inv_dir (convert_recip), which has no "
            "port yet", alg.name)


def count_ops(alg: Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS) -> dict[str, int]:
    """Primitive operations per (ray, box) test of ``alg``, by kind (every kind present)."""
    ar = CountArith(fmt, sem)
    ray, box = ray_box(ar, (0.0,) * 3, (1.0,) * 3, (0.0,) * 3, (1.0,) * 3, (False,) * 3)
    alg.intersects(ar, ray, box)
    return {k: int(ar.counts[k]) for k in KINDS}
