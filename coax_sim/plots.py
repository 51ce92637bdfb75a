"""Figures of a flight (PNG): 3-D path, position against the reference, attitude, inputs.

Input: a ``FlightData`` saved as ``flight.npz`` by ``coax-sim fly``. Frames: W z-up, SI units.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coax_model.airframe import Airframe  # noqa: E402


def load(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def plot_flight(data: dict[str, np.ndarray], airframe: Airframe, out_dir: str | Path) -> list[Path]:
    """Write the figures into out_dir; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, X, ref, u = data["t"], data["truth"], data["reference"], data["applied"]
    written = []

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=1, label="reference")
    ax.plot(X[:, 0], X[:, 1], X[:, 2], "C0", lw=1.5, label="vehicle (truth)")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    ax.legend()
    written.append(_save(fig, out / "trajectory_3d.png"))

    fig, axs = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for i, name in enumerate("xyz"):
        axs[i].plot(t, ref[:, i], "k--", lw=1, label="reference")
        axs[i].plot(t, X[:, i], "C0", lw=1.2, label="truth")
        axs[i].set_ylabel(f"{name} [m]")
    axs[0].legend(loc="best")
    axs[-1].set_xlabel("time [s]")
    written.append(_save(fig, out / "position.png"))

    fig, axs = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for i, name in enumerate(("roll phi", "pitch theta", "yaw psi")):
        axs[i].plot(t, np.degrees(data["q_ref"][:, 3 + i]), "k--", lw=1, label="reference")
        axs[i].plot(t, np.degrees(X[:, 3 + i]), "C1", lw=1.2, label="truth")
        axs[i].set_ylabel(f"{name} [deg]")
    axs[0].legend(loc="best")
    axs[-1].set_xlabel("time [s]")
    written.append(_save(fig, out / "attitude.png"))

    fig, axs = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    tau_max, w_max = airframe.servo.tau_max, airframe.rotor.w_max
    axs[0].plot(t, u[:, 0], label="tau_p")
    axs[0].plot(t, u[:, 1], label="tau_r")
    for s in (-1, 1):
        axs[0].axhline(s * tau_max, color="r", ls=":", lw=1)
    axs[0].set_ylabel("servo torque [N m]")
    axs[1].plot(t, u[:, 2], label="w1")
    axs[1].plot(t, u[:, 3], label="w2")
    axs[1].axhline(w_max, color="r", ls=":", lw=1, label="limits")
    axs[1].set_ylabel("rotor speed [rad/s]")
    axs[1].set_xlabel("time [s]")
    for a in axs:
        a.legend(loc="best")
    written.append(_save(fig, out / "inputs.png"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
