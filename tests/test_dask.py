"""Dask distributed as the engine (raabb/executors.py): a real LocalCluster of 2 workers.

One cluster serves the module (it takes about 10 s to start on 2 shared cores). Its
workers get their own proof cache, and the tests that need real proofs bypass caches.
"""

from __future__ import annotations

import os
import signal
import time
import urllib.request

import numpy as np
import pytest

from proofs import campaign as C
from raabb import executors
from raabb import sweep as S
from raabb.errors import ClusterError, InvalidParameter
from raabb.formats import FLOAT64, Format, Semantics
from raabb.store import Store

TIMING = ("seconds", "tests_per_second", "emulated")
NAIVE_COPY = ("from raabb.algorithms.naive import naive_axis\n\n"
              "def my_axis(ar, a):\n    \"\"\"naive, as a user's file\"\"\"\n"
              "    return naive_axis(ar, a)\n")


def _rows(res: S.SweepResult) -> list[dict]:
    return [{k: v for k, v in r.as_dict().items() if k not in TIMING} for r in res.rows]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A LocalCluster of 2 worker processes (one thread each), with a fresh proof cache."""
    old = os.environ.get("RAABB_CACHE")
    os.environ["RAABB_CACHE"] = str(tmp_path_factory.mktemp("dask-cache"))
    ex = executors.DaskCluster(n_workers=2)
    try:
        yield ex
    finally:
        ex.close()
        if old is None:
            os.environ.pop("RAABB_CACHE", None)
        else:
            os.environ["RAABB_CACHE"] = old


def test_sweep_numbers_do_not_depend_on_the_workers(cluster, tmp_path):
    """One process, a pool of 2 and a LocalCluster of 2 (other chunk sizes) give identical
    rows and false-miss vectors; a plug-in file travels to the workers as source."""
    plug = tmp_path / "mine.py"
    plug.write_text(NAIVE_COPY)
    fmts = [Format(11, m) for m in (1, 3)] + [Format(5, 2, "ftz")]
    algs = ["naive", "interval"]
    sem = Semantics(nan_minmax="propagate")
    base = S.run_sweep(fmts, algs, "hard", 24000, 9, sem)
    assert sum(r.false_misses for r in base.rows) > 0
    pool = S.run_sweep(fmts, algs, "hard", 24000, 9, sem, jobs=2, chunk=7000)
    seen = []
    dask = S.run_sweep(fmts, algs, "hard", 24000, 9, sem, executor=cluster, chunk=3500,
                       on_progress=lambda d, n: seen.append(d))
    for other in (pool, dask):
        assert _rows(other) == _rows(base)
        for x, y in zip(base.false_misses, other.false_misses):
            assert np.array_equal(x.index, y.index) and x.vectors.equals(y.vectors)
    assert seen == sorted(seen) and seen[-1] == 24000 and len(seen) == 7
    mine = S.run_sweep(fmts[:2], [("file", f"{plug}:my_axis")], "uniform", 8000, 3,
                       executor=cluster, chunk=4000)
    ref = S.run_sweep(fmts[:2], ["naive"], "uniform", 8000, 3)
    # the shipped ECP5 table has the built-in, not this copy of it: those columns differ
    strip = lambda res: [{k: v for k, v in r.items()  # noqa: E731
                          if k != "algorithm" and not k.startswith("ecp5_")}
                         for r in _rows(res)]
    assert strip(mine) == strip(ref) and mine.rows[0].algorithm == f"{plug}:my_axis"
    assert mine.rows[0].ops == ref.rows[0].ops           # counted on a worker


def test_dashboard_is_served(cluster):
    """The dashboard address printed for a cluster answers HTTP."""
    assert cluster.dashboard and cluster.dashboard.startswith("http://127.0.0.1:")
    with urllib.request.urlopen(cluster.dashboard, timeout=20) as r:
        assert r.status == 200


def test_stop_cancels_a_cluster_sweep(cluster):
    """should_stop ends a cluster sweep promptly with the rows of the chunks merged so far."""
    done: list[int] = []
    t0 = time.monotonic()
    with pytest.raises(S.Cancelled) as e:
        S.run_sweep([Format(8, m) for m in range(1, 12)], ["interval"], "uniform", 3_000_000,
                    0, executor=cluster, chunk=65536, on_progress=lambda d, n: done.append(d),
                    should_stop=lambda: len(done) >= 2)
    assert time.monotonic() - t0 < 30
    part = e.value.partial
    assert part.partial and part.done == done[-1] and part.rows[0].n == done[-1]


PLUGIN_HANGS_IN_PROVER = '''
import os, time
from raabb.algorithms.naive import naive_axis

def axis(ar, a):
    """naive, but stuck for ever when the prover's backends run it"""
    if type(ar).__name__ not in ("NumpyArith", "MpfrArith", "CountArith", "RangeArith"):
        with open({pids!r}, "a") as fh:
            fh.write(f"{{os.getpid()}}\\n")
        while True:
            time.sleep(0.05)
    return naive_axis(ar, a)
'''


def test_a_runaway_proof_is_killed_by_its_worker(cluster, tmp_path):
    """A proof that never returns (a plug-in stuck inside the prover) is killed on the worker
    at --timeout + KILL_GRACE: an unknown verdict saying so, and none of its processes
    left alive."""
    pids = tmp_path / "pids.txt"
    plug = tmp_path / "stuck.py"
    plug.write_text(PLUGIN_HANGS_IN_PROVER.format(pids=str(pids)))
    got = []
    t0 = time.monotonic()
    C.prove_many(("file", f"{plug}:axis"), [Format(5, 2)], Semantics(), FLOAT64,
                 {"timeout": 2.0, "jobs": 1, "crosscheck": 0.0, "search_budget": 0.0,
                  "glue_timeout": 0.0, "use_cache": False}, cluster,
                 on_verdict=lambda i, v: got.append(v))
    took = time.monotonic() - t0
    (v,) = got
    assert v.verdict == "unknown" and "hard limit" in v.reason, v.reason
    assert took < 2.0 + C.KILL_GRACE + 15
    stuck = [int(x) for x in pids.read_text().split()]
    assert stuck
    time.sleep(0.5)
    for pid in stuck:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_campaign_survives_a_killed_worker(cluster, tmp_path):
    """A worker SIGKILLed mid-campaign: its proof is redone on a worker, every task ends
    with exactly one result, each delivered once, and nothing finished is lost."""
    store = Store(tmp_path / "c.db")
    spec = C.make_spec(["naive"], [5], [1, 2], "default", ["float64"],
                       {"timeout": 90.0, "crosscheck": 0.0, "glue_timeout": 0.0,
                        "search_budget": 5.0})
    before = cluster.worker_pids()
    seen: list[dict] = []
    killed: list[int] = []

    def on_result(row: dict) -> None:
        seen.append(row)
        if not killed:
            # the other worker is still running the other proof: kill it
            sender = int(store.results("k")[row["task"]]["worker"].rsplit(":", 1)[1])
            (pid,) = [p for p in before.values() if p != sender]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    summary = C.run_campaign(store, "k", spec, cluster, use_cache=False, on_result=on_result)
    assert killed and killed[0] in before.values()
    assert summary["tasks"] == 2 and summary["counterexample"] == 2 and summary["ran"] == 2
    assert sorted(r["task"] for r in seen) == sorted(t.row["task"] for t in C.plan(spec))
    assert all(r["status"] == "counterexample" for r in seen)
    rows = store.db.execute("SELECT COUNT(*), COUNT(DISTINCT task) FROM results").fetchone()
    assert tuple(rows) == (2, 2)
    # the killed worker was replaced (the nanny restarts it); a re-run does nothing
    deadline = time.monotonic() + 60
    while len(cluster.client.nthreads()) < 2 and time.monotonic() < deadline:
        time.sleep(0.5)
    assert killed[0] not in cluster.worker_pids().values()
    again = C.run_campaign(store, "k", spec, cluster, use_cache=False)
    assert again["skipped"] == 2 and again["ran"] == 0


def test_bad_cluster_options():
    """--cluster and --scheduler are checked before anything starts; an unreachable
    scheduler is a ClusterError (exit 6), not a hang."""
    with pytest.raises(InvalidParameter, match="--cluster"):
        executors.parse_cluster("local:0")
    with pytest.raises(InvalidParameter, match="--scheduler"):
        executors.check_scheduler("127.0.0.1:8786")
    with pytest.raises(InvalidParameter, match="at most one"):
        with executors.from_options("local", "tcp://127.0.0.1:8786"):
            pass
    t0 = time.monotonic()
    with pytest.raises(ClusterError, match="could not reach"):
        executors.DaskCluster("tcp://127.0.0.1:9", timeout=2.0)
    assert time.monotonic() - t0 < 20


def test_service_sends_sweep_and_prove_to_the_cluster(cluster):
    """raabb serve --scheduler: a Sweep's rows equal a local sweep's; an uncached Prove
    runs on a worker (here a 1 s budget: the worker's prover answers unknown in time)."""
    from distributed import get_task_stream

    from cli.client import Client
    from cli.service import create_server

    server, port = create_server("127.0.0.1:0", executor=cluster)
    server.start(warm_up=False)
    try:
        with Client(f"127.0.0.1:{port}") as c, \
                get_task_stream(client=cluster.client) as stream:
            fmts = [Format(8, 2), Format(8, 5)]
            remote = c.sweep(fmts, ["naive", "interval"], "uniform", 9000, 4, chunk=3000)
            local = S.run_sweep(fmts, ["naive", "interval"], "uniform", 9000, 4)
            assert _rows(remote) == _rows(local)
            v = c.prove("robust", Format(11, 40), timeout=1.0, jobs=1, crosscheck=0.0,
                        search_budget=0.0, use_cache=False, glue_timeout=0.0)
            assert v.verdict in ("unknown", "proved") and v.fmt == Format(11, 40)
        keys = {str(t["key"]).split("-")[1] for t in stream.data}
        assert {"sweep", "proof"} <= keys, keys         # both ran on the workers
    finally:
        server.stop(0)


def test_cli_runs_on_a_scheduler(cluster):
    """--scheduler on sweep, prove and scene sweep: the dashboard address is printed, and
    the numbers are those of one process."""
    import json

    from click.testing import CliRunner

    from cli.main import main

    addr = cluster.client.scheduler.address
    common = ["--mant", "1..3", "--exp", "8", "--algorithm", "naive,interval", "--n", "20000",
              "--json"]
    local = CliRunner().invoke(main, ["sweep", *common])
    remote = CliRunner().invoke(main, ["sweep", *common, "--scheduler", addr])
    assert remote.exit_code == 0, remote.output
    assert "dashboard: http://" in remote.stderr
    strip = lambda doc: [{k: v for k, v in r.items() if k not in TIMING}  # noqa: E731
                         for r in doc["rows"]]
    assert strip(json.loads(remote.stdout)) == strip(json.loads(local.stdout))
    r = CliRunner().invoke(main, ["prove", "--mant", "40,41", "--exp", "11", "--algorithm",
                                  "robust", "--timeout", "1", "--crosscheck", "0", "--search",
                                  "0", "--glue-timeout", "0", "--no-cache", "--table",
                                  "--table-n", "0", "--scheduler", addr])
    assert r.exit_code in (0, 3), r.output
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("robust")]
    assert [ln.split()[1] for ln in lines] == ["E11M40", "E11M41"]
    scene = ["scene", "sweep", "cornell", "--mant", "3", "--exp", "8", "--algorithm",
             "robust,naive", "--width", "24", "--height", "24", "--json"]
    a = json.loads(CliRunner().invoke(main, scene).stdout)
    b = json.loads(CliRunner().invoke(main, [*scene, "--scheduler", addr]).stdout)
    drop = lambda rows: [{k: v for k, v in r.items() if "seconds" not in k}  # noqa: E731
                         for r in rows]
    assert drop(a["rows"]) == drop(b["rows"]) and a["exact"].keys() == b["exact"].keys()
