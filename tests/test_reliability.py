"""Reliability for CI gates: a crash never looks like a verdict, outputs are atomic, plug-ins
cannot take the CLI or the server down, workers die with their parent, the server is safe
to share (TLS, token), and the set-up documents run as written."""

from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import grpc
import pytest
from click.testing import CliRunner
from grpc_health.v1 import health_pb2, health_pb2_grpc

from cli.client import Client, RemoteError
from cli.main import main
from cli.rpc.raabb.v1 import raabb_pb2 as pb
from cli.rpc.raabb.v1 import raabb_pb2_grpc as pb_grpc
from cli.service import create_server
from raabb import isolation, rtl
from raabb import sweep as sweep_mod
from raabb import vectors as V
from raabb.errors import InvalidParameter, InvalidVectors
from raabb.formats import Format

ROOT = pathlib.Path(__file__).resolve().parents[1]
RAABB = [sys.executable, "-m", "cli.main"]
HANG_AXIS = "def axis(ar, a):\n    while True:\n        pass\n"
HANG_LOAD = "while True:\n    pass\n\ndef axis(ar, a):\n    pass\n"


def run(*args: str, **kw):
    return CliRunner().invoke(main, list(args), **kw)


def _env(tmp_path: pathlib.Path, **extra: str) -> dict:
    env = dict(os.environ, RAABB_CACHE=str(tmp_path / "cache"),
               RAABB_CRASH_DIR=str(tmp_path / "crash"), PYTHONPATH=str(ROOT))
    env.update(extra)
    return env


# --- exit codes ---------------------------------------------------------------------------
def test_a_bug_exits_70_with_one_line_and_a_crash_report(tmp_path, monkeypatch):
    """An unexpected exception is exit 70 (not 1), one line naming the report file, which
    holds the traceback."""
    monkeypatch.setenv("RAABB_CRASH_DIR", str(tmp_path))

    def boom(*a, **k):
        raise RuntimeError("a bug")

    monkeypatch.setattr(sweep_mod, "run_sweep", boom)
    r = run("sweep", "--mant", "3", "--n", "10")
    assert r.exit_code == 70
    line = r.output.strip()
    assert "\n" not in line and "internal error (RuntimeError: a bug)" in line
    assert "Traceback" not in r.output
    report = pathlib.Path(line.rsplit("Details: ", 1)[1])
    assert report.parent == tmp_path and "RuntimeError: a bug" in report.read_text()
    assert "Traceback (most recent call last)" in report.read_text()


def test_ctrl_c_exits_130_not_1(monkeypatch):
    """Ctrl-C is exit 130 with one line (click alone would print "Aborted!" and exit 1)."""
    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_mod, "check_stream", interrupt)
    V.save("/tmp/raabb-test-ki.npz", V.generate("uniform", 5, 0))
    r = run("check", "/tmp/raabb-test-ki.npz", "--mant", "3")
    assert r.exit_code == 130 and r.output.strip() == "Interrupted."


@pytest.mark.parametrize("cmd", ["prove", "sweep", "check", "vectors", "serve"])
def test_help_lists_exit_codes(cmd):
    """Each command's help lists its exit codes, the internal-error code 70 included."""
    r = run(cmd, "--help")
    assert r.exit_code == 0 and "Exit codes:" in r.output and "70 internal error" in r.output
    if cmd in ("prove", "sweep", "check"):
        assert "Examples:" in r.output and "raabb " + cmd in r.output


# --- output paths ----------------------------------------------------------------------------
def test_bad_output_path_fails_before_the_work(monkeypatch):
    """A bad --plot is refused before the sweep runs (no results are lost)."""
    called = []
    monkeypatch.setattr(sweep_mod, "run_sweep", lambda *a, **k: called.append(1))
    r = run("sweep", "--mant", "3", "--plot", "/nonexistent-dir/x.png")
    assert r.exit_code == 2 and "--plot" in r.output and not called


def test_outputs_are_written_atomically(tmp_path, monkeypatch):
    """A write that fails part-way leaves the old file whole and no temporary file."""
    from raabb.outputs import atomic_write

    path = tmp_path / "out.npz"
    path.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt), atomic_write(path) as fh:
        fh.write(b"new, half")
        raise KeyboardInterrupt
    assert path.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["out.npz"]


def test_sigterm_of_a_sweep_writes_partial_rows_and_leaves_no_workers(tmp_path):
    """SIGTERM to `sweep --jobs 2` alone: it exits 143 after printing the finished rows
    (marked partial) and saving them, and none of its processes outlive it."""
    out = tmp_path / "fm.npz"
    # 3e7 vectors: far more than the ~4 s before the signal can sweep on a fast machine
    # (3e6 were all done by then on this stop's machine, and the sweep exited 0)
    p = subprocess.Popen([*RAABB, "sweep", "--mant", "1..8", "--exp", "8", "--n", "3e7",
                          "--jobs", "2", "--algorithm", "naive", "--json",
                          "--save-false-misses", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=_env(tmp_path), cwd=tmp_path)
    time.sleep(1.5)
    kids = _descendants(p.pid)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(kids) < 3:    # forkserver + 2 workers
        time.sleep(0.2)
        kids |= _descendants(p.pid)
    time.sleep(2.0)
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 143, stderr
    doc = json.loads(stdout)
    assert doc["partial"] is True and doc["n_done"] < 30_000_000
    assert all(r["n"] == doc["n_done"] for r in doc["rows"])
    assert "PARTIAL" in stderr and out.is_file()
    assert len(kids) >= 3
    assert _eventually(lambda: not any(_alive(k) for k in kids), 10), \
        [k for k in kids if _alive(k)]


def test_sigkill_of_a_sweep_takes_its_workers_along(tmp_path):
    """Even SIGKILL (no clean-up possible): the forkserver sees its parent gone, and the
    workers die with it (PR_SET_PDEATHSIG)."""
    p = subprocess.Popen([*RAABB, "sweep", "--mant", "1..8", "--exp", "8", "--n", "3e6",
                          "--jobs", "2", "--algorithm", "naive"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env=_env(tmp_path), cwd=tmp_path)
    kids: set[int] = set()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(kids) < 3:
        time.sleep(0.2)
        kids |= _descendants(p.pid)
    p.kill()
    p.wait(10)
    assert len(kids) >= 3
    assert _eventually(lambda: not any(_alive(k) for k in kids), 10)


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for d in pathlib.Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        state = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _eventually(pred, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.1)
    return pred()


# --- plug-ins -----------------------------------------------------------------------------
def test_plugin_that_hangs_while_it_runs_is_a_timeout(tmp_path, monkeypatch):
    """A per-axis function that never returns: prove ends by its --timeout (plus the kill
    grace) with UNKNOWN (exit 3), not after minutes, and leaves no process behind."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))
    (tmp_path / "hang.py").write_text(HANG_AXIS)
    t0 = time.monotonic()
    r = run("prove", "--mant", "3", "--exp", "5", "--algorithm", "hang.py:axis",
            "--timeout", "2", "--crosscheck", "0", "--search", "0")
    assert r.exit_code == 3, r.output
    assert "UNKNOWN" in r.output and time.monotonic() - t0 < 25


def test_plugin_that_hangs_while_loading_is_refused_in_time(tmp_path, monkeypatch):
    """A module that loops when imported: exit 2 after the load time limit."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RAABB_PLUGIN_LOAD_TIMEOUT", "1.5")
    (tmp_path / "loop.py").write_text(HANG_LOAD)
    t0 = time.monotonic()
    r = run("sweep", "--mant", "3", "--n", "100", "--algorithm", "loop.py:axis")
    assert r.exit_code == 2 and "did not finish loading within 1.5 s" in r.output
    assert time.monotonic() - t0 < 10


def test_ctrl_c_stops_a_hanging_plugin(tmp_path):
    """SIGINT to `raabb sweep` running a plug-in stuck in a loop: exit 130 within the
    stop grace period, and the plug-in's process is gone."""
    (tmp_path / "hang.py").write_text(HANG_AXIS)
    # SIGINT at its default in the child even when this run inherited it ignored (a
    # background job of a non-interactive shell, nohup ... &): Python keeps an ignored
    # SIGINT ignored, as a background job should, and the test would wait for nothing
    p = subprocess.Popen([*RAABB, "sweep", "--mant", "3", "--n", "100", "--algorithm",
                          "hang.py:axis"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=_env(tmp_path), cwd=tmp_path,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    kids: set[int] = set()
    # wait for the plug-in to be stuck: a descendant spinning (0.5 s of CPU), not merely
    # started -- a signal during start-up tests something else, and on a loaded machine
    # start-up alone can take tens of seconds
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(_cpu_seconds(k) >= 0.5
                                                  for k in kids - {p.pid}):
        time.sleep(0.3)
        kids |= _descendants(p.pid)
    assert any(_cpu_seconds(k) >= 0.5 for k in kids - {p.pid}), "the plug-in never ran"
    kids |= _descendants(p.pid)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=30)
    assert p.returncode == 130, stderr
    assert time.monotonic() - t0 < 10
    assert _eventually(lambda: not any(_alive(k) for k in kids), 10)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a live process (0 if it is gone)."""
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_guard_names_the_plugin_and_its_line():
    """guard(): an exception inside the plug-in becomes PluginFailed with file and line."""
    from raabb.errors import PluginFailed

    alg = isolation.load_source("def axis(ar, a):\n    return 1 / 0\n", "axis", "mine.py")
    from raabb.run import decide

    with pytest.raises(PluginFailed, match=r"mine.py:axis raised ZeroDivisionError: division "
                                           r"by zero \(at mine.py:2 in axis\)"):
        decide(alg, Format(8, 7), V.generate("uniform", 4, 0))


# --- vector sets --------------------------------------------------------------------------
SET = ["--mant", "7", "--exp", "8", "--subnormals", "ftz"]


def _snapshot(d: pathlib.Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_a_failed_or_interrupted_vectors_run_leaves_the_old_set(tmp_path, monkeypatch):
    """raabb vectors swaps a new set in whole: a run that fails (or is interrupted) while
    writing leaves every old file as it was; a good run replaces the set, stale
    hit_miss.txt included."""
    out = tmp_path / "set"
    assert run("vectors", *SET, "--n", "20", "--out", str(out)).exit_code == 0
    (out / "hit_miss.txt").write_text("1\n" * 20)
    old = _snapshot(out)
    r = run("vectors", "--mant", "7", "--exp", "8", "--workload", "hard", "--n", "50",
            "--tiny", "error", "--out", str(out))
    assert r.exit_code == 2 and _snapshot(out) == old

    def interrupted(vs, tmp, phase1):
        (tmp / "inputs.hex").write_text("half\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(rtl, "_write_files", interrupted)
    r = run("vectors", *SET, "--n", "30", "--seed", "1", "--out", str(out))
    assert r.exit_code == 130 and _snapshot(out) == old
    assert [p.name for p in tmp_path.iterdir()] == ["set"]      # no temporary directory left
    monkeypatch.undo()
    assert run("vectors", *SET, "--n", "30", "--seed", "1", "--out", str(out)).exit_code == 0
    assert not (out / "hit_miss.txt").exists()
    assert json.loads((out / "manifest.json").read_text())["counts"]["n"] == 30


def test_check_refuses_a_set_mixed_from_two_runs(tmp_path):
    """New stimulus beside an old manifest (what in-place writing used to leave) is refused
    by the manifest's hashes; the intact set passes."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert run("vectors", *SET, "--n", "20", "--out", str(a)).exit_code == 0
    assert run("vectors", *SET, "--n", "20", "--seed", "5", "--out", str(b)).exit_code == 0
    assert run("check", str(a), *SET, "--algorithm", "interval").exit_code in (0, 1)
    shutil.copy(b / "inputs.hex", a / "inputs.hex")
    r = run("check", str(a), *SET, "--algorithm", "interval")
    assert r.exit_code == 2 and "inputs.hex: does not match the sha256" in r.output


def test_vector_set_is_streamed_in_batches(tmp_path):
    """iter_vector_set yields batches of at most `batch` vectors whose concatenation is the
    whole set, rows validated with their set-wide numbers."""
    out = tmp_path / "set"
    assert run("vectors", *SET, "--n", "30", "--out", str(out)).exit_code == 0
    doc, batches = rtl.iter_vector_set(out, batch=7)
    parts = list(batches)
    assert [len(p) for p in parts] == [7, 7, 7, 7, 2]
    whole = rtl.read_vector_set(out)[1]
    assert V.Vectors.concat(parts).equals(whole) and len(whole) == doc["counts"]["n"]
    # a bad word in the last batch is reported with its row in the whole set
    lines = (out / "inputs.hex").read_text().splitlines()
    k = [i for i, ln in enumerate(lines) if not ln.startswith("//")][12 * 29 + 1]
    lines[k] = "zz"
    (out / "inputs.hex").write_text("\n".join(lines) + "\n")
    doc["sha256"]["inputs.hex"] = rtl.file_sha256(out / "inputs.hex")
    (out / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(InvalidVectors, match="row 29, field origin.y"):
        list(rtl.iter_vector_set(out, batch=7)[1])


def test_text_vectors_are_streamed_in_batches(tmp_path):
    """iter_load on a text file yields batches; rows keep their file-wide numbers."""
    v = V.generate("hard", 25, 2)
    V.save(tmp_path / "v.txt", v)
    parts = list(V.iter_load(tmp_path / "v.txt", batch=10))
    assert [len(p) for p in parts] == [10, 10, 5] and V.Vectors.concat(parts).equals(v)


def test_vectors_defaults_work_on_their_own_workload(tmp_path):
    """`raabb vectors --mant 7 --exp 8 --n 100 --out d` (the defaults: hard workload,
    FloPoCo words) writes a set; binary64 subnormals are flushed, and the count printed."""
    r = run("vectors", "--mant", "7", "--exp", "8", "--n", "100", "--out", str(tmp_path / "d"))
    assert r.exit_code == 0, r.output
    assert "flushed to zero (--tiny flush)" in r.output


# --- the service ------------------------------------------------------------------------------
def _openssl(*args: str, cwd: pathlib.Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> pathlib.Path:
    """A CA and a server certificate for 127.0.0.1, made now (never committed)."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed (.ci/run installs it)")
    d = tmp_path_factory.mktemp("tls")
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj",
             "/CN=raabb test CA", "-keyout", "ca.key", "-out", "ca.pem", cwd=d)
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=127.0.0.1",
             "-keyout", "server.key", "-out", "server.csr", cwd=d)
    (d / "ext.cnf").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
    _openssl("x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
             "-CAcreateserial", "-days", "1", "-extfile", "ext.cnf", "-out", "server.pem",
             cwd=d)
    (d / "token").write_text("s3cret-token\n")
    (d / "wrong").write_text("not-it\n")
    return d


def test_tls_and_token(certs):
    """Over TLS with the token, calls work; without the token they are UNAUTHENTICATED
    (health stays open); a client that does not trust the CA cannot connect."""
    server, port = create_server("127.0.0.1:0", tls_cert=str(certs / "server.pem"),
                                 tls_key=str(certs / "server.key"), token="s3cret-token")
    server.start(warm_up=False)
    addr = f"127.0.0.1:{port}"
    try:
        with Client(addr, tls_ca=str(certs / "ca.pem"), token_file=str(certs / "token")) as c:
            assert "robust" in c.list_algorithms()
            res = c.check("naive", Format(8, 3), V.generate("uniform", 50, 0))
            assert res.row.n == 50
        with Client(addr, tls_ca=str(certs / "ca.pem"), token_file=str(certs / "wrong")) as c:
            with pytest.raises(RemoteError) as e:
                c.list_algorithms()
            assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
        ch = grpc.secure_channel(addr, grpc.ssl_channel_credentials(
            (certs / "ca.pem").read_bytes()))
        h = health_pb2_grpc.HealthStub(ch)
        assert h.Check(health_pb2.HealthCheckRequest(), timeout=10).status == \
            health_pb2.HealthCheckResponse.SERVING
        with Client(addr, token_file=str(certs / "token")) as c:      # plaintext to TLS
            with pytest.raises(RemoteError):
                c.list_algorithms(deadline=5)
        # the CLI: exit 6 without the token, the same table as locally with it
        r = run("algorithms", "--server", addr, "--tls-ca", str(certs / "ca.pem"))
        assert r.exit_code == 6 and "UNAUTHENTICATED" in r.output
        r = run("algorithms", "--server", addr, "--tls-ca", str(certs / "ca.pem"),
                "--token-file", str(certs / "token"))
        assert r.exit_code == 0 and r.output == run("algorithms").output
    finally:
        server.stop(0)


def test_non_loopback_bind_needs_tls_and_a_token(certs):
    """A non-loopback address is refused without TLS and a token, unless insecure."""
    with pytest.raises(InvalidParameter, match="--host must be a loopback address"):
        create_server("0.0.0.0:0")
    with pytest.raises(InvalidParameter, match="--host"):
        create_server("0.0.0.0:0", tls_cert=str(certs / "server.pem"),
                      tls_key=str(certs / "server.key"))            # TLS but no token
    for kw in ({"insecure": True}, {"tls_cert": str(certs / "server.pem"),
                                    "tls_key": str(certs / "server.key"), "token": "t"}):
        server, port = create_server("0.0.0.0:0", **kw)
        assert port > 0
        server.stop(0)


@pytest.fixture(scope="module")
def plugin_server():
    server, port = create_server("127.0.0.1:0", max_concurrent=2, allow_plugins=True)
    server.start(warm_up=False)
    yield server, f"127.0.0.1:{port}"
    server.stop(0)


@pytest.mark.parametrize(("source", "words"), [
    ("def axis(ar, a):\n    raise KeyError('k')\n", "raised KeyError"),
    ("import sys\n\ndef axis(ar, a):\n    sys.exit(2)\n", "called sys.exit(2)"),
    ("import sys\nsys.exit(0)\n\ndef axis(ar, a):\n    pass\n", "loading it called sys.exit(0)"),
    ("import os\n\ndef axis(ar, a):\n    os._exit(4)\n", "died (exit code 4)"),
])
def test_failing_plugin_over_grpc_is_a_clear_status(plugin_server, source, words):
    """A plug-in that raises, exits or kills its process: INVALID_ARGUMENT naming what it
    did, for Prove and Check; the server keeps serving."""
    _, addr = plugin_server
    stub = pb_grpc.VerifierStub(grpc.insecure_channel(addr))
    alg = pb.Algorithm(plugin=pb.PluginSource(source=source, function="axis", label="p.py"))
    from cli import wire

    calls = [lambda: stub.Prove(pb.ProveRequest(format=pb.Format(exp_bits=5, frac_bits=3),
                                                algorithm=alg,
                                                options=pb.ProveOptions(no_cache=True)),
                                timeout=60),
             lambda: stub.Check(iter([pb.CheckRequest(
                 config=pb.CheckConfig(format=pb.Format(exp_bits=8, frac_bits=3), algorithm=alg),
                 vectors=wire.vectors_to_batch(V.generate("uniform", 10, 0)))]), timeout=60)]
    for call in calls:
        with pytest.raises(grpc.RpcError) as e:
            call()
        assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT, e.value.details()
        assert words in e.value.details() and "p.py" in e.value.details()
    assert stub.ListAlgorithms(pb.ListAlgorithmsRequest(), timeout=10).plugins_allowed


def test_plugin_looping_at_load_cannot_fill_the_server(plugin_server, monkeypatch):
    """Source that loops while loading: the call fails by its deadline, the loading process
    is killed and the slot freed; health is SERVING again right after."""
    _, addr = plugin_server
    monkeypatch.setattr("cli.service.PLUGIN_LOAD_TIMEOUT", 1.0)
    stub = pb_grpc.VerifierStub(grpc.insecure_channel(addr))
    alg = pb.Algorithm(plugin=pb.PluginSource(source=HANG_LOAD, function="axis"))
    for _ in range(3):          # more than max_concurrent: each one frees its slot
        with pytest.raises(grpc.RpcError) as e:
            list(stub.Sweep(pb.SweepRequest(formats=[pb.Format(exp_bits=8, frac_bits=3)],
                                            algorithms=[alg], workload="uniform", n=10),
                            timeout=30))
        assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert "did not finish loading within 1 s" in e.value.details()
    h = health_pb2_grpc.HealthStub(grpc.insecure_channel(addr))
    assert h.Check(health_pb2.HealthCheckRequest(), timeout=5).status == \
        health_pb2.HealthCheckResponse.SERVING


def test_cancelled_sweep_stops_within_a_second():
    """Cancelling a long Sweep frees its slot (the sweep has stopped) within about a second,
    not at the end of its chunk."""
    server, port = create_server("127.0.0.1:0", max_concurrent=1)
    server.start(warm_up=False)
    try:
        stub = pb_grpc.VerifierStub(grpc.insecure_channel(f"127.0.0.1:{port}"))
        stream = stub.Sweep(pb.SweepRequest(
            formats=[pb.Format(exp_bits=8, frac_bits=m) for m in range(1, 24)],
            algorithms=[pb.Algorithm(name="interval")], workload="hard", n=10**8,
            options=pb.SweepOptions(no_skip=True)), timeout=120)
        time.sleep(1.0)
        t0 = time.monotonic()
        stream.cancel()

        def free() -> bool:
            try:
                stub.ListAlgorithms(pb.ListAlgorithmsRequest(), timeout=5)
                return True
            except grpc.RpcError:
                return False

        assert _eventually(free, 10)
        assert time.monotonic() - t0 < 2.5
    finally:
        server.stop(0)


def test_client_calls_have_default_deadlines(plugin_server):
    """Sweep and Check get a deadline by default; a short one ends a long sweep."""
    from cli import client as client_mod
    from raabb.errors import Cancelled

    assert client_mod.SWEEP_DEADLINE and client_mod.CHECK_DEADLINE
    _, addr = plugin_server
    with Client(addr, deadline=0.5) as c:
        t0 = time.monotonic()
        with pytest.raises(Cancelled):
            c.sweep([Format(8, m) for m in range(1, 24)], ["interval"], "hard", 10**8, 0,
                    skip=False)
        assert time.monotonic() - t0 < 5


# --- set-up documents ---------------------------------------------------------------------
def test_readme_plugin_skeleton_runs_as_pasted(tmp_path, monkeypatch):
    """The README's mine.py, pasted into a file, sweeps and gets a verdict from prove."""
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(# mine\.py\n.*?)```", text, re.S).group(1)
    (tmp_path / "mine.py").write_text(code)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path / "cache"))
    r = run("sweep", "--mant", "7", "--exp", "8", "--algorithm", "mine.py:my_axis,interval",
            "--n", "3000")
    assert r.exit_code == 0, r.output
    r = run("prove", "--mant", "3", "--exp", "5", "--algorithm", "mine.py:my_axis",
            "--crosscheck", "0", "--timeout", "60")
    assert r.exit_code in (0, 1, 3), r.output
    assert re.search(r"verdict: (PROVED|COUNTEREXAMPLE|UNKNOWN)", r.output)


def test_license_is_an_spdx_string():
    """project.license is an SPDX expression (a table is deprecated by setuptools)."""
    import tomllib

    doc = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert doc["project"]["license"] == "MIT"


def test_hardware_ci_readme_does_not_pip_install_from_pypi():
    """raabb is not on PyPI: the example says how to install it from git or a wheel."""
    text = (ROOT / "examples" / "hardware-ci" / "README.md").read_text()
    assert "pip install raabb " not in text and "git+" in text and ".whl" in text


def test_proved_with_unfinished_crosschecks_says_that_is_expected():
    """The text of a PROVED verdict with an unfinished cross-check says it is expected,
    and contract: weak is explained where it is printed."""
    from cli.cmd_prove import render_verdict
    from proofs.prover import LemmaResult, Verdict
    from raabb.formats import Semantics

    v = Verdict("proved", "robust", Format(8, 7), Semantics(), Format(11, 52), 1.0,
                [LemmaResult("X[miss]", "-", "unknown", 2.0, "bit-precise", "timeout")],
                "weak", route="r")
    text = render_verdict(v)
    assert "That is expected and does not weaken the verdict" in text
    assert "contract weak:" in text and "NaN t-value on an axis is allowed" in text


def test_serve_exits_on_sigterm_while_a_plugin_hangs(tmp_path):
    """`raabb serve --allow-plugins` running a Sweep whose plug-in never returns: SIGTERM
    ends the process after the grace period (the plug-in's process is killed), and no
    process of it is left."""
    proc = subprocess.Popen([*RAABB, "serve", "--port", "0", "--allow-plugins", "--grace", "1",
                             "--drain-delay", "0.1"], stderr=subprocess.PIPE, text=True,
                            env=_env(tmp_path), cwd=tmp_path)
    try:
        addr = None
        for line in proc.stderr:
            m = re.search(r"listening on (\S+)", line)
            if m:
                addr = m.group(1)
                break
        assert addr, "the server did not start"
        stub = pb_grpc.VerifierStub(grpc.insecure_channel(addr))
        alg = pb.Algorithm(plugin=pb.PluginSource(source=HANG_AXIS, function="axis"))
        fut = stub.Sweep(pb.SweepRequest(formats=[pb.Format(exp_bits=8, frac_bits=3)],
                                         algorithms=[alg], workload="uniform", n=100))
        kids: set[int] = set()
        assert _eventually(lambda: len(kids | _descendants(proc.pid)) >= 3
                           and bool(kids.update(_descendants(proc.pid))) is False, 30)
        time.sleep(1.0)
        kids |= _descendants(proc.pid)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0
        assert time.monotonic() - t0 < 15
        with pytest.raises(grpc.RpcError):
            list(fut)
        assert _eventually(lambda: not any(_alive(k) for k in kids), 10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
