"""Grasp synthesis at scale: the starts of many objects climb together, each step one batched solve.

:func:`synthesize_many` optimises what :func:`graspopt.synthesis.synthesize` optimises (the
smallest friction margin of the exact-cone ``max_margin`` problem at contacts placed by surface
parameters ``u``, within a total normal-force budget) for many surfaces at once. Every start of
every object is a row; one evaluation of all the rows that are still climbing is one
:class:`~graspopt.GraspBatch` solve plus its batched objective gradients
(:meth:`~graspopt.BatchResult.sensitivities`, envelope theorem), carried to ``u`` through the
surfaces' batched ``dp/du`` and ``dn/du`` (:meth:`~graspopt.surfaces.Surface.points`).

The optimiser is a projected L-BFGS written for rows (memory 10, the parameter box of each
surface, a backtracking Armijo search along the projected path, the first step scaled to move
at most 0.1 in any parameter); a row stops at ``max_iter`` iterations, when its projected
gradient is below 1e-5 (scipy's L-BFGS-B default), when an iteration improves its value by less
than 1e-6 relatively (:data:`FTOL`), or when 20 halvings of the step find no decrease. Its
iterates are not scipy's, so the placements differ from
:func:`~graspopt.synthesis.synthesize`'s; the margins they reach are compared in
``experiments/bench_synthesis.py`` and the tests.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError
from .problem import Objective
from .surfaces import Surface, points_of
from .synthesis import INFEASIBLE_SCORE, SynthesisResult, _random_u, _Setup, _setup

__all__ = ["synthesize_many"]

F64 = NDArray[np.float64]
#: L-BFGS memory (pairs kept per row)
MEMORY = 10
#: stop when the projected gradient's largest component is below this [N per parameter unit]
PGTOL = 1e-5
#: stop when an iteration improves the value by less than this, relatively: the margin is a
#: minimum of smooth functions, so a projected L-BFGS creeps along its kinks for many more
#: iterations than scipy's L-BFGS-B (whose line search gives up there) while the margin moves in
#: the sixth digit; at 1e-6 the margins of 40 objects stay within 1.4e-4 of scipy's tolerance
#: 2.2e-9 with 35 % fewer solves
FTOL = 1e-6
#: largest move of any parameter in a row's first step (radians or metres)
FIRST_STEP = 0.1
#: step halvings before a row's line search gives up
MAX_HALVINGS = 20
#: step lengths a line-search round tries per row in one batched evaluation
TRIES = 4
#: rounds of random candidates when looking for feasible starts (as the one-object search's 50 tries)
START_ROUNDS = 50


class _Rows:
    """Evaluates score and gradient of rows (object index, parameters) with one GraspBatch each call."""

    def __init__(self, setups: list[_Setup]) -> None:
        self.setups = setups
        self.surfaces = [s.surface for s in setups]
        first = setups[0]
        self.k = first.k
        self.contact = first.contact
        self.objective = Objective.max_margin(first.budget)
        zero = np.zeros(3)
        self.loads = {
            key: np.stack([np.broadcast_to(s.load.get(key, zero), (3,)) for s in setups]).astype(float)
            for key in ("f_ext", "r_ext", "m_ext")
        }
        self.count = np.zeros(len(setups), np.int64)

    def geometry(self, obj: NDArray[np.int64], U: F64) -> tuple[F64, F64, F64, F64]:
        """Points, normals (R, k, 3) and their derivatives (R, k, 3, 2) of rows ``obj``, ``U`` (R, 2k)."""
        R, k = U.shape[0], self.k
        p, n, dp, dn = points_of(self.surfaces, np.repeat(obj, k), U.reshape(-1, 2))
        return p.reshape(R, k, 3), n.reshape(R, k, 3), dp.reshape(R, k, 3, 2), dn.reshape(R, k, 3, 2)

    def batch(self, obj: NDArray[np.int64], P: F64, N: F64) -> Any:
        """Return the GraspBatch of rows ``obj`` with contacts ``P``, ``N``."""
        from .batch import GraspBatch

        ct = self.contact
        return GraspBatch(
            P, N, mu=ct["mu"], models=ct["model"], mu_t=ct["mu_t"], f_min=ct.get("f_min", 0.0),
            f_max=ct.get("f_max", math.inf), f_ext=self.loads["f_ext"][obj], r_ext=self.loads["r_ext"][obj],
            m_ext=self.loads["m_ext"][obj], objective=self.objective,
        )  # fmt: skip

    def __call__(self, obj: NDArray[np.int64], U: F64, gradient: bool = True) -> tuple[F64, F64, NDArray[np.bool_]]:
        """Score (R,), its gradient (R, 2k) and the feasible rows (R,) of rows ``obj`` at ``U``.

        The score is minus the margin [N] plus the reach penalty, and ``INFEASIBLE_SCORE`` plus the
        penalty where the load cannot be held (as :func:`~graspopt.synthesis.synthesize` scores).
        """
        R, k = U.shape[0], self.k
        P, N, dP, dN = self.geometry(obj, U)
        res = self.batch(obj, P, N).solve()
        np.add.at(self.count, obj, 1)
        ok = res.ok
        score = np.where(ok, -res.objective, INFEASIBLE_SCORE)
        grad = np.zeros((R, 2 * k))
        if gradient and ok.any():
            sens = res.sensitivities()
            gu = np.einsum("rkj,rkjm->rkm", sens.positions, dP) + np.einsum("rkj,rkjm->rkm", sens.normals, dN)
            grad = np.where(ok[:, None], -gu.reshape(R, 2 * k), 0.0)
        if self.setups[0].hand is not None:  # the reach penalty, row by row (closed-form IK, central differences)
            for r in range(R):
                pen, dpen = self.setups[int(obj[r])].reach_gradient(U[r])
                score[r] += pen
                grad[r] += dpen
        return score, grad, ok


def _loads(load: Any, n: int) -> list[Mapping[str, ArrayLike] | None]:
    if load is None or isinstance(load, Mapping):
        return [load] * n
    if isinstance(load, (str, bytes)) or not isinstance(load, Sequence):
        raise ParameterError("load", type(load).__name__, "a mapping or one mapping per surface")
    if len(load) != n:
        raise ParameterError("load", f"{len(load)} loads", f"one load for each of the {n} surfaces")
    for i, ld in enumerate(load):
        if ld is not None and not isinstance(ld, Mapping):
            raise ParameterError(f"load[{i}]", type(ld).__name__, "a mapping of f_ext, r_ext, m_ext")
    return list(load)


def _count(name: str, v: Any, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= hi:
        raise ParameterError(name, v, f"an integer in [1, {hi}]")
    return int(v)


def synthesize_many(
    surfaces: Sequence[Surface],
    n_contacts: int,
    load: Mapping[str, ArrayLike] | Sequence[Mapping[str, ArrayLike] | None] | None = None,
    contact: dict[str, Any] | None = None,
    budget: float = 10.0,
    starts: int = 8,
    seed: int = 0,
    max_iter: int = 60,
    hand: Any = None,
    progress: bool = False,
) -> list[SynthesisResult]:
    """Place ``n_contacts`` contacts on each of ``surfaces`` to maximise the smallest friction margin.

    Parameters
    ----------
    surfaces : sequence of Surface
        The objects (:mod:`graspopt.surfaces`), at most 100 000.
    n_contacts : int
        ``k`` in [2, 12], the same for every object.
    load : mapping or sequence of mappings, optional
        ``f_ext`` [N], ``r_ext`` [m], ``m_ext`` [N m] the grasps must hold: one mapping for every
        object, or one per object.
    contact : dict, optional
        Contact fields for every contact: ``mu``, ``model``, ``mu_t``, ``f_min``, ``f_max``
        (default soft elliptic, mu 0.5, mu_t 2 mm).
    budget : float
        Largest total normal force [N].
    starts : int
        Random feasible starting placements per object, in [1, 1000]. Object ``i``'s are drawn
        from ``numpy.random.default_rng((seed, i))``, so they do not depend on the other objects
        in the call. The same call gives the same bits; with other company an object's climb may
        round differently (batches under 8 rows run the native kernel's one-lane variant).
    seed : int
        Seed of the starts (>= 0).
    max_iter : int
        Projected L-BFGS iterations per start, in [1, 10 000].
    hand : HandGeometry, optional
        Contact ``i`` must be reachable by finger ``i`` (the penalty of
        :func:`~graspopt.synthesis.synthesize`, evaluated row by row: much slower than the rest).
    progress : bool
        A progress bar over the iterations on stderr (tqdm, the ``sweep`` extra).

    Returns
    -------
    list of SynthesisResult
        One per surface, in order: the best start's placement, its problem and native solution,
        the margin [N], every start's final margin (NaN where no feasible start was found),
        the problems solved for that object, and ``seconds``, the wall time of the whole call.

    Raises
    ------
    ParameterError
        For a bad argument (naming it), or when no feasible start is found for an object
        (naming ``load[i]``) — checked before the climb starts.
    """
    t0 = time.perf_counter()
    if isinstance(surfaces, Surface) or not isinstance(surfaces, Sequence):
        raise ParameterError("surfaces", type(surfaces).__name__, "a sequence of graspopt.surfaces.Surface")
    n_obj = len(surfaces)
    if not 1 <= n_obj <= 100_000:
        raise ParameterError("surfaces", f"{n_obj} surfaces", "between 1 and 100000 surfaces")
    starts = _count("starts", starts, 1000)
    max_iter = _count("max_iter", max_iter, 10_000)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("seed", seed, "an integer >= 0")
    loads = _loads(load, n_obj)
    setups = []
    for i, (surface, ld) in enumerate(zip(surfaces, loads, strict=True)):
        try:
            setups.append(_setup(surface, n_contacts, ld, contact, budget, hand))
        except ParameterError as exc:
            if exc.field in ("surface", "load") or exc.field.startswith("load."):
                head, _, rest = exc.field.partition(".")
                where = f"{'surfaces' if head == 'surface' else head}[{i}]" + (f".{rest}" if rest else "")
                raise ParameterError(where, exc.value, exc.allowed) from None
            raise
    rows = _Rows(setups)
    k, n = n_contacts, 2 * n_contacts
    lo = np.empty((n_obj, n))
    hi = np.empty((n_obj, n))
    for i, s in enumerate(surfaces):
        (a0, a1), (b0, b1) = s.bounds()
        lo[i], hi[i] = [a0, b0] * k, [a1, b1] * k

    # feasible starts, in rounds of one batch
    rngs = [np.random.default_rng((int(seed), i)) for i in range(n_obj)]
    found: list[list[F64]] = [[] for _ in range(n_obj)]
    for _ in range(START_ROUNDS):
        need = [(i, starts - len(found[i])) for i in range(n_obj) if len(found[i]) < starts]
        if not need:
            break
        obj = np.concatenate([np.full(m, i) for i, m in need]).astype(np.int64)
        U = np.stack([_random_u(rngs[i], surfaces[i], k) for i, m in need for _ in range(m)])
        _, _, feasible = rows(obj, U, gradient=False)
        for r in np.flatnonzero(feasible).tolist():
            found[int(obj[r])].append(U[r])
    for i in range(n_obj):
        if not found[i]:
            raise ParameterError(
                f"load[{i}]",
                loads[i],
                f"a load some placement of these contacts on {surfaces[i].describe()} can hold within the "
                f"{setups[i].budget:g} N budget (none of {START_ROUNDS} rounds of random placements could)",
            )
    obj = np.concatenate([np.full(len(f), i) for i, f in enumerate(found)]).astype(np.int64)
    x = np.stack([u for f in found for u in f])
    f, g, _ = rows(obj, x)
    xb, fb = _climb(rows, obj, x, f, g, lo[obj], hi[obj], max_iter, progress)

    # the best start of each object, solved once more in one batch for its Solution
    best = np.empty(n_obj, np.int64)
    finals: list[list[float]] = [[] for _ in range(n_obj)]
    for i in range(n_obj):
        mine = np.flatnonzero(obj == i)
        m = -fb[mine]  # every accepted step keeps a row feasible: its margin less the reach penalty
        finals[i] = m.tolist() + [math.nan] * (starts - mine.size)
        best[i] = mine[int(np.argmax(m))]
    P, N, _, _ = rows.geometry(obj[best], xb[best])
    last = rows.batch(obj[best], P, N).solve()
    np.add.at(rows.count, obj[best], 1)
    seconds = time.perf_counter() - t0
    out = []
    for i in range(n_obj):
        u = xb[best[i]]
        sol = last.solution(i)
        reach = setups[i].reach_gradient(u)[0] == 0.0 if hand is not None else None
        out.append(
            SynthesisResult(
                u.reshape(k, 2), sol.problem, sol, float(sol.objective), finals[i], int(rows.count[i]), seconds, reach
            )
        )
    return out


def _climb(
    rows: _Rows, obj: NDArray[np.int64], x: F64, f: F64, g: F64, lo: F64, hi: F64, max_iter: int, progress: bool
) -> tuple[F64, F64]:
    """Projected L-BFGS on every row at once; returns the final parameters (R, n) and scores (R,)."""
    R, n = x.shape
    S = np.zeros((R, MEMORY, n))
    Y = np.zeros((R, MEMORY, n))
    rho = np.zeros((R, MEMORY))
    stored = np.zeros(R, np.int64)  # pairs in S, Y (newest at index 0)
    active = np.ones(R, bool)
    last = np.ones(R)  # each row's last accepted step length
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=max_iter, desc="synthesis", unit="iteration", leave=False, file=sys.stderr)
        except ImportError:
            bar = None
    try:
        for _ in range(max_iter):
            act = np.flatnonzero(active)
            if act.size == 0:
                break
            pg = np.clip(x[act] - g[act], lo[act], hi[act]) - x[act]
            done = np.abs(pg).max(1) < PGTOL
            active[act[done]] = False
            act = act[~done]
            if act.size == 0:
                break
            d = _direction(g[act], S[act], Y[act], rho[act], stored[act])
            xa = x[act]
            d = np.where(((xa <= lo[act]) & (d < 0)) | ((xa >= hi[act]) & (d > 0)), 0.0, d)
            slope = np.einsum("ij,ij->i", g[act], d)
            bad = ~(slope < 0)
            if bad.any():  # not a descent direction: forget the row's memory, step along -g
                stored[act[bad]] = 0
                d[bad] = _steepest(g[act[bad]])
                d[bad] = np.where(
                    ((xa[bad] <= lo[act[bad]]) & (d[bad] < 0)) | ((xa[bad] >= hi[act[bad]]) & (d[bad] > 0)), 0.0, d[bad]
                )
            # the first trial: twice the row's last step (1 after a reset), never longer than 1
            t0 = np.where(stored[act] > 0, np.minimum(1.0, 2.0 * last[act]), 1.0)
            x_new, f_new, g_new, ok, taken = _line_search(rows, obj, act, x, f, g, d, lo, hi, t0)
            last[act[ok]] = taken[ok]
            active[act[~ok]] = False
            acc = act[ok]
            s = x_new[ok] - x[acc]
            y = g_new[ok] - g[acc]
            f_old = f[acc]
            x[acc], f[acc], g[acc] = x_new[ok], f_new[ok], g_new[ok]
            sy = np.einsum("ij,ij->i", s, y)
            keep = sy > 1e-10 * np.linalg.norm(s, axis=1) * np.linalg.norm(y, axis=1)
            kr = acc[keep]
            S[kr] = np.roll(S[kr], 1, axis=1)
            Y[kr] = np.roll(Y[kr], 1, axis=1)
            rho[kr] = np.roll(rho[kr], 1, axis=1)
            S[kr, 0], Y[kr, 0], rho[kr, 0] = s[keep], y[keep], 1.0 / sy[keep]
            stored[kr] = np.minimum(stored[kr] + 1, MEMORY)
            flat = (f_old - f[acc]) <= FTOL * np.maximum(np.maximum(np.abs(f_old), np.abs(f[acc])), 1.0)
            active[acc[flat]] = False
            if bar is not None:
                bar.update(1)
                bar.set_postfix(climbing=int(active.sum()), refresh=False)
    finally:
        if bar is not None:
            bar.close()
    return x, f


def _steepest(g: F64) -> F64:
    """Step along -g, scaled so that no parameter moves more than :data:`FIRST_STEP`."""
    return -g * (FIRST_STEP / np.maximum(np.abs(g).max(1), 1e-300))[:, None]


def _direction(g: F64, S: F64, Y: F64, rho: F64, stored: NDArray[np.int64]) -> F64:
    """Return the L-BFGS direction ``-H g`` of each row (two-loop recursion, vectorised over rows)."""
    q = g.copy()
    m = S.shape[1]
    alpha = np.zeros((g.shape[0], m))
    for j in range(m):  # newest first
        on = stored > j
        a = np.where(on, rho[:, j] * np.einsum("ij,ij->i", S[:, j], q), 0.0)
        alpha[:, j] = a
        q -= a[:, None] * Y[:, j]
    yy = np.einsum("ij,ij->i", Y[:, 0], Y[:, 0])
    gamma = np.where(stored > 0, 1.0 / np.maximum(rho[:, 0] * yy, 1e-300), 1.0)
    r = gamma[:, None] * q
    for j in reversed(range(m)):  # oldest first
        on = stored > j
        b = np.where(on, rho[:, j] * np.einsum("ij,ij->i", Y[:, j], r), 0.0)
        r += np.where(on, alpha[:, j] - b, 0.0)[:, None] * S[:, j]
    d = -r
    first = stored == 0
    if first.any():
        d[first] = _steepest(g[first])
    return d


def _line_search(
    rows: _Rows,
    obj: NDArray[np.int64],
    act: NDArray[np.int64],
    x: F64,
    f: F64,
    g: F64,
    d: F64,
    lo: F64,
    hi: F64,
    t0: F64,
) -> tuple[F64, F64, F64, NDArray[np.bool_], F64]:
    """Backtracking Armijo search along the projected path of the rows ``act``, all evaluated together.

    The first round tries one step length per row; each later round tries :data:`TRIES` at once
    (``t, t/2, t/4, ...``) in one batched evaluation and keeps the longest that decreases the
    score enough; a row none of whose steps does goes on from the shortest, halved, until
    :data:`MAX_HALVINGS` halvings.
    The first step length of each row is ``t0``; the lengths taken are returned.
    """
    nr, n = act.size, x.shape[1]
    t = t0.copy()
    taken = np.zeros(nr)
    x_new = np.empty((nr, n))
    f_new = np.full(nr, np.inf)
    g_new = np.zeros((nr, n))
    ok = np.zeros(nr, bool)
    todo = np.arange(nr)
    halvings = 0
    while todo.size and halvings <= MAX_HALVINGS:
        tries = 1 if halvings == 0 else TRIES  # the first trial is usually taken: one length first
        scale = 0.5 ** np.arange(tries)
        rr = np.repeat(act[todo], tries)
        steps = (t[todo, None] * scale).ravel()
        trial = np.clip(x[rr] + steps[:, None] * np.repeat(d[todo], tries, axis=0), lo[rr], hi[rr])
        ft, gt, feasible = rows(obj[rr], trial)
        armijo = ft <= f[rr] + 1e-4 * np.einsum("ij,ij->i", g[rr], trial - x[rr])
        moved = (np.abs(trial - x[rr]).max(1) > 0).reshape(-1, tries)
        good = (armijo & feasible).reshape(-1, tries) & moved
        first = np.argmax(good, axis=1)  # the longest good step of each row
        hit = good.any(1)
        pick = np.arange(todo.size) * tries + first
        win = todo[hit]
        x_new[win], f_new[win], g_new[win], ok[win] = trial[pick[hit]], ft[pick[hit]], gt[pick[hit]], True
        taken[win] = steps[pick[hit]]
        todo = todo[~hit & moved[:, -1]]
        t[todo] *= 0.5**tries
        halvings += tries
    return x_new, f_new, g_new, ok, taken
