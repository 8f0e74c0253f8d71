"""Solve a few structures with the compiled kernels bounds-checked, then write fixed answers (used by a test).

Run as a script in a subprocess with ``NUMBA_BOUNDSCHECK=1``, ``GRASPOPT_NUMBA_SAFE=1`` and an
empty ``NUMBA_CACHE_DIR``: every array access of the compiled kernels is then checked, so a
work array that :func:`graspopt.ipm.layout.work_sizes` makes too short raises IndexError
instead of writing into its neighbour, and the kernels are compiled without the promises
:mod:`graspopt.ipm.numba_internals` makes (no noalias, NRT, wrappers or dispatch bypass). It
prints the switch's state and "ok", and saves :func:`answers` to ``--out PATH``; the test
compares those answers with the ones of the kernels as users run them (``--answers-only PATH``
computes only them). ``--short K`` makes work array ``K`` one row short (the proof that the
check can fail).
"""

import sys

import numpy as np


def answers(path: str) -> None:
    """Solve 12 problems one by one (one lane) and as one batch (64 lanes); save every x and z to ``path``."""
    import graspopt as go
    from tests.graspopt.helpers import random_feasible

    rng = np.random.default_rng(5)
    ps = [random_feasible(rng, 3, "soft_elliptic", go.Objective.min_squared()) for _ in range(12)]
    solver = go.make_solver(ps[0], "native", engine="numba")
    one = np.concatenate([solver.solve(p).x for p in ps])
    many = solver.solve_arrays(*solver.arrays(ps))
    np.save(path, np.concatenate([one, many.x.ravel(), many.z.ravel()]))


def main() -> None:
    if "--answers-only" in sys.argv:
        answers(sys.argv[sys.argv.index("--answers-only") + 1])
        return
    from graspopt.ipm import layout

    if "--short" in sys.argv:
        import numba

        k = int(sys.argv[sys.argv.index("--short") + 1])
        real = numba.njit(inline="always")(layout.work_sizes)

        count = len(layout.work_sizes(1, 1, 1, 1, 1, 1))
        items = ", ".join(f"r[{j}] - 1" if j == k else f"r[{j}]" for j in range(count))
        args = "n, m, n_ki, n_li, n_a, n_soc"
        src = f"def short({args}):\n    r = real({args})\n    return ({items})\n"
        scope = {"real": real}
        exec(src, scope)  # (written out: numba indexes a mixed tuple with constants only)
        layout.work_sizes = scope["short"]  # before the kernel module is imported (it compiles this function in)
    import graspopt as go
    from graspopt.ipm import jit, numba_internals, settings
    from tests.graspopt.helpers import random_feasible, random_infeasible

    print(numba_internals.SAFE, jit._NOALIAS == {}, "_nrt" in settings.INNER, "_nrt" in settings.BARE)
    rng = np.random.default_rng(0)
    objectives = (go.Objective.min_normal(), go.Objective.min_squared(), go.Objective.max_margin(normal_budget=10.0))
    for model in ("point", "soft_linear", "soft_elliptic"):
        for n in (2, 4):
            for obj in objectives:
                for make in (random_feasible, random_infeasible):  # (two structures: f_max is finite in one)
                    one = go.make_solver(make(rng, n, model, obj), "native", engine="numba")
                    for _ in range(9):
                        one.solve(make(rng, n, model, obj))  # the one-lane kernel in the solver's kept workspace
                    ps = [make(rng, n, model, obj) for _ in range(70)]  # more than 64: lanes are refilled
                    one.solve_arrays(*one.arrays(ps))  # the 64-lane kernel, each work array its own
    print("ok")
    if "--out" in sys.argv:
        answers(sys.argv[sys.argv.index("--out") + 1])


if __name__ == "__main__":
    main()
