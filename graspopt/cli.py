"""Command line: ``graspopt solve FILE [--backend NAME] [--json]`` and ``graspopt backends``.

Exit codes: 0 optimal, 1 solved but not optimal (infeasible, unbounded, numerical failure; the
status is printed), 2 bad input (malformed file, unknown backend, missing extra; one line on
stderr naming the file and what is wrong), 3 internal error. Nothing is written to disk.
``--json`` prints strict JSON (``null`` where a number is not finite).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

import numpy as np

from .backends import BACKENDS, available_backends, solve
from .errors import GraspOptError
from .io import load_problem
from .solution import Solution


def _strict(obj: Any) -> Any:
    """Return ``obj`` with every non-finite float replaced by ``None`` (strict JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _strict(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _solution_json(sol: Solution) -> dict[str, Any]:
    def arr(a: Any) -> Any:
        return None if a is None else np.asarray(a, dtype=float).tolist()

    out: dict[str, Any] = {
        "status": sol.status.value,
        "backend": sol.backend,
        "raw_status": sol.raw_status,
        "iterations": sol.iterations,
        "solve_time_s": sol.solve_time,
        "objective": None if not np.isfinite(sol.objective) else sol.objective,
        "forces_N": arr(sol.forces) if sol.ok else None,
        "normal_N": arr(sol.normal) if sol.ok else None,
        "torsions_Nm": arr(sol.torsions) if sol.ok else None,
        "margins_N": arr(sol.margins) if sol.ok else None,
    }
    if sol.residuals is not None:
        r = sol.residuals
        out["residuals"] = {
            "eq8_N": r.eq8,
            "eq9_Nm": r.eq9,
            "cone": r.cone.tolist(),
            "bounds": r.bounds.tolist(),
        }
    if sol.certificate is not None:
        c = sol.certificate
        out["certificate"] = {
            "direction": c.direction.tolist(),
            "gap": c.gap,
            "verified": c.verified,
        }
    return out


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line (exit 2), not usage + error."""

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` on one line and exit with 2."""
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def guarded(entry: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None, prog: str = "") -> int:
    """Run a command-line entry point so that nothing it does can end in a misleading exit code.

    A closed output pipe (``| head``) ends quietly with 0, Ctrl-C with 130, and any exception
    that escapes ``entry`` (an internal error: user errors are the entry's to report, exit 2)
    prints one line and returns 3, never Python's 1 (which the toolkit's commands use for
    answers such as "solved, not optimal"); ``GRASPOPT_DEBUG=1`` shows the traceback instead.
    Shared by every command line of the toolkit except :mod:`cpg`'s (which imports nothing of
    graspopt).
    """
    try:
        code = entry(argv)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        # the reader went away: nothing more can be said; keep Python quiet at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"{prog or 'graspopt'}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - an internal error must not look like an answer
        if os.environ.get("GRASPOPT_DEBUG"):
            raise
        print(
            f"{prog or 'graspopt'}: internal error: {type(exc).__name__}: {exc} (GRASPOPT_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 3


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (see the module docstring)."""
    return guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    ap = OneLineParser(prog="graspopt", description="Grasp force optimisation (Eqs 8-10).")
    sub = ap.add_subparsers(dest="cmd", required=True)
    ps = sub.add_parser("solve", help="solve a problem file (.json or .toml)")
    ps.add_argument("file")
    ps.add_argument("--backend", default="auto", help=f"one of {[b.name for b in BACKENDS]} or auto")
    ps.add_argument("--json", action="store_true", help="print the result as JSON")
    sub.add_parser("backends", help="list the backends and whether they are installed")
    args = ap.parse_args(argv)
    if args.cmd == "backends":
        have = set(available_backends())
        for b in BACKENDS:
            state = "installed" if b.name in have else f"missing (pip install 'graspopt[{b.extra}]')"
            print(f"{b.name:10s} {state}")
        return 0
    try:
        problem = load_problem(args.file)
        t0 = time.perf_counter()
        sol = solve(problem, backend=args.backend)
        wall = time.perf_counter() - t0  # set-up (structure, compilation) and solve, as the user waits
    except GraspOptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(_strict({**_solution_json(sol), "wall_time_s": wall}), indent=2, allow_nan=False))
    else:
        print(sol.summary())
        print(f"wall time: {1e3 * wall:.1f} ms (set-up and solve; the solve alone {1e3 * sol.solve_time:.1f} ms)")
    return 0 if sol.ok else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
