"""A crash is a crash: the contact hull, the crash record, and a plant that stops on a
non-finite command or state instead of integrating NaN."""
import csv
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import Aero, load_airframe
from sitl.cli import main
from sitl.open_loop import OUTPUT_COLUMNS
from sitl.plant import Crash, Plant, PlantOptions, contact_points

AF = load_airframe().replace(aero=Aero())  # the paper's rigid model: no aerodynamic force
HULL_HALF = min(abs(c) for pt in AF.contact.hull for c in pt)  # the hull's smallest half-extent, m
SAG = AF.total_mass * AF.environment.g / AF.contact.stiffness  # the whole weight on one point, m


def released(z, vz=0.0, **angles):
    """A plant on the ground with the vehicle at height z (m), falling at vz (m/s), at angles."""
    plant = Plant(AF)
    X = plant.state.copy()
    X[2], X[10] = z, vz
    for name, value in angles.items():
        X[("phi", "theta", "psi").index(name) + 3] = value
    plant.set_state(X)
    return plant


def point_heights(plant):
    """Heights (m) of every contact point."""
    return plant.q[2] + contact_points(AF, *plant.q[6:8]) @ plant.R_wb[2]


def test_a_landing_at_land_speed_is_not_a_crash():
    plant = released(AF.rest_height + 0.02, vz=-0.7)
    plant.step(np.zeros(4), 2000)
    assert plant.crash is None
    assert plant.q[2] == pytest.approx(AF.rest_height, abs=2e-3)


def test_a_hard_landing_is_a_foot_crash_with_its_impact_speed():
    plant = released(AF.rest_height + 0.2, vz=-3.0)
    v_touch = np.sqrt(3.0**2 + 2 * AF.environment.g * 0.2)  # free fall to touch-down
    t_touch = (v_touch - 3.0) / AF.environment.g
    plant.step(np.zeros(4), 1000)
    assert plant.crash == Crash(t=pytest.approx(t_touch, abs=2e-3), impact_speed_mps=pytest.approx(v_touch, rel=0.01),
                                part="foot")
    first = plant.crash
    plant.set_state(released(1.0, theta=np.pi).state)  # a second crash does not replace the first
    plant.step(np.zeros(4), 2000)
    assert plant.crash is first


@pytest.mark.parametrize("angles", [{"theta": np.pi}, {"phi": np.pi}, {"phi": 0.5, "theta": 2.0}])
def test_released_upside_down_it_falls_and_lies_on_the_ground(angles):
    """Before the hull, upside down the CoM came to rest 10 cm under the ground."""
    plant = released(0.8, **angles)
    plant.step(np.zeros(4), 20_000)
    assert plant.fault is None and np.all(np.isfinite(plant.state))
    assert plant.crash is not None and plant.crash.part == "rotor"  # the rotor disc touches first
    assert plant.q[2] >= HULL_HALF - SAG
    assert point_heights(plant).min() > -SAG  # nothing sunk into the ground
    assert np.linalg.norm(plant.vel_w) < 0.01 and np.linalg.norm(plant.omega_b) < 0.05  # at rest


@pytest.mark.parametrize("angles", [(np.pi, 0.0, 0.3, -0.2), (2.0, 0.5, 0.0, 0.0)])
def test_the_contact_spring_is_conservative_through_the_hinges(angles):
    """Without damping, friction and stops, a bounce on the rotor rim (whose spring also acts
    on the hinges) gives back the energy it took, to RK4's error at the contact's kink."""
    af = AF.replace(contact=dataclasses.replace(AF.contact, damping=0.0, friction=0.0),
                    servo=dataclasses.replace(AF.servo, limit_pitch=3.0, limit_roll=3.0))
    plant = Plant(af)
    X = plant.state.copy()
    X[2], (X[4], X[3], X[6], X[7]) = 0.8, angles
    plant.set_state(X)
    E0, touched = plant.energy(), False
    for _ in range(1000):
        plant.step(np.zeros(4))
        below = (plant.q[2] + contact_points(af, *plant.q[6:8]) @ plant.R_wb[2]).min() < 0.0
        if touched and not below:
            break
        touched |= below
    assert touched and not below and plant.crash.part == "rotor"
    assert abs(plant.energy() - E0) / E0 < 1e-3


def test_reproduction_open_loop_at_90_deg_pitch_falls_and_lies_on_the_ground(tmp_path, capsys):
    """Issue 12, reproduction 1: `coax-sitl open-loop --inputs zero.csv --x0 theta=1.5707963`
    gave all-NaN output with exit 0."""
    f = tmp_path / "zero.csv"
    f.write_text("t,tau_p,tau_r,w1,w2\n0,0,0,0,0\n1,0,0,0,0\n")
    out = tmp_path / "out.csv"
    assert main(["open-loop", "--inputs", str(f), "--x0", "theta=1.5707963", "--out", str(out)]) == 0
    rows = list(csv.reader(out.open()))
    arr = np.array(rows[1:], float)
    assert len(arr) == 1001 and np.all(np.isfinite(arr))
    i = OUTPUT_COLUMNS.index
    last = arr[-1]
    assert HULL_HALF - SAG <= last[i("z")] < 0.3  # on the ground, not under it
    assert np.linalg.norm(last[[i("x_dot"), i("y_dot"), i("z_dot")]]) < 0.01  # lying still
    assert abs(last[i("theta")]) > 1.0  # on its side, not back on its feet


def test_a_non_finite_command_stops_the_plant_and_says_what_and_when():
    plant = Plant(AF)
    plant.step([0.0, 0.0, 53.2, 53.2], 10)
    X, t = plant.state.copy(), plant.t
    plant.step([np.nan, 0.0, 53.2, 53.2])
    assert plant.fault == "non-finite command [nan, 0, 53.2, 53.2] at t = 0.010 s"
    np.testing.assert_array_equal(plant.state, X)
    assert plant.t == t
    plant.step([0.0, 0.0, 53.2, 53.2], 10)  # a stopped plant stays stopped
    np.testing.assert_array_equal(plant.state, X)
    assert plant.t == t and plant.applied_inputs()[2] == X[16]


def test_a_step_with_a_non_finite_result_is_undone():
    plant = Plant(AF, PlantOptions(ideal_actuators=True))
    plant.step([0.0, 0.0, 10.0, 10.0], 5)
    X = plant.state.copy()
    plant.step([0.0, 0.0, 1e200, 10.0], 3)  # thrust kf w^2 overflows to inf
    assert plant.fault == "non-finite state after the step at t = 0.005 s"
    np.testing.assert_array_equal(plant.state, X)
    assert plant.t == pytest.approx(0.005)
