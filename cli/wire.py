"""Domain objects <-> raabb.v1 messages, for the servicer and the client alike.

Each ``*_from_pb`` names the request field it reads (``format``, ``formats[2]``): a bad value
raises :class:`FieldError` with the field's path, which the servicer maps to
INVALID_ARGUMENT and the client raises again on its side. Each ``*_to_pb`` is the exact
inverse of a ``*_from_pb`` on the objects the domain returns, so a remote call gives back
the same :class:`~proofs.prover.Verdict`, :class:`~raabb.sweep.SweepResult` and
:class:`~raabb.sweep.CheckResult` as the local one.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from cli.rpc.raabb.v1 import raabb_pb2 as pb
from proofs.prover import Counterexample, LemmaResult, Verdict
from raabb.errors import InvalidParameter, InvalidVectors
from raabb.formats import DEFAULT_SEMANTICS, FLOAT64, Format, Semantics
from raabb.sweep import ECP5_FIELDS, OP_FIELDS, RTL_FIELDS, FalseMisses, Row, SweepResult
from raabb.vectors import FIELDS, FLOAT_FIELDS, Vectors


class FieldError(InvalidParameter):
    """A request field is invalid; ``parameter`` is its path in the request message.

    Raised by the servicer's parsing (mapped to INVALID_ARGUMENT with a BadRequest field
    violation) and by the client when the server answers INVALID_ARGUMENT.
    """

    def __init__(self, field: str, message: str) -> None:
        self.parameter = field
        self.allowed = ""
        self.value = None
        ValueError.__init__(self, message)


def relabel(e: InvalidParameter, field: str) -> FieldError:
    """The same complaint with the request field's path instead of the CLI option name."""
    if isinstance(e, FieldError):
        return e
    return FieldError(field, f"{field} must be {e.allowed}; got {e.value!r}")


@contextlib.contextmanager
def fields(prefix: str = "", names: Mapping[str, str] | None = None) -> Iterator[None]:
    """Re-raise an :class:`InvalidParameter` with its parameter as a request field path.

    ``names`` maps domain parameter names (``--jobs``) to paths; otherwise the name is
    made a field name (``nan-minmax`` -> ``nan_minmax``) under ``prefix``.
    """
    try:
        yield
    except FieldError:
        raise
    except InvalidParameter as e:
        if names and e.parameter in names:
            path = names[e.parameter]
        else:
            leaf = str(e.parameter).lstrip("-").replace("-", "_")
            path = f"{prefix}.{leaf}" if prefix else leaf
        raise relabel(e, path) from e


# --- enums ----------------------------------------------------------------------------------
#: enum value -> the domain's word (the keys are the generated enum values)
SUBNORMALS: dict[Any, str] = {pb.SUBNORMALS_IEEE: "ieee", pb.SUBNORMALS_FTZ: "ftz",
                              pb.SUBNORMALS_FLOPOCO: "flopoco"}
NAN_MINMAX: dict[Any, str] = {pb.NAN_MINMAX_IGNORE: "ignore",
                              pb.NAN_MINMAX_PROPAGATE: "propagate",
                              pb.NAN_MINMAX_TERNARY: "ternary"}
ZERO_TIMES_INF: dict[Any, str] = {pb.ZERO_TIMES_INF_NAN: "nan", pb.ZERO_TIMES_INF_ZERO: "zero"}
FLUSH: dict[Any, str] = {pb.FLUSH_MODE_ZERO: "zero", pb.FLUSH_MODE_DIRECTED: "directed"}
OVERFLOW: dict[Any, str] = {pb.OVERFLOW_IEEE: "ieee", pb.OVERFLOW_INF: "inf"}
CONVERT: dict[Any, str] = {pb.CONVERT_IEEE: "ieee", pb.CONVERT_PHASE1: "phase1"}
ZERO_SIGN: dict[Any, str] = {pb.ZERO_SIGN_IEEE: "ieee", pb.ZERO_SIGN_RNE: "rne"}
VERDICT: dict[Any, str] = {pb.VERDICT_PROVED: "proved",
                           pb.VERDICT_COUNTEREXAMPLE: "counterexample",
                           pb.VERDICT_UNKNOWN: "unknown"}
LEMMA_STATUS: dict[Any, str] = {pb.LEMMA_STATUS_PROVED: "proved",
                                pb.LEMMA_STATUS_VIOLATED: "violated",
                                pb.LEMMA_STATUS_UNKNOWN: "unknown"}


def _inverse(table: dict[Any, str]) -> dict[str, Any]:
    return {v: k for k, v in table.items()}


def _enum(table: dict[Any, str], enum_type: Any, value: int, field: str, default: str) -> str:
    if value == 0:          # *_UNSPECIFIED: the documented default
        return default
    try:
        return table[value]
    except KeyError:
        names = ", ".join(enum_type.Name(k) for k in table)
        raise FieldError(field, f"{field} must be one of {names} (or unset); got {value}") from None


# --- formats and semantics ------------------------------------------------------------------
def format_from_pb(msg: pb.Format, field: str) -> Format:
    """A :class:`Format` from a message; every problem names ``field.<name>``."""
    sub = _enum(SUBNORMALS, pb.Subnormals, msg.subnormals, f"{field}.subnormals", "ieee")
    with fields(field):
        return Format(int(msg.exp_bits), int(msg.frac_bits), sub)


def format_to_pb(fmt: Format) -> pb.Format:
    return pb.Format(exp_bits=fmt.exp_bits, frac_bits=fmt.frac_bits,
                     subnormals=_inverse(SUBNORMALS)[fmt.subnormals])


def inputs_from_pb(parent, field: str = "inputs") -> Format:
    """The theorem's input format: binary64 when unset; IEEE subnormals only."""
    if not parent.HasField(field):
        return FLOAT64
    msg = getattr(parent, field)
    if msg.subnormals in (pb.SUBNORMALS_FTZ, pb.SUBNORMALS_FLOPOCO):
        raise FieldError(f"{field}.subnormals", f"{field}.subnormals must be SUBNORMALS_IEEE "
                         "(or unset): input formats have IEEE subnormals")
    return format_from_pb(msg, field)


def semantics_from_pb(parent, field: str = "semantics") -> Semantics:
    if not parent.HasField(field):
        return DEFAULT_SEMANTICS
    m = getattr(parent, field)
    d = DEFAULT_SEMANTICS
    with fields(field):
        return Semantics(
            nan_minmax=_enum(NAN_MINMAX, pb.NanMinMax, m.nan_minmax, f"{field}.nan_minmax",
                             d.nan_minmax),
            zero_times_inf=_enum(ZERO_TIMES_INF, pb.ZeroTimesInf, m.zero_times_inf,
                                 f"{field}.zero_times_inf", d.zero_times_inf),
            ftz_convert=_enum(FLUSH, pb.FlushMode, m.ftz_convert, f"{field}.ftz_convert",
                              d.ftz_convert),
            ftz_ops=_enum(FLUSH, pb.FlushMode, m.ftz_ops, f"{field}.ftz_ops", d.ftz_ops),
            overflow=_enum(OVERFLOW, pb.Overflow, m.overflow, f"{field}.overflow", d.overflow),
            convert=_enum(CONVERT, pb.Convert, m.convert, f"{field}.convert", d.convert),
            zero_sign=_enum(ZERO_SIGN, pb.ZeroSign, m.zero_sign, f"{field}.zero_sign",
                            d.zero_sign))


def semantics_to_pb(sem: Semantics) -> pb.Semantics:
    return pb.Semantics(nan_minmax=_inverse(NAN_MINMAX)[sem.nan_minmax],
                        zero_times_inf=_inverse(ZERO_TIMES_INF)[sem.zero_times_inf],
                        ftz_convert=_inverse(FLUSH)[sem.ftz_convert],
                        ftz_ops=_inverse(FLUSH)[sem.ftz_ops],
                        overflow=_inverse(OVERFLOW)[sem.overflow],
                        convert=_inverse(CONVERT)[sem.convert],
                        zero_sign=_inverse(ZERO_SIGN)[sem.zero_sign])


# --- vectors ------------------------------------------------------------------------------
def vectors_from_batch(batch: pb.VectorBatch, field: str = "vectors") -> Vectors:
    """Vectors from flattened arrays (not validated: see :func:`validate`)."""
    n3 = len(batch.origin)
    if n3 % 3:
        raise FieldError(f"{field}.origin", f"{field}.origin must have 3 elements per vector "
                         f"(x, y, z); got {n3}")
    for f in FIELDS[1:]:
        k = len(getattr(batch, f))
        if k != n3:
            raise FieldError(f"{field}.{f}", f"{field}.{f} must have as many elements as "
                             f"{field}.origin ({n3}); got {k}")
    o, inv, lo, hi = (np.array(getattr(batch, f), dtype=np.float64).reshape(-1, 3)
                      for f in FLOAT_FIELDS)
    return Vectors(o, inv, lo, hi, np.array(batch.parallel, dtype=bool).reshape(-1, 3))


def vectors_to_batch(v: Vectors) -> pb.VectorBatch:
    return pb.VectorBatch(**{f: getattr(v, f).ravel().tolist() for f in FIELDS})


def validate(v: Vectors, field: str = "vectors", *, row_offset: int = 0) -> Vectors:
    """:meth:`Vectors.validate`, with the bad vector named as ``vectors[row].box_min.y``
    (``row_offset``: the batch's first row in the whole call)."""
    try:
        return v.validate(row_offset=row_offset)
    except InvalidVectors as e:
        if e.row is None:
            raise FieldError(field, f"{field}: {e}") from e
        path = f"{field}[{e.row}].{e.field}" if e.field else f"{field}[{e.row}]"
        # the domain message starts "row R, field F: "; the path says that already
        raise FieldError(path, f"{path}: {str(e).split(': ', 1)[-1]}") from e


def vector_to_pb(v: Vectors, i: int = 0) -> pb.Vector:
    r, h = v.row(i), v.row_hex(i)
    return pb.Vector(**{f: r[f] for f in FIELDS}, **{f"{f}_hex": h[f] for f in FLOAT_FIELDS})


def vector_from_pb(msg: pb.Vector) -> Vectors:
    """One vector, from its hex strings (authoritative; the doubles agree)."""
    row = {f: [float.fromhex(x) for x in getattr(msg, f"{f}_hex")] for f in FLOAT_FIELDS}
    row["parallel"] = list(msg.parallel)
    return Vectors.from_rows([row])


# --- Prove ----------------------------------------------------------------------------------
def _glue_from_pb(msg: pb.ProveResponse) -> dict:
    if not msg.glue:
        return {}
    glue = {"text": msg.glue, "mechanical": msg.glue_mechanical}
    glue.update({k: s for k, s in (("G", msg.glue_g), ("W", msg.glue_w)) if s})
    return glue


def verdict_to_pb(v: Verdict) -> pb.ProveResponse:
    msg = pb.ProveResponse(
        verdict=_inverse(VERDICT)[v.verdict], algorithm=v.algorithm, format=format_to_pb(v.fmt),
        semantics=semantics_to_pb(v.sem), inputs=format_to_pb(v.inputs), seconds=v.seconds,
        lemmas=[pb.LemmaResult(lemma=x.lemma, case=x.case,
                               status=_inverse(LEMMA_STATUS)[x.status], seconds=x.seconds,
                               kind=x.kind, detail=x.detail, second=x.second, facts=x.facts,
                               premises=x.premises)
                for x in v.lemmas],
        contract=v.contract, reason=v.reason, cached=v.cached, route=v.route, solver=v.solver,
        glue=v.glue.get("text", ""), glue_mechanical=bool(v.glue.get("mechanical")),
        glue_g=v.glue.get("G", ""), glue_w=v.glue.get("W", ""),
        conformance=json.dumps(v.conformance, sort_keys=True) if v.conformance else "")
    cx = v.counterexample
    if cx is not None:
        msg.counterexample.CopyFrom(pb.Counterexample(
            vector=vector_to_pb(cx.vectors), found_by=cx.found_by,
            trace=[pb.TraceLine(op=op, text=text) for op, text in cx.trace],
            exact_hit=True, model_hit=False))
    return msg


def verdict_from_pb(msg: pb.ProveResponse) -> Verdict:
    cx = None
    if msg.HasField("counterexample"):
        c = msg.counterexample
        cx = Counterexample(vector_from_pb(c.vector), c.found_by,
                            [(t.op, t.text) for t in c.trace])
    return Verdict(
        VERDICT[msg.verdict], msg.algorithm, format_from_pb(msg.format, "format"),
        semantics_from_pb(msg), format_from_pb(msg.inputs, "inputs"), msg.seconds,
        [LemmaResult(x.lemma, x.case, LEMMA_STATUS[x.status], x.seconds, x.kind, x.detail,
                     x.second, x.facts, x.premises) for x in msg.lemmas],
        msg.contract, cx, msg.reason, msg.cached, msg.route, msg.solver,
        _glue_from_pb(msg),
        json.loads(msg.conformance) if msg.conformance else {})


# --- rows -------------------------------------------------------------------------------------
_OPS = tuple(f.removeprefix("ops_") for f in OP_FIELDS if f != "ops_fp")


def row_to_pb(r: Row) -> pb.Row:
    d = r.as_dict()
    msg = pb.Row(algorithm=r.algorithm, exp_bits=r.exp_bits, frac_bits=r.frac_bits,
                 subnormals=_inverse(SUBNORMALS)[r.subnormals], n=r.n, true_hits=r.true_hits,
                 true_misses=r.true_misses, false_hits=r.false_hits,
                 false_misses=r.false_misses, false_miss_kinds=r.false_miss_kinds,
                 emulated=r.emulated, seconds=r.seconds)
    for f in ("false_hit_rate", "false_hit_rate_lo", "false_hit_rate_hi", "tests_per_second",
              *OP_FIELDS, *RTL_FIELDS, *ECP5_FIELDS):
        if d[f] is not None:         # unset <=> null in the JSON row
            setattr(msg, f, d[f])
    return msg


def row_from_pb(m: pb.Row) -> Row:
    ops = {k: getattr(m, f"ops_{k}") for k in _OPS if m.HasField(f"ops_{k}")}
    rtl = {f: (getattr(m, f) if m.HasField(f) else None) for f in (*RTL_FIELDS, *ECP5_FIELDS)}
    return Row(m.algorithm, m.exp_bits, m.frac_bits, SUBNORMALS[m.subnormals], n=m.n,
               true_hits=m.true_hits, true_misses=m.true_misses, false_hits=m.false_hits,
               false_misses=m.false_misses, false_miss_kinds=dict(m.false_miss_kinds),
               emulated=m.emulated, seconds=m.seconds, ops=ops, rtl=rtl)


def sweep_row_to_pb(r: Row, fm: FalseMisses) -> pb.SweepRow:
    return pb.SweepRow(row=row_to_pb(r), false_miss_index=fm.index.tolist(),
                       false_miss_vectors=vectors_to_batch(fm.vectors))


def sweep_done_to_pb(res: SweepResult, version: str) -> pb.SweepDone:
    d = res.as_dict()
    return pb.SweepDone(schema=d["schema"], raabb_version=version, workload=res.workload,
                        n=res.n, seed=res.seed, semantics=semantics_to_pb(res.semantics),
                        skip=res.skip, elapsed_seconds=res.elapsed)


def sweep_from_pb(rows: list[pb.SweepRow], done: pb.SweepDone) -> SweepResult:
    return SweepResult(
        done.workload, done.n, done.seed, semantics_from_pb(done), done.skip,
        [row_from_pb(r.row) for r in rows],
        [FalseMisses(np.array(r.false_miss_index, dtype=np.int64),
                     vectors_from_batch(r.false_miss_vectors)) for r in rows],
        elapsed=done.elapsed_seconds)


__all__ = ["FieldError", "fields", "format_from_pb", "format_to_pb", "inputs_from_pb",
           "relabel", "row_from_pb", "row_to_pb", "semantics_from_pb", "semantics_to_pb",
           "sweep_done_to_pb", "sweep_from_pb", "sweep_row_to_pb", "validate", "vector_from_pb",
           "vector_to_pb", "vectors_from_batch", "vectors_to_batch", "verdict_from_pb",
           "verdict_to_pb"]
