"""Named state of the closed loop: NamedTuples of arrays that numba compiles and Python reads.

The control tick (:mod:`sim2d.tick`) reads and updates these in place, compiled or as Python.
Scalars that change during an episode are 1-element arrays (a NamedTuple is immutable).

* :class:`HandConsts`: the hand's geometry, finger groups and initial posture;
* :class:`TickSettings`: the scenario's controller constants;
* :class:`OscillatorConsts`: the CPG's constants and integration step;
* :class:`ControlState`: everything the controller remembers between ticks (and the CPG state);
* :class:`Recorder`: the per-tick series of an episode (one for every loop).

:func:`build` makes all of them for a :class:`~sim2d.Scenario`.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

import cpg

from .scenario import Scenario

__all__ = [
    "ControlState",
    "HandConsts",
    "OscillatorConsts",
    "Phase",
    "Recorder",
    "TickSettings",
    "finger_groups",
    "new_recorder",
]

F64 = NDArray[np.float64]


class Phase(IntEnum):
    """Phase of a finger group (docs/paper_readings.md §5 has the phase machine)."""

    FREE = 0
    APPROACH = 1
    ROTATE = 2
    RELEASE = 3
    BACK = 4


class HandConsts(NamedTuple):
    """Hand constants for the tick (``F`` fingers)."""

    bases: F64  #: (F, 3) joint-1 positions [m]
    frames: F64  #: (F, 3, 3) base frames, axes as columns
    lengths: F64  #: (3,) l1, l2, l3 [m]
    lower: F64  #: (3,) joint lower limits [rad]
    upper: F64  #: (3,) joint upper limits [rad]
    finger_neuron: NDArray[np.int64]  #: (F,) neuron (group) driving each finger
    q_init: F64  #: (F, 3) initial posture [rad]


class TickSettings(NamedTuple):
    """The scenario's controller constants (SI units)."""

    radius: float  #: object radius [m]
    grasp_height: float  #: z of the grasp plane [m]
    approach_distance: float  #: stand-off of a free tip [m]
    approach_speed: float  #: [m/s]
    release_speed: float  #: [m/s]
    back_speed: float  #: largest joint speed of the back motion [rad/s]
    k_s: float  #: feedback gain (Eqs 6-7) [1/rad]
    k_w: float  #: Eq 12 gain [rad/s]
    period: float  #: control tick [s]
    role_feedback: bool  #: Eqs 6-7 read by role (grasping / free) instead of per group
    measured: bool  #: feedback from the measured joint angles instead of the commanded ones
    slip_reflex: bool  #: the slip reflex is on (docs/paper_readings.md §5c)
    contact_response: bool  #: the contact response is on
    mu: float  #: friction coefficient the controller assumes [-]
    slip_use: float  #: friction use that triggers the slip reflex [-]
    slip_speed: float  #: slip speed that triggers it [m/s]
    slip_gain: float  #: grip raise per triggering tick [-]
    slip_max: float  #: largest grip factor [-]
    slip_keep: float  #: ``exp(-period / slip_decay)``: the raise left after one quiet tick [-]
    slip_safe: float  #: friction use under which the raised grip may decay: ``slip_safe * slip_use`` [-]
    settle_ticks: int  #: ticks a finger has touched before the slip reflex reads it
    friction_keep: (
        float  #: ``exp(-period / friction_memory)``: what the friction estimate keeps of its drop per tick [-]
    )
    contact_ticks: int  #: ticks without contact before the CPG is held
    rescue_speed: float  #: contact response: speed of the other group's corrective approach [m/s]


class OscillatorConsts(NamedTuple):
    """CPG constants: ``params`` as :func:`cpg.scalar.two_neuron_step`, tonic input, step."""

    params: tuple[float, float, float, float, float, float, float]
    u0: float
    h: float  #: integration step [s] (the physics step)
    substeps: int  #: steps per control tick


class ControlState(NamedTuple):
    """What the controller remembers between ticks (updated in place)."""

    q: F64  #: (F, 3) commanded joint angles [rad]
    tips: F64  #: (F, 3) commanded fingertip positions [m]
    targets: F64  #: (F, 3) Cartesian targets of the phases that have them [m]
    start_tips: F64  #: (F, 3) tips when the group's phase started [m]
    start_q: F64  #: (F, 3) joint angles when the phase started [rad]
    q_measured: F64  #: (F, 3) joint angles measured from the plant's fingertips [rad]
    q_work: F64  #: (F, 3) scratch for the IK
    contact_angle: F64  #: (F,) world angle of each finger's contact point [rad]
    angle_at_contact: F64  #: (F,) commanded object angle when the group touched [rad]
    hold: NDArray[np.bool_]  #: (F,) finger's group is in ROTATE
    limited: NDArray[np.bool_]  #: (F,) target clamped at a joint limit or unreachable
    lim_work: NDArray[np.bool_]  #: (F,) scratch for the IK of the measured angles
    phase: NDArray[np.int64]  #: (2,) :class:`Phase` of each group
    t_phase: F64  #: (2,) time the phase started [s]
    prev_u: F64  #: (2,) neuron states at the last tick (triggers)
    u: F64  #: (2,) CPG neuron states
    v: F64  #: (2,) CPG fatigue states
    y: F64  #: (2,) neuron outputs max(u, 0)
    S: F64  #: (2,) feedback of this tick
    angle_cmd: F64  #: (1,) Eq 12 integrated: the controller's object angle [rad]
    w_cmd: F64  #: (1,) Eq 12 command of this tick [rad/s]
    grip: F64  #: (1,) slip reflex: factor on the holding fingers' normal forces [-]
    mu_seen: F64  #: (1,) slip reflex: the friction coefficient the hand has sensed [-]
    slid: NDArray[np.int64]  #: (F,) slip reflex: ticks each settled finger has slid in a row
    touched: NDArray[np.int64]  #: (F,) reflexes: ticks each holding finger has touched in a row
    settled: NDArray[np.bool_]  #: (F,) reflexes: the holding finger has touched ``contact_ticks`` ticks in a row
    lost: NDArray[np.int64]  #: (2,) contact response: ticks a settled finger of each group has been without contact
    paused: NDArray[np.bool_]  #: (1,) contact response: the CPG and Eq 12 are held
    rescue: NDArray[np.int64]  #: (2,) contact response: 1 = corrective approach asked for, 2 = under way


class Recorder(NamedTuple):
    """Per-tick series of an episode (``K`` ticks); see :class:`~sim2d.Episode`."""

    u: F64
    y: F64
    S: F64
    omega_cmd: F64
    omega: F64
    angle: F64
    q: F64
    q_measured: F64
    phase: NDArray[np.int64]
    contact: NDArray[np.bool_]
    tips: F64
    normal_force: F64
    tangential_force: F64
    slip: F64
    grip: F64
    paused: NDArray[np.bool_]
    gfo_ok: NDArray[np.bool_]


def new_recorder(K: int, F: int) -> Recorder:
    """Empty series for ``K`` ticks and ``F`` fingers."""
    return Recorder(
        u=np.empty((K, 2)),
        y=np.empty((K, 2)),
        S=np.empty((K, 2)),
        omega_cmd=np.empty(K),
        omega=np.empty(K),
        angle=np.empty(K),
        q=np.empty((K, F, 3)),
        q_measured=np.empty((K, F, 3)),
        phase=np.empty((K, 2), np.int64),
        contact=np.empty((K, F), bool),
        tips=np.empty((K, F, 3)),
        normal_force=np.full((K, F), np.nan),
        tangential_force=np.full((K, F), np.nan),
        slip=np.empty((K, F)),
        grip=np.ones(K),
        paused=np.zeros(K, bool),
        gfo_ok=np.ones(K, bool),
    )


def _read_only(a: Any) -> F64:
    """Return a read-only C-contiguous float64 copy of ``a``.

    The geometry's arrays are read-only, but a pickle (a sweep's worker processes) gives them back
    writable, and numba types read-only and writable arrays apart: the compiled tick was compiled
    twice, once per kind (about 25 s each on an empty cache). A copy marked read-only is the same
    type wherever the geometry came from: one signature, the same numbers.
    """
    out = np.array(a, dtype=float, order="C")
    out.setflags(write=False)
    return out


def hand_consts(sc: Scenario) -> HandConsts:
    """Hand constants of a scenario (``q_init`` still zero: :func:`sim2d.tick.initial_posture` fills it)."""
    g = sc.hand
    F = g.n_fingers
    return HandConsts(
        bases=_read_only(g.base_positions),
        frames=_read_only(g.base_frames),
        lengths=np.array([g.l1, g.l2, g.l3]),
        lower=np.array(g.lower, dtype=float),
        upper=np.array(g.upper, dtype=float),
        finger_neuron=finger_groups(F),
        q_init=np.zeros((F, 3)),
    )


def finger_groups(n_fingers: int) -> NDArray[np.int64]:
    """Group (driving neuron) of each finger, shape (F,): N1 drives fingers 1, 3, ..., N2 fingers 2, 4, ..."""
    return np.array([i % 2 for i in range(n_fingers)], dtype=np.int64)


def tick_settings(sc: Scenario) -> TickSettings:
    """Return the controller constants of a scenario."""
    return TickSettings(
        radius=float(sc.radius),
        grasp_height=float(sc.hand.grasp_height),
        approach_distance=float(sc.approach_distance),
        approach_speed=float(sc.approach_speed),
        release_speed=float(sc.release_speed),
        back_speed=float(sc.back_speed),
        k_s=float(sc.k_s),
        k_w=float(sc.k_w),
        period=float(sc.control_period),
        role_feedback=sc.feedback == "role",
        measured=sc.joint_angles == "measured",
        slip_reflex="slip" in sc.reflexes,
        contact_response="contact" in sc.reflexes,
        mu=float(sc.mu),
        slip_use=float(sc.slip_use),
        slip_speed=float(sc.slip_speed),
        slip_gain=float(sc.slip_gain),
        slip_max=float(sc.slip_max),
        slip_keep=float(math.exp(-sc.control_period / sc.slip_decay)),
        slip_safe=float(sc.slip_safe * sc.slip_use),
        settle_ticks=int(sc.settle_ticks),
        friction_keep=float(math.exp(-sc.control_period / sc.friction_memory)),
        contact_ticks=int(sc.contact_ticks),
        rescue_speed=float(sc.rescue_speed),
    )


def oscillator_consts(sc: Scenario) -> OscillatorConsts:
    """CPG constants of a scenario (the mutual-inhibition network of :func:`cpg.mutual_inhibition`)."""
    p = sc.cpg
    W = cpg.mutual_inhibition(sc.inhibition, p).weights
    par = (
        1.0 / p.tau,
        1.0 / p.tau_prime,
        float(p.beta),
        float(W[0, 0]),
        float(W[0, 1]),
        float(W[1, 0]),
        float(W[1, 1]),
    )
    return OscillatorConsts(par, float(p.u0), float(sc.physics_dt), int(sc.substeps))


def control_state(sc: Scenario, q_init: F64, tips0: F64) -> ControlState:
    """Fresh controller state at the initial posture; the CPG starts near ``u = (1, 0)`` (seeded)."""
    F = q_init.shape[0]
    rng = np.random.default_rng(sc.seed)
    u = np.array([1.0, 0.0]) + 1e-3 * rng.standard_normal(2)

    def fx3(a: Any) -> F64:
        return np.array(a, dtype=float).reshape(F, 3).copy()

    return ControlState(
        q=fx3(q_init),
        tips=fx3(tips0),
        targets=fx3(tips0),
        start_tips=fx3(tips0),
        start_q=fx3(q_init),
        q_measured=fx3(q_init),
        q_work=np.zeros((F, 3)),
        contact_angle=np.arctan2(tips0[:, 1], tips0[:, 0]),
        angle_at_contact=np.zeros(F),
        hold=np.zeros(F, np.bool_),
        limited=np.zeros(F, np.bool_),
        lim_work=np.zeros(F, np.bool_),
        phase=np.zeros(2, np.int64),
        t_phase=np.zeros(2),
        prev_u=u.copy(),
        u=u.copy(),
        v=np.zeros(2),
        y=np.maximum(u, 0.0),
        S=np.zeros(2),
        angle_cmd=np.zeros(1),
        w_cmd=np.zeros(1),
        grip=np.ones(1),
        mu_seen=np.full(1, float(sc.mu)),
        slid=np.zeros(F, np.int64),
        touched=np.zeros(F, np.int64),
        settled=np.zeros(F, np.bool_),
        lost=np.zeros(2, np.int64),
        paused=np.zeros(1, np.bool_),
        rescue=np.zeros(2, np.int64),
    )
