"""The autopilot as a MAVLink vehicle (no ``--scenario``): what runs per lockstep step, and how
the vehicle is put together from the airframe and the parameters.

Per step at sim time t: the sensor samples go to the flight stack (and the MAVLink module,
for GPS_RAW_INT and the battery estimate), the UDP links are read and their messages handled, the vehicle steps, the
module runs its streams, and the queued messages are sent. Everything is in sim time.

A restarted simulator (``hil_client``) asks for a new flight: ``Vehicle.new_flight`` builds the
flight's parts afresh from the parameters and hands them to the same MAVLink module, whose
links, parameters and stored missions stay.
"""
from __future__ import annotations

import queue
from collections.abc import Mapping

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.sim_params import SIM_PARAMS
from autopilot.commander.actuator_check import ActuatorCheck, ActuatorCheckConfig
from autopilot.commander.commander import Commander
from autopilot.commander.config import CommanderConfig
from autopilot.commander.events import Events
from autopilot.commander.failsafe import FailsafeFlags
from autopilot.commander.modes import Mode
from autopilot.flight.battery import BatteryConfig, BatteryEstimator
from autopilot.flight.control.design import ControllerConfig, design
from autopilot.flight.stack import FlightStack
from autopilot.flight.state_estimate import AidingConfig
from autopilot.mavlink.link import GCS, MavlinkModule
from autopilot.mavlink.params import ParamStore
from autopilot.mavlink.udp import UdpEndpoint
from autopilot.navigator.config import NavigatorConfig
from autopilot.navigator.geofence import GeofenceConfig
from autopilot.navigator.navigator import Navigator
from autopilot.parameters import Value, configured, declared
from coax_link import wire
from coax_model.airframe import Airframe
from coax_model.frames import Home

M = mavlink
CONTROLLER_PARAMS = frozenset(d.name for d in declared(ControllerConfig))  # a change needs a new LQR design
AIDING_PARAMS = frozenset(d.name for d in declared(AidingConfig))
BATTERY_PARAMS = frozenset(d.name for d in declared(BatteryConfig))
COMMANDER_PARAMS = frozenset(d.name for d in declared(CommanderConfig))
NAVIGATOR_PARAMS = frozenset(d.name for d in declared(NavigatorConfig))
GEOFENCE_PARAMS = frozenset(d.name for d in declared(GeofenceConfig))
ACTUATOR_PARAMS = frozenset(d.name for d in declared(ActuatorCheckConfig))


def controller_config(params: Mapping[str, Value], base: ControllerConfig = ControllerConfig()) -> ControllerConfig:
    """The controller as the parameters set it (LQR weights, feedforward, integral)."""
    return configured(base, params)


class Vehicle:
    """The MAVLink vehicle: the flight stack, the navigator (missions, modes) and the commander
    that drives them (``commander``: the entry point for commands and ``step``), the battery
    estimate, and the MAVLink module serving them (``module``). A change of an LQR weight or
    switch redesigns the controller (one whose design fails is refused); the COAX_EKF_* switches
    choose the EKF's aiding sensors; the BAT_* parameters describe the pack to the battery
    estimate; a commander, navigator, geofence or failure detector parameter gives it a new
    config. ``new_flight`` builds the flight's parts afresh (a restarted simulator)."""

    def __init__(self, airframe: Airframe, params: ParamStore, *, instance: int = 0, estimator: str = "ekf",
                 base: ControllerConfig = ControllerConfig(), home: Home = Home()):
        self.airframe, self.params, self.estimator, self.base, self.home = airframe, params, estimator, base, home
        self.commander, self.battery = self._flight()
        mav = wire.new_mavlink(1 + instance, wire.AUTOPILOT_COMPONENT_ID)
        self.module = MavlinkModule(self.commander, params, mav, battery=self.battery)
        self._sim_params: list[tuple[str, float]] = []  # set, not yet relayed to the simulator
        params.add_validator(self._check)
        params.subscribe(self._changed)

    @property
    def stack(self) -> FlightStack:
        return self.commander.stack

    def _flight(self) -> tuple[Commander, BatteryEstimator]:
        """A flight's parts as the parameters set them: disarmed, the estimator not aligned."""
        params = self.params
        stack = FlightStack(self.airframe, controller_config(params, self.base), estimator=self.estimator,
                            home=self.home)
        if stack.estimator is not None:
            stack.estimator.set_fusion(configured(AidingConfig, params))
        events = Events()
        navigator = Navigator(stack, configured(NavigatorConfig, params), self.home, events,
                              configured(GeofenceConfig, params))
        battery = BatteryEstimator(configured(BatteryConfig, params))  # the module feeds it, the commander watches it
        check = ActuatorCheck(self.airframe, configured(ActuatorCheckConfig, params), dt=stack.controller.dt)
        commander = Commander(stack, navigator, configured(CommanderConfig, params), events, battery, check)
        return commander, battery

    def take_sim_params(self) -> list[tuple[str, float]]:
        """The simulator's parameters (``sim_params``) set since the last call, in order."""
        out, self._sim_params = self._sim_params, []
        return out

    def new_flight(self) -> Commander:
        """A new flight: the flight stack (estimator, arming, controller), navigator, commander and
        battery estimate built afresh from the parameters; the parameter store, the MAVLink module
        (links, streams) and the stored missions stay, and the mission goes to the new commander."""
        self.commander, self.battery = self._flight()
        self.module.attach(self.commander, self.battery)
        return self.commander

    def _check(self, name: str, candidate: Mapping[str, Value]) -> str | None:
        if name in BATTERY_PARAMS:
            return configured(BatteryConfig, candidate).problem()
        if name not in CONTROLLER_PARAMS:
            return None
        try:
            design(self.airframe, controller_config(candidate, self.base))
        except Exception as e:  # noqa: BLE001 - any failure of the design refuses the value
            return f"{name}: LQR design fails ({e.__class__.__name__})"
        return None

    def _changed(self, name: str, _value: Value) -> None:
        """A parameter set reaches the module that owns it (the one way a change is applied)."""
        params, stack, commander = self.params, self.stack, self.commander
        if name in CONTROLLER_PARAMS:
            stack.configure_controller(controller_config(params, self.base))
        elif name in AIDING_PARAMS:
            if stack.estimator is not None:
                stack.estimator.set_fusion(configured(AidingConfig, params))
        elif name in BATTERY_PARAMS:
            self.battery.config = configured(BatteryConfig, params)
        elif name in COMMANDER_PARAMS:
            commander.config = configured(commander.config, params)
        elif name in NAVIGATOR_PARAMS:
            commander.navigator.config = configured(commander.navigator.config, params)
        elif name in GEOFENCE_PARAMS:
            fence = commander.navigator.geofence
            fence.config = configured(fence.config, params)
        elif name == "MAV_SIGN_CFG":
            self.module.signing.set_enabled(bool(params[name]))
        elif name in SIM_PARAMS:
            self._sim_params.append((name, float(_value)))
        elif name in ACTUATOR_PARAMS and commander.actuator_check is not None:
            check = commander.actuator_check
            check.config = configured(check.config, params)


def build_vehicle(airframe: Airframe, params: ParamStore, *, instance: int = 0, estimator: str = "ekf",
                  base: ControllerConfig = ControllerConfig(), home: Home = Home()) -> tuple[Commander, MavlinkModule]:
    """A ``Vehicle``'s commander and MAVLink module (for a caller that flies one flight)."""
    vehicle = Vehicle(airframe, params, instance=instance, estimator=estimator, base=base, home=home)
    return vehicle.commander, vehicle.module


class MavlinkPilot:
    """The vehicle as the lockstep client's pilot, with its UDP links (``endpoints``: link id
    -> UdpEndpoint): per step the links are read and handled, the commander steps, the module
    runs its streams and the queued messages go out (each link's frames checked and signed by
    the module's ``signing``). Runs until stopped (``done`` never).
    ``notify`` may be called from any thread (the log writers' flushers report a failed write
    with it): its messages go out at the next step (or ``idle``). Every STATUSTEXT sent is kept
    for ``take_texts`` (the ULog's logged messages)."""

    done = False

    def __init__(self, vehicle: Vehicle, endpoints: dict[int, UdpEndpoint]):
        self.vehicle, self.endpoints = vehicle, endpoints
        for link, ep in endpoints.items():
            ep.signing = vehicle.module.signing.links[link]
        self._notes: queue.SimpleQueue[tuple[int, str]] = queue.SimpleQueue()
        self._texts: list[tuple[int, str]] = []  # STATUSTEXTs sent since take_texts

    @property
    def stack(self) -> FlightStack:
        return self.vehicle.stack

    @property
    def mode(self) -> Mode:
        return self.vehicle.commander.mode

    def new_flight(self) -> FlightStack:
        return self.vehicle.new_flight().stack

    def notify(self, severity: int, text: str) -> None:
        self._notes.put((severity, text))

    def take_injections(self) -> list[tuple[int, int, int]]:
        return self.vehicle.commander.take_injections()

    def take_sim_params(self) -> list[tuple[str, float]]:
        return self.vehicle.take_sim_params()

    @property
    def failsafe_flags(self) -> FailsafeFlags:
        return self.vehicle.commander.failsafe_flags

    def take_texts(self) -> list[tuple[int, str]]:
        out, self._texts = self._texts, []
        return out

    def simulator_link(self, lost: bool) -> None:
        self.vehicle.commander.simulator_link(lost)

    def step(self, t: float, samples: list) -> np.ndarray:
        module = self.vehicle.module
        for s in samples:
            module.observe(s)
        self._receive(t)
        cmd = self.vehicle.commander.step(t)
        module.update(t, cmd)
        self._send()
        return cmd

    def idle(self) -> None:
        """The simulator is away: at the last step's sim time the links are read and handled, the
        events go out, and HEARTBEAT and SYS_STATUS now (the vehicle does not step)."""
        module = self.vehicle.module
        t = module.t
        self._receive(t)
        module.update(t, module.cmd)
        module.send_now(t, (M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_SYS_STATUS))
        self._send()

    def _receive(self, t: float) -> None:
        """The notes said, then every link's messages handled at t."""
        module = self.vehicle.module
        while not self._notes.empty():
            severity, text = self._notes.get()
            module.say(text, severity)
        for link, ep in self.endpoints.items():
            for msg in ep.receive():
                module.handle(link, msg, t)

    def _send(self) -> None:
        """The queued messages out; each STATUSTEXT kept once (from the GCS link, which gets them all)."""
        for link, msg in self.vehicle.module.drain():
            self.endpoints[link].send(msg)
            if link == GCS and msg.get_msgId() == M.MAVLINK_MSG_ID_STATUSTEXT:
                text = msg.text  # as encoded (``wire.encode_statustext``): bytes
                self._texts.append((msg.severity, text.decode() if isinstance(text, bytes) else text))
