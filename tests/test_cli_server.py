"""The CLI's --server mode prints what the local command prints."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from cli.main import main
from cli.service import create_server


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A real server on a free loopback port, sharing this module's proof cache."""
    cache = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAABB_CACHE", str(cache))
        server, port = create_server("127.0.0.1:0", max_concurrent=4)
        server.start()
        yield f"127.0.0.1:{port}"
        server.stop(0)


def _normalise(text: str) -> str:
    """Drop what differs between two runs of one proof: timings and the cache marker."""
    text = re.sub(r"\d+\.\d+ s", "T s", text)
    text = re.sub(r"\d(\.\d+)?e\+\d+", "RATE", text)   # tests/s (false-hit rates are < 1)
    # a table column is as wide as its widest cell, and tests/s varies in width
    # ("9.87e+05" or "1.2e+06"; a clean-clone run met both): compare up to padding
    text = re.sub(r"-{2,}", "--", re.sub(r" {2,}", "  ", text))
    return text.replace(", cached", "")


def test_prove_over_the_server_prints_what_the_local_command_prints(served):
    """`raabb prove --server` gives the same verdict text and exit code as locally."""
    args = ["prove", "--mant", "5", "--exp", "5", "--algorithm", "naive", "--crosscheck", "0"]
    local = CliRunner().invoke(main, args)
    remote = CliRunner().invoke(main, args + ["--server", served])
    assert local.exit_code == remote.exit_code == 1, (local.output, remote.output)
    assert _normalise(local.output) == _normalise(remote.output)


def test_prove_over_the_server_keeps_local_errors_local(served):
    """Bad input is rejected with exit 2 before any call; --export-smt2 is local-only."""
    r = CliRunner().invoke(main, ["prove", "--mant", "0", "--server", served])
    assert r.exit_code == 2 and "--mant must be in 1..52" in r.output
    r = CliRunner().invoke(main, ["prove", "--mant", "3", "--export-smt2", "/tmp/x",
                                  "--server", served])
    assert r.exit_code == 2 and "--export-smt2" in r.output


def test_sweep_over_the_server_prints_the_local_table(served):
    """`raabb sweep --server` prints the same table rows as the local sweep."""
    args = ["sweep", "--mant", "2,7", "--exp", "8", "--algorithm", "naive,robust", "--n", "3000"]
    local = CliRunner().invoke(main, args + ["--json"])
    remote = CliRunner().invoke(main, args + ["--json", "--server", served])
    assert local.exit_code == remote.exit_code == 0, remote.output
    import json

    strip = ("seconds", "tests_per_second")
    rows = [[{k: v for k, v in r.items() if k not in strip} for r in json.loads(x.output)["rows"]]
            for x in (local, remote)]
    assert rows[0] == rows[1]


def test_check_over_the_server_gives_the_local_counts(served, tmp_path):
    """`raabb check --server` counts and lists false misses as the local check does."""
    from raabb.vectors import generate, save

    path = tmp_path / "v.npz"
    save(path, generate("uniform", 2000, 1))
    args = ["check", str(path), "--mant", "1", "--exp", "8", "--algorithm", "naive"]
    local = CliRunner().invoke(main, args)
    remote = CliRunner().invoke(main, args + ["--server", served])
    assert local.exit_code == remote.exit_code
    assert _normalise(local.output) == _normalise(remote.output)


def test_algorithms_over_the_server(served):
    """`raabb algorithms --server` lists the server's built-ins."""
    local = CliRunner().invoke(main, ["algorithms"])
    remote = CliRunner().invoke(main, ["algorithms", "--server", served])
    assert remote.exit_code == 0 and remote.output == local.output
