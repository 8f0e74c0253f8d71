"""The CPG rotation controller: finger-group phase machines, Eq 11-12, joint-margin feedback.

Data flow of one control tick: CPG state -> triggers -> phases -> Eq 12 object
velocity -> Eq 11 fingertip targets -> closed-form IK -> joint margins -> feedback ``S`` ->
``cpg.step``.

Phases of a finger group (N1 -> fingers 1, 3; N2 -> fingers 2, 4):

* ``FREE``: at the initial posture (joint 1 = 0), the tip ``approach_distance`` outside the
  surface on the line from its base to the axis.
* ``APPROACH`` (contact command): a radial move onto the surface at ``approach_speed``.
* ``ROTATE``: the contact point turns with the object (Eq 11, pure rotation about z); the group
  holds the object.
* ``RELEASE`` (return command): a radial move out by ``approach_distance`` at
  ``release_speed``.
* ``BACK``: a joint-space move to the initial posture with a cosine velocity profile whose
  largest joint speed is ``back_speed``.

A contact command during RELEASE or BACK starts an approach from where the tip is; a return
command during APPROACH starts the release at once.

Eq 12 during overlaps: ``w_oz = k_w * max(y_g)`` over the groups in ROTATE. Both groups then
move with the object; the max keeps the command continuous when the holding group changes.

A target beyond a joint limit is clamped (the finger stops at its limit and the surface slides
under it; the plant reports slip), so margins never go below 0 through the IK.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

import cpg
from graspopt.hand import FastFK, FastIK, fingertip_positions

from .scenario import Scenario

__all__ = ["Controller", "Phase"]


class Phase(IntEnum):
    """Phase of a finger group."""

    FREE = 0
    APPROACH = 1
    ROTATE = 2
    RELEASE = 3
    BACK = 4


class Controller:
    """Closed-loop controller state for one episode.

    Parameters
    ----------
    scenario : Scenario
        The episode's parameters.
    """

    def __init__(self, sc: Scenario) -> None:
        self.sc = sc
        g = sc.hand
        self.geom = g
        self.F = g.n_fingers
        self.finger_neuron = np.array([i % 2 for i in range(self.F)])
        self.groups = [np.flatnonzero(self.finger_neuron == k) for k in range(2)]
        self.net = cpg.mutual_inhibition(sc.inhibition, sc.cpg)
        rng = np.random.default_rng(sc.seed)
        u0 = np.array([1.0, 0.0]) + 1e-3 * rng.standard_normal(2)
        self.state = cpg.init_state(self.net, u=u0)
        self.mask = cpg.group_mask(tuple(self.finger_neuron), 2)
        self.ik = FastIK(g)
        self.fk = FastFK(g)
        self.r = sc.radius
        self.psi = np.asarray(g.base_angles)
        lo, hi = g.limits
        self.lo, self.hi = lo, hi
        # initial posture: joint 1 = 0 and the tip approach_distance outside the surface
        self.q_init = self._solve(self._surface(self.psi, self.r + sc.approach_distance))[0].copy()
        self.phase = [Phase.FREE, Phase.FREE]
        self.t_phase = [0.0, 0.0]
        self.start_tips = fingertip_positions(g, self.q_init)
        self.start_q = self.q_init.copy()
        self.contact_angle = self.psi.copy()  # world angle of each finger's contact point
        self.angle_at_contact = np.zeros(self.F)
        self.q = self.q_init.copy()
        self.tips = self.start_tips.copy()
        self.targets = self.start_tips.copy()
        self.limited = np.zeros(self.F, bool)
        self.S = np.zeros(2)
        self.y = np.maximum(self.state.u, 0.0).copy()
        self.prev_u = self.state.u.copy()
        self.events: list[tuple[float, int, str]] = []

    # ------------------------------------------------------------------ helpers
    def _surface(self, ang: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
        out = np.empty((*np.shape(ang), 3))
        out[..., 0] = radius * np.cos(ang)
        out[..., 1] = radius * np.sin(ang)
        out[..., 2] = self.geom.grasp_height
        return out

    def _solve(self, targets: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        q, ok = self.ik(targets)
        clipped = np.clip(q, self.lo, self.hi)
        limited = np.any(clipped != q, axis=1)
        for i in np.flatnonzero(clipped[:, 0] != q[:, 0]):
            self._on_surface(int(i), clipped, targets[i])
        return clipped, limited | ~ok

    def _on_surface(self, i: int, q: NDArray[np.float64], target: NDArray[np.float64]) -> None:
        """Joint 1 of finger ``i`` is clamped: put its tip where that finger plane meets the
        cylinder through ``target`` (the surface then slides under the tip) instead of
        keeping joints 2-3 of the unreachable target, which would push the tip into the object.
        """  # noqa: D205
        g = self.geom
        R = g.base_frames[i]
        b = g.base_positions[i]
        u = R[:, 0] * math.cos(q[i, 0]) + R[:, 1] * math.sin(q[i, 0])  # horizontal finger direction
        rad = math.hypot(target[0], target[1])
        bu = b[0] * u[0] + b[1] * u[1]
        disc = bu * bu - (b[0] ** 2 + b[1] ** 2) + rad * rad
        if disc < 0:
            return
        s = -bu - math.sqrt(disc)  # first crossing of the cylinder seen from the base
        h = target[2] - b[2]  # z_b points down: the drop below the base is -dz
        rho, hb = s - g.l1, -h
        l2, l3 = g.l2, g.l3
        c3 = (rho * rho + hb * hb - l2 * l2 - l3 * l3) / (2 * l2 * l3)
        if abs(c3) > 1:
            return
        a3 = math.acos(c3)
        a2 = math.atan2(hb, rho) - math.atan2(l3 * math.sin(a3), l2 + l3 * math.cos(a3))
        q[i, 1] = min(max(a2, self.lo[i, 1]), self.hi[i, 1])
        q[i, 2] = min(max(a3, self.lo[i, 2]), self.hi[i, 2])

    def holding(self) -> NDArray[np.bool_]:
        """Fingers whose group is in ROTATE, shape (F,)."""
        return np.array([self.phase[k] == Phase.ROTATE for k in self.finger_neuron])

    def omega_command(self) -> float:
        """Eq 12: ``k_w * max(y_g)`` over the groups in ROTATE [rad/s] (0 if none)."""
        ys = [self.y[k] for k in range(2) if self.phase[k] == Phase.ROTATE]
        return self.sc.k_w * max(ys) if ys else 0.0

    # ------------------------------------------------------------------ one tick
    def triggers(self, t: float) -> None:
        """Apply the motion triggers seen since the last tick (sign changes of ``u``)."""
        u = self.state.u
        for k in range(2):
            a, b = self.prev_u[k], u[k]
            if a <= 0.0 < b:
                self.events.append((t, k, "contact"))
                self._start(k, Phase.APPROACH, t)
            elif b <= 0.0 < a:
                self.events.append((t, k, "return"))
                if self.phase[k] in (Phase.APPROACH, Phase.ROTATE):
                    self._start(k, Phase.RELEASE, t)
        self.prev_u[:] = u

    def _start(self, k: int, phase: Phase, t: float) -> None:
        self.phase[k] = phase
        self.t_phase[k] = t
        idx = self.groups[k]
        self.start_tips[idx] = self.tips[idx]
        self.start_q[idx] = self.q[idx]
        if phase in (Phase.APPROACH, Phase.RELEASE):
            ang = np.arctan2(self.tips[idx, 1], self.tips[idx, 0])
            self.contact_angle[idx] = ang

    def plan(self, t: float, angle: float) -> None:
        """Fingertip targets and joint angles for time ``t`` and object angle ``angle``."""
        sc = self.sc
        for k in range(2):
            idx = self.groups[k]
            ph = self.phase[k]
            el = t - self.t_phase[k]
            if ph is Phase.FREE:
                self.q[idx] = self.q_init[idx]
                continue
            if ph is Phase.APPROACH:
                goal = self._surface(self.contact_angle[idx], self.r)
                dist = np.linalg.norm(goal - self.start_tips[idx], axis=1).max()
                s = min(1.0, el * sc.approach_speed / dist) if dist > 0 else 1.0
                self.targets[idx] = self.start_tips[idx] + s * (goal - self.start_tips[idx])
                if s >= 1.0:
                    self.phase[k] = Phase.ROTATE
                    self.t_phase[k] = t
                    self.angle_at_contact[idx] = angle
            elif ph is Phase.ROTATE:
                ang = self.contact_angle[idx] + (angle - self.angle_at_contact[idx])
                self.targets[idx] = self._surface(ang, self.r)
            elif ph is Phase.RELEASE:
                out = self._surface(self.contact_angle[idx], self.r + sc.approach_distance)
                dist = np.linalg.norm(out - self.start_tips[idx], axis=1).max()
                s = min(1.0, el * sc.release_speed / dist) if dist > 0 else 1.0
                self.targets[idx] = self.start_tips[idx] + s * (out - self.start_tips[idx])
                if s >= 1.0:
                    self.phase[k] = Phase.BACK
                    self.t_phase[k] = t
                    self.start_q[idx] = self._solve(self.targets)[0][idx]
            if self.phase[k] is Phase.BACK:
                el = t - self.t_phase[k]
                dq = self.q_init[idx] - self.start_q[idx]
                T = float(np.abs(dq).max()) * math.pi / (2.0 * sc.back_speed)  # cosine profile
                s = 1.0 if T <= 0 else min(1.0, el / T)
                w = 0.5 - 0.5 * math.cos(math.pi * s)
                self.q[idx] = self.start_q[idx] + w * dq
                if s >= 1.0:
                    self.phase[k] = Phase.FREE
                continue
            # the planned Cartesian phases go through the IK
        cart = [k for k in range(2) if self.phase[k] in (Phase.APPROACH, Phase.ROTATE, Phase.RELEASE)]
        if cart:
            q, lim = self._solve(self.targets)
            for k in cart:
                idx = self.groups[k]
                self.q[idx] = q[idx]
                self.limited[idx] = lim[idx]
        for k in range(2):
            if self.phase[k] in (Phase.FREE, Phase.BACK):
                self.limited[self.groups[k]] = False
        self.tips[:] = self.fk(self.q)

    def feedback(self) -> NDArray[np.float64]:
        """Eqs 4-7 from the current joint angles (per-group or role reading)."""
        m = np.minimum(self.q - self.lo, self.hi - self.q).min(axis=1)
        if self.sc.feedback == "group":
            mask = self.mask
        else:
            mask = cpg.role_mask(self.y[self.finger_neuron] > 0)
        self.S[:] = cpg.feedback(m, mask, self.sc.k_s)
        return self.S

    def advance_cpg(self) -> None:
        """Integrate the CPG over one control tick with the current feedback."""
        cpg.step(self.state, self.S, self.sc.physics_dt, substeps=self.sc.substeps)
        np.maximum(self.state.u, 0.0, out=self.y)
