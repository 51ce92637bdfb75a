"""The MAVLink module's parameters: message signing (MAV_SIGN_CFG, ``autopilot.mavlink.signing``),
and those a ground station reads and nothing in the simulation acts on (inert): the vehicle's
identity, and what QGroundControl's setup pages check before they call the vehicle ready
(nonzero sensor-calibration device ids, board orientation, no camera trigger, no UAVCAN).
The values are PX4 SITL's."""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.parameters import define, param, param_tuple

DEVICE_ID_MAX = (1 << 24) - 1  # PX4's device ids: bus type, bus, address, device type
ROTATION_MAX = 40  # PX4's last enum Rotation entry
MAGS = 4  # CAL_MAG0..3
CALIBRATION = "Sensor Calibration"
SENSORS = "Sensors"


@dataclass(frozen=True)
class MavlinkConfig:
    """Who the vehicle says it is, and whether it signs."""
    sign_cfg: int = param("MAV_SIGN_CFG", 0, 0, 1, "",
                          "MAVLink 2 message signing: 0 off, 1 on every link (sign all sent, drop unsigned and "
                          "badly signed frames but RADIO_STATUS and HEARTBEAT); needs a key (SETUP_SIGNING or "
                          "--signing-key); applies at once", group="MAVLink")
    sys_id: int = param("MAV_SYS_ID", 1, 1, 250, "",
                        "MAVLink system id; the vehicle's is 1 + the --instance of coax-autopilot run, "
                        "whatever this says", group="MAVLink", inert=True)
    autostart: int = param("SYS_AUTOSTART", 4001, 0, 9_999_999, "",
                           "airframe id (4001: PX4's generic quadcopter); nonzero tells QGroundControl the "
                           "airframe is set up; the airframe comes from --airframe", group="System", inert=True)


@dataclass(frozen=True)
class QgcSetupConfig:
    """What QGroundControl's sensor and safety setup pages check: a nonzero device id marks a
    sensor calibrated."""
    accel_id: int = param("CAL_ACC0_ID", 1310988, 0, DEVICE_ID_MAX, "",
                          "accelerometer 0 device id (nonzero: calibrated)", group=CALIBRATION, inert=True)
    gyro_id: int = param("CAL_GYRO0_ID", 1310988, 0, DEVICE_ID_MAX, "",
                         "gyroscope 0 device id (nonzero: calibrated)", group=CALIBRATION, inert=True)
    mag_ids: tuple[int, ...] = param_tuple(*(
        define(f"CAL_MAG{i}_ID", 197388 if i == 0 else 0, 0, DEVICE_ID_MAX, "",
               f"magnetometer {i} device id (nonzero: calibrated; 0: none)", group=CALIBRATION, inert=True)
        for i in range(MAGS)))
    mag_rotations: tuple[int, ...] = param_tuple(*(
        define(f"CAL_MAG{i}_ROT", -1, -1, ROTATION_MAX, "",
               f"magnetometer {i} rotation relative to the board (-1: internal)", group=CALIBRATION, inert=True)
        for i in range(MAGS)))
    board_rotation: int = param("SENS_BOARD_ROT", 0, 0, ROTATION_MAX, "",
                                "board rotation relative to the vehicle (0: none)", group=SENSORS, inert=True)
    board_offsets_deg: tuple[float, ...] = param_tuple(*(
        define(f"SENS_BOARD_{a}_OFF", 0.0, -180.0, 180.0, "deg", f"board {a.lower()} rotation offset",
               group=SENSORS, inert=True) for a in "XYZ"))
    dpres_offset_pa: float = param("SENS_DPRES_OFF", 0.0, -1000.0, 1000.0, "Pa",
                                   "differential pressure sensor offset (there is none)", group=CALIBRATION,
                                   inert=True)
    trigger_mode: int = param("TRIG_MODE", 0, 0, 4, "", "camera trigger mode (0: disabled)",
                              group="Camera trigger", inert=True)
    uavcan: int = param("UAVCAN_ENABLE", 0, 0, 3, "", "UAVCAN (0: disabled)", group="UAVCAN", inert=True)
