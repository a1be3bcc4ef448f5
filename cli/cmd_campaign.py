"""``raabb campaign run|show|list``: named, resumable proof campaigns in one results store.

Thin: parse the options, call :mod:`proofs.campaign` (which plans the tasks and runs them
on an executor) and :mod:`raabb.store` (the SQLite file), format the result.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from typing import Any

import click

from cli.common import (cluster_options, executor_from, exp_list, handle_errors, mant_list)
from raabb.errors import InvalidParameter
from raabb.formats import Format

#: CSV columns of ``raabb campaign show --csv``
CSV_FIELDS = ("campaign", "task", "algorithm", "exp_bits", "frac_bits", "subnormals",
              "semantics", "inputs", "status", "seconds", "source", "worker", "finished",
              "contract", "solver", "reason", "error", "cx_origin", "cx_inv_dir",
              "cx_box_min", "cx_box_max", "cx_parallel", "cx_found_by")


def _store(path: str):
    from raabb.store import Store

    return Store(path)


@click.group("campaign")
def campaign_group() -> None:
    """Proof campaigns: algorithms x semantics x inputs x formats, kept in one store.

    \b
    Examples:
      raabb campaign run e5 --store results.db --algorithm robust --exp 5 --mant 1..10
      raabb campaign run all --store results.db --exp 2..11 --mant 1..52 \\
          --semantics all --cluster local
      raabb campaign show all --store results.db --csv > all.csv
    """


@campaign_group.command("run")
@click.argument("name")
@click.option("--store", "store_path", required=True, metavar="FILE",
              help="The SQLite results store (created if missing).")
@click.option("--algorithm", default=None,
              help="Comma-separated built-ins or path/to/file.py:function [new campaign: "
                   "robust].")
@click.option("--exp", "exp_", default=None, help="Exponent bits E, e.g. 2..11 [new: 11].")
@click.option("--mant", default=None, help="Fraction bits M, e.g. 1..52 (a new campaign "
                                           "needs it).")
@click.option("--semantics", default=None,
              help="Comma-separated: all (the five of the proof benchmark), default, "
                   "propagate, ternary, 0*inf=0, ternary+0*inf=0, ftz-plain, ftz-directed, "
                   "or [ftz:]choice=value+... [new: default].")
@click.option("--inputs", default=None,
              help="Comma-separated input formats: float64, float32, float16, bfloat16, E,M "
                   "(as E:M in a list) [new: float64].")
@click.option("--timeout", type=float, default=None,
              help="Seconds per proof; killed 5 s later at the latest [new: 120].")
@click.option("--jobs", type=int, default=None,
              help="Queries each proof solves in parallel [new: 1; the cluster runs proofs "
                   "side by side].")
@click.option("--crosscheck", type=float, default=None,
              help="Time box (s) of each bit-precise cross-check [new: 2].")
@click.option("--crosscheck-goals", default=None,
              help="Which cross-checks: miss, all, or a comma list (raabb prove --help) "
                   "[new: miss].")
@click.option("--format-free/--per-format", "format_free", default=None,
              help="Prove the base per-axis lemmas once per class with the format's "
                   "constants symbolic and reuse them at every format where the class's "
                   "relations hold (raabb prove --format-free; proofs/no_false_miss.md §8c) "
                   "[new: per format].")
@click.option("--search", "search_budget", type=float, default=None,
              help="Seconds of counterexample search [new: 20].")
@click.option("--glue-timeout", type=float, default=None, help="Time box of W (s) [new: 0].")
@click.option("--solver", "second_solver", type=click.Choice(["cvc5", "bitwuzla"]),
              default=None, help="A second solver for every query it can answer.")
@click.option("--retry-unknown", is_flag=True,
              help="Prove again the tasks whose verdict was unknown (errors are always "
                   "retried).")
@click.option("--no-cache", is_flag=True,
              help="Neither read nor fill the prover's proof cache (the store still skips "
                   "what it holds).")
@click.option("--quiet", is_flag=True, help="No line per result, only the summary.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@cluster_options
@handle_errors
def run_cmd(name: str, store_path: str, algorithm: str | None, exp_: str | None,
            mant: str | None, semantics: str | None, inputs: str | None,
            timeout: float | None, jobs: int | None, crosscheck: float | None,
            crosscheck_goals: str | None, format_free: bool | None, search_budget: float | None,
            glue_timeout: float | None,
            second_solver: str | None, retry_unknown: bool, no_cache: bool, quiet: bool,
            as_json: bool, **kw: Any) -> None:
    """Run campaign NAME, or continue it: every task not yet in the store.

    A new campaign is defined by the options; an existing one is continued with its stored
    definition (options given must match it). Each verdict is committed to the store as it
    arrives, so Ctrl-C, SIGTERM or a killed worker lose no finished result: run the same
    command again to continue. Verdicts are keyed as the proof cache is, and the two are
    kept in step (a proof in the cache is not redone; a campaign's proofs fill the cache).

    \b
    Exit codes:
      0 every task proved
      1 a counterexample (for any task)
      4 a task failed (a plug-in that fails, a solver error; the store says which)
      3 an unknown verdict (and no counterexample or failure)
      2 bad input (one Error: line naming the parameter)
      6 the Dask cluster could not be reached
      70 internal error (a bug: one line says where the details are)
      130 interrupted, 143 terminated (SIGTERM): finished results are kept
    """
    from proofs import campaign

    store = _store(store_path)
    given = {"algorithm": algorithm, "exp": exp_, "mant": mant, "semantics": semantics,
             "inputs": inputs}
    options = {"timeout": timeout, "jobs": jobs, "crosscheck": crosscheck,
               "search_budget": search_budget, "glue_timeout": glue_timeout,
               "second_solver": second_solver, "crosscheck_goals": crosscheck_goals,
               "format_free": format_free}
    stored = store.spec(name)
    if stored is not None and all(v is None for v in given.values()) \
            and all(v is None for v in options.values()):
        spec = stored
    else:
        if stored is None and mant is None:
            raise InvalidParameter("--mant", "given for a new campaign (fraction bits, e.g. "
                                   "1..23)", None)
        if stored is not None:
            # what is not given is what the stored campaign says
            base = {"algorithm": ",".join(stored["algorithms"]),
                    "exp": ",".join(map(str, stored["exp_bits"])),
                    "mant": ",".join(map(str, stored["frac_bits"])),
                    "semantics": ",".join(stored["semantics"]),
                    "inputs": ",".join(i.replace(",", ":") for i in stored["inputs"])}
            given = {k: v if v is not None else base[k] for k, v in given.items()}
            # (an option the store predates has its default there)
            options = {k: v if v is not None else stored["options"].get(k, campaign.OPTIONS[k])
                       for k, v in options.items()}
        spec = campaign.make_spec(
            [a.strip() for a in (given["algorithm"] or "robust").split(",") if a.strip()],
            exp_list(given["exp"] or "11"), mant_list(given["mant"]),
            given["semantics"] or "default",
            [i.strip().replace(":", ",") for i in (given["inputs"] or "float64").split(",")
             if i.strip()], options)
    from cli.common import algorithm_refs

    algorithm_refs(",".join(spec["algorithms"]))       # plug-ins checked (isolated) first
    tty = sys.stderr.isatty() and not as_json
    t0 = time.monotonic()
    summary: dict | None = None
    with executor_from(kw) as ex:
        bar = None
        if tty:
            from tqdm import tqdm

            bar = tqdm(total=0, unit="proof", leave=False, file=sys.stderr,
                       desc=f"campaign {name}")

        def progress(done: int, total: int) -> None:
            if bar is not None:
                bar.total = total
                bar.n = done
                bar.refresh()

        def result(row: dict) -> None:
            if quiet or as_json:
                return
            secs = "-" if row["seconds"] is None else f"{row['seconds']:.2f} s"
            line = f"{row['task']:44s} {row['status']:15s} {secs:>10s}"
            if row["error"]:
                line += f"  {row['error'].splitlines()[0][:160]}"
            (bar.write if bar is not None else click.echo)(line)

        try:
            summary = campaign.run_campaign(store, name, spec, ex, retry_unknown=retry_unknown,
                                            use_cache=not no_cache, on_progress=progress,
                                            on_result=result)
        except KeyboardInterrupt:
            c = store.counts(name)
            click.echo(f"stopped: {c['tasks'] - c['pending']} of {c['tasks']} tasks of campaign "
                       f"{name!r} are in {store_path}; run the same command to continue",
                       err=True)
            raise
        finally:
            if bar is not None:
                bar.close()
    secs = time.monotonic() - t0
    if as_json:
        click.echo(json.dumps({"schema": campaign.SCHEMA, "name": name, "store": store_path,
                               "seconds": secs, **summary}, indent=2))
    else:
        click.echo(f"campaign {name}: {summary['tasks']} tasks: " + _counts_text(summary)
                   + f"; {summary['skipped']} were done before, {summary['ran']} ran now "
                   f"in {secs:.1f} s; store {store_path}")
    store.close()
    sys.exit(1 if summary["counterexample"] else 4 if summary["error"]
             else 3 if summary["unknown"] or summary["pending"] else 0)


def _counts_text(c: dict) -> str:
    return ", ".join(f"{c[k]} {k}" for k in ("proved", "counterexample", "unknown", "error",
                                              "pending") if c[k] or k == "proved")


def _fmt_name(r: dict) -> str:
    return Format(r["exp_bits"], r["frac_bits"], r["subnormals"]).name


@campaign_group.command("show")
@click.argument("name")
@click.option("--store", "store_path", required=True, metavar="FILE",
              help="The SQLite results store.")
@click.option("--json", "as_json", is_flag=True,
              help="Print raabb.campaign/1 JSON: the definition, counts and every row with "
                   "its verdict's raabb.prove/1 object.")
@click.option("--csv", "as_csv", is_flag=True, help="Print one CSV row per task.")
@handle_errors
def show_cmd(name: str, store_path: str, as_json: bool, as_csv: bool) -> None:
    """Print campaign NAME's table: every task, its verdict, time and evidence.

    \b
    Exit codes:
      0 printed
      2 bad input (no such store or campaign; --json with --csv)
    """
    import pathlib

    from proofs import campaign

    if as_json and as_csv:
        raise InvalidParameter("--json/--csv", "at most one of them", "both")
    if not pathlib.Path(store_path).is_file():
        raise InvalidParameter("--store", "an existing results store", store_path)
    store = _store(store_path)
    rows = campaign.table(store, name)
    counts = store.counts(name)
    if as_json:
        click.echo(json.dumps({"schema": campaign.SCHEMA, "name": name, "store": store_path,
                               "spec": store.spec(name), "counts": counts, "rows": rows},
                              indent=2))
        return
    if as_csv:
        w = csv.DictWriter(sys.stdout, fieldnames=list(CSV_FIELDS), lineterminator="\n")
        w.writeheader()
        for r in rows:
            cx = r["counterexample"] or {}
            out = {k: r.get(k) for k in CSV_FIELDS if k in r}
            out["campaign"] = name
            for k in ("origin", "inv_dir", "box_min", "box_max"):
                out[f"cx_{k}"] = " ".join(cx[k]) if cx else ""
            out["cx_parallel"] = " ".join("1" if p else "0" for p in cx["parallel"]) if cx else ""
            out["cx_found_by"] = cx.get("found_by", "")
            w.writerow({k: ("" if v is None else v) for k, v in out.items()})
        return
    head = ["algorithm", "format", "semantics", "inputs", "status", "seconds", "source",
            "evidence"]
    body = []
    for r in rows:
        cx = r["counterexample"]
        ev = (f"counterexample by {cx['found_by']}" if cx else r["error"] or r["reason"]
              or (f"contract {r['contract']}" if r["contract"] else ""))
        body.append([r["algorithm"], _fmt_name(r), r["semantics"], r["inputs"], r["status"],
                     "-" if r["seconds"] is None else f"{r['seconds']:.2f}",
                     r["source"] or "-", (ev or "").splitlines()[0][:100] if ev else ""])
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
              for i, h in enumerate(head)]
    click.echo("  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip())
    click.echo("  ".join("-" * w for w in widths))
    for b in body:
        click.echo("  ".join(c.rjust(w) if i == 5 else c.ljust(w)
                             for i, (c, w) in enumerate(zip(b, widths))).rstrip())
    click.echo(f"campaign {name}: {counts['tasks']} tasks: {_counts_text(counts)}; store "
               f"{store_path}")


@campaign_group.command("list")
@click.option("--store", "store_path", required=True, metavar="FILE",
              help="The SQLite results store.")
@handle_errors
def list_cmd(store_path: str) -> None:
    """The campaigns in a store, with their counts."""
    import pathlib

    if not pathlib.Path(store_path).is_file():
        raise InvalidParameter("--store", "an existing results store", store_path)
    store = _store(store_path)
    for c in store.campaigns():
        click.echo(f"{c['name']:24s} {c['tasks']:6d} tasks: {_counts_text(c)} (created "
                   f"{c['created']})")


def register(main: click.Group) -> None:
    main.add_command(campaign_group)
