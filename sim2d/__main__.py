"""Command line: ``python -m sim2d run --diameter-mm 75 [--plant kinematic|pymunk] [--gif out.gif]``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .episode import run_episode
from .errors import SimError
from .scenario import Scenario, default_scenario


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m sim2d", description="CPG disk-rotation sandbox")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="simulate one episode and print its figures")
    r.add_argument("--scenario", help="TOML scenario (default: the calibrated default)")
    r.add_argument("--diameter-mm", type=float, default=None)
    r.add_argument("--plant", choices=("kinematic", "pymunk"), default=None)
    r.add_argument("--duration", type=float, default=None, help="recorded seconds")
    r.add_argument("--k-s", type=float, default=None)
    r.add_argument("--k-w", type=float, default=None)
    r.add_argument("--gif", default=None, help="write an animated GIF")
    r.add_argument("--fig9", default=None, help="write the Fig 9 panels (PNG)")
    args = ap.parse_args(argv)
    try:
        sc = Scenario.from_toml(args.scenario) if args.scenario else default_scenario()
        changes = {
            "diameter_mm": args.diameter_mm,
            "plant": args.plant,
            "duration": args.duration,
            "k_s": args.k_s,
            "k_w": args.k_w,
        }
        sc = sc.with_(**{k: v for k, v in changes.items() if v is not None})
        ep = run_episode(sc)
    except (SimError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    m = ep.metrics()
    print(f"{1e3 * sc.diameter:.0f} mm, {sc.plant} plant, {sc.duration:g} s recorded after {sc.warmup:g} s warm-up")
    for k, v in m.as_dict().items():
        print(f"  {k:20s} {v:.4g}" if isinstance(v, float) else f"  {k:20s} {v}")
    split = ", ".join(f"{k} {v:.3f}" for k, v in ep.wall_time.items())
    counts = "".join(f", {k} {v}" for k, v in ep.counts.items())
    print(f"  wall time            {ep.loop_time():.3f} s ({split}{counts})")
    if args.fig9:
        from .render import plot_fig9

        plot_fig9([ep], args.fig9)
        print(f"wrote {args.fig9}")
    if args.gif:
        from .render import save_gif

        save_gif(ep, args.gif)
        print(f"wrote {args.gif}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
