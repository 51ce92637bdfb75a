"""Cost of the EKF's steps: us per IMU predict and per GPS, baro and mag update.

Usage: python benchmarks/ekf_step.py [--steps N] [--repeats R]
A vehicle at rest feeds 250 Hz IMU, 50 Hz baro, 125 Hz mag and 10 Hz GPS. All three aiding sensors
get the same 120 ms delay, so each is fused inside its own call (at the fusion horizon) and
predict(imu) is timed without fusions. Each call includes the output re-integration it triggers.
Prints the median (min-max) over R repeats of each repeat's mean per call.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from autopilot.flight.estimator import Ekf, EkfConfig
from coax_model.frames import Home, ned_to_geodetic
from coax_model.samples import BaroSample, GpsSample, ImuSample, MagSample

DT = 0.004
FIELD_FRD = np.array([0.21, 0.01, 0.43])  # gauss, level and heading north


def samples(n: int, rng: np.random.Generator, home: Home) -> list[list]:
    """Per 4 ms step: IMU, then baro (every 5th), mag (every 2nd), GPS (every 25th)."""
    lat, lon, alt = ned_to_geodetic(np.zeros(3), home)
    steps = []
    for k in range(1, n + 1):
        t = k * DT
        step = [ImuSample(t, np.array([0.0, 0.0, -9.80665]) + 0.1 * rng.standard_normal(3),
                          0.014 * rng.standard_normal(3))]
        if k % 5 == 0:
            step.append(BaroSample(t, 95461.0, 12.0, home.alt_m + 0.09 * rng.standard_normal()))
        if k % 2 == 0:
            step.append(MagSample(t, FIELD_FRD + 4e-3 * rng.standard_normal(3)))
        if k % 25 == 0:
            step.append(GpsSample(t, lat, lon, alt, 0.1 * rng.standard_normal(3), 3, 0.3, 0.5, 10))
        steps.append(step)
    return steps


def run(steps: list[list], warmup: int, config: EkfConfig, home: Home) -> dict[str, float]:
    """Mean us per call of each kind after `warmup` steps."""
    ekf = Ekf(config, home)
    calls = {ImuSample: ekf.predict, GpsSample: ekf.fuse_gps, BaroSample: ekf.fuse_baro, MagSample: ekf.fuse_mag}
    cost: dict[type, list[float]] = {kind: [] for kind in calls}
    for k, step in enumerate(steps):
        for sample in step:
            call = calls[type(sample)]
            t0 = time.perf_counter()
            call(sample)
            if k >= warmup:
                cost[type(sample)].append(time.perf_counter() - t0)
    if not ekf.aligned:
        raise RuntimeError("the filter did not align")
    return {kind.__name__: float(np.mean(xs)) * 1e6 for kind, xs in cost.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    home = Home()
    config = EkfConfig(mag_declination_rad=np.arctan2(0.01, 0.21), baro_delay_s=0.12, mag_delay_s=0.12)
    warmup = int(2 * config.align_time_s / DT)
    steps = samples(args.steps + warmup, np.random.default_rng(0), home)
    run(steps[: warmup + 100], warmup, config, home)  # compile / load the numba cache
    results = [run(steps, warmup, config, home) for _ in range(args.repeats)]
    names = {"ImuSample": "predict", "GpsSample": "GPS update", "BaroSample": "baro update", "MagSample": "mag update"}
    for kind, label in names.items():
        xs = [r[kind] for r in results]
        print(f"{label:12s}: {statistics.median(xs):7.1f} us (min {min(xs):.1f}, max {max(xs):.1f}, n={len(xs)})")


if __name__ == "__main__":
    main()
