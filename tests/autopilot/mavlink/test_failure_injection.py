"""MAV_CMD_INJECT_FAILURE (420) through the MAVLink module in process: denied while SYS_FAILURE_EN
is 0, UNSUPPORTED with the reason for a failure the simulator does not apply, else ACCEPTED, told,
and relayed to the simulator (here the LinkLoop's core), whose GPS then stops."""
import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import FAILURE_DISABLED
from coax_link import failures
from coax_model.samples import GpsSample
from tests.autopilot.mavlink.linkloop import LinkLoop

M = mavlink
NAN = math.nan


def inject(loop, unit, type_, instance=0.0):
    """Send INJECT_FAILURE, step once (the events go out after the step); (ACK, texts since)."""
    t0 = loop.t
    loop.send(loop.gcs.command_long_encode(1, 1, M.MAV_CMD_INJECT_FAILURE, 0, float(unit), float(type_),
                                           instance, NAN, NAN, NAN, NAN))
    loop.step()
    acks = [m for m in loop.take("COMMAND_ACK", t0 - 1e-9) if m.command == M.MAV_CMD_INJECT_FAILURE]
    assert len(acks) == 1
    texts = [m.text for m in loop.take("STATUSTEXT", t0 - 1e-9)]
    return acks[0], texts


@pytest.fixture
def loop():
    lp = LinkLoop(estimator="ekf", seed=2)
    lp.run(0.5)
    return lp


def test_denied_while_sys_failure_en_is_0(loop):
    assert loop.params["SYS_FAILURE_EN"] == 0  # PX4's default
    ack, texts = inject(loop, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF)
    assert ack.result == M.MAV_RESULT_DENIED
    assert texts == [FAILURE_DISABLED] == ["Failure injection disabled (SYS_FAILURE_EN = 0)"]
    assert not loop.core.failures.any_active


@pytest.mark.parametrize("unit, type_, instance", [
    (M.FAILURE_UNIT_SENSOR_AIRSPEED, M.FAILURE_TYPE_OFF, 0),
    (M.FAILURE_UNIT_SYSTEM_SERVO, M.FAILURE_TYPE_GARBAGE, 1),
    (M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 3),
    (M.FAILURE_UNIT_SENSOR_GPS, NAN, 0),
])
def test_a_failure_the_simulator_does_not_apply_is_unsupported_with_the_reason(loop, unit, type_, instance):
    loop.params.set("SYS_FAILURE_EN", 1)
    ack, texts = inject(loop, unit, type_, instance)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    why = failures.check(int(unit), -1 if math.isnan(type_) else int(type_), int(instance))
    assert why is not None and texts == [why.encode()[:50].decode(errors="ignore")]
    assert not loop.core.failures.any_active


def test_accepted_told_and_relayed_the_gps_stops(loop):
    loop.params.set("SYS_FAILURE_EN", 1)
    ack, texts = inject(loop, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert texts == ["Failure injected: gps off"]
    assert loop.core.failures.active() == ["SENSOR_GPS OFF"]
    core, gps = loop.core, 0
    for _ in range(250):  # 1 s: 10 fixes without the failure
        gps += sum(isinstance(s, GpsSample) for s in core.sensor_step(want_truth=False)[0])
        core.advance()
    assert gps == 0


def test_a_motor_instance_is_named_in_the_text(loop):
    loop.params.set("SYS_FAILURE_EN", 1)
    ack, texts = inject(loop, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_STUCK, 2)
    assert ack.result == M.MAV_RESULT_ACCEPTED and texts == ["Failure injected: motor2 stuck"]
    assert loop.core.failures.active() == ["SYSTEM_MOTOR 2 STUCK"]
