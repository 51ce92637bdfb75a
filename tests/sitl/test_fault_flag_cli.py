"""``coax-sitl --fault``: the flag's parsing, the schedule serve's core gets, the command line
``coax-sim`` passes on, a bad spec (one line, exit 2), and as a process: the scheduled failure
acts on the link and is logged (the log line, the truth-log event, a STATUSTEXT)."""
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from coax_link import failures as F
from coax_link import wire
from coax_model.airframe import load_airframe
from coax_model.samples import GpsSample
from sitl.cli import build_core, build_parser, fault_argv, fault_flags, main
from sitl.fault_schedule import Fault
from sitl.truth_log import TRUTH_FILE, read_truth
from tests.sitl.rawpeer import RawPeer

INSTANCE = 28  # TCP 4588: no other test's

SPECS = ["t=35:servo1:stuck", "t=20:gps:off", "t=40:motor:off", "t=0.30000000000000004:baro:wrong"]
FAULTS = [Fault(0.30000000000000004, F.BARO, F.WRONG, 1), Fault(20.0, F.GPS, F.OFF, 1),
          Fault(35.0, F.SERVO, F.STUCK, 1), Fault(40.0, F.MOTOR, F.OFF, 0)]


def test_serve_takes_repeated_faults_with_or_without_the_subcommand():
    argv = [a for s in SPECS for a in ("--fault", s)]
    assert build_parser().parse_args(["serve", *argv]).fault == SPECS
    assert build_parser().parse_args(["serve"]).fault == []
    assert fault_flags(SPECS) == FAULTS  # sorted by time


def test_serves_core_applies_the_schedule_at_its_sim_time():
    args = build_parser().parse_args(["serve", "--seed", "2", "--fault", "t=0.5:gps:off"])
    core = build_core(load_airframe(), args, fault_flags(args.fault))
    gps = []
    while core.t < 1.0:
        samples, _ = core.sensor_step(want_truth=False)
        gps += [core.t for s in samples if isinstance(s, GpsSample)]
        core.apply(np.zeros(4), False)
        core.advance()
    assert gps and max(gps) < 0.5  # GPS came before the fault, none after it
    assert core.failures.active() == ["SENSOR_GPS OFF"]


def test_the_command_line_passed_on_schedules_the_same_faults():
    argv = fault_argv(FAULTS)
    assert argv[::2] == ["--fault"] * len(FAULTS)
    assert fault_flags(argv[1::2]) == FAULTS  # exact: the times survive as repr


@pytest.mark.parametrize("spec, why", [
    ("gps:off", "expected t=SECONDS:UNIT:TYPE, e.g. t=20:gps:off"),
    ("t=soon:gps:off", "the time 'soon' is not a number of seconds"),
    ("t=1:lidar:off", "unknown unit 'lidar' (one of gyro, accel, mag, baro, gps, battery, motor, servo"),
    ("t=1:gps:broken", "unknown type 'broken' (one of ok, off, stuck, garbage, wrong, slow, delayed, intermittent)"),
    ("t=1:motor1:garbage", "SYSTEM_MOTOR GARBAGE is not simulated (only OK, OFF, STUCK)"),
    ("t=1:servo3:stuck", "SYSTEM_SERVO has no instance 3 (0 = all, 1..2)"),
])
def test_a_bad_spec_is_one_line_naming_it_and_exit_2(capsys, spec, why):
    assert main(["--fault", "t=1:gps:off", "--fault", spec]) == 2  # before any port or instance is taken
    err = capsys.readouterr().err
    assert err.startswith(f"coax-sitl: error: fault {spec!r}: {why}") and err.count("\n") == 1, err


def test_the_help_lists_the_grammar(capsys):
    with pytest.raises(SystemExit):
        main(["serve", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "t=T:UNIT:TYPE" in text and "motor1 / motor2 (upper / lower rotor)" in text
    assert "TYPE: ok, off, stuck, garbage, wrong, slow, delayed, intermittent" in text


SCRIPT = Path(sys.executable).with_name("coax-sitl")
CMD = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "sitl.cli"]


@pytest.mark.slow  # starts coax-sitl
def test_a_scheduled_failure_acts_on_the_link_and_is_logged(tmp_path):
    proc = subprocess.Popen(CMD + ["--instance", str(INSTANCE), "--log-dir", str(tmp_path), "--fault", "t=0.5:gps:off"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        peer = RawPeer(wire.TCP_BASE_PORT + INSTANCE, connect_timeout=60)
        peer.heartbeat()
        gps, texts = [], []
        for _ in range(250):  # 1 s of sim time
            msgs = peer.step(timeout=5)
            t = msgs[-1].time_usec / 1e6
            gps += [t for m in msgs if m.get_msgId() == wire.MSG_HIL_GPS]
            texts += [(m.severity, m.text) for m in msgs if m.get_msgId() == wire.MSG_STATUSTEXT]
            peer.reply(msgs[-1].time_usec)
        peer.close()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    text = "failure injected: gps off at t = 0.500 s"
    assert gps and max(gps) < 0.5
    assert texts == [(mavlink.MAV_SEVERITY_WARNING, text)]
    assert "coax-sitl: scheduled: gps off at t = 0.5 s\n" in err and f"coax-sitl: {text}\n" in err
    assert read_truth(tmp_path / TRUTH_FILE).events == [(0.5, text)]
