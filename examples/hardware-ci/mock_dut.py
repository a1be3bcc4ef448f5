"""A pure-Python stand-in for a ray/box RTL, to show the testbench wiring.

It has the ports of the authors' ``Ray_AABB`` (x0 y0 z0 x1 y1 z1 x2 y2 z2 divx divy divz
as words, the parallel flags x y z, one output ``hit_miss``) and a fixed pipeline latency:
a vector driven at cycle t comes out at cycle t + LATENCY. Inside, it decodes the words
with :mod:`raabb.rtl` and decides with raabb's own gmpy2 model
(:func:`raabb.run.decide_scalar`), so it is correct unless a fault is injected. Replace
it with your simulator; the driver, monitor and scoreboard stay.
"""

from __future__ import annotations

import collections
import dataclasses

from raabb import algorithms, rtl
from raabb.run import decide_scalar

#: cycles from a vector on the inputs to its decision on hit_miss (the authors' testbench
#: starts comparing 34 cycles after reset)
LATENCY = 34


@dataclasses.dataclass(frozen=True)
class Fault:
    """Force the decision of the ``row``-th vector through the pipe to ``value``."""

    row: int
    value: int

    @classmethod
    def parse(cls, text: str) -> "Fault":
        """``stuck0:ROW`` or ``stuck1:ROW``."""
        kind, _, row = text.partition(":")
        if kind not in ("stuck0", "stuck1") or not row.isdigit():
            raise ValueError(f"a fault is stuck0:ROW or stuck1:ROW; got {text!r}")
        return cls(int(row), int(kind[-1]))


class MockRayBoxDut:
    """One vector in per cycle, one decision out per cycle after :data:`LATENCY`."""

    def __init__(self, manifest: dict, fault: Fault | None = None) -> None:
        self.fmt = rtl.manifest_format(manifest)
        self.port_fmt = rtl.manifest_format(manifest, "ports")
        self.sem = rtl.manifest_semantics(manifest)
        self.encoding = manifest["encoding"]
        self.alg = algorithms.get(manifest["algorithm"])
        self.fault = fault
        self._pipe: collections.deque = collections.deque([None] * LATENCY)
        self._accepted = 0

    def clock(self, words: list[str] | None, flags: list[int] | None) -> int | None:
        """One rising edge: take this cycle's inputs (None: no valid vector), return the
        decision leaving the pipeline (None: no valid output this cycle)."""
        out = self._pipe.popleft()
        self._pipe.append(None if words is None else self._decide(words, flags or [0, 0, 0]))
        return out

    def _decide(self, words: list[str], flags: list[int]) -> int:
        vals = rtl.decode(words, self.port_fmt, self.encoding).reshape(1, 12)
        vec = rtl.vectors_from_ports(vals, [bool(f) for f in flags])
        hit, _ = decide_scalar(self.alg, self.fmt, vec, 0, self.sem)
        row, self._accepted = self._accepted, self._accepted + 1
        if self.fault is not None and self.fault.row == row:
            return self.fault.value
        return int(hit)
