"""Logs the processes leave: the autopilot's ULog is flushed every wall second, so killing the
process (SIGKILL, no clean-up) leaves a log readable up to about a second before; the GCS
link's traffic is in gcs.tlog, which pymavlink reads back."""
import os
import signal
import time

import numpy as np
import pytest
from pymavlink import mavutil
from pyulog import ULog

from autopilot.mavlink.messages import GCS_LOCAL_BASE_PORT
from coax_sim.launcher import Pair

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

INSTANCE = 19


def test_killed_autopilot_leaves_a_readable_ulog_and_tlog(tmp_path):
    out = tmp_path / "run"
    with Pair(out, instance=INSTANCE, speed_factor=5.0, params_file=tmp_path / "params.json") as pair:
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{GCS_LOCAL_BASE_PORT + INSTANCE}", source_system=255,
                                          source_component=190)
        conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=20)
        assert hb is not None
        conn.mav.param_request_read_send(hb.get_srcSystem(), 1, b"MIS_TAKEOFF_ALT", -1)
        assert conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=10) is not None
        wall_end = time.monotonic() + 120.0  # a backstop only: the wait is in sim time
        while (m := conn.recv_match(type="ATTITUDE", blocking=True, timeout=5)) is None or m.time_boot_ms < 10_000:
            assert time.monotonic() < wall_end, "the vehicle's clock never reached 10 s"
        time.sleep(1.5)  # > the ULog's flush period (1 s wall): what came before is on disk
        autopilot = pair.procs[1]
        t_kill = time.monotonic()
        os.kill(autopilot.pid, signal.SIGKILL)
        autopilot.wait(10)
        conn.close()
    log = ULog(str(out / "autopilot.ulg"))
    names = {d.name for d in log.data_list}
    assert {"vehicle_local_position", "vehicle_attitude", "sensor_combined", "vehicle_gps_position",
            "vehicle_air_data", "sensor_mag", "estimator_states", "vehicle_status", "coax_state_estimate"} <= names
    assert log.initial_parameters["MIS_TAKEOFF_ALT"] == 2.0
    imu = log.get_dataset("sensor_combined").data
    t_imu = imu["timestamp"] * 1e-6
    assert t_imu[-1] > 5.0  # several sim seconds made it to disk before the kill
    assert np.all(np.diff(t_imu) > 0)
    acc_z = imu["accelerometer_m_s2[2]"]
    assert np.median(acc_z) == np.float32(np.median(acc_z)) and abs(np.median(acc_z) + 9.8) < 0.1  # at rest, FRD
    pos = log.get_dataset("vehicle_local_position").data
    assert np.all(np.abs(pos["z"]) < 0.3)  # on the ground (NED z, m)
    tlog = mavutil.mavlink_connection(str(out / "gcs.tlog"))
    seen, sources = set(), set()
    while (m := tlog.recv_match()) is not None:
        seen.add(m.get_type())
        sources.add(m.get_srcSystem())
        assert m._timestamp <= time.time()
    assert {"HEARTBEAT", "PARAM_REQUEST_READ", "PARAM_VALUE", "ATTITUDE", "SYS_STATUS"} <= seen
    assert {255, INSTANCE + 1} <= sources  # both directions recorded
    assert time.monotonic() - t_kill < 30
