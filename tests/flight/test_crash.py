"""A crash ends a flight cleanly: in process (the runner stops at the crash and says so in the
result and the metrics) and between the two processes (issue 12, reproduction 6: a forced disarm
at 4 m; the vehicle falls, both processes keep running, the logs say "crash at t = ...")."""
import dataclasses
import math
import re
import time

import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_sim.runner import fly

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

AF = load_airframe()


def test_an_in_process_crash_ends_the_flight_with_the_crash_in_the_result_and_the_ulog(tmp_path):
    """A plant whose feet take 5 cm/s at most: the ordinary touchdown is a crash; flight.ulg (as
    coax-sim fly writes it) holds it as a logged message at its time."""
    from pymavlink.dialects.v20 import common as mavlink
    from pyulog import ULog

    from autopilot.logger.flight_ulog import write_flight

    brittle = AF.replace(contact=dataclasses.replace(AF.contact, crash_speed=0.05))
    r = fly("takeoff", plant_airframe=brittle, autopilot_airframe=AF)
    assert r.crash is not None and r.crash.startswith("crash at t = ") and r.crash.endswith(" m/s (foot)")
    t_crash = float(r.crash.split()[4])
    assert r.data.t[-1] <= t_crash < r.data.t[-1] + 0.004  # it ended in the step of the crash
    assert r.fault is None and np.all(np.isfinite(r.data.truth))
    assert "crashed" in r.metrics["goal_failures"] and not r.metrics["goal_reached"]
    assert [(sev, text) for _, sev, text in r.events] == [(mavlink.MAV_SEVERITY_CRITICAL, r.crash)]
    write_flight(r.data, tmp_path / "flight.ulg", {}, {}, airframe=brittle, texts=r.events)
    logged = [(m.timestamp / 1e6, m.message) for m in ULog(str(tmp_path / "flight.ulg")).logged_messages]
    assert [text for _, text in logged] == [r.crash]
    assert logged[0][0] == pytest.approx(t_crash, abs=1e-3)


def test_a_forced_disarm_at_4_m_is_a_crash_both_processes_survive(tmp_path):
    """Reproduction 6: take off to 4 m, force a disarm (MAV_CMD_COMPONENT_ARM_DISARM p2 = 21196,
    PX4's force); the vehicle falls. The simulator logs the crash and tells the autopilot, which
    logs it and passes it on to the GCS; both keep running (the vehicle lies on the ground)."""
    from pymavlink import mavutil

    from coax_sim.launcher import Pair
    from tests.flight.test_gcs_clients import command, gcs_link, recv

    M = mavutil.mavlink
    instance = 41
    with Pair(tmp_path / "sitl", instance=instance, speed_factor=10.0, params_file=tmp_path / "params.json") as pair:
        conn = gcs_link(instance)
        recv(conn, "SYS_STATUS", timeout=60,
             cond=lambda m: m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
        target_amsl = recv(conn, "GLOBAL_POSITION_INT").alt / 1000 + 4.0
        assert command(conn, M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, math.nan, math.nan, math.nan, target_amsl).result == 0
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        recv(conn, "GLOBAL_POSITION_INT", timeout=60, cond=lambda m: abs(m.alt / 1000 - target_amsl) < 0.3)
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == M.MAV_RESULT_ACCEPTED
        said = recv(conn, "STATUSTEXT", timeout=30, cond=lambda m: m.text.startswith("SIM: crash at t = "))
        assert said.severity == M.MAV_SEVERITY_CRITICAL
        time.sleep(2.0)  # 20 sim s on the ground: both still run, the autopilot still talks
        assert pair.alive()
        recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1 and not m.base_mode & 128)
        conn.close()
    sim_log = (tmp_path / "sitl" / "sitl.log").read_text()
    crash = re.search(r"crash at t = [0-9.]+ s, impact ([0-9.]+) m/s \((\w+)\)", sim_log)
    assert crash is not None and float(crash[1]) > 5.0, sim_log  # a 4 m fall: about 8 m/s
    assert "simulator says at t = " in (tmp_path / "sitl" / "autopilot.log").read_text()
    assert crash[0] in (tmp_path / "sitl" / "autopilot.log").read_text()
    assert "physics stopped" not in sim_log and "Traceback" not in sim_log
