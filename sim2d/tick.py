"""One control tick of the CPG rotation controller, written once (compiled with numba or run as Python).

Data flow of one tick (:func:`control_tick`, then the plant, then :func:`after_plant`)::

    CPG state u -> triggers (sign changes of u) -> phase machines of the two finger groups
    -> Eq 12 object angle -> Eq 11 fingertip targets -> closed-form IK (+ cylinder slide)
    -> FK tips -> joint margins (Eqs 4-5) -> feedback S (Eqs 6-7) -> Eq 12 command w_cmd
    -> plant.step(tips, hold, w_cmd, grip) -> measured joint angles -> reflexes (slip: grip;
    contact: hold the CPG) -> CPG step with S -> record

Phases of a finger group (N1 drives fingers 1, 3; N2 fingers 2, 4):

* ``FREE``: at the initial posture (joint 1 = 0), the tip ``approach_distance`` outside the
  surface on the line from its base to the axis.
* ``APPROACH`` (contact command, u rises through 0): a straight move onto the surface at
  ``approach_speed``.
* ``ROTATE``: the contact point turns with the commanded object angle (Eq 11, rotation about
  z); the group holds the object.
* ``RELEASE`` (return command, u falls through 0): a straight move out by
  ``approach_distance`` at ``release_speed``.
* ``BACK``: a joint-space move to the initial posture with a cosine velocity profile whose
  largest joint speed is ``back_speed``.

A contact command during RELEASE or BACK starts an approach from where the tip is; a return
command during APPROACH starts the release at once. Eq 12 during overlaps:
``w_cmd = k_w * max(y_g)`` over the groups in ROTATE. A target beyond a joint limit is clamped;
when joint 1 is clamped the tip stays where the finger plane meets the object's cylinder (the
surface slides under it and the plant reports slip). docs/paper_readings.md has the readings.

Every function here is marked :func:`~sim2d._jit.kernel`: importing this module compiles them
with numba when it is installed; :func:`python_tick` returns the same source executed as plain
Python (``run_episode(..., fast=False)`` and machines without numba). State and constants are
the NamedTuples of :mod:`sim2d.state`; no function takes more than 12 arguments.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import TYPE_CHECKING

from cpg.scalar import two_neuron_step
from graspopt.hand.finger import finger_fk, finger_ik, finger_plane_on_cylinder

from ._jit import kernel, python_copy
from .plants.kinematic import kinematic_step
from .plants.output import TickInput

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from .plants.kinematic import KinematicState
    from .state import F64, ControlState, HandConsts, OscillatorConsts, Recorder, TickSettings

    BoolArray = NDArray[np.bool_]

FREE, APPROACH, ROTATE, RELEASE, BACK = 0, 1, 2, 3, 4

_fk = kernel(finger_fk)
_ik = kernel(finger_ik)
_plane = kernel(finger_plane_on_cylinder)
_cpg_step = kernel(two_neuron_step)
_kinematic_step = kernel(kinematic_step)


@kernel
def solve_ik(hand: HandConsts, targets: F64, q: F64, limited: BoolArray, slide: bool) -> None:
    """Joint angles ``q`` (F, 3) for ``targets`` (F, 3) [m], clamped to the limits.

    ``limited[i]`` is set when finger ``i``'s target was out of reach or clamped. With ``slide``
    a finger whose joint 1 was clamped puts its tip where its plane meets the cylinder through
    the target (see module docstring).
    """
    lo, hi = hand.lower, hand.upper
    for i in range(targets.shape[0]):
        a1, a2, a3, good = _ik(hand.bases[i], hand.frames[i], hand.lengths, targets[i, 0], targets[i, 1], targets[i, 2])
        raw = (a1, a2, a3)
        lim = not good
        for j in range(3):
            val = min(max(raw[j], lo[j]), hi[j])
            if val != raw[j]:
                lim = True
            q[i, j] = val
        limited[i] = lim
        if slide and q[i, 0] != a1:
            rad = math.hypot(targets[i, 0], targets[i, 1])
            x, y, z, found = _plane(hand.bases[i], hand.frames[i], q[i, 0], rad, targets[i, 2])
            if found:
                b1, b2, b3, ok = _ik(hand.bases[i], hand.frames[i], hand.lengths, x, y, z)
                if ok:
                    q[i, 1] = min(max(b2, lo[1]), hi[1])
                    q[i, 2] = min(max(b3, lo[2]), hi[2])


@kernel
def solve_fk(hand: HandConsts, q: F64, tips: F64) -> None:
    """Fingertip positions ``tips`` (F, 3) [m] for joint angles ``q`` (F, 3) [rad]."""
    for i in range(q.shape[0]):
        x, y, z = _fk(hand.bases[i], hand.frames[i], hand.lengths, q[i, 0], q[i, 1], q[i, 2])
        tips[i, 0] = x
        tips[i, 1] = y
        tips[i, 2] = z


@kernel
def initial_posture(hand: HandConsts, c: TickSettings, q: F64, tips: F64) -> None:
    """Compute the FREE posture: each tip ``approach_distance`` outside the surface on its base's radial line."""
    F = q.shape[0]
    targets = tips  # reused as the target buffer, then overwritten by the FK
    limited = hand.finger_neuron == -1  # (F,) False
    rad = c.radius + c.approach_distance
    for i in range(F):
        psi = math.atan2(hand.bases[i, 1], hand.bases[i, 0])
        targets[i, 0] = rad * math.cos(psi)
        targets[i, 1] = rad * math.sin(psi)
        targets[i, 2] = c.grasp_height
    solve_ik(hand, targets, q, limited, True)
    solve_fk(hand, q, tips)


@kernel
def _start_phase(st: ControlState, hand: HandConsts, k: int, phase: int, t: float) -> None:
    """Group ``k`` starts ``phase`` at ``t`` from where its tips are."""
    st.phase[k] = phase
    st.t_phase[k] = t
    st.rescue[k] = 0
    for i in range(st.q.shape[0]):
        if hand.finger_neuron[i] == k:
            for j in range(3):
                st.start_tips[i, j] = st.tips[i, j]
                st.start_q[i, j] = st.q[i, j]
            st.contact_angle[i] = math.atan2(st.tips[i, 1], st.tips[i, 0])


@kernel
def apply_triggers(t: float, st: ControlState, hand: HandConsts) -> None:
    """Motion triggers seen since the last tick: u rising through 0 = contact, falling = return."""
    for k in range(2):
        a, b = st.prev_u[k], st.u[k]
        if a <= 0.0 < b:
            _start_phase(st, hand, k, APPROACH, t)
        elif b <= 0.0 < a and (st.phase[k] == APPROACH or st.phase[k] == ROTATE):
            _start_phase(st, hand, k, RELEASE, t)
        st.prev_u[k] = b
        if st.rescue[k] == 1:  # the contact response's corrective approach (reflexes)
            _start_phase(st, hand, k, APPROACH, t)
            st.rescue[k] = 2


@kernel
def _straight_move(t: float, st: ControlState, hand: HandConsts, c: TickSettings, k: int) -> bool:
    """APPROACH / RELEASE targets of group ``k``: a straight line at the phase's speed; True when arrived."""
    ph = st.phase[k]
    rad = c.radius if ph == APPROACH else c.radius + c.approach_distance
    speed = c.approach_speed if ph == APPROACH else c.release_speed
    if ph == APPROACH and st.rescue[k] == 2:
        speed = c.rescue_speed
    F = st.q.shape[0]
    dist = 0.0
    for i in range(F):
        if hand.finger_neuron[i] == k:
            gx = rad * math.cos(st.contact_angle[i]) - st.start_tips[i, 0]
            gy = rad * math.sin(st.contact_angle[i]) - st.start_tips[i, 1]
            gz = c.grasp_height - st.start_tips[i, 2]
            dist = max(dist, math.sqrt(gx * gx + gy * gy + gz * gz))
    s = min(1.0, (t - st.t_phase[k]) * speed / dist) if dist > 0 else 1.0
    for i in range(F):
        if hand.finger_neuron[i] == k:
            gx = rad * math.cos(st.contact_angle[i])
            gy = rad * math.sin(st.contact_angle[i])
            st.targets[i, 0] = st.start_tips[i, 0] + s * (gx - st.start_tips[i, 0])
            st.targets[i, 1] = st.start_tips[i, 1] + s * (gy - st.start_tips[i, 1])
            st.targets[i, 2] = st.start_tips[i, 2] + s * (c.grasp_height - st.start_tips[i, 2])
    return s >= 1.0


@kernel
def _back_move(t: float, st: ControlState, hand: HandConsts, c: TickSettings, k: int) -> None:
    """BACK: cosine-profile joint move of group ``k`` to the initial posture; FREE when there."""
    F = st.q.shape[0]
    span = 0.0
    for i in range(F):
        if hand.finger_neuron[i] == k:
            for j in range(3):
                span = max(span, abs(hand.q_init[i, j] - st.start_q[i, j]))
    T = span * math.pi / (2.0 * c.back_speed)
    s = 1.0 if T <= 0 else min(1.0, (t - st.t_phase[k]) / T)
    w = 0.5 - 0.5 * math.cos(math.pi * s)
    for i in range(F):
        if hand.finger_neuron[i] == k:
            for j in range(3):
                st.q[i, j] = st.start_q[i, j] + w * (hand.q_init[i, j] - st.start_q[i, j])
    if s >= 1.0:
        st.phase[k] = FREE


@kernel
def plan(t: float, st: ControlState, hand: HandConsts, c: TickSettings) -> None:
    """Phase machines, Eq 11 targets and the joint angles and tips of tick ``t``."""
    F = st.q.shape[0]
    for k in range(2):
        ph = st.phase[k]
        if ph == FREE:
            for i in range(F):
                if hand.finger_neuron[i] == k:
                    for j in range(3):
                        st.q[i, j] = hand.q_init[i, j]
            continue
        if ph == APPROACH or ph == RELEASE:
            if _straight_move(t, st, hand, c, k):
                st.t_phase[k] = t
                if ph == APPROACH:
                    st.phase[k] = ROTATE
                    st.rescue[k] = 0
                    for i in range(F):
                        if hand.finger_neuron[i] == k:
                            st.angle_at_contact[i] = st.angle_cmd[0]
                else:  # the back move starts from the joint angles of the release's end
                    st.phase[k] = BACK
                    solve_ik(hand, st.targets, st.q_work, st.limited, True)
                    for i in range(F):
                        if hand.finger_neuron[i] == k:
                            for j in range(3):
                                st.start_q[i, j] = st.q_work[i, j]
        elif ph == ROTATE:  # Eq 11: the contact point turns with the object
            for i in range(F):
                if hand.finger_neuron[i] == k:
                    ang = st.contact_angle[i] + (st.angle_cmd[0] - st.angle_at_contact[i])
                    st.targets[i, 0] = c.radius * math.cos(ang)
                    st.targets[i, 1] = c.radius * math.sin(ang)
                    st.targets[i, 2] = c.grasp_height
        if st.phase[k] == BACK:
            _back_move(t, st, hand, c, k)
    cartesian = False
    for k in range(2):
        if st.phase[k] == APPROACH or st.phase[k] == ROTATE or st.phase[k] == RELEASE:
            cartesian = True
    if cartesian:
        solve_ik(hand, st.targets, st.q_work, st.limited, True)
    for i in range(F):
        pk = st.phase[hand.finger_neuron[i]]
        if pk == APPROACH or pk == ROTATE or pk == RELEASE:
            for j in range(3):
                st.q[i, j] = st.q_work[i, j]
        else:
            st.limited[i] = False
    solve_fk(hand, st.q, st.tips)


@kernel
def feedback(st: ControlState, hand: HandConsts, c: TickSettings) -> None:
    """Eqs 4-7: ``S_k = k_s * max(0, min margin)`` over group ``k``'s fingers (or by role).

    The margins come from the commanded or, with ``c.measured``, the measured joint angles.
    The role reading (literal Eqs 6-7) puts fingers whose neuron fires in row 0 and the
    others in row 1; an empty row gives 0.
    """
    q = st.q_measured if c.measured else st.q
    low0 = math.inf
    low1 = math.inf
    for i in range(q.shape[0]):
        m = math.inf
        for j in range(3):
            m = min(m, min(q[i, j] - hand.lower[j], hand.upper[j] - q[i, j]))
        g = hand.finger_neuron[i]
        if c.role_feedback:
            g = 0 if st.y[g] > 0 else 1
        if g == 0:
            low0 = min(low0, m)
        else:
            low1 = min(low1, m)
    st.S[0] = 0.0 if low0 == math.inf else c.k_s * max(low0, 0.0)
    st.S[1] = 0.0 if low1 == math.inf else c.k_s * max(low1, 0.0)


@kernel
def omega_command(st: ControlState, hand: HandConsts, c: TickSettings) -> None:
    """Eq 12: ``w_cmd = k_w * max(y_g)`` over the groups in ROTATE (0 if none, or held); sets ``hold``."""
    wc = 0.0
    holding = False
    for k in range(2):
        if st.phase[k] == ROTATE:
            wc = max(wc, c.k_w * st.y[k]) if holding else c.k_w * st.y[k]
            holding = True
    for i in range(st.hold.shape[0]):
        st.hold[i] = st.phase[hand.finger_neuron[i]] == ROTATE
    if c.contact_response and st.paused[0]:
        wc = 0.0  # the contact response holds the rotation with the CPG
    st.w_cmd[0] = wc


@kernel
def _firm(st: ControlState, hand: HandConsts, k: int, contact: BoolArray) -> bool:
    """Whether group ``k`` holds firmly: in ROTATE, every finger of it settled and touching."""
    if st.phase[k] != ROTATE:
        return False
    for i in range(st.hold.shape[0]):
        if hand.finger_neuron[i] == k and not (st.settled[i] and contact[i]):
            return False
    return True


@kernel
def _counted(st: ControlState, c: TickSettings, contact: BoolArray, i: int) -> bool:
    """Whether the slip reflex reads finger ``i``: settled, touching, for ``settle_ticks`` ticks in a row."""
    return st.settled[i] and contact[i] and st.touched[i] >= c.settle_ticks


@kernel
def _slip_reflex(st: ControlState, hand: HandConsts, c: TickSettings, out: TickInput) -> None:
    """Run the slip reflex on the grip factor (docs/paper_readings.md §5c): sensed friction, trigger, raise, decay.

    A finger counts once it has touched ``settle_ticks`` ticks in a row. One that slides
    (``slip >= slip_speed``) three ticks in a row is at the edge of its friction cone, so its
    ``|f_t| / f_n`` is the friction there: ``mu_seen`` drops to it (and relaxes back to ``mu``
    over ``friction_memory``). The grip never falls below ``mu / mu_seen``, the factor that gives
    the GFO's forces, planned with ``mu``, the same friction use under ``mu_seen``. Trigger: a
    counted finger slides, or its friction use ``|f_t| / (mu_seen f_n)`` reaches ``slip_use``
    while the other group does not hold firmly (during a hand-over both pairs carry the object,
    and the GFO plans the outgoing pair up to the cone). The grip decays only once every counted
    finger's use is under ``slip_safe`` (:class:`~sim2d.state.TickSettings`: ``slip_safe *
    slip_use`` of the scenario's).
    """
    contact, fn, slip, ft_norm = out.contact, out.normal_force, out.slip, out.tangential_norm
    F = st.hold.shape[0]
    for i in range(F):
        if _counted(st, c, contact, i) and slip[i] >= c.slip_speed and fn[i] > 0.0 and ft_norm[i] == ft_norm[i]:
            st.slid[i] += 1
            if st.slid[i] >= 3:
                st.mu_seen[0] = min(st.mu_seen[0], max(ft_norm[i] / fn[i], 0.01 * c.mu))
        else:
            st.slid[i] = 0
    mu = st.mu_seen[0]
    trigger = False
    safe = True
    for i in range(F):
        if not _counted(st, c, contact, i):
            continue
        if slip[i] >= c.slip_speed:
            trigger = True
        elif fn[i] > 0.0 and mu > 0.0 and ft_norm[i] == ft_norm[i]:  # (mu = 0: no friction to use)
            use = ft_norm[i] / (mu * fn[i])
            if use >= c.slip_use and not _firm(st, hand, 1 - hand.finger_neuron[i], contact):
                trigger = True
            if use >= c.slip_safe:
                safe = False
    floor = 1.0 if mu >= c.mu else min(c.slip_max, c.mu / mu)
    if trigger:
        st.grip[0] = min(c.slip_max, max(st.grip[0], floor) + c.slip_gain)
    elif safe:
        st.grip[0] = floor + (max(st.grip[0], floor) - floor) * c.slip_keep
    else:  # kept (never under the floor)
        st.grip[0] = max(st.grip[0], floor)
    st.mu_seen[0] = c.mu + (st.mu_seen[0] - c.mu) * c.friction_keep


@kernel
def reflexes(st: ControlState, hand: HandConsts, c: TickSettings, out: TickInput) -> None:
    """Run the slip reflex and the contact response (docs/paper_readings.md §5c) on what the hand senses.

    ``out`` is the plant's output (:func:`after_plant`). A holding finger is *settled* once it
    has touched for ``contact_ticks`` ticks in a row (until its group stops holding): a finger
    arriving on the surface, still pressing up to its force, neither triggers the reflex nor
    counts as lost. Slip reflex: :func:`_slip_reflex` (the grip raised by ``slip_gain``, at most
    ``slip_max``, in the tick a counted finger slides or nears its cone). Contact response: a
    group in ROTATE with a settled finger out of contact for ``contact_ticks`` ticks holds the CPG
    and Eq 12 (``paused``) until every settled finger touches again.
    """
    contact = out.contact
    F = st.hold.shape[0]
    if not (c.slip_reflex or c.contact_response):
        return
    for i in range(F):
        if st.hold[i] and contact[i]:
            st.touched[i] += 1
            if st.touched[i] >= c.contact_ticks:
                st.settled[i] = True
        else:
            st.touched[i] = 0
            if not st.hold[i]:
                st.settled[i] = False
    if c.slip_reflex:
        _slip_reflex(st, hand, c, out)
    if c.contact_response:
        paused = False
        for k in range(2):
            lost = False
            if st.phase[k] == ROTATE:
                for i in range(F):
                    if hand.finger_neuron[i] == k and st.settled[i] and not contact[i]:
                        lost = True
            st.lost[k] = st.lost[k] + 1 if lost else 0
            j = 1 - k
            firm = _firm(st, hand, j, contact)  # the other group holds with every finger settled and touching
            if st.lost[k] >= c.contact_ticks and not firm:
                paused = True
            # corrective approach: the other group grasps at once if it is not on the object
            if lost and st.rescue[j] == 0 and (st.phase[j] == FREE or st.phase[j] == BACK or st.phase[j] == RELEASE):
                st.rescue[j] = 1
        st.paused[0] = paused


@kernel
def control_tick(t: float, st: ControlState, hand: HandConsts, c: TickSettings) -> None:
    """Everything before the plant: triggers, phases, targets, IK/FK, feedback, Eq 12."""
    apply_triggers(t, st, hand)
    plan(t, st, hand, c)
    feedback(st, hand, c)
    omega_command(st, hand, c)


@kernel
def measure(st: ControlState, hand: HandConsts, positions: F64) -> None:
    """Measured joint angles: the IK (clamped, no slide) of the plant's actual fingertips (F, 3)."""
    solve_ik(hand, positions, st.q_measured, st.lim_work, False)


@kernel
def cpg_step(st: ControlState, osc: OscillatorConsts) -> None:
    """Advance the CPG over one control tick with this tick's feedback S; update y."""
    x0, x1, z0, z1 = st.u[0], st.u[1], st.v[0], st.v[1]
    c0 = osc.u0 + st.S[0]
    c1 = osc.u0 + st.S[1]
    for _ in range(osc.substeps):
        x0, x1, z0, z1 = _cpg_step(x0, x1, z0, z1, c0, c1, osc.params, osc.h, True)
    st.u[0] = x0
    st.u[1] = x1
    st.v[0] = z0
    st.v[1] = z1
    st.y[0] = max(x0, 0.0)
    st.y[1] = max(x1, 0.0)


@kernel
def record(k: int, st: ControlState, rec: Recorder, out: TickInput) -> None:
    """Write tick ``k`` of the controller and the plant output ``out`` (see :func:`after_plant`)."""
    angle, omega, contact, fn, ft, slip, ok = (
        out.angle,
        out.omega,
        out.contact,
        out.normal_force,
        out.tangential_force,
        out.slip,
        out.gfo_ok,
    )
    for g in range(2):
        rec.u[k, g] = st.u[g]
        rec.y[k, g] = st.y[g]
        rec.S[k, g] = st.S[g]
        rec.phase[k, g] = st.phase[g]
    rec.omega_cmd[k] = st.w_cmd[0]
    rec.grip[k] = st.grip[0]
    rec.paused[k] = st.paused[0]
    rec.omega[k] = omega
    rec.angle[k] = angle
    rec.gfo_ok[k] = ok
    for i in range(st.q.shape[0]):
        rec.contact[k, i] = contact[i]
        rec.normal_force[k, i] = fn[i]
        rec.tangential_force[k, i] = ft[i]
        rec.slip[k, i] = slip[i]
        for j in range(3):
            rec.q[k, i, j] = st.q[i, j]
            rec.q_measured[k, i, j] = st.q_measured[i, j]
            rec.tips[k, i, j] = st.tips[i, j]


@kernel
def finish_tick(
    k: int, st: ControlState, c: TickSettings, osc: OscillatorConsts, rec: Recorder, out: TickInput
) -> None:
    """CPG step (unless the contact response holds it), recording (tick ``k >= 0``), Eq 12 integration."""
    if not (c.contact_response and st.paused[0]):
        cpg_step(st, osc)
    if k >= 0:
        record(k, st, rec, out)
    holding = False
    for i in range(st.hold.shape[0]):
        holding = holding or st.hold[i]
    if holding:
        st.angle_cmd[0] += st.w_cmd[0] * c.period


@kernel
def after_plant(
    k: int, st: ControlState, hand: HandConsts, c: TickSettings, osc: OscillatorConsts, rec: Recorder, out: TickInput
) -> None:
    """Everything after the plant: measured angles, CPG step, recording (tick ``k >= 0``), Eq 12 integration.

    ``out`` is the plant's :class:`~sim2d.plants.TickInput` (read by name).
    """
    measure(st, hand, out.tip_positions)
    reflexes(st, hand, c, out)
    finish_tick(k, st, c, osc, rec, out)


@kernel
def run_kinematic(
    n_warm: int,
    st: ControlState,
    hand: HandConsts,
    c: TickSettings,
    osc: OscillatorConsts,
    rec: Recorder,
    plant: KinematicState,
) -> None:
    """Run the whole episode with the kinematic plant: ``n_warm`` ticks, then ``len(rec.omega)`` recorded ones."""
    n_rec = rec.omega.shape[0]
    for n in range(n_warm + n_rec):
        control_tick(n * c.period, st, hand, c)
        omega = _kinematic_step(plant, st.tips, st.hold, st.w_cmd[0], c.period)
        out = TickInput(
            plant.angle[0],
            omega,
            st.hold,
            plant.normal_force,
            plant.tangential_force,
            plant.slip,
            True,
            st.tips,
            plant.tangential_force,
        )
        st.q_measured[:] = st.q  # the tips follow the command exactly: the encoders read it
        reflexes(st, hand, c, out)
        finish_tick(n - n_warm, st, c, osc, rec, out)


def _key_caches() -> None:
    """Key numba's cache of this module's compiled functions on every source compiled into them.

    numba hashes a function's own file only; the cached episode loops here also hold the code of
    the CPG step, the finger kinematics and the kinematic plant (graspopt.ipm.cache).
    """
    import sys

    from cpg import scalar
    from graspopt.hand import finger

    from ._jit import key_on_sources
    from .plants import kinematic

    here = sys.modules.get(__name__)  # (not yet registered while python_copy executes the source)
    if here is None:
        return
    for fn in list(vars(here).values()):
        if getattr(getattr(fn, "py_func", None), "__module__", None) == __name__:
            key_on_sources(fn, [here, scalar, finger, kinematic])


_key_caches()


def python_tick() -> ModuleType:
    """Return this module's source executed as plain Python (the same functions, not compiled)."""
    import sys

    return python_copy(sys.modules[__name__])
