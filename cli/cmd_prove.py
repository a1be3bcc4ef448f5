"""``raabb prove``: the no-false-miss theorem per format, or a replayed counterexample.

Exit codes: 0 proved (every format asked), 1 a counterexample (for any format), 3 unknown
or timeout (for any format, and no counterexample), 2 usage error, 4 solver error, 6 the
server could not answer, 70 internal error (cli/common.py has the table).
"""

from __future__ import annotations

import json
import sys

import click

from cli import isolated
from cli.common import (algorithm_refs, client_from, cluster_options, datapath_from,
                        datapath_options, executor_from, exp_list, handle_errors,
                        modelled_datapath_only, mant_list, run_isolated,
                        semantics_options, server_option)
from raabb import isolation
from raabb.errors import InvalidParameter, TimedOut
from raabb.formats import FLOAT64, Format, parse_input_format
from raabb.outputs import atomic_write, check_output_dir, check_output_file

#: a plug-in's proof runs isolated and is killed this long after its --timeout
KILL_GRACE = 5.0
#: what "contract" means, printed beside it
def _bar(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="query", leave=False, file=sys.stderr)


def _fmt_float(x: float) -> str:
    return f"{x!r} ({float(x).hex()})"


def contract_meaning(name: str) -> str:
    """One line on what a contract name promises (docs/json.md has the table)."""
    nan, *rest = name.split("+")
    parts = [{"weak": "a NaN t-value on an axis is allowed (the min/max units ignore it)",
              "strong": "no NaN t-value on an axis the ray can hit"}.get(nan, nan)]
    if "pair" in rest:
        parts.append("t_near of any axis <= t_far of any other when their exact intervals "
                     "overlap (a two-axis lemma)")
    else:
        parts.append("each axis's t_near <= "
                     + ("every format value >= the exact entry" if "near-format" in rest
                        else "the exact entry") + " and t_far >= "
                     + ("every format value <= the exact exit" if "far-format" in rest
                        else "the exact exit") + ", t_far > 0")
    return "; ".join(parts)


def render_verdict(v, *, trace_lines: int | None = None) -> str:
    """The text a user (or the service's client) prints for one verdict."""
    out = []
    inp = "float64" if v.inputs == FLOAT64 else v.inputs.name
    out.append(f"raabb prove: {v.algorithm} at {v.fmt.name} ({v.fmt.describe()}), inputs {inp}")
    out.append("semantics: " + "; ".join(v.sem.describe(v.fmt)))
    head = {"proved": "PROVED", "counterexample": "COUNTEREXAMPLE", "unknown": "UNKNOWN"}[v.verdict]
    extra = ""
    cached = ", cached" if v.cached else ""
    out.append(f"verdict: {head} in {v.seconds:.2f} s ({v.solver}{extra}{cached})")
    if v.reason:
        out.append(f"reason: {v.reason}")
    unfinished = [lm for lm in v.lemmas if lm.kind == "bit-precise" and lm.status == "unknown"]
    if v.verdict == "proved" and unfinished:
        out.append(f"note: {len(unfinished)} bit-precise cross-check(s) below did not finish "
                   "in their time box (--crosscheck). That is expected and does not weaken "
                   "the verdict: the proof rests on the abstract lemmas; the cross-checks are "
                   "corroboration only")
    out.append(f"route: {v.route}")
    if v.contract:
        out.append(f"contract {v.contract}: the combine lemma C[{v.contract}] holds and every "
                   f"axis meets it: {contract_meaning(v.contract)} (docs/json.md)")
    if v.glue:
        out.append(f"glue: {v.glue['text']}")
    if v.format_free:
        out.append(f"scope: {v.format_free['text']}")
    if v.conformance:
        c = v.conformance
        out.append(f"definition: the engines run what the proof covers (checked on "
                   f"{c['vectors']} vectors, {c['scalar_vectors']} of them through the gmpy2 "
                   f"model too)")
    out.append("lemmas:")
    groups: dict[str, list] = {}
    for lm in v.lemmas:
        groups.setdefault(lm.lemma, []).append(lm)
    for name, items in groups.items():
        statuses = sorted({i.status for i in items})
        secs = sum(i.seconds for i in items)
        kind = items[0].kind
        n = len(items)
        status = "/".join({"proved": "proved", "violated": "violated",
                           "unknown": "unknown"}[s] for s in statuses)
        cases = f"{n} cases" if n > 1 else ""
        bad = [i.case for i in items if i.status != "proved" and i.case != "-"]
        more = f" (not proved: {', '.join(bad)})" if bad else ""
        note = ""
        ff = sum(i.scope == "format-free" for i in items)
        if ff:
            note = ("format-free" if ff == n else f"{ff} of {n} format-free") + " (scope line)"
        if kind == "bit-precise":
            note = {"proved": "bit-precise cross-check: unsat",
                    "violated": "bit-precise cross-check: reachable (witness used)",
                    "unknown": "bit-precise cross-check: not finished in its time box"}[items[0].status]
            if items[0].detail.startswith("skipped"):
                note = f"bit-precise cross-check {items[0].detail}"
        out.append(f"  {name:18s} {status:9s} {cases:8s} {secs:7.2f} s  {note}{more}")
    asked = [lm for lm in v.lemmas if lm.second]
    if asked:
        agree = sum(lm.second == lm.status for lm in asked)
        unknown = sum(lm.second == "unknown" for lm in asked)
        out.append(f"second solver: agrees on {agree} of {len(asked)} queries it was asked "
                   f"({unknown} not finished in its time box; no disagreement)")
    cx = v.counterexample
    if cx is not None:
        out.append(f"counterexample (found by {cx.found_by}; replayed: exact reference HIT, "
                   "gmpy2 model MISS):")
        r = cx.vectors.row(0)
        out.append(f"  {'axis':4s} {'origin':34s} {'inv_dir':34s} {'box_min':34s} "
                   f"{'box_max':34s} parallel")
        for i, ax in enumerate("xyz"):
            out.append(f"  {ax:4s} {_fmt_float(r['origin'][i]):34s} {_fmt_float(r['inv_dir'][i]):34s} "
                       f"{_fmt_float(r['box_min'][i]):34s} {_fmt_float(r['box_max'][i]):34s} "
                       f"{r['parallel'][i]}")
        lines = cx.trace if trace_lines is None else cx.trace[:trace_lines]
        out.append("  intermediates at the format (gmpy2 model, in evaluation order):")
        for op, text in lines:
            out.append(f"    {op:14s} {text}")
        if trace_lines is not None and len(cx.trace) > trace_lines:
            out.append(f"    ... {len(cx.trace) - trace_lines} more (--json has them all)")
    return "\n".join(out)


@click.command("prove")
@click.option("--mant", "mant", required=True,
              help="Fraction bits M (FloPoCo's wF), 1..52; a list or range proves each.")
@click.option("--exp", "exp", default="11", show_default=True, help="Exponent bits E, 2..11.")
@click.option("--subnormals", type=click.Choice(["ieee", "ftz", "flopoco"]), default="ieee",
              show_default=True, help="ieee, ftz, or flopoco (FloPoCo's range; the whole datapath: --datapath).")
@click.option("--algorithm", "algorithm", default="interval", show_default=True,
              help="A built-in (raabb algorithms) or path/to/file.py:function.")
@click.option("--inputs", "inputs", default="float64", show_default=True,
              help="Input format of the theorem: float64, float32, float16, bfloat16 or E,M.")
@semantics_options
@datapath_options
@click.option("--timeout", type=float, default=120.0, show_default=True,
              help="Seconds for each format's proof (queries, cross-checks and search).")
@click.option("--jobs", type=int, default=2, show_default=True, help="Queries solved in parallel.")
@click.option("--crosscheck", type=float, default=2.0, show_default=True,
              help="Time box (s) of each bit-precise cross-check; 0: none.")
@click.option("--crosscheck-goals", default="miss", show_default=True,
              help="Which bit-precise cross-checks: miss (an alive axis raising its miss "
                   "flag), all, or a comma list of miss, nan-near, nan-far, far-nonpositive, "
                   "near-plus-inf.")
@click.option("--search", "search_budget", type=float, default=20.0, show_default=True,
              help="Seconds of counterexample search after a lemma fails over the reals.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (schema raabb.prove/1).")
@click.option("--export-smt2", type=click.Path(file_okay=False), default=None,
              help="Write every query to this directory (SMT-LIB 2).")
@click.option("--no-cache", is_flag=True, help="Do not read or write the proof cache.")
@click.option("--solver", "second_solver", type=click.Choice(["cvc5", "bitwuzla"]), default=None,
              help="A second solver for every query it can answer (cvc5: all; bitwuzla: the "
                   "bit-precise ones); a disagreement with z3 is an error, never a verdict.")
@click.option("--solver-timeout", type=float, default=30.0, show_default=True,
              help="The second solver's time box per query (s).")
@click.option("--format-free", is_flag=True,
              help="Prove the base per-axis lemmas once with the format's constants symbolic "
                   "and reuse them (from the proof cache) at every format of the class "
                   "(IEEE overflow and converters, IEEE subnormals or flush-to-zero, inputs "
                   "at least as wide): "
                   "proofs/no_false_miss.md, format-free lemmas.")
@click.option("--glue-timeout", type=float, default=0.0, show_default=True,
              help="Time box (s) of W, the whole theorem in one query, run beside the lemmas "
                   "as a second mechanical check of the glue (G checks it either way); 0: "
                   "not run.")
@click.option("--table", is_flag=True,
              help="One line per format: verdict, proof time and the estimator's false-hit "
                   "rate beside it (with --json, a list).")
@click.option("--table-n", type=int, default=100_000, show_default=True,
              help="With --table: vectors of the uniform workload for the false-hit rate "
                   "(0: none).")
@click.option("--plot", type=str, default=None,
              help="With --table: write a PNG of proof time (and false-hit rate) against M.")
@click.option("--in-flight", type=click.IntRange(1, 64), default=1, show_default=True,
              help="With --server: Prove calls in flight at once over the formats (a "
                   "server started with --scheduler proves them side by side on its "
                   "cluster).")
@cluster_options
@server_option
@handle_errors
def prove_cmd(mant, exp, subnormals, algorithm, inputs, timeout, jobs, crosscheck,
              crosscheck_goals, format_free, search_budget, as_json, export_smt2, no_cache, glue_timeout, table, table_n, plot,
              second_solver, solver_timeout, in_flight, server, **kw):
    """Prove that ALGORITHM never falsely misses at each format, or show a counterexample.

    Theorem: for every input vector of the input format (finite; box min <= max; a
    non-parallel axis has a non-zero inverse direction; parallel axes flagged, their
    inverse direction arbitrary), exact HIT implies the algorithm's HIT at the format.
    A plug-in (path/to/file.py:function) is run in a separate process: if it raises,
    exits, crashes or hangs, that is an error or a timeout, never a verdict.

    \b
    Examples:
      raabb prove --mant 7 --exp 8 --algorithm robust
      raabb prove --mant 1..23 --exp 8 --algorithm interval --table --plot times.png
      raabb prove --mant 23 --exp 8 --nan-minmax propagate --json
      raabb prove --mant 7 --exp 8 --algorithm mine.py:my_axis --no-cache
      raabb prove --mant 1..23 --exp 8 --algorithm robust --cluster local

    With --cluster local[:N] or --scheduler tcp://HOST:PORT the formats are proved in
    parallel on Dask workers (each proof killed 5 s past --timeout at the latest); for
    many formats, semantics and algorithms, and to keep the results, see raabb campaign.

    \b
    Exit codes:
      0 proved (every format asked)
      1 a counterexample (for any format; replayed before it is printed)
      3 unknown or timeout (for any format, and no counterexample)
      4 solver error (a model failing replay, two solvers disagreeing)
      2 bad input (one Error: line naming the parameter; a plug-in that fails)
      6 --server could not answer
      70 internal error (a bug: one line says where the details are)
      130 interrupted, 143 terminated (SIGTERM)
    """
    sem, subnormals = datapath_from(kw, subnormals)
    inp = parse_input_format(inputs)
    fmts = [Format(e, m, subnormals) for e in exp_list(exp) for m in mant_list(mant)]
    # the abstract backend (raabb/backends/abstract.py) has facts for these choices only
    modelled_datapath_only(fmts, sem, "for raabb prove")
    if table_n < 0 or table_n > 10**9:
        raise InvalidParameter("--table-n", "an integer in 0..10^9", table_n)
    if plot and not table:
        raise InvalidParameter("--plot", "used with --table", plot)
    if server and export_smt2:
        raise InvalidParameter("--export-smt2", "a local option (not with --server)", export_smt2)
    # every output path is checked before the work starts
    if plot:
        check_output_file(plot, "--plot", (".png",))
    if export_smt2:
        check_output_dir(export_smt2, "--export-smt2")
    dask = kw.get("cluster") is not None or kw.get("scheduler") is not None
    if server and dask:
        raise InvalidParameter("--server", "not with --cluster/--scheduler (start the server "
                               "with raabb serve --scheduler instead)", server)
    if export_smt2 and kw.get("scheduler"):
        raise InvalidParameter("--export-smt2", "a local option (not with --scheduler: the "
                               "workers would write the files)", export_smt2)
    refs = algorithm_refs(algorithm, remote=bool(server), single=True)
    ref = refs[0]
    plugin = ref[0] != "builtin"
    alg = isolation.resolve(ref) if not plugin else None
    client = None
    if server:
        client = client_from(server, kw)
    verdicts = []
    rates: list[float | None] = []
    tty = sys.stderr.isatty() and not as_json and client is None
    options = dict(timeout=timeout, jobs=jobs, crosscheck=crosscheck,
                   search_budget=search_budget, use_cache=not no_cache,
                   second_solver=second_solver, second_timeout=solver_timeout,
                   glue_timeout=glue_timeout)
    from proofs.prover import DEFAULT_CROSS_GOALS, parse_cross_goals
    goals = parse_cross_goals(crosscheck_goals)
    if goals != DEFAULT_CROSS_GOALS:
        options["crosscheck_goals"] = goals
    if format_free:
        if server or dask:
            raise InvalidParameter("--format-free", "a local option (not with --server, "
                                   "--cluster or --scheduler)", True)
        options["format_free"] = True

    def emit(v) -> None:
        verdicts.append(v)
        rate = _false_hit_rate(ref, v.fmt, sem, table_n) if table and table_n else None
        rates.append(rate)
        if not as_json:
            if table:
                fh = f"{rate:.3e}" if rate is not None else "-"
                click.echo(f"{v.algorithm:20s} {v.fmt.name:12s} {v.verdict:15s} "
                           f"{v.seconds:8.2f} s   false-hit rate {fh}"
                           + (" (cached proof)" if v.cached else ""))
            else:
                click.echo(render_verdict(v))
                if len(fmts) > 1:
                    click.echo("")

    if dask:
        _prove_on_cluster(ref, fmts, sem, inp, options, kw, emit, tty=tty,
                          export_smt2=export_smt2)
    elif client is not None and in_flight > 1 and len(fmts) > 1:
        import concurrent.futures

        with concurrent.futures.ThreadPoolExecutor(in_flight) as pool:
            futs = [pool.submit(client.prove, isolation.ref_name(ref), f, sem, inp, **options)
                    for f in fmts]
            try:
                for fut in futs:
                    emit(fut.result())
            finally:
                for fut in futs:
                    fut.cancel()
    for fmt in fmts if not dask and not (client is not None and in_flight > 1
                                         and len(fmts) > 1) else []:
        bar = _bar(1, tty)

        def progress(done: int, total: int, bar=bar) -> None:
            if bar is not None:
                bar.total = total
                bar.n = done
                bar.set_description(fmt.name)
                bar.refresh()

        try:
            if client is not None:
                v = client.prove(isolation.ref_name(ref), fmt, sem, inp, **options)
            elif plugin:
                v = _prove_plugin(ref, fmt, sem, inp, progress, export_smt2=export_smt2,
                                  **options)
            else:
                from proofs.prover import prove

                v = prove(alg, fmt, sem, inp, export_smt2=export_smt2, on_progress=progress,
                          **options)
        finally:
            if bar is not None:
                bar.close()
        emit(v)
    if as_json:
        docs = [v.as_dict() for v in verdicts]
        if table:
            for d, rate in zip(docs, rates):
                d["false_hit_rate"] = rate
                d["false_hit_rate_n"] = table_n
        click.echo(json.dumps(docs[0] if len(docs) == 1 and not table else docs, indent=2))
    if plot:
        _plot_table(verdicts, rates, plot)
    if client is not None:
        client.close()
    codes = {v.exit_code for v in verdicts}
    sys.exit(1 if 1 in codes else 3 if 3 in codes else 0)


def _prove_on_cluster(ref, fmts, sem, inp, options, kw, emit, *, tty: bool,
                      export_smt2: str | None) -> None:
    """Every format's proof as a task on the Dask cluster (in parallel; each with the hard
    limit of proofs.campaign.proof_task); verdicts printed in format order as they come."""
    from proofs.campaign import prove_many

    if export_smt2:
        options = {**options, "export_smt2": export_smt2}
    with executor_from(kw) as ex:
        bar = None
        if tty:
            from tqdm import tqdm

            bar = tqdm(total=len(fmts), unit="format", leave=False, file=sys.stderr,
                       desc="prove")

        def got(i, v) -> None:
            if bar is not None:
                bar.update(1)
            emit(v)

        try:
            prove_many(ref, fmts, sem, inp, options, ex, on_verdict=got)
        finally:
            if bar is not None:
                bar.close()


def _prove_plugin(ref, fmt, sem, inp, progress, *, timeout: float, **options):
    """A plug-in's proof in an isolated process; killed KILL_GRACE s past --timeout, which
    is then an unknown verdict (a plug-in that never returns)."""
    import time

    from proofs.prover import Verdict, rounding_model_basis

    t0 = time.monotonic()
    try:
        return run_isolated(isolated.prove_target, ref, fmt, sem, inp, refs=[ref],
                            isolation_timeout=timeout + KILL_GRACE, isolation_grace=1.0,
                            on_progress=progress, timeout=timeout, **options)
    except TimedOut:
        return Verdict("unknown", isolation.ref_name(ref), fmt, sem, inp,
                       time.monotonic() - t0, [],
                       reason=f"the proof did not end within --timeout {timeout:g} s (+ "
                       f"{KILL_GRACE:g} s): the plug-in never returned from a call; its "
                       "process was killed",
                       route=f"none (killed); rounding model: {rounding_model_basis(fmt, sem)}")


def _false_hit_rate(ref, fmt, sem, n: int) -> float | None:
    """The estimator's false-hit rate at fmt on n uniform vectors (seed 0)."""
    from raabb.sweep import run_sweep

    if ref[0] != "builtin":
        res = run_isolated(isolated.sweep_target, [ref], [fmt], "uniform", n, 0, sem,
                           refs=[ref])
    else:
        res = run_sweep([fmt], [isolation.resolve(ref)], "uniform", n, 0, sem)
    return res.rows[0].false_hit_rate


def _plot_table(verdicts, rates, path: str) -> None:
    """Proof time against M, one line per E; false-hit rate on the right axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ax2 = ax.twinx() if any(r is not None for r in rates) else None
    for e in sorted({v.fmt.exp_bits for v in verdicts}):
        pts = [(v.fmt.frac_bits, v.seconds, r, v.verdict) for v, r in zip(verdicts, rates)
               if v.fmt.exp_bits == e]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=f"proof time, E={e}")
        for m, t, _, verdict in pts:
            if verdict != "proved":
                ax.annotate(verdict[:2], (m, t), fontsize=7)
        if ax2 is not None:
            ax2.semilogy([p[0] for p in pts if p[2]], [p[2] for p in pts if p[2]], ls="--",
                         marker=".", label=f"false-hit rate, E={e}")
    ax.set_xlabel("mantissa bits M (wF)")
    ax.set_ylabel("proof time (s)")
    ax.set_title(f"raabb prove: {verdicts[0].algorithm}")
    ax.legend(loc="upper left", fontsize=7)
    if ax2 is not None:
        ax2.set_ylabel("false-hit rate (uniform)")
        ax2.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, dpi=120, format="png")
    plt.close(fig)


def register(main: click.Group) -> None:
    main.add_command(prove_cmd)
