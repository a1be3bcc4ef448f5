"""A bounding volume hierarchy over triangles: binned SAH, numpy.

Node ``k`` has the box ``[lo[k], hi[k]]``: the exact float64 min/max of the vertex
coordinates below it, so a child's box lies inside its parent's (the traversal relies on
this: a ray that misses a parent box exactly misses every box below it). An inner node
has children ``left[k]`` and ``right[k]``; a leaf (``left[k] == -1``) holds the triangles
``order[first[k] : first[k] + count[k]]``. Node 0 is the root.

Build: top-down; at each node the centroids are binned (:data:`BINS` bins per axis) and
the split with the least surface-area cost ``A_left n_left + A_right n_right`` over the
three axes is taken, unless a leaf is cheaper (``n <= MAX_LEAF`` and ``A n`` no more than
the split's cost plus :data:`TRAVERSAL_COST` ``A``). Nodes whose centroids coincide are
split at the median index. Leaves hold at most :data:`MAX_LEAF` triangles.
"""

from __future__ import annotations

import dataclasses

import numpy as np

BINS = 16
MAX_LEAF = 4
#: cost of one box test relative to one triangle test, in the leaf-or-split choice
TRAVERSAL_COST = 1.0


@dataclasses.dataclass
class BVH:
    """A flattened BVH (see the module docstring)."""

    lo: np.ndarray       # (N, 3) float64
    hi: np.ndarray       # (N, 3) float64
    left: np.ndarray     # (N,) int64, -1 for a leaf
    right: np.ndarray    # (N,) int64
    first: np.ndarray    # (N,) int64, leaves only
    count: np.ndarray    # (N,) int64, leaves only (0 for inner nodes)
    order: np.ndarray    # (T,) int64, triangle ids in leaf order

    @property
    def n_nodes(self) -> int:
        return len(self.left)

    @property
    def is_leaf(self) -> np.ndarray:
        return self.left < 0

    def depth(self) -> int:
        d = np.zeros(self.n_nodes, np.int64)
        for k in range(self.n_nodes):          # parents precede children
            if self.left[k] >= 0:
                d[self.left[k]] = d[self.right[k]] = d[k] + 1
        return int(d.max()) + 1

    def leaf_triangles(self, k: int) -> np.ndarray:
        return self.order[self.first[k]:self.first[k] + self.count[k]]


def _area(ext: np.ndarray) -> np.ndarray:
    """Half the surface area of boxes with extents ``ext`` (..., 3)."""
    return ext[..., 0] * ext[..., 1] + ext[..., 1] * ext[..., 2] + ext[..., 2] * ext[..., 0]


def build(triangles: np.ndarray, *, max_leaf: int = MAX_LEAF, bins: int = BINS) -> BVH:
    """Build the BVH of (T, 3, 3) triangles."""
    tri = np.asarray(triangles, dtype=np.float64)
    t_lo, t_hi = tri.min(axis=1), tri.max(axis=1)
    cen = (t_lo + t_hi) * 0.5
    lo_l, hi_l, left, right, first, count = [], [], [], [], [], []
    order_out: list[np.ndarray] = []
    n_out = 0
    # stack of (node index, triangle ids); nodes are numbered when pushed (parents first)
    lo_l.append(None)
    hi_l.append(None)
    left.append(-1)
    right.append(-1)
    first.append(0)
    count.append(0)
    stack = [(0, np.arange(len(tri)))]
    while stack:
        k, ids = stack.pop()
        nlo, nhi = t_lo[ids].min(axis=0), t_hi[ids].max(axis=0)
        lo_l[k], hi_l[k] = nlo, nhi
        n = len(ids)
        split = None
        if n > 1:
            split = _best_split(ids, t_lo, t_hi, cen, nlo, nhi, n, max_leaf, bins)
        if split is None:
            first[k], count[k] = n_out, n
            order_out.append(ids)
            n_out += n
            continue
        a, b = split
        for side in (a, b):
            lo_l.append(None)
            hi_l.append(None)
            left.append(-1)
            right.append(-1)
            first.append(0)
            count.append(0)
        left[k], right[k] = len(left) - 2, len(left) - 1
        # push right first so the left subtree is numbered... (any order is valid)
        stack.append((right[k], b))
        stack.append((left[k], a))
    return BVH(np.array(lo_l), np.array(hi_l), np.array(left, np.int64),
               np.array(right, np.int64), np.array(first, np.int64),
               np.array(count, np.int64),
               np.concatenate(order_out).astype(np.int64) if order_out else np.zeros(0, np.int64))


def _best_split(ids, t_lo, t_hi, cen, nlo, nhi, n, max_leaf, bins):
    c = cen[ids]
    c_lo, c_hi = c.min(axis=0), c.max(axis=0)
    extent = c_hi - c_lo
    best = (np.inf, -1, -1)
    node_area = float(_area(nhi - nlo))
    for ax in range(3):
        if not extent[ax] > 0:
            continue
        b = np.minimum(((c[:, ax] - c_lo[ax]) / extent[ax] * bins).astype(np.int64), bins - 1)
        cnt = np.bincount(b, minlength=bins)
        blo = np.full((bins, 3), np.inf)
        bhi = np.full((bins, 3), -np.inf)
        np.minimum.at(blo, b, t_lo[ids])
        np.maximum.at(bhi, b, t_hi[ids])
        # prefix (left of split s: bins < s) and suffix unions
        llo = np.minimum.accumulate(blo, axis=0)[:-1]
        lhi = np.maximum.accumulate(bhi, axis=0)[:-1]
        rlo = np.minimum.accumulate(blo[::-1], axis=0)[::-1][1:]
        rhi = np.maximum.accumulate(bhi[::-1], axis=0)[::-1][1:]
        nl = np.cumsum(cnt)[:-1]
        nr = n - nl
        with np.errstate(invalid="ignore"):
            cost = np.where((nl > 0) & (nr > 0),
                            _area(np.maximum(lhi - llo, 0)) * nl
                            + _area(np.maximum(rhi - rlo, 0)) * nr, np.inf)
        s = int(np.argmin(cost))
        if cost[s] < best[0]:
            best = (float(cost[s]), ax, s)
    cost, ax, s = best
    if ax < 0:
        # every centroid coincides: split at the median index if the node is too big
        if n <= max_leaf:
            return None
        return ids[: n // 2], ids[n // 2:]
    if n <= max_leaf and node_area * n <= cost + TRAVERSAL_COST * node_area:
        return None
    b = np.minimum(((c[:, ax] - c_lo[ax]) / extent[ax] * bins).astype(np.int64), bins - 1)
    mask = b <= s
    return ids[mask], ids[~mask]
