"""``coax-autopilot``: the flight-stack process (EKF, LQR, commander, navigator)."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from coax_model.airframe import load_airframe
from coax_model.command import run_command

from .control.design import ControllerConfig, closed_loop_eigenvalues, design


def _gains(args: argparse.Namespace) -> int:
    af = load_airframe(args.airframe)
    cfg = ControllerConfig(rate_hz=args.rate, delay_samples=args.delay_samples,
                           integral=not args.no_integral, rotor_lag=not args.no_rotor_lag)
    d = design(af, cfg)
    eig = closed_loop_eigenvalues(d, args.delay_samples)
    worst = eig[np.argmax(np.abs(eig))]
    print(f"airframe {af.name} ({af.source}); controller {args.rate:g} Hz, design delay {args.delay_samples}")
    print(f"design state: 16 rigid-body + {d.n_plant - 16} rotor-speed + {d.n_int} integral"
          f" + {4 * d.delay_samples} delayed-command = {d.K.shape[1]}")
    print(f"largest closed-loop eigenvalue |z| = {abs(worst):.6f} "
          f"({abs(np.angle(worst)) * args.rate / (2 * np.pi):.2f} Hz) -> {'stable' if abs(worst) < 1 else 'UNSTABLE'}")
    with np.printoptions(precision=4, suppress=True, linewidth=200):
        print("K (rows tau_p, tau_r, w1, w2) =")
        print(d.K)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="coax-autopilot", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("gains", help="design the LQR for an airframe and print the gain and stability")
    g.add_argument("--airframe", metavar="F", help="airframe TOML (default: the paper's)")
    g.add_argument("--rate", type=float, default=250.0, help="controller rate, Hz")
    g.add_argument("--delay-samples", type=int, choices=(0, 1), default=0)
    g.add_argument("--no-integral", action="store_true")
    g.add_argument("--no-rotor-lag", action="store_true")
    g.set_defaults(func=_gains)
    return ap


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
