"""A bounding volume hierarchy over triangles: binned SAH, numpy.

Node ``k`` has the box ``[lo[k], hi[k]]``: the exact float64 min/max of the vertex
coordinates below it, so a child's box lies inside its parent's (the traversal relies on
this: a ray that misses a parent box exactly misses every box below it). An inner node
has children ``left[k]`` and ``right[k]``; a leaf (``left[k] == -1``) holds the triangles
``order[first[k] : first[k] + count[k]]``. Node 0 is the root.

Build: top-down; a node of at most :data:`MAX_LEAF` triangles is a leaf. Otherwise its
centroids are binned (:data:`BINS` bins per axis) and the split with the least
surface-area cost ``A_left n_left + A_right n_right`` over the three axes is taken; nodes
of at most :data:`SMALL` triangles are split at the median centroid of their longest
axis instead (cheaper, and close to SAH at that size), and nodes whose centroids coincide
at the median index.
"""

from __future__ import annotations

import dataclasses

import numpy as np

BINS = 16
MAX_LEAF = 4
#: nodes of at most this many triangles are split at the median of the longest axis
SMALL = 16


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
    lo_l: list = [None]
    hi_l: list = [None]
    left, right, first, count = [-1], [-1], [0], [0]
    order_out: list[np.ndarray] = []
    n_out = 0
    # a stack of (node index, triangle ids); a node is numbered when it is created, after
    # its parent, so parents precede children (BVH.depth relies on it)
    stack = [(0, np.arange(len(tri)))]
    while stack:
        k, ids = stack.pop()
        lo_l[k], hi_l[k] = t_lo[ids].min(axis=0), t_hi[ids].max(axis=0)
        n = len(ids)
        split = _best_split(ids, t_lo, t_hi, cen, n, max_leaf, bins) if n > 1 else None
        if split is None:
            first[k], count[k] = n_out, n
            order_out.append(ids)
            n_out += n
            continue
        for _ in range(2):
            lo_l.append(None)
            hi_l.append(None)
            left.append(-1)
            right.append(-1)
            first.append(0)
            count.append(0)
        left[k], right[k] = len(left) - 2, len(left) - 1
        stack.append((right[k], split[1]))
        stack.append((left[k], split[0]))
    return BVH(np.array(lo_l), np.array(hi_l), np.array(left, np.int64),
               np.array(right, np.int64), np.array(first, np.int64),
               np.array(count, np.int64),
               np.concatenate(order_out).astype(np.int64) if order_out else np.zeros(0, np.int64))


def _best_split(ids, t_lo, t_hi, cen, n, max_leaf, bins):
    """Two halves of ``ids``, or None for a leaf."""
    if n <= max_leaf:
        return None
    c = cen[ids]
    c_lo, c_hi = c.min(axis=0), c.max(axis=0)
    extent = c_hi - c_lo
    if not (extent > 0).any():
        # every centroid coincides: split at the median index
        return ids[: n // 2], ids[n // 2:]
    if n <= SMALL:
        # small nodes: median split on the longest centroid axis (cheap, near SAH here)
        ax = int(np.argmax(extent))
        part = np.argpartition(c[:, ax], n // 2)
        return ids[part[: n // 2]], ids[part[n // 2:]]
    # binned SAH on all three axes at once: bin of each centroid per axis
    scale = np.where(extent > 0, bins / np.where(extent > 0, extent, 1.0), 0.0)
    b = np.minimum(((c - c_lo) * scale).astype(np.int64), bins - 1)        # (n, 3)
    flat = (b + np.arange(3) * bins).ravel()                               # (3n,)
    cnt = np.bincount(flat, minlength=3 * bins).reshape(3, bins)
    blo = np.full((3 * bins, 3), np.inf)
    bhi = np.full((3 * bins, 3), -np.inf)
    np.minimum.at(blo, flat, np.repeat(t_lo[ids], 3, axis=0))
    np.maximum.at(bhi, flat, np.repeat(t_hi[ids], 3, axis=0))
    blo = blo.reshape(3, bins, 3)
    bhi = bhi.reshape(3, bins, 3)
    # prefix (bins <= s on the left) and suffix unions, per axis
    llo = np.minimum.accumulate(blo, axis=1)[:, :-1]
    lhi = np.maximum.accumulate(bhi, axis=1)[:, :-1]
    rlo = np.minimum.accumulate(blo[:, ::-1], axis=1)[:, ::-1][:, 1:]
    rhi = np.maximum.accumulate(bhi[:, ::-1], axis=1)[:, ::-1][:, 1:]
    nl = np.cumsum(cnt, axis=1)[:, :-1]
    nr = n - nl
    with np.errstate(invalid="ignore"):
        cost = (_area(np.maximum(lhi - llo, 0)) * nl + _area(np.maximum(rhi - rlo, 0)) * nr)
    cost = np.where((nl > 0) & (nr > 0) & (extent > 0)[:, None], cost, np.inf)
    k = int(np.argmin(cost))
    ax, s = divmod(k, bins - 1)
    if not np.isfinite(cost[ax, s]):
        return ids[: n // 2], ids[n // 2:]
    mask = b[:, ax] <= s
    return ids[mask], ids[~mask]
