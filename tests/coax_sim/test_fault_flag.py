"""``coax-sim fly --fault`` in process: a scheduled failure changes the flight from its sim time on
and only then, same seed + same faults = the same flight, a rotor off in hover crashes (metrics,
summary and ULog say so), a bad spec is one line and exit 2."""
import json

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from pyulog import ULog

from coax_model.airframe import load_airframe
from coax_sim.cli import main
from coax_sim.runner import fly
from coax_sim.scenarios import ScenarioParams
from sitl.fault_schedule import parse_faults

AF = load_airframe()
SERIES = ("truth", "estimate", "command", "applied")
SHORT = dict(params=ScenarioParams(hover_time=2.0, settle=0.0), plant_airframe=AF, estimator="ekf", seed=1,
             max_time_s=9.0)  # into the tracking window (from 8.5 s)


def ekf_hover(*specs):
    return fly("hover", faults=parse_faults(specs), **SHORT)


@pytest.fixture(scope="module")
def clean():
    return ekf_hover()


def test_a_fault_changes_the_flight_from_its_time_only(clean):
    faulty = ekf_hover("t=5:baro:wrong")
    before, after = clean.data.t < 5.0, clean.data.t >= 5.0
    assert np.array_equal(clean.data.t, faulty.data.t)
    for key in SERIES:
        a, b = getattr(clean.data, key), getattr(faulty.data, key)
        assert np.array_equal(a[before], b[before]), key
    assert not np.array_equal(clean.data.estimate[after], faulty.data.estimate[after])  # the EKF saw it
    assert faulty.events == [(5.0, mavlink.MAV_SEVERITY_WARNING, "failure injected: baro wrong at t = 5.000 s")]
    assert faulty.metrics["faults"] == [{"failure": "baro wrong", "t_s": 5.0, "applied_t_s": 5.0}]
    assert "faults" not in clean.metrics and clean.events == []


def test_same_seed_and_faults_fly_the_same_flight(clean):
    specs = ("t=3:gps:intermittent", "t=4:baro:garbage")  # the failures' rng draws
    a, b = ekf_hover(*specs), ekf_hover(*specs)
    for key in SERIES:
        assert np.array_equal(getattr(a.data, key), getattr(b.data, key)), key
    assert not np.array_equal(a.data.estimate, clean.data.estimate)


def test_a_rotor_off_in_hover_crashes(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["fly", "hover", "--fault", "t=5:motor1:off", "--fault", "t=900:gps:off", "--out", str(out)]) == 1
    std = capsys.readouterr()
    m = json.loads((out / "metrics.json").read_text())
    assert m["faults"] == [{"failure": "motor1 off", "t_s": 5.0, "applied_t_s": 5.0},
                           {"failure": "gps off", "t_s": 900.0, "applied_t_s": None}]
    assert "crashed" in m["goal_failures"] and m["sim_time_s"] < 7.0  # fell from 2 m within 2 s
    assert "faults: motor1 off at 5.000 s, gps off (t = 900 s: not reached)\n" in std.out
    assert std.err.rstrip().endswith("crashed")
    logged = [(m.timestamp / 1e6, m.log_level_str(), m.message) for m in ULog(str(out / "flight.ulg")).logged_messages]
    assert logged[0] == (5.0, "WARNING", "failure injected: motor1 off at t = 5.000 s")
    assert logged[1][1] == "CRITICAL" and logged[1][2].startswith("crash at t = 5.")


@pytest.mark.parametrize("argv, why", [
    (["fly", "hover", "--fault", "t=20:gps"], "fault 't=20:gps': expected t=SECONDS:UNIT:TYPE, e.g. t=20:gps:off"),
    (["fly", "hover", "--fault", "t=1:servo:garbage"],
     "fault 't=1:servo:garbage': SYSTEM_SERVO GARBAGE is not simulated (only OK, OFF, STUCK)"),
    (["run", "--fault", "t=-1:gps:off"], "fault 't=-1:gps:off': the time must be finite and >= 0 s"),
])
def test_a_bad_fault_is_one_line_and_exit_2(capsys, tmp_path, argv, why):
    assert main([*argv, "--log-dir" if argv[0] == "run" else "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == f"coax-sim: error: {why}\n"
    assert not (tmp_path / "o").exists()  # refused before anything started


def test_run_passes_the_faults_on_to_coax_sitl(monkeypatch, tmp_path):
    import signal

    import coax_sim.launcher

    seen = {}

    class Pair:  # the pair as `run` drives it, without processes
        gcs_url = mavsdk_url = mavproxy_master = ""

        def __init__(self, out, **kw):
            seen.update(kw)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            pass

        def alive(self):
            return False

    monkeypatch.setattr(coax_sim.launcher, "Pair", Pair)
    monkeypatch.setattr(signal, "signal", lambda *a: None)  # keep pytest's handlers
    assert main(["run", "--instance", "29", "--log-dir", str(tmp_path), "--fault", "t=60:motor2:off",
                 "--fault", "t=1.5:servo:stuck"]) == 1  # "a process had exited": the fake's
    assert seen["sim_args"] == ("--fault", "t=1.5:servo:stuck", "--fault", "t=60.0:motor2:off")


def test_fly_via_mavsdk_passes_the_faults_on_to_coax_sitl(monkeypatch, tmp_path):
    import coax_sim.via_mavsdk
    from sitl.fault_schedule import parse_faults

    seen = {}

    class Started(Exception):
        pass

    class Pair:  # records how the pair would be started, then stops the flight
        def __init__(self, out, **kw):
            seen.update(kw)

        def __enter__(self):
            raise Started

        def __exit__(self, *exc):
            pass

    monkeypatch.setattr(coax_sim.via_mavsdk, "Pair", Pair)
    with pytest.raises(Started):
        coax_sim.via_mavsdk.fly_via_mavsdk("square", out_dir=tmp_path, faults=parse_faults(["t=20:gps:off"]))
    assert seen["sim_args"] == ("--fault", "t=20.0:gps:off")
