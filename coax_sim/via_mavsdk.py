"""``coax-sim fly SCENARIO --mode split --via mavsdk``: the SITL pair flies a gcs_script (MAVSDK
over the API link) and the flight is judged from the simulator's ground truth against the
path the script planned.

Frames: ground truth in W (x east, y north, z up, m); the scripts' paths as (north, east,
alt above home) with home = where the vehicle armed (its CoM on the ground), so a truth point
maps to (y, x, z - rest_height).
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.commander.arming import Phase
from autopilot.logger.flight_ulog import write_flight
from coax_model.airframe import load_airframe
from coax_sim.launcher import Pair
from coax_sim.metrics import estimation_metrics, tracking_metrics
from coax_sim.runner import FlightData
from coax_sim.scenarios import ScenarioParams
from coax_sim.split import merge_logs
from sitl.cli import fault_argv, wind_argv
from sitl.fault_schedule import Fault
from sitl.truth_log import TRUTH_FILE, read_truth
from sitl.wind import WindConfig

SCRIPTS = {"takeoff": "takeoff", "hover": "hover", "helix": "helix", "square": "square",
           "offboard_helix": "offboard_helix"}
SETTLE_S = 5.0  # the tracking window starts this long after the takeoff, s
# "held" = within this of the hover point: the paper GPS's horizontal noise (0.3 m). On the EKF the
# vehicle holds where its GPS-limited estimate puts the point: `coax-sim fly hover --mode split --via
# mavsdk --estimator ekf --hover-time 12 --instance 12` (seed 0) held 0.13 m north of it with 5 cm
# jitter, so a 0.2 m ball measured the noise realisation, not the hold.
HOLD_RADIUS_M = 0.3
SCRIPT_WALL_S = 900.0  # backstop on a script's process (its own deadlines are in sim time)


def script_argv(scenario: str, p: ScenarioParams) -> list[str]:
    """The gcs_script options that fly the scenario's parameters."""
    if scenario == "takeoff":
        return ["--alt", f"{p.height}"]
    if scenario == "hover":
        return ["--alt", f"{p.height}", "--time", f"{p.hover_time}"]
    if scenario == "square":
        return ["--alt", f"{p.height}", "--side", f"{p.side}", "--speed", f"{p.speed}"]
    span = p.t_end - p.t_start
    speed = float(np.hypot(2 * np.pi * p.radius / p.period, p.climb_rate))
    return ["--alt", f"{p.height}", "--radius", f"{p.radius}", "--turns", f"{span / p.period}",
            "--climb", f"{p.climb_rate * span}", "--speed", f"{speed}"]


def planned_path(scenario: str, argv: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The whole flight the script plans as a polyline (n, 3) [north, east, alt]: the climb
    from home, the scenario's path (the hover point, the square's legs, or the helix sampled
    every 5 cm), and the descent below its end; and a (n - 1,) mask of the path's segments
    (True) against the climb and descent."""
    import importlib

    from gcs_scripts.geometry import Waypoint, square_corners

    mod = importlib.import_module(f"gcs_scripts.{SCRIPTS[scenario]}")
    args = mod.parser().parse_args(argv)
    if scenario in ("takeoff", "hover"):
        path = np.array([[0.0, 0.0, args.alt]])
    elif scenario == "square":
        path = np.array(square_corners(args.side, Waypoint(0.0, 0.0, args.alt)))
    else:
        from gcs_scripts.helix import helix
        h = helix(args)
        path = np.array([h.point(u) for u in np.linspace(0.0, 1.0, max(2, int(h.length / 0.05)))])
    ground = lambda p: [p[0], p[1], 0.0]  # noqa: E731
    poly = np.vstack([ground(path[0]), path, ground(path[-1])])
    mask = np.zeros(len(poly) - 1, bool)
    mask[1:-1] = True
    if len(path) == 1:
        mask[:] = True  # a hover point: the whole column counts
    return poly, mask


def distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shortest distance (m) from each point (n, 3) to the polyline (m, 3), and the index of
    the nearest segment."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    dist, seg = np.empty(len(points)), np.empty(len(points), int)
    for i0 in range(0, len(points), 512):
        p = points[i0:i0 + 512, None, :]
        s = np.clip(np.sum((p - a) * ab, axis=2) / L2, 0.0, 1.0)
        d = np.linalg.norm(p - (a + s[..., None] * ab), axis=2)
        seg[i0:i0 + 512] = d.argmin(axis=1)
        dist[i0:i0 + 512] = d.min(axis=1)
    return dist, seg


@dataclass(frozen=True)
class PathCheck:
    rms_m: float  # RMS distance to the scenario's path, over the points nearest to it (not the climb/descent)
    max_m: float  # largest distance to the planned flight (climb and descent included), airborne
    at_alt_s: float  # time spent nearest to the scenario's path
    alt_err_m: float  # altitude over the first 5 s of hovering (|v_up| < 5 cm/s) minus the planned one
    held_s: float  # longest time spent continuously within HOLD_RADIUS_M of the path's last point
    landed: bool  # on the ground at the end (CoM within 3 cm of its resting height)
    disarmed: bool  # rotors stopped at the end


def check_flight(truth_path: Path, scenario: str, argv: list[str], rest_height: float) -> PathCheck:
    """Judge a flight from the simulator's truth log against the script's planned path."""
    truth = read_truth(truth_path)
    t, X, applied = truth.t, truth.state, truth.applied
    nea = np.column_stack([X[:, 1], X[:, 0], X[:, 2] - rest_height])
    poly, mission = planned_path(scenario, argv)
    path = poly[1:-1]
    airborne = nea[:, 2] > 0.05
    d, seg = distance_to_polyline(nea[airborne][::5], poly)
    on_path = mission[seg]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    hovering = np.flatnonzero((np.abs(X[:, 10]) < 0.05) & (nea[:, 2] > 0.5 * path[0, 2]))
    settle = float(np.median(nea[hovering[:int(5.0 / dt)], 2])) if len(hovering) and dt else np.nan  # first 5 s
    near = np.linalg.norm(nea - path[-1], axis=1) < HOLD_RADIUS_M
    edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(np.int8), [0]])))
    held = float(np.max(edges[1::2] - edges[::2]) * dt) if len(edges) else 0.0
    dm = d[on_path]
    return PathCheck(held_s=held, rms_m=float(np.sqrt(np.mean(dm**2))) if len(dm) else np.inf,
                     max_m=float(d.max()) if len(d) else np.inf, at_alt_s=float(on_path.sum() * 5 * dt),
                     alt_err_m=float(settle - path[0, 2]),
                     landed=bool(abs(X[-1, 2] - rest_height) < 0.03),
                     disarmed=bool(np.all(applied[-1, 2:] < 1.0)))


def _run_script(cmd: list[str], log_path: Path, say) -> int:
    """Run a gcs_script; its output goes to log_path, its progress lines also to ``say``."""
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        assert proc.stdout is not None  # stdout=PIPE
        t_end = time.monotonic() + SCRIPT_WALL_S
        try:
            for line in proc.stdout:
                log.write(line)
                if not ("|Debug]" in line or "|Info ]" in line or "|Warn ]" in line):
                    say("  " + line.rstrip())
                if time.monotonic() > t_end:
                    proc.kill()
            return proc.wait(10)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def fly_via_mavsdk(scenario: str, *, out_dir: Path, params: ScenarioParams = ScenarioParams(), instance: int = 0,
                   speed_factor: float = 10.0, seed: int = 0, airframe: str | None = None,
                   estimator: str = "ekf", faults: Sequence[Fault] = (), controller: str | None = None,
                   wind: WindConfig | None = None, say=print) -> tuple[dict, FlightData]:
    """Start the pair (the simulator scheduling ``faults`` and flying in ``wind``, the autopilot
    with ``--controller controller`` if given; in wind with FD_ACT_EN = 0, since the actuator
    check does not know the wind: docs/failures.md), run the scenario's gcs_script
    against it, stop the pair, judge the flight
    from ground truth against the script's path, and merge the two processes' logs (tracking
    window: from SETTLE_S after the takeoff until the landing starts). Writes DIR/metrics.json
    and DIR/flight.ulg; returns the metrics and the merged flight."""
    if scenario not in SCRIPTS:
        raise ValueError(f"no gcs_script for {scenario!r}; choose from {', '.join(SCRIPTS)}")
    argv = script_argv(scenario.replace("offboard_", ""), params)
    if wind is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "params.json").write_text(json.dumps({"FD_ACT_EN": 0}) + "\n")
        say("wind: FD_ACT_EN = 0 (the actuator check does not know the wind and would read its load on the "
            "hinges as a servo failure)")
    wall0 = time.perf_counter()
    with Pair(out_dir, instance=instance, speed_factor=speed_factor, seed=seed, airframe=airframe,
              estimator=estimator, params_file=out_dir / "params.json",
              sim_args=(*fault_argv(faults), *wind_argv(wind)),
              autopilot_args=("--controller", controller) if controller else ()) as pair:
        cmd = [sys.executable, "-m", f"gcs_scripts.{SCRIPTS[scenario]}", "--url", pair.mavsdk_url, *argv]
        say(f"flying {scenario} through MAVSDK: {' '.join(cmd[2:])}")
        code = _run_script(cmd, out_dir / "gcs_script.log", say)
    wall = time.perf_counter() - wall0
    af = load_airframe(airframe)
    check = check_flight(out_dir / TRUTH_FILE, scenario, argv, af.rest_height)
    with np.load(out_dir / "autopilot.npz") as ap:
        flying = ap["t"][ap["phase"] == Phase.FLYING.value]
    tracking = (float(flying[0]) + SETTLE_S, float(flying[-1])) if len(flying) else (0.0, 0.0)
    data = merge_logs(out_dir, tracking, wind=wind is not None)
    out = {"scenario": scenario, "mode": "split", "via": "mavsdk", "seed": seed, "estimator": estimator,
           "script_exit_code": code, "sim_time_s": float(data.t[-1]) if len(data.t) else 0.0, "wall_time_s": wall,
           "rtf": (float(data.t[-1]) if len(data.t) else 0.0) / wall,
           "path_rms_m": check.rms_m, "path_max_m": check.max_m, "time_at_altitude_s": check.at_alt_s,
           "takeoff_alt_err_m": check.alt_err_m, "held_s": check.held_s, "landed": check.landed,
           "disarmed": check.disarmed}
    if wind is not None:
        out["wind"] = wind.settings()
    if len(flying):
        out.update(tracking_metrics(data, af.servo.tau_max))
        out.update(estimation_metrics(data))
    (out_dir / "metrics.json").write_text(json.dumps(out, indent=2) + "\n")
    write_flight(data, out_dir / "flight.ulg", {}, {"scenario": scenario, "seed": seed, "estimator": estimator,
                                                     "mode": "split via mavsdk"}, airframe=af)
    return out, data
