"""cpg: Matsuoka neural oscillators, motion triggers and joint-angle feedback.

Implements Eqs 1-7 of "CPG-Based Manipulation: Adaptive Switchings of Grasping Fingers by
Joint Angle Feedback" with the readings recorded in docs/paper_readings.md (inhibitory coupling, signed joint
margins, per-group feedback). Units: seconds for times, radians for angles; neuron states
are dimensionless.

Examples
--------
>>> import cpg
>>> net = cpg.mutual_inhibition()          # Table I, W12 = W21 = -1.8
>>> traj = cpg.simulate(net, duration=60.0, dt=1e-3)
>>> stats = cpg.cycle_stats(traj.t, traj.u, neuron=0, skip_cycles=1)
>>> round(stats.period, 1)
9.8
"""

from .analysis import CycleStats, MatsuokaEstimate, cycle_stats, matsuoka_estimate, on_intervals
from .errors import CPGError, MissingExtraError, NumericalError, ParameterError, ShapeError, StepTooLargeError
from .feedback import (
    PAPER_LIMITS,
    JointLimits,
    feedback,
    finger_margin,
    group_mask,
    joint_margin,
    role_mask,
)
from .integrate import CPGState, Trajectory, default_backend, init_state, simulate, step
from .network import (
    Equilibrium,
    MatsuokaNetwork,
    NetworkBatch,
    mutual_inhibition,
    oscillation_condition,
)
from .params import MatsuokaParams
from .stability import max_stable_step
from .triggers import (
    PAPER_FINGER_NEURON,
    TriggerDetector,
    TriggerEvent,
    Triggers,
    find_triggers,
    group_flags,
)

__all__ = [
    "CPGError",
    "CPGState",
    "CycleStats",
    "Equilibrium",
    "JointLimits",
    "MatsuokaEstimate",
    "MatsuokaNetwork",
    "MatsuokaParams",
    "MissingExtraError",
    "NumericalError",
    "NetworkBatch",
    "PAPER_FINGER_NEURON",
    "PAPER_LIMITS",
    "ParameterError",
    "ShapeError",
    "StepTooLargeError",
    "Trajectory",
    "TriggerDetector",
    "TriggerEvent",
    "Triggers",
    "cycle_stats",
    "default_backend",
    "feedback",
    "find_triggers",
    "finger_margin",
    "group_flags",
    "group_mask",
    "init_state",
    "joint_margin",
    "matsuoka_estimate",
    "mutual_inhibition",
    "on_intervals",
    "oscillation_condition",
    "role_mask",
    "simulate",
    "step",
    "max_stable_step",
]

__version__ = "0.1.0"
