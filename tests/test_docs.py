"""The documented JSON fields (docs/json.md) are the ones the commands write."""

from __future__ import annotations

import json
import pathlib
import re

from click.testing import CliRunner

from cli.main import main as cli

DOC = (pathlib.Path(__file__).parent.parent / "docs" / "json.md").read_text()


def _section(title: str) -> str:
    start = DOC.index(title)
    end = DOC.find("\n## ", start + 1)
    return DOC[start:end if end > 0 else None]


def _table_fields(section: str) -> set[str]:
    """Backticked names in the first column of the section's table."""
    names: set[str] = set()
    for line in section.splitlines():
        if line.startswith("| `"):
            names |= set(re.findall(r"`([a-z_]+)`", line.split("|")[1]))
    return names


def test_prove_json_fields_are_the_documented_ones(tmp_path, monkeypatch):
    """Every top-level and counterexample field of raabb.prove/1 is documented, and back."""
    monkeypatch.setenv("RAABB_CACHE", str(tmp_path))
    r = CliRunner().invoke(cli, ["prove", "--mant", "3", "--exp", "5", "--algorithm",
                                 "interval-as-printed", "--crosscheck", "0", "--json"])
    assert r.exit_code == 1, r.output
    doc = json.loads(r.output)
    documented = _table_fields(_section("## `raabb prove --json`"))
    top = set(doc) - {"schema"}
    assert top <= documented, top - documented
    assert documented - top <= {"reason"}            # only on an unknown verdict
    cx = _section("## `raabb prove --json`").split("| `counterexample` |")[1].split("\n")[0]
    assert set(doc["counterexample"]) == set(re.findall(r"`([a-z_]+)`", cx)) - {"counterexample"}
    lemma_line = _section("## `raabb prove --json`").split("| `lemmas` |")[1].split("\n")[0]
    lemma_fields = {f for f in re.findall(r"`([a-z_]+)`", lemma_line) if f in doc["lemmas"][0]}
    assert set(doc["lemmas"][0]) == lemma_fields


def test_sweep_json_row_fields_are_documented():
    """Every field of a raabb.sweep/1 row is named in docs/json.md."""
    r = CliRunner().invoke(cli, ["sweep", "--mant", "3", "--exp", "5", "--algorithm", "interval",
                                 "--n", "2000", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    sweep = _section("## `raabb sweep --json`")
    named = set(re.findall(r"`([a-z0-9_]+)", sweep))
    row = doc["rows"][0]
    missing = {k for k in row if k not in named and not (k.startswith("ops_") and "ops_" in named)}
    assert not missing, missing
    assert set(doc) - {"schema"} <= named
