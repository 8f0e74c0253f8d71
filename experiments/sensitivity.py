"""How the reproduced timing depends on the hand's unreported dimensions (the shipped scenario).

Each hand dimension (base radius, base height, l1, l2, l3) of the calibrated default scenario is
moved on its own from -10 % to +10 % (9 steps); for every step the eight figures of the
reproduction (cycle, contact and non-contact period, rotation per cycle, 50 and 75 mm) are
measured with the kinematic plant as in ``reproduce_paper.py`` and set against the paper's.
Writes ``geometry_sensitivity.png`` (worst error and each figure against the change) and
``geometry_sensitivity.md`` (the table) to ``--out``; a geometry that cannot grasp one of the
cylinders is left blank.

Usage: ``python experiments/sensitivity.py [--out experiments/results] [--steps 9]``
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from graspopt.cli import OneLineParser, guarded
from sim2d import MissingExtraError, SimError, check_output_dir, default_scenario, run_episode
from sim2d.paper import DIAMETERS, FIGURES

ROOT = Path(__file__).resolve().parent
GEOMETRY = ("base_radius", "base_height", "l1", "l2", "l3")


def figures_for(hand: object, base: object) -> np.ndarray:
    """Return the eight figures (2 diameters x 4) for ``hand``; NaN where the hand cannot grasp."""
    out = np.full((2, 4), np.nan)
    for i, D in enumerate(DIAMETERS):
        try:
            sc = base.with_(diameter=D, hand=hand)  # type: ignore[attr-defined]
        except SimError:
            continue
        m = run_episode(sc).metrics()
        out[i] = [getattr(m, f.metric) for f in FIGURES]
    return out


def main(argv: list[str] | None = None) -> int:
    return guarded(_main, argv, "sensitivity.py")


def _main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results"))
    ap.add_argument("--steps", type=int, default=9, help="steps from -10 %% to +10 %% (odd, >= 3)")
    args = ap.parse_args(argv)
    try:
        out = check_output_dir("--out", args.out)
        if args.steps < 3 or args.steps % 2 == 0 or args.steps > 101:
            raise ValueError(f"--steps {args.steps}: must be odd, in [3, 101]")
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:
            raise MissingExtraError("matplotlib", "plot", "the sensitivity figure")
    except (SimError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    base = default_scenario(warmup=20.0, duration=30.0)
    target = np.array([[f.at_50mm for f in FIGURES], [f.at_75mm for f in FIGURES]])
    changes = np.linspace(-0.10, 0.10, args.steps)
    figs = np.full((len(GEOMETRY), args.steps, 2, 4), np.nan)
    with tqdm(total=len(GEOMETRY) * args.steps, desc="geometry", file=sys.stderr) as bar:
        for a, name in enumerate(GEOMETRY):
            for k, c in enumerate(changes):
                hand = replace(base.hand, **{name: getattr(base.hand, name) * (1.0 + c)})
                figs[a, k] = figures_for(hand, base)
                bar.update()
    err = np.abs(figs - target) / target
    worst = np.where(np.isnan(err).any(axis=(2, 3)), np.nan, np.nanmax(err, axis=(2, 3)))
    lines = [
        "Worst error of the eight figures with one hand dimension changed (shipped scenario):",
        "",
        "| dimension | " + " | ".join(f"{100 * c:+.1f} %" for c in changes) + " |",
        "|---|" + "---:|" * len(changes),
    ]
    for a, name in enumerate(GEOMETRY):
        cells = ["–" if np.isnan(w) else f"{100 * w:.1f} %" for w in worst[a]]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    report = "\n".join(lines) + "\n"
    print(report)
    (out / "geometry_sensitivity.md").write_text(report)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 3, figsize=(12, 10), sharex=True)
    x = 100 * changes
    ax = axes[0, 0]
    for a, name in enumerate(GEOMETRY):
        ax.plot(x, 100 * worst[a], marker="o", ms=3, label=name)
    ax.axhline(10, color="k", lw=0.6, ls=":")
    ax.set_title("worst error of the 8 figures [%]")
    ax.legend(fontsize=8)
    for i in range(2):
        for j, f in enumerate(FIGURES):
            ax = axes.flat[1 + 4 * i + j]
            for a, name in enumerate(GEOMETRY):
                ax.plot(x, figs[a, :, i, j], marker="o", ms=3, label=name)
            ax.axhline(target[i, j], color="k", lw=0.8, ls="--")
            ax.set_title(f"{f.metric} ({1e3 * DIAMETERS[i]:.0f} mm)", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("change of the dimension [%]")
    fig.suptitle("Sensitivity of the reproduced figures to the unreported hand dimensions (dashed: paper)")
    fig.tight_layout()
    fig.savefig(out / "geometry_sensitivity.png", dpi=110)
    print(f"wrote {out / 'geometry_sensitivity.png'}, {out / 'geometry_sensitivity.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
