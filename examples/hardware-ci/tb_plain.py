"""The testbench in plain Python: drive the mock DUT from a `raabb vectors` directory.

    python tb_plain.py build/vectors [--fault stuck0:17] [--out FILE]

Reads ``inputs.hex`` and ``parallel.hex`` as a Verilog testbench's ``$readmemh`` would (12
words and 3 flags a vector), drives one vector a cycle, collects ``hit_miss`` after the
pipeline latency, scores every decision with the scoreboard, and writes the decisions to
``hit_miss.txt`` (one 0/1 a line: what ``raabb check --rtl-results`` reads). Exits with
the scoreboard's code: 0 pass, 1 false miss, 5 mismatch.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from mock_dut import LATENCY, Fault, MockRayBoxDut
from raabb import rtl
from scoreboard import Scoreboard


def load_stimulus(vdir: pathlib.Path) -> tuple[dict, list[str], list[int], np.ndarray, np.ndarray]:
    """The manifest, the port words, the flags, and the expected model/exact columns."""
    doc = rtl.read_manifest(vdir)
    words = [t[0] for _, t in rtl.read_lines(vdir / doc["files"]["inputs"])]
    flags = [int(t[0]) for _, t in rtl.read_lines(vdir / doc["files"]["parallel"])]
    exp = np.array([[t == "1" for t in toks]
                    for _, toks in rtl.read_lines(vdir / doc["files"]["expected"])])
    return doc, words, flags, exp[:, 0], exp[:, 1]


def simulate(vdir: pathlib.Path, fault: Fault | None = None,
             log=print) -> tuple[np.ndarray, Scoreboard]:
    """Run every vector through the mock DUT; the DUT's decisions and the scoreboard."""
    doc, words, flags, model, exact = load_stimulus(vdir)
    n = len(model)
    dut = MockRayBoxDut(doc, fault)
    sb = Scoreboard(model, exact, log=log)
    for cycle in range(n + LATENCY):
        if cycle < n:                                         # driver
            vin, fin = words[12 * cycle:12 * cycle + 12], flags[3 * cycle:3 * cycle + 3]
            sb.expect(cycle)
        else:
            vin = fin = None
        out = dut.clock(vin, fin)
        if out is not None:                                   # monitor
            sb.got(out)
    return sb.rtl, sb


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vectors", type=pathlib.Path, help="a raabb vectors --out directory")
    ap.add_argument("--fault", type=Fault.parse, default=None, help="stuck0:ROW or stuck1:ROW")
    ap.add_argument("--out", type=pathlib.Path, default=None,
                    help="where to write the decisions [default: VECTORS/hit_miss.txt]")
    args = ap.parse_args(argv)
    hits, sb = simulate(args.vectors, args.fault)
    out = args.out or args.vectors / rtl.read_manifest(args.vectors)["files"]["rtl_results"]
    out.write_text("# hit_miss of the mock DUT, one vector a line\n"
                   + "".join(f"{int(h)}\n" for h in hits))
    print(sb.summary())
    print(f"decisions written to {out}")
    return sb.result().exit_code


if __name__ == "__main__":
    sys.exit(main())
