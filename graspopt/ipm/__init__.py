"""The interior-point method behind the native backend (Clarabel's homogeneous embedding).

Modules, in the order a solve uses them:

* :mod:`.symbolic` -- once per problem structure: elimination order, the sparse LDL' pattern
  and where every number of the KKT matrix goes (pure Python / numpy);
* :mod:`.settings` -- the settings vector, status codes and result layout shared by both
  engines and the adapter (no numba);
* :mod:`.kernel` -- the compiled (numba) batch solver, problems in SIMD lanes, built on
  :mod:`.ldl` (fixed-pattern LDL'), :mod:`.cones` (Nesterov-Todd scaling and the cone
  algebra) :mod:`.kkt` (KKT assembly, multiply and refinement) and :mod:`.lanes` (residuals,
  termination and refilling of the SIMD lanes), with the argument groups of :mod:`.layout`;
* :mod:`.gather` -- the compiled end of the one-problem gather (native, one problem at a time);
* :mod:`.numpy_engine` -- the same iteration vectorised in numpy, for machines without numba.

:mod:`graspopt.backends.native` is the adapter that turns grasp problems into these arrays
and the answers back into :class:`~graspopt.Solution` objects. Nothing here imports numba
except :mod:`.kernel`, the modules it is built on and :mod:`.gather`.
"""

from .settings import DEFAULTS, INVALID_DATA, SETTING_KEYS, STATUS_NAMES
from .symbolic import KKTPattern, kkt_pattern

__all__ = ["DEFAULTS", "INVALID_DATA", "KKTPattern", "SETTING_KEYS", "STATUS_NAMES", "kkt_pattern"]
