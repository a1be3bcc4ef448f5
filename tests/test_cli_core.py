"""`raabb sweep`, `raabb check` and `raabb algorithms` through click's CliRunner."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from click.testing import CliRunner

from cli.main import main
from raabb import vectors as V

from tests.cases import CASES


def run(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_algorithms_lists_the_builtins():
    """`raabb algorithms` prints each built-in with its summary."""
    r = run("algorithms")
    assert r.exit_code == 0 and "interval " in r.output and "naive " in r.output


def test_sweep_text_table():
    """The default output is a table with one row per format and algorithm."""
    r = run("sweep", "--mant", "1,10", "--exp", "11", "--algorithm", "interval,naive",
            "--n", "4000")
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    assert lines[0].startswith("workload uniform, n = 4000, seed 0")
    assert "false-hit rate [95% CI]" in lines[1]
    assert sum(1 for ln in lines if ln.startswith(("interval ", "naive "))) == 4
    assert "18/6/18" in r.output and "12016" in r.output          # ops and the RTL's LUTs


def test_sweep_json_is_the_documented_object():
    """--json prints the raabb.sweep/1 object with the run's parameters and rows."""
    r = run("sweep", "--mant", "3..5", "--exp", "8", "--algorithm", "naive", "--n", "3000",
            "--seed", "7", "--subnormals", "ftz", "--nan-minmax", "propagate", "--json")
    assert r.exit_code == 0
    doc = json.loads(r.output)
    assert doc["schema"] == "raabb.sweep/1" and doc["n"] == 3000 and doc["seed"] == 7
    assert doc["semantics"]["nan_minmax"] == "propagate" and doc["workload"] == "uniform"
    assert [(x["frac_bits"], x["subnormals"]) for x in doc["rows"]] == [(3, "ftz"), (4, "ftz"),
                                                                         (5, "ftz")]
    assert all(x["true_hits"] + x["true_misses"] == 3000 for x in doc["rows"])


def test_sweep_csv_and_no_skip_agree():
    """--csv prints the row fields; --no-skip gives the same counts."""
    args = ["sweep", "--mant", "1..6", "--algorithm", "interval", "--n", "3000", "--csv"]
    a = list(csv.DictReader(io.StringIO(run(*args).output)))
    b = list(csv.DictReader(io.StringIO(run(*args, "--no-skip").output)))
    assert len(a) == 6 and "false_hit_rate_lo" in a[0]
    keys = ("false_hits", "false_misses", "true_hits", "false_hit_rate")
    assert [[x[k] for k in keys] for x in a] == [[x[k] for k in keys] for x in b]


def test_sweep_jobs_do_not_change_the_numbers():
    """--jobs 2 prints the same rows as --jobs 1."""
    args = ["sweep", "--mant", "2,4", "--workload", "hard", "--algorithm", "naive",
            "--n", "20000", "--json", "--chunk", "6000"]
    rows = [[{k: v for k, v in x.items() if k not in ("seconds", "tests_per_second")}
             for x in json.loads(run(*args, "--jobs", j).output)["rows"]] for j in ("1", "2")]
    assert rows[0] == rows[1]


def test_sweep_no_progress_bar_off_a_terminal():
    """Without a terminal on stderr there is no progress bar."""
    r = CliRunner().invoke(main, ["sweep", "--mant", "4", "--n", "2000"])
    assert r.exit_code == 0 and "vec/s" not in r.output and "%|" not in r.output


def test_sweep_plot_and_false_miss_replay(tmp_path):
    """--plot writes a PNG; --save-false-misses writes vectors `raabb check` replays."""
    png, fm = tmp_path / "p.png", tmp_path / "fm.npz"
    r = run("sweep", "--mant", "1..4", "--algorithm", "naive,interval", "--n", "20000",
            "--plot", str(png), "--save-false-misses", str(fm))
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "false misses in 4 rows" in r.output
    saved = V.load(fm)
    with np.load(fm) as f:
        z = dict(f)
    first = z["row"] == 0          # naive at M = 1
    c = run("check", str(fm), "--mant", "1", "--algorithm", "naive", "--json")
    assert c.exit_code == 1        # check fails on false misses
    doc = json.loads(c.output)
    miss_rows = {m["row"] for m in doc["false_miss_rows"]}
    assert set(np.flatnonzero(first)) <= miss_rows and doc["n"] == len(saved)


def _write_case_file(tmp_path, suffix: str):
    case = next(c for c in CASES if c.name == "naive-m1-corner-graze-rne-shrinks-box")
    v = V.Vectors.concat([V.generate("uniform", 20, 3), case.vectors(),
                          V.generate("uniform", 5, 4)])
    path = tmp_path / f"v{suffix}"
    V.save(path, v)
    return path, v


@pytest.mark.parametrize("suffix", [".txt", ".npz"])
def test_check_prints_counts_and_false_misses(tmp_path, suffix):
    """check prints a row of counts and each false miss with its row index and hex vector."""
    path, v = _write_case_file(tmp_path, suffix)
    res = tmp_path / "out.npz"
    r = run("check", str(path), "--mant", "1", "--exp", "11", "--algorithm", "naive",
            "--results", str(res))
    assert r.exit_code == 1, r.output
    assert "false misses (row:" in r.output
    assert "  20: -0x1.0000000000000p+3 0x1.6000000000000p+3" in r.output
    with np.load(res) as f:
        z = dict(f)
    assert z["exact"].dtype == bool and z["hit"].shape == (len(v),)
    assert z["exact"][20] and not z["hit"][20]
    ok = run("check", str(path), "--mant", "1", "--algorithm", "interval")
    assert ok.exit_code == 0 and "no false misses" in ok.output


def test_check_json_counts(tmp_path):
    """check --json carries the row's counts and the false-miss rows."""
    V.save(tmp_path / "v.hex", V.generate("uniform", 3000, 1))
    r = run("check", str(tmp_path / "v.hex"), "--mant", "2", "--algorithm", "naive", "--json")
    doc = json.loads(r.output)
    assert doc["schema"] == "raabb.check/1" and doc["n"] == 3000
    assert doc["false_misses"] == len(doc["false_miss_rows"]) > 0 and r.exit_code == 1
    assert set(doc["false_miss_rows"][0]) == {"row", "origin", "inv_dir", "box_min", "box_max",
                                             "parallel"}


BAD = [
    (["sweep", "--mant", "0..3"], "--mant must be in 1..52; got 0"),
    (["sweep", "--mant", "53"], "--mant must be in 1..52"),
    (["sweep", "--exp", "1"], "--exp must be in 2..11; got 1"),
    (["sweep", "--exp", "x"], "--exp must be integers"),
    (["sweep", "--algorithm", "fast"], "--algorithm must be one of naive, interval"),
    (["sweep", "--algorithm", "nope.py:f"], "plug-in file 'nope.py' does not exist"),
    (["sweep", "--workload", "scenes"], "--workload must be one of uniform, raabb, hard"),
    (["sweep", "--n", "0"], "--n must be an integer in 1..1e11; got '0'"),
    (["sweep", "--n", "1e12"], "--n must be an integer in 1..1e11"),
    (["sweep", "--n", "ten"], "--n must be an integer"),
    (["sweep", "--seed", "-1"], "--seed must be an integer in 0..2^64-1"),
    (["sweep", "--jobs", "0"], "--jobs must be an integer in 1..1024"),
    (["sweep", "--subnormals", "daz"], "--subnormals must be one of ieee, ftz, flopoco"),
    (["sweep", "--convert", "phase1"], "--subnormals must be ftz or flopoco with --convert phase1"),
    (["sweep", "--datapath", "flopoco", "--ftz-convert", "directed"],
     "--ftz-convert must be zero with --convert phase1"),
    (["prove", "--mant", "3", "--exp", "5", "--convert", "phase1"],
     "--subnormals must be ftz or flopoco with --convert phase1"),
    (["sweep", "--json", "--csv"], "--json/--csv must be at most one of them"),
    (["sweep", "--plot", "out.pdf"], "--plot must be a file name ending in .png"),
    (["check", "missing.npz", "--mant", "3"], "missing.npz: no such file"),
    (["check", "v.csv", "--mant", "3"], "vector file must be a name ending in .npz, .txt or .hex"),
    (["check", "x.npz", "--mant", "60"], "--mant must be an integer in 1..52; got '60'"),
    (["check", "x.npz", "--mant", "3", "--algorithm", "a,b"], "--algorithm must be one of"),
]


@pytest.mark.parametrize("args,message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2(args, message):
    """Bad input prints one `Error:` line naming the parameter and range, and exits 2."""
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    out = r.output.strip()
    assert out.startswith("Error: ") and "\n" not in out and message in out
    assert "Traceback" not in r.output


def test_malformed_vector_file_names_row_and_field(tmp_path):
    """A bad vector file is a one-line error naming the file, row and field, exit 2."""
    path = tmp_path / "bad.txt"
    V.save(path, V.generate("uniform", 4, 0))
    lines = path.read_text().splitlines()
    lines[3] = lines[3].replace("0x", "nan ", 1).split(" ", 1)[0] + " " + lines[3].split(" ", 1)[1]
    path.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(main, ["check", str(path), "--mant", "3"])
    assert r.exit_code == 2
    assert r.output.startswith(f"Error: {path}, row 2, field origin.x:")


def test_datapath_preset_fills_the_options_not_given():
    """--datapath flopoco sets FloPoCo's range, overflow, converter and zero signs; an option
    given explicitly wins over the preset; both are printed with the result."""
    r = run("sweep", "--mant", "4", "--exp", "11", "--datapath", "flopoco", "--n", "3000",
            "--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert doc["rows"][0]["subnormals"] == "flopoco"
    assert doc["semantics"] | {} == {"nan_minmax": "ignore", "zero_times_inf": "nan",
                                     "ftz_convert": "zero", "ftz_ops": "zero", "overflow": "inf",
                                     "convert": "phase1", "zero_sign": "rne"}
    r = run("sweep", "--mant", "4", "--exp", "11", "--datapath", "flopoco", "--convert", "ieee",
            "--subnormals", "ftz", "--n", "3000", "--json")
    doc = json.loads(r.output)
    assert doc["rows"][0]["subnormals"] == "ftz" and doc["semantics"]["convert"] == "ieee"
    assert doc["semantics"]["overflow"] == "inf"
    text = run("sweep", "--mant", "4", "--exp", "11", "--datapath", "flopoco", "--n", "3000").output
    assert "converters: phase 1 as built" in text and "E11M4-flopoco" in text


def test_flopoco_sweep_skipping_gives_the_same_counts():
    """Width skipping is exact under FloPoCo's datapath too (its bound is sound there)."""
    args = ["sweep", "--mant", "1..8", "--exp", "11", "--datapath", "flopoco", "--algorithm",
            "interval", "--workload", "hard", "--n", "3000", "--csv"]
    a = list(csv.DictReader(io.StringIO(run(*args).output)))
    b = list(csv.DictReader(io.StringIO(run(*args, "--no-skip").output)))
    keys = ("false_hits", "false_misses", "true_hits")
    assert [[r[k] for k in keys] for r in a] == [[r[k] for k in keys] for r in b]
    assert int(a[-1]["emulated"]) < 3000
