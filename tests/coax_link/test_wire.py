"""The codec of the simulator link: units and groups as PX4 reads them, and bit-identity of the
quantize_* helpers with real packed-and-parsed pymavlink messages."""
import math

import numpy as np
import pytest

from coax_link import wire
from coax_model import frames
from coax_model.airframe import load_airframe
from coax_model.frames import Home
from coax_model.samples import BaroSample, BatterySample, GpsSample, ImuSample, MagSample, ServoSample, TruthSample
from sitl.core import SimulatorCore

M = wire.mavlink
AF = load_airframe()
SCALING = wire.ActuatorScaling.from_airframe(AF)


def over_the_wire(msgs):
    """Pack with one MAVLink(None) instance, parse the whole buffer with another."""
    tx, rx = wire.new_mavlink(1, 200), wire.new_mavlink(0, 0)
    parsed = rx.parse_buffer(b"".join(wire.pack(tx, m) for m in msgs))
    assert len(parsed) == len(msgs) and all(p.get_msgId() == m.get_msgId() for p, m in zip(parsed, msgs, strict=True))
    return parsed


def same_bits(a, b) -> bool:
    """Field-by-field bit identity of two samples (floats and arrays compared as bytes)."""
    assert type(a) is type(b)
    for k, va in a.__dict__.items():
        vb = b.__dict__[k]
        if isinstance(va, np.ndarray):
            if va.dtype != vb.dtype or va.shape != vb.shape or va.tobytes() != vb.tobytes():
                return False
        elif isinstance(va, float):
            if not isinstance(vb, float) or np.float64(va).tobytes() != np.float64(vb).tobytes():
                return False
        elif va != vb or type(va) is not type(vb):
            return False
    return True


def random_step(rng, k):
    t = k / 250
    imu = ImuSample(t, rng.normal(0, 5, 3) + [0, 0, -9.81], rng.normal(0, 2, 3))
    out = [imu, ServoSample(t, rng.uniform(-0.5, 0.5, 2))]
    if rng.random() < 0.5:
        p = rng.uniform(80000, 101325)
        out.append(BaroSample(t, p, rng.uniform(-20, 40), rng.uniform(-100, 3000)))
    if rng.random() < 0.5:
        out.append(MagSample(t, rng.normal(0, 0.3, 3)))
    if rng.random() < 0.3:
        out.append(GpsSample(t, 47.397742 + rng.normal(0, 0.01), 8.545594 + rng.normal(0, 0.01),
                             488 + rng.normal(0, 50), rng.normal(0, 5, 3), 3, rng.uniform(0.1, 3),
                             rng.uniform(0.1, 5), int(rng.integers(4, 20))))
    if rng.random() < 0.3:
        out.append(BatterySample(t, rng.uniform(0, 140), rng.uniform(0, 400), rng.uniform(0, 1e5), rng.uniform(0, 1)))
    return out


def test_random_samples_bit_identical_to_parsed_messages():
    rng = np.random.default_rng(5)
    for k in range(400):
        samples = random_step(rng, k)
        decoded = wire.decode_step(over_the_wire(wire.encode_step(samples)))
        quantized = wire.quantize_samples(samples)
        assert len(decoded) == len(quantized) == len(samples)
        for d, q in zip(decoded, quantized, strict=True):
            assert same_bits(d, q), (d, q)


def test_sensor_suite_samples_bit_identical_and_in_suite_order():
    """Real samples from a SimulatorCore, 3 s (GPS fixes and battery included): wire order is GPS,
    servo, battery, HIL_SENSOR; decoded order is the core's; values are quantize_samples' bit for bit."""
    core = SimulatorCore(AF, seed=3)
    n_gps = n_battery = 0
    for _ in range(750):
        samples, _ = core.sensor_step()
        msgs = wire.encode_step(samples)
        assert msgs[-1].get_msgId() == wire.MSG_HIL_SENSOR
        decoded = wire.decode_step(over_the_wire(msgs))
        assert [type(s) for s in decoded] == [type(s) for s in samples]
        for d, q in zip(decoded, wire.quantize_samples(samples), strict=True):
            assert same_bits(d, q)
        n_gps += sum(isinstance(s, GpsSample) for s in samples)
        n_battery += sum(isinstance(s, BatterySample) for s in samples)
        core.apply(np.zeros(4), False)
        core.advance()
    assert n_gps == 28  # due every 25 ticks; the first fix once the 120 ms history exists (tick 50)
    assert n_battery == 30  # every 25 ticks from tick 0


def test_quantization_is_float32_and_integers():
    s = ImuSample(0.004, np.array([0.1, -0.2, -9.81]), np.array([1e-3, 2e-3, -3e-3]))
    q = wire.quantize_imu(s)
    assert np.array_equal(q.accel_frd, s.accel_frd.astype(np.float32).astype(float))
    assert not np.array_equal(q.accel_frd, s.accel_frd)  # 0.1 is not a float32
    g = GpsSample(0.5, 47.39774212345, 8.54559487654, 488.12345, np.array([1.234, -0.006, 0.5]), 3, 0.3, 0.5, 10)
    qg = wire.quantize_gps(g)
    assert qg.lat_deg == 473977421 / 1e7 and qg.lon_deg == 85455949 / 1e7 and qg.alt_m == 488.123
    assert qg.vel_ned.tolist() == [1.23, -0.01, 0.5] and (qg.eph_m, qg.epv_m) == (0.3, 0.5)
    assert [type(x) for x in wire.quantize_samples([g, s])] == [GpsSample, ImuSample]


def test_hil_sensor_units_and_groups():
    t = 0.012
    imu = ImuSample(t, np.array([0.0, 0.0, -9.81]), np.zeros(3))
    baro = BaroSample(t, 95600.0, 11.8, 488.0)
    mag = MagSample(t, np.array([0.2, 0.01, 0.43]))
    m = wire.encode_hil_sensor(imu)
    assert (m.time_usec, m.fields_updated, m.id) == (12000, 7 | 56, 0)
    assert (m.xmag, m.abs_pressure) == (0.0, 0.0)
    m = wire.encode_hil_sensor(imu, mag, baro)
    assert m.fields_updated == 63 | 448 | 6656
    assert m.abs_pressure == pytest.approx(956.0) and m.pressure_alt == pytest.approx(488.0)
    assert m.temperature == pytest.approx(11.8) and m.zacc == pytest.approx(-9.81) and m.diff_pressure == 0
    assert m.xmag == pytest.approx(0.2)
    (p,) = over_the_wire([m])
    out = wire.decode_hil_sensor(p)
    assert [type(s) for s in out] == [ImuSample, BaroSample, MagSample]
    assert out[1].pressure_pa == pytest.approx(95600.0, abs=0.01)
    p.fields_updated = 63 | 512 | 4096  # baro group incomplete: ignored, as PX4 does
    assert [type(s) for s in wire.decode_hil_sensor(p)] == [ImuSample]
    with pytest.raises(ValueError, match="mag sample"):
        wire.encode_hil_sensor(imu, MagSample(0.016, np.zeros(3)))


def test_hil_gps_units():
    g = GpsSample(1.0, 47.3977420, 8.5455940, 488.25, np.array([3.0, 4.0, -0.5]), 3, 0.3, 0.5, 10)
    m = wire.encode_hil_gps(g)
    assert (m.time_usec, m.fix_type, m.lat, m.lon, m.alt) == (1_000_000, 3, 473977420, 85455940, 488250)
    assert (m.eph, m.epv) == (30, 50)  # cm, as PX4 reads them
    assert (m.vel, m.vn, m.ve, m.vd) == (500, 300, 400, -50)  # cm/s
    assert m.cog == round(math.degrees(math.atan2(4, 3)) * 100)  # cdeg
    assert (m.satellites_visible, m.id, m.yaw) == (10, 0, 0)
    still = wire.encode_hil_gps(GpsSample(1.0, 47.0, 8.0, 400.0, np.zeros(3), 3, 1.0, 1.0, 10))
    assert still.cog == 65535 and still.vel == 0
    west = wire.encode_hil_gps(GpsSample(1.0, 47.0, 8.0, 400.0, np.array([0.0, -1.0, 0.0]), 3, 1.0, 1.0, 10))
    assert west.cog == 27000
    huge = wire.encode_hil_gps(GpsSample(1.0, 47.0, 8.0, 400.0, np.array([400.0, 0, 0]), 3, math.inf, 1e9, 10))
    assert (huge.vn, huge.eph, huge.epv) == (32767, 65535, 65534)
    assert math.isnan(wire.decode_hil_gps(huge).eph_m)


def test_servo_encoder_message():
    s = ServoSample(0.008, np.array([0.1, -0.25]))
    m = wire.encode_servo(s)
    assert m.get_msgId() == 250 and m.name == "SERVO_ENC" and m.time_usec == 8000 and m.z == 0.0
    (p,) = over_the_wire([m])
    assert same_bits(wire.decode_servo(p), wire.quantize_servo(s))
    other = wire.mavlink.MAVLink_debug_vect_message(b"OTHER", 8000, 1.0, 2.0, 3.0)
    assert wire.decode_servo(other) is None and wire.decode_message(other) == []


def test_battery_status_units_and_unknowns():
    s = BatterySample(0.1, 12.1234, 11.356, 812.6, 0.8374)
    m = wire.encode_battery(s)
    assert (m.id, m.battery_function, m.type) == (0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO)
    assert m.voltages == [12123] + [65535] * 9  # mV in cell 0, cell voltages unknown
    assert (m.current_battery, m.current_consumed, m.battery_remaining) == (1136, 813, 84)  # cA, mAh, %
    assert (m.temperature, m.energy_consumed) == (32767, -1)  # unknown
    (p,) = over_the_wire([m])
    d = wire.decode_battery(p, 100_000)
    assert same_bits(d, wire.quantize_battery(s))
    assert (d.t, d.voltage_v, d.current_a, d.used_mah, d.remaining) == (0.1, 12.123, 11.36, 813.0, 0.84)
    unknown = wire.encode_battery(BatterySample(0.1, math.nan, math.nan, math.nan, math.nan))
    assert unknown.voltages == [65535] * 10
    assert (unknown.current_battery, unknown.current_consumed, unknown.battery_remaining) == (-1, -1, -1)
    u = wire.decode_battery(unknown, 100_000)
    assert all(math.isnan(x) for x in (u.voltage_v, u.current_a, u.used_mah, u.remaining))
    big = wire.encode_battery(BatterySample(0.1, 67.2, 500.0, 1.0, 1.5))  # 16S: above 65.534 V
    assert big.voltages[:3] == [65534, 1666, 65535] and wire.decode_battery(big, 0).voltage_v == 67.2
    assert (big.current_battery, big.battery_remaining) == (32767, 100)  # clamped
    with pytest.raises(ValueError, match="no time"):
        wire.decode_message(p)


def test_battery_status_belongs_to_its_step():
    imu = ImuSample(0.1, np.array([0.0, 0.0, -9.81]), np.zeros(3))
    bat = BatterySample(0.1, 12.0, 1.0, 2.0, 0.9)
    msgs = wire.encode_step([imu, bat])
    assert [m.get_type() for m in msgs] == ["BATTERY_STATUS", "HIL_SENSOR"]
    assert [type(x) for x in wire.decode_step(over_the_wire(msgs))] == [ImuSample, BatterySample]
    with pytest.raises(ValueError, match="battery sample at t = 0.104"):
        wire.encode_step([imu, BatterySample(0.104, 12.0, 1.0, 2.0, 0.9)])


def test_step_assembler_closes_on_hil_sensor():
    core = SimulatorCore(AF, seed=2)
    asm = wire.StepAssembler()
    for k in range(60):
        samples, _ = core.sensor_step()
        parsed = over_the_wire(wire.encode_step(samples))
        got = [asm.feed(m) for m in parsed]
        assert all(g is None for g in got[:-1]) and got[-1] is not None
        assert [type(s) for s in got[-1]] == [type(s) for s in samples]
        assert asm.time_usec == k * 4000
        core.apply(np.zeros(4), False)
        core.advance()


def test_actuator_controls_mapping_and_bit_identity():
    rng = np.random.default_rng(2)
    for _ in range(300):
        cmd = rng.uniform([-0.8, -0.8, -20, -20], [0.8, 0.8, 120, 120])
        armed = bool(rng.random() < 0.8)
        m = wire.encode_actuator_controls(123456, cmd, SCALING, armed)
        (p,) = over_the_wire([m])
        d = wire.decode_actuator_controls(p, SCALING)
        assert d.cmd.tobytes() == wire.quantize_command(cmd, SCALING, armed).tobytes()
        assert d.armed == armed and d.lockstep and d.time_usec == 123456
        assert p.mode == (129 if armed else 1) and p.flags == 1
        if armed:
            assert p.controls[0] == pytest.approx(cmd[2] / AF.rotor.w_max, rel=1e-6)
            assert p.controls[2] == pytest.approx(cmd[0] / AF.servo.tau_max, rel=1e-6)
        else:
            assert p.controls == [0.0] * 16 and not d.cmd.any()


def test_actuator_clipping_and_nan():
    m = wire.mavlink.MAVLink_hil_actuator_controls_message(4000, [1.5, -0.2, 2.0, -math.inf] + [9.0] * 12, 129, 1)
    d = wire.decode_actuator_controls(m, SCALING)
    assert d.clipped == 4  # controls[4..15] are not used and not counted
    assert d.cmd.tolist() == [AF.servo.tau_max, -AF.servo.tau_max, AF.rotor.w_max, 0.0]
    ok = wire.mavlink.MAVLink_hil_actuator_controls_message(4000, [0.5, 1.0, -1.0, 0.0] + [math.nan] * 12, 129, 1)
    assert wire.decode_actuator_controls(ok, SCALING).clipped == 0
    bad = wire.mavlink.MAVLink_hil_actuator_controls_message(4000, [0.5, 0.5, math.nan, 0.0] + [0.0] * 12, 129, 1)
    d = wire.decode_actuator_controls(bad, SCALING)  # a NaN stays NaN: the plant refuses it (a fault)
    assert d.clipped == 0 and math.isnan(d.cmd[0]) and d.cmd[1:].tolist() == [0.0, 0.5 * AF.rotor.w_max,
                                                                             0.5 * AF.rotor.w_max]
    assert math.isnan(wire.quantize_command([math.nan, 0, 0, 0], SCALING)[0])


def _truth(rng):
    R = frames.R_from_quat(rng.normal(size=4))
    return TruthSample(rng.uniform(0, 100), rng.normal(0, [300, 300, 30]), rng.normal(0, 5, 3),
                       rng.normal(0, 3, 3), R, rng.normal(0, 1, 3), np.zeros(2))


def test_ground_truth_frames_units_and_bit_identity():
    home = Home()
    rng = np.random.default_rng(4)
    for _ in range(100):
        tr = _truth(rng)
        m = wire.encode_ground_truth(tr, home)
        (p,) = over_the_wire([m])
        d, q = wire.decode_ground_truth(p), wire.quantize_ground_truth(tr, home)
        assert same_bits(d, q)
        ned = frames.enu_to_ned(tr.pos_w)
        lat, lon, alt = frames.ned_to_geodetic(ned, home)
        assert (p.lat, p.lon, p.alt) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
        R = frames.R_ned_frd_from_R_wb(tr.R_wb)
        assert np.allclose(frames.R_from_quat(d.quat_ned_frd), R, atol=1e-6)
        assert np.allclose(d.rates_frd, frames.flu_to_frd(tr.omega_b), atol=1e-6)
        assert np.allclose(d.vel_ned, frames.enu_to_ned(tr.vel_w), atol=0.0051)
        assert np.allclose(d.acc_frd, frames.flu_to_frd(tr.R_wb.T @ tr.acc_w), atol=0.00051)  # m/s^2 * 1000


def test_ground_truth_level_facing_east():
    """Paper psi = 0 faces W's x axis (east): NED yaw 90 deg, quaternion [cos45, 0, 0, sin45]."""
    tr = TruthSample(0.0, np.array([0.0, 0.0, 0.1]), np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(2))
    m = wire.encode_ground_truth(tr)
    assert np.allclose(m.attitude_quaternion, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-7)
    assert (m.lat, m.lon, m.alt) == (473977420, 85455940, 488100)
    assert (m.vx, m.xacc, m.true_airspeed) == (0, 0, 0)


def test_fast_geodetic_matches_pymap3d():
    home = Home()
    conv = frames.geodetic_map(home)
    rng = np.random.default_rng(0)
    for ned in rng.normal(size=(300, 3)) * [20000, 20000, 2000]:
        lat, lon, alt = frames.ned_to_geodetic(ned, home)
        la, lo, al = conv(*ned)
        assert abs(la - lat) < 1e-9 and abs(lo - lon) < 1e-9 and abs(al - alt) < 1e-6


def test_set_message_interval_and_heartbeat_encoders():
    c = wire.encode_set_message_interval(115, 5000)
    assert (c.command, c.param1, c.param2) == (511, 115.0, 5000.0)
    h = wire.encode_heartbeat_autopilot()
    assert (h.autopilot, h.base_mode) == (12, 0)
    (p,) = over_the_wire([c])
    assert p.get_msgId() == wire.MSG_COMMAND_LONG


def test_huge_commands_become_inf_and_clip():
    m = wire.encode_actuator_controls(0, [1e40, -1e40, 1e300, 3.0], SCALING, True)
    assert [m.controls[i] for i in (0, 2, 3)] == [math.inf, math.inf, -math.inf]  # w1, tau_p, tau_r
    d = wire.decode_actuator_controls(over_the_wire([m])[0], SCALING)
    assert d.clipped == 3 and d.cmd[:3].tolist() == [AF.servo.tau_max, -AF.servo.tau_max, AF.rotor.w_max]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300, -1e300])
def test_every_step_message_packs_at_any_state(bad):
    """A diverged or frozen state never stops the simulator's encoders: integer fields saturate
    to their wire type (NaN: 0, or the field's unknown), float fields become +-inf or NaN; the
    fast path (step_frames) and pymavlink's give the same bytes."""
    v3 = np.full(3, bad)
    t = 0.2
    samples = [ImuSample(t, v3, v3), ServoSample(t, np.full(2, bad)), BaroSample(t, bad, bad, bad),
               MagSample(t, v3), GpsSample(t, bad, bad, bad, v3, 3, bad, bad, 10),
               BatterySample(t, bad, bad, bad, bad)]
    truth = TruthSample(t, v3, v3, v3, np.full((3, 3), bad), v3, np.full(2, bad))
    msgs = [wire.encode_ground_truth(truth), *wire.encode_step(samples)]
    tx = wire.new_mavlink(1, 200)
    packed = b"".join(wire.pack(tx, m) for m in msgs)
    tx.seq = 0
    assert wire.step_frames(tx, samples, truth) == packed
    parsed = wire.new_mavlink(0, 0).parse_buffer(packed)
    assert [m.get_type() for m in parsed] == ["HIL_STATE_QUATERNION", "HIL_GPS", "DEBUG_VECT", "BATTERY_STATUS",
                                              "HIL_SENSOR"]
    gt, gps = parsed[0], parsed[1]
    if bad != bad:
        assert (gt.lat, gt.vx, gt.xacc, gps.lat, gps.vn, gps.vel, gps.cog, gps.eph) == (0, 0, 0, 0, 0, 0, 65535, 65535)
    else:
        assert abs(gt.vx) >= 32767 and abs(gps.lat) >= 2**31 - 1 and abs(gps.vn) >= 32767


def test_statustext_is_one_chunk_of_50_characters():
    text = "physics stopped: non-finite command [0.1, nan, 0, 0] at t = 0.200 s"
    (p,) = over_the_wire([wire.encode_statustext(M.MAV_SEVERITY_EMERGENCY, text)])
    assert p.get_msgId() == wire.MSG_STATUSTEXT and p.severity == M.MAV_SEVERITY_EMERGENCY
    assert p.text == text[:50] and (p.id, p.chunk_seq) == (0, 0)
