"""Issue 12, reproduction 3, on the running pair (`coax-sim run`'s Pair): with COAX_EKF_GPS 0
the vehicle has no valid global position, and a takeoff from a GCS is refused with the reason
(the STATUSTEXT), as is arming, and the preflight bit stays clear; nothing flies."""
import json
import math

import pytest
from pymavlink import mavutil

from coax_sim.launcher import Pair
from tests.flight.test_gcs_clients import gcs_link, recv

pytestmark = pytest.mark.slow  # starts the SITL processes

M = mavutil.mavlink
INSTANCE = 33  # away from the other process tests' instances
NAN = math.nan


def test_takeoff_without_gps_aiding_is_refused_with_the_reason(tmp_path):
    params = tmp_path / "params.json"
    params.write_text(json.dumps({"COAX_EKF_GPS": 0}))
    with Pair(tmp_path / "sitl", instance=INSTANCE, speed_factor=5.0, params_file=params):
        conn = gcs_link(INSTANCE)
        sysid = conn.target_system
        recv(conn, "ATTITUDE", timeout=20.0, cond=lambda m: m.time_boot_ms > 4000)  # sim time: the EKF has aligned
        refused = {M.MAV_CMD_NAV_TAKEOFF: ([NAN], "Takeoff denied: no valid global position"),
                   M.MAV_CMD_COMPONENT_ARM_DISARM: ([1.0], "Arming denied: no valid global position")}
        for cmd, (p, why) in refused.items():
            conn.mav.command_long_send(sysid, 1, cmd, 0, *p, *[NAN] * (7 - len(p)))
            assert recv(conn, "COMMAND_ACK", cond=lambda m, c=cmd: m.command == c).result == \
                M.MAV_RESULT_TEMPORARILY_REJECTED
            assert recv(conn, "STATUSTEXT").text == why
        assert not recv(conn, "SYS_STATUS").onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
        assert not recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1).base_mode & 128
