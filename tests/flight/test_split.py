"""The same flight split across the two processes (PX4 simulator protocol, lockstep) and in one
process: identical, because the in-process path quantises exactly as the wire does."""
import socket

import numpy as np
import pytest

from autopilot.flight.control.design import ControllerConfig
from coax_model.airframe import load_airframe
from coax_sim.runner import fly
from coax_sim.scenarios import ScenarioParams
from coax_sim.split import fly_split
from tests.flight import baseline

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

AF = load_airframe()
INSTANCE = 21  # TCP 4581 (and 4582): away from the other tests' instances (test_gcs_flights uses 11-15)
REPEAT_INSTANCE = 40  # TCP 4600


def test_split_equals_in_process_bit_for_bit(tmp_path):
    """Also with a controller that is not the default: it reaches the autopilot process as flags."""
    controller = ControllerConfig(feedforward=False, integral=False)
    split = fly_split("takeoff", out_dir=tmp_path, estimator="ekf", seed=5, instance=INSTANCE, controller=controller)
    inproc = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=5, controller=controller)
    n = len(split.data.t)
    assert n > 4000 and split.metrics["landed_and_disarmed"] and split.metrics["feedforward"] is False
    for key in ("t", "truth", "estimate", "command", "applied", "reference"):
        assert np.array_equal(getattr(split.data, key), getattr(inproc.data, key)[:n], equal_nan=True), key
    for key in ("rms_pos_err_m", "max_pos_err_m", "ekf_rms_pos_err_m", "gps_rms_horiz_err_m"):
        assert split.metrics[key] == inproc.metrics[key]
    # both processes are gone and the port is free again
    with socket.socket() as s:
        s.bind(("127.0.0.1", 4560 + INSTANCE))


def test_split_truth_helix_tracks_on_the_quantised_ground_truth(tmp_path):
    """--estimator truth over the wire flies on HIL_STATE_QUATERNION (+ SERVO_ENC): quantised,
    so not bit-identical to the in-process truth flight, but within a few cm of it."""
    params = ScenarioParams(t_start=8.0, t_end=28.0, period=10.0)
    split = fly_split("helix", out_dir=tmp_path, estimator="truth", params=params, instance=INSTANCE + 1)
    inproc = fly("helix", plant_airframe=AF, estimator="truth", params=params)
    m = split.metrics
    assert m["landed_and_disarmed"] and m["rms_pos_err_m"] <= 0.03 and m["max_pos_err_m"] <= 0.1
    n = min(len(split.data.t), len(inproc.data.t))
    assert n > 0.9 * len(inproc.data.t)
    dev = np.linalg.norm(split.data.truth[:n, :3] - inproc.data.truth[:n, :3], axis=1)
    assert np.sqrt(np.mean(dev**2)) <= 0.03
    # the controller saw the true state to the message's quantisation (not the noisy sensors)
    seen = split.data.estimate[:n, :3] - split.data.truth[:n, :3]
    assert 0 < np.abs(seen).max() <= 0.01
    assert "HIL_STATE_QUATERNION interval set to 4000 us" in (tmp_path / "sitl.log").read_text()


def test_split_truth_flight_is_repeatable(tmp_path):
    """The same split flight on true state twice: bit-identical (baseline.digest). The
    autopilot arms at its first step; the simulator's first step waits for that reply however
    long it takes, so the start does not depend on wall timing."""
    digests = []
    for k in range(2):
        r = fly_split("takeoff", out_dir=tmp_path / str(k), estimator="truth", seed=baseline.SEED,
                      instance=REPEAT_INSTANCE)
        assert r.metrics["landed_and_disarmed"]
        assert "0 free-run" in (tmp_path / str(k) / "sitl.log").read_text()
        digests.append(baseline.digest(r.data))
    assert digests[0] == digests[1]
