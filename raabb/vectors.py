"""Test vectors: (ray, box) pairs as the RTL takes them, all binary64.

A vector is origin (3), inverse direction (3), box min (3), box max (3) and the three
parallel flags. :class:`Vectors` holds n of them as (n, 3) arrays.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

FIELDS = ("origin", "inv_dir", "box_min", "box_max", "parallel")


@dataclasses.dataclass
class Vectors:
    """n (ray, box) vectors; float64 (n, 3) arrays and a bool (n, 3) parallel array."""

    origin: np.ndarray
    inv_dir: np.ndarray
    box_min: np.ndarray
    box_max: np.ndarray
    parallel: np.ndarray

    def __post_init__(self) -> None:
        for f in FIELDS[:4]:
            setattr(self, f, np.ascontiguousarray(getattr(self, f), dtype=np.float64).reshape(-1, 3))
        self.parallel = np.ascontiguousarray(self.parallel, dtype=bool).reshape(-1, 3)

    def __len__(self) -> int:
        return int(self.origin.shape[0])

    def __getitem__(self, idx: Any) -> "Vectors":
        if isinstance(idx, (int, np.integer)):
            idx = slice(int(idx), int(idx) + 1)
        return Vectors(*(getattr(self, f)[idx] for f in FIELDS))

    @classmethod
    def concat(cls, parts: list["Vectors"]) -> "Vectors":
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))

    @classmethod
    def empty(cls) -> "Vectors":
        z = np.zeros((0, 3))
        return cls(z, z, z, z, np.zeros((0, 3), bool))

    @classmethod
    def from_rows(cls, rows: list[dict]) -> "Vectors":
        """From dicts with the five fields (each a length-3 sequence)."""
        return cls(*(np.array([r[f] for r in rows], dtype=bool if f == "parallel" else float)
                     .reshape(-1, 3) for f in FIELDS))

    def row(self, i: int) -> dict:
        """Vector i as a dict of Python lists (floats and bools)."""
        return {f: [bool(v) if f == "parallel" else float(v) for v in getattr(self, f)[i]]
                for f in FIELDS}

    def row_hex(self, i: int) -> dict:
        """Vector i with floats written as ``float.hex()`` strings (round-trip exact)."""
        r = self.row(i)
        return {f: (v if f == "parallel" else [float(x).hex() for x in v]) for f, v in r.items()}

    def equals(self, other: "Vectors") -> bool:
        """Bit-for-bit equality (signed zeros told apart)."""
        if len(self) != len(other):
            return False
        for f in FIELDS[:4]:
            if not np.array_equal(getattr(self, f).view(np.uint64), getattr(other, f).view(np.uint64)):
                return False
        return bool(np.array_equal(self.parallel, other.parallel))
