"""Vector files, validation and the seeded workloads (raabb/vectors.py)."""

from __future__ import annotations

import gmpy2
import numpy as np
import pytest

from raabb import vectors as V
from raabb.errors import InvalidParameter, InvalidVectors


def _sample() -> V.Vectors:
    """A few vectors with the awkward bits: signed zeros, subnormals, huge values, flags."""
    return V.Vectors.from_rows([
        {"origin": [-0.0, 0.0, 5e-324], "inv_dir": [1.0, -0.0, np.inf],
         "box_min": [-1.0, -0.0, -2.0], "box_max": [1.0, 0.0, 2.0],
         "parallel": [False, True, True]},
        {"origin": [1e308, -1e-310, 0.1], "inv_dir": [-3.0, 2.0**-1074, -1e300],
         "box_min": [-1e308, -1.0, 0.1], "box_max": [1.7e308, -1e-310, 0.1],
         "parallel": [False, False, False]},
    ])


@pytest.mark.parametrize("suffix", [".npz", ".txt", ".hex"])
def test_file_round_trip_is_bit_exact(tmp_path, suffix):
    """save then load gives the same bits, signed zeros and subnormals included."""
    v = _sample()
    path = tmp_path / f"v{suffix}"
    V.save(path, v)
    back = V.load(path)
    assert back.equals(v)
    assert np.signbit(back.origin[0, 0]) and not np.signbit(back.origin[0, 1])


def test_text_form_allows_comments_and_blank_lines(tmp_path):
    """Comment lines, trailing comments and blank lines are not vectors."""
    path = tmp_path / "v.txt"
    path.write_text("# a header\n\n0x0p+0 0x0p+0 0x0p+0  0x1p+0 0x1p+0 0x1p+0  "
                    "0x1p+0 -0x1p+0 -0x1p+0"
                    "  0x1p+1 0x1p+0 0x1p+0  0 0 0  # a hit\n")
    v = V.load(path)
    assert len(v) == 1 and v.row(0)["box_max"] == [2.0, 1.0, 1.0]


def test_empty_text_file_has_no_vectors(tmp_path):
    """A text file of comments only loads as zero vectors."""
    path = tmp_path / "v.txt"
    path.write_text("# nothing\n")
    assert len(V.load(path)) == 0


def _text_line(**override) -> str:
    fields = {"origin": ["0x0p+0"] * 3, "inv_dir": ["0x1p+0"] * 3, "box_min": ["-0x1p+0"] * 3,
              "box_max": ["0x1p+0"] * 3, "parallel": ["0"] * 3}
    fields.update(override)
    return " ".join(fields["origin"] + fields["inv_dir"] + fields["box_min"] + fields["box_max"]
                    + fields["parallel"])


GOOD = _text_line()

BAD_TEXT = [
    # (name, the bad line, expected field, words in the message)
    ("nan", _text_line(box_min=["-0x1p+0", "nan", "-0x1p+0"]), "box_min.y", "NaN"),
    ("inf-origin", _text_line(origin=["0x0p+0", "0x0p+0", "-inf"]), "origin.z", "infinite"),
    ("min-above-max", _text_line(box_min=["0x1p+1", "-0x1p+0", "-0x1p+0"]), "box_min.x", ">"),
    ("zero-inv", _text_line(inv_dir=["0x1p+0", "0x0p+0", "0x1p+0"]), "inv_dir.y", "non-zero"),
    ("inf-inv", _text_line(inv_dir=["inf", "0x1p+0", "0x1p+0"]), "inv_dir.x", "non-zero"),
    ("truncated", GOOD.rsplit(" ", 4)[0], "box_max.z", "11 fields"),
    ("decimal", _text_line(origin=["0.5", "0x0p+0", "0x0p+0"]), "origin.x", "not a hex float"),
    ("garbage", _text_line(inv_dir=["0x1p+0", "0x1p+0", "0xzz"]), "inv_dir.z", "not a hex float"),
    ("flag", _text_line(parallel=["0", "2", "0"]), "parallel.y", "0 or 1"),
]


@pytest.mark.parametrize("name,line,field,words", BAD_TEXT, ids=[b[0] for b in BAD_TEXT])
def test_bad_text_file_names_file_row_and_field(tmp_path, name, line, field, words):
    """A bad vector in a text file raises InvalidVectors naming the file, row and field."""
    path = tmp_path / "v.txt"
    path.write_text(f"# header\n{GOOD}\n{GOOD}\n{line}\n{GOOD}\n")
    with pytest.raises(InvalidVectors) as e:
        V.load(path)
    assert e.value.row == 2 and e.value.field == field
    assert str(path) in str(e.value) and "row 2" in str(e.value) and words in str(e.value)


def test_parallel_axis_may_carry_any_non_nan_inv_dir(tmp_path):
    """inv_dir 0 or inf is valid on an axis whose parallel flag is set."""
    path = tmp_path / "v.txt"
    line = _text_line(inv_dir=["0x0p+0", "inf", "0x1p+0"], parallel=["1", "1", "0"])
    path.write_text(line + "\n")
    assert len(V.load(path)) == 1


def _npz(path, **arrays):
    base = {"origin": np.zeros((3, 3)), "inv_dir": np.ones((3, 3)), "box_min": -np.ones((3, 3)),
            "box_max": np.ones((3, 3)), "parallel": np.zeros((3, 3), bool)}
    base.update(arrays)
    np.savez(path, **{k: v for k, v in base.items() if v is not None})


BAD_NPZ = [
    ("missing", {"box_max": None}, None, "box_max", "missing"),
    ("shape", {"origin": np.zeros((3, 2))}, None, "origin", "shape"),
    ("dtype", {"inv_dir": np.ones((3, 3), np.float32)}, None, "inv_dir", "dtype"),
    ("flag-dtype", {"parallel": np.zeros((3, 3), np.uint8)}, None, "parallel", "dtype"),
    ("rows", {"box_min": -np.ones((4, 3))}, None, "box_min", "rows"),
    ("nan", {"origin": np.array([[0, 0, 0], [0, 0, 0], [0, np.nan, 0.0]])}, 2, "origin.y", "NaN"),
    ("order", {"box_max": np.array([[1, 1, 1.0], [1, -2, 1], [1, 1, 1]])}, 1, "box_min.y", ">"),
]


@pytest.mark.parametrize("name,arrays,row,field,words", BAD_NPZ, ids=[b[0] for b in BAD_NPZ])
def test_bad_npz_names_file_row_and_field(tmp_path, name, arrays, row, field, words):
    """A malformed .npz raises InvalidVectors naming the array (and row where there is one)."""
    path = tmp_path / "v.npz"
    _npz(path, **arrays)
    with pytest.raises(InvalidVectors) as e:
        V.load(path)
    assert e.value.row == row and e.value.field == field and words in str(e.value)
    assert str(path) in str(e.value)


def test_truncated_npz_is_reported(tmp_path):
    """A cut-off .npz archive is a clear error, not a traceback from numpy."""
    path = tmp_path / "v.npz"
    _npz(path)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(InvalidVectors, match="npz"):
        V.load(path)


def test_missing_file_and_unknown_suffix():
    """A missing file and an unknown suffix are clear errors."""
    with pytest.raises(InvalidVectors, match="no such file"):
        V.load("/nonexistent/v.npz")
    with pytest.raises(InvalidParameter, match=r"\.npz, \.txt or \.hex"):
        V.load("v.csv")


def test_validate_reports_the_lowest_bad_row_and_counts_the_rest():
    """validate() names the first bad row and says how many more are bad."""
    v = V.generate("uniform", 10, 0)
    v.box_min[7, 2] = np.nan
    v.inv_dir[4, 0] = 0.0
    with pytest.raises(InvalidVectors) as e:
        v.validate("mem")
    assert e.value.row == 4 and e.value.field == "inv_dir.x"
    assert "1 more invalid row" in str(e.value)


# --- workloads ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(V.WORKLOADS))
def test_workloads_are_valid_and_deterministic(name):
    """Each workload's vectors pass validation and are the same for the same seed."""
    a = V.generate(name, 3000, 5)
    a.validate(name)
    assert a.equals(V.generate(name, 3000, 5))
    assert not a.equals(V.generate(name, 3000, 6))


@pytest.mark.parametrize("name", list(V.WORKLOADS))
def test_shards_do_not_depend_on_how_the_stream_is_split(name):
    """Vectors i..j are the same whether generated alone, by chunks, or from a later shard."""
    s = V.SHARD_SIZE
    whole = V.generate(name, s + 500, 1)
    assert V.generate(name, 10, 1).equals(whole[:10])
    assert V.generate(name, 500, 1, shard=1).equals(whole[s:])
    parts = list(V.iter_chunks(name, s + 500, 1, chunk=7000))
    assert [len(p) for p in parts][-1] == (s + 500) % 7000
    assert V.Vectors.concat(parts).equals(whole)


def test_uniform_boxes_stay_inside_the_unit_cube():
    """uniform: box min in [-1, 1), box max = min + extent <= 1, extent > 0 up to rounding."""
    v = V.generate("uniform", 20000, 2)
    assert (v.box_min >= -1).all() and (v.box_max <= 1).all() and (v.box_max >= v.box_min).all()
    assert (np.abs(v.origin) <= 1).all() and (np.abs(v.inv_dir) >= 1).all()
    assert ((v.box_max - v.box_min) > 0.9).any()


def test_raabb_workload_has_random_fraction_bits_and_fitting_boxes():
    """raabb: values carry 52 random fraction bits; boxes fit below 1."""
    v = V.generate("raabb", 20000, 3)
    low = v.origin.view(np.uint64) & np.uint64(0xFF)
    assert len(np.unique(low)) > 200                  # uniform draws alone end in zeros
    assert (v.box_max <= 1).all() and (v.box_max > v.box_min).all()
    assert (np.abs(v.origin) < 1).all()


def test_recip_up_is_one_over_d_rounded_up():
    """recip_up(d) equals gmpy2's binary64 division rounded toward +inf, also at the extremes."""
    rng = np.random.default_rng(11)
    d = np.concatenate([rng.uniform(-1, 1, 20000),
                        np.ldexp(rng.uniform(0.5, 1, 2000), rng.integers(-1074, 1023, 2000))
                        * np.where(rng.random(2000) < 0.5, -1, 1),
                        [1.0, -1.0, 3.0, 2.0**-1022, 5e-324 * 2**52]])
    d = d[d != 0]
    with np.errstate(over="ignore"):
        got = V.recip_up(d)
    ctx = gmpy2.ieee(64)
    ctx.round = gmpy2.RoundUp
    want = np.array([float(ctx.div(1, gmpy2.mpfr(float(x), 53))) for x in d])
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_hard_kinds_trace_every_row_to_its_generator():
    """Every hard row has a sub-generator kind, round-robin in each shard, all kinds present."""
    k = V.kinds("hard", 0, 2 * len(V.HARD_KINDS))
    assert list(k[:len(V.HARD_KINDS)]) == list(V.HARD_KINDS)
    assert V.kinds("uniform", 0, 5) is None
    assert V.kinds("hard", V.SHARD_SIZE, V.SHARD_SIZE + 1)[0] == V.HARD_KINDS[0]


def test_hard_parallel_kind_sets_flags_and_graze_exact_has_exact_ties():
    """The hard workload really contains flagged parallel axes and exactly grazing rays."""
    v = V.generate("hard", 26000, 0)
    k = V.kinds("hard", 0, len(v))
    assert v.parallel[k == "parallel"].any(axis=1).all()
    g = v[np.flatnonzero(k == "graze-edge-exact")]
    t1 = (g.box_min - g.origin) * g.inv_dir
    t2 = (g.box_max - g.origin) * g.inv_dir
    near, far = np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)
    assert (near == far).mean() > 0.3                # ties in exact (dyadic) arithmetic


def test_bad_workload_seed_and_n():
    """Unknown workloads, negative seeds and negative n are clear errors."""
    with pytest.raises(InvalidParameter, match="--workload"):
        V.generate("nope", 1, 0)
    with pytest.raises(InvalidParameter, match="--seed"):
        V.generate("uniform", 1, -1)
    with pytest.raises(InvalidParameter, match="n must"):
        V.generate("uniform", -1, 0)
