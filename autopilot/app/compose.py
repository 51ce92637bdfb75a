"""The autopilot as a MAVLink vehicle (no ``--scenario``): what runs per lockstep step, and how
the vehicle is put together from the airframe and the parameters.

Per step at sim time t: the sensor samples go to the flight stack (and the MAVLink module,
for GPS_RAW_INT), the UDP links are read and their messages handled, the vehicle steps, the
module runs its streams, and the queued messages are sent. Everything is in sim time.
"""
from __future__ import annotations

import dataclasses

from autopilot.battery import BatteryConfig
from autopilot.flight.control.design import ControllerConfig, design
from autopilot.flight.stack import FlightStack
from autopilot.mavlink.link import MavlinkModule
from autopilot.mavlink.params import (CONTROLLER_PARAMS, EKF_SWITCH_PARAMS, ParamStore, controller_switches,
                                      estimator_switches, weights_from)
from autopilot.commander.vehicle import Vehicle
from coax_link import wire
from coax_model.airframe import Airframe
from coax_model.frames import Home


def controller_config(params, base: ControllerConfig = ControllerConfig()) -> ControllerConfig:
    """The controller as the parameters set it (LQR weights, feedforward, integral)."""
    return dataclasses.replace(base, weights=weights_from(params), **controller_switches(params))


def build_vehicle(airframe: Airframe, params: ParamStore, *, instance: int = 0, estimator: str = "ekf",
                  base: ControllerConfig = ControllerConfig(), home: Home = Home()) -> tuple[Vehicle, MavlinkModule]:
    """The flight stack, the vehicle (modes, missions) and its MAVLink module. A change of an
    LQR weight or switch redesigns the controller (one whose design fails is refused); the
    COAX_EKF_* switches choose the EKF's aiding sensors."""
    stack = FlightStack(airframe, controller_config(params, base), estimator=estimator, home=home)
    vehicle = Vehicle(stack, params, home)
    battery = BatteryConfig(cells=params["BAT_N_CELLS"], capacity_mah=params["BAT_CAPACITY"],
                            v_charged=params["BAT_V_CHARGED"], v_empty=params["BAT_V_EMPTY"],
                            v_load_drop=params["BAT_V_LOAD_DROP"])  # the pack as the parameters describe it at start
    module = MavlinkModule(vehicle, params, wire.new_mavlink(1 + instance, wire.AUTOPILOT_COMPONENT_ID), battery=battery)

    def check(name: str, candidate) -> str | None:
        if name not in CONTROLLER_PARAMS:
            return None
        try:
            design(airframe, controller_config(candidate, base))
        except Exception as e:  # noqa: BLE001 - any failure of the design refuses the value
            return f"{name}: LQR design fails ({e.__class__.__name__})"
        return None

    def fusion() -> None:
        if stack.estimator is not None:
            stack.estimator.set_fusion(**estimator_switches(params))

    def changed(name: str, _value) -> None:
        if name in CONTROLLER_PARAMS:
            stack.controller.redesign(airframe, controller_config(params, base))
        elif name in EKF_SWITCH_PARAMS.values():
            fusion()

    fusion()

    params.add_validator(check)
    params.subscribe(changed)
    return vehicle, module


class GcsLoop:
    """The vehicle as the lockstep client's pilot, with its UDP links (``endpoints``: link id
    -> UdpEndpoint): per step the links are read and handled, the vehicle steps, the module
    runs its streams and the queued messages go out. Runs until stopped (``done`` never)."""

    done = False

    def __init__(self, vehicle: Vehicle, module: MavlinkModule, endpoints: dict):
        self.vehicle, self.module, self.endpoints = vehicle, module, endpoints

    @property
    def mode(self):
        return self.vehicle.mode

    def step(self, t: float, samples: list):
        module = self.module
        for s in samples:
            module.observe(s)
        for link, ep in self.endpoints.items():
            for msg in ep.receive():
                module.handle(link, msg, t)
        cmd = self.vehicle.step(t)
        module.update(t, cmd)
        for link, msg in module.drain():
            self.endpoints[link].send(msg)
        return cmd
