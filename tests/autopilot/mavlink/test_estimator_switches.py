"""COAX_EKF_* switch the EKF's aiding sensors: a switched-off sensor is not fused and leaves the
preflight check; switching it back on fuses it again."""
from autopilot.app.compose import build_vehicle
from autopilot.mavlink.params import ParamStore
from coax_link.wire import quantize_samples
from coax_model.airframe import load_airframe
from sitl.core import SimulatorCore

AF = load_airframe()


def run(core, vehicle, seconds):
    for _ in range(round(seconds / core.period)):
        samples, _ = core.sensor_step(want_truth=False)
        for s in quantize_samples(samples):
            vehicle.stack.handle(s)
        cmd = vehicle.step(core.t)
        core.apply(cmd, vehicle.armed)
        core.advance()


def test_switching_the_magnetometer_off_and_on_after_alignment():
    """(The EKF takes its initial heading from the magnetometer, so it aligns with it on.)"""
    core = SimulatorCore(AF, seed=3, sensors=True)
    params = ParamStore()
    vehicle, _ = build_vehicle(AF, params, estimator="ekf", home=core.home)
    run(core, vehicle, 3.0)
    est = vehicle.stack.estimator
    assert est.ready
    assert params.set("COAX_EKF_MAG", 0) is None
    t_off, gps = core.t, est.ekf.health.gps.fused
    run(core, vehicle, 3.0)  # longer than the mag timeout: a required mag would fail the check
    mag = est.ekf.health.mag
    assert mag.last_sample_t < t_off and est.ekf.health.gps.fused > gps  # no mag sample since, GPS goes on
    fused = mag.fused
    assert est.ready  # the switched-off sensor left the preflight check
    assert params.set("COAX_EKF_MAG", 1) is None
    run(core, vehicle, 1.0)
    assert est.ekf.health.mag.fused > fused and est.ready
