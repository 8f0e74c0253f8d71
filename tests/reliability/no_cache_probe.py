"""Use every numba-compiled path once and print one line per result (used by test_no_numba_cache.py).

Run as a script in a subprocess: where numba cannot cache anything, and with the cache, and
the lines compared. Each line: ``name backend status digest`` (SHA-256 of the numbers); the
lines ``bits.NAME - - digest`` are :func:`bits_probe.rows` (every kernel, bit for bit).
"""

import sys
from pathlib import Path

import bits_probe  # (this script's folder is on sys.path)
import numpy as np
from bits_probe import digest


def main() -> None:
    import cpg
    import graspopt as go
    import sim2d

    c = [
        go.Contact([0.025, 0, 0], [-1, 0, 0], mu=0.5, model="soft_elliptic", mu_t=0.002),
        go.Contact([-0.025, 0, 0], [1, 0, 0], mu=0.5, model="soft_elliptic", mu_t=0.002),
        go.Contact([0, 0.025, 0], [0, -1, 0], mu=0.5, model="soft_elliptic", mu_t=0.002),
    ]
    p = go.GraspProblem(c, f_ext=[0, 0, -1.0], m_ext=[0, 0, 0.002])
    out = []
    sol = go.solve(p)  # auto: Clarabel unless the one-lane kernel is cached
    many = list(go.solve_many([p] * 10))  # auto: a batch of 10 goes to the native kernel (64 lanes)
    out.append(("many", many[0].backend, many[0].status.name, digest(*(s.forces for s in many))))
    nat = go.solve(p, backend="native")  # the one-lane kernel and the compiled gather
    out.append(("native", nat.backend, nat.status.name, digest(nat.forces, np.asarray(nat.torsions, float))))
    gap = float(np.max(np.abs(sol.forces - nat.forces)))  # either backend: the same optimum
    out.append(("auto", sol.backend, sol.status.name, "ok" if gap < 1e-5 else f"off-by-{gap:.1e}"))
    net = cpg.mutual_inhibition()
    tr = cpg.simulate(cpg.NetworkBatch.repeat(net, 4), 1.0, 1e-3, S=np.full((4, 2), 0.3), record_every=0)
    out.append(("cpg", "numba", "-", digest(tr.final.u, tr.final.v)))
    ep = sim2d.run_episode(sim2d.default_scenario(diameter=0.075, duration=2.0, warmup=0.5))
    out.append(("episode", "kinematic", "-", digest(ep.u, ep.omega, ep.angle, ep.q, ep.tips)))
    out.extend((f"bits.{k}", "-", "-", v) for k, v in bits_probe.rows().items())
    for row in out:
        print(*row)
    print("from", Path(go.__file__).parent)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
