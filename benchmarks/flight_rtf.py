"""Real-time factor of in-process flights (plant + flight stack in one loop, true state).

Usage: python benchmarks/flight_rtf.py [--scenario helix] [--repeats 5]
Prints the median (min-max) RTF over the repeats, after one warm-up flight (JIT caches).
"""
from __future__ import annotations

import argparse
import statistics

from coax_model.airframe import load_airframe
from coax_sim.runner import fly
from coax_sim.scenarios import SCENARIOS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", choices=SCENARIOS, default="helix")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    af = load_airframe()
    fly(args.scenario, plant_airframe=af, max_time_s=2.0)  # warm-up
    runs = [fly(args.scenario, plant_airframe=af).metrics for _ in range(args.repeats)]
    rtf = [m["rtf"] for m in runs]
    print(f"{args.scenario} in-process, true state: sim {runs[0]['sim_time_s']:.1f} s, "
          f"RTF median {statistics.median(rtf):.0f}x (min {min(rtf):.0f}, max {max(rtf):.0f}, n={len(rtf)}); "
          f"wall {statistics.median(m['wall_time_s'] for m in runs):.2f} s")


if __name__ == "__main__":
    main()
