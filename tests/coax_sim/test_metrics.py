"""The run metrics every flight mode writes: one summary, in one key order, from known series."""
import numpy as np
import pytest

from coax_sim.metrics import run_metrics, tracking_metrics
from coax_sim.runner import FlightData

DT = 0.004


def flight(offset_m: float = 0.1, n: int = 1000) -> FlightData:
    """A flight whose true position sits offset_m east of its reference all along (level)."""
    t = np.arange(n) * DT
    truth, reference = np.zeros((n, 18)), np.zeros((n, 15))
    truth[:, 0] = offset_m
    command = np.zeros((n, 4))
    command[: n // 4, 0] = 1e3  # a quarter of the steps saturate the servo
    phase = np.array(["disarmed"] + ["flying"] * (n - 2) + ["disarmed"])
    return FlightData(t=t, truth=truth, estimate=truth[:, :16].copy(), reference=reference,
                      reference_yaw=np.zeros((n, 3)), q_ref=np.zeros((n, 8)), command=command,
                      applied=command.copy(), phase=phase, tracking=(1.0, 3.0))


def test_tracking_metrics_of_a_constant_offset():
    m = tracking_metrics(flight(0.1), tau_max=0.5)
    assert m["rms_pos_err_m"] == pytest.approx(0.1) and m["max_pos_err_m"] == pytest.approx(0.1)
    assert m["rms_alt_err_m"] == 0.0 and m["rms_att_err_deg"] == 0.0
    assert m["servo_sat_fraction"] == pytest.approx(249 / 998)  # saturated armed steps / armed steps
    assert m["landed_and_disarmed"] and m["tracking_window_s"] == [1.0, 3.0]


def test_run_summary_keys_in_order_inprocess_and_split(airframe):
    data = flight()
    common = dict(scenario="hover", seed=3, feedforward=True, dt=DT, wall_time_s=2.0, sensor_preset="paper")
    truth = run_metrics(data, airframe, estimator="truth", **common)
    assert list(truth)[:7] == ["scenario", "seed", "estimator", "feedforward", "sim_time_s", "wall_time_s", "rtf"]
    assert truth["sim_time_s"] == pytest.approx(4.0) and truth["rtf"] == pytest.approx(2.0)
    assert "sensor_preset" not in truth and "ekf_rms_pos_err_m" not in truth
    split = run_metrics(data, airframe, estimator="ekf", mode="split", **common)
    assert list(split)[:4] == ["scenario", "seed", "estimator", "mode"] and split["mode"] == "split"
    assert split["sensor_preset"] == "paper" and split["ekf_rms_pos_err_m"] == 0.0  # estimate = truth
    assert {k: v for k, v in split.items() if k in truth} == {**truth, "estimator": "ekf"}
