"""A fixed set of compiled computations, one SHA-256 per result (used by test_no_numba_cache.py).

:func:`rows` is called by ``no_cache_probe.py`` in three processes: one that compiles every kernel
into the cache (or loads it), one that certainly loads them from the cache, and one with no
writable cache at all, which compiles every kernel afresh in memory. The test compares them:
freshly compiled code gives the bits of code loaded from numba's cache. Run as a script, it prints
the rows.
"""

import hashlib
import sys

import numpy as np


def digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def rows() -> dict[str, str]:
    """Name -> digest of every computation (compiles what is not cached)."""
    import cpg
    import graspopt as go
    from sim2d import default_scenario, run_episode

    out = {}
    ep = run_episode(default_scenario(diameter=0.075, duration=8.0, warmup=2.0))
    out["kinematic"] = digest(ep.u, ep.y, ep.S, ep.omega, ep.angle, ep.q, ep.tips, ep.phase)
    net = cpg.mutual_inhibition()
    S = np.random.default_rng(0).uniform(0, 1, (300, 2))
    tr = cpg.simulate(cpg.NetworkBatch.repeat(net, 300), 3.0, 1e-3, S=S, record_every=0)
    out["cpg_batch"] = digest(tr.final.u, tr.final.v)
    ph = run_episode(default_scenario(diameter=0.05, plant="pymunk", load_torque=0.002, duration=3.0, warmup=1.0))
    out["pymunk"] = digest(ph.u, ph.S, ph.omega, ph.angle, ph.normal_force, ph.tangential_force)
    c = [
        go.Contact([0.025, 0, 0], [-1, 0, 0], mu=0.5, model="soft_elliptic", mu_t=0.002),
        go.Contact([-0.025, 0, 0], [1, 0, 0], mu=0.5, model="soft_elliptic", mu_t=0.002),
        go.Contact([0, 0.025, 0], [0, -1, 0], mu=0.5, model="soft_elliptic", mu_t=0.002),
    ]
    sol = go.solve(go.GraspProblem(c, f_ext=[0, 0, -1.0], m_ext=[0, 0, 0.002]), backend="native")
    out["native"] = digest(sol.forces, np.asarray(sol.torsions, float))
    # batches: the 64-lane kernel (and the one-lane kernel on a batch), the compiled derivatives
    rng = np.random.default_rng(1)
    B = 200
    a = np.arange(4) * np.pi / 2 + rng.uniform(-0.4, 0.4, (B, 4))
    pos = np.stack([0.03 * np.cos(a), 0.03 * np.sin(a), rng.uniform(-0.02, 0.02, (B, 4))], -1)
    nrm = -np.stack([np.cos(a), np.sin(a), rng.uniform(-0.2, 0.2, (B, 4))], -1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    gb = go.GraspBatch(
        pos, nrm, mu=rng.uniform(0.4, 1.0, (B, 4)), models="soft_elliptic", mu_t=rng.uniform(0.002, 0.006, (B, 4)),
        f_ext=rng.normal(0, 0.3, (B, 3)), r_ext=rng.normal(0, 0.01, (B, 3)), m_ext=rng.normal(0, 0.002, (B, 3)),
        f_min=0.05, objective=go.Objective.min_squared(),
    )  # fmt: skip
    res = gb.solve()
    out["native64"] = digest(res.forces, res.torsions)
    out["jacobian"] = digest(res.force_jacobian("positions").value, res.force_jacobian("normals").value)
    probs = [gb.problem(b) for b in range(40)]
    one_lane = go.make_solver(probs[0], "native", lanes=1)
    r1 = one_lane.solve_arrays(*one_lane.arrays(probs))
    out["native1"] = digest(r1.x, r1.z)
    return out


def main() -> None:
    for k, v in rows().items():
        print(k, v)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
