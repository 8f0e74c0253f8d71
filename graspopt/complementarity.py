"""Is the optimal value differentiable at a conic answer? The test behind ``Sensitivities.strict``.

For ``min 1/2 x' P x + q' x  s.t.  A x + s = b,  s in K`` the envelope-theorem gradients of
:mod:`graspopt.diff.value` (``z_r x_c`` for an entry of ``A``, ``-z_r`` for one of ``b``) are the
derivative of the optimal value when they do not depend on which optimal ``(x, z)`` is taken.
Where several multipliers (or optima) are optimal and they give different numbers there is a
kink: the one-sided derivatives differ and the reported numbers are one element of the
subdifferential (e.g. a bound exactly active that the optimum does not need, a contact that
carries no force: ``d value / d f_min`` has only a one-sided derivative, or a symmetric grasp
whose load can be shared either way). An interior-point answer sits at the centre of the
optimal faces, so it looks strictly complementary even there (both multipliers of a tie
positive); :func:`differentiable` therefore checks, each relative to the problem's own scale
(so that the same problem with every force multiplied by ``1e-6`` or ``1e4`` gets the same
verdict, and torsion rows in N m are judged like force rows in N):

1. strict complementarity: every pair ``(s_i, z_i)`` has one member much larger than the other.
   A row's slack is measured against the terms it is made of (``r_i = |b_i| + sum_j |A_ij x_j|``;
   the force scale where those vanish, as on a contact that carries nothing), its multiplier
   as ``z_i r_i`` against the largest such product (both then unit-free, and unchanged when
   every force is scaled). On the central path ``s_i z_i`` is the same small number for every
   pair: a strict pair keeps one member of order one and the other tiny, while both members
   of a degenerate pair shrink together; a pair is degenerate when its smaller member is more
   than ``STRICT_RATIO`` of its larger. A cone pair is split into its two eigenvalue pairs (in
   the Jordan frame of ``s``), each judged like a non-negative pair;
2. unique gradients: the multipliers may move in the directions that keep them optimal (along
   the equilibrium rows, the active inequalities, the ray of ``z`` in a cone whose slack is on
   its boundary, anywhere in a cone whose slack is at its apex) that ``A' dz = 0`` allows, and
   the optimum in the directions that ``A dx`` keeps on the active faces and ``P dx = 0``
   allows. The envelope gradients of every data number (``dz_r x_c``, ``z_r dx_c``,
   ``-dz_r``) must not change along any of them (relative ``UNIQUE_TOL``). Directions that
   change nothing reported (a non-unique multiplier of a constant row) are harmless.

Rows and columns are equilibrated before the rank is taken (``RANK_TOL``). The cost is about a
millisecond per problem (the dense ``A`` and two small SVDs; batches in chunks), which is why
``Sensitivities.strict`` is computed when first read. The verdict is only as good as the
answer: a solver that stops short of its optimum (or accepts a violated row) can be judged
strict where the true optimum is a kink, or the reverse.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .conic import ConicProgram

__all__ = ["RANK_TOL", "STRICT_FLOOR", "STRICT_RATIO", "UNIQUE_TOL", "differentiable"]

F64 = NDArray[np.float64]

#: a pair is degenerate when its smaller (normalised) member is above this times the larger
STRICT_RATIO = 1e-3
#: ... or both are below this
STRICT_FLOOR = 1e-12
#: singular values below this times the largest (rows and columns equilibrated) count as zero
RANK_TOL = 1e-9
#: a gradient changing by more than this (relative to the largest gradient) along a direction
#: of optimal answers is not unique
UNIQUE_TOL = 1e-6
#: in a cone pair, a member this much smaller than the other counts as zero (apex / no multiplier)
_CONE_ZERO = 1e-3
_CHUNK = 256


def differentiable(prog: ConicProgram, A_vals: F64, b: F64, x: F64, z: F64, p_diag: F64) -> NDArray[np.bool_]:
    """Return, per row, whether the envelope gradients are the derivative of the optimal value.

    Parameters
    ----------
    prog : ConicProgram
        The structure's programme (:func:`graspopt.conic.program`).
    A_vals : ndarray, shape (B, nnz)
        Entries of ``A`` in ``prog``'s order.
    b : ndarray, shape (B, m)
        Right-hand sides.
    x, z : ndarray, shape (B, n) and (B, m)
        Primal and dual answers.
    p_diag : ndarray, shape (B, n) or (n,)
        Diagonal of ``P`` (0 where the cost is linear).

    Returns
    -------
    ndarray of bool, shape (B,)
        Strictly complementary with unique gradients (see the module docstring); False for a
        row with non-finite numbers.
    """
    A_vals, b, x, z = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (A_vals, b, x, z))
    B = x.shape[0]
    pd = np.broadcast_to(np.asarray(p_diag, dtype=float), (B, prog.n))
    out = np.zeros(B, bool)
    for r0 in range(0, B, _CHUNK):
        sl = slice(r0, min(B, r0 + _CHUNK))
        out[sl] = _chunk(prog, A_vals[sl], b[sl], x[sl], z[sl], pd[sl])
    return out


def _chunk(prog: ConicProgram, A_vals: F64, b: F64, x: F64, z: F64, pd: F64) -> NDArray[np.bool_]:
    B, m, n = x.shape[0], prog.m, prog.n
    ok: NDArray[np.bool_] = np.asarray(
        np.isfinite(A_vals).all(1) & np.isfinite(b).all(1) & np.isfinite(x).all(1) & np.isfinite(z).all(1)
    )
    A_vals, b, x, z = (np.where(ok[:, None], a, 0.0) for a in (A_vals, b, x, z))
    A = np.zeros((B, m, n))
    A[:, prog.rows, prog.cols] = A_vals
    tiny = np.finfo(float).tiny
    terms = np.abs(A * x[:, None, :]).sum(2) + np.abs(b)  # (B, m): what each row's slack is made of
    s = b - np.einsum("bij,bj->bi", A, x)
    size = np.maximum(np.abs(b).max(1), np.abs(x).max(1))[:, None] + tiny  # the force scale
    r_scale = np.where(terms > 1e-6 * size, terms, size)  # (rows that carry nothing: their slack is 0)
    pairs: list[tuple[str, int, int]] = []
    r = 0
    for kind, d in prog.cones:
        if kind != "zero":
            pairs.append((kind, r, d))
            if kind == "soc":
                r_scale[:, r : r + d] = r_scale[:, r : r + d].max(1, keepdims=True)  # one scale per cone
        r += d
    # slack over its row's size, multiplier times it over the largest such product: both unit-free
    sh = s / r_scale
    zr = z * r_scale
    zh = zr / _nonzero(np.abs(zr[:, 6:]).max(1, keepdims=True) if m > 6 else np.ones((B, 1)))
    strict = ok.copy()
    eye = np.eye(m)
    dual = [np.broadcast_to(eye[:6], (B, 6, m))]  # directions z may move in (rows of E: dz = E' w)
    primal = [np.broadcast_to(eye[:6], (B, 6, m))]  # rows whose slack stays put (K_p = F A)
    for kind, r0, d in pairs:
        sb, zb = sh[:, r0 : r0 + d], zh[:, r0 : r0 + d]
        rows = np.broadcast_to(eye[r0 : r0 + d], (B, d, m))
        if kind == "nonneg":
            strict &= _strict_pairs(sb, zb)
            active = (zb > sb)[:, :, None]
            dual.append(np.where(active, rows, 0.0))
            primal.append(np.where(active, rows, 0.0))
            continue
        # a cone pair in the Jordan frame of s (of z where s is at the apex): two scalar pairs
        # (s0 -+ |s1|, z0 +- e.z1) with e the direction of s1, as for two non-negative rows
        ns1, nz1 = np.linalg.norm(sb[:, 1:], axis=1), np.linalg.norm(zb[:, 1:], axis=1)
        use_s = ns1 >= nz1
        e = np.where(use_s[:, None], sb[:, 1:], -zb[:, 1:])
        e = e / _nonzero(np.linalg.norm(e, axis=1))[:, None]
        ze, se = np.einsum("bi,bi->b", zb[:, 1:], e), np.einsum("bi,bi->b", sb[:, 1:], e)
        lam = np.stack([sb[:, 0] - se, sb[:, 0] + se], 1)  # s's eigenvalues (small, large)
        om = np.stack([zb[:, 0] - ze, zb[:, 0] + ze], 1)  # z's, paired with them
        strict &= _strict_pairs(lam, om)
        act = om > lam  # which of the pairs carries a multiplier
        apex = (act[:, 0] & act[:, 1])[:, None, None]  # s = 0: z anywhere in the cone, s fixed
        both = (act[:, 0] & ~act[:, 1])[:, None, None]  # on the boundary: z on its ray, s on its
        zray = np.zeros((B, 1, m))
        zray[:, 0, r0 : r0 + d] = zb / _nonzero(np.linalg.norm(zb, axis=1))[:, None]
        dual.append(np.where(apex, rows, 0.0))
        dual.append(np.where(both, zray, 0.0))
        sdir = sb / _nonzero(np.linalg.norm(sb, axis=1))[:, None]  # s pinned to its ray: rank d - 1
        proj = np.zeros((B, d, m))
        proj[:, :, r0 : r0 + d] = np.eye(d)[None] - sdir[:, :, None] * sdir[:, None, :]
        primal.append(np.where(apex, rows, np.where(both, proj, 0.0)))
    E, Fp = np.concatenate(dual, axis=1), np.concatenate(primal, axis=1)
    Kd = E @ A  # (B, rd, n)
    Kp = np.concatenate([Fp @ A, np.sqrt(np.maximum(pd, 0.0))[:, :, None] * np.eye(n)[None]], axis=1)
    # most answers are unique outright (independent rows, no free direction): only the others
    # need their optimal directions and what they move
    count = (np.abs(Kd) > 0).any(2).sum(1)
    loose = (_rank(Kd) < count) | (_rank(Kp) < n)
    unique = np.ones(B, bool)
    if loose.any():
        k = np.flatnonzero(loose)
        unique[k] = _moves_nothing(prog, E[k], Kd[k], Kp[k], x[k], z[k])
    return np.asarray(strict & unique & ok)


def _moves_nothing(prog: ConicProgram, E: F64, Kd: F64, Kp: F64, x: F64, z: F64) -> NDArray[np.bool_]:
    """Whether the envelope gradients stay put along every optimal direction of ``z`` and ``x``."""
    B, m, n = x.shape[0], prog.m, prog.n
    dz = np.einsum("brm,brk->bmk", E, _left_null(Kd))  # (B, m, k): optimal multipliers' directions
    dx = _right_null(Kp)  # (B, n, k)
    # envelope gradients of the data's numbers (the sources of A and b) and how they move
    na = int(prog.a_src.max()) + 1
    scatter_z, scatter_x = _scatters(prog)
    ga_z = ((prog.a_coef * x[:, prog.cols]) @ scatter_z).reshape(B, na, m)  # d g_A / dz: g_A[src] += coef z_r x_c
    ga_x = ((prog.a_coef * z[:, prog.rows]) @ scatter_x).reshape(B, na, n)  # d g_A / dx
    gb_z = np.zeros((int(prog.b_src.max()) + 1, m))  # d g_b / dz  (g_b[src] -= coef z_r)
    np.add.at(gb_z, (prog.b_src, np.arange(m)), -prog.b_coef)
    ga_z, ga_x, gb_z = ga_z[:, :-1], ga_x[:, :-1], gb_z[:-1]  # (the last sources are constants: 1 and 0)
    tors = prog.p_idx[prog.p_torsion]  # the torsion weight's gradient sum s^2 (MIN_SQUARED)
    gt_x = np.zeros((B, 1, n))
    gt_x[:, 0, tors] = 2.0 * x[:, tors]
    ref = np.maximum(np.abs(np.einsum("bsm,bm->bs", ga_z, z)).max(1), np.abs(gb_z @ z.T).max(0))
    ref = np.maximum(ref, np.abs(np.einsum("bsn,bn->bs", gt_x, x)).max(1)) + np.finfo(float).tiny
    dz = dz * (np.abs(z).max(1)[:, None, None] / _nonzero(np.abs(dz).max(1, keepdims=True)))  # as large as z
    dx = dx * (np.abs(x).max(1)[:, None, None] / _nonzero(np.abs(dx).max(1, keepdims=True)))
    move = np.maximum(np.abs(ga_z @ dz).max((1, 2)), np.abs(np.einsum("sm,bmk->bsk", gb_z, dz)).max((1, 2)))
    move = np.maximum(move, np.abs(ga_x @ dx).max((1, 2)))
    move = np.maximum(move, np.abs(gt_x @ dx).max((1, 2)))
    return np.asarray(move <= UNIQUE_TOL * ref)


def _rank(K: F64) -> NDArray[np.int64]:
    """Numerical rank of each (rows, n) matrix, rows and columns equilibrated."""
    sv = np.linalg.svd(_equilibrated(K)[0], compute_uv=False)
    top = sv.max(1, keepdims=True)
    return np.asarray((sv > RANK_TOL * np.where(top > 0, top, 1.0)).sum(1))


def _scatters(prog: ConicProgram) -> tuple[F64, F64]:
    """Return the 0/1 matrices (nnz, sources * m), (nnz, sources * n) that sum A's entries by (source, row / col)."""
    na, nnz = int(prog.a_src.max()) + 1, prog.rows.size
    sz = np.zeros((nnz, na * prog.m))
    sz[np.arange(nnz), prog.a_src * prog.m + prog.rows] = 1.0
    sx = np.zeros((nnz, na * prog.n))
    sx[np.arange(nnz), prog.a_src * prog.n + prog.cols] = 1.0
    return sz, sx


def _nonzero(a: F64) -> F64:
    return np.where(a > 0, a, 1.0)


def _strict_pairs(s: F64, z: F64) -> NDArray[np.bool_]:
    """Every pair of a (B, k) block has one member clearly larger than the other (see STRICT_RATIO)."""
    big, small = np.maximum(np.abs(s), np.abs(z)), np.minimum(np.abs(s), np.abs(z))
    return np.asarray(((big > STRICT_FLOOR) & (small <= STRICT_RATIO * big)).all(1))


def _equilibrated(K: F64) -> tuple[F64, F64, F64]:
    """Return ``(D_r K D_c, D_r, D_c)``: columns, then rows scaled to unit size (zero ones kept)."""
    col = np.abs(K).max(1, keepdims=True)
    dc = 1.0 / np.where(col > 0, col, 1.0)
    K = K * dc
    row = np.linalg.norm(K, axis=2, keepdims=True)
    dr = 1.0 / np.where(row > 0, row, 1.0)
    return K * dr, dr[:, :, 0], dc[:, 0, :]


def _left_null(K: F64) -> F64:
    """Directions ``w`` (B, rows, k) with ``K' w = 0`` on the non-zero rows of ``K`` (zero padding)."""
    Kn, dr, _ = _equilibrated(K)
    U, sv, _ = np.linalg.svd(Kn, full_matrices=True)  # U: (B, rows, rows)
    R = K.shape[1]
    full = np.zeros((K.shape[0], R))
    full[:, : sv.shape[1]] = sv
    top = full.max(1, keepdims=True)
    null = full <= RANK_TOL * np.where(top > 0, top, 1.0)  # (B, rows): which columns of U
    zero_rows: NDArray[np.bool_] = np.asarray(~(np.abs(K) > 0).any(2))
    W = np.where(zero_rows[:, :, None], 0.0, U * null[:, None, :])  # (zero rows span null directions of their own)
    W = np.where(np.linalg.norm(W, axis=1, keepdims=True) > 1e-6, W, 0.0)  # (those are all that was left)
    return W * dr[:, :, None]  # back to K's rows


def _right_null(K: F64) -> F64:
    """Directions ``v`` (B, n, k) with ``K v = 0`` (zero padding)."""
    Kn, _, dc = _equilibrated(K)
    _, sv, Vt = np.linalg.svd(Kn, full_matrices=False)  # Vt: (B, n, n) (K has at least n rows)
    n = K.shape[2]
    full = np.zeros((K.shape[0], n))
    full[:, : sv.shape[1]] = sv
    top = full.max(1, keepdims=True)
    null = full <= RANK_TOL * np.where(top > 0, top, 1.0)
    return np.swapaxes(Vt, 1, 2) * null[:, None, :] * dc[:, :, None]
