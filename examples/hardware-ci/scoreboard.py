"""A cocotb-style scoreboard with raabb as the reference model.

The driver tells the scoreboard what it sent (:meth:`Scoreboard.expect`, in order); the
monitor hands it what the DUT said (:meth:`Scoreboard.got`). Every decision is compared
as it arrives, so a log shows the first bad cycle; :meth:`Scoreboard.result` scores the
run with :func:`raabb.rtl.compare`, which tells a false miss (the DUT misses a box the ray
hits: exit 1) from a mismatch with the model (exit 5), as ``raabb check --rtl-results``
does. It runs in plain Python and inside a cocotb test alike (it never awaits).
"""

from __future__ import annotations

import collections
from collections.abc import Callable

import numpy as np

from raabb import rtl


class Scoreboard:
    """Compares the DUT's decisions with raabb's, in order.

    Args:
        model: the model's decision per row (``expected.txt`` column 1, or a remote Check).
        exact: the exact answer per row (column 2).
        log: where mismatches are reported as they happen (cocotb: ``dut._log.error``).
    """

    def __init__(self, model: np.ndarray, exact: np.ndarray,
                 log: Callable[[str], None] = print) -> None:
        self.model = np.asarray(model, bool)
        self.exact = np.asarray(exact, bool)
        self.log = log
        self._pending: collections.deque[int] = collections.deque()
        self.rtl = np.zeros(len(self.model), bool)
        self.seen = 0

    def expect(self, row: int) -> None:
        """The driver sent vector ``row``."""
        self._pending.append(row)

    def got(self, hit: int) -> None:
        """The monitor saw the DUT's decision for the oldest vector in flight."""
        if not self._pending:
            raise AssertionError("the DUT produced a decision nobody asked for")
        row = self._pending.popleft()
        self.rtl[row] = bool(hit)
        self.seen += 1
        if bool(hit) != self.model[row]:
            what = ("FALSE MISS" if self.exact[row] and not hit else "mismatch")
            self.log(f"row {row}: DUT {int(hit)}, raabb model {int(self.model[row])}, exact "
                     f"{int(self.exact[row])}: {what}")

    def result(self) -> rtl.RtlComparison:
        """The run's score; every vector must have come back."""
        if self._pending or self.seen != len(self.model):
            raise AssertionError(f"{self.seen} of {len(self.model)} decisions came back "
                                 f"({len(self._pending)} still in flight)")
        return rtl.compare(self.rtl, self.model, self.exact)

    def summary(self) -> str:
        c = self.result()
        d = c.as_dict()
        return (f"scoreboard: {d['n']} vectors, {d['agree']} agree with raabb; "
                f"{len(d['false_misses'])} false misses, {len(d['mismatches'])} mismatches; "
                f"DUT false hits {d['rtl_false_hits']}; exit {c.exit_code}")
