"""Hand kinematics (Eq 11): the paper's 4-finger, 3-joint hand, closed form and Pinocchio.

:mod:`.geometry` holds the dimensions, :mod:`.finger` the scalar closed-form IK/FK of one
finger (the one implementation the control tick compiles), :mod:`.kinematics` the fast closed-form FK / IK /
Jacobians used every control tick, :mod:`.model` the Pinocchio model (URDF in and out, DLS IK)
and :mod:`.reach` the per-diameter reachability report.
"""

from .finger import finger_fk, finger_ik, finger_plane_on_cylinder
from .geometry import DEFAULT_GEOMETRY, PAPER_JOINT_LOWER, PAPER_JOINT_UPPER, HandGeometry
from .kinematics import (
    FastFK,
    FastIK,
    IKResult,
    fingertip_jacobians,
    fingertip_positions,
    ik_closed_form,
    joint_margins,
    joint_torques,
    joint_velocities,
    tip_velocities,
)
from .model import DLSResult, PinocchioHand, geometry_to_urdf
from .reach import ReachReport, can_grasp, contact_targets, graspable_diameters, max_rotation, reachability

__all__ = [
    "DEFAULT_GEOMETRY",
    "DLSResult",
    "FastFK",
    "FastIK",
    "HandGeometry",
    "IKResult",
    "PAPER_JOINT_LOWER",
    "PAPER_JOINT_UPPER",
    "PinocchioHand",
    "ReachReport",
    "can_grasp",
    "contact_targets",
    "finger_fk",
    "finger_ik",
    "finger_plane_on_cylinder",
    "fingertip_jacobians",
    "fingertip_positions",
    "geometry_to_urdf",
    "graspable_diameters",
    "ik_closed_form",
    "joint_margins",
    "joint_torques",
    "joint_velocities",
    "max_rotation",
    "reachability",
    "tip_velocities",
]
