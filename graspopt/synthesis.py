"""Grasp synthesis: contact locations on a surface that maximise the friction margin for a load.

The value optimised is the optimal value of the exact-cone problem ``max_margin`` (the smallest
friction margin ``f_n - f_required`` [N] over the contacts, with ``sum f_n <= budget``) for the
contacts placed at surface parameters ``u`` (2 per contact, :mod:`graspopt.surfaces`). Its
gradient comes without a further solve from :func:`graspopt.sensitivities` (envelope theorem),
carried to ``u`` through the surface's ``dp/du`` and ``dn/du``. scipy's L-BFGS-B climbs it
from ``starts`` random feasible placements (seeded); the best is returned.

A placement where the load cannot be held (the problem is infeasible, no margin) scores below
every feasible one, so the line search backs away from it.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .contact import Contact
from .errors import ParameterError
from .problem import GraspProblem, Objective
from .solution import Solution
from .surfaces import Surface

__all__ = ["SynthesisResult", "margin_and_gradient", "random_search", "synthesize"]

F64 = NDArray[np.float64]
#: contact fields a synthesis takes (the same for every contact)
CONTACT_FIELDS = ("mu", "model", "mu_t", "f_min", "f_max")
#: score of a placement that cannot hold the load (feasible margins are >= 0, the score is -margin)
INFEASIBLE_SCORE = 1.0


@dataclass(frozen=True)
class SynthesisResult:
    """The best placement found.

    Attributes
    ----------
    params : ndarray, shape (k, 2)
        Surface parameters of the contacts.
    problem : GraspProblem
        The grasp at those contacts (objective ``max_margin``).
    solution : Solution
        Its optimal forces.
    margin : float
        Smallest friction margin [N] (the optimal value).
    start_margins : list of float
        Final margin of every start (NaN where no feasible start was found).
    evaluations : int
        Problems solved.
    seconds : float
        Wall time [s].
    reachable : bool or None
        With a hand: whether every contact is reachable by its finger within the joint limits.
    """

    params: F64
    problem: GraspProblem
    solution: Solution
    margin: float
    start_margins: list[float] = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0
    reachable: bool | None = None


@dataclass
class _Setup:
    surface: Surface
    k: int
    contact: dict[str, Any]
    load: dict[str, F64]
    budget: float
    hand: Any = None
    reach_weight: float = 10.0
    solvers: dict[Any, Any] = field(default_factory=dict)
    count: int = 0

    def reach_penalty(self, points: list[F64]) -> float:
        """Joint-limit violation [rad] plus distance out of the workspace [m], weighted [N].

        Contact ``i`` is finger ``i``'s; each finger's closed-form IK (no clamping) is compared
        with the joint limits. 0 when every contact is reachable within the limits.
        """
        if self.hand is None:
            return 0.0
        from .hand.finger import finger_fk, finger_ik

        g = self.hand
        lengths = (g.l1, g.l2, g.l3)
        pen = 0.0
        for i, p in enumerate(points):
            t = p + np.array([0.0, 0.0, g.grasp_height])
            a1, a2, a3, good = finger_ik(g.base_positions[i], g.base_frames[i], lengths, t[0], t[1], t[2])
            for a, lo, hi in zip((a1, a2, a3), g.lower, g.upper, strict=True):
                pen += max(0.0, lo - a) + max(0.0, a - hi)
            if not good:
                q = finger_fk(g.base_positions[i], g.base_frames[i], lengths, a1, a2, a3)
                pen += 100.0 * float(np.linalg.norm(np.array(q) - t))  # 1 cm out of reach ~ 1 rad
        return self.reach_weight * pen

    def reach_gradient(self, u: F64) -> tuple[float, F64]:
        """:meth:`reach_penalty` at ``u`` and its gradient (central differences: the IK is cheap)."""
        grad = np.zeros_like(u)
        if self.hand is None:
            return 0.0, grad  # (without casting the k rays: on a mesh they are most of the work)
        pts = [self.surface.point(u[2 * i : 2 * i + 2])[0] for i in range(self.k)]
        pen = self.reach_penalty(pts)
        h = 1e-6
        for j in range(u.size):
            e = np.zeros_like(u)
            e[j] = h
            up = [self.surface.point((u + e)[2 * i : 2 * i + 2])[0] for i in range(self.k)]
            dn = [self.surface.point((u - e)[2 * i : 2 * i + 2])[0] for i in range(self.k)]
            grad[j] = (self.reach_penalty(up) - self.reach_penalty(dn)) / (2 * h)
        return pen, grad

    def problem(self, u: F64) -> tuple[GraspProblem, list[tuple[F64, F64]]]:
        cs, jac = [], []
        for i in range(self.k):
            p, n, dp, dn = self.surface.point(u[2 * i : 2 * i + 2])
            cs.append(Contact(p, n, **self.contact))
            jac.append((dp, dn))
        ld = self.load
        prob = GraspProblem(
            tuple(cs),
            objective=Objective.max_margin(self.budget),
            f_ext=ld.get("f_ext", np.zeros(3)),
            r_ext=ld.get("r_ext", np.zeros(3)),
            m_ext=ld.get("m_ext", np.zeros(3)),
        )
        return prob, jac

    def solve(self, prob: GraspProblem) -> Solution:
        from .backends import make_solver

        solver = self.solvers.get(prob.structure)
        if solver is None:
            solver = self.solvers[prob.structure] = make_solver(prob, "clarabel")
        self.count += 1
        out: Solution = solver.solve(prob)
        return out


def margin_and_gradient(setup: _Setup, u: F64) -> tuple[float, F64, Solution]:
    """Margin [N] at ``u`` (2k,) and its gradient w.r.t. ``u``; NaN margin where infeasible."""
    from .diff import sensitivities

    prob, jac = setup.problem(u)
    sol = setup.solve(prob)
    if not sol.ok:
        return math.nan, np.zeros_like(u), sol
    g = sensitivities(sol)
    grad = np.zeros_like(u)
    for i, (dp, dn) in enumerate(jac):
        grad[2 * i : 2 * i + 2] = g.positions[i] @ dp + g.normals[i] @ dn
    return float(sol.objective), grad, sol


def _setup(
    surface: Surface,
    n_contacts: int,
    load: Mapping[str, ArrayLike] | None,
    contact: dict[str, Any] | None,
    budget: float,
    hand: Any = None,
) -> _Setup:
    if not isinstance(surface, Surface):
        raise ParameterError("surface", type(surface).__name__, "a graspopt.surfaces.Surface")
    if isinstance(n_contacts, (bool, np.bool_)) or not isinstance(n_contacts, (int, np.integer)):
        raise ParameterError("n_contacts", n_contacts, "an integer in [2, 12]")
    n_contacts = int(n_contacts)
    if not 2 <= n_contacts <= 12:
        raise ParameterError("n_contacts", n_contacts, "an integer in [2, 12]")
    if isinstance(budget, (bool, np.bool_)) or not isinstance(budget, (int, float, np.integer, np.floating)):
        raise ParameterError("budget", budget, "a finite total normal force > 0 [N]")
    budget = float(budget)
    if not (math.isfinite(budget) and budget > 0):
        raise ParameterError("budget", budget, "a finite total normal force > 0 [N]")
    known = {"f_ext", "r_ext", "m_ext"}
    if load is not None and not isinstance(load, Mapping):
        raise ParameterError("load", type(load).__name__, "a mapping of f_ext, r_ext, m_ext (3 numbers each)")
    ld = dict(load or {})
    for key in ld:
        if key not in known:
            raise ParameterError(f"load.{key}", ld[key], "f_ext, r_ext or m_ext (3 numbers each)")
    if contact is not None and not isinstance(contact, Mapping):
        raise ParameterError("contact", type(contact).__name__, f"a mapping of {', '.join(CONTACT_FIELDS)}")
    for key in contact or {}:
        if key not in CONTACT_FIELDS:
            raise ParameterError(f"contact.{key}", contact[key], f"one of {', '.join(CONTACT_FIELDS)}")  # type: ignore[index]
    ct = {"mu": 0.5, "model": "soft_elliptic", "mu_t": 0.002, **(contact or {})}
    f_min = ct.get("f_min", 0.0)
    if isinstance(f_min, (int, float)) and math.isfinite(f_min) and n_contacts * f_min > budget:
        raise ParameterError("budget", budget, f"at least the contacts' f_min together ({n_contacts} x {f_min:g} N)")
    if hand is not None:
        from .hand import HandGeometry

        if not isinstance(hand, HandGeometry):
            raise ParameterError("hand", type(hand).__name__, "a graspopt.hand.HandGeometry")
        if n_contacts > hand.n_fingers:
            raise ParameterError("n_contacts", n_contacts, f"at most the hand's {hand.n_fingers} fingers")
    arrays = {}
    for key, value in ld.items():
        try:
            arrays[key] = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"load.{key}", value, f"3 finite numbers ({exc})") from None
    setup = _Setup(surface, n_contacts, ct, arrays, budget, hand)
    try:
        setup.problem(np.zeros(2 * n_contacts))  # validates the contact and load fields once
    except ParameterError as exc:
        if exc.field in known:
            raise ParameterError(f"load.{exc.field}", exc.value, exc.allowed) from None
        if exc.field.startswith("contacts["):  # every contact has the same fields: name the option's
            raise ParameterError(f"contact.{exc.field.split('.')[-1]}", exc.value, exc.allowed) from None
        raise
    return setup


def _progress_bar(progress: bool, starts: int, what: str) -> Any:
    """Return a tqdm bar over the starts on stderr, or None (not asked for, or tqdm not installed)."""
    if not progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # optional (the sweep extra): no bar, the same answer
        return None
    return tqdm(total=starts, desc=f"synthesis on {what}", unit="start", leave=False, file=sys.stderr)


def _random_u(rng: np.random.Generator, surface: Surface, k: int) -> F64:
    (a0, a1), (b0, b1) = surface.bounds()
    u = np.empty(2 * k)
    u[0::2] = rng.uniform(-math.pi, math.pi, k)
    u[1::2] = rng.uniform(b0, b1, k)
    return u


def synthesize(
    surface: Surface,
    n_contacts: int,
    load: Mapping[str, ArrayLike] | None = None,
    contact: dict[str, Any] | None = None,
    budget: float = 10.0,
    starts: int = 8,
    seed: int = 0,
    max_iter: int = 60,
    hand: Any = None,
    progress: bool = False,
) -> SynthesisResult:
    """Place ``n_contacts`` contacts on ``surface`` to maximise the smallest friction margin.

    Parameters
    ----------
    surface : Surface
        Where the contacts go (:mod:`graspopt.surfaces`).
    n_contacts : int
        ``k`` in [2, 12].
    load : dict, optional
        ``f_ext`` [N], ``r_ext`` [m], ``m_ext`` [N m] (3 numbers each) the grasp must hold.
    contact : dict, optional
        Contact fields for every contact: ``mu``, ``model``, ``mu_t``, ``f_min``, ``f_max``
        (default soft elliptic, mu 0.5, mu_t 2 mm).
    budget : float
        Largest total normal force [N] (the margin is measured within it).
    starts : int
        Random feasible starting placements (seeded by ``seed``).
    max_iter : int
        L-BFGS-B iterations per start.
    hand : HandGeometry, optional
        Contact ``i`` must be reachable by finger ``i`` within the joint limits (closed-form
        IK): unreachable placements are penalised (joint-limit violation and distance out of
        the workspace) and the result's ``reachable`` says whether the best one is.
    progress : bool
        Show a progress bar on stderr (one step per start, with the problems solved and the
        best margin so far) when tqdm is installed (the ``sweep`` extra); nothing otherwise.
        A run takes about ``starts * max_iter * 2`` solves, each of which places ``n_contacts``
        points on the surface (a mesh's cost grows with its faces: see
        :data:`graspopt.surfaces.MAX_MESH_FACES`).
    """
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    setup = _setup(surface, n_contacts, load, contact, budget, hand)
    if isinstance(starts, bool) or not isinstance(starts, int) or not 1 <= starts <= 1000:
        raise ParameterError("starts", starts, "an integer in [1, 1000]")
    rng = np.random.default_rng(seed)
    (a0, a1), (b0, b1) = surface.bounds()
    bounds = [(a0, a1), (b0, b1)] * n_contacts

    bar = _progress_bar(progress, starts, surface.describe())

    def fun(u: F64) -> tuple[float, F64]:
        m, g, _ = margin_and_gradient(setup, u)
        pen, dpen = setup.reach_gradient(u)
        if bar is not None:
            bar.set_postfix(solved=setup.count, best=None if best is None else round(best[0], 4), refresh=False)
        if math.isnan(m):
            return INFEASIBLE_SCORE + pen, dpen
        return -m + pen, -g + dpen

    best: tuple[float, F64] | None = None
    finals: list[float] = []
    try:
        for _ in range(starts):
            u0 = None
            for _try in range(50):  # a feasible start
                cand = _random_u(rng, surface, n_contacts)
                if not math.isnan(margin_and_gradient(setup, cand)[0]):
                    u0 = cand
                    break
            if u0 is None:
                finals.append(math.nan)
                if bar is not None:
                    bar.update(1)
                continue
            res = minimize(fun, u0, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": max_iter})
            m = -float(res.fun) if res.fun < INFEASIBLE_SCORE else math.nan  # margin less the reach penalty
            finals.append(m)
            if not math.isnan(m) and (best is None or m > best[0]):
                best = (m, np.asarray(res.x, dtype=float))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if best is None:
        raise ParameterError("load", load, "a load some placement of these contacts can hold (none found)")
    m, u = best
    prob, _ = setup.problem(u)
    sol = setup.solve(prob)
    reach = setup.reach_gradient(u)[0] == 0.0 if hand is not None else None
    return SynthesisResult(
        u.reshape(n_contacts, 2), prob, sol, float(sol.objective), finals, setup.count, time.perf_counter() - t0, reach
    )


def random_search(
    surface: Surface,
    n_contacts: int,
    seconds: float,
    load: Mapping[str, ArrayLike] | None = None,
    contact: dict[str, Any] | None = None,
    budget: float = 10.0,
    seed: int = 0,
    max_evaluations: int = 200_000,
    hand: Any = None,
) -> SynthesisResult:
    """Search at random (the baseline): placements for ``seconds`` of wall time, the best kept.

    With ``hand``, placements the hand cannot reach (contact ``i`` by finger ``i``) are skipped
    before they are solved.
    """
    t0 = time.perf_counter()
    setup = _setup(surface, n_contacts, load, contact, budget, hand)
    rng = np.random.default_rng(seed)
    best: tuple[float, F64] | None = None
    while (time.perf_counter() - t0 < seconds or best is None) and setup.count < max_evaluations:
        u = _random_u(rng, surface, n_contacts)
        if hand is not None and setup.reach_gradient(u)[0] > 0.0:
            if time.perf_counter() - t0 > 10 * seconds + 60:
                break  # nothing reachable found in a long while
            continue
        prob, _ = setup.problem(u)
        sol = setup.solve(prob)
        if sol.ok and (best is None or sol.objective > best[0]):
            best = (float(sol.objective), u)
        if setup.count >= max_evaluations:
            break
    if best is None:
        raise ParameterError("load", load, "a load some placement of these contacts can hold (none found)")
    prob, _ = setup.problem(best[1])
    sol = setup.solve(prob)
    reach = True if hand is not None else None
    return SynthesisResult(
        best[1].reshape(n_contacts, 2), prob, sol, best[0], [best[0]], setup.count, time.perf_counter() - t0, reach
    )
