"""Benchmark: wall time of one 30 s episode, pymunk plant beside the kinematic plant.

1 ms physics, 100 Hz control, the calibrated default scenario at 50 mm (a load torque of
2 mN m for the pymunk plant so the GFO has work to do). Prints both, with the split between
plant (of which Chipmunk's physics steps and the GFO), controller and CPG, as a Markdown table.
Targets (issue D): pymunk <= 0.3 s, kinematic >= 10x faster than pymunk. The GFO inside the
pymunk plant uses a reused Clarabel solver per contact set and re-solves only when the holding
set, the required torque (2 %) or the contacts' relative angles (0.05 rad) change; the number
of re-solves is printed.

The kinematic plant runs as one compiled kernel (:mod:`sim2d._fastloop`, identical results to
the Python controller, which is timed as well); the compiled loop's time is reported in the
controller column. The pymunk plant runs the same compiled controller per tick around its
``step`` (``run_episode(..., fast=False)`` is the Python controller, timed as well).

Usage: ``python experiments/bench_sim.py``
"""

from __future__ import annotations

import os
import platform
import time
from datetime import date

from sim2d import default_scenario, run_episode


def main() -> None:
    base = default_scenario(diameter=0.050, duration=30.0, warmup=0.0, load_torque=0.002)
    run_episode(base.with_(duration=1.0))  # compile/load numba kernels outside the timing
    rows = []
    for label, plant, fast in (
        ("kinematic (compiled loop)", "kinematic", None),
        ("kinematic (Python reference loop)", "kinematic", False),
        ("pymunk (compiled controller)", "pymunk", None),
        ("pymunk (Python controller)", "pymunk", False),
    ):
        best = None
        for _ in range(3):
            t0 = time.perf_counter()
            ep = run_episode(base.with_(plant=plant), fast=fast)
            el = time.perf_counter() - t0
            if best is None or el < best[0]:
                best = (el, {**ep.wall_time, **ep.counts})
        rows.append((label, *best))
    print(
        f"# Sandbox benchmark ({date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used)\n"
    )
    print(
        "| plant | 30 s episode [s] | real-time factor | plant [s] | of which physics [s] | of which GFO [s] "
        "| controller [s] | CPG [s] |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")

    def cell(wt: dict[str, float], key: str) -> str:
        return f"{wt[key]:.3f}" if key in wt else "–"

    for plant, el, wt in rows:
        print(
            f"| {plant} | {el:.3f} | {30.0 / el:.0f}x | {wt['plant']:.3f} | {cell(wt, 'physics')} | "
            f"{cell(wt, 'gfo')} | {wt['controller']:.3f} | {wt['cpg']:.3f} |"
        )
    kin, pym = rows[0][1], rows[2][1]
    solves = int(rows[2][2].get("gfo_solves", 0))
    print(
        f"\npymunk target <= 0.3 s: {'met' if pym <= 0.3 else 'NOT met'} ({pym:.3f} s, GFO re-solved {solves} times in "
        f"3000 ticks through a reused Clarabel solver); kinematic >= 10x faster than pymunk: "
        f"{'met' if pym / kin >= 10 else 'NOT met'} ({pym / kin:.1f}x)."
    )


if __name__ == "__main__":
    main()
