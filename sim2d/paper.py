"""The paper's facts in one place: Table I, joint limits, finger groups, Section VI targets.

What the paper measured (Section VI, Fig 9) is the reproduction target.

Table I, the limits and the groups are defined where the packages that use them live (``cpg``
and ``graspopt.hand`` may not import each other, so each holds its constant and
:func:`check_consistent` plus a test prove they are the same numbers); this module gathers them
for the sandbox, the experiments and the tests. The targets are used by
``experiments/reproduce_paper.py`` (the table beside the toolkit's figures),
``experiments/calibrate.py`` (the objective) and the tests. The readings behind the numbers are
in ``docs/paper_readings.md`` §6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cpg
from graspopt.hand import PAPER_JOINT_LOWER, PAPER_JOINT_UPPER

__all__ = [
    "DIAMETERS",
    "FIGURES",
    "FINGER_NEURON",
    "Figure",
    "INHIBITION",
    "JOINT_LIMITS",
    "TABLE_I",
    "check_consistent",
    "targets",
]

#: Table I: tau = 1 s, tau' = 9 s, beta = 6, u0 = 10 (docs/paper_readings.md §1)
TABLE_I = cpg.MatsuokaParams()
#: magnitude of the mutual inhibition, W12 = W21 = -1.8 (docs/paper_readings.md §1)
INHIBITION = 1.8
#: joint limits of every finger [rad], joint 2 read as [pi/18, 4 pi/9] (docs/paper_readings.md §2)
JOINT_LIMITS = cpg.PAPER_LIMITS
#: neuron driving each finger: N1 -> fingers 1 and 3, N2 -> fingers 2 and 4
FINGER_NEURON = cpg.PAPER_FINGER_NEURON


def check_consistent() -> None:
    """Raise AssertionError if the packages' copies of the paper's constants differ."""
    if tuple(JOINT_LIMITS.lower) != tuple(PAPER_JOINT_LOWER) or tuple(JOINT_LIMITS.upper) != tuple(PAPER_JOINT_UPPER):
        raise AssertionError("cpg.PAPER_LIMITS and graspopt.hand.PAPER_JOINT_LOWER/UPPER differ")
    if tuple(FINGER_NEURON) != tuple(i % 2 for i in range(len(FINGER_NEURON))):
        raise AssertionError("the sandbox's finger groups (i % 2) differ from cpg.PAPER_FINGER_NEURON")


@dataclass(frozen=True)
class Figure:
    """One measured quantity of Section VI for the 50 mm and 75 mm cylinders."""

    label: str  #: how the paper names it (with its unit)
    metric: str  #: the :class:`~sim2d.EpisodeMetrics` field that measures it
    at_50mm: float
    at_75mm: float


#: the cylinder diameters of the experiment [m]
DIAMETERS = (0.050, 0.075)

#: the four figures, in the order of the paper's table
FIGURES = (
    Figure("cycle of the N1 contact command (A to C) [s]", "cycle", 7.9, 6.3),
    Figure("contact period (A to B) [s]", "contact_period", 5.0, 3.5),
    Figure("non-contact period (B to C) [s]", "non_contact_period", 2.9, 2.8),
    Figure("object rotation per cycle [rad]", "rotation_per_cycle", math.pi / 3, math.pi / 4),
)


def targets() -> dict[float, tuple[float, ...]]:
    """Return ``{diameter [m]: (cycle, contact, non-contact [s], rotation per cycle [rad])}``."""
    return {d: tuple(f.at_50mm if d == DIAMETERS[0] else f.at_75mm for f in FIGURES) for d in DIAMETERS}
