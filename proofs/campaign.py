"""Proof campaigns: many proofs, run wherever an executor runs them, kept in one store.

A campaign is named and is the product **algorithms x semantics x inputs x formats**
(:func:`plan`). Its tasks are proofs (:class:`ProofTask`), each run by :func:`proof_task`
-- on this machine one after another, or on a Dask cluster (:mod:`raabb.executors`) --
and each result is committed to the results store (:mod:`raabb.store`) the moment it
arrives. A re-run skips what is done; an interrupted one (Ctrl-C, SIGTERM, a killed
worker) loses no finished result.

**One source of truth.** A task's verdict is stored under the prover's own proof-cache
key (:func:`proofs.prover.cache_key`, through :func:`task_key`). Before a task is sent
anywhere, the store is asked for that key, then the proof cache; a verdict found in
either is taken (and copied into the store); a fresh verdict is written to both. So
``raabb prove`` after a campaign answers from the cache, and a campaign after ``raabb
prove`` does not prove again. A task whose key has changed since it was done (the
algorithm's source, the prover's code or the solver changed) is proved again.

**Each proof has a hard wall-clock limit.** :func:`proof_task` runs the proof in an
isolated process of its own process group (:func:`raabb.isolation.run`): at ``timeout``
the prover is asked to stop, :data:`KILL_GRACE` s later the group (the prover's query
workers, a solver that does not answer, a plug-in that hangs) is killed and the task is
an ``unknown`` verdict saying so. On a Dask worker this is the worker enforcing it. A
plug-in travels as its source text and is loaded only in that isolated process.

**Semantics** are named (:data:`SEMANTICS`); ``all`` is the five of the proof-time
benchmark. A custom one is written ``[ftz:|flopoco:]choice=value+choice=value``, e.g.
``ftz:ftz_ops=directed`` or ``nan_minmax=ternary+zero_times_inf=zero``.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import socket
import time
from collections.abc import Callable
from typing import Any

from proofs import prover
from proofs.prover import Verdict
from raabb import algorithms, isolation
from raabb.errors import ClusterError, InvalidParameter, PluginError, TimedOut
from raabb.executors import Executor, TaskFailed
from raabb.formats import (DATAPATHS, E_RANGE, M_RANGE, FLOAT64, Format, Semantics,
                           parse_input_format)
from raabb.store import Store

SCHEMA = "raabb.campaign/1"
#: a proof is killed this long after its --timeout (then it is an unknown verdict)
KILL_GRACE = 5.0
#: the named semantics: (subnormal mode of the formats, semantics)
SEMANTICS: dict[str, tuple[str, Semantics]] = {
    "default": ("ieee", Semantics()),
    "propagate": ("ieee", Semantics(nan_minmax="propagate")),
    "ternary": ("ieee", Semantics(nan_minmax="ternary")),
    "0*inf=0": ("ieee", Semantics(zero_times_inf="zero")),
    "ternary+0*inf=0": ("ieee", Semantics(nan_minmax="ternary", zero_times_inf="zero")),
    "ftz-plain": ("ftz", Semantics()),
    "ftz-directed": ("ftz", Semantics(ftz_convert="directed", ftz_ops="directed")),
    # the authors' FloPoCo-built datapath (raabb.formats.DATAPATHS["flopoco"])
    "flopoco": ("flopoco", Semantics(**{k: v for k, v in DATAPATHS["flopoco"].items()
                                        if k != "subnormals"})),
}
#: ``--semantics all``: the five of benchmarks/bench_prove.py
ALL_SEMANTICS = ("default", "propagate", "ternary+0*inf=0", "ftz-plain", "ftz-directed")
#: the proof options a campaign fixes (prove()'s keyword arguments) and their defaults
OPTIONS = {"timeout": 120.0, "jobs": 1, "crosscheck": 2.0, "search_budget": 20.0,
           "glue_timeout": 0.0, "second_solver": None, "second_timeout": 30.0,
           "crosscheck_goals": "miss", "format_free": False}


# --- the axes -------------------------------------------------------------------------------
def parse_semantics(text: str) -> list[tuple[str, str, Semantics]]:
    """``--semantics``: comma-separated names (:data:`SEMANTICS`), ``all``, or custom
    ``[ftz:|flopoco:]choice=value+...``; as (name, subnormals, Semantics), in the order given.

    >>> [n for n, _, _ in parse_semantics("default,ftz:ftz_ops=directed")]
    ['default', 'ftz:ftz_ops=directed']
    """
    out: list[tuple[str, str, Semantics]] = []
    for item in [p.strip() for p in str(text).split(",") if p.strip()] or [""]:
        if item == "all":
            out += [(n, *SEMANTICS[n]) for n in ALL_SEMANTICS]
            continue
        if item in SEMANTICS:
            out.append((item, *SEMANTICS[item]))
            continue
        sub, body = ("ieee", item)
        for prefix in ("ftz", "flopoco"):
            if item.startswith(prefix + ":"):
                sub, body = prefix, item[len(prefix) + 1:]
        kw: dict[str, str] = {}
        for part in body.split("+"):
            k, eq, v = part.partition("=")
            k = k.strip().replace("-", "_")
            if not eq or k not in Semantics.CHOICES or v.strip() not in Semantics.CHOICES[k]:
                raise InvalidParameter(
                    "--semantics", "all, names among " + ", ".join(SEMANTICS) + ", or "
                    "[ftz:|flopoco:]choice=value+... with choices " + "; ".join(
                        f"{c}={'|'.join(vs)}" for c, vs in Semantics.CHOICES.items()), item)
            kw[k] = v.strip()
        sem = Semantics(**kw)
        sem.check_format(Format(E_RANGE[0], M_RANGE[0], sub))   # phase 1 needs no subnormals
        out.append((item, sub, sem))
    names = [n for n, _, _ in out]
    if len(set(names)) != len(names):
        raise InvalidParameter("--semantics", "distinct semantics", text)
    return out


def input_name(inputs: Format) -> str:
    return "float64" if inputs == FLOAT64 else f"{inputs.exp_bits},{inputs.frac_bits}"


def task_id(alg: str, fmt: Format, sem_name: str, inputs: Format) -> str:
    """A task's name in the store: ``robust E8M7 default float64``."""
    return f"{alg} {fmt.name} {sem_name} {input_name(inputs)}"


@dataclasses.dataclass(frozen=True)
class ProofTask:
    """One proof, as it travels to a worker (picklable: the algorithm is a Ref)."""

    task: str
    ref: tuple
    fmt: Format
    sem: Semantics
    inputs: Format
    options: tuple[tuple[str, Any], ...]     # prove()'s keyword arguments

    @property
    def kwargs(self) -> dict[str, Any]:
        return dict(self.options)


def check_options(options: dict) -> dict:
    """The proof options with defaults filled in; unknown ones refused."""
    bad = set(options) - set(OPTIONS)
    if bad:
        raise InvalidParameter("options", "among " + ", ".join(OPTIONS), sorted(bad))
    out = {**OPTIONS, **{k: v for k, v in options.items() if v is not None}}
    t = out["timeout"]
    if not isinstance(t, (int, float)) or not 0 < t <= 86400:
        raise InvalidParameter("--timeout", "seconds in (0, 86400]", t)
    if isinstance(out["jobs"], bool) or not isinstance(out["jobs"], int) \
            or not 1 <= out["jobs"] <= 64:
        raise InvalidParameter("--jobs", "an integer in 1..64", out["jobs"])
    out["crosscheck_goals"] = ",".join(prover.parse_cross_goals(out["crosscheck_goals"]))
    if not isinstance(out["format_free"], bool):
        raise InvalidParameter("--format-free", "true or false", out["format_free"])
    return out


def portable(ref: tuple, *, source: bool) -> tuple:
    """A Ref a worker can load: a plug-in file as its text when ``source`` (workers on
    other machines); its name and cache key stay the file's."""
    if ref[0] == "file" and source:
        path, _, fn = ref[1].rpartition(":")
        try:
            with open(path) as fh:
                return ("source", fh.read(), fn, path)
        except OSError as e:
            raise PluginError(f"cannot read plug-in file {path!r}: {e}") from None
    return ref


def key_algorithm(ref: tuple) -> Any:
    """What the prover's cache key is computed from: a built-in, or a plug-in's stand-in
    (described in an isolated process: its code never runs here)."""
    if ref[0] == "builtin":
        return algorithms.BUILTINS[ref[1]]
    return isolation.stand_in(isolation.describe(ref))


def task_key(alg: Any, fmt: Format, sem: Semantics, inputs: Format, options: dict) -> str | None:
    """The proof-cache key of a task (None: an algorithm the cache cannot identify)."""
    path = prover._cache_path(alg, fmt, sem, inputs, crosscheck=options["crosscheck"],
                              second_solver=options["second_solver"],
                              crosscheck_goals=options.get("crosscheck_goals", "miss"))
    return None if path is None else path.stem


def _cache_file(alg: Any, fmt: Format, sem: Semantics, inputs: Format, options: dict):
    return prover._cache_path(alg, fmt, sem, inputs, crosscheck=options["crosscheck"],
                              second_solver=options["second_solver"],
                              crosscheck_goals=options.get("crosscheck_goals", "miss"))


def read_cache(alg: Any, fmt: Format, sem: Semantics, inputs: Format, options: dict
               ) -> dict | None:
    """The proof cache's document for a task, as the prover wrote it (its proof time
    kept), or None."""
    path = _cache_file(alg, fmt, sem, inputs, options)
    if path is None:
        return None
    try:
        doc = json.loads(path.read_text())
        Verdict.from_dict(doc, alg.name, fmt, sem, inputs)      # the prover can read it
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return doc


def write_cache(alg: Any, fmt: Format, sem: Semantics, inputs: Format, options: dict,
                doc: dict) -> None:
    """Put a store verdict into the proof cache if the cache lacks it (as prove() writes
    its entries: the JSON document, replaced atomically)."""
    path = _cache_file(alg, fmt, sem, inputs, options)
    if path is None or path.exists() or doc.get("verdict") not in ("proved", "counterexample"):
        return
    prover.write_cache_entry(path, doc)


# --- one proof, where an executor runs it -------------------------------------------------------
def prove_target(ref: tuple, fmt: Format, sem: Semantics, inputs: Format, *,
                 should_stop: Callable[[], bool], on_progress: Callable[..., None],
                 **options: Any) -> Verdict:
    """:func:`proofs.prover.prove` of the algorithm ``ref`` names (in an isolated
    process). A plug-in is first run on a few vectors (:func:`raabb.isolation.smoke_run`),
    so one that raises or exits fails at once with a clear message."""
    alg = isolation.resolve(ref)
    if ref[0] != "builtin":
        isolation.smoke_run(alg, fmt, sem)
    return prover.prove(alg, fmt, sem, inputs, should_stop=should_stop,
                        on_progress=on_progress, **options)


def _where() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def proof_task(t: ProofTask, should_stop: Callable[[], bool] | None = None) -> dict:
    """Prove one task in an isolated process with a hard wall-clock limit (``timeout`` +
    :data:`KILL_GRACE`): ``{"verdict": Verdict, "worker": host:pid}``.

    Raises:
        ClusterError: this is a daemonic Dask worker (it may not start processes).
        PluginFailed, SolverError, InternalError: as the proof raised them.
    """
    if multiprocessing.current_process().daemon:
        raise ClusterError("this Dask worker's processes are daemonic and may not start "
                           "the proof's processes: start the workers with "
                           "DASK_DISTRIBUTED__WORKER__DAEMON=False in their environment "
                           "(or dask worker --no-nanny)")
    isolation.add_preload(["proofs.prover", "proofs.campaign", "proofs.statements",
                           "proofs.search"])
    kw = t.kwargs
    timeout = float(kw["timeout"])
    t0 = time.monotonic()
    plugin = isolation.ref_name(t.ref) if t.ref[0] != "builtin" else None
    try:
        v = isolation.run(prove_target, (t.ref, t.fmt, t.sem, t.inputs), kw,
                          timeout=timeout + KILL_GRACE, grace=1.0, should_stop=should_stop,
                          plugin=plugin, name=f"raabb-proof-{t.fmt.name}",
                          env={"RAABB_CACHE": str(prover.cache_dir())})
    except TimedOut:
        v = Verdict("unknown", isolation.ref_name(t.ref), t.fmt, t.sem, t.inputs,
                    time.monotonic() - t0, [],
                    reason=f"the proof did not end within its hard limit (--timeout "
                    f"{timeout:g} s + {KILL_GRACE:g} s); its processes were killed",
                    route=f"none (killed); rounding model: "
                    f"{prover.rounding_model_basis(t.fmt, t.sem)}")
    return {"verdict": v, "worker": _where()}


def prove_many(ref: tuple, fmts: list[Format], sem: Semantics, inputs: Format,
               options: dict, executor: Executor, *,
               on_verdict: Callable[[int, Verdict], None],
               should_stop: Callable[[], bool] | None = None) -> None:
    """``raabb prove`` over many formats on an executor: ``on_verdict(i, verdict)`` in
    format order (the proofs run in parallel). Options as prove()'s, ``use_cache``
    included."""
    ref = portable(ref, source=executor.kind == "dask")
    tasks = [ProofTask(f.name, ref, f, sem, inputs, tuple(sorted(options.items())))
             for f in fmts]
    executor.run(proof_task, tasks, lambda i, r: on_verdict(i, r["verdict"]),
                 should_stop=should_stop, ordered=True, window=0, label="proof")


# --- campaigns ---------------------------------------------------------------------------------
def make_spec(algorithms_: list[str], exps: list[int], mants: list[int], semantics: str,
              inputs: list[str], options: dict) -> dict:
    """A campaign's definition (what the store keeps and a re-run must match)."""
    sems = parse_semantics(semantics)
    ins = [input_name(parse_input_format(i)) for i in inputs]
    for e in exps:
        if not E_RANGE[0] <= e <= E_RANGE[1]:
            raise InvalidParameter("--exp", f"in {E_RANGE[0]}..{E_RANGE[1]}", e)
    for m in mants:
        if not M_RANGE[0] <= m <= M_RANGE[1]:
            raise InvalidParameter("--mant", f"in {M_RANGE[0]}..{M_RANGE[1]}", m)
    if not algorithms_:
        raise InvalidParameter("--algorithm", "one or more algorithms", algorithms_)
    opts = check_options(options)
    return {"schema": SCHEMA, "algorithms": list(algorithms_), "exp_bits": sorted(set(exps)),
            "frac_bits": sorted(set(mants)), "semantics": [n for n, _, _ in sems],
            "inputs": list(dict.fromkeys(ins)),
            "options": {k: opts[k] for k in sorted(opts)}}


@dataclasses.dataclass
class PlannedTask:
    """A campaign task as the driver sees it: its row, its Ref, its key."""

    row: dict
    ref: tuple
    alg: Any          # the Algorithm (or a plug-in's stand-in) the key is made from
    fmt: Format
    sem: Semantics
    inputs: Format
    key: str | None


def plan(spec: dict) -> list[PlannedTask]:
    """The tasks of a campaign, in a fixed order: algorithm, semantics, inputs, E, M."""
    options = {**OPTIONS, **spec["options"]}   # a store written before an option existed
    out = []
    for a in spec["algorithms"]:
        ref = isolation.ref_of(a)
        alg = key_algorithm(ref)
        name = isolation.ref_name(ref)
        for sem_name, sub, sem in parse_semantics(",".join(spec["semantics"])):
            for inp_text in spec["inputs"]:
                inputs = parse_input_format(inp_text)
                for e in spec["exp_bits"]:
                    for m in spec["frac_bits"]:
                        fmt = Format(e, m, sub)
                        row = {"task": task_id(name, fmt, sem_name, inputs), "algorithm": name,
                               "exp_bits": e, "frac_bits": m, "subnormals": sub,
                               "semantics": sem_name, "inputs": input_name(inputs)}
                        out.append(PlannedTask(row, ref, alg, fmt, sem, inputs,
                                               task_key(alg, fmt, sem, inputs, options)))
    return out


def run_campaign(store: Store, name: str, spec: dict, executor: Executor, *,
                 retry_unknown: bool = False, use_cache: bool = True,
                 should_stop: Callable[[], bool] | None = None,
                 on_progress: Callable[[int, int], None] | None = None,
                 on_result: Callable[[dict], None] | None = None) -> dict:
    """Run (or continue) campaign ``name``: every task not yet done, on ``executor``.

    Args:
        store: the results store (the campaign is created in it, or must match it).
        spec: from :func:`make_spec`.
        retry_unknown: prove again the tasks whose last verdict was ``unknown`` (errors
            are always retried).
        use_cache: consult and fill the prover's proof cache too.
        on_progress: ``(tasks done, tasks)``, skipped ones included.
        on_result: each new result's row (``task``, ``status``, ``seconds``, ``source``,
            ``error``), as it is committed.

    Returns:
        the store's counts of the campaign, plus ``skipped`` (done before) and ``ran``.

    Raises:
        Stop: ``should_stop`` turned true (every finished result is in the store).
        InvalidParameter: a campaign of that name with another definition.
    """
    tasks = plan(spec)
    store.define(name, spec, [t.row for t in tasks])
    options = {**OPTIONS, **spec["options"]}   # a store written before an option existed
    done_before = store.results(name)
    todo: list[PlannedTask] = []
    skipped = 0
    for t in tasks:
        r = done_before.get(t.row["task"])
        if r is not None and t.key is not None and r["key"] == t.key and (
                r["status"] in ("proved", "counterexample")
                or r["status"] == "unknown" and not retry_unknown):
            skipped += 1
            if use_cache and r["status"] != "unknown":
                doc = store.verdict(t.key)
                if doc is not None:
                    write_cache(t.alg, t.fmt, t.sem, t.inputs, options, doc)
            continue
        doc = store.verdict(t.key) if t.key is not None else None
        source = "store"
        if doc is None and use_cache and t.key is not None:
            doc, source = read_cache(t.alg, t.fmt, t.sem, t.inputs, options), "cache"
        if doc is not None:
            store.record(name, t.row["task"], status=doc["verdict"], key=t.key, doc=doc,
                         seconds=float(doc["seconds"]), source=source)
            if use_cache:
                write_cache(t.alg, t.fmt, t.sem, t.inputs, options, doc)
            skipped += 1
            continue
        todo.append(t)
    total = len(tasks)
    finished = [total - len(todo)]
    if on_progress is not None:
        on_progress(finished[0], total)
    dask = executor.kind == "dask"
    prove_opts = {**{k: options[k] for k in OPTIONS}, "use_cache": use_cache}
    work = [ProofTask(t.row["task"], portable(t.ref, source=dask), t.fmt, t.sem, t.inputs,
                      tuple(sorted(prove_opts.items()))) for t in todo]

    def arrived(i: int, out: Any) -> None:
        t = todo[i]
        if isinstance(out, TaskFailed):
            e = out.error
            row = {"task": t.row["task"], "status": "error", "seconds": None,
                   "source": executor.kind, "error": f"{type(e).__name__}: {e}"}
            store.record(name, t.row["task"], status="error", key=t.key, source=executor.kind,
                         error=row["error"])
        else:
            v: Verdict = out["verdict"]
            doc = v.as_dict()
            row = {"task": t.row["task"], "status": v.verdict, "seconds": v.seconds,
                   "source": "cache" if v.cached else executor.kind, "error": None}
            store.record(name, t.row["task"], status=v.verdict, key=t.key, doc=doc,
                         seconds=v.seconds, source=row["source"], worker=out["worker"])
            if use_cache:
                write_cache(t.alg, t.fmt, t.sem, t.inputs, options, doc)
        finished[0] += 1
        if on_result is not None:
            on_result(row)
        if on_progress is not None:
            on_progress(finished[0], total)

    if work:
        executor.run(proof_task, work, arrived, should_stop=should_stop, ordered=False,
                     window=0, label="proof", failures="return")
    return {**store.counts(name), "skipped": skipped, "ran": len(work)}


def table(store: Store, name: str) -> list[dict]:
    """A campaign's rows for ``raabb campaign show``: the task's axes, status, seconds,
    where it came from, and for a counterexample the vector (hex) and how it was found.

    Raises:
        InvalidParameter: no campaign of that name in the store.
    """
    if store.spec(name) is None:
        names = [c["name"] for c in store.campaigns()]
        raise InvalidParameter("NAME", "a campaign in the store (" + (", ".join(names)
                               or "it has none") + ")", name)
    out = []
    for r in store.table(name):
        doc = r.pop("doc")
        r.pop("key")
        cx = (doc or {}).get("counterexample")
        r["verdict"] = doc.get("verdict") if doc else None
        r["reason"] = doc.get("reason", "") if doc else ""
        r["contract"] = doc.get("contract", "") if doc else ""
        r["solver"] = doc.get("solver", "") if doc else ""
        r["counterexample"] = ({k: cx[k] for k in ("origin", "inv_dir", "box_min",
                                                   "box_max", "parallel", "found_by")}
                               if cx else None)
        r["verdict_doc"] = doc
        out.append(r)
    return out


__all__ = ["ALL_SEMANTICS", "KILL_GRACE", "OPTIONS", "ProofTask", "SCHEMA", "SEMANTICS",
           "make_spec", "parse_semantics", "plan", "proof_task", "prove_many",
           "prove_target", "read_cache", "run_campaign", "table", "task_id", "task_key",
           "write_cache"]
