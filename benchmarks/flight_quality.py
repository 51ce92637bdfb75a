"""Flight quality on the EKF against issue 15's targets (docs/control.md, "Designed for the estimate").

Usage: python benchmarks/flight_quality.py [--controller default|paper] [--seeds 0-7] [--jobs 2]

Flies, in process: the square and the helix on the EKF (`paper` sensors) for every seed, a
hover pushed by 0.3 N for 5 s on the EKF for every seed (with its unpushed twin:
push_peak_dev_m), the helix and the square on the true state, and the square with the
`px4-gazebo` sensors (seed 0: its largest distance from the square's corridor). Prints each
figure (mean over the seeds, and the worst seed) beside its target.
"""
from __future__ import annotations

import argparse
import statistics
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from autopilot.flight.control.design import CONTROLLER_PRESETS, preset
from coax_model.airframe import load_airframe
from coax_sim.metrics import corridor_distance
from coax_sim.runner import fly, fly_pushed
from coax_sim.scenarios import ScenarioParams

PUSH_N, PUSH_S = 0.3, 5.0
# (what, metric, target: at most), judged on the mean over the seeds
TARGETS = (
    ("square ekf", "rms_att_err_deg", 0.8), ("square ekf", "rms_tilt_jitter_deg", None),
    ("square ekf", "rms_pos_err_m", 0.095), ("square ekf", "max_pos_err_m", 0.2),
    ("helix ekf", "rms_pos_err_m", 0.10), ("helix ekf", "rms_att_err_deg", 0.9),
    ("helix ekf", "rms_tilt_jitter_deg", None), ("hover ekf push", "push_peak_dev_m", 0.09),
    ("helix truth", "rms_pos_err_m", 0.5e-3), ("square truth", "rms_pos_err_m", 10e-3),
    ("square px4-gazebo", "corridor_max_m", 1.5),
)


def _flight(job: tuple[str, str, int]) -> tuple[str, dict]:
    """One flight of the study: (what, its metrics)."""
    what, controller, seed = job
    af, ctl = load_airframe(), preset(controller)
    scenario, estimator = what.split()[:2]
    if what == "hover ekf push":
        pushed, _ = fly_pushed("hover", PUSH_N, PUSH_S, plant_airframe=af, controller=ctl, estimator="ekf", seed=seed)
        return what, pushed.metrics
    sensors = "px4-gazebo" if estimator == "px4-gazebo" else "paper"
    r = fly(scenario, plant_airframe=af, controller=ctl, estimator="truth" if estimator == "truth" else "ekf",
            sensor_preset=sensors, seed=seed)
    m = dict(r.metrics)
    if sensors == "px4-gazebo":
        d = r.data
        k = (d.t >= d.tracking[0]) & (d.t <= d.tracking[1])
        start = d.reference[k][0, :3]
        corners = start[:2] + ScenarioParams().side * np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
        m["corridor_max_m"] = float(corridor_distance(d.truth[k, :3], corners, float(start[2])).max())
    return what, m


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", choices=tuple(CONTROLLER_PRESETS), default="default")
    ap.add_argument("--seeds", default="0-7", help="first-last (default 0-7)")
    ap.add_argument("--jobs", type=int, default=2, help="flights at once (processes)")
    args = ap.parse_args()
    seeds = _seeds(args.seeds)
    jobs = [(what, args.controller, s) for what in ("square ekf", "helix ekf", "hover ekf push") for s in seeds]
    jobs += [("helix truth", args.controller, 0), ("square truth", args.controller, 0),
             ("square px4-gazebo", args.controller, 0)]
    results: dict[str, list[dict]] = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for what, m in pool.map(_flight, jobs):
            results.setdefault(what, []).append(m)
    print(f"controller {args.controller!r}, seeds {seeds[0]}-{seeds[-1]} (EKF rows: mean, worst seed)")
    print(f"{'flight':20s} {'metric':22s} {'mean':>10s} {'worst':>10s} {'target':>10s}")
    for what, key, target in TARGETS:
        values = [m[key] for m in results[what]]
        mean, worst = statistics.fmean(values), max(values)
        verdict = "" if target is None else ("  ok" if mean <= target else "  MISSED")
        print(f"{what:20s} {key:22s} {mean:10.4g} {worst:10.4g} {'' if target is None else f'{target:10.4g}'}"
              f"{verdict}")
    landed = sum(m["landed_and_disarmed"] for ms in results.values() for m in ms)
    print(f"landed and disarmed: {landed} of {sum(len(ms) for ms in results.values())} flights")


if __name__ == "__main__":
    main()
