"""The autopilot as a MAVLink vehicle (no ``--scenario``): what runs per lockstep step, and how
the vehicle is put together from the airframe and the parameters.

Per step at sim time t: the sensor samples go to the flight stack (and the MAVLink module,
for GPS_RAW_INT and the battery estimate), the UDP links are read and their messages handled, the vehicle steps, the
module runs its streams, and the queued messages are sent. Everything is in sim time.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from autopilot.commander.commander import Commander
from autopilot.commander.config import CommanderConfig
from autopilot.commander.events import Events
from autopilot.commander.modes import Mode
from autopilot.flight.battery import BatteryConfig, BatteryEstimator
from autopilot.flight.control.design import ControllerConfig, design
from autopilot.flight.stack import FlightStack
from autopilot.flight.state_estimate import AidingConfig
from autopilot.mavlink.link import MavlinkModule
from autopilot.mavlink.params import ParamStore
from autopilot.mavlink.udp import UdpEndpoint
from autopilot.navigator.config import NavigatorConfig
from autopilot.navigator.navigator import Navigator
from autopilot.parameters import Value, configured, declared
from coax_link import wire
from coax_model.airframe import Airframe
from coax_model.frames import Home

CONTROLLER_PARAMS = frozenset(d.name for d in declared(ControllerConfig))  # a change needs a new LQR design
AIDING_PARAMS = frozenset(d.name for d in declared(AidingConfig))
BATTERY_PARAMS = frozenset(d.name for d in declared(BatteryConfig))
COMMANDER_PARAMS = frozenset(d.name for d in declared(CommanderConfig))
NAVIGATOR_PARAMS = frozenset(d.name for d in declared(NavigatorConfig))


def controller_config(params: Mapping[str, Value], base: ControllerConfig = ControllerConfig()) -> ControllerConfig:
    """The controller as the parameters set it (LQR weights, feedforward, integral)."""
    return configured(base, params)


def build_vehicle(airframe: Airframe, params: ParamStore, *, instance: int = 0, estimator: str = "ekf",
                  base: ControllerConfig = ControllerConfig(), home: Home = Home()) -> tuple[Commander, MavlinkModule]:
    """The flight stack, the navigator (missions, modes), the commander that drives them (the
    vehicle's entry point: commands, ``step``) and its MAVLink module. A change of an LQR weight
    or switch redesigns the controller (one whose design fails is refused); the COAX_EKF_*
    switches choose the EKF's aiding sensors; the BAT_* parameters describe the pack to the
    battery estimate; a commander or navigator parameter gives it a new config."""
    stack = FlightStack(airframe, controller_config(params, base), estimator=estimator, home=home)
    events = Events()
    navigator = Navigator(stack, configured(NavigatorConfig, params), home, events)
    commander = Commander(stack, navigator, configured(CommanderConfig, params), events)
    battery = BatteryEstimator(configured(BatteryConfig, params))
    mav = wire.new_mavlink(1 + instance, wire.AUTOPILOT_COMPONENT_ID)
    module = MavlinkModule(commander, params, mav, battery=battery)

    def check(name: str, candidate: Mapping[str, Value]) -> str | None:
        if name in BATTERY_PARAMS:
            return configured(BatteryConfig, candidate).problem()
        if name not in CONTROLLER_PARAMS:
            return None
        try:
            design(airframe, controller_config(candidate, base))
        except Exception as e:  # noqa: BLE001 - any failure of the design refuses the value
            return f"{name}: LQR design fails ({e.__class__.__name__})"
        return None

    def fusion() -> None:
        if stack.estimator is not None:
            stack.estimator.set_fusion(configured(AidingConfig, params))

    def changed(name: str, _value: Value) -> None:
        """A parameter set reaches the module that owns it (the one way a change is applied)."""
        if name in CONTROLLER_PARAMS:
            stack.controller.redesign(airframe, controller_config(params, base))
        elif name in AIDING_PARAMS:
            fusion()
        elif name in BATTERY_PARAMS:
            battery.config = configured(BatteryConfig, params)
        elif name in COMMANDER_PARAMS:
            commander.config = configured(commander.config, params)
        elif name in NAVIGATOR_PARAMS:
            navigator.config = configured(navigator.config, params)

    fusion()

    params.add_validator(check)
    params.subscribe(changed)
    return commander, module


class MavlinkPilot:
    """The vehicle as the lockstep client's pilot, with its UDP links (``endpoints``: link id
    -> UdpEndpoint): per step the links are read and handled, the commander steps, the module
    runs its streams and the queued messages go out. Runs until stopped (``done`` never)."""

    done = False

    def __init__(self, commander: Commander, module: MavlinkModule, endpoints: dict[int, UdpEndpoint]):
        self.commander, self.module, self.endpoints = commander, module, endpoints

    @property
    def mode(self) -> Mode:
        return self.commander.mode

    def step(self, t: float, samples: list) -> np.ndarray:
        module = self.module
        for s in samples:
            module.observe(s)
        for link, ep in self.endpoints.items():
            for msg in ep.receive():
                module.handle(link, msg, t)
        cmd = self.commander.step(t)
        module.update(t, cmd)
        for link, msg in module.drain():
            self.endpoints[link].send(msg)
        return cmd
