"""``coax-sitl``: the simulator process (physics, sensors, PX4 simulator link)."""
from __future__ import annotations

import argparse
import sys

from coax_model.airframe import load_airframe
from coax_model.command import run_command

from .open_loop import OUTPUT_COLUMNS, open_loop
from .plant import PlantOptions


def _open_loop(args: argparse.Namespace) -> int:
    airframe = load_airframe(args.airframe)
    options = PlantOptions(ideal_actuators=args.ideal_actuators, ground=not args.no_ground, dt=args.dt)
    plant, final = open_loop(args.inputs, airframe, options, args.x0, args.out)
    if args.out:
        print(f"wrote {args.out}")
    else:
        values = [plant.t, *final[:16], *plant.applied_inputs(), plant.energy()]
        for name, v in zip(OUTPUT_COLUMNS, values):
            print(f"{name:>12} = {v:.15g}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="coax-sitl", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    ol = sub.add_parser("open-loop", help="integrate the plant under an input table (CSV)",
                        description="Run the plant open loop. IN.csv columns t,tau_p,tau_r,w1,w2 "
                                    "(zero-order hold; the last row's t is the end time).")
    ol.add_argument("--inputs", required=True, metavar="IN.csv")
    ol.add_argument("--out", metavar="OUT.csv", help="one row per step; without it only the final state is printed")
    ol.add_argument("--airframe", metavar="F", help="airframe TOML (default: the paper's)")
    ol.add_argument("--x0", metavar="NAME=V,...", help='initial state overrides, e.g. "z=10,phi=0.1"')
    ol.add_argument("--ideal-actuators", action="store_true", help="no rotor lag, no saturation")
    ol.add_argument("--no-ground", action="store_true", help="no ground contact")
    ol.add_argument("--dt", type=float, help="integration step, s (default: the airframe's physics rate)")
    ol.set_defaults(func=_open_loop)
    return ap


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
