"""Flight-stack logic without a plant: arming, the transfer leg, landing detection."""
import numpy as np

from autopilot.flight_stack import FlightStack
from autopilot.trajectories import Hover
from coax_model.airframe import load_airframe

AF = load_airframe()


def test_follow_joins_a_path_that_starts_elsewhere_without_a_step():
    stack = FlightStack(AF)
    q = np.zeros(8)
    q[:3] = [0.3, -0.2, AF.rest_height]  # the estimate is off the scripted start
    stack.set_truth(q, np.zeros(8))
    assert stack.arm(0.0)[0] and stack.takeoff(1.0, 2.0)
    t_up = 1.0 + 10.0
    stack.follow(t_up, Hover([0.0, 0.0, AF.rest_height + 2.0]))
    ts = np.arange(0.0, 30.0, 0.004)
    pos = np.array([stack.navigator.reference(t).pos for t in ts])
    assert np.max(np.linalg.norm(np.diff(pos, axis=0), axis=1)) < 0.004 * 0.5 + 1e-9  # <= 0.5 m/s, no jump
    np.testing.assert_allclose(pos[-1], [0.0, 0.0, AF.rest_height + 2.0], atol=1e-12)


def test_arming_needs_the_vehicle_on_the_ground():
    stack = FlightStack(AF)
    q = np.zeros(8)
    q[2] = AF.rest_height + 1.0
    stack.set_truth(q, np.zeros(8))
    ok, why = stack.arm(0.0)
    assert not ok and "ground" in why
