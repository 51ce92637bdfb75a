"""Real-time factor of split flights (coax-sitl + coax-autopilot over the PX4 simulator
protocol, lockstep, EKF in the loop) and its steadiness over a long flight.

Usage: python benchmarks/lockstep.py [--repeats 5] [--long-s 600] [--cpu N]
Prints the median (min-max) RTF of the helix over the repeats, then the RTF of the first and
the last minute of a long hover (sim time), from the autopilot's per-step wall clock.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

import numpy as np

from coax_sim.scenarios import ScenarioParams
from coax_sim.split import fly_split


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--long-s", type=float, default=600.0, help="sim seconds of the long hover (0: skip)")
    ap.add_argument("--cpu", type=int, default=None, help="pin both processes to this CPU")
    ap.add_argument("--instance", type=int, default=20)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rtf = []
        for i in range(args.repeats):
            r = fly_split("helix", out_dir=Path(tmp) / f"helix{i}", seed=i, instance=args.instance, cpu=args.cpu)
            rtf.append(r.metrics["rtf"])
        print(f"split helix, EKF in the loop ({r.metrics['sim_time_s']:.0f} s sim, incl. process start-up): "
              f"RTF median {statistics.median(rtf):.1f}x (min {min(rtf):.1f}, max {max(rtf):.1f}, n={len(rtf)})")
        if args.long_s > 0:
            out = Path(tmp) / "long"
            fly_split("hover", out_dir=out, params=ScenarioParams(hover_time=args.long_s), instance=args.instance,
                      cpu=args.cpu, timeout_s=args.long_s * 5)
            with np.load(out / "autopilot.npz") as f:
                t, wall = f["t"], f["wall"]
            first = (t >= 10) & (t < 70)
            last = (t >= t[-1] - 70) & (t < t[-1] - 10)
            r_first = 60.0 / (wall[first][-1] - wall[first][0])
            r_last = 60.0 / (wall[last][-1] - wall[last][0])
            print(f"long hover ({t[-1]:.0f} s sim): RTF first minute {r_first:.1f}x, last minute {r_last:.1f}x "
                  f"({100 * (r_last / r_first - 1):+.1f} %)")


if __name__ == "__main__":
    main()
