"""CI flight tests: the SITL pair (coax-sitl + coax-autopilot, EKF in the loop) at speed factor
10, flown by the MAVSDK gcs_scripts over the API link, judged from the simulator's ground
truth. Every deadline is in sim time (the scripts' and the judge's); the wall-clock limits
are backstops only. Two pairs fly at the same time on different instances."""
from concurrent.futures import ThreadPoolExecutor

import pytest

from coax_sim.scenarios import ScenarioParams
from coax_sim.via_mavsdk import fly_via_mavsdk

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

SPEED_FACTOR = 10.0


def fly(name, tmp_path, instance, params=ScenarioParams()):
    out = tmp_path / f"{name}-{instance}"
    m, _ = fly_via_mavsdk(name, out_dir=out, params=params, instance=instance, speed_factor=SPEED_FACTOR,
                       say=lambda *a: None)
    log = (out / "gcs_script.log").read_text()
    assert m["script_exit_code"] == 0, log[-3000:]
    assert m["landed"] and m["disarmed"], m
    return m


def test_takeoff_and_hover_fly_at_the_same_time_on_two_instances(tmp_path):
    with ThreadPoolExecutor(2) as pool:
        takeoff = pool.submit(fly, "takeoff", tmp_path, 11)
        hover = pool.submit(fly, "hover", tmp_path, 12, ScenarioParams(hover_time=12.0))
        takeoff, hover = takeoff.result(), hover.result()
    assert abs(takeoff["takeoff_alt_err_m"]) < 0.3
    assert abs(hover["takeoff_alt_err_m"]) < 0.3
    assert hover["held_s"] >= 10.0  # held within HOLD_RADIUS_M (0.3 m) of the hover point for 10 s


def test_square_mission_stays_in_its_corridor(tmp_path):
    m = fly("square", tmp_path, 13)
    assert m["time_at_altitude_s"] > 30.0  # four 4 m legs at 0.5 m/s were flown
    assert m["path_max_m"] < 0.5


# Offboard: the script's setpoints reach the vehicle late by the client's wall-clock latency
# (telemetry in, setpoint out: ~10-20 ms) times the speed factor, i.e. 0.1-0.2 s of sim time,
# which at 0.64 m/s is 6-13 cm behind the path; the mission helix has no such lag.
@pytest.mark.parametrize("name, rms_m", [("helix", 0.1), ("offboard_helix", 0.2)])
def test_helix_tracks_its_path(tmp_path, name, rms_m):
    m = fly(name, tmp_path, 14 if name == "helix" else 15)
    assert m["time_at_altitude_s"] > 40.0
    assert m["path_rms_m"] < rms_m
