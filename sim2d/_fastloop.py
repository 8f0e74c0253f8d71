"""The controller compiled with numba (extra ``fast``): per-tick kernels and the kinematic loop.

Same maths, same order of operations and same phase logic as :class:`~sim2d.controller.Controller`
with the per-group feedback. :func:`control_tick` (triggers, phases, Eq 11 targets, IK/FK,
feedback, Eq 12) and :func:`cpg_tick` (the oscillator step and the controller's part of the
recording) are called once per tick by :func:`~sim2d.episode.run_episode` around the pymunk
plant; :func:`run` calls the same two kernels with the kinematic plant in between, the whole
episode in one call. ``run_episode(..., fast=False)`` runs the Python controller, the reference
the tests compare with.

The controller state lives in a few arrays made by :func:`new_state`:
``fst`` (7, F, 3): q, tips, targets, start_tips, start_q, prev_tips, IK scratch;
``fvec`` (2, F): contact angle, object angle at contact; ``gst`` (4, 2): t_phase, previous u,
y, S; ``phase`` (2,) int; ``hold`` (F,) bool; ``scal`` (4,): commanded object angle, w_cmd,
holding (0/1), spare; ``uu``, ``vv`` (2, 1): CPG state.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from cpg._kernels import two_neuron

FREE, APPROACH, ROTATE, RELEASE, BACK = 0, 1, 2, 3, 4


@nb.njit(cache=True)
def _ik(bases, framesT, l1, l2, l3, lo, hi, targets, q, limited):  # pragma: no cover - compiled
    F = targets.shape[0]
    for i in range(F):
        dx = targets[i, 0] - bases[i, 0]
        dy = targets[i, 1] - bases[i, 1]
        dz = targets[i, 2] - bases[i, 2]
        px = framesT[i, 0, 0] * dx + framesT[i, 0, 1] * dy + framesT[i, 0, 2] * dz
        py = framesT[i, 1, 0] * dx + framesT[i, 1, 1] * dy + framesT[i, 1, 2] * dz
        pz = framesT[i, 2, 0] * dx + framesT[i, 2, 1] * dy + framesT[i, 2, 2] * dz
        sg = 1.0 if px >= 0.0 else -1.0
        a1 = math.atan2(sg * py, sg * px)
        rho = sg * math.hypot(px, py) - l1
        c3 = (rho * rho + pz * pz - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
        good = -1.0 <= c3 <= 1.0
        a3 = math.acos(min(1.0, max(-1.0, c3)))
        a2 = math.atan2(pz, rho) - math.atan2(l3 * math.sin(a3), l2 + l3 * math.cos(a3))
        raw = (a1, a2, a3)
        lim = not good
        for j in range(3):
            v = min(max(raw[j], lo[j]), hi[j])
            if v != raw[j]:
                lim = True
            q[i, j] = v
        limited[i] = lim
        if q[i, 0] != a1:  # joint 1 clamped: the tip stays where the finger plane meets the cylinder
            ux = framesT[i, 0, 0] * math.cos(q[i, 0]) + framesT[i, 1, 0] * math.sin(q[i, 0])
            uy = framesT[i, 0, 1] * math.cos(q[i, 0]) + framesT[i, 1, 1] * math.sin(q[i, 0])
            rad = math.hypot(targets[i, 0], targets[i, 1])
            bu = bases[i, 0] * ux + bases[i, 1] * uy
            disc = bu * bu - (bases[i, 0] ** 2 + bases[i, 1] ** 2) + rad * rad
            if disc >= 0:
                s = -bu - math.sqrt(disc)
                h = targets[i, 2] - bases[i, 2]
                rho2, hb = s - l1, -h
                c = (rho2 * rho2 + hb * hb - l2 * l2 - l3 * l3) / (2 * l2 * l3)
                if abs(c) <= 1:
                    b3 = math.acos(c)
                    b2 = math.atan2(hb, rho2) - math.atan2(l3 * math.sin(b3), l2 + l3 * math.cos(b3))
                    q[i, 1] = min(max(b2, lo[1]), hi[1])
                    q[i, 2] = min(max(b3, lo[2]), hi[2])


@nb.njit(cache=True)
def _fk(bases, frames, l1, l2, l3, q, p):  # pragma: no cover - compiled
    for i in range(q.shape[0]):
        a1, a2, a3 = q[i, 0], q[i, 1], q[i, 2]
        rho = l1 + l2 * math.cos(a2) + l3 * math.cos(a2 + a3)
        h = l2 * math.sin(a2) + l3 * math.sin(a2 + a3)
        x, y = rho * math.cos(a1), rho * math.sin(a1)
        for r in range(3):
            p[i, r] = bases[i, r] + frames[i, r, 0] * x + frames[i, r, 1] * y + frames[i, r, 2] * h


def new_state(u, v, q_init, tips0):
    """Fresh controller state (numpy arrays; see module docstring)."""
    F = q_init.shape[0]
    fst = np.empty((7, F, 3))
    fst[0] = q_init
    for k in (1, 2, 3, 5):
        fst[k] = tips0
    fst[4] = q_init
    fst[6] = 0.0
    fvec = np.zeros((2, F))
    fvec[0] = np.arctan2(tips0[:, 1], tips0[:, 0])
    gst = np.zeros((4, 2))
    gst[1] = u
    gst[2] = np.maximum(u, 0.0)
    uu = np.asarray(u, dtype=float).reshape(2, 1).copy()
    vv = np.asarray(v, dtype=float).reshape(2, 1).copy()
    return fst, fvec, gst, np.zeros(2, np.int64), np.zeros(F, np.bool_), np.zeros(4), uu, vv


@nb.njit(cache=True)
def control_tick(
    t, fst, fvec, gst, phase, hold, scal, uu, k_s, k_w, geo, bases, frames, framesT, lo, hi, finger_neuron, q_init
):  # pragma: no cover - compiled
    """Triggers, phases, Eq 11 targets, IK/FK, feedback S and Eq 12 for the tick at ``t``.

    Leaves the tips in ``fst[1]``, the holding fingers in ``hold``, ``w_cmd`` in ``scal[1]``
    and whether any group holds in ``scal[2]``.
    """
    F = q_init.shape[0]
    l1, l2, l3, zg, r, ad, va, vr, vb = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6], geo[7], geo[8]
    q, tips, targets, start_tips, start_q, qtmp = fst[0], fst[1], fst[2], fst[3], fst[4], fst[6]
    contact_angle, angle_at_contact = fvec[0], fvec[1]
    t_phase, prev_u, y, S = gst[0], gst[1], gst[2], gst[3]
    lim = np.zeros(F, np.bool_)
    angle_cmd = scal[0]
    # triggers
    for k in range(2):
        a, b = prev_u[k], uu[k, 0]
        start = -1
        if a <= 0.0 < b:
            start = APPROACH
        elif b <= 0.0 < a and (phase[k] == APPROACH or phase[k] == ROTATE):
            start = RELEASE
        if start >= 0:
            phase[k] = start
            t_phase[k] = t
            for i in range(F):
                if finger_neuron[i] == k:
                    for j in range(3):
                        start_tips[i, j] = tips[i, j]
                        start_q[i, j] = q[i, j]
                    contact_angle[i] = math.atan2(tips[i, 1], tips[i, 0])
    prev_u[0] = uu[0, 0]
    prev_u[1] = uu[1, 0]
    # plan
    for k in range(2):
        ph = phase[k]
        el = t - t_phase[k]
        if ph == FREE:
            for i in range(F):
                if finger_neuron[i] == k:
                    for j in range(3):
                        q[i, j] = q_init[i, j]
            continue
        if ph == APPROACH or ph == RELEASE:
            rad = r if ph == APPROACH else r + ad
            speed = va if ph == APPROACH else vr
            dist = 0.0
            for i in range(F):
                if finger_neuron[i] == k:
                    gx = rad * math.cos(contact_angle[i]) - start_tips[i, 0]
                    gy = rad * math.sin(contact_angle[i]) - start_tips[i, 1]
                    gz = zg - start_tips[i, 2]
                    dist = max(dist, math.sqrt(gx * gx + gy * gy + gz * gz))
            s = min(1.0, el * speed / dist) if dist > 0 else 1.0
            for i in range(F):
                if finger_neuron[i] == k:
                    gx = rad * math.cos(contact_angle[i])
                    gy = rad * math.sin(contact_angle[i])
                    targets[i, 0] = start_tips[i, 0] + s * (gx - start_tips[i, 0])
                    targets[i, 1] = start_tips[i, 1] + s * (gy - start_tips[i, 1])
                    targets[i, 2] = start_tips[i, 2] + s * (zg - start_tips[i, 2])
            if s >= 1.0:
                if ph == APPROACH:
                    phase[k] = ROTATE
                    t_phase[k] = t
                    for i in range(F):
                        if finger_neuron[i] == k:
                            angle_at_contact[i] = angle_cmd
                else:
                    phase[k] = BACK
                    t_phase[k] = t
                    _ik(bases, framesT, l1, l2, l3, lo, hi, targets, qtmp, lim)
                    for i in range(F):
                        if finger_neuron[i] == k:
                            for j in range(3):
                                start_q[i, j] = qtmp[i, j]
        elif ph == ROTATE:
            for i in range(F):
                if finger_neuron[i] == k:
                    ang = contact_angle[i] + (angle_cmd - angle_at_contact[i])
                    targets[i, 0] = r * math.cos(ang)
                    targets[i, 1] = r * math.sin(ang)
                    targets[i, 2] = zg
        if phase[k] == BACK:
            el = t - t_phase[k]
            T = 0.0
            for i in range(F):
                if finger_neuron[i] == k:
                    for j in range(3):
                        T = max(T, abs(q_init[i, j] - start_q[i, j]))
            T = T * math.pi / (2.0 * vb)
            s = 1.0 if T <= 0 else min(1.0, el / T)
            w = 0.5 - 0.5 * math.cos(math.pi * s)
            for i in range(F):
                if finger_neuron[i] == k:
                    for j in range(3):
                        q[i, j] = start_q[i, j] + w * (q_init[i, j] - start_q[i, j])
            if s >= 1.0:
                phase[k] = FREE
    cart = False
    for k in range(2):
        if phase[k] == APPROACH or phase[k] == ROTATE or phase[k] == RELEASE:
            cart = True
    if cart:
        _ik(bases, framesT, l1, l2, l3, lo, hi, targets, qtmp, lim)
        for i in range(F):
            pk = phase[finger_neuron[i]]
            if pk == APPROACH or pk == ROTATE or pk == RELEASE:
                for j in range(3):
                    q[i, j] = qtmp[i, j]
    _fk(bases, frames, l1, l2, l3, q, tips)
    # feedback (per group)
    for k in range(2):
        low = np.inf
        for i in range(F):
            if finger_neuron[i] == k:
                m = np.inf
                for j in range(3):
                    m = min(m, min(q[i, j] - lo[j], hi[j] - q[i, j]))
                low = min(low, m)
        S[k] = 0.0 if low == np.inf else k_s * max(low, 0.0)
    # Eq 12
    wc = 0.0
    holding_any = False
    for k in range(2):
        if phase[k] == ROTATE:
            wc = max(wc, k_w * y[k]) if holding_any else k_w * y[k]
            holding_any = True
    for i in range(F):
        hold[i] = phase[finger_neuron[i]] == ROTATE
    scal[1] = wc
    scal[2] = 1.0 if holding_any else 0.0


@nb.njit(cache=True)
def cpg_tick(
    kk, fst, gst, phase, scal, uu, vv, Sbuf, cpg_par, Wb, dt_phys, substeps, dt,
    rec_u, rec_y, rec_S, rec_wc, rec_q, rec_phase, rec_tips,
):  # fmt: skip  # pragma: no cover - compiled
    """Advance the CPG by one tick with this tick's S and integrate the commanded angle.

    The controller's series are recorded at row ``kk`` when ``kk >= 0``.
    """
    gst_y, S = gst[2], gst[3]
    dummy = np.zeros((0, 2, 1))
    Sbuf[0, 0, 0] = S[0]
    Sbuf[0, 1, 0] = S[1]
    two_neuron(uu, vv, Sbuf, 0, cpg_par[0:1], cpg_par[1:2], cpg_par[2:3], cpg_par[3:4], Wb, dt_phys, substeps, 0,
               dummy, dummy, True)  # fmt: skip
    gst_y[0] = max(uu[0, 0], 0.0)
    gst_y[1] = max(uu[1, 0], 0.0)
    q, tips = fst[0], fst[1]
    if kk >= 0:
        rec_u[kk, 0] = uu[0, 0]
        rec_u[kk, 1] = uu[1, 0]
        rec_y[kk, 0] = gst_y[0]
        rec_y[kk, 1] = gst_y[1]
        rec_S[kk, 0] = S[0]
        rec_S[kk, 1] = S[1]
        rec_wc[kk] = scal[1]
        for i in range(q.shape[0]):
            for j in range(3):
                rec_q[kk, i, j] = q[i, j]
                rec_tips[kk, i, j] = tips[i, j]
        rec_phase[kk, 0] = phase[0]
        rec_phase[kk, 1] = phase[1]
    if scal[2] != 0.0:
        scal[0] += scal[1] * dt


@nb.njit(cache=True)
def run(
    u,
    v,
    cpg_par,
    W,
    dt_phys,
    substeps,
    k_s,
    k_w,
    geo,
    bases,
    frames,
    framesT,
    lo,
    hi,
    finger_neuron,
    q_init,
    tips0,
    n_warm,
    n_rec,
    fst,
    fvec,
    gst,
    phase,
    hold,
    scal,
    uu,
    vv,
    rec_u,
    rec_y,
    rec_S,
    rec_wc,
    rec_w,
    rec_ang,
    rec_q,
    rec_phase,
    rec_contact,
    rec_tips,
    rec_slip,
):  # pragma: no cover
    """Simulate ``n_warm + n_rec`` ticks with the kinematic plant; record the last ``n_rec``.

    ``cpg_par`` = (1/tau, 1/tau', beta, u0); ``geo`` = (l1, l2, l3, grasp_height, r,
    approach_distance, approach_speed, release_speed, back_speed, control_period); the state
    arrays come from :func:`new_state`.
    """
    F = q_init.shape[0]
    dt = geo[9]
    Sbuf = np.zeros((1, 2, 1))
    Wb = np.empty((2, 2, 1))
    Wb[:, :, 0] = W
    tips, prev_tips = fst[1], fst[5]
    angle = 0.0
    for n in range(n_warm + n_rec):
        t = n * dt
        control_tick(t, fst, fvec, gst, phase, hold, scal, uu, k_s, k_w, geo, bases, frames, framesT, lo, hi,
                     finger_neuron, q_init)  # fmt: skip
        # the kinematic plant: the object turns as commanded while a group holds
        holding_any = scal[2] != 0.0
        w_act = scal[1] if holding_any else 0.0
        angle += w_act * dt
        kk = n - n_warm
        cpg_tick(kk, fst, gst, phase, scal, uu, vv, Sbuf, cpg_par, Wb, dt_phys, substeps, dt,
                 rec_u, rec_y, rec_S, rec_wc, rec_q, rec_phase, rec_tips)  # fmt: skip
        if kk >= 0:
            rec_w[kk] = w_act
            rec_ang[kk] = angle
            for i in range(F):
                rec_contact[kk, i] = hold[i]
                sl = 0.0
                if holding_any and hold[i]:
                    vx = (tips[i, 0] - prev_tips[i, 0]) / dt + w_act * tips[i, 1]
                    vy = (tips[i, 1] - prev_tips[i, 1]) / dt - w_act * tips[i, 0]
                    vz = (tips[i, 2] - prev_tips[i, 2]) / dt
                    sl = math.sqrt(vx * vx + vy * vy + vz * vz)
                rec_slip[kk, i] = sl
        for i in range(F):
            for j in range(3):
                prev_tips[i, j] = tips[i, j]
