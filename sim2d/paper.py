"""What the paper measured (Section VI, Fig 9): the reproduction target, in one place.

Used by ``experiments/reproduce_paper.py`` (the table beside the toolkit's figures),
``experiments/calibrate.py`` (the objective) and the tests. The readings behind the numbers are
in ``docs/paper_readings.md`` §6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["DIAMETERS", "FIGURES", "Figure", "targets"]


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
