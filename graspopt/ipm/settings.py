"""Settings vector, status codes and result layout of the interior-point method (no numba).

Shared by the compiled kernel (:mod:`.kernel`), the numpy engine (:mod:`.numpy_engine`) and
the native backend's adapter: the status names (Clarabel's, plus ``InvalidData`` for rows the
adapter refuses), the default settings in the kernel's settings-vector order and the index of
each slot.
"""

from __future__ import annotations

from typing import Any

from .numba_internals import SAFE

__all__ = [
    "ADINF", "ALMOST", "APINF", "ASOLVED", "BARE", "CHECK_FAILED", "DEFAULTS", "DINF", "FASTMATH", "HOT", "INLINE",
    "INNER", "INSUFF", "INVALID_DATA", "IR_MODES", "MAXIT", "NUMERR", "N_INFO", "N_SETTINGS", "PINF", "SETTING_KEYS",
    "SOLVED", "SOLVED_CODES", "STATUS_NAMES",
]  # fmt: skip

#: LLVM fast-math flags: fused multiply-add only. Reassociation would let a kernel compiled in
#: the process round differently from the same kernel loaded from numba's cache (a fresh entry
#: point calls its callees' code, a cached one their copies optimised again inside it), which
#: tests/reliability/test_no_numba_cache.py forbids; contraction is deterministic, and the lane
#: loops are element-wise, so nothing needs reassociating to vectorise. No "nnan"/"ninf": the
#: infinity and NaN checks keep their meaning.
FASTMATH = {"contract"}
#: numba options of the functions only compiled code calls: no CPython wrapper (nothing in Python
#: calls them, and building it slows every compile), no NRT reference counting (they allocate
#: nothing, and each call would incref and decref every array argument), not cached on their own
#: (the entry point's cached object code holds them). The entry points (``jit.entry``) keep their
#: wrappers, NRT and cache. These functions (and :data:`HOT`'s) are also compiled with
#: ``noalias`` arguments (:func:`~.numba_internals.noalias_pipeline`). With
#: ``GRASPOPT_NUMBA_SAFE=1`` (:data:`~.numba_internals.SAFE`) these options and :data:`BARE`'s
#: are numba's defaults, for bisecting a wrong answer (:data:`HOT`'s inlining stays: it makes no
#: promise, and where LLVM may fuse a multiply and an add depends on it, i.e. the rounding).
INNER: dict[str, Any] = {"cache": False} if SAFE else {"no_cpython_wrapper": True, "_nrt": False, "cache": False}
#: numba options of the inner functions of every iteration: as :data:`INNER`, and inlined by LLVM
#: into the kernel (``forceinline``: LLVM's alwaysinline; numba still types each one once), so
#: that no call passes every array as pointer, shape and strides on the stack and a lane's numbers
#: stay in registers across what were calls. The LDL' (:mod:`.ldl`: a few long loops, nothing
#: gained inlined, only a longer compile) and the rarely taken iterative refinement (kkt.refine,
#: kkt_mul) stay calls.
HOT: dict[str, Any] = dict(INNER, forceinline=True)
#: numba options of the one-lane entry point (:func:`~.kernel.solve_one`): no NRT reference
#: counting. It allocates nothing (its caller's workspace holds every work array), so each view
#: it cuts need not cost an atomic increment and decrement, nor each argument array a
#: memory-info record.
BARE: dict[str, Any] = {} if SAFE else {"_nrt": False}
#: numba options of the small helpers that return views (:func:`~.kernel.unpack`) and of the
#: one-lane iteration (``kernel._iterate`` in :func:`~.kernel.solve_one`): inlined by numba's own
#: IR inliner, i.e. typed inside each caller. A function without NRT may not return a view it
#: made (and the one-lane entry has no NRT); LLVM's inlining (:data:`HOT`) would also compile
#: the iteration once more on its own.
INLINE: dict[str, Any] = {"inline": "always"} if SAFE else {"inline": "always", "no_cpython_wrapper": True}

#: status codes (names in :data:`STATUS_NAMES`). SOLVED, PINF and DINF, the three lowest, are the
#: clean ends; every code above DINF is an answer that is not clean (the adapter retries it), and
#: the reduced-accuracy codes are their full-accuracy ones plus ALMOST
SOLVED, PINF, DINF, MAXIT, NUMERR, ASOLVED, APINF, ADINF, INSUFF = range(9)
ALMOST = ASOLVED - SOLVED
#: the codes of a solution candidate (accepted as optimal only after the residual check)
SOLVED_CODES = (SOLVED, ASOLVED)
#: settings-vector values of the ``iterative_refinement`` option (the kernel's ``S_IR_MODE``):
#: refine only retries, every solve, or solves whose factorisation needed dynamic regularisation
IR_MODES = {"retry": 0.0, "always": 1.0, "dynamic": 2.0}

#: settings vector layout (see :data:`DEFAULTS`)
(
    S_MAX_ITER,
    S_GAP_ABS,
    S_GAP_REL,
    S_FEAS,
    S_INF_ABS,
    S_INF_REL,
    S_KT,
    S_RGAP_ABS,
    S_RGAP_REL,
    S_RFEAS,
    S_RINF_ABS,
    S_RINF_REL,
    S_RKT,
    S_STATIC_REG,
    S_DYN_EPS,
    S_DYN_DELTA,
    S_IR_REL,
    S_IR_ABS,
    S_IR_MAX,
    S_STEP_FRAC,
    S_MIN_STEP,
    S_WARM_SHIFT,
    S_IR_MODE,
) = range(23)
N_SETTINGS = 23

# info columns
I_PCOST, I_DCOST, I_GAP, I_RPRIM, I_RDUAL = range(5)
N_INFO = 5

#: status code -> name (Clarabel's names)
STATUS_NAMES = (
    "Solved",
    "PrimalInfeasible",
    "DualInfeasible",
    "MaxIterations",
    "NumericalError",
    "AlmostSolved",
    "AlmostPrimalInfeasible",
    "AlmostDualInfeasible",
    "InsufficientProgress",
    "InvalidData",  # a row with NaN or Inf numbers: refused as the kernel loads it (the numpy engine: before)
    "CheckFailed",  # the kernel said solved, but the answer fails the adapter's independent residual check
)
#: status code of a row whose numbers are not all finite
INVALID_DATA = STATUS_NAMES.index("InvalidData")
#: status code of a "solved" answer whose recomputed residuals miss :data:`graspopt.scaling.OPTIMAL_TOL`
CHECK_FAILED = STATUS_NAMES.index("CheckFailed")

#: default settings, in the kernel's settings-vector order (Clarabel 0.11's defaults)
DEFAULTS: dict[str, Any] = {
    "max_iter": 200,
    "tol_gap_abs": 1e-8,
    "tol_gap_rel": 1e-8,
    "tol_feas": 1e-8,
    "tol_infeas_abs": 1e-8,
    "tol_infeas_rel": 1e-8,
    "tol_ktratio": 1e-6,
    "reduced_tol_gap_abs": 5e-5,
    "reduced_tol_gap_rel": 5e-5,
    "reduced_tol_feas": 1e-4,
    "reduced_tol_infeas_abs": 5e-12,
    "reduced_tol_infeas_rel": 5e-5,
    "reduced_tol_ktratio": 1e-4,
    "static_regularization_constant": 1e-7,
    "dynamic_regularization_eps": 1e-13,
    "dynamic_regularization_delta": 2e-7,
    "iterative_refinement_reltol": 1e-13,
    "iterative_refinement_abstol": 1e-12,
    "iterative_refinement_max_iter": 10,
    "max_step_fraction": 0.99,
    "min_terminate_step_length": 1e-4,
    "warm_start_shift": 1e-2,
    "iterative_refinement": "retry",
    "lanes": 64,
    "engine": "auto",
}

#: the kernel's settings vector, in order (engine and lanes are not part of it)
SETTING_KEYS = [k for k in DEFAULTS if k not in ("engine", "lanes")]
