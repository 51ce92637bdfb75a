"""Compile the flight stack's kernels before the autopilot connects to the simulator.

numba compiles on first call (or loads its cache); on a fresh machine that takes seconds, and
a simulator free-running until the first HIL_ACTUATOR_CONTROLS would run that far ahead of the
flight stack. So the autopilot first flies a throwaway stack for a moment on synthetic samples
of a vehicle at rest at home (level, heading north, the airframe's Earth field): alignment,
EKF predict and every fusion, the hinge observer, arming, a takeoff leg, the controller, the
actuator failure check (it first runs once airborne: compiling it then stalled the lockstep past
the simulator's reply timeout on a fresh machine) and the telemetry's frame conversions.
"""
from __future__ import annotations

import numpy as np

from autopilot.commander.actuator_check import ActuatorCheck
from autopilot.flight.control.design import ControllerConfig
from autopilot.flight.stack import FlightStack
from autopilot.mavlink.telemetry import paper_to_ned
from coax_model.airframe import Airframe
from coax_model.environment import earth_field_ned_gauss, isa_pressure_pa
from coax_model.frames import Home
from coax_model.samples import BaroSample, GpsSample, ImuSample, MagSample, ServoSample

WARMUP_S = 2.0  # sim seconds: past the EKF's alignment, then a few controller steps in flight


def warm_up(airframe: Airframe, controller: ControllerConfig = ControllerConfig(), home: Home = Home()) -> None:
    """Run a throwaway EKF flight stack for WARMUP_S on synthetic at-rest samples."""
    stack = FlightStack(airframe, controller, estimator="ekf", home=home)
    ekf = stack.estimator
    assert ekf is not None  # estimator="ekf" builds one
    s, g = airframe.sensors, airframe.environment.g
    field = earth_field_ned_gauss(s.mag.declination_deg, s.mag.inclination_deg, s.mag.strength_gauss)
    pressure = isa_pressure_pa(home.alt_m)
    dt = stack.controller.dt
    armed = False
    for k in range(int(round(WARMUP_S / dt))):
        t = k * dt
        stack.handle(ImuSample(t, np.array([0.0, 0.0, -g]), np.zeros(3)))
        stack.handle(ServoSample(t, np.zeros(2)))
        if k % 10 == 0:
            stack.handle(MagSample(t, field))
            stack.handle(BaroSample(t, pressure, 15.0, home.alt_m))
        if k % 25 == 0:
            stack.handle(GpsSample(t, home.lat_deg, home.lon_deg, home.alt_m, np.zeros(3), 3, 0.5, 0.8, 12))
        if not armed and ekf.ready:
            armed = stack.arm(t)[0] and stack.takeoff(t, 1.0)
        stack.step(t)
    paper_to_ned(stack.q, stack.qd)  # the telemetry's conversions (compiled kinematics)
    check, q = ActuatorCheck(airframe, dt=dt), stack.q.copy()
    q[2] = airframe.rest_height + 1.0  # airborne: the check's compiled residual runs
    for k in range(3):
        check.update(k * dt, q, np.zeros(8), np.zeros(4))
