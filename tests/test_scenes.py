"""Scenes: parser, BVH, two-way traversal, effect analysis, fast path, CLI."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
from click.testing import CliRunner

from raabb import algorithms
from raabb.backends.numpy import NumpyArith
from raabb.arith import Round
from raabb.formats import Format
from raabb.reference import exact_hit_scalar, exact_hits
from raabb.run import decide, decide_scalar
from raabb.scenes import InvalidScene, loads, scene as scene_mod, trace
from raabb.scenes.effects import Ranges, analyse
from raabb.scenes.fastarith import RangeArith
from raabb.vectors import Vectors

#: one thin box (x in [1.30, 1.32]) and a 1x1 camera whose only ray enters it through the
#: x = 1.30 face; at E8M1 round-to-nearest puts both x faces on 1.25 or 1.5 and the naive
#: test misses the box (regression case found by a scan of look_at points)
GRAZE = """
[camera]
position = [0.0, 0.0, 0.0]
look_at = [1.31, 0.55, 10.5]
fov = 10.0
width = 1
height = 1

[materials.grey]
type = "diffuse"

[[objects]]
type = "boxes"
boxes = [[[1.30, 0.2, 10.0], [1.32, 0.6, 11.0]]]
material = "grey"
"""

SMALL_CORNELL = 24


@pytest.fixture(scope="module")
def specular():
    """The mirror-and-glass Cornell box at a small size, its exact reference ray set."""
    sc = scene_mod.load("cornell-specular")
    geo = trace.Geometry.of(sc)
    batches, _ = trace.generate(geo, SMALL_CORNELL, SMALL_CORNELL)
    return geo, batches


def _rays_vectors(geo, rays, ri, ni) -> Vectors:
    return Vectors(rays.origin[ri], rays.inv_dir[ri], geo.bvh.lo[ni], geo.bvh.hi[ni],
                   rays.parallel[ri])


# --- holes --------------------------------------------------------------------------------
def test_naive_loses_the_grazing_hit_and_robust_keeps_it():
    """At E8M1 naive misses the box of the grazing ray (a hole); robust finds its triangle."""
    geo = trace.Geometry.of(loads(GRAZE))
    batches, _ = trace.generate(geo, 1, 1)
    (b,) = batches
    assert b.exact.tri[0] == 9                                # the x = 1.30 face
    fmt = Format(8, 1)
    trace.reduced_pass(geo, batches, trace.ReducedTest(algorithms.get("naive"), fmt))
    assert b.reduced.tri[0] == -1 and not b.reduced.watched[0]
    assert trace.stats(batches)["primary"]["holes"] == 1
    # the lost test is the root's, and the gmpy2 model and the Fraction reference agree
    v = _rays_vectors(geo, b.rays, np.array([0]), np.array([0]))
    hit, _ = decide_scalar(algorithms.get("naive"), fmt, v, 0)
    r = v.row(0)
    assert hit is False
    assert exact_hit_scalar(r["origin"], r["inv_dir"], r["box_min"], r["box_max"], r["parallel"])
    trace.reduced_pass(geo, batches, trace.ReducedTest(algorithms.get("robust"), fmt))
    assert b.reduced.tri[0] == 9 and trace.stats(batches)["primary"]["holes"] == 0
    assert decide_scalar(algorithms.get("robust"), fmt, v, 0)[0] is True


def test_robust_and_interval_have_no_holes_on_every_ray_type(specular):
    """On the mirror-and-glass Cornell box robust and interval lose no hit at any width."""
    geo, batches = specular
    for name in ("robust", "interval"):
        for m in (1, 3, 8):
            trace.reduced_pass(geo, batches, trace.ReducedTest(algorithms.get(name), Format(8, m)))
            st = trace.stats(batches)
            assert set(st) == {"primary", "shadow", "reflection", "refraction"}
            assert all(s["holes"] == 0 and s["false_misses"] == 0 for s in st.values()), name


# --- the scene's box tests are the per-vector model's --------------------------------------
@pytest.mark.parametrize("name,fmt", [("naive", Format(8, 2)), ("robust", Format(8, 3)),
                                      ("interval", Format(5, 4)), ("robust", Format(5, 6, "ftz"))])
def test_traversal_decisions_equal_decide_on_the_same_pairs(specular, name, fmt):
    """Every box test the traversal did equals raabb.run.decide (and, sampled, decide_scalar)."""
    geo, batches = specular
    alg = algorithms.get(name)
    rng = np.random.default_rng(7)
    for b in batches:
        red = trace.traverse(geo, b.rays, trace.ReducedTest(alg, fmt), exact=b.exact,
                             record=True)
        ri = np.concatenate([s[0] for s in red.record])
        ni = np.concatenate([s[1] for s in red.record])
        got = np.concatenate([s[2] for s in red.record])
        assert len(ri) == red.box_tests.sum()
        v = _rays_vectors(geo, b.rays, ri, ni)
        assert np.array_equal(decide(alg, fmt, v), got), b.rays.kind
        # the traversal's exact classification (membership in the exact entered set)
        # equals the reference on the same pairs: false hits and misses are counted right
        ex = exact_hits(v)
        assert (got & ~ex).sum() == red.false_hits.sum()
        assert (~got & ex).sum() == red.false_misses.sum()
        for i in rng.choice(len(v), size=min(6, len(v)), replace=False):
            assert decide_scalar(alg, fmt, v, int(i))[0] == bool(got[i])


def test_exact_traversal_uses_exact_hits_on_every_pair(specular):
    """The exact traversal's entered pairs are exactly the reference's hits among its tests."""
    geo, batches = specular
    b = batches[0]
    ex = trace.traverse(geo, b.rays, record=True)
    ri = np.concatenate([s[0] for s in ex.record])
    ni = np.concatenate([s[1] for s in ex.record])
    got = np.concatenate([s[2] for s in ex.record])
    assert np.array_equal(exact_hits(_rays_vectors(geo, b.rays, ri, ni)), got)
    assert np.array_equal(np.sort(ri[got] * geo.bvh.n_nodes + ni[got]), ex.keys)


# --- the fast path --------------------------------------------------------------------------
@pytest.mark.parametrize("name,fmt", [("robust", Format(8, 7)), ("interval", Format(8, 1)),
                                      ("naive", Format(11, 23)), ("interval", Format(11, 30)),
                                      ("naive", Format(8, 7, "ftz")), ("interval", Format(6, 4))])
def test_fast_path_equals_full_path_on_scene_batches(specular, name, fmt):
    """Where the analysis allows RangeArith, its t_min/t_max and decisions equal NumpyArith's."""
    from raabb.arith import fold

    geo, batches = specular
    alg = algorithms.get(name)
    used = 0
    for b in batches:
        test = trace.ReducedTest(alg, fmt)
        plan = test.plan(geo, b.rays)
        if not plan["fast_ok"]:
            continue
        used += 1
        keep = ~plan["has_par"]
        rays = b.rays.take(keep)
        ri = np.repeat(np.arange(len(rays)), geo.bvh.n_nodes)
        ni = np.tile(np.arange(geo.bvh.n_nodes), len(rays))
        outs = []
        for ar in (RangeArith(fmt), NumpyArith(fmt)):
            v = _rays_vectors(geo, rays, ri, ni)
            from raabb.arith import ray_box
            ray, box = ray_box(ar, tuple(v.origin.T), tuple(v.inv_dir.T), tuple(v.box_min.T),
                               tuple(v.box_max.T), tuple(v.parallel.T))
            t_min, t_max, miss = fold(ar, alg.slabs(ar, ray, box))
            outs.append((t_min.a.view(np.int64), t_max.a.view(np.int64),
                         ar.to_numpy(alg.intersects(ar, ray, box))))
        for x, y in zip(*outs):
            assert np.array_equal(np.broadcast_to(x, y.shape), y)
        fast = trace.traverse(geo, b.rays, trace.ReducedTest(alg, fmt), exact=b.exact)
        full = trace.traverse(geo, b.rays, trace.ReducedTest(alg, fmt, fast=False), exact=b.exact)
        for f in ("box_tests", "visits", "tri_tests", "tri", "false_hits", "false_misses"):
            assert np.array_equal(getattr(fast, f), getattr(full, f)), f
    assert used


def _domain(rng, fmt, n, lo_exp, hi_exp):
    """Values of ``fmt`` with log-uniform magnitudes in [2^lo_exp, 2^hi_exp), random signs,
    some zeros, and grid-adjacent pairs (a, a +- ulp) for cancellation."""
    e = rng.uniform(lo_exp, hi_exp, n)
    x = np.ldexp(rng.uniform(1, 2, n), np.floor(e).astype(int)) * rng.choice([-1.0, 1.0], n)
    x = NumpyArith(fmt).convert(NumpyArith(fmt).input(x), rnd=Round.NEAREST).a
    x[rng.random(n) < 0.05] = 0.0
    return x


@pytest.mark.parametrize("fmt", [Format(5, 3), Format(5, 10), Format(8, 1), Format(8, 7),
                                 Format(8, 23), Format(8, 25), Format(8, 26), Format(11, 30),
                                 Format(11, 52), Format(6, 4, "ftz")])
def test_range_arith_ops_are_bit_exact_inside_their_domain(fmt):
    """RangeArith's convert, sub and mul equal NumpyArith's bit for bit on in-domain operands."""
    rng = np.random.default_rng(fmt.exp_bits * 100 + fmt.frac_bits)
    fast, full = RangeArith(fmt), NumpyArith(fmt, paths="general")
    n = 20000
    emin, emax = fmt.emin, fmt.emax
    if fmt.exp_bits == 11:
        emin, emax = -480, 480                              # Dekker's domain
    raw = np.ldexp(rng.uniform(1, 2, n), rng.integers(emin + 1, emax - 1, n)) * \
        rng.choice([-1.0, 1.0], n)
    raw[::17] = 0.0
    raw[1::17] = -0.0
    for rnd in Round:
        a, b = fast.convert(fast.input(raw), rnd=rnd).a, full.convert(full.input(raw), rnd=rnd).a
        assert np.array_equal(a.view(np.int64), b.view(np.int64)), rnd
    # sub: magnitudes >= 2^(emin + M + 1), so a non-zero difference is >= 2^emin
    x = _domain(rng, fmt, n, emin + fmt.frac_bits + 1, emax - 2)
    y = np.where(rng.random(n) < 0.3, np.nextafter(x, np.inf), _domain(rng, fmt, n,
                 emin + fmt.frac_bits + 1, emax - 2))
    y = full.convert(full.input(y), rnd=Round.UP).a
    # mul: magnitudes in [2^(emin/2 + 1), 2^(emax/2 - 1)], so products stay in range
    p = _domain(rng, fmt, n, emin / 2 + 1, emax / 2 - 1)
    q = _domain(rng, fmt, n, emin / 2 + 1, emax / 2 - 1)
    from raabb.backends.numpy import NVal
    for rnd in Round:
        for op, u, v in (("sub", x, y), ("mul", p, q)):
            got = getattr(fast, op)(NVal(u), NVal(v), rnd=rnd).a
            want = getattr(full, op)(NVal(u), NVal(v), rnd=rnd).a
            assert np.array_equal(got.view(np.int64), want.view(np.int64)), (op, rnd)


class _Checked(NumpyArith):
    """NumpyArith that asserts the fast path's precondition on every convert/sub/mul."""

    def _check(self, ins, out):
        for v in ins:
            assert np.isfinite(v).all()
        a = np.abs(out)
        nz = a[a != 0]
        assert np.isfinite(out).all()
        assert (nz >= float(self.fmt.min_normal)).all() and (nz <= 2.0 ** self.fmt.emax).all()
        return out

    def convert(self, x, *, rnd):
        out = super().convert(x, rnd=rnd)
        self._check([x.a], out.a)
        return out

    def sub(self, a, b, *, rnd):
        out = super().sub(a, b, rnd=rnd)
        self._check([a.a, b.a], out.a)
        return out

    def mul(self, a, b, *, rnd):
        out = super().mul(a, b, rnd=rnd)
        self._check([a.a, b.a], out.a)
        return out


def test_effect_analysis_is_sound_where_it_allows_the_fast_path(specular):
    """Where analyse() finds no effect, every intermediate of every box test is finite, zero
    or normal and at most 2^emax -- and where it does find one, the full path is used."""
    from raabb.arith import ray_box

    geo, batches = specular
    n_nodes = geo.bvh.n_nodes
    seen = {True: 0, False: 0}
    for name in ("robust", "interval", "naive"):
        alg = algorithms.get(name)
        for fmt in (Format(8, 3), Format(8, 23), Format(5, 8), Format(6, 2, "ftz")):
            for b in batches:
                has_par = b.rays.parallel.any(axis=1)
                rays = b.rays.take(~has_par)
                a = analyse(alg, fmt, Ranges.of(rays.origin, rays.inv_dir, rays.parallel,
                                                geo.bvh.lo, geo.bvh.hi))
                seen[a.fast] += 1
                if not a.fast:
                    continue
                ri = np.repeat(np.arange(len(rays)), n_nodes)
                ni = np.tile(np.arange(n_nodes), len(rays))
                v = _rays_vectors(geo, rays, ri, ni)
                ar = _Checked(fmt)
                ray, box = ray_box(ar, tuple(v.origin.T), tuple(v.inv_dir.T),
                                   tuple(v.box_min.T), tuple(v.box_max.T), tuple(v.parallel.T))
                alg.intersects(ar, ray, box)
    assert seen[True] and seen[False]


def test_analysis_names_each_effect_it_finds():
    """Tiny inverse directions underflow, huge ones overflow, an origin on a plane meets inf."""
    alg = algorithms.get("interval")
    o = np.array([[1.0, 2.0, 3.0]])
    lo = np.array([[0.0, 0.0, 0.0]])
    hi = np.array([[4.0, 4.0, 4.0]])
    par = np.zeros((1, 3), bool)
    fmt = Format(5, 4)
    tiny = analyse(alg, fmt, Ranges.of(o, np.array([[1e-9, 1.0, 1.0]]), par, lo, hi))
    assert "subnormals" in tiny.effects and not tiny.fast
    big = analyse(alg, fmt, Ranges.of(o, np.array([[1e6, 1.0, 1.0]]), par, lo, hi))
    assert "reciprocal overflow" in big.effects and "NaN from 0*inf" not in big.effects
    # an origin on the slab plane (x = 4 = box max) lets sub2 be 0: 0 * inf
    on = analyse(alg, fmt, Ranges.of(np.array([[4.0, 2.0, 3.0]]), np.array([[1e6, 1.0, 1.0]]),
                                     par, lo, hi))
    assert {"reciprocal overflow", "NaN from 0*inf", "non-finite operand"} <= set(on.effects)
    ftz = analyse(alg, Format(5, 4, "ftz"), Ranges.of(o, np.array([[1e-9, 1.0, 1.0]]), par,
                                                      lo, hi))
    assert "flush-to-zero" in ftz.effects
    calm = analyse(alg, fmt, Ranges.of(o, np.array([[0.5, 1.0, 2.0]]), par, lo, hi))
    assert calm.fast and calm.effects == []


# --- BVH ------------------------------------------------------------------------------------
def test_bvh_reaches_every_triangle_once_and_nests_its_boxes():
    """Leaves partition the triangles, each inside its leaf box, each child inside its parent."""
    sc = scene_mod.load("spheres")
    tree = trace.Geometry.of(sc).bvh
    assert np.array_equal(np.sort(tree.order), np.arange(len(sc.triangles)))
    assert tree.count[tree.is_leaf].sum() == len(sc.triangles)
    for k in np.flatnonzero(tree.is_leaf):
        t = sc.triangles[tree.leaf_triangles(k)]
        assert (t.min(axis=(0, 1)) >= tree.lo[k]).all() and (t.max(axis=(0, 1)) <= tree.hi[k]).all()
    inner = np.flatnonzero(~tree.is_leaf)
    for side in (tree.left[inner], tree.right[inner]):
        assert (tree.lo[side] >= tree.lo[inner]).all() and (tree.hi[side] <= tree.hi[inner]).all()


def test_exact_traversal_finds_the_brute_force_nearest_hit():
    """On a small mesh the exact BVH traversal's nearest hit is brute force's over all triangles."""
    sc = scene_mod.load("spheres")
    geo = trace.Geometry.of(sc)
    rays = trace.primary_rays(geo, 32, 20)
    ex = trace.traverse(geo, rays)
    n, t = len(rays), len(sc.triangles)
    t_hit = rays.t_max.copy()
    tri = np.full(n, -1)
    rr = np.repeat(np.arange(n), t)
    tt = np.tile(np.arange(t), n)
    trace._triangles(geo, rays.origin, rays.direction, rays, rr, tt, t_hit, tri)
    assert (tri >= 0).sum() > n // 4
    assert np.array_equal(tri, ex.tri)


# --- the scene file parser -----------------------------------------------------------------
BASE = """
[camera]
position = [0.0, 0.0, -5.0]
look_at = [0.0, 0.0, 0.0]
[materials.m]
type = "diffuse"
"""


@pytest.mark.parametrize("text,match", [
    (BASE + '[[objects]]\ntype = "boxes"\nboxes = [[[0,0,0],[1,1,1]]]\nmaterial = "m"\n'
     "colour = 3\n", r"objects\[0\]\.colour must be absent \(unknown key; allowed: type, boxes"),
    (BASE + '[[objects]]\ntype = "spheres"\ncount = 3\nmin = [0,0,0]\nmax = [1,1,1]\n'
     'material = "m"\n', r"objects\[0\]\.radius must be given \(a required field is missing"),
    (BASE + '[[objects]]\ntype = "spheres"\ncount = 3\nradius = [2.0, 1.0]\nmin = [0,0,0]\n'
     'max = [1,1,1]\nmaterial = "m"\n', r"objects\[0\]\.radius must be two numbers .*lo <= hi"),
    (BASE + '[[objects]]\ntype = "spheres"\ncount = -2\nradius = [1.0, 2.0]\nmin = [0,0,0]\n'
     'max = [1,1,1]\nmaterial = "m"\n', r"objects\[0\]\.count must be an integer in 1\.\.100000; got -2"),
    (BASE.replace('[0.0, 0.0, -5.0]', '[0.0, nan, -5.0]') + '[[objects]]\ntype = "boxes"\n'
     'boxes = [[[0,0,0],[1,1,1]]]\nmaterial = "m"\n', r"camera\.position\[1\] must be a finite number"),
    (BASE + '[[objects]]\ntype = "mesh"\nfile = "no-such.obj"\nmaterial = "m"\n',
     r"objects\[0\]\.file must be an existing mesh file .*no-such\.obj"),
    (BASE + '[[objects]]\ntype = "boxes"\nboxes = [[[0,0,0],[1,1,1]]]\nmaterial = "gold"\n',
     r"objects\[0\]\.material must be a material defined in \[materials\.NAME\] \(defined: m"),
    (BASE + '[[objects]]\ntype = "teapot"\n', r"objects\[0\]\.type must be one of cornell, mesh"),
    (BASE + "[[objects]]\ntype = \n", r"text must be valid TOML; got 'Invalid value \(at line 8"),
    (BASE.replace("[materials.m]", "[materials.m]\nior = 1.5") + '[[objects]]\ntype = "cornell"\n',
     r"materials\.m\.ior must be absent \(unknown key; allowed: type, color, emission"),
    (BASE.replace('type = "diffuse"', 'type = "glass"\nior = 0.5') + '[[objects]]\ntype = "cornell"\n',
     r"materials\.m\.ior must be a finite number in \[1, 10\]; got 0\.5"),
    ('[camera]\nposition = [0.0, 0.0, 0.0]\ndirection = [0.0, 0.0, 1.0]\n',
     r"objects must be given \(a required field is missing"),
    (BASE.replace('look_at = [0.0, 0.0, 0.0]', 'look_at = [0.0, 0.0, -5.0]') +
     '[[objects]]\ntype = "cornell"\n', r"camera\.look_at must be a view direction of non-zero length"),
])
def test_parser_rejects_bad_files_naming_the_place(text, match):
    """Unknown keys, missing fields, bad numbers, missing meshes and unknown names are errors."""
    with pytest.raises(InvalidScene, match=match) as e:
        loads(text, source="bad.toml")
    assert str(e.value).startswith("bad.toml: ")
    assert isinstance(e.value, ValueError)


def test_meshes_load_from_obj_and_ply_relative_to_the_scene(tmp_path):
    """OBJ and PLY meshes load through trimesh, relative to the scene file, with fit."""
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    box.export(tmp_path / "box.obj")
    box.export(tmp_path / "box.ply")
    (tmp_path / "s.toml").write_text(BASE + '''
[[objects]]
type = "mesh"
file = "box.obj"
material = "m"
translate = [0.0, 0.0, 2.0]

[[objects]]
type = "mesh"
file = "box.ply"
material = "m"
fit = { min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
''')
    sc = scene_mod.load(tmp_path / "s.toml")
    assert len(sc.triangles) == 24
    assert np.allclose(sc.triangles[12:].reshape(-1, 3).max(axis=0), [1 / 3, 2 / 3, 1.0])


def test_the_bunny_scene_needs_pymeshlab_and_says_so():
    """The shipped bunny scene loads the mesh from pymeshlab's wheel, or names the install."""
    if importlib.util.find_spec("pymeshlab") is None:
        with pytest.raises(InvalidScene, match=r"objects\[1\]\.package must be an installed "
                           r"Python package \(pip install pymeshlab\)"):
            scene_mod.load("bunny")
    else:
        assert len(scene_mod.load("bunny").triangles) > 50000


def test_shipped_scenes_load_and_call_for_their_ray_types():
    """Every shipped scene but the bunny loads; each generates only the ray types it calls for."""
    from raabb.scenes.run import ray_types

    names = {p.stem for p in scene_mod.shipped()}
    assert {"cornell", "cornell-specular", "spheres", "boxes", "bunny"} <= names
    want = {"cornell": {"primary", "shadow"}, "boxes": {"primary"},
            "cornell-specular": {"primary", "shadow", "reflection", "refraction"},
            "spheres": {"primary", "shadow", "reflection", "refraction"}}
    for name, kinds in want.items():
        sc = scene_mod.load(name)
        on = {k for k, (yes, _) in ray_types(sc).items() if yes}
        assert on == kinds, name
        geo = trace.Geometry.of(sc)
        batches, _ = trace.generate(geo, 16, 12)
        assert {b.rays.kind for b in batches} <= kinds


def test_cornell_geometry_is_the_published_data():
    """The built-in Cornell box has its published vertices, camera and 32 triangles."""
    sc = scene_mod.load("cornell")
    assert sc.triangles.shape == (32, 3, 3)
    assert sc.camera.position == (278.0, 273.0, -800.0) and sc.camera.forward == (0.0, 0.0, 1.0)
    v = {tuple(x) for x in sc.triangles.reshape(-1, 3).tolist()}
    for p in [(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (343.0, 548.8, 227.0),
              (556.0, 548.8, 559.2), (130.0, 165.0, 65.0), (472.0, 330.0, 406.0)]:
        assert p in v


# --- CLI --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cli():
    from cli.main import main

    return main


def test_cli_info_prints_ray_types_and_effects(cli):
    """scene info names the simulated ray types, the skipped ones, and the emulation path."""
    r = CliRunner().invoke(cli, ["scene", "info", "cornell", "--width", "16", "--height", "16",
                                 "--mant", "3,7", "--exp", "5,8"])
    assert r.exit_code == 0, r.output
    assert "primary    simulated: always" in r.output
    assert "reflection not simulated: no mirror material in use" in r.output
    assert "fast path (RangeArith)" in r.output and "full path (NumpyArith)" in r.output


def test_cli_sweep_json_reports_every_ray_type_and_format(cli):
    """scene sweep --json has a row per algorithm, format and ray type with its counts."""
    r = CliRunner().invoke(cli, ["scene", "sweep", "cornell-specular", "--mant", "2,8",
                                 "--exp", "8", "--algorithm", "robust,naive", "--width", "12",
                                 "--height", "12", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    rows = doc["rows"]
    assert len(rows) == 2 * 2 * 4
    assert all(row["holes"] == 0 for row in rows if row["algorithm"] == "robust")
    assert {"box_tests", "false_hits", "extra_visits_pct", "extra_tri_tests_pct", "seconds",
            "fast_path"} <= set(rows[0])


def test_cli_render_writes_the_three_pngs(cli, tmp_path):
    """render --separate writes the image, the hole mask and the heat map."""
    out = tmp_path / "img.png"
    r = CliRunner().invoke(cli, ["render", "cornell", "--mant", "1", "--exp", "8",
                                 "--algorithm", "naive", "--width", "20", "--height", "20",
                                 "--out", str(out), "--separate"])
    assert r.exit_code == 0, r.output
    for p in (out, tmp_path / "img-holes.png", tmp_path / "img-falsehits.png"):
        assert p.stat().st_size > 0
    from matplotlib.image import imread

    assert imread(out).shape[:2] == (20, 20)


@pytest.mark.parametrize("args,match", [
    (["scene", "sweep", "cornell", "--mant", "0..3"], "Error: --mant must be in 1..52; got 0"),
    (["scene", "sweep", "cornell", "--mant", "3", "--width", "0"],
     "Error: --width must be an integer in 1..8192; got 0"),
    (["scene", "info", "no-such-scene"], "Error: FILE must be an existing scene file"),
    (["render", "cornell", "--mant", "3,4", "--out", "x.png"], "Error: --mant must be one integer"),
    (["render", "cornell", "--mant", "3", "--out", "x.jpg"], "Error: --out must be a file name ending in .png"),
    (["scene", "sweep", "cornell", "--mant", "3", "--algorithm", "fancy"],
     "Error: --algorithm must be one of naive"),
])
def test_cli_bad_input_is_one_line_naming_the_parameter(cli, args, match):
    """Bad input exits 2 with a single line that names the parameter."""
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2
    assert r.output.strip().startswith(match) and len(r.output.strip().splitlines()) == 1


def test_cli_bad_scene_file_is_one_line(cli, tmp_path):
    """A malformed scene file exits 2 with one line naming the file and the key."""
    p = tmp_path / "bad.toml"
    p.write_text(BASE + '[[objects]]\ntype = "cornell"\nsize = 3\n')
    r = CliRunner().invoke(cli, ["scene", "info", str(p)])
    assert r.exit_code == 2
    assert r.output.strip() == ("Error: bad.toml: objects[0].size must be absent (unknown key; "
                                "allowed: type, materials, light_offset); got 3")
