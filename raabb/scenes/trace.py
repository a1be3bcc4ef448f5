"""Rays through a scene's BVH, twice: with the reduced-precision box test and exactly.

**Traversal.** Breadth-first over a frontier of (ray, node) pairs: every pair of a step
gets its box test at once; a hit on an inner node puts both children on the next
frontier, a hit on a leaf tests its triangles (float64 Moller-Trumbore). There is no
distance culling (the RTL's test has no t-interval input), so the set of nodes a ray
enters does not depend on the order of the traversal: the counts are those of an
unordered all-hits traversal, and the nearest hit is the least (t, triangle id) among
the triangles tested. Each batch of rays is traversed twice:

* exactly: every box test is :func:`raabb.reference.exact_hits`; the pairs it enters
  are kept (as sorted keys ``ray * n_nodes + node``);
* at the format: every box test is ``alg.intersects`` interpreted by the numpy backend
  (:class:`~raabb.backends.numpy.NumpyArith`, or :class:`~raabb.scenes.fastarith.RangeArith`
  where :func:`~raabb.scenes.effects.analyse` shows no special value can occur).

The box-test inputs are those of the RTL: the ray origin, the inverse direction ``1/d``
(binary64, rounded to nearest; ``+-inf`` where ``d`` is +-0), the node's min and max, and
the parallel flags ``d == 0`` (inv_dir is ignored there).

**Classification.** A node box contains its children's, so a pair the exact traversal
never tested is an exact miss (its parent, or an ancestor, was missed). The exact
decision of every pair the reduced traversal tests is therefore "is it among the exact
traversal's entered pairs": a *false hit* is a reduced hit that is not, a *false miss*
an entered pair the reduced test misses. A *hole* is a ray whose nearest hit changed
because the reduced traversal never tested the exact nearest triangle. (A nearest hit can
also change the other way -- ``gained``: the reduced traversal tests more triangles, and
float64 Moller-Trumbore may accept a ray that grazes a triangle edge while the exact box
test of its leaf says miss. That is the triangle test's rounding, not the box test's.)

**Ray types.** ``primary`` (one per pixel), ``shadow`` (from diffuse hits toward each
point light in front of the surface; t in (eps, 1 - eps) of the unnormalised direction
light - p), ``reflection`` (from mirror hits), ``refraction`` (from glass hits; total
internal reflection stays a refraction-type ray). Secondary rays start on the surface
and ignore the triangle they leave; ``render.max_depth`` bounds the reflection and
refraction bounces.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from raabb.arith import Algorithm, ray_box
from raabb.formats import DEFAULT_SEMANTICS, Format, Semantics
from raabb.reference import exact_hits
from raabb.scenes import bvh as bvh_mod
from raabb.scenes.effects import Ranges, analyse
from raabb.scenes.fastarith import RangeArith
from raabb.scenes.scene import Scene
from raabb.vectors import Vectors

RAY_TYPES = ("primary", "shadow", "reflection", "refraction")
#: rays per traversal chunk (bounds the frontier's memory)
CHUNK = 32768
#: the self-intersection guard, relative to the scene's bounding-box diagonal
EPS_REL = 1e-7


@dataclasses.dataclass
class Geometry:
    """A scene's triangles prepared for tracing, and its BVH."""

    scene: Scene
    bvh: bvh_mod.BVH
    v0: np.ndarray      # (3, T) components
    e1: np.ndarray
    e2: np.ndarray
    normal: np.ndarray  # (T, 3) unit geometric normals
    lo_t: np.ndarray    # (3, N) node minima, per axis contiguous
    hi_t: np.ndarray
    eps: float
    build_seconds: float

    @classmethod
    def of(cls, scene: Scene) -> "Geometry":
        t0 = time.perf_counter()
        tri = scene.triangles
        tree = bvh_mod.build(tri)
        v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
        e1, e2 = v1 - v0, v2 - v0
        n = np.cross(e1, e2)
        ln = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)
        diag = float(np.linalg.norm(tri.reshape(-1, 3).max(0) - tri.reshape(-1, 3).min(0)))
        return cls(scene, tree, np.ascontiguousarray(v0.T), np.ascontiguousarray(e1.T),
                   np.ascontiguousarray(e2.T), n, np.ascontiguousarray(tree.lo.T),
                   np.ascontiguousarray(tree.hi.T), EPS_REL * max(diag, 1e-300),
                   time.perf_counter() - t0)


@dataclasses.dataclass
class Rays:
    """A batch of rays of one type, with what shading needs to carry along."""

    kind: str
    origin: np.ndarray      # (n, 3)
    direction: np.ndarray   # (n, 3)
    t_min: np.ndarray       # (n,)
    t_max: np.ndarray       # (n,)
    skip: np.ndarray        # (n,) triangle id to ignore (-1: none)
    pixel: np.ndarray       # (n,) int
    weight: np.ndarray      # (n, 3) throughput (shadow rays: the light's contribution)
    depth: np.ndarray       # (n,) bounces so far

    def __len__(self) -> int:
        return len(self.pixel)

    @property
    def parallel(self) -> np.ndarray:
        return self.direction == 0

    @property
    def inv_dir(self) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return 1.0 / self.direction      # 1/+-0 = +-inf: ignored where parallel

    def take(self, m: np.ndarray) -> "Rays":
        return Rays(self.kind, *(getattr(self, f)[m] for f in
                                 ("origin", "direction", "t_min", "t_max", "skip", "pixel",
                                  "weight", "depth")))

    @classmethod
    def concat(cls, kind: str, parts: list["Rays"]) -> "Rays":
        return cls(kind, *(np.concatenate([getattr(p, f) for p in parts]) for f in
                           ("origin", "direction", "t_min", "t_max", "skip", "pixel",
                            "weight", "depth")))


@dataclasses.dataclass
class Traversal:
    """Per-ray results of one traversal of a batch."""

    box_tests: np.ndarray
    visits: np.ndarray           # entered nodes (box test hit)
    tri_tests: np.ndarray
    t_hit: np.ndarray
    tri: np.ndarray              # nearest triangle id, -1 for none
    false_hits: np.ndarray       # reduced only: hits that the exact test misses
    false_misses: np.ndarray     # reduced only: exact hits that the reduced test misses
    watched: np.ndarray          # reduced only: the exact nearest triangle was tested
    keys: np.ndarray | None      # exact only: sorted entered (ray, node) keys
    box_seconds: float
    seconds: float
    record: list | None = None   # (ray, node, decision) per step, if asked
    analysis: Any = None         # reduced only: {"fast": Analysis, "parallel": Analysis}


class ReducedTest:
    """The box test at a format: ``alg.intersects`` through the numpy backend.

    ``fast`` allows :class:`RangeArith` on the rays without a parallel axis when
    :func:`analyse` finds no effect for them; rays with a parallel axis always use
    ``NumpyArith``.
    """

    def __init__(self, alg: Algorithm, fmt: Format, sem: Semantics = DEFAULT_SEMANTICS,
                 *, fast: bool = True) -> None:
        from raabb.backends.numpy import NumpyArith

        self.alg, self.fmt, self.sem, self.fast = alg, fmt, sem, fast
        self.full = NumpyArith(fmt, sem)
        self.ranged = RangeArith(fmt, sem)

    def plan(self, geo: Geometry, rays: Rays) -> dict:
        """Decide the backend of each part of a batch: {"fast": Analysis|None, ...}."""
        par = rays.parallel
        has_par = par.any(axis=1)
        out: dict[str, Any] = {"has_par": has_par, "fast_ok": False}
        inv = rays.inv_dir
        if (~has_par).any():
            rng = Ranges.of(rays.origin[~has_par], inv[~has_par], par[~has_par],
                            geo.bvh.lo, geo.bvh.hi)
            a = analyse(self.alg, self.fmt, rng, self.sem)
            out["plain"] = a
            out["fast_ok"] = self.fast and a.fast
        if has_par.any():
            rng = Ranges.of(rays.origin[has_par], inv[has_par], par[has_par],
                            geo.bvh.lo, geo.bvh.hi)
            out["parallel"] = analyse(self.alg, self.fmt, rng, self.sem)
        return out

    def decide(self, ar: Any, o_t: np.ndarray, i_t: np.ndarray, p_t: np.ndarray,
               lo_t: np.ndarray, hi_t: np.ndarray, ri: np.ndarray, ni: np.ndarray) -> np.ndarray:
        o = o_t[:, ri]
        inv = i_t[:, ri]
        bl = lo_t[:, ni]
        bh = hi_t[:, ni]
        flags = []
        for i in range(3):
            pi = p_t[i, ri]
            flags.append(pi if pi.any() else np.False_)   # all false: one 0-d flag
        ray, box = ray_box(ar, tuple(o), tuple(inv), tuple(bl), tuple(bh), tuple(flags))
        out = self.alg.intersects(ar, ray, box)
        return np.broadcast_to(ar.to_numpy(out), (len(ri),))


def traverse(geo: Geometry, rays: Rays, test: ReducedTest | None = None, *,
             exact: Traversal | None = None, record: bool = False,
             chunk: int = CHUNK) -> Traversal:
    """Traverse a batch exactly (``test`` None) or at a format (``test`` and the batch's
    ``exact`` traversal, for the classification)."""
    t_start = time.perf_counter()
    n = len(rays)
    tree = geo.bvh
    n_nodes = tree.n_nodes
    is_leaf = tree.is_leaf
    box_tests = np.zeros(n, np.int64)
    visits = np.zeros(n, np.int64)
    tri_tests = np.zeros(n, np.int64)
    false_hits = np.zeros(n, np.int64)
    false_misses = np.zeros(n, np.int64)
    watched = np.zeros(n, bool)
    t_hit = rays.t_max.astype(np.float64).copy()
    tri = np.full(n, -1, np.int64)
    keys: list[np.ndarray] = []
    rec: list | None = [] if record else None
    box_seconds = 0.0
    o_all = rays.origin
    d_all = rays.direction
    inv_all = rays.inv_dir
    par_all = rays.parallel
    plan = test.plan(geo, rays) if test is not None else None
    watch = exact.tri if exact is not None else None
    ex_keys = exact.keys if exact is not None else None
    for c0 in range(0, n, chunk):
        c1 = min(n, c0 + chunk)
        o_t = np.ascontiguousarray(o_all[c0:c1].T)
        i_t = np.ascontiguousarray(inv_all[c0:c1].T)
        p_t = np.ascontiguousarray(par_all[c0:c1].T)
        ri = np.arange(c1 - c0)
        ni = np.zeros(c1 - c0, np.int64)
        while len(ri):
            tb = time.perf_counter()
            if test is None:
                gi = ri + c0
                hit = exact_hits(Vectors(o_all[gi], inv_all[gi], tree.lo[ni], tree.hi[ni],
                                         par_all[gi]))
            else:
                hit = _reduced(test, plan, o_t, i_t, p_t, geo, ri, ni, c0)
            box_seconds += time.perf_counter() - tb
            gi = ri + c0
            box_tests += np.bincount(gi, minlength=n)
            if rec is not None:
                rec.append((gi.copy(), ni.copy(), hit.copy()))
            if test is not None:
                k = gi * n_nodes + ni
                pos = np.searchsorted(ex_keys, k)
                pos = np.minimum(pos, max(len(ex_keys) - 1, 0))
                ex = ex_keys[pos] == k if len(ex_keys) else np.zeros(len(k), bool)
                false_hits += np.bincount(gi[hit & ~ex], minlength=n)
                false_misses += np.bincount(gi[~hit & ex], minlength=n)
            r, nd = ri[hit], ni[hit]
            if test is None:
                keys.append((r + c0) * n_nodes + nd)
            visits += np.bincount(r + c0, minlength=n)
            leaf = is_leaf[nd]
            lr, ln = r[leaf], nd[leaf]
            if len(lr):
                cnt = tree.count[ln]
                rr = np.repeat(lr, cnt) + c0
                offs = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
                tt = tree.order[np.repeat(tree.first[ln], cnt) + offs]
                tri_tests += np.bincount(rr, minlength=n)
                if watch is not None:
                    w = tt == watch[rr]
                    watched[rr[w]] = True
                _triangles(geo, o_all, d_all, rays, rr, tt, t_hit, tri)
            inner = ~leaf
            ir, inn = r[inner], nd[inner]
            ri = np.concatenate([ir, ir])
            ni = np.concatenate([tree.left[inn], tree.right[inn]])
    all_keys = np.sort(np.concatenate(keys)) if keys else (
        np.zeros(0, np.int64) if test is None else None)
    return Traversal(box_tests, visits, tri_tests, np.where(tri >= 0, t_hit, np.inf), tri,
                     false_hits, false_misses, watched, all_keys, box_seconds,
                     time.perf_counter() - t_start, rec,
                     None if plan is None else {k: v for k, v in plan.items()
                                                if k in ("plain", "parallel", "fast_ok")})


def _reduced(test: ReducedTest, plan: dict, o_t, i_t, p_t, geo: Geometry, ri, ni, c0):
    has_par = plan["has_par"][ri + c0]
    fast_ar = test.ranged if plan["fast_ok"] else test.full
    if not has_par.any():
        return test.decide(fast_ar, o_t, i_t, p_t, geo.lo_t, geo.hi_t, ri, ni).copy()
    out = np.empty(len(ri), bool)
    m = ~has_par
    if m.any():
        out[m] = test.decide(fast_ar, o_t, i_t, p_t, geo.lo_t, geo.hi_t, ri[m], ni[m])
    out[has_par] = test.decide(test.full, o_t, i_t, p_t, geo.lo_t, geo.hi_t, ri[has_par],
                               ni[has_par])
    return out


def _triangles(geo: Geometry, o_all, d_all, rays: Rays, rr, tt, t_hit, tri) -> None:
    """Moller-Trumbore (float64, two-sided) on pairs; fold hits into (t_hit, tri)."""
    with np.errstate(all="ignore"):
        ox, oy, oz = o_all[rr, 0], o_all[rr, 1], o_all[rr, 2]
        dx, dy, dz = d_all[rr, 0], d_all[rr, 1], d_all[rr, 2]
        ax, ay, az = geo.e1[0, tt], geo.e1[1, tt], geo.e1[2, tt]
        bx, by, bz = geo.e2[0, tt], geo.e2[1, tt], geo.e2[2, tt]
        px, py, pz = dy * bz - dz * by, dz * bx - dx * bz, dx * by - dy * bx   # d x e2
        det = ax * px + ay * py + az * pz
        inv = 1.0 / det
        sx, sy, sz = ox - geo.v0[0, tt], oy - geo.v0[1, tt], oz - geo.v0[2, tt]
        u = (sx * px + sy * py + sz * pz) * inv
        qx, qy, qz = sy * az - sz * ay, sz * ax - sx * az, sx * ay - sy * ax   # s x e1
        v = (dx * qx + dy * qy + dz * qz) * inv
        t = (bx * qx + by * qy + bz * qz) * inv
        # t <= the current best (not <): an equal t with a smaller id must still win, so
        # the result is the least (t, id) whatever the order the triangles come in
        ok = ((det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > rays.t_min[rr])
              & (t < rays.t_max[rr]) & (t <= t_hit[rr]) & (tt != rays.skip[rr]))
    if not ok.any():
        return
    rr, tt, t = rr[ok], tt[ok], t[ok]
    o = np.lexsort((tt, t, rr))
    rr, tt, t = rr[o], tt[o], t[o]
    first = np.ones(len(rr), bool)
    first[1:] = rr[1:] != rr[:-1]
    rr, tt, t = rr[first], tt[first], t[first]
    cur_t, cur_k = t_hit[rr], tri[rr]
    better = (t < cur_t) | ((t == cur_t) & ((cur_k < 0) | (tt < cur_k)))
    t_hit[rr[better]] = t[better]
    tri[rr[better]] = tt[better]


# --- ray generation and shading -----------------------------------------------------------
def primary_rays(geo: Geometry, width: int, height: int) -> Rays:
    o, d = geo.scene.camera.primary(width, height)
    n = len(o)
    return Rays("primary", o, d, np.full(n, geo.eps), np.full(n, np.inf), np.full(n, -1),
                np.arange(n), np.ones((n, 3)), np.zeros(n, np.int64))


def spawn(geo: Geometry, rays: Rays, trav: Traversal, image: np.ndarray) -> dict[str, Rays]:
    """Shade the hits of a (non-shadow) batch into ``image`` and return the secondary rays
    the materials call for. Shadow batches add their light where unoccluded."""
    sc = geo.scene
    if rays.kind == "shadow":
        lit = trav.tri < 0
        np.add.at(image, rays.pixel[lit], rays.weight[lit])
        return {}
    hit = trav.tri >= 0
    miss = ~hit
    np.add.at(image, rays.pixel[miss], rays.weight[miss] * np.array(sc.background))
    h = np.flatnonzero(hit)
    if not len(h):
        return {}
    k = trav.tri[h]
    t = trav.t_hit[h]
    d = rays.direction[h]
    p = rays.origin[h] + t[:, None] * d
    n = geo.normal[k]
    facing = np.where((np.sum(d * n, axis=1) > 0)[:, None], -n, n)
    mats = sc.materials
    mi = sc.tri_material[k]
    kind = np.array([m.kind for m in mats])[mi]
    color = np.array([m.color for m in mats])[mi]
    emission = np.array([m.emission for m in mats])[mi]
    w = rays.weight[h]
    out: dict[str, list[Rays]] = {}
    diff = kind == "diffuse"
    if diff.any():
        np.add.at(image, rays.pixel[h][diff],
                  w[diff] * (color[diff] * sc.ambient + emission[diff]))
        for light in sc.lights:
            dl = np.array(light.position) - p[diff]
            dist = np.linalg.norm(dl, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                cos = np.sum(dl * facing[diff], axis=1) / dist
            front = (cos > 0) & (dist > geo.eps)
            if not front.any():
                continue
            sel = np.flatnonzero(diff)[front]
            e = geo.eps / dist[front]
            payload = w[sel] * color[sel] * np.array(light.power) * cos[front][:, None]
            out.setdefault("shadow", []).append(Rays(
                "shadow", p[sel], dl[front], e, 1.0 - e, k[sel], rays.pixel[h][sel], payload,
                rays.depth[h][sel]))
    if sc.max_depth:
        deeper = rays.depth[h] < sc.max_depth
        mir = (kind == "mirror") & deeper
        if mir.any():
            dm, nm = d[mir], facing[mir]
            r = dm - 2 * np.sum(dm * nm, axis=1)[:, None] * nm
            r /= np.linalg.norm(r, axis=1, keepdims=True)
            out.setdefault("reflection", []).append(_secondary(
                "reflection", geo, p[mir], r, k[mir], rays.pixel[h][mir],
                w[mir] * color[mir], rays.depth[h][mir] + 1))
        gl = (kind == "glass") & deeper
        if gl.any():
            dg, ng = d[gl], geo.normal[k[gl]]
            ior = np.array([m.ior for m in mats])[mi[gl]]
            cos_dn = np.sum(dg * ng, axis=1)
            entering = cos_dn < 0
            nf = np.where(entering[:, None], ng, -ng)
            eta = np.where(entering, 1.0 / ior, ior)
            cosi = -np.sum(dg * nf, axis=1)
            kk = 1 - eta**2 * (1 - cosi**2)
            refl = dg + 2 * cosi[:, None] * nf                   # total internal reflection
            with np.errstate(invalid="ignore"):
                refr = eta[:, None] * dg + (eta * cosi - np.sqrt(np.maximum(kk, 0)))[:, None] * nf
            r = np.where((kk < 0)[:, None], refl, refr)
            r /= np.linalg.norm(r, axis=1, keepdims=True)
            out.setdefault("refraction", []).append(_secondary(
                "refraction", geo, p[gl], r, k[gl], rays.pixel[h][gl],
                w[gl] * color[gl], rays.depth[h][gl] + 1))
    return {kd: Rays.concat(kd, parts) for kd, parts in out.items()}


def _secondary(kind, geo, p, d, k, pixel, weight, depth) -> Rays:
    n = len(p)
    return Rays(kind, p, d, np.full(n, geo.eps), np.full(n, np.inf), k, pixel, weight, depth)


@dataclasses.dataclass
class Batch:
    """One traced batch: its rays, exact traversal and (if run) reduced traversal."""

    rays: Rays
    exact: Traversal
    reduced: Traversal | None = None


def generate(geo: Geometry, width: int, height: int) -> tuple[list[Batch], np.ndarray]:
    """Trace the scene exactly, spawning secondary rays from the exact hits: the reference
    ray set of a sweep. Returns the batches and the exact image (H*W, 3)."""
    return _run(geo, width, height, None)


def render(geo: Geometry, width: int, height: int, test: ReducedTest
           ) -> tuple[list[Batch], np.ndarray]:
    """Trace the scene at the format: secondary rays spawn from the reduced hits (what the
    hardware would render), each batch also traversed exactly. Returns batches and image."""
    return _run(geo, width, height, test)


def _run(geo: Geometry, width: int, height: int, test: ReducedTest | None):
    image = np.zeros((width * height, 3))
    pending = [primary_rays(geo, width, height)]
    batches: list[Batch] = []
    while pending:
        rays = pending.pop(0)
        ex = traverse(geo, rays)
        red = traverse(geo, rays, test, exact=ex) if test is not None else None
        batches.append(Batch(rays, ex, red))
        children = spawn(geo, rays, red if red is not None else ex, image)
        # shadow rays first (they spawn nothing), then the bounces in type order
        for kind in RAY_TYPES:
            if kind in children and len(children[kind]):
                pending.append(children[kind])
    return batches, image


def reduced_pass(geo: Geometry, batches: list[Batch], test: ReducedTest) -> None:
    """Traverse every batch of a reference ray set at the format (in place)."""
    for b in batches:
        b.reduced = traverse(geo, b.rays, test, exact=b.exact)


# --- statistics ---------------------------------------------------------------------------
def stats(batches: list[Batch]) -> dict[str, dict]:
    """Per ray type: counts of the exact and reduced traversals, false hits and holes."""
    out: dict[str, dict] = {}
    for b in batches:
        s = out.setdefault(b.rays.kind, {k: 0 for k in (
            "rays", "parallel_rays", "box_tests_exact", "box_tests", "false_hits",
            "false_misses", "visits_exact", "visits", "tri_tests_exact", "tri_tests", "holes",
            "changed", "gained")} | {"seconds_exact": 0.0, "seconds": 0.0,
                                     "box_seconds_exact": 0.0, "box_seconds": 0.0,
                                     "fast_path": [], "effects": set()})
        ex, red = b.exact, b.reduced
        s["rays"] += len(b.rays)
        s["parallel_rays"] += int(b.rays.parallel.any(axis=1).sum())
        s["box_tests_exact"] += int(ex.box_tests.sum())
        s["visits_exact"] += int(ex.visits.sum())
        s["tri_tests_exact"] += int(ex.tri_tests.sum())
        s["seconds_exact"] += ex.seconds
        s["box_seconds_exact"] += ex.box_seconds
        if red is None:
            continue
        s["box_tests"] += int(red.box_tests.sum())
        s["visits"] += int(red.visits.sum())
        s["tri_tests"] += int(red.tri_tests.sum())
        s["false_hits"] += int(red.false_hits.sum())
        s["false_misses"] += int(red.false_misses.sum())
        changed = red.tri != ex.tri
        hole = changed & (ex.tri >= 0) & ~red.watched
        s["changed"] += int(changed.sum())
        s["holes"] += int(hole.sum())
        s["gained"] += int((changed & ~hole).sum())
        s["seconds"] += red.seconds
        s["box_seconds"] += red.box_seconds
        a = red.analysis or {}
        s["fast_path"].append(bool(a.get("fast_ok")))
        for key in ("plain", "parallel"):
            if key in a:
                s["effects"].update(a[key].effects)
    for s in out.values():
        fp = s.pop("fast_path")
        s["fast_path"] = ("yes" if fp and all(fp) else "partly" if any(fp) else "no")
        s["effects"] = sorted(s["effects"])
        ve, te = s["visits_exact"], s["tri_tests_exact"]
        s["extra_visits_pct"] = 100.0 * (s["visits"] - ve) / ve if ve else 0.0
        s["extra_tri_tests_pct"] = 100.0 * (s["tri_tests"] - te) / te if te else 0.0
        s["false_hit_rate_pct"] = 100.0 * s["false_hits"] / s["box_tests"] if s["box_tests"] else 0.0
    return out


def pixel_maps(batches: list[Batch], n_pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel: hole level (2: the primary ray lost its hit, 1: a secondary or shadow ray
    of the pixel did, 0: none) and false-hit box tests summed over the pixel's rays."""
    holes = np.zeros(n_pixels, np.int64)
    heat = np.zeros(n_pixels, np.int64)
    for b in batches:
        ex, red = b.exact, b.reduced
        if red is None:
            continue
        hole = (red.tri != ex.tri) & (ex.tri >= 0) & ~red.watched
        level = 2 if b.rays.kind == "primary" else 1
        np.maximum.at(holes, b.rays.pixel[hole], level)
        np.add.at(heat, b.rays.pixel, red.false_hits)
    return holes, heat
