"""Run every benchmark once, each with its default (bounded) settings; `make bench`.

Each script prints its own table and writes JSON to benchmarks/out/<name>.json. None of
them is part of the test suite: speed and memory targets are measured here, as ratios
against a baseline in the same run where the issue asks for ratios.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).parent
SCRIPTS = [
    ("estimator", ["bench_estimator.py"]),
    ("sweep", ["bench_sweep.py"]),
    ("prove", ["bench_prove.py", "--quick"]),
    ("scene", ["bench_scene.py"]),
    ("service", ["bench_service.py", "--seconds", "30"]),
]


def main() -> int:
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    failed = []
    for name, cmd in SCRIPTS:
        print(f"=== {name}: {' '.join(cmd)}", flush=True)
        r = subprocess.run([sys.executable, str(HERE / cmd[0]), *cmd[1:], "--json",
                            str(out / f"{name}.json")])
        if r.returncode != 0:
            failed.append(name)
    if failed:
        print("failed:", ", ".join(failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
