"""The CPG rotation controller: a thin owner of the named state that :mod:`sim2d.tick` updates.

The maths of one control tick (triggers, phase machines, Eq 11 targets, IK/FK, joint-margin
feedback, Eq 12, the CPG step) is written once in :mod:`sim2d.tick`; this class builds the
state and constants for a :class:`~sim2d.Scenario` (:mod:`sim2d.state`), picks the compiled
or the Python form of the tick, and offers the tick's two halves as methods for custom loops.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from ._jit import have_numba
from .plants import PlantOutput
from .scenario import Scenario
from .state import (
    Phase,
    Recorder,
    control_state,
    hand_consts,
    oscillator_consts,
    tick_settings,
)

__all__ = ["Controller", "Phase"]


class Controller:
    """Closed-loop controller state for one episode.

    Parameters
    ----------
    scenario : Scenario
        The episode's parameters.
    fast : bool, optional
        Compiled tick (numba) or the same functions as Python (``False``); default: compiled
        when numba is installed.

    Attributes
    ----------
    hand, settings, oscillator : NamedTuple
        Constants (:class:`~sim2d.state.HandConsts`, :class:`~sim2d.state.TickSettings`,
        :class:`~sim2d.state.OscillatorConsts`).
    state : ControlState
        What changes from tick to tick (:class:`~sim2d.state.ControlState`).
    tick : module
        :mod:`sim2d.tick`, compiled or as Python.
    """

    def __init__(self, scenario: Scenario, fast: bool | None = None) -> None:
        from . import tick

        self.scenario = sc = scenario
        self.compiled = have_numba() and fast is not False
        self.tick: ModuleType = tick if self.compiled else tick.python_tick()
        hand = hand_consts(sc)
        self.settings = tick_settings(sc)
        self.oscillator = oscillator_consts(sc)
        F = hand.bases.shape[0]
        q0, tips0 = np.zeros((F, 3)), np.zeros((F, 3))
        self.tick.initial_posture(hand, self.settings, q0, tips0)
        self.hand = hand._replace(q_init=q0)
        self.state = control_state(sc, q0, tips0)
        self.n_fingers = F
        self._no_record: Recorder | None = None

    @property
    def phase(self) -> list[Phase]:
        """Phase of each finger group."""
        return [Phase(int(p)) for p in self.state.phase]

    @property
    def q(self) -> NDArray[np.float64]:
        """Commanded joint angles (F, 3) [rad] (a view of the state)."""
        return self.state.q

    @property
    def tips(self) -> NDArray[np.float64]:
        """Commanded fingertip positions (F, 3) [m] (a view of the state)."""
        return self.state.tips

    def control(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.bool_], float]:
        """First half of the tick at time ``t`` [s]: returns (tips (F, 3) [m], holding (F,), w_cmd [rad/s])."""
        self.tick.control_tick(float(t), self.state, self.hand, self.settings)
        return self.state.tips, self.state.hold, float(self.state.w_cmd[0])

    def advance(self, out: PlantOutput, k: int = -1, recorder: Recorder | None = None) -> None:
        """Second half: measured angles from ``out``, CPG step, record row ``k`` of ``recorder`` if given."""
        rec = recorder
        if rec is None:  # nothing recorded: an empty recorder, made once
            if self._no_record is None:
                from .state import new_recorder

                self._no_record = new_recorder(0, self.n_fingers)
            rec, k = self._no_record, -1
        self.tick.after_plant(int(k), self.state, self.hand, self.settings, self.oscillator, rec, out.as_tick_input())
