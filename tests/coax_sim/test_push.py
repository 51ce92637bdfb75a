"""``coax-sim fly --push F,T`` and ``runner.fly_pushed``: the push's deviation against the
sampled closed loop's linear model, its zero, where the two flights part, and bad specs."""
import json

import numpy as np
import pytest

from autopilot.flight.control.design import ControllerConfig, actuator_model, design, discretize
from coax_model.airframe import load_airframe
from coax_model.dynamics import mass_matrix_at
from coax_sim.cli import main as coax_sim
from coax_sim.runner import PUSH_DELAY_S, fly_pushed
from coax_sim.scenarios import ScenarioParams

AF = load_airframe()


def linear_peak_deviation(force_n: float, duration_s: float, config: ControllerConfig = ControllerConfig()) -> float:
    """Peak horizontal deviation (m) of the sampled closed loop z+ = (Ad - Bd K) z + g from hover
    under a push: the force's generalized force (F on x: the body CoM's coordinate) through
    M(hover)^-1 into the accelerations, with the rotor lag states, put through the loop's ZOH."""
    d = design(AF, config)
    qdd = np.linalg.solve(mass_matrix_at(np.zeros(8), AF.dynamics_params()), np.eye(8)[0]) * force_n
    G = np.zeros((18, 1))
    G[8:16, 0] = qdd
    A_rotor, _ = actuator_model(d.A, d.B, d.tau_rotor)  # the design's 18 states: rigid body + rotor speeds
    _, Gd = discretize(A_rotor, G, d.dt)
    g = np.zeros(d.Ad.shape[0])
    g[:18] = Gd[:, 0]
    A_cl = d.Ad - d.Bd @ d.K
    z, peak = np.zeros_like(g), 0.0
    for k in range(int(round((duration_s + 10.0) / d.dt))):
        z = A_cl @ z + (g if k * d.dt < duration_s - 1e-9 else 0.0)
        peak = max(peak, float(np.hypot(z[0], z[1])))
    return peak


def test_a_true_state_hover_pushed_deviates_as_the_linear_closed_loop_predicts():
    pushed, free = fly_pushed("hover", 0.3, 5.0, plant_airframe=AF)
    m = pushed.metrics
    start = m["push"]["start_s"]
    assert m["push"] == {"force_n": 0.3, "duration_s": 5.0, "start_s": pytest.approx(pushed.data.tracking[0] + 5.0)}
    expected = linear_peak_deviation(0.3, 5.0)  # 72.3 mm for the default design (flown: 72.2 mm)
    assert 0.05 < expected < 0.10
    assert m["push_peak_dev_m"] == pytest.approx(expected, rel=0.05)
    # the two flights are bit-identical up to the push's first tick (the first at or after its
    # start; a row holds the state at the start of its tick), and part right after it
    n = min(len(pushed.data.t), len(free.data.t))
    k = int(np.searchsorted(pushed.data.t, start - 1e-9))
    np.testing.assert_array_equal(pushed.data.t[:n], free.data.t[:n])
    assert np.array_equal(pushed.data.truth[:k + 1], free.data.truth[:k + 1])
    assert pushed.data.truth[k + 1, 8] > free.data.truth[k + 1, 8]  # pushed east: faster east
    assert m["goal_reached"] and "push_peak_dev_m" not in free.metrics


def test_a_push_of_0_n_deviates_by_exactly_0():
    short = ScenarioParams(hover_time=PUSH_DELAY_S + 2.0)  # the push ends at the landing command
    pushed, _ = fly_pushed("hover", 0.0, 2.0, plant_airframe=AF, params=short)
    assert pushed.metrics["push_peak_dev_m"] == 0.0


def test_coax_sim_fly_push_writes_the_deviation_into_metrics_json(tmp_path, capsys):
    assert coax_sim(["fly", "hover", "--push=-0.5,1", "--hover-time", "7", "--out", str(tmp_path)]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["push"]["force_n"] == -0.5 and m["push"]["duration_s"] == 1.0
    assert m["push_peak_dev_m"] == pytest.approx(linear_peak_deviation(-0.5, 1.0), rel=0.05)
    assert "push -0.5 N east for 1 s" in capsys.readouterr().out


@pytest.mark.parametrize("spec, why", [
    ("0.3", "expected F,T"),
    ("a,b", "F and T must be numbers"),
    ("nan,5", "push force nan N: must be finite"),
    ("0.3,0", "push duration 0.0 s: must be finite and > 0"),
    ("0.3,-1", "push duration -1.0 s: must be finite and > 0"),
    ("-100.5,1", "push force -100.5 N: must be finite and within +-100 N"),
])
def test_a_bad_push_is_one_line_and_exit_2(capsys, tmp_path, spec, why):
    assert coax_sim(["fly", "hover", f"--push={spec}", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"coax-sim: error: --push {spec!r}: ") and why in err
    assert not (tmp_path / "run").exists()  # refused before anything flew


def test_a_push_in_split_mode_is_refused_in_one_line(capsys, tmp_path):
    assert coax_sim(["fly", "hover", "--push", "0.3,5", "--mode", "split", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--push flies in process only" in err
