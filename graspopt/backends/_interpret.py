"""Status interpretation shared by the conic backends that speak Clarabel's status names.

Map (raw name -> :class:`~graspopt.Status`): ``Solved`` -> optimal; ``AlmostSolved`` ->
optimal if the recomputed residuals pass, else numerical failure; ``PrimalInfeasible`` /
``AlmostPrimalInfeasible`` (and ``InsufficientProgress``, ``NumericalError``,
``MaxIterations``) -> infeasible when the equilibrium multipliers verify as a certificate,
otherwise the problem is re-checked with its feasibility version (docs/paper_readings.md §7);
``DualInfeasible`` / ``AlmostDualInfeasible`` -> unbounded; anything else -> numerical failure.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..problem import GraspProblem, Objective, ObjectiveKind
from ..solution import Solution, Status, verify_certificate

__all__ = ["ACCEPT_TOL", "interpret"]

#: residual tolerance (relative to 1 + ||w|| + max |x|) accepted for "almost solved" answers
ACCEPT_TOL = 1e-6

_MAYBE_INFEASIBLE = (
    "PrimalInfeasible",
    "AlmostPrimalInfeasible",
    "InsufficientProgress",
    "NumericalError",
    "MaxIterations",
)


def interpret(
    backend: str,
    problem: GraspProblem,
    name: str,
    x: NDArray[np.float64] | None,
    z: NDArray[np.float64] | None,
    *,
    elapsed: float,
    iterations: int,
    resolve: Callable[[GraspProblem], Solution],
    raw_status: str | None = None,
    conic_pair: bool = False,
) -> Solution:
    """Turn a raw conic answer into a :class:`~graspopt.Solution`.

    Parameters
    ----------
    backend : str
        Backend name recorded in the solution.
    problem : GraspProblem
        The problem solved.
    name : str
        Raw status name (Clarabel's vocabulary).
    x : ndarray or None, shape (>= n_vars,)
        Primal answer (used when solved).
    z : ndarray or None, shape (m,)
        Dual answer; its first 6 entries (equilibrium rows) are the certificate candidate.
    elapsed : float
        Solve time [s].
    iterations : int
        Iterations taken.
    resolve : callable
        Solves another problem with the same backend (used for the feasibility re-check).
    raw_status : str, optional
        The backend's own status text, recorded in the solution (default ``name``), for
        backends whose vocabulary was mapped onto Clarabel's names.
    conic_pair : bool
        ``x`` and ``z`` are the full primal-dual pair of the conic form of :mod:`._conic`
        (native, clarabel): an optimal solution keeps them for :func:`graspopt.sensitivities`.
    """
    nx = problem.n_vars
    common: dict[str, Any] = {"solve_time": elapsed, "iterations": iterations, "raw_status": raw_status or name}
    if name in ("Solved", "AlmostSolved") and x is not None:
        xv = np.asarray(x)[:nx]
        conic = (np.asarray(x, dtype=float), np.asarray(z, dtype=float)) if conic_pair and z is not None else None
        out = Solution.from_x(problem, xv, Status.OPTIMAL, backend, conic=conic, **common)
        if name == "AlmostSolved" and out.residuals is not None:
            scale = 1.0 + float(np.linalg.norm(problem.required_wrench())) + float(np.abs(xv).max(initial=0.0))
            if out.residuals.max > ACCEPT_TOL * scale:
                return Solution.from_x(problem, xv, Status.NUMERICAL_FAILURE, backend, **common)
        return out
    if name in _MAYBE_INFEASIBLE and z is not None:
        cert = verify_certificate(problem, np.asarray(z)[:6])
        if cert.verified:
            return Solution.from_x(problem, None, Status.INFEASIBLE, backend, certificate=cert, **common)
        if (
            name in ("PrimalInfeasible", "AlmostPrimalInfeasible")
            or problem.objective.kind is not ObjectiveKind.FEASIBILITY
        ):
            return _confirm(backend, problem, common, resolve)
        return Solution.from_x(problem, None, Status.NUMERICAL_FAILURE, backend, **common)
    if name in ("DualInfeasible", "AlmostDualInfeasible"):
        return Solution.from_x(problem, None, Status.UNBOUNDED, backend, **common)
    return Solution.from_x(problem, None, Status.NUMERICAL_FAILURE, backend, **common)


def _confirm(
    backend: str, problem: GraspProblem, common: dict[str, Any], resolve: Callable[[GraspProblem], Solution]
) -> Solution:
    """Confirm a doubtful infeasibility with the pure feasibility version (docs/paper_readings.md §7)."""
    if problem.objective.kind is ObjectiveKind.FEASIBILITY:
        return Solution.from_x(problem, None, Status.NUMERICAL_FAILURE, backend, **common)
    feas = problem.with_objective(Objective.feasibility())
    second = resolve(feas)
    common = dict(common, raw_status=f"{common['raw_status']} -> feasibility check: {second.raw_status}")
    if second.status is Status.INFEASIBLE:
        return Solution.from_x(problem, None, Status.INFEASIBLE, backend, certificate=second.certificate, **common)
    return Solution.from_x(problem, None, Status.NUMERICAL_FAILURE, backend, **common)
