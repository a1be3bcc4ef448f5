"""The scoreboard under cocotb, against a real ray/box RTL (optional; untested here).

cocotb is not a dependency of raabb. With cocotb and a simulator installed, run this
module as the cocotb test of your top level, e.g. for the authors' ``Ray_AABB_11_1``::

    raabb vectors --mant 1 --exp 11 --subnormals ftz --algorithm interval \\
        --ports narrow --port-rounding rtz --workload uniform --n 10000 --out build/vectors
    RAABB_VECTORS=build/vectors RAABB_LATENCY=34 make SIM=icarus \\
        TOPLEVEL=Ray_AABB_11_1 MODULE=cocotb_ray_aabb VERILOG_SOURCES=...

(the authors' RTL has ports of the datapath's width, so it takes ``--ports narrow``; an
RTL whose phase 1 rounds wider inputs takes the default ``--ports wide``). The driver
puts one vector a cycle on the ports; from cycle RAABB_LATENCY on, the monitor hands
``hit_miss`` to the same :class:`scoreboard.Scoreboard` the plain-Python testbench uses.
Without cocotb, importing this module defines no test.
"""

from __future__ import annotations

import os
import pathlib

try:
    import cocotb
    from cocotb.clock import Clock
    from cocotb.triggers import RisingEdge
except ImportError:      # plain Python: tb_plain.py is the runnable testbench
    cocotb = None

from scoreboard import Scoreboard
from tb_plain import load_stimulus

#: the RTL's port names in inputs.hex order (the authors call the inverse direction div*)
RTL_PORTS = ("x0", "y0", "z0", "x1", "y1", "z1", "x2", "y2", "z2", "divx", "divy", "divz")

if cocotb is not None:
    @cocotb.test()
    async def ray_box_agrees_with_raabb(dut):
        """Every decision of the DUT equals raabb's model, and nothing is falsely missed."""
        vdir = pathlib.Path(os.environ["RAABB_VECTORS"])
        latency = int(os.environ.get("RAABB_LATENCY", "34"))
        _, words, flags, model, exact = load_stimulus(vdir)
        sb = Scoreboard(model, exact, log=dut._log.error)
        cocotb.start_soon(Clock(dut.clk, 10, "ns").start())
        dut.rst.value = 1
        for _ in range(3):
            await RisingEdge(dut.clk)
        dut.rst.value = 0
        n = len(model)
        for cycle in range(n + latency):
            if cycle < n:
                for name, w in zip(RTL_PORTS, words[12 * cycle:12 * cycle + 12]):
                    getattr(dut, name).value = int(w, 16)
                for name, f in zip("xyz", flags[3 * cycle:3 * cycle + 3]):
                    getattr(dut, name).value = f
                sb.expect(cycle)
            await RisingEdge(dut.clk)
            if cycle >= latency:
                sb.got(int(dut.hit_miss.value))
        dut._log.info(sb.summary())
        assert sb.result().exit_code == 0, sb.summary()
