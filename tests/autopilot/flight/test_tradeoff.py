"""The linear loop model of the trade-off (docs/control.md, "Designed for the estimate") against
flown EKF flights: driven by the errors a flight's EKF made, it gives the tilt and path error
that flight flew; pushed, the deviation the pushed flight showed."""
import numpy as np
import pytest

from autopilot.flight.control.design import design, preset
from autopilot.flight.control.tradeoff import error_response, push_peak_m
from coax_model.airframe import load_airframe
from coax_sim.runner import fly, fly_pushed

pytestmark = pytest.mark.slow  # flies whole scenarios

AF = load_airframe()


@pytest.mark.parametrize("controller", ["default", "paper"])
def test_the_linear_loop_driven_by_the_logged_ekf_errors_flies_as_the_square_flew(controller):
    cfg = preset(controller)
    r = fly("square", plant_airframe=AF, controller=cfg, estimator="ekf", seed=2)
    d = r.data
    k = (d.t >= d.tracking[0]) & (d.t <= d.tracking[1])
    e = d.estimate[k] - d.truth[k, :16]
    model = error_response(design(AF, cfg), cfg.xy_filter_tau_s, e[:, :2], e[:, 8:10])
    path = np.sqrt(np.mean(np.sum((d.truth[k, :2] - d.reference[k, :2]) ** 2, axis=1)))
    assert model.tilt_rms_deg == pytest.approx(r.metrics["rms_tilt_jitter_deg"], rel=0.1)
    assert model.path_rms_m == pytest.approx(path, rel=0.1)


def test_the_linear_push_response_is_the_flown_one_on_the_ekf():
    cfg = preset("default")
    pushed, _ = fly_pushed("hover", 0.3, 5.0, plant_airframe=AF, controller=cfg, estimator="ekf", seed=0)
    assert push_peak_m(design(AF, cfg), AF, cfg.xy_filter_tau_s) == pytest.approx(
        pushed.metrics["push_peak_dev_m"], rel=0.1)
    assert pushed.metrics["push_peak_dev_m"] <= 0.09  # the bound (mean over seeds 0-7: benchmarks/)


def test_the_wobble_is_gone_on_the_ekf_square_and_the_path_stays():
    """The paper's weights swing roll and pitch by about 2 deg RMS at ~0.8 Hz on the EKF; the
    default holds a third of that, on nearly the same path."""
    paper = fly("square", plant_airframe=AF, controller=preset("paper"), estimator="ekf", seed=0).metrics
    ours = fly("square", plant_airframe=AF, estimator="ekf", seed=0).metrics
    assert paper["rms_tilt_jitter_deg"] > 1.8 and ours["rms_tilt_jitter_deg"] < paper["rms_tilt_jitter_deg"] / 2.5
    assert ours["rms_att_err_deg"] <= 0.8 and ours["rms_pos_err_m"] <= paper["rms_pos_err_m"] + 0.01
    assert ours["landed_and_disarmed"]
