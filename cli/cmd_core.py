"""Core commands: ``raabb algorithms``, ``raabb sweep`` and ``raabb check``.

Thin: parse the options, call :mod:`raabb.sweep`, format the result. Bad input raises a
:class:`~raabb.errors.RaabbError` that :func:`cli.common.handle_errors` prints as one
``Error: ...`` line with exit code 2.

Exit codes: 0 success; 1 ``raabb check`` found false misses; 2 bad input; 130 cancelled.
With ``--rtl-results``, ``raabb check`` exits 1 if the RTL (or the model) falsely misses a
vector, else 5 if the RTL's decisions differ from the model's, else 0.

``raabb vectors`` writes testbench files for an RTL simulation (:mod:`raabb.rtl`,
docs/rtl-vectors.md); ``raabb check DIR --rtl-results FILE`` scores the simulation.

JSON: ``raabb sweep --json`` prints the ``raabb.sweep/1`` object of
:meth:`raabb.sweep.SweepResult.as_dict` (fields in the :mod:`raabb.sweep` docstring).
``raabb check --json`` prints ``raabb.check/1``: ``schema``, ``file``, ``format``
(exp_bits, frac_bits, subnormals), ``algorithm``, ``semantics``, every field of a sweep
row, and ``false_miss_rows``: one object per false miss with its ``row`` (0-based, file
order) and the vector's fields as ``float.hex()`` strings.
"""

from __future__ import annotations

import contextlib
import csv
import json
import pathlib
import re
import sys
from typing import Any

import click
import numpy as np

from raabb import algorithms, isolation
from raabb import rtl as rtl_mod
from raabb import sweep as sweep_mod
from raabb import vectors as vectors_mod
from raabb.errors import Cancelled, InvalidParameter, InvalidVectors
from raabb.formats import E_RANGE, M_RANGE, SUBNORMALS, Format
from raabb.outputs import atomic_write, check_output_dir, check_output_file

from cli import isolated
from cli.common import (algorithm_refs, client_from, cluster_options, datapath_from,
                        datapath_options, executor_from, exp_list, formats_from, handle_errors,
                        mant_list, run_isolated, semantics_options,
                        server_option)


@click.command("algorithms")
@server_option
@handle_errors
def algorithms_cmd(server: str | None, **kw: Any) -> None:
    """List the built-in algorithms (or a server's, with --server)."""
    if server:
        with client_from(server, kw) as c:
            items = c.list_algorithms()
    else:
        items = {name: alg.summary for name, alg in algorithms.BUILTINS.items()}
    for name, summary in items.items():
        click.echo(f"{name:22s} {summary}")


# --- parsing helpers ---------------------------------------------------------------------------
def int_arg(text: str, parameter: str, lo: int, hi: int, allowed: str | None = None) -> int:
    """An integer option: ``1000000``, ``1_000_000`` or ``1e6``, within lo..hi."""
    t = str(text).strip().replace("_", "")
    value: int | None = None
    if re.fullmatch(r"[+-]?\d+", t):
        value = int(t)
    elif re.fullmatch(r"\d+(\.\d+)?[eE]\d+", t):
        mant, _, ex = t.lower().partition("e")
        whole, _, frac = mant.partition(".")
        if len(frac) <= int(ex):
            value = int(whole + frac) * 10 ** (int(ex) - len(frac))
    if value is None or not lo <= value <= hi:
        raise InvalidParameter(parameter, allowed or f"an integer in {lo}..{hi}", text)
    return value


def subnormals_arg(text: str) -> str:
    if text not in SUBNORMALS:
        raise InvalidParameter("--subnormals", "one of " + ", ".join(SUBNORMALS), text)
    return text


def _fmt_rate(r: dict) -> str:
    if r["false_hit_rate"] is None:
        return "n/a (no true miss)"
    return (f"{r['false_hit_rate']:.3e} [{r['false_hit_rate_lo']:.2e}, "
            f"{r['false_hit_rate_hi']:.2e}]")


def _table(rows: list[dict]) -> str:
    """The text table of sweep/check rows."""
    head = ["algorithm", "format", "n", "true hits", "true misses", "false hits",
            "false-hit rate [95% CI]", "false misses", "tests/s", "cvt/add/mul", "LUTs",
            "period ns", "ECP5 LUTs"]
    body = []
    for r in rows:
        fmt = Format(r["exp_bits"], r["frac_bits"], r["subnormals"]).name
        tps = r["tests_per_second"]
        body.append([r["algorithm"], fmt, str(r["n"]), str(r["true_hits"]), str(r["true_misses"]),
                     str(r["false_hits"]), _fmt_rate(r), str(r["false_misses"]),
                     f"{tps:.3g}" if tps else "-",
                     f"{r['ops_convert']}/{r['ops_add_sub']}/{r['ops_mul']}",
                     "-" if r["slice_luts"] is None else str(r["slice_luts"]),
                     "-" if r["min_period_ns"] is None else f"{r['min_period_ns']:.3f}",
                     "-" if r.get("ecp5_luts") is None else str(r["ecp5_luts"])])
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    right = {2, 3, 4, 5, 7, 8, 10, 11, 12}

    def line(cells: list[str]) -> str:
        return "  ".join(c.rjust(w) if i in right else c.ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(b) for b in body])


def _csv_row(r: dict) -> dict:
    out = dict(r)
    out["false_miss_kinds"] = ";".join(f"{k}={v}" for k, v in r["false_miss_kinds"].items())
    return {k: ("" if v is None else v) for k, v in out.items()}


def _write_csv(rows: list[dict]) -> None:
    w = csv.DictWriter(sys.stdout, fieldnames=list(sweep_mod.CSV_FIELDS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(_csv_row(r))


def _vector_hex(v: vectors_mod.Vectors, i: int) -> str:
    h = v.row_hex(i)
    return (" ".join(h["origin"] + h["inv_dir"] + h["box_min"] + h["box_max"])
            + " " + " ".join("1" if p else "0" for p in h["parallel"]))


def plot_sweep(rows: list[dict], path: str) -> None:
    """False-hit rate vs mantissa bits and vs LUTs (the paper's Fig. 8), one line per
    (algorithm, E, subnormals); a zero rate is drawn at its 95 % upper bound (open marker)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["algorithm"], r["exp_bits"], r["subnormals"]), []).append(r)
    fig, (ax_m, ax_l) = plt.subplots(1, 2, figsize=(12, 4.5))
    any_luts = False
    for (alg, e, sub), rs in groups.items():
        rs = [r for r in rs if r["false_hit_rate"] is not None]
        label = f"{alg} E={e}" + (" ftz" if sub == "ftz" else "")
        pos = [r for r in rs if r["false_hits"] > 0]
        zero = [r for r in rs if r["false_hits"] == 0]
        (line,) = ax_m.plot([r["frac_bits"] for r in pos], [r["false_hit_rate"] for r in pos],
                            "o-", label=label, markersize=4)
        if zero:
            ax_m.plot([r["frac_bits"] for r in zero], [r["false_hit_rate_hi"] for r in zero], "v",
                      mfc="none", color=line.get_color(), markersize=5)
        lut = [r for r in pos if r["slice_luts"] is not None]
        if lut:
            any_luts = True
            ax_l.plot([r["slice_luts"] for r in lut], [r["false_hit_rate"] for r in lut], "o-",
                      color=line.get_color(), label=label, markersize=4)
            for r in lut:
                ax_l.annotate(str(r["frac_bits"]), (r["slice_luts"], r["false_hit_rate"]),
                              textcoords="offset points", xytext=(3, 3), fontsize=7)
    for ax in (ax_m, ax_l):
        ax.set_yscale("log")
        ax.set_ylabel("false-hit rate (false hits / true misses)")
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_xlabel("mantissa bits M (wF)")
    ax_m.set_title("false-hit rate vs precision (open: 95% upper bound of a zero)")
    ax_l.set_xlabel("slice LUTs (authors' RTL, E = 11)")
    ax_l.set_title("false-hit rate vs area" + ("" if any_luts else ": no RTL data for these rows"))
    ax_m.legend(fontsize=8)
    if any_luts:
        ax_l.legend(fontsize=8)
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, dpi=120, format="png")
    plt.close(fig)


# --- raabb sweep ---------------------------------------------------------------------------------
@click.command("sweep")
@click.option("--mant", default="1..23", show_default=True,
              help=f"Fraction bits M (FloPoCo's wF), {M_RANGE[0]}..{M_RANGE[1]}: 10, 1..23, "
                   "4,10,23.")
@click.option("--exp", "exp_", default="11", show_default=True,
              help=f"Exponent bits E, {E_RANGE[0]}..{E_RANGE[1]}: 11 or 5,8,11.")
@click.option("--algorithm", default="interval", show_default=True,
              help="Comma-separated algorithms (see `raabb algorithms`) or "
                   "path/to/file.py:function.")
@click.option("--workload", default="uniform", show_default=True,
              help="One of " + ", ".join(vectors_mod.WORKLOADS) + ".")
@click.option("--n", "n_text", default="1000000", show_default=True,
              help=f"Vectors per format, 1..{sweep_mod.N_MAX_TEXT} (1e6 and 1_000_000 work).")
@click.option("--seed", "seed_text", default="0", show_default=True,
              help="Workload seed, 0..2^64-1.")
@click.option("--subnormals", default="ieee", show_default=True,
              help="ieee (gradual underflow), ftz (flush to zero) or flopoco (FloPoCo's format: "
                   "no subnormals, one more binade at each end).")
@semantics_options
@datapath_options
@click.option("--jobs", "jobs_text", default="1", show_default=True,
              help="Worker processes, 1..1024 (the numbers do not depend on it).")
@click.option("--json", "as_json", is_flag=True, help="Print the raabb.sweep/1 JSON object.")
@click.option("--csv", "as_csv", is_flag=True, help="Print the rows as CSV.")
@click.option("--plot", type=str, default=None, help="Draw false-hit rate vs M and vs LUTs (PNG).")
@click.option("--save-false-misses", type=str, default=None,
              help="Write the false-miss vectors (first 1000 per row) to an .npz for replay "
                   "with `raabb check`.")
@click.option("--no-skip", is_flag=True,
              help="Emulate every vector at every width (no bound-based skipping; same numbers).")
@click.option("--chunk", "chunk_text", default=None, hidden=True)
@cluster_options
@server_option
@handle_errors
def sweep_cmd(mant: str, exp_: str, algorithm: str, workload: str, n_text: str, seed_text: str,
              subnormals: str, jobs_text: str, as_json: bool, as_csv: bool, plot: str | None,
              save_false_misses: str | None, no_skip: bool, chunk_text: str | None,
              server: str | None, **kw: Any) -> None:
    """False hits and false misses per format and algorithm over a seeded workload.

    The exact reference (rationals on the binary64 inputs) decides each vector once;
    each format's test is emulated bit-exactly. The false-hit rate is false hits / true
    misses, as in the paper, with a 95 % Wilson interval. --json prints a stable
    object, schema "raabb.sweep/1" (fields: raabb/sweep.py, docs/json.md).

    Ctrl-C or SIGTERM stops the sweep and prints (and writes, with --plot and
    --save-false-misses) the rows over the vectors finished so far, marked PARTIAL
    ("partial": true, "n_done" in the JSON); the exit code is then 130 or 143.

    \b
    Examples:
      raabb sweep --mant 1..23 --exp 8 --algorithm naive,interval,robust --n 1e6
      raabb sweep --mant 7 --exp 8 --algorithm mine.py:my_axis --workload hard --json
      raabb sweep --mant 4,10 --save-false-misses fm.npz --plot rates.png
      raabb sweep --mant 1..23 --n 1e9 --cluster local      # a Dask LocalCluster
      raabb sweep --mant 1..23 --n 1e9 --scheduler tcp://head:8786

    --cluster local[:N] runs the chunks on a Dask LocalCluster of N processes started
    here, --scheduler on an existing cluster (plug-ins travel as source text and run
    isolated on the workers); the numbers are the same as in one process.

    \b
    Exit codes:
      0 done (false misses are reported, not an exit code: use raabb check)
      2 bad input (one Error: line naming the parameter)
      6 --server could not answer
      70 internal error (a bug: one line says where the details are)
      130 interrupted, 143 terminated (SIGTERM): the partial rows are printed
    """
    sem, subnormals = datapath_from(kw, subnormals)
    fmts = formats_from(mant_list(mant), exp_list(exp_), subnormals_arg(subnormals))
    for f in fmts:
        sem.check_format(f)
    vectors_mod.get_workload(workload)
    n = int_arg(n_text, "--n", 1, sweep_mod.N_MAX, f"an integer in 1..{sweep_mod.N_MAX_TEXT}")
    seed = int_arg(seed_text, "--seed", 0, vectors_mod.SEED_MAX, "an integer in 0..2^64-1")
    jobs = int_arg(jobs_text, "--jobs", 1, 1024)
    chunk = None if chunk_text is None else int_arg(chunk_text, "--chunk", 1, 2**24)
    if as_json and as_csv:
        raise InvalidParameter("--json/--csv", "at most one of them", "both")
    # every output path is checked before the work starts
    if plot is not None:
        check_output_file(plot, "--plot", (".png",))
    if save_false_misses is not None:
        check_output_file(save_false_misses, "--save-false-misses", (".npz",))
    dask = kw.get("cluster") is not None or kw.get("scheduler") is not None
    if server and dask:
        raise InvalidParameter("--server", "not with --cluster/--scheduler (start the server "
                               "with raabb serve --scheduler instead)", server)
    refs = algorithm_refs(algorithm, remote=bool(server))
    if len({isolation.ref_name(r) for r in refs}) != len(refs):
        raise InvalidParameter("--algorithm", "distinct algorithms",
                               [isolation.ref_name(r) for r in refs])

    with contextlib.ExitStack() as stack:
        # a cluster is started (and its dashboard printed) before the progress bar
        ex = stack.enter_context(executor_from(kw)) if dask else None
        res, stopped = _sweep_run(fmts, refs, workload, n, seed, sem, server=server, kw=kw,
                                  executor=ex, options=dict(jobs=jobs, chunk=chunk,
                                                            skip=not no_skip))
    _sweep_output(res, sem, fmts, workload, n, seed, as_json=as_json, as_csv=as_csv,
                  plot=plot, save_false_misses=save_false_misses)
    if stopped is not None:
        raise stopped


def _sweep_run(fmts: list[Format], refs: list[tuple], workload: str, n: int, seed: int,
               sem: Any, *, server: str | None, kw: dict, executor: Any, options: dict
               ) -> tuple[sweep_mod.SweepResult, BaseException | None]:
    """The sweep where the options say, with a progress bar on a terminal: (result, the
    interrupt to re-raise once the partial result is printed)."""
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=n, unit="vec", unit_scale=True, file=sys.stderr, leave=False,
                   desc=f"sweep {len(fmts)} formats x {len(refs)} algorithms")

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.update(done - bar.n)

    stopped: BaseException | None = None
    try:
        if server:
            with client_from(server, kw) as c:
                res = c.sweep(fmts, [isolation.ref_name(r) for r in refs], workload, n, seed,
                              sem, on_progress=progress, **options)
        elif executor is not None:
            # plug-ins are loaded on the workers only (isolated there), never here
            options.pop("jobs")
            res = sweep_mod.run_sweep(fmts, refs, workload, n, seed, sem, executor=executor,
                                      on_progress=progress, **options)
        elif isolation.has_plugin(refs):
            res = run_isolated(isolated.sweep_target, refs, fmts, workload, n, seed, sem,
                               refs=refs, on_progress=progress, **options)
        else:
            res = sweep_mod.run_sweep(fmts, [isolation.resolve(r) for r in refs], workload, n,
                                      seed, sem, on_progress=progress, **options)
    except (KeyboardInterrupt, Cancelled) as e:
        res = getattr(e, "partial", None)
        if res is None:
            raise
        stopped = e
    finally:
        if bar is not None:
            bar.close()
    return res, stopped


def _sweep_output(res: sweep_mod.SweepResult, sem: Any, fmts: list[Format], workload: str,
                  n: int, seed: int, *, as_json: bool, as_csv: bool, plot: str | None,
                  save_false_misses: str | None) -> None:
    """Print (and write) a sweep's result; a partial one is marked as such."""
    doc = res.as_dict()
    part = (f"PARTIAL: stopped after {doc['n_done']} of {n} vectors; every row counts "
            "those only") if res.partial else ""
    if part:
        click.echo(part, err=True)
    if save_false_misses:
        k = res.save_false_misses(save_false_misses)
        click.echo(f"saved {k} false-miss vectors to {save_false_misses}"
                   + (" (partial)" if part else ""), err=True)
    if plot:
        plot_sweep(doc["rows"], plot)
        click.echo(f"plot written to {plot}" + (" (partial)" if part else ""), err=True)
    if as_json:
        click.echo(json.dumps(doc, indent=2))
        return
    if as_csv:
        _write_csv(doc["rows"])
        return
    if part:
        click.echo(part)
    click.echo(f"workload {workload}, n = {n}, seed {seed}; " + "; ".join(sem.describe(fmts[0]))
               + ("" if res.skip else "; no skipping"))
    click.echo(_table(doc["rows"]))
    fm = [(r["algorithm"], Format(r["exp_bits"], r["frac_bits"], r["subnormals"]).name,
           r["false_misses"], r["false_miss_kinds"]) for r in doc["rows"] if r["false_misses"]]
    if fm:
        click.echo(f"\nfalse misses in {len(fm)} rows:")
        for alg, fmt, k, kinds in fm:
            ks = (" (" + ", ".join(f"{a}: {b}" for a, b in kinds.items()) + ")") if kinds else ""
            click.echo(f"  {alg} {fmt}: {k}{ks}")
        if not save_false_misses:
            click.echo("  keep the vectors with --save-false-misses FILE.npz; replay them "
                       "with raabb check")
    click.echo(f"\n{res.elapsed:.1f} s")


# --- raabb check ---------------------------------------------------------------------------------
#: false misses printed by the text output (JSON and --results have them all)
PRINT_CAP = 50


@click.command("check")
@click.argument("vectors", type=str)
@click.option("--mant", required=True, help=f"Fraction bits M, {M_RANGE[0]}..{M_RANGE[1]}.")
@click.option("--exp", "exp_", default="11", show_default=True,
              help=f"Exponent bits E, {E_RANGE[0]}..{E_RANGE[1]}.")
@click.option("--algorithm", default="interval", show_default=True,
              help="An algorithm (see `raabb algorithms`) or path/to/file.py:function.")
@click.option("--subnormals", default="ieee", show_default=True, help="ieee, ftz or flopoco.")
@semantics_options
@datapath_options
@click.option("--json", "as_json", is_flag=True, help="Print a raabb.check/1 JSON object.")
@click.option("--results", type=str, default=None,
              help="Write arrays exact and hit (bool, one per vector, file order) to an .npz.")
@click.option("--rtl-results", type=str, default=None,
              help="An RTL simulation's decisions to score: one 0/1 a line in vector order "
                   "(# and // comments), or a `raabb vectors` directory holding hit_miss.txt. "
                   "Exit 1 on a false miss, 5 on a mismatch with the model.")
@click.option("--explain", "explain_text", default="0", show_default=True,
              help="With --rtl-results: print the model's intermediates (every conversion, "
                   "subtraction and product) for the first K reported rows.")
@click.option("--allow-empty", is_flag=True,
              help="Accept a file or set with no vectors (else exit 2: an empty set checks "
                   "nothing).")
@server_option
@handle_errors
def check_cmd(vectors: str, mant: str, exp_: str, algorithm: str, subnormals: str,
              as_json: bool, results: str | None, rtl_results: str | None, explain_text: str,
              allow_empty: bool, server: str | None, **kw: Any) -> None:
    """Run one format's test on a vector file and count its false misses.

    VECTORS is an .npz or a hex text file (formats: docs/vector-files.md), or a
    directory written by `raabb vectors` (or its manifest.json): its files are checked
    against the manifest's hashes, the port words decoded (streamed: memory does not
    grow with the set) and decided, and the options must match the manifest. Prints
    the counts of a sweep row and every false miss (row index and the vector in hex).
    With --rtl-results the simulation's decisions are compared with the model's: counts by
    category and by workload kind, a pipeline hint (parallel flags near the mismatches),
    and the first RTL false misses and mismatches with their port words and vector;
    --explain K adds the model's intermediates for the first K of them.

    \b
    Examples:
      raabb check fm.npz --mant 4 --exp 11 --algorithm interval
      raabb check build/vectors --mant 7 --exp 8 --subnormals ftz --algorithm robust \\
          --rtl-results build/vectors/hit_miss.txt

    \b
    Exit codes:
      0 no false miss (and with --rtl-results: the RTL agrees everywhere)
      1 a false miss (of the model, or of the RTL)
      5 with --rtl-results: the RTL differs from the model, never falsely missing
      2 bad input (one Error: line naming the parameter; an empty set without
        --allow-empty)
      6 --server could not answer
      70 internal error (a bug: one line says where the details are)
      130 interrupted, 143 terminated (SIGTERM)
    """
    sem, subnormals = datapath_from(kw, subnormals)
    fmt = Format(int_arg(exp_, "--exp", *E_RANGE), int_arg(mant, "--mant", *M_RANGE),
                 subnormals_arg(subnormals))
    sem.check_format(fmt)
    explain = int_arg(explain_text, "--explain", 0, 1000)
    if explain and rtl_results is None:
        raise InvalidParameter("--explain", "used with --rtl-results", explain)
    if results is not None:
        check_output_file(results, "--results", (".npz",))
    refs = algorithm_refs(algorithm, remote=bool(server), single=True)
    ref = refs[0]
    manifest = None
    if rtl_mod.manifest_path(vectors) is not None:
        source: tuple = ("set", vectors)
        manifest = rtl_mod.read_manifest(vectors)
        _match_manifest(manifest, vectors, fmt, isolation.ref_name(ref), sem)
    else:
        source = ("file", vectors)
    _, batches = isolated.open_vectors(source)       # checks the file(s) now
    rtl = rtl_path = None
    if rtl_results is not None:
        rtl_path = _rtl_results_path(rtl_results, manifest)
        rtl = rtl_mod.read_rtl_results(rtl_path, _decisions_expected(rtl_path, manifest))
    if server:  # the file is read and validated here; the server decides
        with client_from(server, kw) as c:
            res = c.check(isolation.ref_name(ref), fmt, batches, sem, allow_empty=allow_empty)
    elif isolation.has_plugin(refs):
        res = run_isolated(isolated.check_target, ref, fmt, source, sem, refs=refs, rtl=rtl)
    else:
        res = sweep_mod.check_stream(isolation.resolve(ref), fmt, batches, sem, rtl=rtl)
    vec = res.picked
    if len(vec) == 0 and not allow_empty:
        raise InvalidVectors("holds no vectors: an empty set checks nothing (pass "
                             "--allow-empty to accept it)", source=vectors)
    if results:
        with atomic_write(results) as fh:
            np.savez(fh, exact=res.exact, hit=res.hit)
    fm = res.false_miss_rows
    row = res.row.as_dict()
    alg_name = res.row.algorithm
    score = None
    if rtl_results is not None:
        if len(rtl) != len(vec):        # the precise message, naming the line
            rtl_mod.read_rtl_results(rtl_path, len(vec))
        score = _rtl_score(vectors, manifest, rtl, res, explain)
    words = (lambda r: _port_words(manifest, r.vector)) if manifest is not None else None
    explain_alg = isolation.resolve(ref) if explain and not isolation.has_plugin(refs) else None
    if as_json:
        doc = {"schema": "raabb.check/1", "file": vectors, "format": fmt.as_dict(),
               "algorithm": alg_name, "semantics": sem.as_dict(), **row,
               "false_miss_rows": [{"row": int(i), **vec.row_hex(int(i))} for i in fm]}
        if score is not None:
            rtl_doc = {"file": str(rtl_path), **score.as_dict(), "rows": []}
            for r in score.reported():
                d = r.as_dict()
                if words is not None:
                    d["words"] = words(r)
                rtl_doc["rows"].append(d)
            rtl_doc["explained"] = [{"row": r.row, "lines": _explain(explain_alg, fmt, sem, r)}
                                    for r in score.reported()[:explain]]
            doc["rtl"] = rtl_doc
        click.echo(json.dumps(doc, indent=2))
    else:
        click.echo(f"{vectors}: {len(vec)} vectors, {alg_name} at {fmt.describe()}; "
                   + "; ".join(sem.describe(fmt)))
        click.echo(_table([row]))
        if len(fm):
            click.echo(f"\n{len(fm)} false misses (row: origin inv_dir box_min box_max parallel):")
            for i in fm[:PRINT_CAP]:
                click.echo(f"  {i}: {_vector_hex(vec, int(i))}")
            if len(fm) > PRINT_CAP:
                click.echo(f"  ... and {len(fm) - PRINT_CAP} more (all in --json and --results)")
        else:
            click.echo("\nno false misses")
        if results:
            click.echo(f"decisions written to {results}")
        if score is not None:
            _print_rtl(score, str(rtl_path), words)
            if explain:
                rows = score.reported()
                click.echo(f"\nEXPLAINED: the model's intermediates for the first "
                           f"{min(explain, len(rows))} reported rows (op[direction] operands "
                           "-> result)")
                for r in rows[:explain]:
                    for line in _explain(explain_alg, fmt, sem, r):
                        click.echo(line)
            verdict = {0: "PASS: the RTL agrees with the model on every vector",
                       rtl_mod.EXIT_FALSE_MISS: "FAIL: false misses (exit 1)",
                       rtl_mod.EXIT_MISMATCH: "FAIL: the RTL differs from the model (exit 5)"}
            click.echo("RTL " + verdict[score.exit_code])
    if score is not None:
        sys.exit(score.exit_code)
    if len(fm):
        sys.exit(1)


# --- raabb check --rtl-results -------------------------------------------------------------------
def _match_manifest(doc: dict, where: str, fmt: Format, alg: str, sem: Any) -> None:
    """The options of `raabb check` must be those the vector set was written for."""
    m_fmt = rtl_mod.manifest_format(doc)
    m_sem = rtl_mod.manifest_semantics(doc)
    given = {"--mant": (fmt.frac_bits, m_fmt.frac_bits), "--exp": (fmt.exp_bits, m_fmt.exp_bits),
             "--subnormals": (fmt.subnormals, m_fmt.subnormals),
             "--algorithm": (alg, doc["algorithm"])}
    for name in sem.CHOICES:
        given["--" + name.replace("_", "-")] = (getattr(sem, name), getattr(m_sem, name))
    for opt, (have, want) in given.items():
        if have != want:
            raise InvalidParameter(opt, f"{want!r}, as the manifest of {where} says", have,
                                   hint="the expected decisions were written for it")


def _decisions_expected(path: str, manifest: dict | None) -> int | None:
    """How many RTL decisions to expect: the manifest's vector count, or (for a plain
    vector file, whose length is known only once read) None: as many as the file holds."""
    if manifest is not None:
        return int(manifest["counts"]["n"])
    return None


def _rtl_results_path(path: str, manifest: dict | None) -> str:
    import pathlib

    p = pathlib.Path(path)
    if p.is_dir():
        name = (manifest or {}).get("files", {}).get("rtl_results", rtl_mod.FILES["rtl_results"])
        return str(p / name)
    return path


#: rows of each category the RTL score keeps (the text prints PRINT_CAP of them)
RTL_KEEP = 1000


def _rtl_context(vectors: str, manifest: dict | None):
    """(start, parallel flags, stream index, workload kind) batches of the set's rows,
    for the RTL score: from parallel.hex and expected.txt (a set), or the file's vectors."""
    if manifest is None:
        start = 0
        for v in vectors_mod.iter_load(vectors):
            n = len(v)
            yield start, v.parallel, np.arange(start, start + n), np.full(n, "-", dtype=object)
            start += n
        return
    base = rtl_mod.manifest_path(vectors).parent
    n = int(manifest["counts"]["n"])
    exp = rtl_mod.iter_expected(base / manifest["files"]["expected"], n,
                                str(manifest.get("workload", "")))
    flags = rtl_mod.iter_flags(base / manifest["files"]["parallel"], n)
    start = 0
    for (_, _, index, kinds), par in zip(exp, flags):
        yield start, par, index, kinds
        start += len(index)


def _rtl_score(vectors: str, manifest: dict | None, rtl: np.ndarray, res: Any,
               explain: int) -> Any:
    """The RTL's decisions scored by category and kind (raabb.rtl_results), in batches."""
    from raabb.rtl_results import RtlScore

    score = RtlScore(keep=max(RTL_KEEP, explain))
    for start, par, index, kinds in _rtl_context(vectors, manifest):
        m = len(index)
        score.add(start, par, index, kinds, rtl[start:start + m], res.hit[start:start + m],
                  res.exact[start:start + m], lambda i: res.picked[i])
    return score.finish()


def _explain(alg: Any, fmt: Format, sem: Any, row: Any) -> list[str]:
    from raabb.rtl_results import explain

    if alg is None:
        return [f"row {row.row}: (a plug-in's intermediates are not traced; run it locally)"]
    return explain(alg, fmt, sem, row)


def _port_words(manifest: dict, v: vectors_mod.Vectors) -> dict[str, str]:
    """The port words of a one-row Vectors, as the set's files hold them."""
    enc = manifest["encoding"]
    if manifest["ports"].get("mode") == "split":
        w = rtl_mod.split_words(v, rtl_mod.manifest_format(manifest),
                                rtl_mod.manifest_semantics(manifest), enc)
        return dict(zip(rtl_mod.SPLIT_PORTS, w))
    pfmt = rtl_mod.manifest_format(manifest, "ports")
    return dict(zip(rtl_mod.PORTS, rtl_mod.encode(rtl_mod.port_values(v).reshape(-1), pfmt, enc)))


def _print_rtl(score: Any, path: str, words: Any) -> None:
    from raabb.rtl_results import CATEGORIES, DESCRIPTION

    c = score.counts
    click.echo(f"\nRTL results {path}: {score.n} decisions, {score.agree} agree with the model; "
               f"RTL hits {score.rtl_hits}, RTL false hits {score.rtl_false_hits}")
    click.echo("  by category: " + "; ".join(f"{DESCRIPTION[k]}: {c[k]}" for k in CATEGORIES))
    table = score.kind_table()
    if any(t["mismatches"] or t["false-miss-model-too"] for t in table.values()):
        head = ["kind", "rows", "mismatches", "false-miss", "shared-miss", "extra-false-hit",
                "missed-false-hit", "hit-model-misses"]
        body = [[k, str(t["n"]), str(t["mismatches"]), str(t["false-miss"]),
                 str(t["false-miss-model-too"]), str(t["extra-false-hit"]),
                 str(t["missed-false-hit"]), str(t["hit-model-misses"])]
                for k, t in table.items()]
        w = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
        click.echo("  by workload kind:")
        for cells in [head] + body:
            click.echo("    " + "  ".join(x.ljust(w[0]) if i == 0 else x.rjust(w[i])
                                          for i, x in enumerate(cells)).rstrip())
    h = score.hint_dict()
    if score.mismatches and h["flagged_rows"]:
        click.echo(f"  pipeline hint: of {score.mismatches} mismatching rows i, row i+k has a "
                   f"parallel flag for k = " + ", ".join(f"{k}: {v}" for k, v in
                                                         h["by_offset"].items())
                   + f" (rows with a flag: {100 * h['base_rate']:.1f} %: a k far above "
                   f"{h['base_rate'] * score.mismatches:.0f} points at the flag path)")
    rows = score.reported()
    fm = [r for r in rows if r.category.startswith("false-miss")]
    other = [r for r in rows if not r.category.startswith("false-miss")]

    def show(rs: list, total: int) -> None:
        for r in rs[:PRINT_CAP]:
            click.echo(f"  {r.row}: rtl {int(r.rtl)}, model {int(r.model)}, exact {int(r.exact)}: "
                       f"{DESCRIPTION[r.category]} [{r.workload_kind}]")
            if words is not None:
                click.echo("      words  " + " ".join(f"{k}={x}" for k, x in words(r).items())
                           + " parallel=" + "".join("1" if p else "0" for p in r.vector.parallel[0]))
            click.echo(f"      vector {_vector_hex(r.vector, 0)}")
        if total > min(len(rs), PRINT_CAP):
            click.echo(f"  ... and {total - min(len(rs), PRINT_CAP)} more "
                       f"({min(len(rs), RTL_KEEP)} in --json)")

    if score.rtl_false_misses:
        click.echo(f"RTL FALSE MISSES: {score.rtl_false_misses} (the RTL misses a box the ray "
                   "hits; vector: origin inv_dir box_min box_max parallel)")
        show(fm, score.rtl_false_misses)
    n_other = score.mismatches - c["false-miss"]
    if n_other:
        click.echo(f"RTL MISMATCHES with the model, other than false misses: {n_other}")
        show(other, n_other)


# --- raabb vectors --------------------------------------------------------------------------------
@click.command("vectors")
@click.option("--mant", required=True, help=f"Fraction bits M (wF), {M_RANGE[0]}..{M_RANGE[1]}.")
@click.option("--exp", "exp_", default="11", show_default=True,
              help=f"Exponent bits E (wE), {E_RANGE[0]}..{E_RANGE[1]}.")
@click.option("--algorithm", default="interval", show_default=True,
              help="The algorithm whose decisions are expected (see `raabb algorithms`).")
@click.option("--workload", default="hard", show_default=True,
              help="One of " + ", ".join(vectors_mod.WORKLOADS) + ".")
@click.option("--n", "n_text", default="1000", show_default=True,
              help=f"Vectors, 1..{rtl_mod.N_MAX:_}.")
@click.option("--seed", "seed_text", default="0", show_default=True,
              help="Workload seed, 0..2^64-1.")
@click.option("--encoding", type=click.Choice(rtl_mod.ENCODINGS), default="flopoco",
              show_default=True, help="FloPoCo words or IEEE 754 interchange bit patterns.")
@click.option("--ports", type=click.Choice(rtl_mod.PORT_MODES), default="wide",
              show_default=True,
              help="wide: the ports carry the binary64 inputs (the RTL's phase 1 rounds them); "
                   "narrow: each input rounded once to the format (--port-rounding); split: "
                   "the converter's UP and LOW words of every input (18 ports, the authors' "
                   "wF = 52 design, which has no phase 1).")
@click.option("--port-rounding", type=click.Choice(rtl_mod.PORT_ROUNDINGS), default=None,
              help="With --ports narrow: how each binary64 input becomes a format word "
                   "[default: rne]; rtz is the authors' testbench (top bits of the word).")
@click.option("--tiny", type=click.Choice(rtl_mod.TINY_POLICIES), default="flush",
              show_default=True,
              help="FloPoCo words have no subnormals: flush a port value below the least "
                   "normal to a zero of its sign, as FloPoCo's input converter does (the "
                   "decisions are then for the flushed vector; the count is printed), or "
                   "refuse it (error, naming the row).")
@click.option("--subnormals", default="ieee", show_default=True,
              help="ieee, ftz or flopoco (FloPoCo's format; see --datapath flopoco).")
@semantics_options
@datapath_options
@click.option("--phase1", is_flag=True,
              help="Also write phase1_low.hex / phase1_up.hex: every input rounded down / up "
                   "to the format (what the RTL's phase-1 adders must produce).")
@click.option("--out", required=True, type=str, help="Directory for the files (created).")
@click.option("--json", "as_json", is_flag=True, help="Print the manifest (raabb.rtl-vectors/1).")
@handle_errors
def vectors_cmd(mant: str, exp_: str, algorithm: str, workload: str, n_text: str,
                seed_text: str, encoding: str, ports: str, port_rounding: str | None, tiny: str,
                subnormals: str, phase1: bool, out: str, as_json: bool, **kw: Any) -> None:
    """Write testbench files for an RTL simulation and the expected decisions.

    Files in --out: inputs.hex (12 words a vector, one a line: x0 y0 z0 x1 y1 z1 x2 y2 z2
    idx idy idz = origin, box min, box max, inverse direction), parallel.hex (3 flags a
    vector), expected.txt (model and exact decision a line), vectors.txt and
    manifest.json (with the SHA-256 of every file, which raabb check verifies). The set
    is written beside --out and swapped in whole: a failed or interrupted run leaves the
    old set untouched. Layout and choices: docs/rtl-vectors.md, docs/vector-files.md.
    Score a simulation with `raabb check DIR --rtl-results hit_miss.txt` and the same
    format options.

    \b
    Exit codes:
      0 written
      2 bad input (one Error: line naming the parameter)
      70 internal error (a bug: one line says where the details are)
      130 interrupted, 143 terminated (SIGTERM): the old set is left as it was
    """
    sem, subnormals = datapath_from(kw, subnormals)
    fmt = Format(int_arg(exp_, "--exp", *E_RANGE), int_arg(mant, "--mant", *M_RANGE),
                 subnormals_arg(subnormals))
    sem.check_format(fmt)
    vectors_mod.get_workload(workload)
    n = int_arg(n_text, "--n", 1, rtl_mod.N_MAX)
    seed = int_arg(seed_text, "--seed", 0, vectors_mod.SEED_MAX, "an integer in 0..2^64-1")
    # every conflict and the output directory are checked before any work or any write
    if ports != "narrow" and port_rounding is not None:
        raise InvalidParameter("--port-rounding", "given only with --ports narrow (wide "
                               "ports carry the binary64 inputs unrounded, split ports the "
                               "converter's outputs)", port_rounding)
    if phase1 and ports == "split":
        raise InvalidParameter("--phase1", "used with --ports wide or narrow (split ports "
                               "carry the phase-1 words themselves)", True)
    check_output_dir(out, "--out")
    if pathlib.Path(out).is_dir() and any(pathlib.Path(out).iterdir()):
        why = rtl_mod._why_not_replace(pathlib.Path(out))
        if why:
            raise InvalidParameter("--out", "a new directory, or one raabb wrote before (it "
                                   "is replaced whole)", out, hint=why)
    refs = algorithm_refs(algorithm, single=True)
    options = dict(encoding=encoding, ports=ports, port_rounding=port_rounding, tiny=tiny)
    if isolation.has_plugin(refs):
        vs = run_isolated(isolated.vector_set_target, refs[0], fmt, workload, n, seed, sem,
                          refs=refs, **options)
    else:
        vs = rtl_mod.build_vector_set(isolation.resolve(refs[0]), fmt, workload, n, seed, sem,
                                      **options)
    doc = rtl_mod.write_vector_set(vs, out, phase1=phase1)
    for note in doc["notes"]:
        click.echo(f"note: {note}", err=True)
    if as_json:
        click.echo(json.dumps(doc, indent=2))
        return
    c, p = doc["counts"], doc["ports"]
    click.echo(f"{out}: {c['n']} vectors of {workload} (seed {seed}) for {vs.algorithm} at "
               f"{fmt.describe()}; " + "; ".join(sem.describe(fmt)))
    click.echo(f"  ports {p['mode']}: {encoding} words of {p['format']['name']}, "
               f"{p['hex_digits']} hex digits ({p['layout']})"
               + (f", rounded {p['rounding']} from binary64" if p["rounding"] else ""))
    written = [f for k, f in doc["files"].items() if k != "rtl_results"]
    click.echo("  files: " + ", ".join(written) + ", manifest.json; the testbench writes "
               f"its decisions to {doc['files']['rtl_results']}")
    click.echo(f"  model: {c['model_hits']} hits; exact: {c['exact_hits']} hits; "
               f"{c['false_hits']} false hits, {c['false_misses']} false misses")
    if doc["skipped"]:
        click.echo("  skipped (invalid at the ports): "
                   + "; ".join(f"{k}: {v}" for k, v in doc["skipped"].items()))
    if doc["flushed_values"]:
        click.echo(f"  flushed to zero (--tiny flush): {doc['flushed_values']} port values")
    if c["exact_changed_hit_to_miss"] or c["exact_changed_miss_to_hit"]:
        click.echo(f"  rounding to the ports changed the exact answer of "
                   f"{c['exact_changed_hit_to_miss']} hits to misses and "
                   f"{c['exact_changed_miss_to_hit']} misses to hits (source_vectors.txt); "
                   f"the model misses {c['source_false_misses']} vectors that hit before "
                   "rounding (not the RTL's fault: its inputs differ)")
    if c["false_misses"]:
        click.echo(f"  warning: the model itself falsely misses {c['false_misses']} vectors "
                   f"({vs.algorithm} is not safe here; see raabb prove)")


def register(main: click.Group) -> None:
    main.add_command(algorithms_cmd)
    main.add_command(sweep_cmd)
    main.add_command(check_cmd)
    main.add_command(vectors_cmd)
