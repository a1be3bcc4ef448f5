"""Make proofs slow on purpose, so timeout, deadline and cancellation tests cannot race a
fast machine (CI once finished a proof inside the 0.5 s meant to cut it short)."""

from __future__ import annotations

import time


def slow_queries(monkeypatch, seconds: float = 2.0) -> None:
    """Make every worker query take at least `seconds` (the pool forks after this, so the
    workers run the patched function): a timeout then cannot race a fast machine."""
    from proofs import prover

    def slowed(solve):
        def slow(task, t0):
            time.sleep(seconds)
            return solve(task, t0)
        return slow

    for name in ("_solve_axis", "_solve_cross", "_solve_whole"):
        monkeypatch.setattr(prover, name, slowed(getattr(prover, name)))
