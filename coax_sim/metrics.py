"""Metrics of a flight (a ``runner.FlightData``, or a flight read back from its log): tracking of
the TRUE position against the reference (and the tilt jitter: roll and pitch against the
feedforward's), estimation errors of EKF flights, whether the scenario
reached its goal (``goal_metrics``), the scheduled faults (``fault_metrics``), a push's
deviation (``push_metrics``), and the run summary every flight mode writes (``run_metrics``).
Paper frames (W z-up), SI units; angles in deg."""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from autopilot.commander.arming import Phase
from coax_link.failures import describe
from coax_model.airframe import Airframe
from coax_sim.scenarios import GOALS
from sitl.disturbance import Push
from sitl.fault_schedule import TICK_TOL_S, Fault

GOAL_RADIUS_M = 0.25  # a goal's tolerance on the true state, m (docs/control.md, "Goals")
GOAL_GPS_SIGMAS = 3.0  # an EKF flight's tolerance grows by this many times its GPS error (RMS)


def attitude_error_deg(euler_true: np.ndarray, euler_ref: np.ndarray) -> np.ndarray:
    """Angle (deg) of R_ref^T R_true per row, from ZYX Euler angles (n, 3)."""
    R_true = Rotation.from_euler("ZYX", euler_true[:, ::-1])
    R_ref = Rotation.from_euler("ZYX", euler_ref[:, ::-1])
    return np.degrees((R_ref.inv() * R_true).magnitude())


def estimation_metrics(data: Any) -> dict:
    """EKF error against truth over the tracking window, and the raw GPS / baro error RMS."""
    t0, t1 = data.tracking
    m = (data.t >= t0) & (data.t <= t1)
    est, tru = data.estimate[m], data.truth[m]
    att = attitude_error_deg(tru[:, 3:6], est[:, 3:6])
    out = {
        "ekf_rms_pos_err_m": float(np.sqrt(np.mean(np.sum((est[:, :3] - tru[:, :3]) ** 2, axis=1)))),
        "ekf_rms_horiz_pos_err_m": float(np.sqrt(np.mean(np.sum((est[:, :2] - tru[:, :2]) ** 2, axis=1)))),
        "ekf_rms_vert_pos_err_m": float(np.sqrt(np.mean((est[:, 2] - tru[:, 2]) ** 2))),
        "ekf_rms_vel_err_mps": float(np.sqrt(np.mean(np.sum((est[:, 8:11] - tru[:, 8:11]) ** 2, axis=1)))),
        "ekf_rms_att_err_deg": float(np.sqrt(np.mean(att**2))),
    }
    for i, name in enumerate(("roll", "pitch")):
        out[f"ekf_rms_{name}_err_deg"] = float(np.degrees(np.sqrt(np.mean((est[:, 3 + i] - tru[:, 3 + i]) ** 2))))
    yaw_err = (est[:, 5] - tru[:, 5] + np.pi) % (2 * np.pi) - np.pi
    out["ekf_rms_yaw_err_deg"] = float(np.degrees(np.sqrt(np.mean(yaw_err**2))))
    g = data.gps[(data.gps[:, 0] >= t0) & (data.gps[:, 0] <= t1)]
    if len(g):
        true_at = np.column_stack([np.interp(g[:, 0], data.t, data.truth[:, i]) for i in range(3)])
        out["gps_rms_horiz_err_m"] = float(np.sqrt(np.mean(np.sum((g[:, 1:3] - true_at[:, :2]) ** 2, axis=1))))
        out["gps_rms_vert_err_m"] = float(np.sqrt(np.mean((g[:, 3] - true_at[:, 2]) ** 2)))
    b = data.baro[(data.baro[:, 0] >= t0) & (data.baro[:, 0] <= t1)]
    if len(b):
        out["baro_rms_err_m"] = float(np.sqrt(np.mean((b[:, 1] - np.interp(b[:, 0], data.t, data.truth[:, 2])) ** 2)))
    return out


def tracking_metrics(data: Any, tau_max: float) -> dict:
    """Tracking metrics over the tracking window: TRUE position against the reference path;
    tau_max (N m): the servo torque limit a saturated command reaches."""
    t0, t1 = data.tracking
    m = (data.t >= t0) & (data.t <= t1)
    armed = data.phase != Phase.DISARMED.value
    servo_sat = np.any(np.abs(data.command[armed, :2]) >= tau_max * (1 - 1e-9), axis=1)
    out = {"servo_sat_fraction": float(servo_sat.mean()) if servo_sat.size else 0.0,
           "tracking_window_s": [float(t0), float(t1)],
           "landed_and_disarmed": bool(data.phase[-1] == Phase.DISARMED.value)}
    if not m.any():  # the flight ended before its tracking window
        return {**out, "rms_pos_err_m": None, "max_pos_err_m": None, "rms_alt_err_m": None,
                "rms_att_err_deg": None, "rms_tilt_jitter_deg": None}
    err = np.linalg.norm(data.truth[m, :3] - data.reference[m, :3], axis=1)
    att = attitude_error_deg(data.truth[m, 3:6], data.q_ref[m, 3:6])
    tilt = data.truth[m, 3:5] - data.q_ref[m, 3:5]  # roll, pitch against the feedforward's, rad
    return {
        "rms_pos_err_m": float(np.sqrt(np.mean(err**2))),
        "max_pos_err_m": float(err.max()),
        "rms_alt_err_m": float(np.sqrt(np.mean((data.truth[m, 2] - data.reference[m, 2]) ** 2))),
        "rms_att_err_deg": float(np.sqrt(np.mean(att**2))),
        "rms_tilt_jitter_deg": float(np.degrees(np.sqrt(np.mean(np.sum(tilt**2, axis=1))))),
        **out,
    }


def corridor_distance(xyz: np.ndarray, corners: np.ndarray, altitude: float) -> np.ndarray:
    """3-D distance (m) of each point (n, 3; W) to the closed polygon through ``corners`` (k, 2:
    x, y) at ``altitude`` (m): how far a square flight strayed from its path."""
    best = np.full(len(xyz), np.inf)
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        a3, b3 = np.append(a, altitude), np.append(b, altitude)
        u = np.clip(((xyz - a3) @ (b3 - a3)) / np.sum((b3 - a3) ** 2), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(xyz - (a3 + np.outer(u, b3 - a3)), axis=1))
    return best


def goal_error(data: Any, goal: str) -> float | None:
    """The error a goal is judged by (m, true state; None if the flight ended before its tracking
    window): altitude: the largest altitude error from the first step the reference is at its
    final altitude (within 1 mm) to the window's end, i.e. it reached the altitude and held it;
    hold, track: the largest position error over the window."""
    t0, t1 = data.tracking
    m = (data.t >= t0) & (data.t <= t1)
    if not m.any():
        return None
    truth, ref = data.truth[m, :3], data.reference[m, :3]
    if goal == "altitude":
        at_top = np.flatnonzero(np.abs(ref[:, 2] - ref[-1, 2]) <= 1e-3)
        k = at_top[0] if len(at_top) else len(ref) - 1  # a NaN reference (never armed) fails below
        return float(np.max(np.abs(truth[k:, 2] - ref[k:, 2])))
    return float(np.max(np.linalg.norm(truth - ref, axis=1)))


def goal_metrics(data: Any, scenario: str, landed_and_disarmed: bool, gps_rms_horiz_err_m: float | None = None,
                 crash: str | None = None) -> dict:
    """Whether the scenario reached its goal (``scenarios.GOALS``): its ``goal_error`` within
    goal_radius_m = GOAL_RADIUS_M + GOAL_GPS_SIGMAS x the GPS horizontal error RMS (EKF
    flights), landed and disarmed at the end, and no crash (crash: the crash event's text, if
    any). goal_failures names what failed, in that order."""
    goal = GOALS[scenario]
    radius = GOAL_RADIUS_M + GOAL_GPS_SIGMAS * (gps_rms_horiz_err_m or 0.0)
    err = goal_error(data, goal)
    failures = [name for name, failed in ((goal, err is None or not err <= radius),  # NaN fails
                                          ("landed_and_disarmed", not landed_and_disarmed),
                                          ("crashed", crash is not None)) if failed]
    return {"goal": goal, "goal_error_m": err, "goal_radius_m": radius, "goal_reached": not failures,
            "goal_failures": failures}


def goal_report(metrics: dict) -> str:
    """What failed of a run's goal (run_metrics' keys), in one line."""
    goal, err = metrics["goal"], metrics["goal_error_m"]

    def failure(name: str) -> str:
        if name != goal:
            return name
        if err is None:
            return f"{goal}: no tracking window flown"
        return f"{goal}: error {err:.3f} m > {metrics['goal_radius_m']:.3g} m"
    return "; ".join(failure(name) for name in metrics["goal_failures"])


def fault_metrics(t: np.ndarray, faults: Sequence[Fault]) -> list[dict]:
    """Per scheduled fault: what ("gps off", as the logs name it), its time T (s) and the step
    (s) it was applied at: the first logged step at or after T (None: the flight ended before)."""
    out = []
    for f in faults:
        k = int(np.searchsorted(t, f.t - TICK_TOL_S))
        out.append({"failure": describe(f.unit, f.type_, f.instance), "t_s": f.t,
                    "applied_t_s": float(t[k]) if k < len(t) else None})
    return out


def fault_summary(faults: list[dict]) -> str:
    """The ``faults`` of run_metrics in one line: "gps off at 20.000 s, baro wrong (t = 90 s: not reached)"."""
    return ", ".join(f"{f['failure']} at {f['applied_t_s']:.3f} s" if f["applied_t_s"] is not None else
                     f"{f['failure']} (t = {f['t_s']:g} s: not reached)" for f in faults)


def push_metrics(pushed: Any, free: Any, push: Push) -> dict:
    """A push's effect: push_peak_dev_m, the largest horizontal distance (m) between the TRUE
    positions of the pushed flight and of the same flight without the push, row by row over
    the steps both flew (the flights must share their step times: ValueError else), and the
    push itself (N towards +x, s, s)."""
    n = min(len(pushed.t), len(free.t))
    if not np.array_equal(pushed.t[:n], free.t[:n]):
        raise ValueError("a pushed and a free flight must have the same step times")
    dev = np.linalg.norm(pushed.truth[:n, :2] - free.truth[:n, :2], axis=1)
    return {"push_peak_dev_m": float(dev.max()),
            "push": {"force_n": push.force_n, "duration_s": push.duration_s, "start_s": push.start_s}}


def run_metrics(data: Any, airframe: Airframe, *, scenario: str, seed: int, estimator: str, feedforward: bool,
                dt: float, wall_time_s: float, sensor_preset: str, mode: str | None = None,
                crash: str | None = None, faults: Sequence[Fault] = ()) -> dict:
    """The summary of one run (metrics.json): what was flown, its sim and wall time, the
    tracking metrics against the plant's airframe, for EKF flights the sensor preset and the
    estimation metrics, and last whether it reached its goal (``goal_metrics``). dt: the
    controller period (s), the last row's length; mode: set for a split flight; crash: the
    crash event's text if the vehicle crashed; faults: the scheduled ones, as the key "faults"
    (``fault_metrics``; absent without faults)."""
    sim_time = data.t[-1] + dt
    out: dict[str, Any] = {"scenario": scenario, "seed": seed, "estimator": estimator}
    if mode is not None:
        out["mode"] = mode
    out.update({"feedforward": feedforward, "sim_time_s": float(sim_time), "wall_time_s": wall_time_s,
                "rtf": float(sim_time / wall_time_s)})
    out.update(tracking_metrics(data, airframe.servo.tau_max))
    if estimator == "ekf":
        out["sensor_preset"] = sensor_preset
        out.update(estimation_metrics(data))
    if faults:
        out["faults"] = fault_metrics(data.t, faults)
    out.update(goal_metrics(data, scenario, out["landed_and_disarmed"], out.get("gps_rms_horiz_err_m"), crash))
    return out
