"""Cost of one 1 ms plant step (RK4, full model with actuators and ground) and plant-only RTF.

Usage: python benchmarks/plant_step.py [--steps N] [--repeats R]
Prints the median (min-max) over R repeats, for steps taken inside the compiled loop and for
one call per step from Python (as a lockstep server does).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from sitl.plant import Plant


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    af = load_airframe()
    u = hover_input(af) * np.array([1, 1, 1.001, 0.999]) + np.array([0.01, -0.01, 0, 0])
    plant = Plant(af)
    plant.step(u, 10)  # compile / load the cache
    inner, outer = [], []
    for _ in range(args.repeats):
        plant = Plant(af)
        t0 = time.perf_counter()
        plant.step(u, args.steps)
        inner.append((time.perf_counter() - t0) / args.steps * 1e6)
        plant = Plant(af)
        t0 = time.perf_counter()
        for _ in range(args.steps):
            plant.step(u)
        outer.append((time.perf_counter() - t0) / args.steps * 1e6)
    for name, xs in (("in compiled loop", inner), ("one call per step", outer)):
        med = statistics.median(xs)
        print(f"plant step ({name}): {med:.2f} us/step (min {min(xs):.2f}, max {max(xs):.2f}, n={len(xs)})"
              f" -> plant-only RTF {1e3 / med:.0f}x at dt = {plant.dt * 1e3:g} ms")


if __name__ == "__main__":
    main()
