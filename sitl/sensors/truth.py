"""Ground truth for the sensors, taken from the plant."""
from __future__ import annotations

from coax_model.samples import TruthSample


def truth_from_plant(plant) -> TruthSample:
    """The plant's state now as a TruthSample (W z-up ENU, body FLU; arrays are copies).

    pos/vel/acc_w are the body CoM's (acc_w: d^2 r / dt^2 under the last command, not the specific
    force: the IMU model subtracts gravity); R_wb and
    omega_b come from the plant's quaternion and body rates (no Euler angles: valid at any
    attitude); servo = [theta_p, theta_r].
    """
    q = plant.q
    return TruthSample(t=plant.t, pos_w=q[:3].copy(), vel_w=plant.vel_w, acc_w=plant.acc_w,
                       R_wb=plant.R_wb, omega_b=plant.omega_b, servo=q[6:8].copy())
