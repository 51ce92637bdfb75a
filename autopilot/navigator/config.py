"""The navigator's parameters (PX4's names, ``autopilot.parameters.param``)."""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.parameters import param

MISSION, RETURN, MPC = "Mission", "Return Mode", "Multicopter Position Control"  # QGroundControl's groups


@dataclass(frozen=True)
class NavigatorConfig:
    """Heights in m above home, speeds in m/s, the acceptance radius in m."""
    takeoff_alt_m: float = param("MIS_TAKEOFF_ALT", 2.0, 0.2, 20.0, "m", "takeoff height above home", group=MISSION)
    return_alt_m: float = param("RTL_RETURN_ALT", 3.0, 0.5, 30.0, "m",
                                "return height above home (a higher vehicle returns at its height)", group=RETURN)
    cruise_mps: float = param("MPC_XY_CRUISE", 0.5, 0.05, 3.0, "m/s",
                              "horizontal cruise speed of missions, goto, return and orbit", group=MPC)
    xy_vel_max_mps: float = param("MPC_XY_VEL_MAX", 2.0, 0.1, 5.0, "m/s", "horizontal speed limit (offboard)",
                                  group=MPC)
    climb_max_mps: float = param("MPC_Z_VEL_MAX_UP", 0.5, 0.05, 2.0, "m/s", "maximum climb speed", group=MPC)
    descent_max_mps: float = param("MPC_Z_VEL_MAX_DN", 0.4, 0.05, 2.0, "m/s", "maximum descent speed", group=MPC)
    acceptance_radius_m: float = param("NAV_ACC_RAD", 0.3, 0.05, 10.0, "m", "waypoint acceptance radius",
                                       group=MISSION)
