"""The same flight split across the two processes (PX4 simulator protocol, lockstep) and in one
process: identical, because the in-process path quantises exactly as the wire does."""
import socket

import numpy as np

from coax_model.airframe import load_airframe
from coax_sim.runner import fly
from coax_sim.split import fly_split

AF = load_airframe()
INSTANCE = 11  # TCP 4571: away from the protocol tests' ports


def test_split_equals_in_process_bit_for_bit(tmp_path):
    split = fly_split("takeoff", out_dir=tmp_path, estimator="ekf", seed=5, instance=INSTANCE)
    inproc = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=5)
    n = len(split.data.t)
    assert n > 4000 and split.metrics["landed_and_disarmed"]
    for key in ("t", "truth", "estimate", "command", "applied", "reference"):
        assert np.array_equal(getattr(split.data, key), getattr(inproc.data, key)[:n], equal_nan=True), key
    for key in ("rms_pos_err_m", "max_pos_err_m", "ekf_rms_pos_err_m", "gps_rms_horiz_err_m"):
        assert split.metrics[key] == inproc.metrics[key]
    # both processes are gone and the port is free again
    with socket.socket() as s:
        s.bind(("127.0.0.1", 4560 + INSTANCE))
