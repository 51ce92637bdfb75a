"""Crash safety: SIGKILL either process of the pair at a seeded random sim time in flight, RUNS
times, each time on the same instance and the same parameter file. After each kill: the
parameter file parses and holds the last value set (atomic writes: autopilot/mavlink/params.py),
autopilot.ulg (pyulog) and gcs.tlog (pymavlink) are readable to within a wall second (RECENT_S) of
the last sim time the GCS saw, and the next pair on the instance starts clean (no stale port or claim;
the first thing each run does). Missions are not persisted (autopilot/mavlink/mission_transfer.py
keeps them in memory), so there is no mission file to check."""
from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest
from pymavlink import mavutil
from pyulog import ULog

from autopilot.mavlink.params import ParamStore
from coax_sim.launcher import Pair
from tests.flight.test_gcs_clients import command, gcs_link, recv

pytestmark = pytest.mark.slow  # starts the SITL processes 21 times

M = mavutil.mavlink
NAN = math.nan
INSTANCE = 47  # no other test's
RUNS = 20
SPEED_FACTOR = 20.0
# the logs reach this close to the last sim time seen: both are flushed every wall second
RECENT_S = 1.0 * SPEED_FACTOR
SIM, AUTOPILOT = 0, 1  # Pair.procs order


def takeoff_alt(run: int) -> float:
    """The MIS_TAKEOFF_ALT run sets (m), so the next run can see that it was kept."""
    return round(1.5 + 0.05 * run, 2)


def fly_and_kill(out, params, run: int, victim: int, after_s: float) -> tuple[float, float]:
    """Start the pair (the restart check), read MIS_TAKEOFF_ALT, set this run's, take off, and
    SIGKILL the victim after_s sim s after the takeoff was accepted (a burst of PARAM_SETs just
    before). (MIS_TAKEOFF_ALT at the start, the last sim time seen, s)."""
    with Pair(out, instance=INSTANCE, speed_factor=SPEED_FACTOR, params_file=params) as pair:
        conn = gcs_link(INSTANCE)
        conn.mav.param_request_read_send(conn.target_system, 1, b"MIS_TAKEOFF_ALT", -1)
        before = recv(conn, "PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value
        assert recv(conn, "SYS_STATUS", timeout=60,
                    cond=lambda m: m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
        assert command(conn, M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, NAN).result == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
        t_kill = recv(conn, "ATTITUDE").time_boot_ms / 1000 + after_s
        seen = 0.0
        while seen < t_kill:
            seen = recv(conn, "ATTITUDE").time_boot_ms / 1000
        for k in range(20):  # the file is rewritten on each: the kill may land in a write
            value = takeoff_alt(run) if k % 2 else takeoff_alt(run) + 0.01
            conn.mav.param_set_send(conn.target_system, 1, b"MIS_TAKEOFF_ALT", value, M.MAV_PARAM_TYPE_REAL32)
        conn.mav.param_set_send(conn.target_system, 1, b"MIS_TAKEOFF_ALT", takeoff_alt(run), M.MAV_PARAM_TYPE_REAL32)
        recv(conn, "PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT"
             and abs(m.param_value - takeoff_alt(run)) < 1e-4)
        while (m := conn.recv_match(type="ATTITUDE", blocking=False)) is not None:
            seen = m.time_boot_ms / 1000
        proc = pair.procs[victim]
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        conn.close()
    return before, seen


def log_problems(out, seen: float) -> list[str]:
    """What is wrong with the logs of a killed run (empty: readable to within RECENT_S of seen)."""
    problems = []
    rows = [d for d in ULog(str(out / "autopilot.ulg")).data_list if d.name == "sensor_combined"]
    t_ulog = rows[0].data["timestamp"][-1] * 1e-6 if rows else 0.0  # none yet: killed in its first wall second
    if t_ulog < seen - RECENT_S:
        problems.append(f"ULog ends at {t_ulog:.2f} s, GCS saw {seen:.2f} s")
    tlog = mavutil.mavlink_connection(str(out / "gcs.tlog"))
    t_tlog = 0.0
    while (m := tlog.recv_match(type="ATTITUDE")) is not None:
        t_tlog = m.time_boot_ms / 1000
    if t_tlog < seen - RECENT_S:
        problems.append(f"tlog ends at {t_tlog:.2f} s, GCS saw {seen:.2f} s")
    return problems


def test_kill_9_either_process_in_flight_leaves_whole_files_and_a_clean_restart(tmp_path):
    rng = np.random.default_rng(14)
    params = tmp_path / "params.json"
    failed: dict[int, list[str]] = {}
    victims = []
    for run in range(RUNS):
        victim, after_s = int(rng.integers(2)), float(rng.uniform(0.5, 5.0))
        victims.append(victim)
        out = tmp_path / f"run{run}"
        before, seen = fly_and_kill(out, params, run, victim, after_s)
        problems = log_problems(out, seen)
        expected = takeoff_alt(run - 1) if run else 2.0  # the previous run's last value, or the default
        if abs(before - expected) > 1e-4:
            problems.append(f"MIS_TAKEOFF_ALT {before} at start, {expected} set last")
        store = ParamStore(path=params)  # parses, every name known, every value in range
        if abs(store["MIS_TAKEOFF_ALT"] - takeoff_alt(run)) > 1e-4:
            problems.append(f"params.json holds MIS_TAKEOFF_ALT {store['MIS_TAKEOFF_ALT']}")
        if problems:
            failed[run] = problems
    with Pair(tmp_path / "restart", instance=INSTANCE, speed_factor=SPEED_FACTOR, params_file=params):
        gcs_link(INSTANCE)  # the last kill left nothing behind either
    stray = sorted(p.name for p in tmp_path.glob(".params.json.*"))  # a write cut by the kill leaves its temp file
    print(f"kill -9: {RUNS - len(failed)} of {RUNS} runs survived (simulator killed {victims.count(SIM)} times, "
          f"autopilot {victims.count(AUTOPILOT)}); stray temp files: {stray}")
    assert not failed, failed
    assert SIM in victims and AUTOPILOT in victims
