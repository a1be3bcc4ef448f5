"""Error-free transformations in binary64 (numpy), shared by the estimator, the reference
and the scene fast path.

* :func:`two_sum` (Knuth): s = fl(a - b) and e with a - b = s + e exactly, unless s (or an
  intermediate) overflows.
* :func:`two_prod` (Dekker, with Veltkamp's split): p = fl(x * y) and e with
  x * y = p + e exactly, unless a split overflows or a partial product underflows.
"""

from __future__ import annotations

import numpy as np

SPLIT = np.float64(2.0 ** 27 + 1)  # Veltkamp's splitter for binary64


def two_sum(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, e) with a - b = s + e exactly (Knuth's TwoSum on a and -b), barring overflow."""
    s = a - b
    z = s - a
    return s, (a - (s - z)) - (b + z)


def two_prod(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, e) with x * y = p + e exactly (Dekker), where no split overflows and no
    partial product underflows."""
    p = x * y
    c = SPLIT * x
    xh = c - (c - x)
    xl = x - xh
    c = SPLIT * y
    yh = c - (c - y)
    yl = y - yh
    return p, ((xh * yh - p) + xh * yl + xl * yh) + xl * yl
