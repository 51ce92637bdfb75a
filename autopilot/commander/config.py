"""The commander's parameters (PX4's names, ``autopilot.parameters.param``) and the land
detector's thresholds (plain fields: no ground station sets them)."""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.parameters import param

COMMANDER, MPC, SYSTEM = "Commander", "Multicopter Position Control", "System"  # QGroundControl's groups, as PX4's


@dataclass(frozen=True)
class CommanderConfig:
    """Arming, auto-disarm, failsafes and landing. Times in s, speeds in m/s, heights in m."""
    disarm_after_land_s: float = param("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s",
                                       "disarm this long after the touchdown of a landing (-1: never)",
                                       group=COMMANDER)
    disarm_preflight_s: float = param("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "s",
                                      "disarm this long after arming without a takeoff (<= 0: never)",
                                      group=COMMANDER)
    offboard_loss_s: float = param("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s",
                                   "offboard setpoints older than this: failsafe, switch to Hold", group=COMMANDER)
    offboard_loss_action: int = param("COM_OBL_RC_ACT", 0, 0, 7, "",
                                      "offboard loss action (0 Position, 3 Return, 4 Land, 5 Hold); "
                                      "the vehicle always holds", group=COMMANDER, inert=True)
    datalink_loss_action: int = param("NAV_DLL_ACT", 0, 0, 6, "",
                                      "data link loss action (0 disabled: a warning, 1 Hold, 2 Return, 3 Land, "
                                      "5 Terminate, 6 Lockdown; 4 as 0)", group=COMMANDER)
    datalink_loss_s: int = param("COM_DL_LOSS_T", 10, 1, 300, "s",
                                 "no GCS HEARTBEAT for this long (sim time, after a first one): data link lost",
                                 group=COMMANDER)
    low_battery_action: int = param("COM_LOW_BAT_ACT", 0, 0, 3, "",
                                    "battery failsafe (0 warning, 2 Land at critical, 3 Return at critical and "
                                    "Land at emergency; 1 Return at both)", group=COMMANDER)
    fail_action_s: float = param("COM_FAIL_ACT_T", 5.0, 0.0, 25.0, "s",
                                 "hold this long before a failsafe's Return or Land (link loss, battery, "
                                 "geofence; 0: at once)", group=COMMANDER)
    rc_in_mode: int = param("COM_RC_IN_MODE", 4, 0, 4, "", "manual control input (4: none, no RC)",
                            group=COMMANDER, inert=True)
    land_speed: float = param("MPC_LAND_SPEED", 0.4, 0.05, 1.0, "m/s", "descent speed of a landing", group=MPC)
    pos_fs_eph_m: float = param("COM_POS_FS_EPH", 5.0, -1.0, 400.0, "m",
                                "horizontal position accuracy a valid global position needs (-1: any); "
                                "lost again beyond 2.5 times it", group=COMMANDER)
    failure_injection: bool = param("SYS_FAILURE_EN", False, 0, 1, "",
                                    "allow MAV_CMD_INJECT_FAILURE (relayed to the simulator; 0: denied)",
                                    group=SYSTEM)
    # land detector: within landed_height_m of the resting height and slower than landed_speed
    landed_height_m: float = 0.03
    landed_speed: float = 0.05
    # outside a landing it must also see low thrust (mean rotor speed command at most this
    # fraction of hover's, PX4's LNDMC_LOW_T_THR) for landed_trigger_s (PX4's LNDMC_TRIG_TIME)
    landed_thrust_frac: float = 0.3
    landed_trigger_s: float = 1.0
    # disarmed (rotors stopped) the vehicle can only be on the ground unless dropped: the check
    # then only has to catch that, and must not trip on the EKF's few-cm height noise
    disarmed_height_m: float = 0.3
    disarmed_speed: float = 0.3
