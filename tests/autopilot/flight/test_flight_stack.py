"""Flight-stack logic without a plant: arming, the transfer leg, landing detection."""
import numpy as np

from autopilot.flight.stack import FlightStack
from autopilot.flight.trajectories import Hover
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
    pos = np.array([stack.plan.reference(t).pos for t in ts])
    assert np.max(np.linalg.norm(np.diff(pos, axis=0), axis=1)) < 0.004 * 0.5 + 1e-9  # <= 0.5 m/s, no jump
    np.testing.assert_allclose(pos[-1], [0.0, 0.0, AF.rest_height + 2.0], atol=1e-12)


def test_arming_needs_the_vehicle_on_the_ground():
    stack = FlightStack(AF)
    q = np.zeros(8)
    q[2] = AF.rest_height + 1.0
    stack.set_truth(q, np.zeros(8))
    ok, why = stack.arm(0.0)
    assert not ok and "ground" in why


def test_a_stop_mid_leg_and_a_new_leg_keep_the_reference_smooth():
    stack = FlightStack(AF)
    nav = stack.plan
    nav.hold(0.0, np.array([0.0, 0.0, 2.0]), 0.0)
    nav.go(0.0, np.array([4.0, 0.0, 2.0]), 1.0, 0.5, 0.5)
    t_rest, pos, _ = nav.stop(3.0)  # mid-leg, moving
    assert t_rest > 3.0 and 0.0 < pos[0] < 4.0
    t_end, p1 = nav.go(4.0, np.array([np.nan, 3.0, np.nan]), 1.0, 0.5, 0.5, yaw1=1.0)  # while braking
    ts = np.arange(0.0, t_end + 1.0, 0.004)
    refs = [nav.reference(t) for t in ts]
    acc = np.array([r.acc for r in refs])
    assert np.max(np.linalg.norm(np.diff(acc, axis=0), axis=1)) < 0.004 * 2.0  # jerk-bounded: no step
    end = refs[-1]
    np.testing.assert_allclose(end.pos, p1, atol=1e-9)
    assert p1[1] == 3.0 and p1[2] == 2.0 and abs(end.yaw - 1.0) < 1e-9 and np.allclose(end.vel, 0.0)
