"""HIL_SENSOR's IMU groups for a failed gyro or accel (issue 13): a vector not updated in its
tick (NaN, sitl.failures.NOT_UPDATED) clears its fields_updated group and sends zeros; the
receiver turns a cleared group back into NaN, and the ImuSample (the sensor clock) is always
there. quantize_imu is the same, bit for bit, and fastcodec frames are pymavlink's."""
import math

import numpy as np
import pytest

from coax_link import wire
from coax_model.samples import BaroSample, ImuSample, MagSample
from sitl.failures import NOT_UPDATED
from tests.coax_link.test_wire import over_the_wire, same_bits

M = wire.mavlink
T = 0.012
ACCEL, GYRO = np.array([0.1, -0.2, -9.81]), np.array([1e-3, 2e-3, -3e-3])
GONE = np.full(3, NOT_UPDATED)
MAG, BARO = MagSample(T, np.array([0.2, 0.01, 0.43])), BaroSample(T, 95600.0, 11.8, 488.0)


@pytest.mark.parametrize("accel, gyro, groups", [
    (GONE, GYRO, wire.FIELDS_GYRO),
    (ACCEL, GONE, wire.FIELDS_ACCEL),
    (GONE, GONE, 0),
    (np.array([0.1, math.nan, -9.81]), GYRO, wire.FIELDS_GYRO),  # one NaN: the group is not updated
])
def test_a_nan_imu_vector_clears_its_group_and_comes_back_nan(accel, gyro, groups):
    imu = ImuSample(T, accel, gyro)
    m = wire.encode_hil_sensor(imu, MAG, BARO)
    assert m.fields_updated == groups | wire.FIELDS_MAG | wire.FIELDS_BARO
    fields = (m.xacc, m.yacc, m.zacc, m.xgyro, m.ygyro, m.zgyro)
    assert all(math.isfinite(v) for v in fields)  # nothing NaN goes on the wire
    if not groups & wire.FIELDS_ACCEL:
        assert (m.xacc, m.yacc, m.zacc) == (0.0, 0.0, 0.0)
    if not groups & wire.FIELDS_GYRO:
        assert (m.xgyro, m.ygyro, m.zgyro) == (0.0, 0.0, 0.0)
    (parsed,) = over_the_wire([m])
    decoded = wire.decode_hil_sensor(parsed)
    assert [type(s) for s in decoded] == [ImuSample, BaroSample, MagSample]  # the clock stays
    got = decoded[0]
    assert np.isnan(got.accel_frd).all() == (not groups & wire.FIELDS_ACCEL)
    assert np.isnan(got.gyro_frd).all() == (not groups & wire.FIELDS_GYRO)
    assert same_bits(got, wire.quantize_imu(imu))


def test_a_partial_imu_group_is_not_updated():
    """As PX4 takes a sensor only with its whole group: one bit missing, the vector is NaN."""
    (parsed,) = over_the_wire([wire.encode_hil_sensor(ImuSample(T, ACCEL, GYRO))])
    parsed.fields_updated = wire.FIELDS_ACCEL | M.HIL_SENSOR_UPDATED_XGYRO
    (imu,) = wire.decode_hil_sensor(parsed)
    assert np.isfinite(imu.accel_frd).all() and np.isnan(imu.gyro_frd).all()


def test_step_frames_of_a_failed_imu_equal_pymavlink_and_decode_as_quantized():
    samples = [ImuSample(T, GONE, GYRO), BARO]
    mav_fast, mav_ref = wire.new_mavlink(1, 200), wire.new_mavlink(1, 200)
    frames = wire.step_frames(mav_fast, samples)
    assert frames == b"".join(wire.pack(mav_ref, m) for m in wire.encode_step(samples))
    rx = wire.new_mavlink(0, 0, fast=True)
    assembler = wire.StepAssembler()
    out = [assembler.feed(m) for m in rx.parse_buffer(frames)][-1]
    for d, q in zip(out, wire.quantize_samples(samples), strict=True):
        assert same_bits(d, q)
