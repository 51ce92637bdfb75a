"""The paper's figures of a flight, one function per figure.

Input: any object with ``FlightData``'s fields (``coax_sim.runner.FlightData``, a
``LoggedFlight`` read back from the ULog). Frames: W z-up (x
east, y north), angles as the paper's ZYX Euler angles; raw IMU in body FRD. SI units, angles
in deg. Every time-axis panel spans the flight, t[0] to t[-1].
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from coax_model import frames  # noqa: E402
from coax_model.jit import jit  # noqa: E402
from coax_model.kinematics import euler_rate_matrix_into  # noqa: E402

REF, TRUTH, EST, RAW = dict(color="k", ls="--", lw=1.0), dict(color="C0", lw=1.3), \
    dict(color="C1", lw=1.0, ls=(0, (4, 2))), dict(color="0.6", lw=0.6)
AXES = ("x east [m]", "y north [m]", "z up [m]")
ANGLES = ("roll phi [deg]", "pitch theta [deg]", "yaw psi [deg]")
ENVELOPE_BUCKETS = 1200  # a long series is drawn as its min and max per bucket (~ a pixel column)


class Limits(NamedTuple):
    """Actuator saturation limits drawn on the control-signal figure."""
    tau_max: float  # servo torque, N m
    w_max: float  # rotor speed, rad/s


def has_sensors(data: Any) -> bool:
    """An EKF flight: raw sensors and an estimate that is not the truth."""
    return len(data.imu) > 0


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = ENVELOPE_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) reduced to the minimum and maximum of each of ``buckets`` runs, in time order:
    the same picture and exactly the same data range, at a fraction of the drawing cost.
    NaN samples are skipped unless a whole run is NaN (the gap stays)."""
    n = len(y)
    size = -(-n // buckets)
    if size <= 2:
        return t, y
    pad = np.full(buckets * size - n, np.nan)
    runs = np.concatenate([y, pad]).reshape(buckets, size)
    nan = np.isnan(runs)
    start = np.arange(buckets) * size
    lo = start + np.argmin(np.where(nan, np.inf, runs), axis=1)
    hi = start + np.argmax(np.where(nan, -np.inf, runs), axis=1)
    idx = np.sort(np.column_stack([lo, hi]), axis=1).ravel()
    idx = idx[idx < n]
    return t[idx], y[idx]


def _line(ax, t: np.ndarray, y: np.ndarray, **style) -> None:
    ax.plot(*envelope(t, y), **style)


def _panels(data: Any, n: int, title: str, height: float = 2.3) -> tuple[Figure, np.ndarray]:
    h = 0.9 + height * n  # inches; fixed margins (a tight layout would cost a draw per figure)
    fig, axs = plt.subplots(n, 1, sharex=True, figsize=(8, h), squeeze=False)
    fig.subplots_adjust(left=0.1, right=0.97, top=1 - 0.4 / h, bottom=0.5 / h, hspace=0.12)
    axs = axs[:, 0]
    axs[0].set_title(title)
    axs[0].set_xlim(data.t[0], data.t[-1])  # shared by every panel
    axs[-1].set_xlabel("time [s]")
    for ax in axs:
        ax.grid(alpha=0.3)
    return fig, axs


def _legend(axs) -> None:
    for ax in axs:
        ax.legend(loc="best", fontsize=8)


def trajectory_3d(data: Any, limits: Limits) -> Figure:
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ref, X = data.reference, data.truth
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], label="reference", **REF)
    ax.plot(X[:, 0], X[:, 1], X[:, 2], label="truth", **TRUTH)
    if has_sensors(data):
        E = data.estimate
        ax.plot(E[:, 0], E[:, 1], E[:, 2], label="EKF estimate", **EST)
    ax.set_xlabel(AXES[0])
    ax.set_ylabel(AXES[1])
    ax.set_zlabel(AXES[2])
    ax.set_title("3-D trajectory")
    ax.legend()
    return fig


def _against_reference(data: Any, cols: range, ref: np.ndarray, labels, title: str, scale=1.0) -> Figure:
    fig, axs = _panels(data, 3, title)
    for ax, i, r, label in zip(axs, cols, ref.T, labels, strict=False):
        _line(ax, data.t, scale * r, label="reference", **REF)
        _line(ax, data.t, scale * data.truth[:, i], label="truth", **TRUTH)
        if has_sensors(data):
            _line(ax, data.t, scale * data.estimate[:, i], label="EKF estimate", **EST)
        ax.set_ylabel(label)
    _legend(axs[:1])
    return fig


def position(data: Any, limits: Limits) -> Figure:
    return _against_reference(data, range(3), data.reference[:, :3], AXES, "Position")


def attitude(data: Any, limits: Limits) -> Figure:
    return _against_reference(data, range(3, 6), data.q_ref[:, 3:6], ANGLES, "Attitude", np.degrees(1.0))


def controls(data: Any, limits: Limits) -> Figure:
    fig, axs = _panels(data, 4, "Control signals (commanded, and as the plant applied them)", 1.8)
    names, units = ("tau_p", "tau_r", "w1", "w2"), ("N m", "N m", "rad/s", "rad/s")
    for ax, i, name, unit in zip(axs, range(4), names, units, strict=False):
        _line(ax, data.t, data.command[:, i], label="commanded", color="C0", lw=0.8)
        _line(ax, data.t, data.applied[:, i], label="applied", color="C3", lw=0.8, ls="--")
        lo, hi = (-limits.tau_max, limits.tau_max) if i < 2 else (0.0, limits.w_max)
        for v in (lo, hi):
            ax.axhline(v, color="r", ls=":", lw=1, label="limit" if v == hi else None)
        ax.set_ylabel(f"{name} [{unit}]")
    _legend(axs[:1])
    return fig


@jit
def _body_rates_flu(q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
    E = np.empty((3, 3))
    for k in range(q.shape[0]):
        euler_rate_matrix_into(q[k, 3], q[k, 4], E)
        out[k] = E @ qd[k, 3:6]


def body_rates_frd(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """(n, 3) body rates, FRD rad/s, of paper states (n, 8) and rates: omega_B = E(phi, theta)
    [phi_dot, theta_dot, psi_dot]."""
    out = np.empty((len(q), 3))
    _body_rates_flu(np.ascontiguousarray(q), np.ascontiguousarray(qd), out)
    return frames.flu_to_frd(out)


def imu(data: Any, limits: Limits) -> Figure:
    fig, axs = _panels(data, 6, "Raw IMU (FRD) against the EKF's estimate", 1.5)
    t_imu = data.imu[:, 0]
    est = body_rates_frd(data.estimate[:, :8], data.estimate[:, 8:])
    tru = body_rates_frd(data.truth[:, :8], data.truth[:, 8:])
    for k, axis in enumerate("xyz"):
        ax = axs[k]
        _line(ax, t_imu, np.degrees(data.imu[:, 4 + k]), label="gyro (raw)", **RAW)
        _line(ax, data.t, np.degrees(tru[:, k]), label="truth", **TRUTH)
        _line(ax, data.t, np.degrees(est[:, k]), label="EKF estimate", **EST)
        ax.set_ylabel(f"gyro {axis} [deg/s]")
        _line(axs[3 + k], t_imu, data.imu[:, 1 + k], label="accelerometer (raw)", **RAW)
        axs[3 + k].set_ylabel(f"accel {axis} [m/s²]")
    _legend(axs[[0, 3]])
    return fig


def gps_baro(data: Any, limits: Limits) -> Figure:
    fig, axs = _panels(data, 3, "GPS and baro against the fused estimate (W)")
    for i, ax in enumerate(axs):
        ax.plot(data.gps[:, 0], data.gps[:, 1 + i], ".", ms=2.5, color="C2", label="GPS (valid time)")
        if i == 2:
            _line(ax, data.baro[:, 0], data.baro[:, 1], color="C4", lw=0.5, alpha=0.7, label="baro height")
        _line(ax, data.t, data.truth[:, i], label="truth", **TRUTH)
        _line(ax, data.t, data.estimate[:, i], label="EKF estimate", **EST)
        ax.set_ylabel(AXES[i])
    _legend(axs[[0, 2]])
    return fig


def tracking_error(data: Any, limits: Limits) -> Figure:
    fig, axs = _panels(data, 2, "Tracking error: truth minus reference (shaded: metrics window)")
    err = data.truth[:, :3] - data.reference[:, :3]
    _line(axs[0], data.t, np.linalg.norm(err, axis=1), color="k", lw=1, label="|error|")
    axs[0].set_ylabel("position error [m]")
    for i, name in enumerate("xyz"):
        _line(axs[1], data.t, err[:, i], lw=0.9, label=f"{name} error")
    axs[1].set_ylabel("per axis [m]")
    for ax in axs:
        ax.axvspan(*data.tracking, color="C2", alpha=0.08)
    _legend(axs)
    return fig


def estimation_error(data: Any, limits: Limits) -> Figure:
    fig, axs = _panels(data, 3, "Estimation error: EKF minus truth (W)")
    d = data.estimate - data.truth[:, :16]
    d[:, 5] = (d[:, 5] + np.pi) % (2 * np.pi) - np.pi
    groups = ((0, "position [m]", 1.0, "xyz"), (8, "velocity [m/s]", 1.0, ("vx", "vy", "vz")),
              (3, "attitude [deg]", np.degrees(1.0), ("roll", "pitch", "yaw")))
    for ax, (i, ylabel, scale, names) in zip(axs, groups, strict=False):
        for k, name in enumerate(names):
            _line(ax, data.t, scale * d[:, i + k], lw=0.9, label=name)
        ax.set_ylabel(ylabel)
    _legend(axs)
    return fig


def wind(data: Any, limits: Limits) -> Figure:
    """The air's velocity at the vehicle (NED, as --wind gives it) and the airspeed."""
    fig, axs = _panels(data, 2, "Wind at the vehicle (simulator truth)")
    n = min(len(data.wind), len(data.t))
    t, ned = data.t[:n], frames.enu_to_ned(data.wind[:n])
    for k, name in enumerate(("north", "east", "down")):
        _line(axs[0], t, ned[:, k], lw=0.9, label=name)
    axs[0].set_ylabel("wind [m/s, NED]")
    _line(axs[1], t, data.airspeed[:n], lw=0.9, color="C3", label="airspeed")
    axs[1].set_ylabel("airspeed [m/s]")
    _legend(axs)
    return fig


FIGURES: dict[str, Callable[[Any, Limits], Figure]] = {
    "trajectory_3d": trajectory_3d, "position": position, "attitude": attitude, "controls": controls,
    "tracking_error": tracking_error}
SENSOR_FIGURES: dict[str, Callable[[Any, Limits], Figure]] = {
    "imu": imu, "gps_baro": gps_baro, "estimation_error": estimation_error}


def figures(data: Any, limits: Limits) -> dict[str, Figure]:
    """Every figure of the flight (the sensor ones only for EKF flights, the wind only with wind),
    by file stem."""
    makers = {**FIGURES, **(SENSOR_FIGURES if has_sensors(data) else {}), **({"wind": wind} if len(data.wind) else {})}
    return {name: make(data, limits) for name, make in makers.items()}


def plot_flight(data: Any, limits: Limits, out_dir: str | Path, svg: bool = False) -> list[Path]:
    """Write the figures into out_dir as PNG (and SVG); returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures(data, limits).items():
        for ext in ("png", "svg") if svg else ("png",):
            fig.savefig(out / f"{name}.{ext}", dpi=110)
            written.append(out / f"{name}.{ext}")
        plt.close(fig)
    return written
