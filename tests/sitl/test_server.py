"""The simulator process's link with a raw pymavlink peer as the autopilot: start-up, units and
groups, lockstep order, free-run, clipping / NaN, reconnection, SET_MESSAGE_INTERVAL, UDP, and
a split run bit-identical to the same loop in process."""
import logging
import socket
import time

import numpy as np
import pytest

from coax_link import wire
from sitl.core import SimulatorCore
from tests.sitl.rawpeer import RawPeer
from tests.sitl.simhelpers import AF, INSTANCE, served, truth_rows

PORT = 4560 + INSTANCE


def wait_for(cond, timeout=2.0):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert cond()


def types(msgs):
    return [m.get_type() for m in msgs]


def test_startup_waits_for_heartbeat_then_steps_of_4000_us():
    with served():
        peer = RawPeer(PORT)
        assert peer.quiet_for(0.3)  # nothing before the autopilot's HEARTBEAT
        peer.heartbeat()
        for k in range(40):
            msgs = peer.step()
            hs = msgs[-1]
            assert hs.time_usec == 4000 * k and hs.id == 0
            battery = ["BATTERY_STATUS"] if k % 25 == 0 else []  # 10 Hz, from step 0
            assert types(msgs) in (["HIL_STATE_QUATERNION", "DEBUG_VECT", *battery, "HIL_SENSOR"],
                                   ["HIL_STATE_QUATERNION", "HIL_GPS", "DEBUG_VECT", *battery, "HIL_SENSOR"])
            servo = next(m for m in msgs if m.get_type() == "DEBUG_VECT")
            assert msgs[0].time_usec == hs.time_usec and servo.name == "SERVO_ENC"
            assert servo.time_usec == hs.time_usec
            assert hs.get_srcSystem() == 1 and hs.get_srcComponent() == 200
            peer.reply(hs.time_usec)
        peer.close()


def test_units_groups_and_rates_over_two_seconds():
    with served() as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        hs, gps, bat = [], [], []
        for _ in range(500):
            msgs = peer.step()
            hs.append(msgs[-1])
            gps += [m for m in msgs if m.get_type() == "HIL_GPS"]
            bat += [m for m in msgs if m.get_type() == "BATTERY_STATUS"]
            peer.reply(msgs[-1].time_usec)
        peer.close()
        fields = np.array([m.fields_updated for m in hs])
        assert np.all(fields & 63 == 63)  # accel + gyro every step
        baro = (fields & 6656) == 6656
        mag = (fields & 448) == 448
        assert baro.sum() == 100 and np.all(np.flatnonzero(baro) % 5 == 0)  # 50 Hz, whole group
        assert mag.sum() == 200  # 100 Hz on the 250 Hz clock
        assert np.all((fields & 6656 == 0) | baro) and np.all((fields & 448 == 0) | mag)  # never partial
        assert np.all(fields & 1024 == 0)  # no differential pressure
        m = hs[0]
        assert m.zacc == pytest.approx(-AF.environment.g, abs=0.2) and abs(m.xacc) < 0.2
        assert m.abs_pressure == pytest.approx(955.6, abs=1.0)  # hPa at 488 m
        assert m.pressure_alt == pytest.approx(488.1, abs=0.5) and m.temperature == pytest.approx(11.8, abs=0.1)
        assert np.linalg.norm([m.xmag, m.ymag, m.zmag]) == pytest.approx(AF.sensors.mag.strength_gauss, abs=0.02)
        assert len(gps) == 18  # 10 Hz, first fix after the 120 ms delay
        g = gps[-1]
        assert g.fix_type == 3 and g.satellites_visible == 10 and (g.eph, g.epv) == (30, 50)  # cm
        assert abs(g.lat - 473977420) < 200 and abs(g.lon - 85455940) < 300  # degE7, metres of noise
        assert abs(g.alt - 488_100) < 3000 and abs(g.vn) < 100  # mm, cm/s
        assert len(bat) == 20  # 10 Hz
        b, pack = bat[-1], AF.battery
        assert b.voltages[0] == pytest.approx(pack.cells * pack.v_charged * 1000, abs=20)  # mV, at rest, full
        assert b.voltages[1:] == [65535] * 9  # cell voltages unknown
        assert b.current_battery == round(100 * pack.avionics_w / (pack.cells * pack.v_charged))  # cA, rotors off
        assert (b.current_consumed, b.battery_remaining, b.energy_consumed, b.temperature) == (0, 100, -1, 32767)
        wait_for(lambda: srv.stats["steps"] == 500)
        assert srv.stats["lockstep_steps"] == 500


def test_lockstep_never_sends_the_next_step_before_the_reply():
    with served() as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        t_us = peer.step()[-1].time_usec
        peer.reply(t_us)
        for _ in range(5):
            t_us = peer.step()[-1].time_usec
            assert peer.quiet_for(0.08)  # no reply yet: nothing more comes
            peer.reply(t_us - 4000)  # a stale reply (the previous step's) does not release it
            assert peer.quiet_for(0.05)
            peer.reply(t_us)
        msgs = peer.step()
        assert msgs[-1].time_usec == t_us + 4000
        peer.close()
        assert srv.stats["free_steps"] == 0


def test_a_late_first_reply_still_starts_lockstep_at_the_first_step():
    """The first step waits for its reply (within reply_timeout): its command acts at step 0
    however long the autopilot took, so a flight does not depend on the wall clock."""
    with served(log=True) as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        assert peer.step()[-1].time_usec == 0
        assert peer.quiet_for(0.1)  # 25 free-run slots long: nothing advances
        peer.reply(0, [0.2, 0.2, 0.0, 0.0], armed=True)
        assert peer.step()[-1].time_usec == 4000
        peer.close()
        wait_for(lambda: srv.stats["steps"] == 1)
        assert srv.stats["free_steps"] == 0
        row = truth_rows(srv)
        assert row.armed[0] and row.command[0, 2] == pytest.approx(0.2 * AF.rotor.w_max)


def test_free_run_with_zero_commands_when_the_first_step_gets_no_reply():
    with served(reply_timeout=0.2) as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        t0 = time.monotonic()
        stamps = [peer.step()[-1].time_usec for _ in range(10)]  # never answered
        wall = time.monotonic() - t0
        assert stamps == [4000 * k for k in range(10)]
        assert wall > 0.2 + 0.025  # the grace, then free-run paced at real time (speed factor 0 -> 1x)
        assert srv.stats["free_steps"] >= 9 and not srv.core.armed
        peer.reply(stamps[-1])  # first reply: lockstep from now on
        t_us = peer.step()[-1].time_usec
        assert t_us == stamps[-1] + 4000
        peer.reply(t_us)
        assert peer.step()[-1].time_usec == t_us + 4000  # (it answered the one in flight)
        assert peer.quiet_for(0.1)
        peer.close()


def test_out_of_range_controls_are_clipped(caplog):
    caplog.set_level(logging.INFO, logger="coax_sitl")
    with served() as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        t_us = peer.step()[-1].time_usec
        peer.reply(t_us, [1.5, 0.5, -2.0, 0.25], armed=True)
        t_us = peer.step()[-1].time_usec
        assert srv.core.armed
        assert srv.core.command.tolist() == [-AF.servo.tau_max, 0.25 * AF.servo.tau_max, AF.rotor.w_max,
                                             0.5 * AF.rotor.w_max]
        assert srv.stats["clipped_values"] == 2 and srv.stats["clipped_msgs"] == 1
        peer.reply(t_us, [0.1, 0.1, 0.0, 0.0], armed=False)
        peer.step()
        assert not srv.core.armed and not srv.core.command.any()
        peer.close()
    assert "2 control(s) clipped" in caplog.text


def statustexts(msgs):
    return [(m.severity, m.text) for m in msgs if m.get_type() == "STATUSTEXT"]


def test_a_nan_command_stops_the_physics_and_the_lockstep_goes_on(caplog):
    """The plant refuses the NaN: reported once (log, truth log, STATUSTEXT EMERGENCY); then the
    steps keep coming on the stopped physics, the sensors seeing the vehicle at rest, encoded
    without error; the connection stays up."""
    caplog.set_level(logging.INFO, logger="coax_sitl")
    with served(log=True) as srv:
        x0 = srv.core.state.copy()
        x0[2], x0[11] = 5.0, 1.0  # 5 m up, rolling at 1 rad/s: falling
        srv.core.plant.set_state(x0)
        peer = RawPeer(PORT)
        peer.heartbeat()
        for _ in range(50):
            t_us = peer.step()[-1].time_usec
            peer.reply(t_us, [0.5, 0.5, 0.0, 0.0], armed=True)
        t_us = peer.step()[-1].time_usec
        peer.reply(t_us, [0.5, float("nan"), 0.0, 0.0], armed=True)
        msgs = peer.step()
        texts = statustexts(msgs)
        assert len(texts) == 1 and texts[0][0] == wire.mavlink.MAV_SEVERITY_EMERGENCY
        assert texts[0][1].startswith("physics stopped: non-finite command [")
        frozen = srv.core.state.copy()
        gyro, acc = [], []
        for k in range(1, 300):
            hs = msgs[-1]
            assert hs.time_usec == t_us + 4000 * k  # the clock goes on
            gyro.append([hs.xgyro, hs.ygyro, hs.zgyro])
            acc.append([hs.xacc, hs.yacc, hs.zacc])
            peer.reply(hs.time_usec, [0.5, 0.5, 0.0, 0.0], armed=True)
            msgs = peer.step()
            assert not statustexts(msgs)  # once
        # still rolling when it stopped (the rotor drag of [aero] slows the roll: 0.21 rad/s after 0.2 s)
        assert np.array_equal(srv.core.state, frozen) and np.all(np.isfinite(frozen)) and frozen[11] > 0.1
        # at rest: the gyro reads its bias and noise only, the accelerometer gravity (not free fall)
        assert np.abs(np.mean(gyro, axis=0)).max() < 0.05
        assert np.linalg.norm(np.mean(acc, axis=0)) == pytest.approx(AF.environment.g, abs=0.3)
        peer.close()
        logged = truth_rows(srv)
    assert srv.core.fault is not None and srv.core.fault in caplog.text
    assert [text for _, text in logged.events] == [f"physics stopped: {srv.core.fault}"]
    assert logged.events[0][0] == pytest.approx(t_us / 1e6)


def test_a_crash_is_reported_once_and_the_vehicle_lies_on_the_ground(caplog):
    caplog.set_level(logging.INFO, logger="coax_sitl")
    with served(log=True) as srv:
        x0 = srv.core.state.copy()
        x0[2], x0[3] = 1.0, 3.0  # 1 m up, nearly upside down: it falls onto its rotor
        srv.core.plant.set_state(x0)
        peer = RawPeer(PORT)
        peer.heartbeat()
        texts = []
        for _ in range(750):  # 3 s, disarmed
            msgs = peer.step()
            texts += statustexts(msgs)
            peer.reply(msgs[-1].time_usec)
        peer.close()
        wait_for(lambda: srv.stats["steps"] == 750)
        logged = truth_rows(srv)
    crash = srv.core.plant.crash
    assert crash is not None and crash.part == "rotor" and crash.impact_speed_mps > 2.0
    text = f"crash at t = {crash.t:.3f} s, impact {crash.impact_speed_mps:.1f} m/s ({crash.part})"
    assert texts == [(wire.mavlink.MAV_SEVERITY_CRITICAL, text)]
    assert text in caplog.text and logged.events == [(crash.t, text)]
    assert srv.core.fault is None and np.all(np.isfinite(srv.core.state))
    assert srv.core.state[2] < 0.6 and np.abs(srv.core.state[8:14]).max() < 0.05  # the body lies still, upside down


def test_reconnection_continues_the_same_flight(caplog):
    caplog.set_level(logging.INFO, logger="coax_sitl")
    with served(reply_timeout=0.3) as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        for _ in range(20):
            t_us = peer.step()[-1].time_usec
            peer.reply(t_us, [0.3, 0.3, 0, 0], armed=True)
        t_us = peer.step()[-1].time_usec  # received, never answered: then the autopilot dies
        peer.close()
        wait_for(lambda: srv.stats["holds"] == 1)
        state = srv.core.state.copy()
        time.sleep(0.1)
        assert np.array_equal(srv.core.state, state)  # held
        peer = RawPeer(PORT)
        peer.heartbeat()
        msgs = peer.step()
        assert msgs[-1].time_usec == t_us  # the unanswered step again: sim time continues
        for k in range(1, 10):
            peer.reply(msgs[-1].time_usec, [0.3, 0.3, 0, 0], armed=True)
            msgs = peer.step()
            assert msgs[-1].time_usec == t_us + 4000 * k
        # a silent peer (socket open, no reply) is dropped after reply_timeout
        t_us = msgs[-1].time_usec
        peer.reply(t_us, [0.3, 0.3, 0, 0], armed=True)
        t_us = peer.step()[-1].time_usec
        t0 = time.monotonic()
        with pytest.raises(EOFError):
            peer.recv(2.0)
        assert 0.2 < time.monotonic() - t0 < 1.5
        peer.close()
        peer = RawPeer(PORT)
        peer.heartbeat()
        assert peer.step()[-1].time_usec == t_us
        peer.close()
        assert srv.stats["connections"] == 3 and srv.stats["holds"] >= 2
    assert "autopilot gone (socket closed)" in caplog.text
    assert "no HIL_ACTUATOR_CONTROLS for 0.3 s" in caplog.text


def test_set_message_interval_for_ground_truth():
    with served():
        peer = RawPeer(PORT)
        peer.heartbeat()
        peer.send(wire.encode_set_message_interval(wire.MSG_HIL_STATE_QUATERNION, -1))
        acks = []
        seen = []
        for _ in range(30):
            msgs = peer.step()
            acks += [m for m in msgs if m.get_type() == "COMMAND_ACK"]
            seen.append("HIL_STATE_QUATERNION" in types(msgs))
            peer.reply(msgs[-1].time_usec)
        assert acks and acks[0].command == 511 and acks[0].result == 0
        assert not any(seen[5:])
        peer.send(wire.encode_set_message_interval(wire.MSG_HIL_STATE_QUATERNION, 20000))  # 50 Hz
        counts = []
        for _ in range(60):
            msgs = peer.step()
            counts.append("HIL_STATE_QUATERNION" in types(msgs))
            peer.reply(msgs[-1].time_usec)
        assert sum(counts[5:55]) == 10
        peer.send(wire.encode_set_message_interval(33, 1000))  # no such stream here
        for _ in range(5):
            msgs = peer.step()
            acks += [m for m in msgs if m.get_type() == "COMMAND_ACK"]
            peer.reply(msgs[-1].time_usec)
        assert acks[-1].result == 4
        peer.close()


def test_udp_mode_probes_then_steps():
    probe_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe_sock.bind(("127.0.0.1", 0))
    udp_port = probe_sock.getsockname()[1]
    probe_sock.close()
    with served(udp_port=udp_port) as srv:
        peer = RawPeer(udp_port, udp=True)
        peer.wait_probe()
        peer.heartbeat()
        for k in range(50):
            msgs = peer.step()
            assert msgs[-1].time_usec == 4000 * k
            peer.reply(msgs[-1].time_usec)
        peer.close()
        wait_for(lambda: srv.stats["steps"] == 50)
        assert srv.stats["lockstep_steps"] == 50


def _controller(samples, k):
    """A deterministic stand-in autopilot: PD on the hinge encoders, thrust from the IMU."""
    servo = next(s for s in samples if type(s).__name__ == "ServoSample")
    imu = samples[0]
    armed = k >= 20
    tau = -1.5 * servo.angles - 0.02 * imu.gyro_frd[:2]
    w = 50.0 + 0.5 * (imu.accel_frd[2] + 9.81)
    return np.array([tau[0], tau[1], w, w * 1.01]), armed


def test_split_run_is_bit_identical_to_the_same_loop_in_process():
    """The same stand-in autopilot on decoded wire messages (split) and on quantize_samples /
    quantize_command (in process): identical plant states at every step."""
    scaling = wire.ActuatorScaling.from_airframe(AF)
    n = 300
    core = SimulatorCore(AF, seed=11)
    ref = []
    for k in range(n):
        samples, _ = core.sensor_step()
        cmd, armed = _controller(wire.quantize_samples(samples), k)
        core.apply(wire.quantize_command(cmd, scaling, armed), armed)
        ref.append(core.state.copy())
        core.advance()
    with served(seed=11, log=True, max_time_s=n * 0.004) as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        asm = wire.StepAssembler()
        for k in range(n):
            samples = None
            for m in peer.step():
                samples = asm.feed(m)
            cmd, armed = _controller(samples, k)
            peer.send(wire.encode_actuator_controls(asm.time_usec, cmd, scaling, armed))
        wait_for(lambda: srv.stats["steps"] == n)
        peer.close()
        rows = truth_rows(srv).state
    assert len(rows) == n
    assert np.array_equal(rows, np.array(ref))
    assert np.abs(np.array(ref)[-1, 16:18]).min() > 10  # it really flew the commands



def test_a_truth_log_that_cannot_be_written_is_told_to_the_autopilot_once_and_the_steps_go_on(tmp_path):
    """The disk fills under the truth log: its flusher reports once through ``HilServer.notify``
    (wired as coax-sitl wires it), and the autopilot gets one STATUSTEXT WARNING; the steps go on."""
    import threading

    from sitl.hil_server import HilServer
    from sitl.truth_log import TRUTH_FILE, TruthLog
    from tests.coax_cli.diskfull import fill_disk

    def warn(text: str) -> None:
        srv.notify(wire.mavlink.MAV_SEVERITY_WARNING, text)

    truth_log = TruthLog(tmp_path / TRUTH_FILE, on_write_error=warn)
    srv = HilServer(SimulatorCore(AF, seed=1), instance=INSTANCE, truth_log=truth_log)
    th = threading.Thread(target=srv.serve, daemon=True)
    th.start()
    disk = fill_disk(truth_log, room=0)
    peer = RawPeer(PORT)
    peer.heartbeat()
    texts = []
    for k in range(300):
        msgs = peer.step()
        texts += statustexts(msgs)
        peer.reply(msgs[-1].time_usec)
        if k == 100:
            truth_log.flush()  # what the flusher does each wall second, now
    peer.close()
    srv.stop()
    th.join(5.0)
    truth_log.close()
    assert disk.failed_writes == 1  # warned and stopped at the first failure; later rows dropped
    assert texts == [(wire.mavlink.MAV_SEVERITY_WARNING, "Log sim_truth.bin stopped: No space left on device")]
    assert srv.stats["steps"] >= 299  # the last reply may come after the stop


def test_inject_failure_on_the_link_is_applied_at_the_next_step_and_logged(caplog):
    """COMMAND_LONG INJECT_FAILURE (420) from the autopilot, sent with a step's reply: ACKed,
    applied from the next step (no HIL_GPS after it), a log line and a truth-log event; a failure
    the simulator does not apply is ACKed UNSUPPORTED and changes nothing."""
    caplog.set_level(logging.INFO, logger="coax_sitl.hil_server")
    M = wire.mavlink
    with served(log=True) as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        gps_before, gps_after, acks = 0, 0, []
        for k in range(200):
            msgs = peer.step()
            acks += [m for m in msgs if m.get_type() == "COMMAND_ACK"]
            n_gps = types(msgs).count("HIL_GPS")
            if k <= 100:
                gps_before += n_gps
            else:
                gps_after += n_gps
            if k == 50:
                peer.send(wire.encode_inject_failure(M.FAILURE_UNIT_SENSOR_AIRSPEED, M.FAILURE_TYPE_OFF, 0))
            if k == 100:
                peer.send(wire.encode_inject_failure(M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF, 0))
                t_inject = (msgs[-1].time_usec + srv.core.period_us) / 1e6  # applied at the next step
            peer.reply(msgs[-1].time_usec)
        peer.close()
        rows = truth_rows(srv)
    assert gps_before == 3 and gps_after == 0  # fixes at 0.2, 0.3, 0.4 s; none from 0.404 s to 0.8 s
    assert [(a.command, a.result) for a in acks] == [(420, M.MAV_RESULT_UNSUPPORTED), (420, M.MAV_RESULT_ACCEPTED)]
    assert srv.core.failures.active() == ["SENSOR_GPS OFF"]
    text = f"failure injected: gps off at t = {t_inject:.3f} s"
    assert text in caplog.text and "INJECT_FAILURE refused: SENSOR_AIRSPEED" in caplog.text
    assert [(round(t, 6), e) for t, e in rows.events] == [(t_inject, text)]


def test_a_relayed_wind_parameter_blows_from_the_next_step_and_a_bad_one_is_refused(caplog):
    """PARAM_SET SIH_WIND_N / SIH_WIND_E from the autopilot (a ground station's change, relayed):
    the steady wind's north / east part from the next tick, from still air; an unknown name
    changes nothing and is logged."""
    caplog.set_level(logging.INFO, logger="coax_sitl.hil_server")
    with served(log=False) as srv:
        peer = RawPeer(PORT)
        peer.heartbeat()
        for k in range(60):
            msgs = peer.step()
            if k == 20:
                peer.send(wire.encode_sim_param("SIH_WIND_N", 5.0))
                peer.send(wire.encode_sim_param("SIH_WIND_X", 1.0))
            if k == 30:
                peer.send(wire.encode_sim_param("SIH_WIND_E", -2.0))
            peer.reply(msgs[-1].time_usec)
        peer.close()
    assert srv.core.wind.steady.ned_mps == (5.0, -2.0, 0.0)
    np.testing.assert_allclose(srv.core.plant.air_velocity_w, [-2.0, 5.0, 0.0])  # W is ENU: north is +y
    assert "SIH_WIND_N = 5 at t = " in caplog.text and "unknown simulator parameter 'SIH_WIND_X'" in caplog.text
