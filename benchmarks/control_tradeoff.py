"""The trade-off between attitude jitter and path error on the EKF, from the linear loop model.

Usage: python benchmarks/control_tradeoff.py [--seeds 0-7] [--out docs/figures/control_tradeoff.png]

Flies the square on the EKF (`paper` sensors, the paper's controller) for each seed and keeps the
EKF's horizontal position and velocity errors over the tracking window (they depend on the
sensors, hardly on the controller). Then, for each position-filter time constant COAX_XY_TAU
and horizontal bandwidth COAX_XY_BW, drives the linear sampled loop
(``autopilot.flight.control.tradeoff``) with those errors (tilt jitter, path error: mean over
the seeds) and with a 0.3 N, 5 s push (its peak deviation). Prints the table and draws the
curves with the paper's design and the default marked.
"""
from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from autopilot.flight.control.design import ControllerConfig, design, preset
from autopilot.flight.control.tradeoff import error_response, push_peak_m
from coax_model.airframe import load_airframe
from coax_sim.runner import fly

BANDWIDTHS_HZ = (0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2)
TAUS_S = (0.0, 0.5, 0.9, 1.5)


def errors(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The EKF's horizontal position and velocity errors (n, 2 each) over a square's tracking window."""
    r = fly("square", plant_airframe=load_airframe(), controller=preset("paper"), estimator="ekf", seed=seed)
    d = r.data
    k = (d.t >= d.tracking[0]) & (d.t <= d.tracking[1])
    e = d.estimate[k] - d.truth[k, :16]
    return e[:, :2], e[:, 8:10]


def point(config: ControllerConfig, errs: list[tuple[np.ndarray, np.ndarray]]) -> tuple[float, float, float]:
    """(tilt jitter deg, path error m: means over the runs; push peak m) of one design."""
    af = load_airframe()
    d = design(af, config)
    responses = [error_response(d, config.xy_filter_tau_s, p, v) for p, v in errs]
    return (float(np.mean([r.tilt_rms_deg for r in responses])), float(np.mean([r.path_rms_m for r in responses])),
            push_peak_m(d, af, config.xy_filter_tau_s))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-7", help="first-last (default 0-7)")
    ap.add_argument("--out", type=Path, default=Path("docs/figures/control_tradeoff.png"))
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    lo, _, hi = args.seeds.partition("-")
    seeds = range(int(lo), int(hi or lo) + 1)
    with ProcessPoolExecutor(args.jobs) as pool:
        errs = list(pool.map(errors, seeds))
    base = preset("default")
    grid = {(tau, bw): point(dataclasses.replace(base, xy_bandwidth_hz=bw, xy_filter_tau_s=tau), errs)
            for tau in TAUS_S for bw in BANDWIDTHS_HZ}
    marks = {"paper": point(preset("paper"), errs), "default": point(base, errs)}
    print(f"linear loop on the EKF errors of {len(errs)} square flights (seeds {seeds[0]}-{seeds[-1]}); "
          f"attitude weight {base.weights.q[3]:g}")
    print(f"{'COAX_XY_TAU s':>14s} {'COAX_XY_BW Hz':>14s} {'tilt deg':>9s} {'path m':>8s} {'push m':>8s}")
    for (tau, bw), (tilt, path, push) in grid.items():
        print(f"{tau:14g} {bw:14g} {tilt:9.3f} {path:8.4f} {push:8.4f}")
    for name, (tilt, path, push) in marks.items():
        print(f"{name:>29s} {tilt:9.3f} {path:8.4f} {push:8.4f}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    for tau in TAUS_S:
        pts = np.array([grid[(tau, bw)] for bw in BANDWIDTHS_HZ])
        label = "no position filter" if tau == 0 else f"COAX_XY_TAU = {tau:g} s"
        a1.plot(pts[:, 1] * 1e3, pts[:, 0], "o-", label=label)
        a2.plot(BANDWIDTHS_HZ, pts[:, 2] * 1e3, "o-", label=label)
        if tau == TAUS_S[0]:
            for bw, (tilt, path, _) in zip(BANDWIDTHS_HZ, pts, strict=True):
                a1.annotate(f"{bw:g} Hz", (path * 1e3, tilt), textcoords="offset points", xytext=(4, -10), fontsize=7)
    for name, (tilt, path, push) in marks.items():
        a1.plot(path * 1e3, tilt, "k*" if name == "default" else "kx", ms=12, label=name)
        a2.axhline(push * 1e3, color="k", ls="--" if name == "default" else ":", lw=1,
                   label=f"{name}: {push * 1e3:.0f} mm")
    a1.set_xlabel("horizontal path error RMS (mm)")
    a1.set_ylabel("tilt jitter RMS (deg)")
    a1.set_title("EKF errors through the sampled loop (COAX_XY_BW along each curve)")
    a2.set_xlabel("COAX_XY_BW (Hz)")
    a2.set_ylabel("push peak deviation (mm), 0.3 N for 5 s")
    a2.set_title("disturbance rejection")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
