"""Grasp-force planning of the holding fingers: the GFO behind the pymunk plant's grip.

For the holding contacts on the cylinder, :mod:`graspopt` (soft linear contacts, minimum total
normal force, ``f_min``/``f_max`` bounds, one reused Clarabel solver per contact set) finds the
forces that deliver the torque ``load_torque + bearing_friction * w_cmd`` [N m]; the set-points
are its normal forces times ``1 + margin``. An infeasible GFO (e.g. ``mu`` too low for the load)
squeezes at ``f_max`` and is reported.

It is re-solved only when the holding set changes, the required torque changes by more than 2 %
(of itself, or of the torque the fingers' pre-load ``f_min`` alone carries, whichever is larger)
or the contacts' angles *relative to each other* have changed by more than ``angle_tol`` since the
last solve (the problem is invariant to a common rotation, so a grasp turning with the object is
not re-solved).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["GripPlanner"]


class GripPlanner:
    """Normal-force set-points of the holding fingers, re-solved only when the grasp changes.

    Parameters
    ----------
    n_fingers : int
        ``F``.
    radius : float
        Object radius [m].
    friction : (float, float)
        ``mu`` [-] and torsional friction ``mu_t`` [m] of the contacts.
    load : (float, float)
        Resisting torque [N m] and viscous bearing friction [N m s/rad] the fingers overcome.
    bounds : (float, float)
        ``f_min``, ``f_max``: normal-force bounds of a holding finger [N].
    margin : float
        Relative safety margin on the optimal normal forces.
    angle_tol : float
        Change of the contacts' relative angles [rad] that triggers a re-solve.
    """

    def __init__(
        self,
        n_fingers: int,
        radius: float,
        friction: tuple[float, float],
        load: tuple[float, float],
        bounds: tuple[float, float],
        margin: float = 0.3,
        angle_tol: float = 0.05,
    ) -> None:
        self.F = int(n_fingers)
        self.radius = float(radius)
        self.mu, self.mu_t = (float(x) for x in friction)
        self.load_torque, self.bearing_friction = (float(x) for x in load)
        self.f_min, self.f_max = (float(x) for x in bounds)
        self.margin = float(margin)
        self.angle_tol = float(angle_tol)
        #: normal-force set-point of each finger [N] (0 for free fingers)
        self.f_set = np.zeros(self.F)
        #: False when the last solve was infeasible
        self.ok = True
        #: grasp force optimisations actually solved
        self.solves = 0
        self._key: tuple[Any, ...] | None = None
        self._solvers: dict[Any, Any] = {}
        # torque the pre-load alone carries per holding finger: changes of the required torque
        # far below it leave the GFO at its lower bounds and are not re-solved
        self._tau_floor = self.f_min * self.mu * self.radius

    def required_torque(self, omega_cmd: float) -> float:
        """Torque the fingers must deliver [N m] at the commanded speed ``omega_cmd`` [rad/s]."""
        return self.load_torque + self.bearing_friction * max(omega_cmd, 0.0)

    def needs_solve(self, idx: tuple[int, ...], tau: float, rel: Sequence[float]) -> bool:
        """Whether the holding set ``idx``, torque ``tau`` and relative angles ``rel`` call for a re-solve."""
        if self._key is None:
            return True
        k_idx, k_tau, k_rel = self._key
        if k_idx != idx or abs(tau - k_tau) > 0.02 * max(abs(k_tau), self._tau_floor * len(idx)):
            return True
        # differences modulo 2 pi: opposite contacts sit at +-pi from the first, and rounding
        # may put them on either side
        moved = max((abs(math.remainder(a - b, 2 * math.pi)) for a, b in zip(rel, k_rel)), default=0.0)
        return moved >= self.angle_tol

    def problem(self, angles: Sequence[float], tau: float) -> Any:
        """Return the :class:`graspopt.GraspProblem` of contacts at world ``angles`` [rad] carrying ``tau`` [N m]."""
        import graspopt as go

        r = self.radius
        contacts = tuple(
            go.Contact(
                np.array([r * math.cos(a), r * math.sin(a), 0.0]),
                np.array([-math.cos(a), -math.sin(a), 0.0]),
                mu=self.mu,
                model=go.ContactModel.SOFT_LINEAR,
                mu_t=self.mu_t,
                f_min=self.f_min,
                f_max=self.f_max,
            )
            for a in angles
        )
        return go.GraspProblem(contacts, m_ext=np.array([0.0, 0.0, -tau]))

    def update(
        self, holding: Sequence[bool], omega_cmd: float, tips: Sequence[tuple[float, float]]
    ) -> NDArray[np.float64]:
        """Set-points [N] (F,) for the fingers ``holding`` with tips at ``tips`` ((x, y) [m] each)."""
        idx = tuple(i for i in range(self.F) if holding[i])
        if not idx:
            self.f_set[:] = 0.0
            self.ok = True
            self._key = None
            return self.f_set
        tau = self.required_torque(omega_cmd)
        angs = [math.atan2(tips[i][1], tips[i][0]) for i in idx]
        rel = [math.remainder(a - angs[0], 2 * math.pi) for a in angs]
        if not self.needs_solve(idx, tau, rel):
            return self.f_set
        import graspopt as go

        problem = self.problem(angs, tau)
        solver = self._solvers.get(problem.structure)
        if solver is None:
            solver = self._solvers[problem.structure] = go.make_solver(problem, "clarabel")
        sol = solver.solve(problem)
        self.solves += 1
        self.f_set[:] = 0.0
        if sol.ok:
            self.f_set[list(idx)] = np.maximum(self.f_min, sol.normal * (1.0 + self.margin))
            self.ok = True
        else:
            self.f_set[list(idx)] = self.f_max
            self.ok = False
        self._key = (idx, tau, rel)
        return self.f_set
