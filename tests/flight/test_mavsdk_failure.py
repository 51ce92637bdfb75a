"""MAVSDK's Failure plugin against the SITL pair (coax-sitl + coax-autopilot, EKF in the loop, speed
factor 10), through gcs_scripts/inject_failure.py: with SYS_FAILURE_EN = 0 an injection is refused
and nothing is applied (DENIED by the vehicle with its STATUSTEXT, or DISABLED by MAVSDK itself if
its own read of SYS_FAILURE_EN, started when the plugin is created, came back first:
docs/failures.md, "From MAVSDK"); after the script sets it to 1, an airspeed failure is UNSUPPORTED
with the vehicle's reason, and GPS off / ok in flight are injected: the vehicle says so
(STATUSTEXT) and the simulator applies and logs them (truth-log events). Deadlines in sim time
(the script's); the subprocess timeout is a wall-clock backstop only."""
import re
import subprocess
import sys

import numpy as np
import pytest
from pymavlink import mavutil

from autopilot.commander.commander import FAILURE_DISABLED
from coax_sim.launcher import Pair
from sitl.truth_log import TRUTH_FILE, read_truth

pytestmark = pytest.mark.slow  # starts the SITL processes and flies

INSTANCE = 27  # no other test's
SPEED_FACTOR = 10.0
EVERY_S = 2.0  # sim s between the GPS off and on


def statustexts(tlog):
    conn = mavutil.mavlink_connection(str(tlog))
    return iter(lambda: conn.recv_match(type="STATUSTEXT"), None)


def inject(pair, *argv):
    cmd = [sys.executable, "-m", "gcs_scripts.inject_failure", "--url", pair.mavsdk_url, *argv]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_the_failure_plugin_is_gated_answered_and_applied(tmp_path):
    sim = tmp_path / "sitl"
    with Pair(sim, instance=INSTANCE, speed_factor=SPEED_FACTOR, params_file=tmp_path / "params.json") as pair:
        off = inject(pair, "--alt", "0", "gps:off")
        on = inject(pair, "--enable", "--alt", "2", "--before", "1", "--every", str(EVERY_S), "--after", "2",
                    "airspeed:off", "gps:off", "gps:ok")
    (answer,) = re.findall(r"inject gps off: (\w+)", off.stdout)
    assert off.returncode == 1 and answer in ("DENIED", "DISABLED"), off.stdout + off.stderr
    assert f"FAILED: not injected: gps off ({answer})" in off.stderr
    denied = [m.text for m in statustexts(sim / "gcs.tlog") if m.text == FAILURE_DISABLED]
    assert len(denied) == (answer == "DENIED")  # the vehicle's reason, sent with its DENIED
    log = on.stdout
    assert on.returncode == 1 and "FAILED: not injected: airspeed off (UNSUPPORTED)" in on.stderr, log
    for line in ("SYS_FAILURE_EN = 1", "inject airspeed off: UNSUPPORTED",
                 "vehicle: SENSOR_AIRSPEED: the vehicle has no airspeed sens",  # STATUSTEXT's 50 bytes
                 "inject gps off: SUCCESS",
                 "vehicle: Failure injected: gps off", "inject gps ok: SUCCESS", "vehicle: Failure injected: gps ok",
                 "landed and disarmed"):
        assert line in log, line
    truth = read_truth(sim / TRUTH_FILE)
    events = [(t, re.sub(r" at t = .*", "", text)) for t, text in truth.events]
    assert [text for _, text in events] == ["failure injected: gps off", "failure injected: gps ok"]  # nothing else
    (t_off, _), (t_ok, _) = events
    # the script's sim-time spacing, plus the round trips; the script reads sim time from the
    # telemetry it receives, whose stamp may lag the step the command lands on by a period (4 ms)
    assert EVERY_S - 0.01 <= t_ok - t_off < EVERY_S + 0.5
    k = int(np.searchsorted(truth.t, t_off))
    assert truth.state[k, 2] - truth.state[0, 2] > 1.5  # injected in flight, near the 2 m of the takeoff


def test_gps_lost_in_the_mavsdk_square_mission_descends_lands_and_disarms_within_60_s(tmp_path):
    """PX4's failsafe CI case on the demo path (`coax-sim fly square --mode split --via mavsdk
    --estimator ekf --fault t=30:gps:off`): the GPS goes off mid-mission; the commander's Descend
    (reported as LAND) takes the mission over, the script sees it, watches the vehicle down and
    fails; the vehicle lands and disarms within 60 s (sim) of the failure, near where it was."""
    from coax_sim.via_mavsdk import fly_via_mavsdk
    from sitl.fault_schedule import parse_faults

    t_fault = 30.0
    m, data = fly_via_mavsdk("square", out_dir=tmp_path, instance=INSTANCE + 3, estimator="ekf",
                             faults=parse_faults([f"t={t_fault}:gps:off"]), say=lambda *_: None)
    script = (tmp_path / "gcs_script.log").read_text()
    assert m["script_exit_code"] == 1 and "left MISSION for LAND" in script and "then it landed and disarmed" in script
    assert m["landed"] and m["disarmed"]
    truth = read_truth(tmp_path / TRUTH_FILE)
    armed_t = truth.t[truth.armed]
    assert t_fault < armed_t[-1] < t_fault + 60.0
    at_fault = truth.state[np.searchsorted(truth.t, t_fault), :2]
    assert np.linalg.norm(truth.state[-1, :2] - at_fault) < 5.0  # Descend: level, no position: it drifts a little


def test_the_mavsdk_hover_in_a_crosswind_holds_and_the_merged_log_has_the_wind(tmp_path):
    """`coax-sim fly hover --mode split --via mavsdk --wind 0,3,0`: the simulator flies the wind,
    the vehicle (its actuator check off: FD_ACT_EN 0, stored before the start, since the check
    does not know the wind) holds and lands, and the merged flight has the wind rows."""
    from autopilot.logger.flight_ulog import read_flight
    from coax_sim.via_mavsdk import fly_via_mavsdk
    from sitl.wind import SteadyWind, WindConfig

    m, data = fly_via_mavsdk("hover", out_dir=tmp_path, instance=31, estimator="ekf",
                             wind=WindConfig(steady=SteadyWind((0.0, 3.0, 0.0))), say=lambda *_: None)
    assert m["script_exit_code"] == 0 and m["landed"] and m["disarmed"]
    assert m["path_max_m"] < 1.5  # within the EKF hover's goal radius
    np.testing.assert_allclose(data.wind[-1], [3.0, 0.0, 0.0])  # W z-up: air moving east
    assert read_flight(tmp_path / "flight.ulg").wind.shape[0] == data.wind.shape[0]
