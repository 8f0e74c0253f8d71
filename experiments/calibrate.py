"""Calibrate, once, the parameters the paper leaves unreported; write the default scenario.

Parameters: the feedback gain ``k_s`` [1/rad], the Eq 12 gain ``k_w`` [rad/s per unit of y],
the back-motion speed [rad/s], the approach stand-off [m] and the unreported hand dimensions the
joint geometry hinges on: base radius, base height, proximal and distal link lengths [m] (``l1``
and the joint limits stay those of ``graspopt.hand.DEFAULT_GEOMETRY``). One parameter set serves
both diameters. Each evaluation runs two 60 s episodes through the compiled closed loop (about
15 ms), so the whole calibration takes about half a minute.

Objective: the largest relative error of the eight figures of docs/paper_readings.md §6 (cycle, contact period,
non-contact period and rotation per cycle, for 50 mm and 75 mm together), measured on steady
cycles (``warmup`` seconds simulated and dropped first), plus 0.1 x the mean error (ties) and
a penalty for violating the paper's qualitative claims: one unit per claim that fails as
``reproduce_paper.qualitative`` checks it on the two episodes, plus graded terms for joint 1 of
every finger staying 0.02 rad inside its limit at 50 mm and reaching it at 75 mm, and for a
joint other than joint 1 limiting the finger at the initial grasp. Differential evolution (seeded, 2 workers) then a
Nelder-Mead polish.

Robustness: each calibrated parameter is moved by -10 % and +10 % on its own and the worst
error over the eight figures is reported (goal: still within 15 %).

Usage: ``python experiments/calibrate.py [--quick] [--out sim2d/data/default_scenario.toml]``
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution, minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))  # reproduce_paper's claim checks

from graspopt.cli import OneLineParser, guarded
from graspopt.hand import DEFAULT_GEOMETRY, contact_targets, ik_closed_form
from sim2d import Scenario, SimError, check_output_file, run_episode
from sim2d.paper import targets

ROOT = Path(__file__).resolve().parent.parent
TARGETS = targets()  # docs/paper_readings.md §6: cycle, contact, non-contact [s], rotation per cycle [rad]
NAMES = ("cycle", "contact period", "non-contact period", "rotation per cycle")
PARAMS = ("k_s", "k_w", "back_speed", "approach_distance", "base_radius", "base_height", "l2", "l3")
BOUNDS = [
    (2.0, 60.0),
    (0.02, 0.12),
    (0.2, 2.0),
    (0.002, 0.010),
    (0.060, 0.095),
    (0.040, 0.100),
    (0.030, 0.070),
    (0.030, 0.070),
]
#: penalty weight of the paper's qualitative claims (see :func:`claims`)
CLAIM_WEIGHT = 0.5
WARMUP, DURATION = 20.0, 40.0


def hand_of(x: np.ndarray) -> Any:
    return replace(DEFAULT_GEOMETRY, base_radius=float(x[4]), base_height=float(x[5]), l2=float(x[6]), l3=float(x[7]))


def scenario(x: np.ndarray, diameter: float, **kw: float) -> Scenario:
    ks, kw_, bs, ad = (float(v) for v in x[:4])
    hand = hand_of(x)
    return Scenario(
        diameter=diameter,
        k_s=ks,
        k_w=kw_,
        back_speed=bs,
        approach_distance=ad,
        hand=hand,
        warmup=kw.get("warmup", WARMUP),
        duration=kw.get("duration", DURATION),
    )


_CLAIMS: dict[tuple[float, ...], float] = {}


def figures(x: np.ndarray) -> dict[float, tuple[float, float, float, float]] | None:
    """Return the eight figures, or None when the geometry cannot hold both cylinders.

    Also records the qualitative-claim penalty of ``x`` (:func:`claims`).
    """
    hand = hand_of(x)
    try:  # a Scenario refuses a cylinder its hand cannot grasp
        scenarios = {D: scenario(x, D) for D in TARGETS}
    except SimError:
        return None
    out = {}
    peaks = {}
    eps = {}
    for D in TARGETS:
        ep = eps[D] = run_episode(scenarios[D])
        m = ep.metrics()
        out[D] = (m.cycle, m.contact_period, m.non_contact_period, m.rotation_per_cycle)
        peaks[D] = float(ep.q[:, :, 0].max())  # every finger
    # the paper's claims: joint 1 reaches its limit at 75 mm, not at 50 mm (c in Fig 9), and
    # the feedback first rises in the rotation (D, F): at the initial grasp another joint than
    # joint 1 has the smallest margin
    lim = hand.upper[0]
    pen = max(0.0, lim - 1e-6 - peaks[0.075]) / lim + max(0.0, peaks[0.050] - (lim - 0.02)) / lim
    for D in TARGETS:
        q = ik_closed_form(hand, contact_targets(hand, D, 0.0)).q[0]
        m0 = np.minimum(q - np.array(hand.lower), np.array(hand.upper) - q)
        pen += max(0.0, m0[1:].min() - (m0[0] - 0.03)) / m0[0]
    # and the claims as the reproduction checks them on the episodes (one unit per failed claim)
    from reproduce_paper import qualitative

    pen += sum(0.0 if ok else 1.0 for _, ok, _ in qualitative(eps[0.050], eps[0.075]))
    _CLAIMS[tuple(np.round(x, 12))] = pen
    return out


def claims(x: np.ndarray) -> float:
    """Penalty (0 when satisfied) of the qualitative claims for ``x``; computed by :func:`figures`."""
    return _CLAIMS.get(tuple(np.round(x, 12)), 1.0)


def errors(fig: dict[float, tuple[float, ...]] | None) -> np.ndarray:
    if fig is None:
        return np.full(8, 10.0)
    e = [abs(fig[D][i] - TARGETS[D][i]) / TARGETS[D][i] for D in TARGETS for i in range(4)]
    e = np.nan_to_num(np.array(e), nan=10.0)
    return e


def objective(x: np.ndarray) -> float:
    e = errors(figures(x))
    return float(e.max() + 0.1 * e.mean() + CLAIM_WEIGHT * claims(x))


def main(argv: list[str] | None = None) -> int:
    return guarded(_main, argv, "calibrate.py")


def _main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small search budget")
    ap.add_argument("--out", default=str(ROOT / "sim2d" / "data" / "default_scenario.toml"))
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)
    try:
        check_output_file("--out", args.out, (".toml",))
        if args.seed < 0:
            raise ValueError(f"--seed {args.seed}: must be an integer >= 0")
    except (SimError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    t0 = time.time()
    res = differential_evolution(
        objective,
        BOUNDS,
        seed=args.seed,
        popsize=6 if args.quick else 20,
        maxiter=4 if args.quick else 14,
        tol=1e-3,
        polish=False,
        workers=2,
        updating="deferred",
        init="sobol",
    )
    print(
        f"differential evolution: objective {res.fun:.4f} after {res.nfev} evaluations ({time.time() - t0:.0f} s)",
        file=sys.stderr,
    )
    scale = np.array([b[1] - b[0] for b in BOUNDS])
    lo = np.array([b[0] for b in BOUNDS])
    nm = minimize(
        lambda z: objective(lo + z * scale),
        (res.x - lo) / scale,
        method="Nelder-Mead",
        options={"maxfev": 20 if args.quick else 400, "xatol": 1e-3, "fatol": 1e-4},
    )
    x = lo + nm.x * scale if nm.fun < res.fun else res.x
    best = min(nm.fun, res.fun)
    fig = figures(x)
    e = errors(fig)
    print(
        f"calibrated ({time.time() - t0:.0f} s): objective {best:.4f}, worst error {100 * e.max():.1f} %, "
        f"claim penalty {claims(x):.3f}"
    )
    for name, v in zip(PARAMS, x):
        print(f"  {name:18s} = {v:.6g}")
    print("\n| figure | paper 50 mm | model 50 mm | error | paper 75 mm | model 75 mm | error |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    assert fig is not None
    for i, n in enumerate(NAMES):
        a, b = TARGETS[0.050][i], TARGETS[0.075][i]
        fa, fb = fig[0.050][i], fig[0.075][i]
        print(
            f"| {n} | {a:.3f} | {fa:.3f} | {100 * (fa - a) / a:+.1f} % | {b:.3f} | {fb:.3f} | {100 * (fb - b) / b:+.1f} % |"
        )
    print("\nrobustness: worst error with one parameter moved by -10 % / +10 %")
    robust = {}
    for j, name in enumerate(PARAMS):
        worst = []
        for f in (0.9, 1.1):
            y = x.copy()
            y[j] *= f
            worst.append(float(errors(figures(y)).max()))
        robust[name] = worst
        cells = ["geometry cannot hold both cylinders" if w >= 10.0 else f"{100 * w:.1f} %" for w in worst]
        print(f"  {name:18s}: {cells[0]} / {cells[1]}")
    sc = scenario(x, 0.050, warmup=WARMUP, duration=30.0)
    import tomli_w

    data = sc.to_dict()
    data["calibration"] = {
        "objective": "max relative error of the 8 docs/paper_readings.md §6 figures + 0.1 * mean, both diameters",
        "value": best,
        "worst_error": float(e.max()),
        "parameters": list(PARAMS),
        "robust_minus10": [robust[p][0] for p in PARAMS],
        "robust_plus10": [robust[p][1] for p in PARAMS],
        "warmup_s": WARMUP,
        "measured_s": DURATION,
    }
    Path(args.out).write_text(
        "# Written by experiments/calibrate.py: the calibrated default scenario.\n" + tomli_w.dumps(data)
    )
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
