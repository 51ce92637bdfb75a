"""Issue 12, reproduction 2: `coax-sitl --instance N` + `coax-autopilot run --instance N`, a
takeoff from a ground station, SIGTERM the simulator, start a new one. The autopilot used to say
"simulator back", answer the new simulator's t = 0.. with its old armed hover command (the new
vehicle flipped on the ground and slid away) and then die of struct.error. Now the autopilot
starts a new flight: it reports disarmed and "simulator restarted: new flight", and the new
simulator's truth log shows its vehicle resting on the ground, rotors stopped; both stay up."""
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from pymavlink import mavutil

from autopilot.app.hil_client import RESTARTED
from coax_cli.instance import RUNTIME_ENV
from coax_model.airframe import load_airframe
from coax_sim.launcher import SIM_READY, Pair
from coax_sim.split import _stop
from sitl.truth_log import TRUTH_FILE, read_truth
from tests.flight.test_gcs_clients import command, gcs_link, recv

pytestmark = pytest.mark.slow  # starts the SITL processes

M = mavutil.mavlink
INSTANCE = 54
SPEED = 10.0  # sim time / wall time
NAN = float("nan")


def armed(hb) -> bool:
    return bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def from_autopilot(m) -> bool:
    return m.get_srcComponent() == 1


def test_a_restarted_simulator_is_a_new_disarmed_flight(tmp_path, monkeypatch):
    monkeypatch.setenv(RUNTIME_ENV, str(tmp_path / "claims"))  # the processes' instance claims
    second = tmp_path / "second"
    with Pair(tmp_path / "first", instance=INSTANCE, speed_factor=SPEED, params_file=tmp_path / "params.json") as pair:
        old_sim, autopilot = pair.procs
        conn = gcs_link(INSTANCE)
        recv(conn, "SYS_STATUS", timeout=60,
             cond=lambda m: m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
        assert command(conn, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, NAN).result == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
        recv(conn, "GLOBAL_POSITION_INT", timeout=60, cond=lambda m: m.relative_alt > 1000)  # climbing past 1 m

        old_sim.send_signal(signal.SIGTERM)
        assert old_sim.wait(30) == 0
        second.mkdir()
        log = open(second / "sitl.log", "w")
        new_sim = subprocess.Popen([sys.executable, "-m", "sitl.cli", "serve", "--instance", str(INSTANCE),
                                    "--speed-factor", str(SPEED), "--seed", "1", "--log-dir", str(second)],
                                   stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        try:
            said = recv(conn, "STATUSTEXT", timeout=120, cond=lambda m: "restarted" in m.text)
            assert said.text == RESTARTED and said.severity == M.MAV_SEVERITY_WARNING
            assert not armed(recv(conn, "HEARTBEAT", cond=from_autopilot))
            t0 = recv(conn, "ATTITUDE").time_boot_ms
            recv(conn, "ATTITUDE", timeout=30, cond=lambda m: m.time_boot_ms > t0 + 20_000)  # 20 s of the new flight
            assert not armed(recv(conn, "HEARTBEAT", cond=from_autopilot))
            assert recv(conn, "EXTENDED_SYS_STATE").landed_state == M.MAV_LANDED_STATE_ON_GROUND
            assert autopilot.poll() is None and new_sim.poll() is None  # both alive
        finally:
            _stop(new_sim)
            log.close()
            conn.close()
        assert new_sim.returncode == 0
    assert SIM_READY in (second / "sitl.log").read_text()
    assert "simulator restarted" in (tmp_path / "first" / "autopilot.log").read_text()
    truth = read_truth(second / TRUTH_FILE)
    assert truth.t[-1] > 20.0 and not truth.armed.any()
    rest = load_airframe().rest_height
    assert np.max(np.abs(truth.state[:, 2] - rest)) < 0.01  # the new vehicle never left the ground
    assert np.max(np.abs(truth.state[:, 16:18])) < 1.0  # rotors stay stopped (rad/s)
    assert np.max(np.abs(truth.state[:, 3:5])) < 0.01  # and it stays level (no flip)
