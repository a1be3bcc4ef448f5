"""raabb campaign and the results store (raabb/store.py, proofs/campaign.py), in one process.

The expensive part (two real proofs, one run interrupted by SIGTERM and continued) is done
once per module; the tests read what it left.
"""

from __future__ import annotations

import csv
import io
import json
import os
import pathlib
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner

from cli.main import main
from proofs import campaign as C
from proofs import prover
from raabb import algorithms
from raabb.errors import InvalidParameter
from raabb.formats import FLOAT64, Format, Semantics
from raabb.store import Store

ROOT = pathlib.Path(__file__).resolve().parents[1]
RAABB = [sys.executable, "-m", "cli.main"]
#: a cheap campaign: two refuted formats of naive (a counterexample in a few seconds)
AXES = ["--algorithm", "naive", "--exp", "5", "--mant", "1,2", "--crosscheck", "0",
        "--glue-timeout", "0", "--search", "5", "--timeout", "90"]


def run(*args: str):
    return CliRunner().invoke(main, list(args))


# --- the store ------------------------------------------------------------------------------
def _doc(verdict: str = "proved") -> dict:
    return {"schema": "raabb.prove/1", "verdict": verdict, "algorithm": "robust",
            "exp_bits": 5, "frac_bits": 3, "subnormals": "ieee", "semantics": {},
            "inputs": "float64", "seconds": 1.5, "solver": "z3 x", "lemmas": []}


def test_store_keeps_one_row_per_task_and_verdicts_by_key(tmp_path):
    """A task's result is replaced, never duplicated; proved verdicts are kept by their
    key, unknown ones with the result only; counts add up; the file reopens."""
    rows = [{"task": f"t{i}", "algorithm": "robust", "exp_bits": 5, "frac_bits": i,
             "subnormals": "ieee", "semantics": "default", "inputs": "float64"}
            for i in (1, 2, 3)]
    with Store(tmp_path / "s.db") as st:
        assert st.define("c", {"a": 1}, rows) is True
        assert st.define("c", {"a": 1}, rows) is False
        with pytest.raises(InvalidParameter, match="other a"):
            st.define("c", {"a": 2}, rows)
        st.record("c", "t1", status="error", key="k1", source="x", error="boom")
        st.record("c", "t1", status="proved", key="k1", doc=_doc(), seconds=1.5, source="x")
        st.record("c", "t2", status="unknown", key="k2", doc=_doc("unknown"), source="x")
        assert st.counts("c") == {"tasks": 3, "proved": 1, "counterexample": 0,
                                  "unknown": 1, "error": 0, "pending": 1}
        assert st.verdict("k1")["verdict"] == "proved" and st.verdict("k2") is None
        table = st.table("c")
        assert [r["status"] for r in table] == ["proved", "unknown", "pending"]
        assert table[1]["doc"]["verdict"] == "unknown" and table[2]["doc"] is None
    with Store(tmp_path / "s.db") as st:
        assert st.counts("c")["proved"] == 1 and len(st.results("c")) == 2


def test_store_refuses_what_is_not_a_store(tmp_path):
    """A directory, a missing directory or a file that is not SQLite is bad input naming
    --store."""
    (tmp_path / "junk.db").write_bytes(b"not a database at all" * 100)
    for bad in (tmp_path, tmp_path / "nope" / "s.db", tmp_path / "junk.db"):
        with pytest.raises(InvalidParameter, match="--store"):
            Store(bad)


def test_semantics_names_and_custom_ones():
    """Named semantics, all (the five), and [ftz:]choice=value+...; bad ones name
    --semantics."""
    names = [n for n, _, _ in C.parse_semantics("all")]
    assert names == list(C.ALL_SEMANTICS) and len(names) == 5
    ((n, sub, sem),) = C.parse_semantics("ftz:ftz_ops=directed+nan_minmax=ternary")
    assert sub == "ftz" and sem == Semantics(nan_minmax="ternary", ftz_ops="directed")
    for bad in ("nope", "nan_minmax=sometimes", "default,default"):
        with pytest.raises(InvalidParameter, match="--semantics"):
            C.parse_semantics(bad)


def test_plan_is_the_product_and_keys_are_the_cache_keys():
    """plan() lists algorithms x semantics x inputs x formats, each task keyed exactly as
    the prover's proof cache names its file."""
    spec = C.make_spec(["robust", "naive"], [5, 8], [1, 2, 3], "default,ftz-plain",
                       ["float64", "float32"], {"crosscheck": 0.0})
    tasks = C.plan(spec)
    assert len(tasks) == 2 * 2 * 2 * 2 * 3 and len({t.row["task"] for t in tasks}) == 48
    t = next(t for t in tasks if t.row["task"] == "naive E8M2-ftz ftz-plain 8,23")
    path = prover._cache_path(algorithms.BUILTINS["naive"], Format(8, 2, "ftz"), Semantics(),
                              Format(8, 23), crosscheck=0.0, second_solver=None)
    assert t.key == path.stem and t.fmt == Format(8, 2, "ftz")


# --- a campaign run, interrupted by SIGTERM, then continued ---------------------------------
@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """`raabb campaign run` of two proofs, SIGTERMed once the first result is in the store;
    then the same command again (in this process)."""
    d = tmp_path_factory.mktemp("campaign")
    env = dict(os.environ, RAABB_CACHE=str(d / "cache"), PYTHONPATH=str(ROOT),
               RAABB_CRASH_DIR=str(d / "crash"))
    db = d / "c.db"
    p = subprocess.Popen([*RAABB, "campaign", "run", "n", "--store", str(db), *AXES],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    first = None
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.2)
        try:
            with sqlite3.connect(db) as c:
                first = c.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        except sqlite3.Error:
            continue
        if first:
            p.send_signal(signal.SIGTERM)
            break
    out, err = p.communicate(timeout=60)
    old = os.environ.get("RAABB_CACHE")
    os.environ["RAABB_CACHE"] = str(d / "cache")
    try:
        again = run("campaign", "run", "n", "--store", str(db))
        yield {"db": db, "code": p.returncode, "err": err, "out": out, "again": again,
               "cache": d / "cache"}
    finally:
        if old is None:
            os.environ.pop("RAABB_CACHE", None)
        else:
            os.environ["RAABB_CACHE"] = old


def test_sigterm_keeps_finished_results_and_a_rerun_continues(interrupted):
    """SIGTERM mid-campaign exits 143 and says how far it got; the finished result is in
    the store, and the same command later proves only what is left (exit 1: naive is
    refuted)."""
    assert interrupted["code"] == 143, interrupted["err"]
    assert "run the same command to continue" in interrupted["err"]
    again = interrupted["again"]
    assert again.exit_code == 1, again.output
    assert "2 tasks: 0 proved, 2 counterexample; 1 were done before, 1 ran now" in again.output


def test_show_prints_the_table_and_exports(interrupted):
    """campaign show: a text table, --json with every verdict's raabb.prove/1 object, and
    --csv with the counterexample's vector in hex."""
    db = str(interrupted["db"])
    r = run("campaign", "show", "n", "--store", db)
    assert r.exit_code == 0 and "naive      E5M1" in r.output
    assert "counterexample by" in r.output and "2 tasks: 0 proved, 2 counterexample" in r.output
    doc = json.loads(run("campaign", "show", "n", "--store", db, "--json").output)
    assert doc["schema"] == "raabb.campaign/1" and doc["counts"]["counterexample"] == 2
    assert doc["spec"]["frac_bits"] == [1, 2] and len(doc["rows"]) == 2
    for row in doc["rows"]:
        assert row["verdict_doc"]["schema"] == "raabb.prove/1"
        assert row["verdict_doc"]["counterexample"]["exact_hit"] is True
    rows = list(csv.DictReader(io.StringIO(run("campaign", "show", "n", "--store", db,
                                                 "--csv").output)))
    assert [r["task"] for r in rows] == ["naive E5M1 default float64",
                                         "naive E5M2 default float64"]
    assert all(len(r["cx_origin"].split()) == 3 and r["cx_origin"].startswith(("0x", "-0x"))
               for r in rows)
    assert run("campaign", "list", "--store", db).output.startswith("n ")
    bad = run("campaign", "show", "other", "--store", db)
    assert bad.exit_code == 2 and "NAME must be a campaign in the store (n)" in bad.output


def test_store_and_proof_cache_agree(interrupted, tmp_path):
    """After the campaign, raabb prove answers from the cache with the store's verdict; a
    new store fills itself from the cache without proving."""
    st = Store(interrupted["db"])
    r = run("prove", "--mant", "2", "--exp", "5", "--algorithm", "naive", "--crosscheck", "0",
            "--glue-timeout", "0", "--search", "5", "--json")
    assert r.exit_code == 1
    cached = json.loads(r.output)
    assert cached["cached"] is True
    key = C.task_key(algorithms.BUILTINS["naive"], Format(5, 2), Semantics(), FLOAT64,
                     C.check_options({"crosscheck": 0.0}))
    stored = st.verdict(key)
    assert stored["counterexample"]["origin"] == cached["counterexample"]["origin"]
    r = run("campaign", "run", "copy", "--store", str(tmp_path / "new.db"), *AXES)
    assert r.exit_code == 1 and "2 were done before, 0 ran now" in r.output
    assert "cache" in run("campaign", "show", "copy", "--store",
                          str(tmp_path / "new.db")).output


def test_campaign_run_bad_input(tmp_path):
    """A new campaign needs --mant; a stored one cannot be redefined under its name."""
    r = run("campaign", "run", "x", "--store", str(tmp_path / "s.db"))
    assert r.exit_code == 2 and "--mant must be given for a new campaign" in r.output
    r = run("campaign", "run", "x", "--store", str(tmp_path / "s.db"), "--mant", "1",
            "--semantics", "sometimes")
    assert r.exit_code == 2 and "--semantics must be" in r.output
    r = run("campaign", "show", "x", "--store", str(tmp_path / "none.db"))
    assert r.exit_code == 2 and "--store must be an existing results store" in r.output


def test_a_format_free_campaign_reuses_the_lemmas_across_formats(tmp_path, monkeypatch):
    """--format-free: the campaign's proofs use the format-free lemmas (class ieee, and ftz
    under plain flush), the second width of each reuses all 21 base lemmas, the spec keeps
    the option, and a re-run without options continues the same campaign."""
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))
    db = str(tmp_path / "ff.db")
    axes = ["--algorithm", "robust", "--exp", "5", "--mant", "2,3", "--semantics",
            "default,ftz-plain", "--crosscheck", "0", "--format-free"]
    r = run("campaign", "run", "ff", "--store", db, *axes)
    assert r.exit_code == 0, r.output
    doc = json.loads(run("campaign", "show", "ff", "--store", db, "--json").output)
    assert doc["spec"]["options"]["format_free"] is True
    ff = {row["task"]: row["verdict_doc"]["format_free"] for row in doc["rows"]}
    assert {f["class"] for f in ff.values()} == {"ieee", "ftz"}
    assert ff["robust E5M3 default float64"]["reused"] == 21
    assert ff["robust E5M3-ftz ftz-plain float64"]["reused"] == 21
    again = run("campaign", "run", "ff", "--store", db)
    assert again.exit_code == 0 and "4 were done before, 0 ran now" in again.output
