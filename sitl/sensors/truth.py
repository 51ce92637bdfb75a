"""Ground truth for the sensors, taken from the plant."""
from __future__ import annotations

from coax_model.kinematics import euler_rate_matrix, rotation_zyx
from coax_model.samples import TruthSample


def truth_from_plant(plant) -> TruthSample:
    """The plant's state now as a TruthSample (W z-up ENU, body FLU; arrays are copies).

    pos/vel are the body CoM's; acc_w comes from ``plant.derivative()`` under the last command
    (gravity not included); omega_b = E(phi, theta) [phi_dot, theta_dot, psi_dot]; servo =
    [theta_p, theta_r].
    """
    q, qd = plant.q, plant.qd
    qdd = plant.derivative()[8:16]
    phi, theta, psi = q[3:6]
    return TruthSample(t=plant.t, pos_w=q[:3].copy(), vel_w=qd[:3].copy(), acc_w=qdd[:3].copy(),
                       R_wb=rotation_zyx(phi, theta, psi),
                       omega_b=euler_rate_matrix(phi, theta) @ qd[3:6], servo=q[6:8].copy())
