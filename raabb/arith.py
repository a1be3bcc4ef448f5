"""The arithmetic interface every algorithm is written against, and its sugar.

An algorithm is a plain function of an :class:`Arith` and its inputs. It touches numbers
only through the interface, so each backend interprets the same definition: gmpy2 (the
exact scalar model), numpy (the vectorised estimator), z3 floating point (bit-precise
queries), z3 reals (the abstract lemmas of the prover) and an operation counter.

The **minimal basis** every backend implements:

========================  ==========================================================
``convert(x, rnd=)``      an input value (binary64, as the RTL takes it) to the format
``sub(a, b, rnd=)``       a - b, rounded in direction ``rnd``
``mul(a, b, rnd=)``       a * b, rounded in direction ``rnd``
``neg(a)``                sign flip (exact)
``lt(a, b)``, ``le``      IEEE comparisons: false when either operand is NaN; -0 == +0
``select(c, a, b)``       the mux: ``a`` where ``c`` else ``b`` (values or booleans)
``is_nan``, ``is_inf``,   special-value predicates; ``sign_bit`` is the sign bit, so it
``is_zero``, ``sign_bit`` tells -0 from +0 and holds for negative NaNs as the bits say
``and_``, ``or_``,        boolean connectives
``not_``
``const(v)``              a constant of the format (±0, ±inf, NaN or a representable value)
``const_bool(b)``         a boolean constant
========================  ==========================================================

One optional unit, for designs that need the ray's direction (``woo``):
``convert_recip(x, rnd=)`` is the reciprocal of an input, 1/x rounded to binary64 in
direction ``rnd`` (a per-ray precomputation, as the authors' 53-bit ``mpfr_div`` of
``Fast_Ray_Box_Intersection.c``) and then converted to the format in the same direction.
The gmpy2, numpy, z3 FP, z3 reals (abstract) and counting backends build it; the others
(bounds, RTL) raise :class:`~raabb.errors.InvalidParameter` naming the algorithm.

Sugar is defined once, here: ``gt``, ``ge``, ``eq``, ``add``, ``abs``, ``is_finite``,
``min``, ``max`` (whose NaN behaviour is the named hardware semantics
``Semantics.nan_minmax``), ``all_``, ``any_``. A backend may override sugar for speed only;
a test checks every override against the definition here.

Rounding is a keyword argument: ``ar.mul(a, b, rnd=Round.UP)``.

Backend values raise :class:`~raabb.errors.AlgorithmStyleError` in ``__bool__`` and have no
arithmetic operators, so an ``if`` on a value, or ``a - b`` in place of ``ar.sub``, fails on
every backend instead of silently doing something else on one of them.
"""

from __future__ import annotations

import abc
import dataclasses
import enum
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

from raabb.errors import AlgorithmStyleError, InvalidParameter
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics


class Round(enum.Enum):
    """A rounding direction (IEEE 754-2019 §4.3)."""

    NEAREST = "rne"  #: roundTiesToEven
    UP = "rtp"       #: roundTowardPositive
    DOWN = "rtn"     #: roundTowardNegative

    def flipped(self) -> "Round":
        """UP <-> DOWN (NEAREST stays): used by the mutation tests."""
        return {Round.UP: Round.DOWN, Round.DOWN: Round.UP}.get(self, self)


class StrictValue:
    """Mixin for backend values: no truth value, no arithmetic, no ordering.

    Python's ``if``, ``and``, ``min``, ``max``, ``<`` and ``-`` on a backend value are
    algorithm-style bugs: the branch-free definition must use ``ar.select`` and the
    rounded operations. This makes each of them an error in every backend.
    """

    __slots__ = ()

    def __bool__(self) -> bool:
        raise AlgorithmStyleError(
            "a backend value was used as a Python bool (an `if`, `and`, `or`, `not`, or "
            "Python's min/max on a value); write ar.select(...), ar.and_(...), ar.min(...)")

    def _no_op(self, *_: Any) -> Any:
        raise AlgorithmStyleError(
            "Python operators on backend values are not allowed; use ar.sub/ar.mul with rnd=, "
            "ar.lt/ar.le for comparisons")

    __add__ = __radd__ = __sub__ = __rsub__ = __mul__ = __rmul__ = _no_op
    __truediv__ = __rtruediv__ = __neg__ = __pos__ = __abs__ = _no_op
    __lt__ = __le__ = __gt__ = __ge__ = _no_op
    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other: object) -> bool:  # type: ignore[override]
        raise AlgorithmStyleError("== on backend values is not allowed; use ar.eq(a, b)")

    __ne__ = __eq__  # type: ignore[assignment]

    def __index__(self) -> int:
        raise AlgorithmStyleError("backend values cannot be used as Python numbers")

    __float__ = __int__ = __index__


class Arith(abc.ABC):
    """The arithmetic interface. See the module docstring for the basis and the sugar.

    Attributes:
        fmt: the format every rounded result lands in.
        sem: the hardware semantics (NaN policy of min/max, 0*inf, flush modes).
        EXACT: results are bit-exact for the format (gmpy2, numpy, z3 FP).
        VECTORISED: one call evaluates many vectors (numpy).
        SYMBOLIC: values are solver terms (z3 FP, z3 reals).
    """

    EXACT: ClassVar[bool] = False
    VECTORISED: ClassVar[bool] = False
    SYMBOLIC: ClassVar[bool] = False
    #: the backend's registry name
    NAME: ClassVar[str] = "?"
    #: the classes of the backend's values and booleans (checked on what algorithms return)
    VALUE: ClassVar[tuple[type, ...]] = ()
    BOOL: ClassVar[tuple[type, ...]] = ()

    fmt: Format
    sem: Semantics

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64) -> None:
        self.fmt = fmt
        self.sem = sem
        self.inputs = inputs

    # --- the minimal basis ------------------------------------------------------------
    @abc.abstractmethod
    def convert(self, x: Any, *, rnd: Round) -> Any:
        """Round an input value (binary64, or the input format) to the format."""

    @abc.abstractmethod
    def sub(self, a: Any, b: Any, *, rnd: Round) -> Any:
        """a - b rounded to the format in direction ``rnd`` (IEEE 754 §5.4.1, §6.3)."""

    @abc.abstractmethod
    def mul(self, a: Any, b: Any, *, rnd: Round) -> Any:
        """a * b rounded to the format in direction ``rnd``; 0*inf per ``sem.zero_times_inf``."""

    @abc.abstractmethod
    def neg(self, a: Any) -> Any:
        """-a, exact (flips the sign bit, also of zeros and NaN)."""

    @abc.abstractmethod
    def lt(self, a: Any, b: Any) -> Any:
        """a < b; false if either is NaN (IEEE 754 §5.11)."""

    @abc.abstractmethod
    def le(self, a: Any, b: Any) -> Any:
        """a <= b; false if either is NaN; -0 <= +0 and +0 <= -0."""

    @abc.abstractmethod
    def select(self, c: Any, a: Any, b: Any) -> Any:
        """The mux: ``a`` where ``c`` holds, else ``b``. Works on values and booleans."""

    @abc.abstractmethod
    def is_nan(self, a: Any) -> Any: ...

    @abc.abstractmethod
    def is_inf(self, a: Any) -> Any: ...

    @abc.abstractmethod
    def is_zero(self, a: Any) -> Any: ...

    @abc.abstractmethod
    def sign_bit(self, a: Any) -> Any:
        """The sign bit: true for -0, negative values and -inf."""

    @abc.abstractmethod
    def and_(self, p: Any, q: Any) -> Any: ...

    @abc.abstractmethod
    def or_(self, p: Any, q: Any) -> Any: ...

    @abc.abstractmethod
    def not_(self, p: Any) -> Any: ...

    def convert_recip(self, x: Any, *, rnd: Round) -> Any:
        """1/x of an input (the ray direction from ``inv_dir``): rounded to binary64 in
        direction ``rnd`` (whatever the input format), then converted to the format in
        ``rnd``. Directed roundings compose on nested grids, so for a format inside binary64
        this is the one rounding RTN/RTP_F(1/x) (the abstract backend's model of it).
        1/±0 = ±inf, 1/±inf = ±0.

        Optional: a backend without a reciprocal converter raises InvalidParameter."""
        raise InvalidParameter(
            "--algorithm", "a design the " + self.NAME + " backend can build (it has no "
            "reciprocal converter, convert_recip, which the ray-direction designs such as "
            "woo need)", "a design using convert_recip")

    @abc.abstractmethod
    def const(self, value: float) -> Any:
        """A format constant: ±0.0, ±inf, nan, or a value exactly representable in ``fmt``."""

    @abc.abstractmethod
    def const_bool(self, value: bool) -> Any: ...

    @abc.abstractmethod
    def input(self, x: Any) -> Any:
        """Wrap a raw input (a binary64 scalar, array or solver term) for ``convert``."""

    @abc.abstractmethod
    def flag(self, p: Any) -> Any:
        """Wrap a raw boolean input (a parallel flag) as a backend boolean."""

    def note(self, text: str) -> None:
        """A marker for traces (the gmpy2 model records it; other backends ignore it).
        Not arithmetic: it never affects a value."""

    # --- sugar, defined once -----------------------------------------------------------
    def gt(self, a: Any, b: Any) -> Any:
        return self.lt(b, a)

    def ge(self, a: Any, b: Any) -> Any:
        return self.le(b, a)

    def eq(self, a: Any, b: Any) -> Any:
        """a == b as IEEE compares: false with NaN, true for -0 == +0."""
        return self.and_(self.le(a, b), self.le(b, a))

    def add(self, a: Any, b: Any, *, rnd: Round) -> Any:
        """a + b = a - (-b): negation is exact, and IEEE's sign of an exact zero sum
        (-0 only for (-0) + (-0), or under RTN) equals that of the difference."""
        return self.sub(a, self.neg(b), rnd=rnd)

    def abs(self, a: Any) -> Any:
        return self.select(self.sign_bit(a), self.neg(a), a)

    def is_finite(self, a: Any) -> Any:
        return self.not_(self.or_(self.is_nan(a), self.is_inf(a)))

    def max(self, a: Any, b: Any) -> Any:
        """The max unit, NaN behaviour per ``sem.nan_minmax``.

        On equal operands (including -0 vs +0) it returns ``a``: a compare-and-swap that
        only moves on a strict compare. No verdict depends on the sign of a zero t-value,
        because the final test compares values (see proofs/ L9).
        """
        policy = self.sem.nan_minmax
        if policy == "ternary":
            # comparator + mux: a > b ? a : b -- b wins whenever the compare is unordered
            return self.select(self.gt(a, b), a, b)
        bigger = self.select(self.lt(a, b), b, a)  # NaN in either: lt is false -> a
        if policy == "ignore":
            # maximumNumber: a NaN operand is ignored (NaN only if both are NaN)
            return self.select(self.is_nan(a), b, self.select(self.is_nan(b), a, bigger))
        # propagate (IEEE maximum): bigger is already a when a is NaN; return b when b is
        return self.select(self.is_nan(b), b, bigger)

    def min(self, a: Any, b: Any) -> Any:
        """The min unit, NaN behaviour per ``sem.nan_minmax``; on ties returns ``a``."""
        policy = self.sem.nan_minmax
        if policy == "ternary":
            return self.select(self.lt(a, b), a, b)
        smaller = self.select(self.lt(b, a), b, a)
        if policy == "ignore":
            return self.select(self.is_nan(a), b, self.select(self.is_nan(b), a, smaller))
        return self.select(self.is_nan(b), b, smaller)

    def all_(self, *ps: Any) -> Any:
        out = self.const_bool(True)
        for p in ps:
            out = self.and_(out, p)
        return out

    def any_(self, *ps: Any) -> Any:
        out = self.const_bool(False)
        for p in ps:
            out = self.or_(out, p)
        return out


#: sugar methods a backend may override for speed; tests compare each override to these
SUGAR = ("gt", "ge", "eq", "add", "abs", "is_finite", "max", "min", "all_", "any_")


# --- the inputs and the per-axis structure ----------------------------------------------
@dataclasses.dataclass(frozen=True)
class AxisInput:
    """One axis of one (ray, box) test, as backend input values.

    Attributes:
        origin: x0, the ray origin's coordinate (binary64 input).
        inv_dir: id, the reciprocal of the direction's coordinate (binary64 input; any
            value when ``parallel``).
        lo: x1, the box minimum. hi: x2, the box maximum (x1 <= x2).
        parallel: the RTL's parallel flag for this axis (a backend boolean).
    """

    origin: Any
    inv_dir: Any
    lo: Any
    hi: Any
    parallel: Any


@dataclasses.dataclass(frozen=True)
class Ray:
    origin: Sequence[Any]
    inv_dir: Sequence[Any]
    parallel: Sequence[Any]


@dataclasses.dataclass(frozen=True)
class Box:
    p_min: Sequence[Any]
    p_max: Sequence[Any]


def ray_box(ar: Arith, origin: Sequence[Any], inv_dir: Sequence[Any], p_min: Sequence[Any],
            p_max: Sequence[Any], parallel: Sequence[Any]) -> tuple[Ray, Box]:
    """Wrap raw per-axis inputs (three of each) as the backend's (Ray, Box)."""
    ray = Ray(tuple(ar.input(x) for x in origin), tuple(ar.input(x) for x in inv_dir),
              tuple(ar.flag(p) for p in parallel))
    return ray, Box(tuple(ar.input(x) for x in p_min), tuple(ar.input(x) for x in p_max))


def axes(ray: Ray, box: Box) -> list[AxisInput]:
    """Split a (ray, box) pair into its three axes."""
    return [AxisInput(ray.origin[i], ray.inv_dir[i], box.p_min[i], box.p_max[i], ray.parallel[i])
            for i in range(len(ray.origin))]


def _final(cls: type, **_: Any) -> None:
    raise TypeError(
        f"raabb.arith.{cls.__mro__[1].__name__} cannot be subclassed (by {cls.__name__}): "
        "the prover proves exactly what Algorithm composes from its functions, and a "
        "subclass could make the engines run something else; put the behaviour in the "
        "functions and export a plain Algorithm(name=..., axis=..., combine=...)")


@dataclasses.dataclass(frozen=True)
class Slab:
    """What one axis contributes to the test. Final: a subclass's extra fields would be
    read by the engines' combine step but never by the prover's combine lemma, which
    builds plain slabs (issue: a custom combine reading an extra field was proved wrong).

    Attributes:
        t_near: a lower bound on where the ray enters the slab (-inf: no constraint).
        t_far: an upper bound on where it leaves (+inf: no constraint).
        miss: the axis alone decides a miss (a parallel ray outside the slab).
    """

    t_near: Any
    t_far: Any
    miss: Any

    __init_subclass__ = classmethod(_final)  # type: ignore[assignment]


def fold(ar: Arith, slabs: Sequence[Slab]) -> tuple[Any, Any, Any]:
    """The compare-and-swap fold of the slabs: (t_min, t_max, miss).

    Starts from t_min = -inf, t_max = +inf and updates them with the max/min units, so
    what a NaN t-value does is the named semantics ``sem.nan_minmax``: with ``ignore``
    (the authors' ``if (t > tmin) tmin = t``: the compare with NaN is false) a NaN is
    skipped; with ``propagate`` it poisons t_min and the final ``>=`` is false.
    """
    t_min = ar.const(float("-inf"))
    t_max = ar.const(float("inf"))
    miss = ar.const_bool(False)
    for s in slabs:
        t_min = ar.max(t_min, s.t_near)
        t_max = ar.min(t_max, s.t_far)
        miss = ar.or_(miss, s.miss)
    return t_min, t_max, miss


def combine_slabs(ar: Arith, slabs: Sequence[Slab]) -> Any:
    """HIT iff no axis misses, t_max >= t_min and t_max > 0 (proofs/ L9).

    The non-strict ``>=`` is required: with ``>`` a flat box (x1 = x2) hit head-on is a
    false miss. The strict ``t_max > 0`` compares values, so a t_max of -0 or +0 is a miss
    either way: the box is behind the origin or touched only at it.
    """
    t_min, t_max, miss = fold(ar, slabs)
    return ar.and_(ar.not_(miss), ar.and_(ar.ge(t_max, t_min), ar.gt(t_max, ar.const(0.0))))


AxisFn = Callable[[Arith, AxisInput], Slab]
CombineFn = Callable[[Arith, Sequence[Slab]], Any]
WholeFn = Callable[[Arith, Ray, Box], Any]


@dataclasses.dataclass(frozen=True)
class Algorithm:
    """A ray/box test: per-axis slabs and a combine step, or one whole function.

    The prover decomposes an algorithm with ``axis`` into per-axis lemmas and a combine
    lemma; a ``whole`` function (a plug-in that does not split into axes) is checked with
    one three-axis query.

    Attributes:
        name: registry name (``interval``) or ``file.py:function`` for a plug-in.
        axis: per-axis function ``axis(ar, AxisInput) -> Slab``.
        combine: ``combine(ar, [Slab, Slab, Slab]) -> bool``; defaults to
            :func:`combine_slabs`.
        whole: ``whole(ar, Ray, Box) -> bool``, used when ``axis`` is None.
        summary: one line for ``raabb algorithms`` and the service's ListAlgorithms.
        source_key: what the proof cache hashes for this definition.
        width_independent: the definition is the same at every M (it may depend on E, the
            subnormal mode and the semantics, not on M): the sweep's width-skipping bound
            (raabb/backends/bounds.py) assumes it. False for designs whose constants are
            computed from M (a widening 1 + k 2^-M) and, by default, for plug-ins, which
            the bound cannot inspect; a plug-in exporting an Algorithm may set it.
    """

    name: str
    axis: AxisFn | None = None
    combine: CombineFn = combine_slabs
    whole: WholeFn | None = None
    summary: str = ""
    source_key: str = ""
    width_independent: bool = True

    __init_subclass__ = classmethod(_final)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if (self.axis is None) == (self.whole is None):
            raise TypeError("an Algorithm has exactly one of axis= or whole=")

    @property
    def decomposed(self) -> bool:
        return self.axis is not None

    # --- the one run path: the engines and the prover evaluate an algorithm only here ----
    def axis_slab(self, ar: Arith, a: AxisInput) -> Slab:
        """One axis's slab: ``axis`` run on an anonymous view of ``ar`` (it cannot tell which
        backend runs it), its result checked to be a plain Slab of ar's values."""
        if self.axis is None:
            raise TypeError(f"{self.name} is a whole-test function; it has no slabs")
        s = self.axis(anonymous(ar), a)
        if type(s) is not Slab:
            raise AlgorithmStyleError(
                f"{self.name}: the axis function must return raabb.arith.Slab; it returned "
                f"{type(s).__name__}")
        for field, want in (("t_near", ar.VALUE), ("t_far", ar.VALUE), ("miss", ar.BOOL)):
            got = getattr(s, field)
            if want and not isinstance(got, want):
                kind = "a value" if want is ar.VALUE else "a boolean"
                raise AlgorithmStyleError(
                    f"{self.name}: Slab.{field} must be {kind} of the arithmetic interface "
                    f"(made by ar.*); it is {type(got).__name__}")
        return s

    def combined(self, ar: Arith, slabs: Sequence[Slab]) -> Any:
        """The combine step on the slabs (an anonymous view of ``ar``), checked boolean."""
        return _decision(self, ar, self.combine(anonymous(ar), list(slabs)), "combine")

    def slabs(self, ar: Arith, ray: Ray, box: Box) -> list[Slab]:
        out = []
        for name, a in zip("xyz", axes(ray, box)):
            ar.note(f"axis {name}")
            out.append(self.axis_slab(ar, a))
        ar.note("combine")
        return out

    def intersects(self, ar: Arith, ray: Ray, box: Box) -> Any:
        """The test's decision as a backend boolean (HIT = true)."""
        if self.whole is not None:
            return _decision(self, ar, self.whole(anonymous(ar), ray, box), "whole-test")
        return self.combined(ar, self.slabs(ar, ray, box))


def _decision(alg: Algorithm, ar: Arith, out: Any, what: str) -> Any:
    if ar.BOOL and not isinstance(out, ar.BOOL):
        raise AlgorithmStyleError(
            f"{alg.name}: the {what} function must return a boolean of the arithmetic "
            f"interface (ar.and_, ar.lt, ...); it returned {type(out).__name__}")
    return out


#: every method an algorithm may call: the basis, the optional reciprocal converter, the
#: sugar and the trace marker
INTERFACE = ("convert", "convert_recip", "sub", "mul", "neg", "lt", "le", "select", "is_nan",
             "is_inf", "is_zero", "sign_bit", "and_", "or_", "not_", "const", "const_bool",
             "note", *SUGAR)


class Anonymous(Arith):
    """What an algorithm receives: the interface of a backend, and nothing else.

    Every backend reaches an algorithm through this view, so ``type(ar)``, ``ar.NAME``,
    ``ar.SYMBOLIC`` and the backends' own attributes read the same on all of them: a
    definition cannot do one thing on the prover's backend and another on the engines'
    (proofs/no_false_miss.md, "a definition is one definition"). The format, the semantics
    and the input format stay visible: a design may depend on them at elaboration time
    (like an RTL generate parameter), the same way on every backend. Each method calls
    the backend's own, sugar overrides included, so nothing is slower than one extra call.
    """

    NAME = "arith"
    __slots__ = ("_inner",)

    def __init__(self, inner: Arith) -> None:
        super().__init__(inner.fmt, inner.sem, inner.inputs)
        object.__setattr__(self, "_inner", inner)


def _delegate(name: str) -> Callable:
    def method(self, *args, **kw):
        return getattr(self._inner, name)(*args, **kw)
    method.__name__ = name
    method.__doc__ = getattr(Arith, name).__doc__
    return method


for _n in INTERFACE:
    setattr(Anonymous, _n, _delegate(_n))
for _n in ("input", "flag"):   # not for algorithms, but abstract in Arith
    setattr(Anonymous, _n, _delegate(_n))
Anonymous.__abstractmethods__ = frozenset()
del _n


def anonymous(ar: Arith) -> Arith:
    """ar seen through :class:`Anonymous` (a view of a view is the same view)."""
    return ar if isinstance(ar, Anonymous) else Anonymous(ar)
