"""Kinematic plant: the object turns exactly as commanded while at least one finger holds it.

The paper-faithful reference: no forces, no slip of holding fingers unless a finger cannot
follow the surface (its target was clamped at a joint limit or is out of reach); then the
tip's speed against the surface point it touches is reported as slip. :func:`kinematic_step`
is the plant's one implementation: :class:`KinematicPlant` calls it as Python and the compiled
closed loop (:func:`sim2d.tick.run_kinematic`) compiles it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..scenario import Scenario
from .output import PlantOutput

__all__ = ["KinematicPlant", "KinematicState", "kinematic_step", "new_kinematic_state"]


class KinematicState(NamedTuple):
    """What the kinematic plant keeps (``F`` fingers)."""

    angle: NDArray[np.float64]  #: (1,) object angle [rad]
    prev_tips: NDArray[np.float64]  #: (F, 3) fingertips of the last tick [m]
    slip: NDArray[np.float64]  #: (F,) slip speed of this tick [m/s]
    normal_force: NDArray[np.float64]  #: (F,) NaN: no forces modelled
    tangential_force: NDArray[np.float64]  #: (F,) NaN


def new_kinematic_state(tips: NDArray[np.float64]) -> KinematicState:
    """State at the start of an episode, fingertips at ``tips`` (F, 3) [m]."""
    F = tips.shape[0]
    return KinematicState(np.zeros(1), np.array(tips, dtype=float), np.zeros(F), np.full(F, np.nan), np.full(F, np.nan))


def kinematic_step(
    plant: KinematicState, tips: NDArray[np.float64], hold: NDArray[np.bool_], omega_cmd: float, dt: float
) -> float:
    """Turn the object by ``omega_cmd * dt`` [rad] if any finger holds it; returns the actual omega [rad/s].

    Slip of a holding finger: the speed of its tip (this tick's ``tips`` against the last
    tick's, (F, 3) [m]) relative to the surface point under it, ``w x r``.
    """
    holding = False
    for i in range(hold.shape[0]):
        holding = holding or hold[i]
    w = omega_cmd if holding else 0.0
    plant.angle[0] += w * dt
    prev = plant.prev_tips
    for i in range(tips.shape[0]):
        sl = 0.0
        if holding and hold[i]:
            vx = (tips[i, 0] - prev[i, 0]) / dt + w * tips[i, 1]
            vy = (tips[i, 1] - prev[i, 1]) / dt - w * tips[i, 0]
            vz = (tips[i, 2] - prev[i, 2]) / dt
            sl = math.sqrt(vx * vx + vy * vy + vz * vz)
        plant.slip[i] = sl
        for j in range(3):
            prev[i, j] = tips[i, j]
    return w


class KinematicPlant:
    """See module docstring (the :class:`~sim2d.plants.Plant` interface around :func:`kinematic_step`).

    Parameters
    ----------
    scenario : Scenario
        Uses ``control_period`` and the hand's finger count.
    """

    def __init__(self, scenario: Scenario) -> None:
        F = scenario.hand.n_fingers
        self.dt = scenario.control_period
        self.state: KinematicState | None = None
        self._out = PlantOutput(
            0.0,
            0.0,
            np.zeros(F, bool),
            np.full(F, np.nan),
            np.full(F, np.nan),
            np.zeros(F),
            True,
            np.zeros((F, 3)),
            tangential_norm=np.full(F, np.nan),
        )

    def step(
        self, tips: NDArray[np.float64], holding: NDArray[np.bool_], omega_cmd: float, grip: float = 1.0
    ) -> PlantOutput:
        """Turn the object by ``omega_cmd * dt`` if any finger holds it (the tips follow exactly; ``grip`` is moot)."""
        if self.state is None:
            self.state = new_kinematic_state(tips)
        w = kinematic_step(self.state, tips, holding, float(omega_cmd), self.dt)
        out = self._out
        out.angle = float(self.state.angle[0])
        out.omega = w
        out.contact[:] = holding
        out.slip[:] = self.state.slip
        out.tip_positions[:] = tips
        return out
