# ruff: noqa
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Subnormals(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SUBNORMALS_UNSPECIFIED: _ClassVar[Subnormals]
    SUBNORMALS_IEEE: _ClassVar[Subnormals]
    SUBNORMALS_FTZ: _ClassVar[Subnormals]
    SUBNORMALS_FLOPOCO: _ClassVar[Subnormals]

class NanMinMax(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    NAN_MINMAX_UNSPECIFIED: _ClassVar[NanMinMax]
    NAN_MINMAX_IGNORE: _ClassVar[NanMinMax]
    NAN_MINMAX_PROPAGATE: _ClassVar[NanMinMax]
    NAN_MINMAX_TERNARY: _ClassVar[NanMinMax]

class ZeroTimesInf(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ZERO_TIMES_INF_UNSPECIFIED: _ClassVar[ZeroTimesInf]
    ZERO_TIMES_INF_NAN: _ClassVar[ZeroTimesInf]
    ZERO_TIMES_INF_ZERO: _ClassVar[ZeroTimesInf]

class FlushMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    FLUSH_MODE_UNSPECIFIED: _ClassVar[FlushMode]
    FLUSH_MODE_ZERO: _ClassVar[FlushMode]
    FLUSH_MODE_DIRECTED: _ClassVar[FlushMode]

class Overflow(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OVERFLOW_UNSPECIFIED: _ClassVar[Overflow]
    OVERFLOW_IEEE: _ClassVar[Overflow]
    OVERFLOW_INF: _ClassVar[Overflow]

class Convert(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CONVERT_UNSPECIFIED: _ClassVar[Convert]
    CONVERT_IEEE: _ClassVar[Convert]
    CONVERT_PHASE1: _ClassVar[Convert]

class ZeroSign(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ZERO_SIGN_UNSPECIFIED: _ClassVar[ZeroSign]
    ZERO_SIGN_IEEE: _ClassVar[ZeroSign]
    ZERO_SIGN_RNE: _ClassVar[ZeroSign]

class Verdict(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    VERDICT_UNSPECIFIED: _ClassVar[Verdict]
    VERDICT_PROVED: _ClassVar[Verdict]
    VERDICT_COUNTEREXAMPLE: _ClassVar[Verdict]
    VERDICT_UNKNOWN: _ClassVar[Verdict]

class LemmaStatus(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    LEMMA_STATUS_UNSPECIFIED: _ClassVar[LemmaStatus]
    LEMMA_STATUS_PROVED: _ClassVar[LemmaStatus]
    LEMMA_STATUS_VIOLATED: _ClassVar[LemmaStatus]
    LEMMA_STATUS_UNKNOWN: _ClassVar[LemmaStatus]
SUBNORMALS_UNSPECIFIED: Subnormals
SUBNORMALS_IEEE: Subnormals
SUBNORMALS_FTZ: Subnormals
SUBNORMALS_FLOPOCO: Subnormals
NAN_MINMAX_UNSPECIFIED: NanMinMax
NAN_MINMAX_IGNORE: NanMinMax
NAN_MINMAX_PROPAGATE: NanMinMax
NAN_MINMAX_TERNARY: NanMinMax
ZERO_TIMES_INF_UNSPECIFIED: ZeroTimesInf
ZERO_TIMES_INF_NAN: ZeroTimesInf
ZERO_TIMES_INF_ZERO: ZeroTimesInf
FLUSH_MODE_UNSPECIFIED: FlushMode
FLUSH_MODE_ZERO: FlushMode
FLUSH_MODE_DIRECTED: FlushMode
OVERFLOW_UNSPECIFIED: Overflow
OVERFLOW_IEEE: Overflow
OVERFLOW_INF: Overflow
CONVERT_UNSPECIFIED: Convert
CONVERT_IEEE: Convert
CONVERT_PHASE1: Convert
ZERO_SIGN_UNSPECIFIED: ZeroSign
ZERO_SIGN_IEEE: ZeroSign
ZERO_SIGN_RNE: ZeroSign
VERDICT_UNSPECIFIED: Verdict
VERDICT_PROVED: Verdict
VERDICT_COUNTEREXAMPLE: Verdict
VERDICT_UNKNOWN: Verdict
LEMMA_STATUS_UNSPECIFIED: LemmaStatus
LEMMA_STATUS_PROVED: LemmaStatus
LEMMA_STATUS_VIOLATED: LemmaStatus
LEMMA_STATUS_UNKNOWN: LemmaStatus

class Format(_message.Message):
    __slots__ = ("exp_bits", "frac_bits", "subnormals")
    EXP_BITS_FIELD_NUMBER: _ClassVar[int]
    FRAC_BITS_FIELD_NUMBER: _ClassVar[int]
    SUBNORMALS_FIELD_NUMBER: _ClassVar[int]
    exp_bits: int
    frac_bits: int
    subnormals: Subnormals
    def __init__(self, exp_bits: _Optional[int] = ..., frac_bits: _Optional[int] = ..., subnormals: _Optional[_Union[Subnormals, str]] = ...) -> None: ...

class Semantics(_message.Message):
    __slots__ = ("nan_minmax", "zero_times_inf", "ftz_convert", "ftz_ops", "overflow", "convert", "zero_sign")
    NAN_MINMAX_FIELD_NUMBER: _ClassVar[int]
    ZERO_TIMES_INF_FIELD_NUMBER: _ClassVar[int]
    FTZ_CONVERT_FIELD_NUMBER: _ClassVar[int]
    FTZ_OPS_FIELD_NUMBER: _ClassVar[int]
    OVERFLOW_FIELD_NUMBER: _ClassVar[int]
    CONVERT_FIELD_NUMBER: _ClassVar[int]
    ZERO_SIGN_FIELD_NUMBER: _ClassVar[int]
    nan_minmax: NanMinMax
    zero_times_inf: ZeroTimesInf
    ftz_convert: FlushMode
    ftz_ops: FlushMode
    overflow: Overflow
    convert: Convert
    zero_sign: ZeroSign
    def __init__(self, nan_minmax: _Optional[_Union[NanMinMax, str]] = ..., zero_times_inf: _Optional[_Union[ZeroTimesInf, str]] = ..., ftz_convert: _Optional[_Union[FlushMode, str]] = ..., ftz_ops: _Optional[_Union[FlushMode, str]] = ..., overflow: _Optional[_Union[Overflow, str]] = ..., convert: _Optional[_Union[Convert, str]] = ..., zero_sign: _Optional[_Union[ZeroSign, str]] = ...) -> None: ...

class PluginSource(_message.Message):
    __slots__ = ("source", "function", "label")
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    FUNCTION_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    source: str
    function: str
    label: str
    def __init__(self, source: _Optional[str] = ..., function: _Optional[str] = ..., label: _Optional[str] = ...) -> None: ...

class Algorithm(_message.Message):
    __slots__ = ("name", "plugin")
    NAME_FIELD_NUMBER: _ClassVar[int]
    PLUGIN_FIELD_NUMBER: _ClassVar[int]
    name: str
    plugin: PluginSource
    def __init__(self, name: _Optional[str] = ..., plugin: _Optional[_Union[PluginSource, _Mapping]] = ...) -> None: ...

class VectorBatch(_message.Message):
    __slots__ = ("origin", "inv_dir", "box_min", "box_max", "parallel")
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    INV_DIR_FIELD_NUMBER: _ClassVar[int]
    BOX_MIN_FIELD_NUMBER: _ClassVar[int]
    BOX_MAX_FIELD_NUMBER: _ClassVar[int]
    PARALLEL_FIELD_NUMBER: _ClassVar[int]
    origin: _containers.RepeatedScalarFieldContainer[float]
    inv_dir: _containers.RepeatedScalarFieldContainer[float]
    box_min: _containers.RepeatedScalarFieldContainer[float]
    box_max: _containers.RepeatedScalarFieldContainer[float]
    parallel: _containers.RepeatedScalarFieldContainer[bool]
    def __init__(self, origin: _Optional[_Iterable[float]] = ..., inv_dir: _Optional[_Iterable[float]] = ..., box_min: _Optional[_Iterable[float]] = ..., box_max: _Optional[_Iterable[float]] = ..., parallel: _Optional[_Iterable[bool]] = ...) -> None: ...

class Vector(_message.Message):
    __slots__ = ("origin", "inv_dir", "box_min", "box_max", "parallel", "origin_hex", "inv_dir_hex", "box_min_hex", "box_max_hex")
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    INV_DIR_FIELD_NUMBER: _ClassVar[int]
    BOX_MIN_FIELD_NUMBER: _ClassVar[int]
    BOX_MAX_FIELD_NUMBER: _ClassVar[int]
    PARALLEL_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_HEX_FIELD_NUMBER: _ClassVar[int]
    INV_DIR_HEX_FIELD_NUMBER: _ClassVar[int]
    BOX_MIN_HEX_FIELD_NUMBER: _ClassVar[int]
    BOX_MAX_HEX_FIELD_NUMBER: _ClassVar[int]
    origin: _containers.RepeatedScalarFieldContainer[float]
    inv_dir: _containers.RepeatedScalarFieldContainer[float]
    box_min: _containers.RepeatedScalarFieldContainer[float]
    box_max: _containers.RepeatedScalarFieldContainer[float]
    parallel: _containers.RepeatedScalarFieldContainer[bool]
    origin_hex: _containers.RepeatedScalarFieldContainer[str]
    inv_dir_hex: _containers.RepeatedScalarFieldContainer[str]
    box_min_hex: _containers.RepeatedScalarFieldContainer[str]
    box_max_hex: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, origin: _Optional[_Iterable[float]] = ..., inv_dir: _Optional[_Iterable[float]] = ..., box_min: _Optional[_Iterable[float]] = ..., box_max: _Optional[_Iterable[float]] = ..., parallel: _Optional[_Iterable[bool]] = ..., origin_hex: _Optional[_Iterable[str]] = ..., inv_dir_hex: _Optional[_Iterable[str]] = ..., box_min_hex: _Optional[_Iterable[str]] = ..., box_max_hex: _Optional[_Iterable[str]] = ...) -> None: ...

class ProveOptions(_message.Message):
    __slots__ = ("timeout_seconds", "jobs", "crosscheck_seconds", "search_seconds", "no_cache", "second_solver", "second_timeout_seconds", "glue_timeout_seconds", "crosscheck_goals")
    TIMEOUT_SECONDS_FIELD_NUMBER: _ClassVar[int]
    JOBS_FIELD_NUMBER: _ClassVar[int]
    CROSSCHECK_SECONDS_FIELD_NUMBER: _ClassVar[int]
    SEARCH_SECONDS_FIELD_NUMBER: _ClassVar[int]
    NO_CACHE_FIELD_NUMBER: _ClassVar[int]
    SECOND_SOLVER_FIELD_NUMBER: _ClassVar[int]
    SECOND_TIMEOUT_SECONDS_FIELD_NUMBER: _ClassVar[int]
    GLUE_TIMEOUT_SECONDS_FIELD_NUMBER: _ClassVar[int]
    CROSSCHECK_GOALS_FIELD_NUMBER: _ClassVar[int]
    timeout_seconds: float
    jobs: int
    crosscheck_seconds: float
    search_seconds: float
    no_cache: bool
    second_solver: str
    second_timeout_seconds: float
    glue_timeout_seconds: float
    crosscheck_goals: str
    def __init__(self, timeout_seconds: _Optional[float] = ..., jobs: _Optional[int] = ..., crosscheck_seconds: _Optional[float] = ..., search_seconds: _Optional[float] = ..., no_cache: _Optional[bool] = ..., second_solver: _Optional[str] = ..., second_timeout_seconds: _Optional[float] = ..., glue_timeout_seconds: _Optional[float] = ..., crosscheck_goals: _Optional[str] = ...) -> None: ...

class ProveRequest(_message.Message):
    __slots__ = ("format", "algorithm", "semantics", "inputs", "options")
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    ALGORITHM_FIELD_NUMBER: _ClassVar[int]
    SEMANTICS_FIELD_NUMBER: _ClassVar[int]
    INPUTS_FIELD_NUMBER: _ClassVar[int]
    OPTIONS_FIELD_NUMBER: _ClassVar[int]
    format: Format
    algorithm: Algorithm
    semantics: Semantics
    inputs: Format
    options: ProveOptions
    def __init__(self, format: _Optional[_Union[Format, _Mapping]] = ..., algorithm: _Optional[_Union[Algorithm, _Mapping]] = ..., semantics: _Optional[_Union[Semantics, _Mapping]] = ..., inputs: _Optional[_Union[Format, _Mapping]] = ..., options: _Optional[_Union[ProveOptions, _Mapping]] = ...) -> None: ...

class LemmaResult(_message.Message):
    __slots__ = ("lemma", "case", "status", "seconds", "kind", "detail", "second", "facts", "premises")
    LEMMA_FIELD_NUMBER: _ClassVar[int]
    CASE_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    SECOND_FIELD_NUMBER: _ClassVar[int]
    FACTS_FIELD_NUMBER: _ClassVar[int]
    PREMISES_FIELD_NUMBER: _ClassVar[int]
    lemma: str
    case: str
    status: LemmaStatus
    seconds: float
    kind: str
    detail: str
    second: str
    facts: str
    premises: str
    def __init__(self, lemma: _Optional[str] = ..., case: _Optional[str] = ..., status: _Optional[_Union[LemmaStatus, str]] = ..., seconds: _Optional[float] = ..., kind: _Optional[str] = ..., detail: _Optional[str] = ..., second: _Optional[str] = ..., facts: _Optional[str] = ..., premises: _Optional[str] = ...) -> None: ...

class TraceLine(_message.Message):
    __slots__ = ("op", "text")
    OP_FIELD_NUMBER: _ClassVar[int]
    TEXT_FIELD_NUMBER: _ClassVar[int]
    op: str
    text: str
    def __init__(self, op: _Optional[str] = ..., text: _Optional[str] = ...) -> None: ...

class Counterexample(_message.Message):
    __slots__ = ("vector", "found_by", "trace", "exact_hit", "model_hit")
    VECTOR_FIELD_NUMBER: _ClassVar[int]
    FOUND_BY_FIELD_NUMBER: _ClassVar[int]
    TRACE_FIELD_NUMBER: _ClassVar[int]
    EXACT_HIT_FIELD_NUMBER: _ClassVar[int]
    MODEL_HIT_FIELD_NUMBER: _ClassVar[int]
    vector: Vector
    found_by: str
    trace: _containers.RepeatedCompositeFieldContainer[TraceLine]
    exact_hit: bool
    model_hit: bool
    def __init__(self, vector: _Optional[_Union[Vector, _Mapping]] = ..., found_by: _Optional[str] = ..., trace: _Optional[_Iterable[_Union[TraceLine, _Mapping]]] = ..., exact_hit: _Optional[bool] = ..., model_hit: _Optional[bool] = ...) -> None: ...

class ProveResponse(_message.Message):
    __slots__ = ("verdict", "algorithm", "format", "semantics", "inputs", "seconds", "lemmas", "contract", "counterexample", "reason", "cached", "route", "solver", "glue", "glue_mechanical", "conformance", "glue_g", "glue_w")
    VERDICT_FIELD_NUMBER: _ClassVar[int]
    ALGORITHM_FIELD_NUMBER: _ClassVar[int]
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    SEMANTICS_FIELD_NUMBER: _ClassVar[int]
    INPUTS_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    LEMMAS_FIELD_NUMBER: _ClassVar[int]
    CONTRACT_FIELD_NUMBER: _ClassVar[int]
    COUNTEREXAMPLE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    CACHED_FIELD_NUMBER: _ClassVar[int]
    ROUTE_FIELD_NUMBER: _ClassVar[int]
    SOLVER_FIELD_NUMBER: _ClassVar[int]
    GLUE_FIELD_NUMBER: _ClassVar[int]
    GLUE_MECHANICAL_FIELD_NUMBER: _ClassVar[int]
    CONFORMANCE_FIELD_NUMBER: _ClassVar[int]
    GLUE_G_FIELD_NUMBER: _ClassVar[int]
    GLUE_W_FIELD_NUMBER: _ClassVar[int]
    verdict: Verdict
    algorithm: str
    format: Format
    semantics: Semantics
    inputs: Format
    seconds: float
    lemmas: _containers.RepeatedCompositeFieldContainer[LemmaResult]
    contract: str
    counterexample: Counterexample
    reason: str
    cached: bool
    route: str
    solver: str
    glue: str
    glue_mechanical: bool
    conformance: str
    glue_g: str
    glue_w: str
    def __init__(self, verdict: _Optional[_Union[Verdict, str]] = ..., algorithm: _Optional[str] = ..., format: _Optional[_Union[Format, _Mapping]] = ..., semantics: _Optional[_Union[Semantics, _Mapping]] = ..., inputs: _Optional[_Union[Format, _Mapping]] = ..., seconds: _Optional[float] = ..., lemmas: _Optional[_Iterable[_Union[LemmaResult, _Mapping]]] = ..., contract: _Optional[str] = ..., counterexample: _Optional[_Union[Counterexample, _Mapping]] = ..., reason: _Optional[str] = ..., cached: _Optional[bool] = ..., route: _Optional[str] = ..., solver: _Optional[str] = ..., glue: _Optional[str] = ..., glue_mechanical: _Optional[bool] = ..., conformance: _Optional[str] = ..., glue_g: _Optional[str] = ..., glue_w: _Optional[str] = ...) -> None: ...

class SweepOptions(_message.Message):
    __slots__ = ("jobs", "no_skip", "chunk")
    JOBS_FIELD_NUMBER: _ClassVar[int]
    NO_SKIP_FIELD_NUMBER: _ClassVar[int]
    CHUNK_FIELD_NUMBER: _ClassVar[int]
    jobs: int
    no_skip: bool
    chunk: int
    def __init__(self, jobs: _Optional[int] = ..., no_skip: _Optional[bool] = ..., chunk: _Optional[int] = ...) -> None: ...

class SweepRequest(_message.Message):
    __slots__ = ("formats", "algorithms", "workload", "n", "seed", "semantics", "options")
    FORMATS_FIELD_NUMBER: _ClassVar[int]
    ALGORITHMS_FIELD_NUMBER: _ClassVar[int]
    WORKLOAD_FIELD_NUMBER: _ClassVar[int]
    N_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SEMANTICS_FIELD_NUMBER: _ClassVar[int]
    OPTIONS_FIELD_NUMBER: _ClassVar[int]
    formats: _containers.RepeatedCompositeFieldContainer[Format]
    algorithms: _containers.RepeatedCompositeFieldContainer[Algorithm]
    workload: str
    n: int
    seed: int
    semantics: Semantics
    options: SweepOptions
    def __init__(self, formats: _Optional[_Iterable[_Union[Format, _Mapping]]] = ..., algorithms: _Optional[_Iterable[_Union[Algorithm, _Mapping]]] = ..., workload: _Optional[str] = ..., n: _Optional[int] = ..., seed: _Optional[int] = ..., semantics: _Optional[_Union[Semantics, _Mapping]] = ..., options: _Optional[_Union[SweepOptions, _Mapping]] = ...) -> None: ...

class SweepProgress(_message.Message):
    __slots__ = ("done", "total")
    DONE_FIELD_NUMBER: _ClassVar[int]
    TOTAL_FIELD_NUMBER: _ClassVar[int]
    done: int
    total: int
    def __init__(self, done: _Optional[int] = ..., total: _Optional[int] = ...) -> None: ...

class Row(_message.Message):
    __slots__ = ("algorithm", "exp_bits", "frac_bits", "subnormals", "n", "true_hits", "true_misses", "false_hits", "false_misses", "false_hit_rate", "false_hit_rate_lo", "false_hit_rate_hi", "false_miss_kinds", "emulated", "seconds", "tests_per_second", "ops_convert", "ops_add_sub", "ops_mul", "ops_compare", "ops_select", "ops_special", "ops_neg", "ops_bool", "ops_fp", "slice_luts", "slice_registers", "min_period_ns", "ecp5_luts", "ecp5_ffs", "ecp5_dsps", "ecp5_fmax_mhz")
    class FalseMissKindsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    ALGORITHM_FIELD_NUMBER: _ClassVar[int]
    EXP_BITS_FIELD_NUMBER: _ClassVar[int]
    FRAC_BITS_FIELD_NUMBER: _ClassVar[int]
    SUBNORMALS_FIELD_NUMBER: _ClassVar[int]
    N_FIELD_NUMBER: _ClassVar[int]
    TRUE_HITS_FIELD_NUMBER: _ClassVar[int]
    TRUE_MISSES_FIELD_NUMBER: _ClassVar[int]
    FALSE_HITS_FIELD_NUMBER: _ClassVar[int]
    FALSE_MISSES_FIELD_NUMBER: _ClassVar[int]
    FALSE_HIT_RATE_FIELD_NUMBER: _ClassVar[int]
    FALSE_HIT_RATE_LO_FIELD_NUMBER: _ClassVar[int]
    FALSE_HIT_RATE_HI_FIELD_NUMBER: _ClassVar[int]
    FALSE_MISS_KINDS_FIELD_NUMBER: _ClassVar[int]
    EMULATED_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    TESTS_PER_SECOND_FIELD_NUMBER: _ClassVar[int]
    OPS_CONVERT_FIELD_NUMBER: _ClassVar[int]
    OPS_ADD_SUB_FIELD_NUMBER: _ClassVar[int]
    OPS_MUL_FIELD_NUMBER: _ClassVar[int]
    OPS_COMPARE_FIELD_NUMBER: _ClassVar[int]
    OPS_SELECT_FIELD_NUMBER: _ClassVar[int]
    OPS_SPECIAL_FIELD_NUMBER: _ClassVar[int]
    OPS_NEG_FIELD_NUMBER: _ClassVar[int]
    OPS_BOOL_FIELD_NUMBER: _ClassVar[int]
    OPS_FP_FIELD_NUMBER: _ClassVar[int]
    SLICE_LUTS_FIELD_NUMBER: _ClassVar[int]
    SLICE_REGISTERS_FIELD_NUMBER: _ClassVar[int]
    MIN_PERIOD_NS_FIELD_NUMBER: _ClassVar[int]
    ECP5_LUTS_FIELD_NUMBER: _ClassVar[int]
    ECP5_FFS_FIELD_NUMBER: _ClassVar[int]
    ECP5_DSPS_FIELD_NUMBER: _ClassVar[int]
    ECP5_FMAX_MHZ_FIELD_NUMBER: _ClassVar[int]
    algorithm: str
    exp_bits: int
    frac_bits: int
    subnormals: Subnormals
    n: int
    true_hits: int
    true_misses: int
    false_hits: int
    false_misses: int
    false_hit_rate: float
    false_hit_rate_lo: float
    false_hit_rate_hi: float
    false_miss_kinds: _containers.ScalarMap[str, int]
    emulated: int
    seconds: float
    tests_per_second: float
    ops_convert: int
    ops_add_sub: int
    ops_mul: int
    ops_compare: int
    ops_select: int
    ops_special: int
    ops_neg: int
    ops_bool: int
    ops_fp: int
    slice_luts: int
    slice_registers: int
    min_period_ns: float
    ecp5_luts: int
    ecp5_ffs: int
    ecp5_dsps: int
    ecp5_fmax_mhz: float
    def __init__(self, algorithm: _Optional[str] = ..., exp_bits: _Optional[int] = ..., frac_bits: _Optional[int] = ..., subnormals: _Optional[_Union[Subnormals, str]] = ..., n: _Optional[int] = ..., true_hits: _Optional[int] = ..., true_misses: _Optional[int] = ..., false_hits: _Optional[int] = ..., false_misses: _Optional[int] = ..., false_hit_rate: _Optional[float] = ..., false_hit_rate_lo: _Optional[float] = ..., false_hit_rate_hi: _Optional[float] = ..., false_miss_kinds: _Optional[_Mapping[str, int]] = ..., emulated: _Optional[int] = ..., seconds: _Optional[float] = ..., tests_per_second: _Optional[float] = ..., ops_convert: _Optional[int] = ..., ops_add_sub: _Optional[int] = ..., ops_mul: _Optional[int] = ..., ops_compare: _Optional[int] = ..., ops_select: _Optional[int] = ..., ops_special: _Optional[int] = ..., ops_neg: _Optional[int] = ..., ops_bool: _Optional[int] = ..., ops_fp: _Optional[int] = ..., slice_luts: _Optional[int] = ..., slice_registers: _Optional[int] = ..., min_period_ns: _Optional[float] = ..., ecp5_luts: _Optional[int] = ..., ecp5_ffs: _Optional[int] = ..., ecp5_dsps: _Optional[int] = ..., ecp5_fmax_mhz: _Optional[float] = ...) -> None: ...

class SweepRow(_message.Message):
    __slots__ = ("row", "false_miss_index", "false_miss_vectors")
    ROW_FIELD_NUMBER: _ClassVar[int]
    FALSE_MISS_INDEX_FIELD_NUMBER: _ClassVar[int]
    FALSE_MISS_VECTORS_FIELD_NUMBER: _ClassVar[int]
    row: Row
    false_miss_index: _containers.RepeatedScalarFieldContainer[int]
    false_miss_vectors: VectorBatch
    def __init__(self, row: _Optional[_Union[Row, _Mapping]] = ..., false_miss_index: _Optional[_Iterable[int]] = ..., false_miss_vectors: _Optional[_Union[VectorBatch, _Mapping]] = ...) -> None: ...

class SweepDone(_message.Message):
    __slots__ = ("schema", "raabb_version", "workload", "n", "seed", "semantics", "skip", "elapsed_seconds")
    SCHEMA_FIELD_NUMBER: _ClassVar[int]
    RAABB_VERSION_FIELD_NUMBER: _ClassVar[int]
    WORKLOAD_FIELD_NUMBER: _ClassVar[int]
    N_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SEMANTICS_FIELD_NUMBER: _ClassVar[int]
    SKIP_FIELD_NUMBER: _ClassVar[int]
    ELAPSED_SECONDS_FIELD_NUMBER: _ClassVar[int]
    schema: str
    raabb_version: str
    workload: str
    n: int
    seed: int
    semantics: Semantics
    skip: bool
    elapsed_seconds: float
    def __init__(self, schema: _Optional[str] = ..., raabb_version: _Optional[str] = ..., workload: _Optional[str] = ..., n: _Optional[int] = ..., seed: _Optional[int] = ..., semantics: _Optional[_Union[Semantics, _Mapping]] = ..., skip: _Optional[bool] = ..., elapsed_seconds: _Optional[float] = ...) -> None: ...

class SweepEvent(_message.Message):
    __slots__ = ("progress", "row", "done")
    PROGRESS_FIELD_NUMBER: _ClassVar[int]
    ROW_FIELD_NUMBER: _ClassVar[int]
    DONE_FIELD_NUMBER: _ClassVar[int]
    progress: SweepProgress
    row: SweepRow
    done: SweepDone
    def __init__(self, progress: _Optional[_Union[SweepProgress, _Mapping]] = ..., row: _Optional[_Union[SweepRow, _Mapping]] = ..., done: _Optional[_Union[SweepDone, _Mapping]] = ...) -> None: ...

class CheckConfig(_message.Message):
    __slots__ = ("format", "algorithm", "semantics", "counts_only", "allow_empty")
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    ALGORITHM_FIELD_NUMBER: _ClassVar[int]
    SEMANTICS_FIELD_NUMBER: _ClassVar[int]
    COUNTS_ONLY_FIELD_NUMBER: _ClassVar[int]
    ALLOW_EMPTY_FIELD_NUMBER: _ClassVar[int]
    format: Format
    algorithm: Algorithm
    semantics: Semantics
    counts_only: bool
    allow_empty: bool
    def __init__(self, format: _Optional[_Union[Format, _Mapping]] = ..., algorithm: _Optional[_Union[Algorithm, _Mapping]] = ..., semantics: _Optional[_Union[Semantics, _Mapping]] = ..., counts_only: _Optional[bool] = ..., allow_empty: _Optional[bool] = ...) -> None: ...

class CheckRequest(_message.Message):
    __slots__ = ("config", "vectors")
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    VECTORS_FIELD_NUMBER: _ClassVar[int]
    config: CheckConfig
    vectors: VectorBatch
    def __init__(self, config: _Optional[_Union[CheckConfig, _Mapping]] = ..., vectors: _Optional[_Union[VectorBatch, _Mapping]] = ...) -> None: ...

class CheckResponse(_message.Message):
    __slots__ = ("row", "exact", "hit", "false_miss_rows")
    ROW_FIELD_NUMBER: _ClassVar[int]
    EXACT_FIELD_NUMBER: _ClassVar[int]
    HIT_FIELD_NUMBER: _ClassVar[int]
    FALSE_MISS_ROWS_FIELD_NUMBER: _ClassVar[int]
    row: Row
    exact: _containers.RepeatedScalarFieldContainer[bool]
    hit: _containers.RepeatedScalarFieldContainer[bool]
    false_miss_rows: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, row: _Optional[_Union[Row, _Mapping]] = ..., exact: _Optional[_Iterable[bool]] = ..., hit: _Optional[_Iterable[bool]] = ..., false_miss_rows: _Optional[_Iterable[int]] = ...) -> None: ...

class ListAlgorithmsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class AlgorithmInfo(_message.Message):
    __slots__ = ("name", "summary")
    NAME_FIELD_NUMBER: _ClassVar[int]
    SUMMARY_FIELD_NUMBER: _ClassVar[int]
    name: str
    summary: str
    def __init__(self, name: _Optional[str] = ..., summary: _Optional[str] = ...) -> None: ...

class ListAlgorithmsResponse(_message.Message):
    __slots__ = ("algorithms", "plugins_allowed")
    ALGORITHMS_FIELD_NUMBER: _ClassVar[int]
    PLUGINS_ALLOWED_FIELD_NUMBER: _ClassVar[int]
    algorithms: _containers.RepeatedCompositeFieldContainer[AlgorithmInfo]
    plugins_allowed: bool
    def __init__(self, algorithms: _Optional[_Iterable[_Union[AlgorithmInfo, _Mapping]]] = ..., plugins_allowed: _Optional[bool] = ...) -> None: ...

class ReportRequest(_message.Message):
    __slots__ = ("formats", "algorithms", "semantics", "inputs", "n", "seed", "timeout_seconds", "scenes", "scene_size")
    FORMATS_FIELD_NUMBER: _ClassVar[int]
    ALGORITHMS_FIELD_NUMBER: _ClassVar[int]
    SEMANTICS_FIELD_NUMBER: _ClassVar[int]
    INPUTS_FIELD_NUMBER: _ClassVar[int]
    N_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    TIMEOUT_SECONDS_FIELD_NUMBER: _ClassVar[int]
    SCENES_FIELD_NUMBER: _ClassVar[int]
    SCENE_SIZE_FIELD_NUMBER: _ClassVar[int]
    formats: _containers.RepeatedCompositeFieldContainer[Format]
    algorithms: _containers.RepeatedScalarFieldContainer[str]
    semantics: Semantics
    inputs: Format
    n: int
    seed: int
    timeout_seconds: float
    scenes: _containers.RepeatedScalarFieldContainer[str]
    scene_size: int
    def __init__(self, formats: _Optional[_Iterable[_Union[Format, _Mapping]]] = ..., algorithms: _Optional[_Iterable[str]] = ..., semantics: _Optional[_Union[Semantics, _Mapping]] = ..., inputs: _Optional[_Union[Format, _Mapping]] = ..., n: _Optional[int] = ..., seed: _Optional[int] = ..., timeout_seconds: _Optional[float] = ..., scenes: _Optional[_Iterable[str]] = ..., scene_size: _Optional[int] = ...) -> None: ...

class ReportProgress(_message.Message):
    __slots__ = ("done", "total", "step")
    DONE_FIELD_NUMBER: _ClassVar[int]
    TOTAL_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    done: int
    total: int
    step: str
    def __init__(self, done: _Optional[int] = ..., total: _Optional[int] = ..., step: _Optional[str] = ...) -> None: ...

class ReportFile(_message.Message):
    __slots__ = ("path", "content")
    PATH_FIELD_NUMBER: _ClassVar[int]
    CONTENT_FIELD_NUMBER: _ClassVar[int]
    path: str
    content: bytes
    def __init__(self, path: _Optional[str] = ..., content: _Optional[bytes] = ...) -> None: ...

class ReportDone(_message.Message):
    __slots__ = ("schema", "raabb_version", "files", "elapsed_seconds")
    SCHEMA_FIELD_NUMBER: _ClassVar[int]
    RAABB_VERSION_FIELD_NUMBER: _ClassVar[int]
    FILES_FIELD_NUMBER: _ClassVar[int]
    ELAPSED_SECONDS_FIELD_NUMBER: _ClassVar[int]
    schema: str
    raabb_version: str
    files: int
    elapsed_seconds: float
    def __init__(self, schema: _Optional[str] = ..., raabb_version: _Optional[str] = ..., files: _Optional[int] = ..., elapsed_seconds: _Optional[float] = ...) -> None: ...

class ReportEvent(_message.Message):
    __slots__ = ("progress", "file", "done")
    PROGRESS_FIELD_NUMBER: _ClassVar[int]
    FILE_FIELD_NUMBER: _ClassVar[int]
    DONE_FIELD_NUMBER: _ClassVar[int]
    progress: ReportProgress
    file: ReportFile
    done: ReportDone
    def __init__(self, progress: _Optional[_Union[ReportProgress, _Mapping]] = ..., file: _Optional[_Union[ReportFile, _Mapping]] = ..., done: _Optional[_Union[ReportDone, _Mapping]] = ...) -> None: ...
