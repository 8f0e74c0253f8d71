"""Benchmark: network-steps per second of the numpy reference against the fast kernel.

Runs 30 s of the paper's oscillator at dt = 1 ms (30 000 RK4 steps) for batches of
B in {1, 100, 10000} networks, each backend in the same process, one core, and prints a
Markdown table with the ratio measured side by side. The fast kernel is also timed in a second
process with ``CPG_NUMBA_WIDE_VECTORS=1`` (LLVM's 256-bit vector preference lifted on AVX-512
machines; opt-in, as it changes numba's code generation for the whole process). Not a test:
machines are noisy.

Usage: ``python experiments/bench_cpg.py [--quick] [--method rk4|euler]``
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from datetime import date

import numpy as np
from _page import add_page_option, check_page, page_report

import cpg
from cpg.integrate import default_backend
from graspopt.cli import OneLineParser


def _time(batch: cpg.NetworkBatch, duration: float, backend: str, method: str, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        cpg.simulate(batch, duration, 1e-3, method=method, record_every=0, backend=backend)
        best = min(best, time.perf_counter() - t0)
    return best


SIZES = (1, 100, 10000)


def _fast_rates(net: cpg.Network, duration: float, method: str) -> dict[int, float]:
    """Network-steps/s of the numba kernel for every batch size of :data:`SIZES` (compiled first)."""
    cpg.simulate(cpg.NetworkBatch.repeat(net, 2), 0.01, 1e-3, method=method, record_every=0, backend="numba")
    steps = int(round(duration / 1e-3))
    return {B: B * steps / _time(cpg.NetworkBatch.repeat(net, B), duration, "numba", method, 3) for B in SIZES}


def _wide_rates(duration: float, method: str) -> dict[int, float]:
    """:func:`_fast_rates` in a fresh process with ``CPG_NUMBA_WIDE_VECTORS=1``."""
    env = dict(os.environ, CPG_NUMBA_WIDE_VECTORS="1")
    cmd = [sys.executable, __file__, "--method", method, "--wide-child", str(duration)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    return {int(b): float(v) for b, v in (line.split() for line in r.stdout.splitlines())}


def main() -> None:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 s of simulated time instead of 30 s")
    ap.add_argument("--method", default="rk4", choices=("rk4", "euler"))
    ap.add_argument("--wide-child", type=float, default=None, help=argparse.SUPPRESS)
    add_page_option(ap, "bench_cpg")
    args = ap.parse_args()
    if args.wide_child is not None:  # the second process: rates only
        for B, rate in _fast_rates(cpg.mutual_inhibition(), args.wide_child, args.method).items():
            print(B, rate)
        return
    check_page("bench_cpg.py", args.page)
    with page_report(args.page, "bench_cpg"):
        duration = 3.0 if args.quick else 30.0
        have_fast = default_backend() == "numba"
        net = cpg.mutual_inhibition()
        fast = _fast_rates(net, duration, args.method) if have_fast else {}
        wide = _wide_rates(duration, args.method) if have_fast else {}
        print(f"# CPG integration benchmark ({args.method}, dt = 1 ms, {duration:g} s simulated)")
        print(
            f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"python {platform.python_version()}, numpy {np.__version__}, one core used; {date.today()}"
        )
        print()
        print("| B | numpy ref [steps/s] | fast kernel [steps/s] | ratio | CPG_NUMBA_WIDE_VECTORS=1 [steps/s] |")
        print("|---:|---:|---:|---:|---:|")
        for B in SIZES:
            batch = cpg.NetworkBatch.repeat(net, B)
            # the numpy reference is slow at large B: time a shorter run and scale (steps/s is
            # independent of the duration for a fixed-step integrator)
            ref_dur = duration if B < 10000 else duration / 10
            t_ref = _time(batch, ref_dur, "numpy", args.method, 1)
            ref_rate = B * int(round(ref_dur / 1e-3)) / t_ref
            if have_fast:
                print(f"| {B} | {ref_rate:.3g} | {fast[B]:.3g} | {fast[B] / ref_rate:.1f}x | {wide[B]:.3g} |")
            else:
                print(f"| {B} | {ref_rate:.3g} | (numba not installed) | - | - |")


if __name__ == "__main__":
    main()
