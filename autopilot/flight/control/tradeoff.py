"""The sampled loop's linear response to the estimate's errors and to a push: how much the vehicle
tilts and strays for a given design (docs/control.md, "Designed for the estimate").

The design model (``design.LqrDesign``: Ad, Bd about hover, with rotor lag and position
integrals) is closed with its own gain, u = -K z_seen, where z_seen is the true deviation z with
the estimate's errors added where the controller sees them: its horizontal position through
the position filter (``HorizontalPositionFilter`` run on the true position plus the error, so
the filter's own dynamics are in the loop), its horizontal velocity as the EKF gives it; the
integrators integrate the seen position. Frames: W (z-up), the design's yaw-aligned axes at
yaw 0; SI units. Everything here is linear about hover, so a flight's tilt and path error
driven by the errors a real EKF flight logged come out as that flight flew them (a test
compares them).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.flight.control.design import LqrDesign, discretize
from autopilot.flight.control.position_filter import HorizontalPositionFilter
from coax_model.airframe import Airframe
from coax_model.dynamics import mass_matrix_at

X, Y, PHI, THETA, VX, VY = 0, 1, 3, 4, 8, 9  # indices in the design state z


@dataclass(frozen=True)
class LoopResponse:
    """RMS over a run: tilt (deg: roll and pitch, sqrt(mean(phi^2 + theta^2))) and horizontal
    path error (m, sqrt(mean(x^2 + y^2))) of the true state."""
    tilt_rms_deg: float
    path_rms_m: float


def simulate(d: LqrDesign, tau_s: float, pos_err_m: np.ndarray, vel_err_mps: np.ndarray,
             force: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The design state z (n, n_z) over n controller steps, from rest, driven by the estimate's
    horizontal position and velocity errors (n, 2 each: x, y) through the position filter of
    time constant ``tau_s``, and optionally by a force on the body CoM: (its column from
    ``force_column``, the force (n, 2): N along W's x and y)."""
    n, nz = len(pos_err_m), d.Ad.shape[0]
    Acl = d.Ad - d.Bd @ d.K
    BK = d.Bd @ d.K
    k_int = d.n_plant  # the integrators' rows (x, y first), if any
    filt = HorizontalPositionFilter(tau_s, d.dt)
    z = np.zeros(nz)
    out = np.empty((n, nz))
    seen = np.zeros(nz)
    for k in range(n):
        out[k] = z
        px, py = filt.update(z[[X, Y]] + pos_err_m[k], z[[VX, VY]] + vel_err_mps[k])
        seen[X], seen[Y] = px - z[X], py - z[Y]  # what the controller sees beyond the truth
        seen[VX], seen[VY] = vel_err_mps[k]
        z_next = Acl @ z - BK @ seen
        if d.n_int:
            z_next[k_int] += d.dt * seen[X]
            z_next[k_int + 1] += d.dt * seen[Y]
        if force is not None:
            z_next += force[0] @ force[1][k]
        z = z_next
    return out


def force_column(d: LqrDesign, airframe: Airframe) -> np.ndarray:
    """(n_z, 2): the design state's response over one step (zero-order hold) to a unit force (N)
    along W's x and y at the body CoM: generalized force [F_x, F_y, 0...] on q, through the
    hover mass matrix of ``airframe``."""
    Minv = np.linalg.inv(mass_matrix_at(np.zeros(8), airframe.dynamics_params()))
    b = np.zeros((16, 2))
    b[8:, :] = Minv[:, :2]
    _, Bf = discretize(d.A, b, d.dt)
    col = np.zeros((d.Ad.shape[0], 2))
    col[:16] = Bf
    return col


def error_response(d: LqrDesign, tau_s: float, pos_err_m: np.ndarray, vel_err_mps: np.ndarray) -> LoopResponse:
    """Tilt and path error RMS the errors drive (``simulate``)."""
    z = simulate(d, tau_s, pos_err_m, vel_err_mps)
    return LoopResponse(math.degrees(math.sqrt(np.mean(z[:, PHI] ** 2 + z[:, THETA] ** 2))),
                        math.sqrt(np.mean(z[:, X] ** 2 + z[:, Y] ** 2)))


def push_peak_m(d: LqrDesign, airframe: Airframe, tau_s: float, force_n: float = 0.3, duration_s: float = 5.0,
                horizon_s: float = 15.0) -> float:
    """Peak horizontal deviation (m) of a push of ``force_n`` towards +x for ``duration_s``,
    over ``horizon_s`` from its start, with no estimate error (``coax-sim fly hover --push``'s
    push_peak_dev_m, linear)."""
    n = int(round(horizon_s / d.dt))
    force = np.zeros((n, 2))
    force[: int(round(duration_s / d.dt)), 0] = force_n
    zeros = np.zeros((n, 2))
    z = simulate(d, tau_s, zeros, zeros, (force_column(d, airframe), force))
    return float(np.max(np.hypot(z[:, X], z[:, Y])))
