"""The abstract backend: the algorithm over the extended reals, rounding as a relation.

This is the interpretation the prover's lemmas are stated in (proofs/no_false_miss.md).
A value is a record of z3 terms ``(nan, pinf, ninf, r, neg)``: NaN, +inf, -inf, else the
finite real ``r``; ``neg`` is the sign bit. Comparisons, selects, predicates, negation
and the special-value rules of IEEE 754 (§6.1, §6.3, §7.2) are exact. A *rounded*
operation on finite operands returns a fresh value constrained only by the format's
**rounding model** :func:`rounding_model` -- facts every correctly rounded result obeys
(F1, F2 and the zero facts of proofs/), not its exact value. Every concrete execution at
the format (gmpy2, numpy, z3 FP: they agree bit for bit) is therefore a model of these
constraints, so an unsatisfiable query about the abstract algorithm proves the same
statement for the concrete one. The model is sound for each hardware semantics
(:class:`~raabb.formats.Semantics`); the facts that hold only for some (the zero fact of
IEEE subtraction, RTP >= x under plain flush-to-zero) are switched on or off here, each
with the reason next to it.

The model does not depend on the significand precision except through the format's
constants (Omega, the least normal and the least positive value), so M = 1 needs no
floating-point sort at all.

Two levels of facts (``facts=``): ``base`` is the model above (direction, overflow, the
zero gap, exact zeros, flush rules): enough for directed-rounding designs and cheap.
``rich`` adds, each sound for every named semantics and tested against gmpy2
(tests/test_abstract.py):

* **overflow values**: RTN of x >= Omega is Omega, RTP of x <= -Omega is -Omega, RNE of
  Omega <= |x| < T is +-Omega (IEEE 754 §7.4);
* **error bounds** per direction and range: |r - x| <= 2^-M |x| (directed) or
  u/(1+u) |x| with u = 2^-(M+1) (RNE, Jeannerod-Rump) when |x| >= 2^emin; below it an
  absolute bound (< q directed, <= q/2 RNE with subnormals; < 2^emin under FTZ);
  a subtraction of format values is exact when |x| <= 2^(emin+1) (IEEE subnormals,
  Hauser) or when Sterbenz's condition holds (b/2 <= a <= 2b);
* **monotonicity** of each rounding on the pairs the algorithm compares (x1 <= x2 =>
  R(x1) <= R(x2); across directions RTN <= RNE <= RTP pointwise, except under plain
  flush-to-zero where only one rounding function is compared with itself);
* **rounded values are format values**, as :class:`Leaf` records: every rounding is
  monotone and fixes format values, so x <= v => R(x) <= v for any format value v; and
  two distinct format values are at least one spacing apart (v < w => w - v >= q_sub and
  (w - v)(2^(M+1) - 1) >= v for v > 0, mirrored below zero). These are asserted between
  the pairs a lemma names (:meth:`AbstractArith.format_value_facts`).

The prover asks each query with ``base`` first and again with ``rich`` only if ``base``
does not prove it.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction
from typing import Any

try:
    import z3
except ImportError as e:  # pragma: no cover
    from raabb.errors import BackendUnavailable
    raise BackendUnavailable("the abstract backend needs z3: pip install z3-solver") from e

from raabb.arith import Arith, Round, StrictValue
from raabb.errors import InvalidParameter
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics

_FALSE = z3.BoolVal(False)
_TRUE = z3.BoolVal(True)
#: the levels of the rounding model (module docstring)
FACTS = ("base", "rich")


#: the hardware-semantics choices the rounding model has facts for (each tested against
#: gmpy2: tests/test_abstract.py, tests/test_abstract_flopoco.py). A choice added to
#: Semantics.CHOICES is refused by :func:`check_modelled` until its facts are written here.
MODELLED: dict[str, tuple[str, ...]] = {
    "nan_minmax": ("ignore", "propagate", "ternary"),
    "zero_times_inf": ("nan", "zero"),
    "ftz_convert": ("zero", "directed"),
    "ftz_ops": ("zero", "directed"),
    "overflow": ("ieee", "inf"),
    "convert": ("ieee", "phase1"),
    "zero_sign": ("ieee", "rne"),
}
#: the value sets (Format.subnormals) the model covers
MODELLED_SUBNORMALS = ("ieee", "ftz", "flopoco")


def check_modelled(fmt: Format, sem: Semantics) -> None:
    """Refuse a format or semantics the rounding model has no facts for.

    Raises:
        InvalidParameter: naming the option (``--subnormals``, ``--overflow``, ...), the
            values the model covers and the value given; or the combination error of
            :meth:`Semantics.check_format`.
    """
    why = " for the prover (its abstract rounding model has facts for these only)"
    if fmt.subnormals not in MODELLED_SUBNORMALS:
        raise InvalidParameter("--subnormals", "one of " + ", ".join(MODELLED_SUBNORMALS) + why,
                               fmt.subnormals)
    for name in Semantics.CHOICES:
        v = getattr(sem, name)
        if v not in MODELLED.get(name, ()):
            raise InvalidParameter("--" + name.replace("_", "-"),
                                   "one of " + ", ".join(MODELLED.get(name, ())) + why, v)
    sem.check_format(fmt)


def _q(x: Fraction | int) -> z3.ArithRef:
    x = Fraction(x)
    return z3.RealVal(f"{x.numerator}/{x.denominator}")


# --- format constants, concrete or symbolic (format-free lemmas, issue 10) -----------------
#: the format constants the base rounding model reads, by the name of the symbol that stands
#: for each in a format-free query: name -> its value at (fmt, inputs). The precision
#: constants of the rich facts (2^-M, u = 2^-(M+1), 2^(M+1) - 1) and the algorithm's own
#: constants (ar.const) are not among them: they stay concrete even with symbolic=True, so a
#: query that uses them differs from format to format (the prover keys a format-free result
#: by the query's own text, so such a query is simply not shared between formats).
FORMAT_CONSTANTS: dict[str, Any] = {
    "q_sub": lambda fmt, inp: fmt.min_subnormal,            # 2^(emin-M)
    "q_pos": lambda fmt, inp: fmt.min_positive,             # = q_sub with IEEE subnormals
    "nrm": lambda fmt, inp: fmt.min_normal,                 # 2^emin
    "om": lambda fmt, inp: fmt.max_finite,                  # Omega
    "big": lambda fmt, inp: Fraction(2) ** (fmt.emax + 1),  # 2^(emax+1)
    "thr": lambda fmt, inp: fmt.rne_overflow_threshold,     # T, RNE's overflow threshold
    "q_in": lambda fmt, inp: inp.min_positive,              # the input format's least positive
    "om_in": lambda fmt, inp: inp.max_finite,               # the input format's Omega
}
#: the constants of the format itself (not of the input format) that an algorithm constant
#: may stand for (AbstractArith.pinned)
PINNABLE = ("q_sub", "q_pos", "nrm", "om", "big", "thr")
#: the symbols' names in z3 (no fresh value of a query starts with it: those take a prefix
#: "a_", "b_", ... from AbstractArith)
SYMBOL_PREFIX = "fmt_"


class FormatConstants:
    """The terms the rounding model uses for the format constants.

    Concrete (the default): ``_q`` of the value at (fmt, inputs), exactly the terms the
    model always used (a concrete query is bit-for-bit what it was before this class).
    Symbolic: the z3 Real ``fmt_<name>`` (one per name, shared by every query), so a query
    built at one format is a statement about every format whose constants satisfy the
    relations of its class (:func:`format_relations`).
    """

    def __init__(self, fmt: Format, inputs: Format = FLOAT64, symbolic: bool = False) -> None:
        self.fmt, self.inputs, self.symbolic = fmt, inputs, symbolic

    def value(self, name: str) -> Fraction:
        return Fraction(FORMAT_CONSTANTS[name](self.fmt, self.inputs))

    def __call__(self, name: str) -> z3.ArithRef:
        if self.symbolic:
            return z3.Real(SYMBOL_PREFIX + name)
        return _q(self.value(name))


#: the classes of (format, semantics, inputs) with format-free lemmas, and the relations
#: their constants satisfy. Each relation is a function of a dict name -> constant that
#: works on Fractions (the exact check at one format: a bool) and on the z3 symbols (the
#: premise of a format-free query: a formula). Why each holds for the class is argued in
#: proofs/no_false_miss.md ("Format-free lemmas"); tests/test_formatfree.py checks them at
#: every E = 2..11, M = 1..52 with binary64 inputs.
def _class_relations(least: str) -> tuple[tuple[str, Any], ...]:
    """The 12 relations of a class whose least positive value is the constant ``least``
    (q_sub with IEEE subnormals, nrm under flush-to-zero): the least positive value is it,
    and the input format's least positive value is at most it; the other ten are the same
    for both classes (FTZ keeps IEEE's emin, emax, Omega and T)."""
    return (
        (f"q_pos = {least}", lambda c: c["q_pos"] == c[least]),
        ("q_sub > 0", lambda c: c["q_sub"] > 0),
        ("q_sub <= nrm", lambda c: c["q_sub"] <= c["nrm"]),
        ("nrm <= 1", lambda c: c["nrm"] <= 1),
        ("om >= 3", lambda c: c["om"] >= 3),
        ("big > om", lambda c: c["big"] > c["om"]),
        ("4 om >= 3 big", lambda c: 4 * c["om"] >= 3 * c["big"]),
        ("thr > om", lambda c: c["thr"] > c["om"]),
        ("thr <= big", lambda c: c["thr"] <= c["big"]),
        ("q_in > 0", lambda c: c["q_in"] > 0),
        (f"q_in <= {least}", lambda c: c["q_in"] <= c[least]),
        ("om_in >= om", lambda c: c["om_in"] >= c["om"]),
    )


FORMAT_RELATIONS: dict[str, tuple[tuple[str, Any], ...]] = {
    "ieee": _class_relations("q_sub"),
    # flush-to-zero (either flush mode: the flush bound is the symbol nrm, the flush mode
    # is part of the query, hence of its key)
    "ftz": _class_relations("nrm"),
}


def format_free_class(fmt: Format, sem: Semantics, inputs: Format) -> tuple[str | None, str]:
    """(the class of FORMAT_RELATIONS (fmt, sem, inputs) belongs to, or None; why not).

    ``ieee``: IEEE subnormals (so no flush: the converters' and operators' FTZ modes are
    ignored), IEEE overflow, IEEE converters (not phase 1), and an input format at least
    as wide as the format in exponent range and precision (binary64 for every E <= 11,
    M <= 52). ``ftz``: the same with flush-to-zero (IEEE's exponent range, no
    subnormals), under either flush mode: the flush rules read only the least normal
    (``nrm``, a symbol) and the flush mode is part of the query. The other semantics
    choices (NaN min/max, 0*inf, zero signs, flush modes) add no constant: they change
    the query, which is part of a format-free result's key. The class says which
    symbolic model is built; whether a format may use a format-free result is the exact
    check of the relations at that format (:func:`failing_relations`). FloPoCo's format
    and datapath stay outside: its phase-1 model reads the format's constants directly.
    """
    if fmt.subnormals not in ("ieee", "ftz"):
        return None, (f"subnormals '{fmt.subnormals}' (the classes need IEEE subnormals or "
                      "IEEE's range with flush-to-zero)")
    if sem.overflow != "ieee":
        return None, f"overflow '{sem.overflow}' (the classes need IEEE overflow)"
    if sem.convert != "ieee":
        return None, f"converters '{sem.convert}' (the classes need IEEE converters)"
    if inputs.frac_bits < fmt.frac_bits or inputs.emax < fmt.emax:
        return None, f"inputs {inputs.name} narrower than {fmt.name}"
    return fmt.subnormals, ""


def format_relations(cls: str) -> list:
    """The relations of class ``cls`` as z3 formulas over the symbols."""
    sym = {n: z3.Real(SYMBOL_PREFIX + n) for n in FORMAT_CONSTANTS}
    return [rel(sym) for _, rel in FORMAT_RELATIONS[cls]]


def failing_relations(cls: str, fmt: Format, inputs: Format) -> list[str]:
    """The relations of ``cls`` that fail at (fmt, inputs), checked in exact rational
    arithmetic ([] when all hold: the format-free lemmas of the class apply there)."""
    k = FormatConstants(fmt, inputs)
    vals = {n: k.value(n) for n in FORMAT_CONSTANTS}
    return [text for text, rel in FORMAT_RELATIONS[cls] if not rel(vals)]


class AVal(StrictValue):
    """An abstract format value: NaN / +inf / -inf flags, a real and a sign bit.

    ``leaves``: the :class:`Leaf` records this value is a mux of (a rounded result, a
    constant, an exact input), or () when not known (a free value of the combine lemma).
    """

    __slots__ = ("nan", "pinf", "ninf", "r", "neg", "_fin", "leaves")

    def __init__(self, nan: Any, pinf: Any, ninf: Any, r: Any, neg: Any,
                 leaves: tuple = ()) -> None:
        self.nan, self.pinf, self.ninf, self.r, self.neg = nan, pinf, ninf, r, neg
        self._fin = None
        self.leaves = leaves

    @property
    def finite(self) -> Any:
        if self._fin is None:  # built once: z3 term construction dominates query building
            self._fin = z3.Not(z3.Or(self.nan, self.pinf, self.ninf))
        return self._fin

    def __repr__(self) -> str:
        return f"AVal(r={self.r})"


class Leaf:
    """A value known to be a format value where ``guard`` holds: a rounded result (``x``
    its exact real, ``key`` its rounding function) or a constant / exact input (no x).

    ``val`` is the value itself (for a rounded result: the fresh value before the merge
    with the special-value cases, which is the result exactly when the operands are
    finite, i.e. where ``guard`` holds).
    """

    __slots__ = ("val", "x", "key", "guard")

    def __init__(self, val: "AVal", x: Any = None, key: tuple | None = None,
                 guard: Any = None) -> None:
        self.val, self.x, self.key = val, x, key
        self.guard = _TRUE if guard is None else guard

    def negated(self) -> "Leaf":
        """-v: a format value; -R(x) = R'(-x) with R' the mirrored rounding."""
        v = self.val
        nv = AVal(v.nan, v.ninf, v.pinf, -v.r, z3.Not(v.neg))
        key = None if self.key is None else (_MIRROR[self.key[0]], self.key[1])
        return Leaf(nv, None if self.x is None else -self.x, key, self.guard)


def _leaves(*groups: tuple) -> tuple:
    """The union of leaf tuples, in order, without repeats; () if any group is unknown."""
    out, seen = [], set()
    for g in groups:
        if not g:
            return ()
        for lf in g:
            if id(lf) not in seen:
                seen.add(id(lf))
                out.append(lf)
    return tuple(out)


_MIRROR = {Round.UP: Round.DOWN, Round.DOWN: Round.UP, Round.NEAREST: Round.NEAREST}
_RANK = {Round.DOWN: 0, Round.NEAREST: 1, Round.UP: 2}


def _constant_names(terms: list) -> set[str]:
    """The names of the uninterpreted constants in z3 terms."""
    out, seen, stack = set(), set(), list(terms)
    while stack:
        e = stack.pop()
        i = e.get_id()
        if i in seen:
            continue
        seen.add(i)
        if z3.is_const(e):
            if e.decl().kind() == z3.Z3_OP_UNINTERPRETED:
                out.add(e.decl().name())
            continue
        stack.extend(e.children())
    return out


def _is_constant(v: "AVal") -> bool:
    """A constant of the algorithm (ar.const): one leaf with no rounding and no guard."""
    return (len(v.leaves) == 1 and v.leaves[0].x is None and v.leaves[0].val is v
            and v.leaves[0].guard is _TRUE)


def ext_le(a: "AVal", b: "AVal") -> Any:
    """a <= b as extended reals (neither NaN assumed)."""
    return z3.Or(a.ninf, b.pinf, z3.And(a.finite, b.finite, a.r <= b.r))


class ABool(StrictValue):
    __slots__ = ("b",)

    def __init__(self, b: Any) -> None:
        self.b = b

    def __repr__(self) -> str:
        return f"ABool({self.b})"


class AIn(StrictValue):
    """A raw input: a finite real of the input format (``r``) and its sign bit, or (where
    the theorem allows it: a parallel axis's inverse direction, 1/±0) an infinity."""

    __slots__ = ("r", "neg", "pinf", "ninf")

    def __init__(self, r: Any, neg: Any, pinf: Any = None, ninf: Any = None) -> None:
        self.r, self.neg = r, neg
        self.pinf = _FALSE if pinf is None else pinf
        self.ninf = _FALSE if ninf is None else ninf


def rounding_model(fmt: Format, rnd: Round, x: Any, r: Any, pinf: Any, ninf: Any, *,
                   flush: str, kind: str, rich: bool = False, overflow: str = "ieee",
                   consts: FormatConstants | None = None) -> Any:
    """The facts a result (pinf, ninf, finite r) of rounding the exact real x obeys.

    Args:
        flush: the flush mode in force (``zero`` or ``directed``; ignored without FTZ), or
            ``phase1``: the result of the phase-1 converter (:func:`phase1_model`).
        kind: ``convert``, ``sub`` or ``mul`` (sub has the extra zero fact of IEEE).
        rich: add the overflow values and the error bounds (module docstring).
        overflow: ``Semantics.overflow``. ``inf`` (FloPoCo): a result rounded toward zero
            beyond Omega is infinity too, so RTN of x >= 2^(emax+1) is +inf and RTP of
            x <= -2^(emax+1) is -inf (F2' of proofs/no_false_miss.md); every finite result
            obeys the same facts as under IEEE.
        consts: the terms for the format constants (:class:`FormatConstants`; default:
            concrete). Not used by the phase-1 converter's model, which is outside every
            format-free class.

    Returns a z3 formula. Each conjunct is a fact of IEEE 754 rounding (§4.3.2 directed
    rounding, §7.4 overflow) or of the flush rule, named as in proofs/.
    """
    if flush == "phase1":
        return phase1_model(fmt, rnd, x, r, pinf, ninf, rich=rich, overflow=overflow)
    k = consts or FormatConstants(fmt)
    om = k("om")                     # Omega
    # 2^(emax+1): the least value that rounds toward zero (with an unbounded exponent)
    # beyond Omega; with overflow="inf" it and everything above is +inf in every direction
    big = k("big")
    inf_ovf = overflow == "inf"
    q = k("q_pos")                   # least positive value (least normal under FTZ)
    nrm = k("nrm")
    fin = z3.And(z3.Not(pinf), z3.Not(ninf))
    facts = [z3.Not(z3.And(pinf, ninf))]
    plain_ftz = fmt.ftz and flush == "zero"
    if rnd is Round.UP:
        # F2, §7.4; F2' (overflow="inf"): RTP of x <= -2^(emax+1) is -inf
        facts += [pinf == (x > om), ninf == (x <= -big) if inf_ovf else z3.Not(ninf)]
        if plain_ftz:
            # a tiny positive may be flushed to +0 < x: RTP >= x fails there (the
            # hazard robust's directed flush removes)
            direction = z3.Or(r >= x, z3.And(r == 0, x > 0, x < nrm))
        else:
            direction = r >= x                                       # F1
        facts.append(z3.Implies(fin, z3.And(direction, z3.Implies(x <= 0, r <= 0),  # F1 sign half
                                            r <= om, r >= -om)))
        # zero fact: RTP gives a zero only for x in (-q, 0] (or a flushed tiny positive)
        zero_ok = z3.And(x <= 0, x > -q)
        if plain_ftz:
            zero_ok = z3.Or(zero_ok, z3.And(x > 0, x < nrm))
    elif rnd is Round.DOWN:
        facts += [ninf == (x < -om), pinf == (x >= big) if inf_ovf else z3.Not(pinf)]
        if plain_ftz:
            direction = z3.Or(r <= x, z3.And(r == 0, x < 0, x > -nrm))
        else:
            direction = r <= x
        facts.append(z3.Implies(fin, z3.And(direction, z3.Implies(x >= 0, r >= 0),
                                            r <= om, r >= -om)))
        zero_ok = z3.And(x >= 0, x < q)
        if plain_ftz:
            zero_ok = z3.Or(zero_ok, z3.And(x < 0, x > -nrm))
    else:
        thr = k("thr")
        # §7.4 for RNE; the same with overflow="inf" (RNE never rounds toward zero past
        # Omega: x in [Omega, T) rounds to Omega, x >= T to 2^(emax+1) > Omega, so to inf)
        facts += [pinf == (x >= thr), ninf == (x <= -thr)]
        facts.append(z3.Implies(fin, z3.And(z3.Implies(x >= 0, r >= 0), z3.Implies(x <= 0, r <= 0),
                                            r <= om, r >= -om)))
        # RNE rounds to zero only values within half the least positive value (IEEE), or
        # anything below the least normal under FTZ (RNE always flushes to zero)
        zero_ok = z3.And(x < nrm, x > -nrm) if fmt.ftz else z3.And(x <= q / 2, x >= -q / 2)
    if kind == "sub" and not fmt.ftz:
        # IEEE with subnormals: a - b of format values is a multiple of q, so it is zero
        # only when exact, and then exact in every direction (no underflow to zero)
        zero_ok = x == 0
    facts.append(z3.Implies(z3.And(fin, r == 0), zero_ok))
    facts.append(z3.Implies(z3.And(fin, x == 0), r == 0))           # exact zeros are exact
    if rich:
        facts += _rich_facts(fmt, rnd, x, r, fin, kind=kind, overflow=overflow, consts=k)
    return z3.And(*facts)


def _rich_facts(fmt: Format, rnd: Round, x: Any, r: Any, fin: Any, *, kind: str,
                overflow: str = "ieee", flush: str = "",
                consts: FormatConstants | None = None) -> list:
    """Overflow values and error bounds (module docstring), for a finite result r of x.
    ``consts``: as for :func:`rounding_model`; the precision constants (2^-M, u) are
    concrete whatever it says (FORMAT_CONSTANTS)."""
    if flush == "phase1":
        return _phase1_rich(fmt, rnd, x, r, fin, overflow=overflow)
    k = consts or FormatConstants(fmt)
    om, nrm = k("om"), k("nrm")
    out = []
    # §7.4: a directed rounding that does not overflow to infinity saturates at Omega;
    # with overflow="inf" only below 2^(emax+1) (beyond it the result is infinity, F2')
    big = k("big")
    if rnd is Round.DOWN:
        hi = z3.And(x >= om, x < big) if overflow == "inf" else x >= om
        out.append(z3.Implies(hi, z3.And(fin, r == om)))
    elif rnd is Round.UP:
        lo = z3.And(x <= -om, x > -big) if overflow == "inf" else x <= -om
        out.append(z3.Implies(lo, z3.And(fin, r == -om)))
    else:
        thr = k("thr")
        out += [z3.Implies(z3.And(x >= om, x < thr), r == om),
                z3.Implies(z3.And(x <= -om, x > -thr), r == -om)]
    ax = z3.If(x >= 0, x, -x)
    err = z3.If(r >= x, r - x, x - r)
    if rnd is Round.NEAREST:
        # Jeannerod-Rump: |RN(x) - x| <= u/(1+u) |x|, u = 2^-(M+1), without underflow
        u = _q(Fraction(1, 2 ** (fmt.frac_bits + 1)))
        normal = err * (1 + u) <= u * ax
        # below 2^emin: half the subnormal spacing; FTZ: a flushed value is off by < 2^emin
        tiny = err < nrm if fmt.ftz else err <= k("q_sub") / 2
    else:
        # |R(x) - x| < ulp(x) <= 2^-M |x| in the normal range (strict: an inexact x is
        # less than one spacing from the value it rounds to); < the spacing below it
        normal = err < _q(Fraction(1, 2 ** fmt.frac_bits)) * ax
        tiny = err < nrm if fmt.ftz else err < k("q_sub")
    out += [z3.Implies(z3.And(fin, ax >= nrm, ax <= om), normal),
            z3.Implies(z3.And(fin, ax < nrm), tiny)]
    if kind == "sub" and not fmt.ftz:
        # Hauser: a difference of two values of F below 2^(emin+1) is a multiple of the
        # least subnormal with at most p bits: exact (gradual underflow loses nothing)
        out.append(z3.Implies(ax <= 2 * nrm, z3.And(fin, r == x)))
    return out


def phase1_model(fmt: Format, rnd: Round, x: Any, r: Any, pinf: Any, ninf: Any, *,
                 rich: bool = False, overflow: str = "ieee") -> Any:
    """The facts the phase-1 converter's result (pinf, ninf, finite r) of the finite input
    x obeys (``Semantics.convert="phase1"``; :meth:`raabb.backends.mpfr.MpfrArith._phase1`).

    As built: t = x truncated toward zero onto the format's grid (unbounded exponent);
    |t| < 2^emin (that is |x| < 2^emin, zeros included) gives +0; otherwise RTP of a
    positive and RTN of a negative add one ulp of t to the magnitude *even when x = t*,
    the other direction and RNE keep t; a result beyond Omega is infinity when it was
    pushed outward (or overflow="inf"), else +-Omega. Hence (P1..P4 of
    proofs/no_false_miss.md):

    * P1 (zero gap): r = 0 exactly when |x| < 2^emin, and that zero is +0 (the sign is
      :meth:`AbstractArith._rounded`'s business);
    * P2 (direction): RTP: r > x for x >= 2^emin, r >= x for x <= -2^emin, so RTP >= x
      fails only for a flushed tiny positive (as under plain FTZ); RTN mirrored; RNE: r
      lies between 0 and x (truncation);
    * P3 (overflow): RTP gives +inf exactly for x >= Omega (Omega + ulp: an exactly
      representable Omega overflows too), -inf for x <= -2^(emax+1) with overflow="inf"
      (never with IEEE overflow); RTN mirrored; RNE: +-inf for |x| >= 2^(emax+1) with
      overflow="inf", never with IEEE overflow.
    """
    om = _q(fmt.max_finite)
    nrm = _q(fmt.min_normal)
    big = _q(Fraction(2) ** (fmt.emax + 1))
    inf_ovf = overflow == "inf"
    fin = z3.And(z3.Not(pinf), z3.Not(ninf))
    tiny = z3.And(x > -nrm, x < nrm)
    facts = [z3.Not(z3.And(pinf, ninf)),
             # P1: a tiny input (zeros included) gives a finite zero, and only it does
             z3.Implies(tiny, z3.And(fin, r == 0)),
             z3.Implies(z3.And(fin, r == 0), tiny)]
    if rnd is Round.UP:
        facts += [pinf == (x >= om), ninf == (x <= -big) if inf_ovf else z3.Not(ninf)]
        facts.append(z3.Implies(fin, z3.And(z3.Implies(x >= nrm, r > x),       # P2
                                            z3.Implies(x <= 0, z3.And(r >= x, r <= 0)))))
    elif rnd is Round.DOWN:
        facts += [ninf == (x <= -om), pinf == (x >= big) if inf_ovf else z3.Not(pinf)]
        facts.append(z3.Implies(fin, z3.And(z3.Implies(x <= -nrm, r < x),
                                            z3.Implies(x >= 0, z3.And(r <= x, r >= 0)))))
    else:
        if inf_ovf:
            facts += [pinf == (x >= big), ninf == (x <= -big)]
        else:
            facts += [z3.Not(pinf), z3.Not(ninf)]
        facts.append(z3.Implies(fin, z3.And(z3.Implies(x >= 0, z3.And(r >= 0, r <= x)),
                                            z3.Implies(x <= 0, z3.And(r <= 0, r >= x)))))
    facts.append(z3.Implies(fin, z3.And(r <= om, r >= -om)))
    if rich:
        facts += _phase1_rich(fmt, rnd, x, r, fin, overflow=overflow)
    return z3.And(*facts)


def _phase1_rich(fmt: Format, rnd: Round, x: Any, r: Any, fin: Any, *, overflow: str) -> list:
    """P4 (error bounds and overflow values) of the phase-1 converter, for a finite r.

    Truncation t of x >= 2^emin: t <= x < t + ulp(t) with ulp(t) <= 2^-M t <= 2^-M x; the
    outward ulp is added whether or not x = t, so the pushed side is within (0, 2^-M |x|]
    (reached: x = 2^e exactly gives r = x + 2^(e-M)), the kept side within [0, 2^-M |x|).
    The truncated side saturates at Omega for Omega <= |x| < 2^(emax+1) (every |x| >= Omega
    with IEEE overflow)."""
    om, nrm = _q(fmt.max_finite), _q(fmt.min_normal)
    big = _q(Fraction(2) ** (fmt.emax + 1))
    k = _q(Fraction(1, 2 ** fmt.frac_bits))
    out = []
    hi = z3.And(x >= om, x < big) if overflow == "inf" else x >= om
    lo = z3.And(x <= -om, x > -big) if overflow == "inf" else x <= -om
    if rnd is not Round.UP:          # RTN and RNE keep the truncation of a positive
        out.append(z3.Implies(hi, z3.And(fin, r == om)))
    if rnd is not Round.DOWN:        # RTP and RNE keep the truncation of a negative
        out.append(z3.Implies(lo, z3.And(fin, r == -om)))
    ax = z3.If(x >= 0, x, -x)
    err = z3.If(r >= x, r - x, x - r)
    normal = z3.And(fin, ax >= nrm, ax <= om)
    pushed = {Round.UP: x > 0, Round.DOWN: x < 0, Round.NEAREST: _FALSE}[rnd]
    out += [z3.Implies(z3.And(normal, pushed), z3.And(err > 0, err <= k * ax)),
            z3.Implies(z3.And(normal, z3.Not(pushed)), err < k * ax)]
    return out


class AbstractArith(Arith):
    """The abstract backend. Constraints accumulate in :attr:`constraints`.

    Args:
        fmt, sem, inputs: the format, hardware semantics and input format.
        facts: ``base`` or ``rich`` (the module docstring lists what rich adds).
        prefix: a name prefix for the fresh constants (several instances in one query).
        symbolic: the format constants of the rounding model, the value set and the inputs
            (FORMAT_CONSTANTS) are z3 symbols, not fmt's values (a format-free query; the
            prover adds the relations of the class, :func:`format_relations`). Refused
            outside every class of FORMAT_RELATIONS (InvalidParameter): the phase-1
            model reads the format's constants directly. fmt still decides the structure (which
            facts apply, whether inputs convert exactly) and the algorithm's constants.
    """

    EXACT = False
    VECTORISED = False
    SYMBOLIC = True
    NAME = "abstract"
    VALUE = (AVal,)
    BOOL = (ABool,)

    def __init__(self, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 inputs: Format = FLOAT64, *, facts: str = "base", prefix: str = "v",
                 symbolic: bool = False) -> None:
        super().__init__(fmt, sem, inputs)
        if facts not in FACTS:
            raise InvalidParameter("facts", "one of " + ", ".join(FACTS), facts)
        if symbolic:
            cls, why = format_free_class(fmt, sem, inputs)
            if cls is None:
                raise InvalidParameter("symbolic", "a format, semantics and inputs of a "
                                       "format-free class (" + ", ".join(FORMAT_RELATIONS)
                                       + ")", why)
        self.symbolic = symbolic
        #: symbolic only: the format constants (name -> value at fmt) that a constant of the
        #: algorithm equals (const). The algorithm's constants stay concrete, so a symbolic
        #: query holding robust's directed-flush bound 2^emin (ar.const) would otherwise
        #: let the symbol nrm differ from it; the prover adds fmt_<name> == value to the
        #: query's relations (true at fmt by construction, and part of its key)
        self.pinned: dict[str, Fraction] = {}
        #: the terms of the format constants (concrete unless symbolic)
        self.consts = FormatConstants(fmt, inputs, symbolic)
        self.rich = facts == "rich"
        self.facts = facts
        #: per rounded value (by name): its exact real and its rich facts, not yet added
        self._rich_todo: dict[str, tuple[Any, list, list]] = {}
        #: per rounded value: its exact real, and the spans of constraints that define it
        self._deps: dict[str, Any] = {}
        self._owned: dict[str, list[tuple[int, int]]] = {}
        self._rnd: dict[str, Round] = {}
        self.prefix = prefix
        self.constraints: list[Any] = []
        self.input_constraints: list[Any] = []
        #: the fresh results of rounded operations, in evaluation order (tests substitute
        #: concrete images for them)
        self.fresh: list[AVal] = []
        self._ids = itertools.count()
        self._qpos = self.consts("q_pos")
        self._om = self.consts("om")
        # inputs of a format inside the target format convert exactly (RTN = RTP = x) --
        # except through the phase-1 converter, which pushes even exact inputs outward
        self.exact_inputs = fmt.contains(inputs) and sem.convert != "phase1"
        sem.check_format(fmt)

    # --- construction -------------------------------------------------------------------
    def _name(self, what: str) -> str:
        return f"{self.prefix}_{what}{next(self._ids)}"

    def fresh_value(self, what: str = "t") -> AVal:
        """An unconstrained well-formed value (used by the combine lemma)."""
        n = self._name(what)
        v = AVal(z3.Bool(n + "_nan"), z3.Bool(n + "_pinf"), z3.Bool(n + "_ninf"),
                 z3.Real(n), z3.Bool(n + "_neg"))
        self._well_formed(v)
        return v

    def _well_formed(self, v: AVal) -> None:
        fin, r = v.finite, v.r
        self.constraints += [
            z3.Not(z3.And(v.pinf, v.ninf)),
            z3.Implies(v.nan, z3.Not(z3.Or(v.pinf, v.ninf))),
            z3.Implies(v.pinf, z3.Not(v.neg)), z3.Implies(v.ninf, v.neg),
            z3.Implies(fin, z3.And(
                z3.Implies(r > 0, z3.Not(v.neg)), z3.Implies(r < 0, v.neg),
                # the value set has a gap around zero: a finite value is 0 or at least the
                # least positive value in magnitude (the least normal under FTZ)
                z3.Or(r == 0, r >= self._qpos, r <= -self._qpos),
                r <= self._om, r >= -self._om)),
        ]

    def fresh_input(self, what: str, may_be_inf: Any = None) -> AIn:
        """A free input value of the input format: finite, its magnitude at most Omega_in;
        or, where the z3 boolean ``may_be_inf`` holds, also +inf or -inf."""
        n = self._name(what)
        r, neg = z3.Real(n), z3.Bool(n + "_neg")
        cons: list = []
        om = self.consts("om_in")
        cons += [r <= om, r >= -om, z3.Implies(r > 0, z3.Not(neg)),
                             z3.Implies(r < 0, neg)]
        if self.inputs.min_positive > 0:
            q = self.consts("q_in")
            # an input is zero or at least the input format's least positive value
            cons.append(z3.Or(r == 0, r >= q, r <= -q))
        if may_be_inf is None:
            self._input_facts(cons)
            return AIn(r, neg)
        pinf, ninf = z3.Bool(n + "_pinf"), z3.Bool(n + "_ninf")
        # an infinite input: its r is a don't-care fixed to 0, its sign bit is its sign
        cons += [z3.Not(z3.And(pinf, ninf)),
                             z3.Implies(z3.Or(pinf, ninf), z3.And(may_be_inf, r == 0)),
                             z3.Implies(pinf, z3.Not(neg)), z3.Implies(ninf, neg)]
        self._input_facts(cons)
        return AIn(r, neg, pinf, ninf)

    def _input_facts(self, cons: list) -> None:
        """Constraints on inputs alone: also kept apart, in :attr:`input_constraints` (a
        vacuity check tells an empty input case from contradictory rounding facts)."""
        self.constraints += cons
        self.input_constraints += cons

    def _rounded(self, x: Any, rnd: Round, *, flush: str, kind: str, zero_neg: Any,
                 guard: Any = _TRUE) -> AVal:
        """A fresh result of rounding the exact real x; constrained only where ``guard``
        holds (the operands are finite: elsewhere x is meaningless)."""
        n = self._name(f"{kind}{rnd.value}")
        r, pinf, ninf, neg = z3.Real(n), z3.Bool(n + "_pinf"), z3.Bool(n + "_ninf"), z3.Bool(n + "_neg")
        v = AVal(_FALSE, pinf, ninf, r, neg)
        start = len(self.constraints)
        self._well_formed(v)
        self.fresh.append(v)
        ovf = self.sem.overflow
        model = rounding_model(self.fmt, rnd, x, r, pinf, ninf, flush=flush, kind=kind,
                               overflow=ovf, consts=self.consts)
        if flush == "phase1":
            # the phase-1 converter's every zero is +0 (-0 + +0 = +0 in FloPoCo's FPAdd,
            # and a truncated tiny input, of either sign, is the port's +0)
            zsign = z3.Implies(z3.And(v.finite, r == 0), z3.Not(neg))
        else:
            # the sign of a zero result: zero_neg when exact, else the sign of x
            # (underflow and flush keep the sign, IEEE §6.3 and the flush rule)
            zsign = z3.Implies(z3.And(v.finite, r == 0), neg == z3.If(x == 0, zero_neg, x < 0))
        self.constraints.append(z3.Implies(guard, z3.And(model, zsign)))
        v.leaves = (Leaf(v, x, (rnd, flush if self.fmt.ftz else None), guard),)
        # the rich facts are added later, only for the values a lemma depends on (enrich)
        self._rich_todo[n] = (x, [z3.Implies(guard, f) for f in
                                  _rich_facts(self.fmt, rnd, x, r, v.finite, kind=kind,
                                              overflow=ovf, flush=flush,
                                              consts=self.consts)], [])
        # the constraints just added define this rounded value (sliced() keeps them only
        # for the values a lemma depends on)
        self._deps[n] = x
        self._owned[n] = [(start, len(self.constraints))]
        self._rnd[n] = rnd
        return v

    def nearest_steps(self, value: AVal) -> int:
        """The most round-to-nearest operations on any one path into ``value``: over its
        leaves, the RNE roundings in each leaf's cone of influence. (A mux of two products
        counts the longer path, not both.)"""
        best = 0
        for lf in value.leaves:
            names = self.cone([lf.val.r])
            best = max(best, sum(self._rnd.get(n) is Round.NEAREST for n in names))
        return best

    def cone(self, terms: list) -> set[str]:
        """The rounded values the terms depend on, through the exact operands of each."""
        names, todo = set(), list(terms)
        while todo:
            new = _constant_names(todo) - names
            names |= new
            todo = [self._deps[n] for n in new if n in self._deps]
        return names

    def sliced(self, terms: list) -> list:
        """The constraints a lemma about ``terms`` needs: all but those defining rounded
        values outside the terms' cone of influence (dropping a premise only weakens the
        query: still sound, and often much smaller)."""
        keep = self.cone(terms)
        drop = set()
        for name, spans in self._owned.items():
            if name not in keep:
                for a, b in spans:
                    drop.update(range(a, b))
        return [c for i, c in enumerate(self.constraints) if i not in drop]

    def enrich(self, terms: list) -> int:
        """With ``facts="rich"``: add the rich facts of every rounded value the terms depend
        on (their cone of influence, through the exact operands of each rounding). Facts
        about values a lemma never looks at only slow the solver down. Returns how many
        roundings were enriched."""
        if not self.rich:
            return 0
        todo = list(terms)
        done = 0
        while todo:
            names = _constant_names(todo)
            todo = []
            for n in names:
                item = self._rich_todo.pop(n, None)
                if item is not None:
                    x, facts, operands = item
                    self.constraints += facts
                    if operands and any(_is_constant(v) for v in operands[1:]):
                        # an operation with a constant operand (a widening t * W, a next-up
                        # t + q): the result and its operands are format values, so the
                        # rounding fixes them and they lie a spacing apart (a chain of
                        # next-ups moves by whole ulps). Only there: between all results and
                        # operands these facts slowed robust's rich queries 2-3x.
                        self.constraints += self.format_value_facts(operands[:1], operands[1:])
                    todo.append(x)
                    done += 1
        return done

    # --- rich facts between pairs of values ----------------------------------------------
    def _comparable(self, k1: tuple, k2: tuple) -> bool:
        """Whether R1(x1) <= R2(x2) follows from x1 <= x2 for these rounding functions."""
        if k1 == k2:
            return True              # every rounding (and flush) is a monotone function
        if "phase1" in (k1[1], k2[1]):
            # the phase-1 converter's directions are ordered among themselves (RTN <= RNE
            # <= RTP pointwise: truncation, minus/plus an ulp outward, P2), not against the
            # operators' roundings (phase-1 RTP of an exact x exceeds every RTN/RNE/RTP of x)
            return k1[1] == k2[1] and _RANK[k1[0]] <= _RANK[k2[0]]
        plain = self.fmt.ftz and "zero" in (k1[1], k2[1])
        # RTN <= RNE <= RTP pointwise: with IEEE subnormals or a directed flush; a plain
        # flush breaks it (RNE of x just above -2^emin is -2^emin, plain RTN gives -0)
        return not plain and _RANK[k1[0]] <= _RANK[k2[0]]

    def monotone_facts(self, a: AVal, b: AVal) -> list:
        """x_a <= x_b => a <= b (and mirrored) for rounded leaves of a and b."""
        out = []
        for la in a.leaves:
            for lb in b.leaves:
                if la is lb or la.key is None or lb.key is None:
                    continue
                g = z3.And(la.guard, lb.guard)
                if self._comparable(la.key, lb.key):
                    out.append(z3.Implies(z3.And(g, la.x <= lb.x), ext_le(la.val, lb.val)))
                if self._comparable(lb.key, la.key):
                    out.append(z3.Implies(z3.And(g, lb.x <= la.x), ext_le(lb.val, la.val)))
        return out

    def format_value_facts(self, values: list, others: list) -> list:
        """Facts between format values: each leaf of ``values`` against each leaf of
        ``others``: rounding fixes format values (x <= w => R(x) <= w, x >= w => R(x) >= w)
        and distinct format values are a spacing apart (module docstring)."""
        K = _q(2 ** (self.fmt.frac_bits + 1) - 1)
        qs = self.consts("q_sub")
        out = []
        seen = set()
        for va in values:
            for vb in others:
                for la in va.leaves:
                    for lb in vb.leaves:
                        if la is lb or (id(lb), id(la)) in seen:
                            continue
                        seen.add((id(la), id(lb)))
                        g = z3.And(la.guard, lb.guard)
                        A, B = la.val, lb.val
                        for r_leaf, w in ((la, B), (lb, A)):
                            if r_leaf.x is not None:
                                below, above = r_leaf.x <= w.r, r_leaf.x >= w.r
                                if r_leaf.key is not None and r_leaf.key[1] == "phase1":
                                    # the phase-1 converter pushes a format value w itself
                                    # one ulp outward: only a strictly smaller x stays <= w
                                    # (RTP), a strictly larger >= w (RTN); RNE truncates
                                    if r_leaf.key[0] is Round.UP:
                                        below = r_leaf.x < w.r
                                    elif r_leaf.key[0] is Round.DOWN:
                                        above = r_leaf.x > w.r
                                out.append(z3.Implies(z3.And(g, w.finite, below),
                                                      ext_le(r_leaf.val, w)))
                                out.append(z3.Implies(z3.And(g, w.finite, above),
                                                      ext_le(w, r_leaf.val)))
                        for lo, hi in ((A, B), (B, A)):
                            d = hi.r - lo.r
                            out.append(z3.Implies(
                                z3.And(g, lo.finite, hi.finite, lo.r < hi.r),
                                z3.And(d >= qs, z3.Implies(lo.r > 0, d * K >= lo.r),
                                       z3.Implies(hi.r < 0, d * K >= -hi.r))))
        return out

    def format_value(self, what: str = "v") -> AVal:
        """A fresh finite format value (a contract's witness: the leaf facts tie it to the
        rounded values of a query through :meth:`format_value_facts`)."""
        v = self.fresh_value(what)
        self.constraints += [z3.Not(v.nan), z3.Not(v.pinf), z3.Not(v.ninf)]
        v.leaves = (Leaf(v),)
        return v

    # --- the basis ----------------------------------------------------------------------
    def input(self, x: Any) -> AIn:
        if isinstance(x, AIn):
            return x
        raise TypeError("abstract inputs are made with fresh_input()")

    def flag(self, p: Any) -> ABool:
        return p if isinstance(p, ABool) else ABool(p)

    def convert(self, x: AIn, *, rnd: Round) -> AVal:
        if not isinstance(x, AIn):
            raise TypeError("convert() takes a raw input")
        finite = z3.Not(z3.Or(x.pinf, x.ninf))
        if self.exact_inputs:
            # exact: the input is a format value (and an infinity converts to itself)
            v = AVal(_FALSE, x.pinf, x.ninf, x.r, x.neg)
            v.leaves = (Leaf(v, guard=finite),)
            return v
        # the phase-1 converter is its own rounding function (phase1_model), with its own key
        flush = "phase1" if self.sem.convert == "phase1" else self.sem.ftz_convert
        fin = self._rounded(x.r, rnd, flush=flush, kind="convert", zero_neg=x.neg,
                            guard=finite)
        # IEEE §5.4.2: converting an infinity is exact, with no exception
        return self._merge(_FALSE, finite, fin, x.pinf, x.ninf)

    def convert_recip(self, x: AIn, *, rnd: Round) -> AVal:
        # (woo's ray direction) one rounding of the exact 1/x, as convert(): the two
        # directed roundings of the engines (to binary64, then to the format) compose
        # into one for a format inside binary64; an infinite
        # input (a parallel axis) gives an unconstrained value (its designs ignore it)
        if not isinstance(x, AIn):
            raise TypeError("convert_recip() takes a raw input")
        if self.sem.convert == "phase1":
            # the engines run the phase-1 converter on binary64's directed 1/x: two roundings
            # that do not compose into one phase-1 step of the exact 1/x (its error and zero
            # facts are relative to the converter's own input), so no fact here would be sound
            raise InvalidParameter("--convert", "ieee for a design that takes the ray direction "
                                   "(convert_recip): the prover has no model of the phase-1 "
                                   "converter on binary64's 1/x", "phase1")
        finite = z3.Not(z3.Or(x.pinf, x.ninf))
        fin = self._rounded(1 / x.r, rnd, flush=self.sem.ftz_convert, kind="convert",
                            zero_neg=x.neg, guard=finite)
        return self._merge(_FALSE, finite, fin, _FALSE, _FALSE)

    def sub(self, a: AVal, b: AVal, *, rnd: Round) -> AVal:
        # IEEE §7.2: inf - inf of one sign is NaN; NaN propagates
        nan = z3.Or(a.nan, b.nan, z3.And(a.pinf, b.pinf), z3.And(a.ninf, b.ninf))
        both_fin = z3.And(a.finite, b.finite)
        # exact zero difference: +0, or -0 under RTN (§6.3); (-0) - (+0) = -0, (+0) - (-0) = +0.
        # zero_sign="rne" (FloPoCo's FPSub): the RNE sign in every direction, so +0 under RTN too
        a_zero, b_zero = z3.And(a.finite, a.r == 0), z3.And(b.finite, b.r == 0)
        rtn_neg = rnd is Round.DOWN and self.sem.zero_sign == "ieee"
        zero_neg = z3.If(z3.And(a_zero, b_zero, a.neg != b.neg), a.neg,
                         _TRUE if rtn_neg else _FALSE)
        fin = self._rounded(a.r - b.r, rnd, flush=self.sem.ftz_ops, kind="sub", zero_neg=zero_neg,
                            guard=both_fin)
        # Sterbenz: b/2 <= a <= 2b (same sign) makes a - b exact; under FTZ only if the
        # difference is not itself below 2^emin (it would be flushed). A rich fact.
        close = z3.Or(z3.And(a.r >= 0, b.r >= 0, 2 * a.r >= b.r, 2 * b.r >= a.r),
                      z3.And(a.r <= 0, b.r <= 0, 2 * a.r <= b.r, 2 * b.r <= a.r))
        d = a.r - b.r
        if self.fmt.ftz:
            nrm = self.consts("nrm")
            close = z3.And(close, z3.Or(d == 0, d >= nrm, d <= -nrm))
        todo = self._rich_todo[str(fin.r)]
        todo[1].append(z3.Implies(z3.And(both_fin, close), fin.r == d))
        todo[2].extend([fin, a, b])
        pinf = z3.And(z3.Not(nan), z3.Or(a.pinf, b.ninf))   # inf - finite, finite - (-inf): exact
        ninf = z3.And(z3.Not(nan), z3.Or(a.ninf, b.pinf))
        return self._merge(nan, both_fin, fin, pinf, ninf)

    def mul(self, a: AVal, b: AVal, *, rnd: Round) -> AVal:
        a_inf, b_inf = z3.Or(a.pinf, a.ninf), z3.Or(b.pinf, b.ninf)
        a_zero, b_zero = z3.And(a.finite, a.r == 0), z3.And(b.finite, b.r == 0)
        zero_inf = z3.Or(z3.And(a_inf, b_zero), z3.And(a_zero, b_inf))
        sign = z3.Xor(a.neg, b.neg)
        # IEEE §7.2: 0 * inf is NaN -- unless the multiplier defines it as a signed zero
        nan_zi = zero_inf if self.sem.zero_times_inf == "nan" else _FALSE
        nan = z3.Or(a.nan, b.nan, nan_zi)
        both_fin = z3.And(a.finite, b.finite)
        fin = self._rounded(a.r * b.r, rnd, flush=self.sem.ftz_ops, kind="mul", zero_neg=sign,
                            guard=both_fin)
        self._rich_todo[str(fin.r)][2].extend([fin, a, b])
        # a non-NaN product has the xor sign, zeros and infinities included (a defining
        # constraint of the rounded product: owned by it)
        self._owned.setdefault(str(fin.r), []).append((len(self.constraints),
                                                       len(self.constraints) + 1))
        self.constraints.append(z3.Implies(z3.And(both_fin, z3.Not(nan)), fin.neg == sign))
        inf = z3.And(z3.Not(nan), z3.Or(a_inf, b_inf), z3.Not(zero_inf))
        out = self._merge(nan, both_fin, fin, z3.And(inf, z3.Not(sign)), z3.And(inf, sign))
        if self.sem.zero_times_inf == "zero":
            zi = z3.And(z3.Not(a.nan), z3.Not(b.nan), zero_inf)
            out = AVal(out.nan, z3.And(out.pinf, z3.Not(zi)), z3.And(out.ninf, z3.Not(zi)),
                       z3.If(zi, z3.RealVal(0), out.r), z3.If(zi, sign, out.neg))
        return out

    def _merge(self, nan: Any, both_fin: Any, fin: AVal, pinf: Any, ninf: Any) -> AVal:
        """Combine the finite-operand result with the special-value cases."""
        inf_case = z3.And(z3.Not(nan), z3.Not(both_fin))
        return AVal(nan,
                    z3.If(nan, _FALSE, z3.If(both_fin, fin.pinf, pinf)),
                    z3.If(nan, _FALSE, z3.If(both_fin, fin.ninf, ninf)),
                    fin.r,
                    z3.If(inf_case, ninf, fin.neg), fin.leaves)

    def neg(self, a: AVal) -> AVal:
        return AVal(a.nan, a.ninf, a.pinf, -a.r, z3.Not(a.neg),
                    tuple(lf.negated() for lf in a.leaves))

    def _compared(self, a: AVal, b: AVal) -> None:
        if self.rich:
            self.constraints += self.monotone_facts(a, b)
            self.constraints += self.format_value_facts([a], [b])

    def lt(self, a: AVal, b: AVal) -> ABool:
        self._compared(a, b)
        ordered = z3.And(z3.Not(a.nan), z3.Not(b.nan))
        return ABool(z3.And(ordered, z3.Or(z3.And(a.ninf, z3.Not(b.ninf)),
                                           z3.And(z3.Not(a.pinf), b.pinf),
                                           z3.And(a.finite, b.finite, a.r < b.r))))

    def le(self, a: AVal, b: AVal) -> ABool:
        self._compared(a, b)
        ordered = z3.And(z3.Not(a.nan), z3.Not(b.nan))
        return ABool(z3.And(ordered, z3.Or(a.ninf, b.pinf, z3.And(a.finite, b.finite, a.r <= b.r))))

    def select(self, c: ABool, a: Any, b: Any) -> Any:
        if not isinstance(c, ABool):
            raise TypeError("select's condition must be a boolean of this backend")
        cb = c.b
        if isinstance(a, ABool) and isinstance(b, ABool):
            return ABool(z3.If(cb, a.b, b.b))
        if isinstance(a, AVal) and isinstance(b, AVal):
            return AVal(z3.If(cb, a.nan, b.nan), z3.If(cb, a.pinf, b.pinf),
                        z3.If(cb, a.ninf, b.ninf), z3.If(cb, a.r, b.r), z3.If(cb, a.neg, b.neg),
                        _leaves(a.leaves, b.leaves))
        raise TypeError("select needs two values or two booleans of this backend")

    def is_nan(self, a: AVal) -> ABool:
        return ABool(a.nan)

    def is_inf(self, a: AVal) -> ABool:
        return ABool(z3.Or(a.pinf, a.ninf))

    def is_zero(self, a: AVal) -> ABool:
        return ABool(z3.And(a.finite, a.r == 0))

    def sign_bit(self, a: AVal) -> ABool:
        return ABool(a.neg)

    def and_(self, p: ABool, q: ABool) -> ABool:
        return ABool(z3.And(p.b, q.b))

    def or_(self, p: ABool, q: ABool) -> ABool:
        return ABool(z3.Or(p.b, q.b))

    def not_(self, p: ABool) -> ABool:
        return ABool(z3.Not(p.b))

    def const(self, value: float) -> AVal:
        value = float(value)
        if value != value or math.isinf(value):
            # a leaf too (its facts apply only to finite values), so a mux of a constant
            # and a rounded value keeps its leaves
            v = AVal(_TRUE if value != value else _FALSE, _TRUE if value == math.inf else _FALSE,
                     _TRUE if value == -math.inf else _FALSE, z3.RealVal(0),
                     _TRUE if value == -math.inf else _FALSE)
            v.leaves = (Leaf(v),)
            return v
        neg = _TRUE if math.copysign(1.0, value) < 0 else _FALSE
        f = Fraction(value)
        if self.symbolic and f != 0:
            for name in PINNABLE:
                if abs(f) == self.consts.value(name):
                    self.pinned[name] = abs(f)
        if f != 0 and not _representable(f, self.fmt):
            raise InvalidParameter("constant", f"a value of {self.fmt.name}", value)
        v = AVal(_FALSE, _FALSE, _FALSE, _q(f), neg)
        v.leaves = (Leaf(v),)
        return v

    def const_bool(self, value: bool) -> ABool:
        return ABool(_TRUE if value else _FALSE)


def _representable(f: Fraction, fmt: Format) -> bool:
    a = abs(f)
    if a > fmt.max_finite or a < fmt.min_positive:
        return False
    e = a.numerator.bit_length() - a.denominator.bit_length()
    if Fraction(2) ** e > a:
        e -= 1
    qe = max(e, fmt.emin) - fmt.frac_bits
    return (a / Fraction(2) ** qe).denominator == 1
