"""Testbench files for RTL simulation: FloPoCo and IEEE words, vector sets, RTL result lists.

Layout and the choices behind it: ``docs/rtl-vectors.md``. In short:

**Words.** :func:`encode_flopoco` / :func:`decode_flopoco` write and read FloPoCo words of a
format (E = wE, M = wF): ``exn(2) sign(1) exponent(wE) fraction(wF)``, exception bits 00
zero, 01 normal, 10 infinity, 11 NaN, exponent biased by 2^(wE-1)-1, as one hex number of
ceil((3+wE+wF)/4) digits. :func:`encode_ieee` / :func:`decode_ieee` do the same for IEEE
754 interchange bit patterns ``sign exponent fraction`` (1+E+M bits).

>>> from raabb.formats import Format
>>> encode_flopoco([1.0, -0.0, float("inf")], Format(8, 7))
['13f80', '08000', '20000']
>>> decode_flopoco(['13f80', '08000', '20000'], Format(8, 7)).tolist()
[1.0, -0.0, inf]
>>> encode_ieee([1.0, -2.0], Format(5, 10))
['3c00', 'c000']

Only values of the format are encoded: a value that would need rounding raises. FloPoCo
words have no subnormals, so a non-zero value below the least normal raises too (what
``raabb vectors`` does about it is ``tiny``, below). FloPoCo also reads exponent fields 0
and 2^wE-1 as normal numbers (one binade beyond each end of IEEE's range): those words are
values of ``Format(E, M, "flopoco")`` (FloPoCo's range, ``--subnormals flopoco``) and are
refused for the IEEE-range modes. At E = 11 FloPoCo's top binade lies beyond binary64:
:func:`decode_flopoco` refuses those words (no binary64 holds them), and
:func:`flopoco_word_exact` writes a word from an exact (gmpy2) value.

**Vector sets.** :func:`build_vector_set` draws a workload, turns each binary64 input into
the word the RTL's input port takes (``ports``), and decides every vector with the model
(:func:`raabb.sweep.check_vectors`: :func:`raabb.run.decide` and the exact reference) *on
exactly the values the ports carry*. :func:`write_vector_set` writes the files and a JSON
manifest; :func:`read_vector_set` reads them back (decoding the words, not trusting a
side file). :func:`read_rtl_results` parses a simulation's hit/miss list and
:func:`compare` scores it against the model.

``ports="wide"``
    the ports carry the input format (binary64): the RTL's phase 1 rounds each input to
    [RTN, RTP] itself (paper §V). The decisions are the model's on the workload's vectors.
``ports="narrow"``
    the ports carry the target format, each binary64 input rounded once in
    ``port_rounding`` (``rne``, ``rtn``, ``rtp`` or ``rtz``; the authors' testbench slices the
    top bits of a binary64 FloPoCo word, which is ``rtz``), correctly rounded; the decisions
    are the model's on the rounded vectors, through its own converter (``--convert ieee``:
    the identity; ``--convert phase1``: the authors' adders, one ulp outward). A vector the
    rounding makes invalid (an inverse direction rounded to 0 or infinity, a coordinate to
    infinity) is skipped and the next one of the stream taken; the manifest counts them.
``ports="split"``
    the ports carry the converter's outputs, UP and LOW words of the target format for each
    input (the authors' wF = 52 design, which has no phase 1): :data:`SPLIT_PORTS`. The
    decisions are the model's on the workload's vectors (vectors.txt keeps them).

``tiny`` (FloPoCo only): a port value below the least normal is refused (``error``, naming
the row and the field) or written as a zero of its sign (``flush``, the convention of
FloPoCo's IEEE input converter, which says "subnormal inputs must be flushed to zero"); the
decisions are then those of the flushed vector.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import re
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from raabb import __version__
from raabb import vectors as vectors_mod
from raabb.arith import Algorithm, Round
from raabb.errors import InvalidParameter, InvalidVectors
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics
from raabb.vectors import Vectors

ENCODINGS = ("flopoco", "ieee-hex")
PORT_MODES = ("wide", "narrow", "split")
PORT_ROUNDINGS = ("rne", "rtn", "rtp", "rtz")
TINY_POLICIES = ("error", "flush")
#: the RTL's 12 floating-point ports of one vector, in file order (the paper's names:
#: x0 the origin, x1 the box minimum, x2 the box maximum, id the inverse direction --
#: the authors' Ray_AABB.v calls the last three divx, divy, divz)
PORTS = ("x0", "y0", "z0", "x1", "y1", "z1", "x2", "y2", "z2", "idx", "idy", "idz")
#: the raabb field of each port
PORT_FIELDS = tuple(f"{f}.{a}" for f in ("origin", "box_min", "box_max", "inv_dir")
                    for a in vectors_mod.AXES)
#: the three parallel flags (the authors' ports x, y, z), in file order
FLAG_PORTS = ("x", "y", "z")
#: ``--ports split``: the 18 phase-1 words of one vector, in the port order of the authors'
#: N = 52 design (``Ray_AABB_11_52_pipelined_correctR/Ray_AABB.v``: separate UP/LOW ports,
#: no phase-1 adders; its flags x, y, z go to parallel.hex as for the other modes)
SPLIT_PORTS = ("x0UP", "x0LOW", "y0UP", "y0LOW", "z0UP", "z0LOW", "x1LOW", "y1LOW", "z1LOW",
               "x2UP", "y2UP", "z2UP", "divxUP", "divxLOW", "divyUP", "divyLOW", "divzUP",
               "divzLOW")
#: (raabb field, axis, rounding) of each split port: UP = the converter's RTP, LOW = RTN
SPLIT_SOURCES = tuple((f, a, r) for f, rs in (("origin", "ud"), ("box_min", "d"),
                                               ("box_max", "u"), ("inv_dir", "ud"))
                      for a in range(3) for r in rs)
#: the raabb name of each split port (``origin.x:up``)
SPLIT_FIELDS = tuple(f"{f}.{vectors_mod.AXES[a]}:{'up' if r == 'u' else 'low'}"
                     for f, a, r in SPLIT_SOURCES)

SCHEMA = "raabb.rtl-vectors/1"
MANIFEST = "manifest.json"
FILES = {"inputs": "inputs.hex", "parallel": "parallel.hex", "expected": "expected.txt",
         "vectors": "vectors.txt", "source_vectors": "source_vectors.txt",
         "phase1_low": "phase1_low.hex", "phase1_up": "phase1_up.hex",
         "rtl_results": "hit_miss.txt"}
#: the most vectors one set may hold (12 words a vector: 12 million lines)
N_MAX = 1_000_000
_U64 = np.uint64


# --- word geometry ---------------------------------------------------------------------------
def word_bits(fmt: Format, encoding: str) -> int:
    """Bits of one word: 3 + E + M (FloPoCo) or 1 + E + M (IEEE).

    >>> word_bits(Format(11, 52), "flopoco"), word_bits(Format(11, 52), "ieee-hex")
    (66, 64)
    """
    _check_encoding(encoding)
    return (3 if encoding == "flopoco" else 1) + fmt.exp_bits + fmt.frac_bits


def hex_digits(fmt: Format, encoding: str) -> int:
    """Hex digits of one word (zero-padded on the left)."""
    return -(-word_bits(fmt, encoding) // 4)


def layout(fmt: Format, encoding: str) -> str:
    """The bit fields of a word, MSB first, as Verilog ranges.

    >>> layout(Format(8, 7), "flopoco")
    'exn[17:16] sign[15] exponent[14:7] fraction[6:0]'
    """
    e, m = fmt.exp_bits, fmt.frac_bits
    top = word_bits(fmt, encoding) - 1
    head = f"exn[{top}:{top - 1}] " if encoding == "flopoco" else ""
    return (head + f"sign[{e + m}] exponent[{e + m - 1}:{m}] "
            + (f"fraction[{m - 1}:0]" if m > 1 else "fraction[0]"))


def _check_encoding(encoding: str) -> None:
    if encoding not in ENCODINGS:
        raise InvalidParameter("--encoding", "one of " + ", ".join(ENCODINGS), encoding)


# --- classification of binary64 values against a format ---------------------------------------
@dataclasses.dataclass(frozen=True)
class _Fields:
    """Per value: sign bit, kind (0 zero, 1 normal, 2 inf, 3 NaN, 4 subnormal, -1 not a
    value of the format), biased exponent and fraction field (IEEE layout)."""

    sign: np.ndarray
    kind: np.ndarray
    bexp: np.ndarray
    frac: np.ndarray


def _fields(values: Any, fmt: Format) -> _Fields:
    x = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    sign = np.signbit(x)                                   # also the sign of a NaN
    kind = np.full(x.shape, -1, np.int8)
    bexp = np.zeros(x.shape, np.int64)
    frac = np.zeros(x.shape, _U64)
    kind[x == 0] = 0
    kind[np.isinf(x)] = 2
    kind[np.isnan(x)] = 3
    fin = np.isfinite(x) & (x != 0)
    m, ex = np.frexp(np.abs(np.where(fin, x, 1.0)))       # |x| = m 2^ex, m in [1/2, 1)
    e = ex.astype(np.int64) - 1                            # |x| = sig 2^e, sig in [1, 2)
    t = np.ldexp(m, fmt.frac_bits + 1)                     # sig 2^M: an integer iff on the grid
    normal = fin & (e >= fmt.emin) & (e <= fmt.emax) & (t == np.floor(t))
    kind[normal] = 1
    bexp[normal] = e[normal] + fmt.bias
    frac[normal] = (t[normal] - 2.0 ** fmt.frac_bits).astype(_U64)   # exact: < 2^52
    if not fmt.ftz:
        # |x| = k 2^(emin - M) with 1 <= k < 2^M; the shift is exact below 2^emin (larger
        # lanes may overflow: they are not subnormals and are masked out)
        with np.errstate(over="ignore"):
            k = np.ldexp(np.abs(np.where(fin, x, 0.0)), fmt.frac_bits - fmt.emin)
        sub = fin & (e < fmt.emin) & (k == np.floor(k))
        kind[sub] = 4
        frac[sub] = k[sub].astype(_U64)
    return _Fields(sign, kind, bexp, frac)


def representable(values: Any, fmt: Format, encoding: str = "ieee-hex") -> np.ndarray:
    """Whether each binary64 value can be written as a word of ``fmt`` without rounding:
    ±0, ±inf, NaN, a normal value of the format, or (IEEE encoding of a format with
    subnormals only) a subnormal. FloPoCo words hold no subnormals."""
    _check_encoding(encoding)
    kind = _fields(values, fmt).kind
    ok = kind >= 0
    if encoding == "flopoco":
        ok &= kind != 4
    return ok


def _refuse(values: Any, ok: np.ndarray, fmt: Format, encoding: str) -> None:
    i = int(np.argmin(ok))
    x = float(np.asarray(values, dtype=np.float64).reshape(-1)[i])
    what = ("normal, zero, infinite or NaN: FloPoCo words have no subnormals"
            if encoding == "flopoco" else "representable without rounding")
    raise InvalidParameter(f"values[{i}]", f"a value of {fmt.name} ({what})", x.hex())


def _words(ints: Iterable[int], digits: int) -> list[str]:
    return [format(w, f"0{digits}x") for w in ints]


# --- FloPoCo words ------------------------------------------------------------------------------
#: FloPoCo's exception field per kind (zero, normal, inf, NaN)
_EXN = np.array([0, 1, 2, 3], np.int64)


def encode_flopoco(values: Any, fmt: Format) -> list[str]:
    """FloPoCo words (hex strings) of binary64 values of ``fmt``.

    Zero, infinity and NaN keep their sign bit and have exponent and fraction fields 0.

    Raises:
        InvalidParameter: naming ``values[i]``, for the first value that is not a value of
            the format (it would need rounding, or is a subnormal).
    """
    ok = representable(values, fmt, "flopoco")
    if not ok.all():
        _refuse(values, ok, fmt, "flopoco")
    f = _fields(values, fmt)
    e, m = fmt.exp_bits, fmt.frac_bits
    low = ((f.sign.astype(_U64) << _U64(e + m)) | (f.bexp.astype(_U64) << _U64(m)) | f.frac)
    exn = _EXN[f.kind]
    shift = 1 + e + m
    return _words(((int(a) << shift) | int(b) for a, b in zip(exn, low)),
                  hex_digits(fmt, "flopoco"))


def flopoco_word_exact(value: Any, fmt: Format) -> str:
    """The FloPoCo word of an exact value of ``fmt`` (a gmpy2 mpfr or a float), also one no
    binary64 holds (FloPoCo's E = 11 top binade; at M = 52 its bottom binade's odd
    multiples of 2^-1075).

    >>> import gmpy2
    >>> flopoco_word_exact(gmpy2.mul_2exp(gmpy2.mpfr(1), 1024), Format(11, 4, "flopoco"))
    '17ff0'
    """
    import gmpy2

    v = gmpy2.mpfr(value, 64) if not isinstance(value, type(gmpy2.mpfr(0))) else value
    e, m = fmt.exp_bits, fmt.frac_bits
    sign = 1 if gmpy2.is_signed(v) else 0
    if gmpy2.is_nan(v):
        exn, field = 3, 0
    elif gmpy2.is_infinite(v):
        exn, field = 2, 0
    elif gmpy2.is_zero(v):
        exn, field = 0, 0
    else:
        mant, ex = abs(v).as_mantissa_exp()          # |v| = mant * 2^ex, integers
        mant, ex = int(mant), int(ex)
        top = mant.bit_length() - 1 + ex             # |v| in [2^top, 2^(top + 1))
        shift = top - m - ex                         # the M fraction bits below the top bit
        sig = mant >> shift if shift >= 0 else mant << -shift
        if (sig << shift if shift >= 0 else sig >> -shift) != mant or not (
                fmt.emin <= top <= fmt.emax):
            raise InvalidParameter("value", f"a normal value of {fmt.name}", str(v))
        exn, field = 1, ((top + fmt.bias) << m) | (sig - (1 << m))
    return format((exn << (1 + e + m)) | (sign << (e + m)) | field, f"0{hex_digits(fmt, 'flopoco')}x")


#: hex digit value of each byte (255: not a hex digit)
_NIBBLE = np.full(256, 255, np.uint8)
for _k, _c in enumerate(b"0123456789abcdef"):
    _NIBBLE[_c] = _k
    _NIBBLE[bytes([_c]).upper()[0]] = _k


def _parse_hex(words: Sequence[str], fmt: Format, encoding: str) -> tuple[np.ndarray, np.ndarray]:
    """The words as integers, vectorised: (hi, lo) uint64 arrays of bits 64.. and 0..63.

    Raises:
        InvalidParameter: naming ``words[i]`` of the first token that is not a hex word of
            the width (``_`` separators are allowed).
    """
    digits, bits = hex_digits(fmt, encoding), word_bits(fmt, encoding)
    if words and all(isinstance(w, bytes) for w in words[:1]):     # the file readers' tokens
        toks_b = [w if b"_" not in w else w.replace(b"_", b"") for w in words]
        n = len(toks_b)
        lens = np.fromiter(map(len, toks_b), np.int64, n)
        raw = np.frombuffer(b"".join(t.rjust(digits, b"0")[:digits] for t in toks_b), np.uint8)
        words = [w.decode("ascii", "replace") for w in words] if (
            (lens == 0) | (lens > digits)).any() else words
    else:
        toks = [str(w).strip().replace("_", "") for w in words]
        n = len(toks)
        lens = np.fromiter(map(len, toks), np.int64, n)
        text = "".join(t.rjust(digits, "0")[:digits] for t in toks)
        try:
            raw = np.frombuffer(text.encode("ascii"), np.uint8)
        except UnicodeEncodeError:
            raw = np.frombuffer(text.encode("ascii", "replace"), np.uint8)
    bad = (lens == 0) | (lens > digits)
    hi, lo, bad = _hex_matrix(raw.reshape(n, digits), fmt, encoding, bad)
    if bad.any():
        i = int(np.argmax(bad))
        w = words[i]
        raise InvalidParameter(f"words[{i}]", f"a {bits}-bit {encoding} word of {fmt.name} "
                               f"(at most {digits} hex digits)",
                               w.decode("ascii", "replace") if isinstance(w, bytes) else str(w))
    return hi, lo


def _hex_matrix(raw: np.ndarray, fmt: Format, encoding: str,
                bad: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(hi, lo, bad) of words given as an (n, digits) uint8 matrix of ASCII hex digits,
    right-aligned (left-padded with "0"): bad marks rows that are not words of the width."""
    n, digits = raw.shape
    bits = word_bits(fmt, encoding)
    if bad is None:
        bad = np.zeros(n, bool)
    nib = _NIBBLE[raw]
    bad = bad | (nib == 255).any(axis=1)
    nib &= 15                                    # bad rows are refused; keep them in range
    lo = np.zeros(n, _U64)
    hi = np.zeros(n, _U64)
    for k in range(digits):                      # column k has weight 16^(digits-1-k)
        e = digits - 1 - k
        col = nib[:, k].astype(_U64)             # one column at a time: small temporaries
        if e < 16:
            lo |= col << _U64(4 * e)
        else:
            hi |= col << _U64(4 * (e - 16))
    if bits < 64:
        bad |= (hi != 0) | ((lo >> _U64(bits)) != 0)
    else:
        bad |= (hi >> _U64(bits - 64)) != 0
    return hi, lo, bad


@dataclasses.dataclass
class _Words:
    """Words as the file readers hold them: an (n, digits) uint8 matrix of right-aligned
    ASCII hex digits, ``bad`` rows that did not fit, and each word's text for messages."""

    raw: np.ndarray
    bad: np.ndarray

    def __len__(self) -> int:
        return len(self.raw)

    def __getitem__(self, i: int) -> str:
        return bytes(self.raw[i]).lstrip(b"0").decode("ascii", "replace") or "0"


def _show(w: Any) -> str:
    return w.decode("ascii", "replace") if isinstance(w, bytes) else str(w)


def _word_fields(words: Any, fmt: Format, encoding: str) -> tuple[np.ndarray, ...]:
    """(top, sign, bexp, frac) int64 arrays of each word: ``top`` is the bits above the
    sign (FloPoCo's exception field; 0 for IEEE words). ``words``: strings, or a
    :class:`_Words` matrix from the file readers."""
    if isinstance(words, _Words):
        hi, lo, bad = _hex_matrix(words.raw, fmt, encoding, words.bad)
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidParameter(f"words[{i}]", f"a {word_bits(fmt, encoding)}-bit "
                                   f"{encoding} word of {fmt.name} (at most "
                                   f"{hex_digits(fmt, encoding)} hex digits)", words[i])
    else:
        hi, lo = _parse_hex(words, fmt, encoding)
    e, m = fmt.exp_bits, fmt.frac_bits
    frac = (lo & _U64((1 << m) - 1)).astype(np.int64)
    bexp = ((lo >> _U64(m)) & _U64((1 << e) - 1)).astype(np.int64)
    sign = ((lo >> _U64(e + m)) & _U64(1)).astype(bool)
    s_top = 1 + e + m
    if s_top < 64:
        top = (lo >> _U64(s_top)) | (hi << _U64(64 - s_top))
    else:
        top = hi
    return top.astype(np.int64), sign, bexp, frac


def decode_flopoco(words: Sequence[str], fmt: Format) -> np.ndarray:
    """The binary64 values of FloPoCo words of ``fmt`` (float64 array).

    The exponent and fraction fields of a zero, infinity or NaN are ignored (FloPoCo does
    not define them). A NaN keeps its sign bit.

    Raises:
        InvalidParameter: naming ``words[i]``: not a hex word of the width, or a normal
            word with exponent field 0 or 2^wE-1 (FloPoCo's extra binades, outside raabb's
            model of the format).
    """
    exn, sign, bexp, frac = _word_fields(words, fmt, "flopoco")
    e, m = fmt.exp_bits, fmt.frac_bits
    extra = (exn == 1) & ((bexp == 0) | (bexp == (1 << e) - 1))
    if extra.any() and not fmt.flopoco:
        i = int(np.argmax(extra))
        raise InvalidParameter(f"words[{i}]", f"a FloPoCo word of {fmt.name} with exponent "
                               f"field in 1..{(1 << e) - 2} (fields 0 and {(1 << e) - 1} are "
                               "FloPoCo's extra binades, outside IEEE's exponent range: "
                               "model them with --subnormals flopoco or --datapath flopoco)",
                               _show(words[i]))
    beyond = (exn == 1) & (bexp - fmt.bias > 1023)
    if fmt.flopoco and e == 11 and m == 52:     # 2^-1023 * (1 + odd / 2^52): not a binary64
        beyond |= (exn == 1) & (bexp == 0) & ((frac & 1) == 1)
    if beyond.any():
        i = int(np.argmax(beyond))
        raise InvalidParameter(f"words[{i}]", f"a FloPoCo word of {fmt.name} whose value a "
                               "binary64 holds (raabb's vectors are binary64)", _show(words[i]))
    with np.errstate(over="ignore"):   # lanes of zeros, infinities and NaN are replaced
        mag = np.ldexp(1.0 + np.ldexp(frac.astype(np.float64), -m), bexp - fmt.bias)
    mag = np.select([exn == 0, exn == 2, exn == 3], [0.0, np.inf, np.nan], mag)
    return np.copysign(mag, np.where(sign, -1.0, 1.0))   # copysign also signs a NaN


# --- IEEE interchange words ---------------------------------------------------------------------
def encode_ieee(values: Any, fmt: Format) -> list[str]:
    """IEEE 754 interchange bit patterns (hex strings) of binary64 values of ``fmt``.

    A NaN is written as the quiet NaN with fraction ``1 << (M-1)`` and the value's sign bit.
    Subnormals are encoded when the format has them (``subnormals="ieee"``).

    Raises:
        InvalidParameter: naming ``values[i]``, for the first value that is not a value of
            the format.
    """
    ok = representable(values, fmt, "ieee-hex")
    if not ok.all():
        _refuse(values, ok, fmt, "ieee-hex")
    f = _fields(values, fmt)
    e, m = fmt.exp_bits, fmt.frac_bits
    top = (1 << e) - 1
    # zero and subnormal: exponent field 0; infinity and NaN: all ones
    bexp = np.select([f.kind == 1, (f.kind == 2) | (f.kind == 3)], [f.bexp, top], 0).astype(_U64)
    frac = np.where(f.kind == 3, _U64(1 << (m - 1)), np.where(f.kind == 2, _U64(0), f.frac))
    bits = (f.sign.astype(_U64) << _U64(e + m)) | (bexp << _U64(m)) | frac.astype(_U64)
    return _words((int(b) for b in bits), hex_digits(fmt, "ieee-hex"))


def decode_ieee(words: Sequence[str], fmt: Format) -> np.ndarray:
    """The binary64 values of IEEE interchange bit patterns of ``fmt`` (float64 array).

    Raises:
        InvalidParameter: naming ``words[i]``: not a hex word of the width, or a subnormal
            pattern of a flush-to-zero format (not a value of it).
    """
    _, sign, bexp, frac_i = _word_fields(words, fmt, "ieee-hex")
    frac = frac_i.astype(np.float64)
    e, m = fmt.exp_bits, fmt.frac_bits
    top = (1 << e) - 1
    sub = (bexp == 0) & (frac != 0)
    if fmt.ftz and sub.any():
        i = int(np.argmax(sub))
        raise InvalidParameter(f"words[{i}]", f"a value of {fmt.name}, which has no subnormals",
                               _show(words[i]))
    with np.errstate(over="ignore"):   # the all-ones lanes are replaced by inf / NaN
        normal = np.ldexp(1.0 + np.ldexp(frac, -m), bexp - fmt.bias)
    mag = np.select([(bexp == top) & (frac == 0), bexp == top, bexp == 0],
                    [np.inf, np.nan, np.ldexp(frac, fmt.emin - m)], normal)
    return np.copysign(mag, np.where(sign, -1.0, 1.0))   # copysign also signs a NaN


def encode(values: Any, fmt: Format, encoding: str) -> list[str]:
    """:func:`encode_flopoco` or :func:`encode_ieee` by name."""
    _check_encoding(encoding)
    return (encode_flopoco if encoding == "flopoco" else encode_ieee)(values, fmt)


def decode(words: Sequence[str], fmt: Format, encoding: str) -> np.ndarray:
    """:func:`decode_flopoco` or :func:`decode_ieee` by name."""
    _check_encoding(encoding)
    return (decode_flopoco if encoding == "flopoco" else decode_ieee)(words, fmt)


# --- ports ------------------------------------------------------------------------------------
def port_values(v: Vectors) -> np.ndarray:
    """The (n, 12) binary64 values of the 12 ports (:data:`PORTS` order: origin, box min,
    box max, inverse direction; raabb's :class:`Vectors` order differs)."""
    return np.concatenate([v.origin, v.box_min, v.box_max, v.inv_dir], axis=1)


def vectors_from_ports(values: np.ndarray, parallel: np.ndarray) -> Vectors:
    """The inverse of :func:`port_values`."""
    a = np.asarray(values, dtype=np.float64).reshape(-1, 12)
    return Vectors(a[:, 0:3], a[:, 9:12], a[:, 3:6], a[:, 6:9], parallel)


def round_to_format(x: np.ndarray, fmt: Format, sem: Semantics, rounding: str) -> np.ndarray:
    """Binary64 values rounded to ``fmt`` by the model's converter (``ar.convert``, so with
    ``sem.ftz_convert`` under flush-to-zero); ``rtz`` is RTN for a value with a clear sign
    bit and RTP for one with it set."""
    from raabb.backends.numpy import NumpyArith

    if rounding not in PORT_ROUNDINGS:
        raise InvalidParameter("--port-rounding", "one of " + ", ".join(PORT_ROUNDINGS),
                               rounding)
    ar = NumpyArith(fmt, sem)
    x = np.ascontiguousarray(x, dtype=np.float64)
    flat = ar.input(x.reshape(-1))

    def cvt(rnd: Round) -> np.ndarray:
        return np.broadcast_to(ar.convert(flat, rnd=rnd).a, flat.a.shape)

    if rounding == "rtz":
        out = np.where(np.signbit(flat.a), cvt(Round.UP), cvt(Round.DOWN))
    else:
        out = cvt({"rne": Round.NEAREST, "rtn": Round.DOWN, "rtp": Round.UP}[rounding])
    return np.array(out).reshape(x.shape)


def split_values(v: Vectors, fmt: Format, sem: Semantics) -> np.ndarray:
    """The (n, 18) values of the split ports (:data:`SPLIT_PORTS`): every input through the
    model's converter, RTP for UP and RTN for LOW (``ar.convert``, so ``sem.convert`` and
    the flush modes apply). At FloPoCo's E = 11 a value beyond binary64 is
    :data:`raabb.backends.numpy.ESCAPE` (see :func:`split_words`)."""
    from raabb.backends.numpy import NumpyArith

    ar = NumpyArith(fmt, sem)
    out = np.empty((len(v), len(SPLIT_PORTS)))
    for k, (f, a, r) in enumerate(SPLIT_SOURCES):
        x = ar.input(np.ascontiguousarray(getattr(v, f)[:, a]))
        rnd = Round.UP if r == "u" else Round.DOWN
        out[:, k] = np.broadcast_to(ar.convert(x, rnd=rnd).a, (len(v),))
    return out


def _escaped(vals: np.ndarray) -> np.ndarray:
    from raabb.backends.numpy import ESCAPE_BITS

    a = np.ascontiguousarray(vals, dtype=np.float64)
    return (a.view(np.int64) & ((1 << 63) - 1)) == ESCAPE_BITS


def _words_of(vals: np.ndarray, fmt: Format, encoding: str, exact: Any) -> list[str]:
    """Words of converter outputs; an ESCAPE lane (a FloPoCo E = 11 value beyond binary64)
    is written from ``exact(i)``, the gmpy2 model's value for flat lane i."""
    flat = np.ascontiguousarray(vals, dtype=np.float64).reshape(-1)
    esc = _escaped(flat)
    if not esc.any():
        return encode(flat, fmt, encoding)
    words = encode(np.where(esc, 0.0, flat), fmt, encoding)
    for i in np.flatnonzero(esc):
        words[i] = flopoco_word_exact(exact(int(i)), fmt)
    return words


def split_words(v: Vectors, fmt: Format, sem: Semantics, encoding: str) -> list[str]:
    """The words of :func:`split_values`, 18 a vector; values beyond binary64 (FloPoCo's
    E = 11 range) come from the gmpy2 model's converter, written exactly."""
    from raabb.backends.mpfr import MpfrArith

    vals = split_values(v, fmt, sem)
    mar = MpfrArith(fmt, sem)

    def exact(i: int) -> Any:
        r, k = divmod(i, len(SPLIT_PORTS))
        f, a, rr = SPLIT_SOURCES[k]
        x = float(getattr(v, f)[r, a])
        return mar.convert(mar.input(x), rnd=Round.UP if rr == "u" else Round.DOWN).v

    return _words_of(vals, fmt, encoding, exact)


def _invalid_masks(v: Vectors) -> dict[str, np.ndarray]:
    """Rows breaking the rules of :meth:`Vectors.validate`, per rule (the final set is
    validated as well, so a rule missed here fails loudly rather than silently)."""
    par = v.parallel
    return {
        "a coordinate is infinite": (np.isinf(v.origin) | np.isinf(v.box_min)
                                     | np.isinf(v.box_max)).any(axis=1),
        "an inverse direction is 0 or infinite on a non-parallel axis":
            (~par & ((v.inv_dir == 0) | np.isinf(v.inv_dir))).any(axis=1),
        "a value is NaN": np.concatenate([np.isnan(getattr(v, f)) for f in
                                          vectors_mod.FLOAT_FIELDS], axis=1).any(axis=1),
        "box min > box max": (v.box_min > v.box_max).any(axis=1),
    }


# --- vector sets ----------------------------------------------------------------------------
@dataclasses.dataclass
class VectorSet:
    """A testbench vector set: the port values and the model's decisions for them.

    Attributes:
        vectors: what the ports carry, as binary64 :class:`Vectors` (port values).
        source: the workload's vectors these were made from (equal to ``vectors`` unless
            ``ports="narrow"`` rounded them or ``tiny="flush"`` flushed a value).
        index: each row's position in the workload's stream.
        model_hit, exact_hit: the model's decision at ``fmt`` and the exact answer, for
            ``vectors``. source_exact_hit: the exact answer for ``source``.
        skipped: vectors of the stream left out, per reason (invalid after rounding).
        flushed: values written as zero under ``tiny="flush"``.
    """

    fmt: Format
    sem: Semantics
    algorithm: str
    encoding: str
    ports: str
    port_rounding: str | None
    tiny: str
    workload: str
    seed: int
    vectors: Vectors
    source: Vectors
    index: np.ndarray
    model_hit: np.ndarray
    exact_hit: np.ndarray
    source_exact_hit: np.ndarray
    skipped: dict[str, int]
    flushed: int
    counts: dict[str, int]

    @property
    def port_format(self) -> Format:
        return wide_port_format(self.fmt, self.encoding) if self.ports == "wide" else self.fmt

    def kinds(self) -> np.ndarray | None:
        return vectors_mod.kinds_at(self.workload, self.index)


def wide_port_format(fmt: Format, encoding: str = "flopoco") -> Format:
    """The format of wide ports: binary64, or for a FloPoCo-range datapath with FloPoCo
    words FloPoCo's (11, 52) format, whose exponent field 0 also holds the binary64
    subnormals in [2^-1023, 2^-1022) exactly (a binary64 FloPoCo word of the authors' kind)."""
    return Format(11, 52, "flopoco") if fmt.flopoco and encoding == "flopoco" else FLOAT64


def _tiny_mask(values: np.ndarray, fmt: Format) -> np.ndarray:
    """Non-zero finite values below the least normal of ``fmt``."""
    a = np.abs(values)
    return np.isfinite(a) & (a != 0) & (a < float(fmt.min_normal))


def _check_options(encoding: str, ports: str, port_rounding: str | None, tiny: str,
                   n: int) -> str | None:
    _check_encoding(encoding)
    if ports not in PORT_MODES:
        raise InvalidParameter("--ports", "one of " + ", ".join(PORT_MODES), ports)
    if ports != "narrow" and port_rounding is not None:
        raise InvalidParameter("--port-rounding", "given only with --ports narrow (wide "
                               "ports carry the binary64 inputs unrounded, split ports the "
                               "converter's outputs)", port_rounding)
    if ports == "narrow":
        port_rounding = port_rounding or "rne"
        if port_rounding not in PORT_ROUNDINGS:
            raise InvalidParameter("--port-rounding", "one of " + ", ".join(PORT_ROUNDINGS),
                                   port_rounding)
    if tiny not in TINY_POLICIES:
        raise InvalidParameter("--tiny", "one of " + ", ".join(TINY_POLICIES), tiny)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= N_MAX:
        raise InvalidParameter("--n", f"an integer in 1..{N_MAX:_}", n)
    return port_rounding


def build_vector_set(alg: Algorithm, fmt: Format, workload: str, n: int, seed: int,
                     sem: Semantics = DEFAULT_SEMANTICS, *, encoding: str = "flopoco",
                     ports: str = "wide", port_rounding: str | None = None,
                     tiny: str = "error") -> VectorSet:
    """n vectors of a seeded workload as the RTL's ports take them, with the model's
    decisions for exactly those port values (module docstring: ``ports``, ``tiny``).

    The stream is read in order; a vector that is invalid once rounded (``narrow``) or
    flushed is skipped, and counted per reason in ``skipped``.

    Raises:
        InvalidParameter: a parameter out of range; or, with ``tiny="error"``, a kept
            vector with a port value FloPoCo cannot hold, naming the row (its position in
            the stream), the port and the value.
    """
    from raabb.reference import exact_hits
    from raabb.sweep import check_vectors

    from raabb.backends.count import refuse_direction

    port_rounding = _check_options(encoding, ports, port_rounding, tiny, n)
    sem.check_format(fmt)
    refuse_direction(alg, fmt, sem, what="the vector files")
    if ports != "wide" and fmt.flopoco and encoding != "flopoco":
        raise InvalidParameter("--encoding", f"flopoco for {ports} ports of {fmt.name} (IEEE "
                               "interchange words cannot hold FloPoCo's extra binades)", encoding)
    if ports == "split" and encoding == "flopoco" and not fmt.ftz:
        raise InvalidParameter("--subnormals", "ftz or flopoco for --ports split with FloPoCo "
                               "words (the converter's outputs must be FloPoCo words, which "
                               "have no subnormals)", fmt.subnormals)
    # split ports carry the converter's outputs: nothing is flushed before it (no --tiny)
    vectors_mod.get_workload(workload)
    seed = vectors_mod.check_seed(seed)
    pfmt = wide_port_format(fmt, encoding) if ports != "narrow" else fmt

    kept: list[Vectors] = []
    kept_src: list[Vectors] = []
    kept_idx: list[np.ndarray] = []
    skipped: dict[str, int] = {}
    flushed = 0
    have = start = 0
    # bounded: a workload the rounding wrecks fails with a message instead of looping
    limit = 8 * n + 4 * vectors_mod.SHARD_SIZE
    while have < n:
        if start >= limit:
            raise InvalidParameter(
                "--n", f"at most the {have} vectors that stay valid in the first {start} of "
                f"the stream at {pfmt.name} ports", n,
                hint="skipped: " + "; ".join(f"{k}: {c}" for k, c in skipped.items()))
        stop = start + max(n - have, 1024)
        src = vectors_mod.stream(workload, seed, start, stop)
        vals = port_values(src)
        if ports == "narrow":
            # the port word is the testbench's rounding, correctly rounded (rtz: the
            # authors' bit slicing), not the datapath's own converter
            with np.errstate(all="ignore"):
                vals = round_to_format(vals, fmt, dataclasses.replace(sem, convert="ieee"),
                                       port_rounding)
        small = (_tiny_mask(vals, pfmt) if encoding == "flopoco" and ports != "split"
                 else np.zeros(vals.shape, bool))
        if tiny == "flush":
            # FloPoCo's input convention: a zero of the value's sign
            vals = np.where(small, np.copysign(0.0, vals), vals)
        port = vectors_from_ports(vals, src.parallel)
        masks = _invalid_masks(port)
        bad = np.zeros(len(port), bool)
        first_reason = {}
        for reason, m in masks.items():
            first_reason[reason] = m & ~bad      # each row counted under its first reason
            bad |= m
        take = np.flatnonzero(~bad)[: n - have]
        used = int(take[-1]) + 1 if len(take) else len(port)   # rows of this chunk passed over
        for reason, m in first_reason.items():
            c = int(m[:used].sum())
            if c:
                skipped[reason] = skipped.get(reason, 0) + c
        if tiny == "error" and small[take].any():
            r, k = np.argwhere(small[take])[0]
            row, x = start + int(take[r]), float(np.asarray(vals)[take[r], k])
            raise InvalidParameter(
                "--tiny", "flush when a port value is below the least normal", "error",
                hint=f"row {row}, port {PORTS[k]} ({PORT_FIELDS[k]}) is {x.hex()}, below the "
                f"least normal {float(pfmt.min_normal).hex()} of {pfmt.name}: FloPoCo words "
                "have no subnormals; use --tiny flush (a zero of its sign, as FloPoCo's input "
                "converter) or --encoding ieee-hex"
                + (", or --subnormals ftz" if ports == "narrow" else ""))
        flushed += int(small[take].sum())
        kept.append(port[take])
        kept_src.append(src[take])
        kept_idx.append(start + take)
        have += len(take)
        start = stop
    v = Vectors.concat(kept).validate("the port values")
    source = Vectors.concat(kept_src)
    index = np.concatenate(kept_idx).astype(np.int64)
    res = check_vectors(alg, fmt, v, sem)
    hit, exact = res.hit, res.exact
    src_exact = exact if v.equals(source) else exact_hits(source)
    counts = {"n": len(v), "model_hits": int(hit.sum()), "exact_hits": int(exact.sum()),
              "false_hits": int((hit & ~exact).sum()), "false_misses": int((exact & ~hit).sum()),
              "source_exact_hits": int(src_exact.sum()),
              "exact_changed_hit_to_miss": int((src_exact & ~exact).sum()),
              "exact_changed_miss_to_hit": int((~src_exact & exact).sum()),
              # what a testbench scoring against the unrounded vectors calls false misses
              "source_false_misses": int((src_exact & ~hit).sum())}
    return VectorSet(fmt, sem, alg.name, encoding, ports, port_rounding, tiny, workload, seed,
                     v, source, index, hit, exact, src_exact, skipped, flushed, counts)


# --- files ------------------------------------------------------------------------------------
def _header(lines: list[str]) -> list[str]:
    """``//`` comments: $readmemh/$readmemb skip them (``#`` would be a syntax error)."""
    return ["// " + ln for ln in lines]


def _word_file(words: list[str], per: int, head: list[str]) -> str:
    out = _header(head)
    for i in range(0, len(words), per):
        out.append(f"// vector {i // per}")
        out.extend(words[i:i + per])
    return "\n".join(out) + "\n"


def _encode_ports(vals: np.ndarray, pfmt: Format, encoding: str, what: str,
                  index: np.ndarray) -> list[str]:
    try:
        return encode(vals.reshape(-1), pfmt, encoding)
    except InvalidParameter as e:
        i = int(str(e.parameter)[len("values["):-1])
        r, k = divmod(i, 12)
        raise InvalidParameter(
            what, f"words of {pfmt.name} ({e.allowed})", e.value,
            hint=f"row {r} (stream index {int(index[r])}), port {PORTS[k]} "
            f"({PORT_FIELDS[k]})") from None


def manifest_dict(vs: VectorSet, files: dict[str, str]) -> dict:
    """The ``raabb.rtl-vectors/1`` manifest of a vector set (fields: docs/rtl-vectors.md)."""
    pfmt = vs.port_format
    notes = []
    if vs.encoding == "flopoco" and not vs.fmt.ftz:
        notes.append("FloPoCo operators have no subnormals, but the model assumes IEEE "
                     "subnormals inside the datapath (--subnormals ieee): use --datapath "
                     "flopoco to model a FloPoCo datapath")
    elif vs.encoding == "flopoco" and not vs.fmt.flopoco:
        notes.append("the model has IEEE's exponent range; FloPoCo operators also use exponent "
                     "fields 0 and 2^wE-1 as normal binades and overflow to infinity in every "
                     "direction: use --datapath flopoco to model a FloPoCo datapath "
                     "(docs/rtl-vectors.md)")
    if vs.fmt.flopoco and vs.sem.convert != "phase1" and vs.ports != "split":
        notes.append("the model's converters round correctly (--convert ieee); the authors' "
                     "phase-1 adders add one ulp even to exact inputs (--convert phase1, part "
                     "of --datapath flopoco)")
    order, fields = (SPLIT_PORTS, SPLIT_FIELDS) if vs.ports == "split" else (PORTS, PORT_FIELDS)

    return {
        "schema": SCHEMA, "raabb_version": __version__,
        "format": {**vs.fmt.as_dict(), "name": vs.fmt.name},
        "semantics": vs.sem.as_dict(), "algorithm": vs.algorithm,
        "encoding": vs.encoding,
        "ports": {"mode": vs.ports, "format": {**pfmt.as_dict(), "name": pfmt.name},
                  "rounding": vs.port_rounding, "word_bits": word_bits(pfmt, vs.encoding),
                  "hex_digits": hex_digits(pfmt, vs.encoding),
                  "layout": layout(pfmt, vs.encoding), "order": list(order),
                  "fields": list(fields), "flags": list(FLAG_PORTS)},
        "target_word": {"word_bits": word_bits(vs.fmt, vs.encoding),
                        "hex_digits": hex_digits(vs.fmt, vs.encoding),
                        "layout": layout(vs.fmt, vs.encoding)},
        "tiny": vs.tiny if vs.encoding == "flopoco" and vs.ports != "split" else None,
        "workload": vs.workload, "seed": vs.seed,
        "first_index": int(vs.index[0]), "last_index": int(vs.index[-1]),
        "skipped": dict(vs.skipped), "flushed_values": vs.flushed,
        "counts": dict(vs.counts), "files": dict(files), "notes": notes,
    }


def write_vector_set(vs: VectorSet, out: str | pathlib.Path, *, phase1: bool = False) -> dict:
    """Write the files of a vector set as directory ``out``; returns the manifest, also
    written as ``out/manifest.json`` with the SHA-256 of every file (``sha256``).

    The set is written into a new directory beside ``out`` and swapped in whole
    (:func:`raabb.outputs.replace_directory`): a failed or interrupted run leaves the old
    set as it was, never new files beside an old manifest. An existing ``out`` is
    replaced only if it is a raabb vector set holding nothing else (a simulation's
    ``hit_miss.txt`` included: it belongs to the old vectors).

    Files: ``inputs.hex`` (12 words a vector, one a line), ``parallel.hex`` (3 flags a
    vector, one a line), ``expected.txt`` (model and exact decision, one vector a line),
    ``vectors.txt`` (the port values in raabb's text format), ``source_vectors.txt`` (the
    workload's vectors, when rounding or flushing changed them) and, with ``phase1``
    (wide ports only), ``phase1_low.hex`` / ``phase1_up.hex``: every input rounded down /
    up to the format by the model's converter, which is what the RTL's phase-1 adders must
    produce (x0LOW, x0UP, ...).
    """
    from raabb.outputs import check_output_dir, replace_directory

    if phase1 and vs.ports == "split":       # refused before anything is written
        raise InvalidParameter("--phase1", "used with --ports wide or narrow (split ports "
                               "carry the phase-1 words themselves)", True)
    out = check_output_dir(out, "--out")
    doc = replace_directory(out, lambda tmp: _write_files(vs, tmp, phase1),
                            may_replace=_why_not_replace)
    return doc  # type: ignore[return-value]


def _why_not_replace(out: pathlib.Path) -> str | None:
    """None if ``out`` is a vector set raabb wrote (it may be replaced whole), else why not."""
    known = set(FILES.values()) | {MANIFEST}
    if not (out / MANIFEST).is_file():
        return "it is not empty and has no manifest.json of a raabb vector set"
    try:
        if json.loads((out / MANIFEST).read_text(encoding="utf-8")).get("schema") != SCHEMA:
            return "its manifest.json is not a raabb vector set's"
    except (OSError, ValueError, AttributeError):
        return "its manifest.json cannot be read"
    other = sorted(p.name for p in out.iterdir() if p.name not in known)
    if other:
        return (f"it holds {other[0]!r}" + (f" and {len(other) - 1} more" if len(other) > 1
                                             else "") + ", which raabb did not write")
    return None


def file_sha256(path: pathlib.Path) -> str:
    """The SHA-256 of a file, read in 1 MiB blocks."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_files(vs: VectorSet, out: pathlib.Path, phase1: bool) -> dict:
    """Write the set's files into the (new, empty) directory ``out``; returns the manifest."""
    n = len(vs.vectors)
    pfmt = vs.port_format
    vals = port_values(vs.vectors)
    enc_name = {"flopoco": "FloPoCo", "ieee-hex": "IEEE 754 interchange"}[vs.encoding]
    files = {k: FILES[k] for k in ("inputs", "parallel", "expected", "vectors", "rtl_results")}
    if vs.ports == "split":
        try:
            words = split_words(vs.vectors, vs.fmt, vs.sem, vs.encoding)
        except InvalidParameter as e:
            raise InvalidParameter("--ports split", f"converter outputs that are words of "
                                   f"{vs.fmt.name} ({e.allowed})", e.value) from None
        head = [f"raabb {__version__} rtl vectors: {n} vectors x 18 words, one word a line, in "
                "the order " + " ".join(SPLIT_PORTS),
                "each input through the model's converter: UP = rounded up, LOW = rounded down "
                "(the phase-1 outputs; the DUT has no phase 1)",
                f"words: {enc_name} {pfmt.name} ({hex_digits(pfmt, vs.encoding)} hex digits: "
                f"{layout(pfmt, vs.encoding)}); ports: split"]
        per = len(SPLIT_PORTS)
    else:
        words = _encode_ports(vals, pfmt, vs.encoding, "inputs", vs.index)
        head = [f"raabb {__version__} rtl vectors: {n} vectors x 12 words, one word a line, in "
                "the order " + " ".join(PORTS),
                "x0 y0 z0 origin, x1 y1 z1 box min, x2 y2 z2 box max, idx idy idz inverse "
                "direction",
                f"words: {enc_name} {pfmt.name} ({hex_digits(pfmt, vs.encoding)} hex digits: "
                f"{layout(pfmt, vs.encoding)}); ports: {vs.ports}"
                + (f", rounded {vs.port_rounding} from binary64" if vs.port_rounding else
                   ", the binary64 inputs unrounded")]
        per = 12
    (out / FILES["inputs"]).write_text(_word_file(words, per, head), encoding="ascii")

    flags = ["1" if p else "0" for p in vs.vectors.parallel.reshape(-1)]
    (out / FILES["parallel"]).write_text(_word_file(flags, 3, [
        f"raabb rtl vectors: {n} vectors x 3 parallel flags (x y z), one a line; 1: the ray "
        "is parallel to that axis (its idx/idy/idz word is ignored)"]), encoding="ascii")
    kinds = vs.kinds()
    lines = _header([
        f"raabb expected decisions: {vs.algorithm} at {vs.fmt.name}, one vector a line: "
        "<model> <exact>, 1 hit 0 miss",
        "model: the algorithm at the format on the port values; exact: the exact answer for "
        "the same values",
        "a false miss is exact 1 where the RTL says 0; trailing comment: row, stream index"
        + (", kind" if kinds is not None else "")])
    for i in range(n):
        k = f" {kinds[i]}" if kinds is not None else ""
        lines.append(f"{int(vs.model_hit[i])} {int(vs.exact_hit[i])} // {i} @{int(vs.index[i])}{k}")
    (out / FILES["expected"]).write_text("\n".join(lines) + "\n", encoding="ascii")
    vectors_mod.save(out / FILES["vectors"], vs.vectors)
    if not vs.vectors.equals(vs.source):
        vectors_mod.save(out / FILES["source_vectors"], vs.source)
        files["source_vectors"] = FILES["source_vectors"]
    if phase1:
        from raabb.backends.mpfr import MpfrArith

        mar = MpfrArith(vs.fmt, vs.sem)
        flat_in = vals.reshape(-1)
        for key, rnd in (("phase1_low", "rtn"), ("phase1_up", "rtp")):
            with np.errstate(all="ignore"):
                r = round_to_format(vals, vs.fmt, vs.sem, rnd)
            direction = Round.DOWN if rnd == "rtn" else Round.UP
            try:
                w = _words_of(r, vs.fmt, vs.encoding, lambda i, d=direction: mar.convert(
                    mar.input(float(flat_in[i])), rnd=d).v)
            except InvalidParameter as e:
                i = int(str(e.parameter)[len("values["):-1]) if str(e.parameter).startswith(
                    "values[") else 0
                raise InvalidParameter("--phase1", f"words of {vs.fmt.name} ({e.allowed})",
                                       e.value, hint=f"row {i // 12} (stream index "
                                       f"{int(vs.index[i // 12])}), port {PORTS[i % 12]}") from None
            (out / FILES[key]).write_text(_word_file(w, 12, [
                f"raabb phase-1 words: every input rounded {rnd.upper()} to {vs.fmt.name} by the "
                "model's converter (the RTL's x0" + ("LOW" if rnd == "rtn" else "UP") + " ...)",
                "order " + " ".join(PORTS) + f"; {layout(vs.fmt, vs.encoding)}"]),
                encoding="ascii")
            files[key] = FILES[key]
    doc = manifest_dict(vs, files)
    # what `raabb check DIR` verifies before it trusts the files
    doc["sha256"] = {name: file_sha256(out / name) for k, name in files.items()
                     if k != "rtl_results"}
    (out / MANIFEST).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return doc


def read_lines(path: str | pathlib.Path) -> list[tuple[int, list[str]]]:
    """(line number, tokens) of every non-blank line; ``//`` and ``#`` start comments."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise InvalidVectors("no such file", source=str(path))
    try:
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as e:
        raise InvalidVectors(f"cannot read as ASCII text ({e})", source=str(path)) from None
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        body = line.split("//", 1)[0].split("#", 1)[0].split()
        if body:
            out.append((lineno, body))
    return out


def _one_per_line(path: pathlib.Path, what: str) -> list[tuple[int, str]]:
    out = []
    for lineno, toks in read_lines(path):
        if len(toks) != 1:
            raise InvalidVectors(f"line {lineno} has {len(toks)} fields; one {what} a line",
                                 source=str(path))
        out.append((lineno, toks[0]))
    return out


def manifest_path(path: str | pathlib.Path) -> pathlib.Path | None:
    """The manifest named by ``path`` (a vector-set directory or its manifest.json), or None."""
    p = pathlib.Path(path)
    if p.is_dir():
        return p / MANIFEST
    return p if p.name == MANIFEST or p.suffix.lower() == ".json" else None


def read_manifest(path: str | pathlib.Path) -> dict:
    """The manifest of a vector-set directory (or the manifest file itself)."""
    mp = manifest_path(path)
    if mp is None or not mp.is_file():
        raise InvalidVectors(f"no {MANIFEST} (write one with raabb vectors --out DIR)",
                             source=str(path))
    try:
        doc = json.loads(mp.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InvalidVectors(f"not a readable JSON manifest ({e})", source=str(mp)) from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise InvalidVectors(f"schema is {doc.get('schema') if isinstance(doc, dict) else None!r}"
                             f"; expected {SCHEMA!r}", source=str(mp))
    return doc


def manifest_format(doc: dict, key: str = "format") -> Format:
    d = doc[key] if key == "format" else doc["ports"]["format"]
    return Format(int(d["exp_bits"]), int(d["frac_bits"]), str(d["subnormals"]))


def manifest_semantics(doc: dict) -> Semantics:
    return Semantics(**doc["semantics"])


def read_vector_set(path: str | pathlib.Path) -> tuple[dict, Vectors]:
    """The manifest and the port values of a vector set, decoded from its word files
    (all of them: :func:`iter_vector_set` streams them in batches).

    Raises:
        InvalidVectors: a missing, malformed or changed file, naming it and the line.
    """
    doc, batches = iter_vector_set(path)
    return doc, Vectors.concat(list(batches))


def iter_vector_set(path: str | pathlib.Path, batch: int = vectors_mod.READ_BATCH
                    ) -> tuple[dict, Iterator[Vectors]]:
    """The manifest of a vector set and an iterator of its port values in batches.

    Before anything is decoded: the manifest is read and checked (its vector count at
    most :data:`N_MAX`), and every file it lists is checked against its SHA-256
    (``sha256`` in the manifest), so a set mixed from two runs, or edited, is refused.
    The word files are then streamed: memory is one batch of ``batch`` vectors, whatever
    the set's size. Each batch is validated (rows counted over the whole set).

    Raises:
        InvalidVectors: a missing, malformed or changed file, naming it and the line;
            raised by the iterator for what only reading the words shows.
    """
    doc = read_manifest(path)
    mpath = manifest_path(path)
    base = mpath.parent  # type: ignore[union-attr]
    try:
        pfmt = manifest_format(doc, "ports")
        manifest_format(doc), manifest_semantics(doc)
        encoding = str(doc["encoding"])
        n = int(doc["counts"]["n"])
        files = {k: str(v) for k, v in doc["files"].items()}
        wpath = base / files["inputs"]
        fpath = base / files["parallel"]
        str(doc["algorithm"])
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        # InvalidParameter is a ValueError
        raise InvalidVectors(f"malformed manifest ({type(e).__name__}: {e})",
                             source=str(mpath)) from None
    _check_encoding(encoding)
    if not 0 <= n <= N_MAX:
        raise InvalidVectors(f"counts.n is {n}; a vector set holds 0..{N_MAX} vectors",
                             source=str(mpath))
    mode = str(doc.get("ports", {}).get("mode", "wide"))
    if mode not in PORT_MODES:
        raise InvalidVectors(f"malformed manifest (ports.mode {mode!r})", source=str(mpath))
    _verify_hashes(doc, base, str(mpath))
    if mode == "split":
        return doc, _iter_split(base, files, manifest_format(doc), manifest_semantics(doc),
                                encoding, n, batch)
    return doc, _iter_ports(wpath, fpath, pfmt, encoding, n, batch)


def _verify_hashes(doc: dict, base: pathlib.Path, where: str) -> None:
    hashes = doc.get("sha256")
    if not isinstance(hashes, dict) or not hashes:
        raise InvalidVectors("has no sha256 of its files (written by an older raabb, or by "
                             "hand): write the set again with raabb vectors", source=where)
    for key, name in doc["files"].items():
        if key == "rtl_results":
            continue
        p = base / str(name)
        if str(name) not in hashes:
            raise InvalidVectors(f"lists {name} but has no sha256 for it", source=where)
        if not p.is_file():
            raise InvalidVectors("no such file (listed in the manifest)", source=str(p))
        if file_sha256(p) != hashes[str(name)]:
            raise InvalidVectors("does not match the sha256 in the manifest: the set was "
                                 "changed after raabb vectors wrote it (an edit, or files of "
                                 "two runs mixed); write it again", source=str(p))


class _TokenStream:
    """The tokens of a one-token-a-line file (``//`` and ``#`` comments, blank lines
    skipped), read in blocks of bytes and held as a :class:`_Words` matrix of ``width``
    right-aligned characters: :meth:`take` returns the next k and their line numbers.
    Memory: one block. A block of plain lines of the full width (what raabb writes) is
    split with numpy alone; any other block line by line. A line over
    :data:`raabb.vectors.MAX_LINE` bytes is refused."""

    BLOCK = 1 << 22

    def __init__(self, path: pathlib.Path, what: str, width: int) -> None:
        self.path, self.what, self.width = path, what, width
        try:
            self._fh = open(path, "rb")
        except OSError as e:
            raise InvalidVectors(f"cannot read ({e.strerror or e})", source=str(path)) from None
        self._raw = np.zeros((0, width), np.uint8)
        self._bad = np.zeros(0, bool)
        self._nos = np.zeros(0, np.int64)
        self._pos = 0
        self._lineno = 0
        self._rest = b""
        self._eof = False

    def close(self) -> None:
        self._fh.close()

    def _fill(self) -> bool:
        """Read the next block's tokens; False at the end of the file."""
        while not self._eof:
            chunk = self._fh.read(self.BLOCK)
            data = self._rest + chunk
            if chunk:
                cut = data.rfind(b"\n")
                if cut < 0:
                    if len(data) > vectors_mod.MAX_LINE:
                        self._too_long(self._lineno + 1)
                    self._rest = data
                    continue
                self._rest, data = data[cut + 1:], data[:cut + 1]
            else:
                self._eof, self._rest = True, b""
                if not data:
                    return False
                if not data.endswith(b"\n"):
                    data += b"\n"
            base = self._lineno + 1
            arr = np.frombuffer(data, np.uint8)
            ends = np.flatnonzero(arr == 10)
            starts = np.concatenate([[0], ends[:-1] + 1])
            lens = ends - starts
            self._lineno += len(ends)
            if len(lens) and int(lens.max()) > vectors_mod.MAX_LINE:
                self._too_long(base + int(np.argmax(lens > vectors_mod.MAX_LINE)))
            got = self._fast(arr, starts, lens, base) or self._slow(data, base)
            self._raw, self._bad, self._nos = got
            self._pos = 0
            if len(self._nos):
                return True
        return False

    def _fast(self, arr: np.ndarray, starts: np.ndarray, lens: np.ndarray, base: int):
        """Lines that are ``//`` comments or exactly ``width`` characters of one token."""
        w = self.width
        first = arr[np.minimum(starts, len(arr) - 1)]
        second = arr[np.minimum(starts + 1, len(arr) - 1)]
        comment = (lens >= 2) & (first == ord("/")) & (second == ord("/"))
        keep = ~comment
        if not (lens[keep] == w).all():
            return None
        idx = starts[keep][:, None] + np.arange(w)
        raw = arr[idx] if len(idx) else np.zeros((0, w), np.uint8)
        if np.isin(raw, np.frombuffer(b" \t\r#/", np.uint8)).any():
            return None
        return raw, np.zeros(len(raw), bool), np.flatnonzero(keep).astype(np.int64) + base

    def _slow(self, data: bytes, base: int):
        w = self.width
        toks, nos = [], []
        for i, ln in enumerate(data.split(b"\n")[:-1]):
            if b"/" in ln or b"#" in ln:
                ln = ln.split(b"//", 1)[0].split(b"#", 1)[0]
            ln = ln.strip()
            if not ln:
                continue
            if len(ln.split()) != 1:
                raise InvalidVectors(f"line {base + i} has {len(ln.split())} fields; one "
                                     f"{self.what} a line", source=str(self.path))
            toks.append(ln.replace(b"_", b"") if b"_" in ln else ln)
            nos.append(base + i)
        bad = np.array([len(t) > w or not t for t in toks], bool)
        raw = np.frombuffer(b"".join(t.rjust(w, b"0")[-w:] for t in toks), np.uint8)
        return raw.reshape(-1, w), bad, np.array(nos, np.int64)

    def _too_long(self, lineno: int) -> None:
        raise InvalidVectors(f"line {lineno} is longer than {vectors_mod.MAX_LINE} bytes (is "
                             "this a word file?)", source=str(self.path))

    def take(self, k: int) -> tuple[_Words, np.ndarray]:
        raws, bads, nos = [], [], []
        have = 0
        while have < k:
            if self._pos >= len(self._nos) and not self._fill():
                break
            j = min(len(self._nos), self._pos + k - have)
            raws.append(self._raw[self._pos:j])
            bads.append(self._bad[self._pos:j])
            nos.append(self._nos[self._pos:j])
            have += j - self._pos
            self._pos = j
        if not raws:
            return _Words(np.zeros((0, self.width), np.uint8), np.zeros(0, bool)), \
                np.zeros(0, np.int64)
        return _Words(np.concatenate(raws), np.concatenate(bads)), np.concatenate(nos)

    def count_rest(self) -> int:
        n = len(self._nos) - self._pos
        self._pos = len(self._nos)
        while self._fill():
            n += len(self._nos)
            self._pos = len(self._nos)
        return n


def _iter_ports(wpath: pathlib.Path, fpath: pathlib.Path, pfmt: Format, encoding: str, n: int,
                batch: int) -> Iterator[Vectors]:
    words = _TokenStream(wpath, "word", hex_digits(pfmt, encoding))
    flags = _TokenStream(fpath, "flag", 1)
    try:
        yield from _ports(words, flags, wpath, fpath, pfmt, encoding, n, batch)
    finally:
        words.close()
        flags.close()


def _ports(words: _TokenStream, flags: _TokenStream, wpath: pathlib.Path, fpath: pathlib.Path,
           pfmt: Format, encoding: str, n: int, batch: int) -> Iterator[Vectors]:
    row = 0
    while True:
        w, wl = words.take(12 * min(batch, max(n - row, 0) + 1))
        f, fl = flags.take(3 * (len(w) // 12))
        if row + len(w) // 12 > n or (not len(w) and row < n) or len(w) % 12:
            have = 12 * row + len(w) + words.count_rest()
            raise InvalidVectors(f"has {have} words; the manifest says {n} vectors x 12",
                                 source=str(wpath))
        if len(f) != 3 * (len(w) // 12) or (not len(w) and flags.count_rest()):
            have = 3 * row + len(f) + flags.count_rest()
            raise InvalidVectors(f"has {have} flags; the manifest says {n} vectors x 3",
                                 source=str(fpath))
        if not len(w):
            return
        try:
            vals = decode(w, pfmt, encoding)      # type: ignore[arg-type]
        except InvalidParameter as e:
            i = int(str(e.parameter)[len("words["):-1])
            raise InvalidVectors(f"line {wl[i]}: {e}", row=row + i // 12,
                                 field=PORT_FIELDS[i % 12], source=str(wpath)) from None
        fb = f.raw[:, 0]
        bad = np.flatnonzero(f.bad | ((fb != ord("0")) & (fb != ord("1"))))
        if len(bad):
            raise InvalidVectors(f"line {fl[bad[0]]}: flag {f[int(bad[0])]!r} must be 0 or 1",
                                 source=str(fpath))
        par = (fb == ord("1")).reshape(-1, 3)
        yield vectors_from_ports(vals.reshape(-1, 12), par).validate(str(wpath),
                                                                      row_offset=row)
        row += len(w) // 12


def _iter_split(base: pathlib.Path, files: dict, fmt: Format, sem: Semantics, encoding: str,
                n: int, batch: int) -> Iterator[Vectors]:
    """Split-port sets: the binary64 inputs (vectors.txt) in batches, each checked against
    the 18 words a vector of inputs.hex (the model's converter outputs) and parallel.hex."""
    wpath, fpath, vpath = base / files["inputs"], base / files["parallel"], base / files["vectors"]
    k = len(SPLIT_PORTS)
    words = _TokenStream(wpath, "word", hex_digits(fmt, encoding))
    flags = _TokenStream(fpath, "flag", 1)
    try:
        row = 0
        for v in vectors_mod.iter_load(vpath, batch):
            w, wl = words.take(k * len(v))
            f, fl = flags.take(3 * len(v))
            if len(w) < k * len(v) or row + len(v) > n:
                raise InvalidVectors(f"has {k * row + len(w) + words.count_rest()} words; the "
                                     f"manifest says {n} vectors x {k}", source=str(wpath))
            if len(f) < 3 * len(v):
                raise InvalidVectors(f"has {3 * row + len(f) + flags.count_rest()} flags; the "
                                     f"manifest says {n} vectors x 3", source=str(fpath))
            fb = f.raw[:, 0]
            bad = np.flatnonzero(f.bad | ((fb != ord("0")) & (fb != ord("1"))))
            if len(bad):
                raise InvalidVectors(f"line {fl[bad[0]]}: flag {f[int(bad[0])]!r} must be 0 "
                                     "or 1", source=str(fpath))
            par = (fb == ord("1")).reshape(-1, 3)
            v = Vectors(v.origin, v.inv_dir, v.box_min, v.box_max, par)
            want = split_words(v, fmt, sem, encoding)
            digits = hex_digits(fmt, encoding)
            have = np.frombuffer(b"".join(w.raw[i].tobytes() for i in range(len(w))), "S1")
            have = np.char.lower(have.reshape(-1, digits).view(f"S{digits}").reshape(-1))
            diff = np.flatnonzero(have != np.array(want, dtype=f"S{digits}")) if len(want) \
                else np.zeros(0, np.int64)
            if len(diff):
                i = int(diff[0])
                raise InvalidVectors(f"line {wl[i]}: {SPLIT_PORTS[i % k]} is {w[i]}, but the "
                                     f"model's converter gives {want[i]} for row "
                                     f"{row + i // k} of {files['vectors']}", row=row + i // k,
                                     field=SPLIT_FIELDS[i % k], source=str(wpath))
            yield v
            row += len(v)
        if row != n or words.count_rest() or flags.count_rest():
            raise InvalidVectors(f"holds {row} vectors (and words or flags left over); the "
                                 f"manifest says {n}", source=str(vpath))
    finally:
        words.close()
        flags.close()


#: rows per batch of :func:`iter_expected` and of the RTL score's second pass
_INDEX = re.compile(r"@(\d+)(?:\s+(\S+))?")


def iter_expected(path: str | pathlib.Path, n: int, workload: str = "",
                  batch: int = vectors_mod.READ_BATCH
                  ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """expected.txt in batches: (model, exact, stream index, workload kind) arrays, from
    each line's ``<model> <exact> // row @index [kind]`` (kind: the workload's name where
    the line has none)."""
    path = pathlib.Path(path)
    try:
        fh = open(path, encoding="ascii", errors="replace")
    except OSError as e:
        raise InvalidVectors(f"cannot read ({e.strerror or e})", source=str(path)) from None
    with fh:
        row = 0
        model: list[bool] = []
        exact: list[bool] = []
        index: list[int] = []
        kinds: list[str] = []
        for lineno, line in enumerate(fh, start=1):
            body, _, comment = line.partition("//")
            toks = body.split("#", 1)[0].split()
            if not toks:
                continue
            if len(toks) != 2 or toks[0] not in ("0", "1") or toks[1] not in ("0", "1"):
                raise InvalidVectors(f"line {lineno}: expected '<model> <exact>' as 0/1",
                                     source=str(path))
            m = _INDEX.search(comment)
            model.append(toks[0] == "1")
            exact.append(toks[1] == "1")
            index.append(int(m.group(1)) if m else row)
            kinds.append(m.group(2) if m and m.group(2) else (workload or "-"))
            row += 1
            if len(model) == batch:
                yield (np.array(model), np.array(exact), np.array(index, np.int64),
                       np.array(kinds, dtype=object))
                model, exact, index, kinds = [], [], [], []
        if model:
            yield (np.array(model), np.array(exact), np.array(index, np.int64),
                   np.array(kinds, dtype=object))
        if row != n:
            raise InvalidVectors(f"has {row} lines of decisions; the manifest says {n} vectors",
                                 source=str(path))


def iter_flags(path: str | pathlib.Path, n: int, batch: int = vectors_mod.READ_BATCH
               ) -> Iterator[np.ndarray]:
    """parallel.hex in batches of (m, 3) bool arrays (3 flags a vector)."""
    path = pathlib.Path(path)
    t = _TokenStream(path, "flag", 1)
    try:
        row = 0
        while row < n:
            f, fl = t.take(3 * min(batch, n - row))
            if len(f) % 3 or not len(f):
                raise InvalidVectors(f"has {3 * row + len(f)} flags; the manifest says {n} "
                                     "vectors x 3", source=str(path))
            fb = f.raw[:, 0]
            bad = np.flatnonzero(f.bad | ((fb != ord("0")) & (fb != ord("1"))))
            if len(bad):
                raise InvalidVectors(f"line {fl[bad[0]]}: flag {f[int(bad[0])]!r} must be 0 "
                                     "or 1", source=str(path))
            yield (fb == ord("1")).reshape(-1, 3)
            row += len(f) // 3
    finally:
        t.close()


def read_rtl_results(path: str | pathlib.Path, n: int | None) -> np.ndarray:
    """An RTL simulation's decisions: one ``0`` (miss) or ``1`` (hit) a line, in vector
    order; ``#`` and ``//`` start comments; blank lines are skipped (read in blocks: a byte
    a decision). ``n=None`` reads however many there are.

    Raises:
        InvalidVectors: naming the file and the line: a line that is not one 0/1, or a
            count that differs from ``n``.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise InvalidVectors("no such file", source=str(path))
    t = _TokenStream(path, "decision (0 or 1)", 1)
    parts = []
    got = 0
    last = 0
    try:
        while True:
            w, lines = t.take(1 << 20)
            if not len(w):
                break
            raw = w.raw[:, 0]
            bad = np.flatnonzero(w.bad | ((raw != ord("0")) & (raw != ord("1"))))
            if len(bad):
                raise InvalidVectors(f"line {lines[bad[0]]}: {w[int(bad[0])]!r} is not 0 or 1 "
                                     "(one decision a line: 1 hit, 0 miss)", source=str(path))
            if n is not None and got + len(w) > n:
                raise InvalidVectors(f"line {lines[n - got]}: decision {n + 1}, but there are "
                                     f"only {n} vectors", source=str(path))
            parts.append(raw == ord("1"))
            got += len(w)
            last = int(lines[-1])
    finally:
        t.close()
    if n is not None and got < n:
        where = f"the last at line {last}" if got else "no decision lines"
        raise InvalidVectors(f"has {got} decisions ({where}); the vectors have {n}",
                             source=str(path))
    return np.concatenate(parts) if parts else np.zeros(0, bool)


# --- scoring an RTL simulation ---------------------------------------------------------------
#: ``raabb check --rtl-results`` exit codes (0: the RTL agrees with the model everywhere
#: and nothing is falsely missed)
EXIT_FALSE_MISS = 1
EXIT_MISMATCH = 5


@dataclasses.dataclass
class RtlComparison:
    """An RTL's decisions against the model's and the exact answer, per vector."""

    rtl: np.ndarray
    model: np.ndarray
    exact: np.ndarray

    def __post_init__(self) -> None:
        self.rtl, self.model, self.exact = (np.asarray(a, bool).reshape(-1)
                                            for a in (self.rtl, self.model, self.exact))
        if not len(self.rtl) == len(self.model) == len(self.exact):
            raise InvalidParameter("rtl results", f"{len(self.model)} decisions",
                                   len(self.rtl))

    @property
    def false_miss_rows(self) -> np.ndarray:
        """The RTL misses a box the ray hits (exact HIT, RTL MISS)."""
        return np.flatnonzero(self.exact & ~self.rtl)

    @property
    def mismatch_rows(self) -> np.ndarray:
        """The RTL's decision differs from the model's (false misses included)."""
        return np.flatnonzero(self.rtl != self.model)

    @property
    def model_false_miss_rows(self) -> np.ndarray:
        return np.flatnonzero(self.exact & ~self.model)

    @property
    def exit_code(self) -> int:
        """1 if anything is falsely missed (by the RTL or the model), else 5 if the RTL
        differs from the model, else 0."""
        if len(self.false_miss_rows) or len(self.model_false_miss_rows):
            return EXIT_FALSE_MISS
        return EXIT_MISMATCH if len(self.mismatch_rows) else 0

    def kind(self, i: int) -> str:
        """What row i is, in words: ``false miss`` (exact HIT, RTL MISS), ``agrees``, or how
        the RTL differs from the model without falsely missing."""
        r, m, x = bool(self.rtl[i]), bool(self.model[i]), bool(self.exact[i])
        if x and not r:
            return "false miss"
        if r == m:
            return "agrees"
        if r:
            return "hit where the model falsely misses" if x else "false hit the model has not"
        return "miss where the model falsely hits"

    def as_dict(self) -> dict:
        return {"n": len(self.rtl), "agree": int((self.rtl == self.model).sum()),
                "rtl_hits": int(self.rtl.sum()),
                "rtl_false_hits": int((self.rtl & ~self.exact).sum()),
                "false_misses": [int(i) for i in self.false_miss_rows],
                "mismatches": [int(i) for i in self.mismatch_rows],
                "exit_code": self.exit_code}


def compare(rtl: Any, model: Any, exact: Any) -> RtlComparison:
    """Score an RTL simulation's decisions against the model's and the exact answer."""
    return RtlComparison(np.asarray(rtl), np.asarray(model), np.asarray(exact))


def row_words(vectors: Vectors, i: int, pfmt: Format, encoding: str) -> str:
    """Row i's 12 port words and 3 flags, ``x0=... idz=... par=xyz`` (for reports)."""
    w = encode(port_values(vectors[i]).reshape(-1), pfmt, encoding)
    flags = "".join("1" if p else "0" for p in vectors[i].parallel[0])
    return " ".join(f"{p}={x}" for p, x in zip(PORTS, w)) + f" parallel={flags}"


__all__ = ["ENCODINGS", "EXIT_FALSE_MISS", "EXIT_MISMATCH", "FILES", "FLAG_PORTS", "MANIFEST",
           "N_MAX", "PORTS", "PORT_FIELDS", "PORT_MODES", "PORT_ROUNDINGS", "RtlComparison",
           "SCHEMA", "SPLIT_FIELDS", "SPLIT_PORTS", "SPLIT_SOURCES", "TINY_POLICIES",
           "VectorSet", "build_vector_set", "compare", "decode", "decode_flopoco", "decode_ieee",
           "encode", "encode_flopoco", "encode_ieee", "file_sha256", "flopoco_word_exact",
           "hex_digits", "iter_expected", "iter_flags", "iter_vector_set", "layout", "manifest_dict",
           "manifest_format", "manifest_path", "manifest_semantics", "port_values",
           "read_lines", "read_manifest", "read_rtl_results", "read_vector_set",
           "representable", "round_to_format", "row_words", "split_values", "split_words",
           "vectors_from_ports", "wide_port_format", "word_bits", "write_vector_set"]
