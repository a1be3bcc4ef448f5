"""A second solver's opinion on a query, through SMT-LIB 2 (``--solver cvc5|bitwuzla``).

Solvers are not trusted alone: the prover sends each query z3 answered to a second solver
and treats a disagreement as an error (never a verdict), with the query saved.

* cvc5 (PyPI ``cvc5``) reads z3's SMT-LIB 2 text: the abstract queries (QF_NRA with
  booleans) directly; the bit-precise ones lowered to bit-vectors (cvc5's default FP
  solver takes only binary32/64 sorts).
* Bitwuzla's PyPI build accepts only the standard float sorts, so bit-precise queries are
  first lowered to bit-vectors by z3's ``fpa2bv`` tactic; it has no real arithmetic, so it
  answers only bit-precise queries.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any

import z3

from raabb.errors import BackendUnavailable

SOLVERS = ("cvc5", "bitwuzla")


def smt2_text(assertions: list[Any], *, lower_fp: bool = False) -> str:
    """SMT-LIB 2 text of the assertions (lower_fp: FP lowered to bit-vectors first)."""
    # in the assertions' own context (the prover solves each query in a fresh one)
    ctx = assertions[0].ctx if assertions else z3.main_ctx()
    s = z3.Solver(ctx=ctx)
    if lower_fp:
        g = z3.Goal(ctx=ctx)
        g.add(*assertions)
        lowered = z3.Then("simplify", "fpa2bv", "simplify", ctx=ctx)(g)
        s.add(lowered.as_expr())
    else:
        s.add(*assertions)
    return s.to_smt2()


def supports(name: str, kind: str) -> bool:
    """Whether solver ``name`` can answer a query of ``kind`` (abstract | bit-precise)."""
    return name == "cvc5" or kind == "bit-precise"


def opinion(name: str, assertions: list[Any], timeout: float, *, kind: str) -> tuple[str, str]:
    """The second solver's answer: ('proved' | 'violated' | 'unknown', the SMT-LIB text)."""
    if name == "cvc5":
        try:
            import cvc5
        except ImportError as e:
            raise BackendUnavailable("--solver cvc5 needs cvc5: pip install cvc5") from e
        # cvc5's default FP solver takes only binary32/64 sorts (its --fp-exp solver has
        # known wrong answers): bit-precise queries go as bit-vectors, like bitwuzla's
        text = smt2_text(assertions, lower_fp=(kind == "bit-precise"))
        slv = cvc5.Solver()
        slv.setOption("tlimit-per", str(max(1, int(timeout * 1000))))
        slv.setLogic("ALL")
        sm = cvc5.SymbolManager(slv)
        parser = cvc5.InputParser(slv, sm)
        parser.setStringInput(cvc5.InputLanguage.SMT_LIB_2_6, text, "raabb-query")
        result = "unknown"
        while True:
            cmd = parser.nextCommand()
            if cmd.isNull():
                break
            out = cmd.invoke(slv, sm)
            if "check-sat" in str(cmd):
                result = out.strip()
            elif out.strip().startswith("(error"):
                return "unknown", text
        return {"unsat": "proved", "sat": "violated"}.get(result, "unknown"), text
    if name == "bitwuzla":
        if kind != "bit-precise":
            return "unknown", ""
        try:
            import bitwuzla
        except ImportError as e:
            raise BackendUnavailable("--solver bitwuzla needs bitwuzla: pip install bitwuzla") from e
        text = smt2_text(assertions, lower_fp=True)
        fd, path = tempfile.mkstemp(suffix=".smt2")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text.replace("(check-sat)", ""))
            tm = bitwuzla.TermManager()
            opts = bitwuzla.Options()
            opts.set(bitwuzla.Option.TIME_LIMIT_PER, max(1, int(timeout * 1000)))
            parser = bitwuzla.Parser(tm, opts)
            parser.parse(path, True, True)
            r = parser.bitwuzla().check_sat()
        finally:
            os.unlink(path)
        return ({bitwuzla.Result.UNSAT: "proved", bitwuzla.Result.SAT: "violated"}
                .get(r, "unknown"), text)
    raise ValueError(name)
