"""The simulator core: plant + sensors + battery + actuator interface of one vehicle, stepped
per sensor period. A plain object, no sockets, no clock: ``sitl.hil_server`` wraps it in the
PX4 simulator link, and an in-process runner can drive the very same object.

One sensor period (1 / IMU rate, 4 ms by default) is::

    samples, truth = core.sensor_step()   # the samples due now (SensorSuite order, battery) + truth
    ...                                   # send them; get a command back
    core.apply(cmd, armed)                # [tau_p, tau_r, w1, w2] held for the period
    core.advance()                        # the 1 kHz physics substeps of one period

Disarmed (``armed=False``) the rotors are commanded to 0 (they spin down with the rotor lag)
and the servos do what the airframe's ``[servo] disarmed`` says: ``"hold"`` (default) holds
both hinges at centre with the servo's own position loop, tau = -disarmed_kp angle -
disarmed_kd rate, re-evaluated at every physics step and clipped to tau_max by the plant;
``"free"`` applies no torque. Until the first ``apply`` the vehicle is disarmed.

The battery (``sitl.battery``) is drained at every tick by the rotor speeds the plant has (the
rotor states, not the command) and reported as a BatterySample every ``battery_every`` ticks
(about ``STATUS_RATE_HZ``), from tick 0; it draws no random numbers and feeds nothing back.

A crash (``Plant.crash``: the vehicle hit the ground with something else than its feet, or too
fast) changes nothing here: the physics goes on and the vehicle lies where it fell. A fault
(``Plant.fault``: a non-finite command, or a step whose result was not finite) stops the
physics for good: the plant keeps its last finite state, and the clock, the sensors and the
battery go on, the sensors seeing the vehicle at rest at its last pose (no velocity, rates or
acceleration), so an autopilot in lockstep keeps its clock and its failsafes. ``take_events``
returns each of the two once, as the line the simulator reports, after the scheduled failures
applied since the last call (``injected_text``).

Failures (``sitl.failures``, docs/failures.md): ``inject(unit, type, instance)`` now, or
``schedule(faults)`` at their sim times (applied at the start of the first tick at or after
each). The samples of ``sensor_step`` and the command the plant gets pass through ``failures``;
a stuck servo locks its hinge in the plant (``Plant.lock_hinges``). Their rng is its own stream
of ``seed`` (SeedSequence child 5; the sensors use 0..4), drawn only while a GARBAGE or
INTERMITTENT failure is active: with no failure the flight is bit-identical to one without.

A push (``sitl.disturbance.Push``, ``schedule_push``): its force acts on the plant
(``Plant.external_force_w``) from each tick inside it, set at the start of the tick as a fault
is, so the samples of that tick (the IMU's specific force) already see it. It draws no random
numbers: a pushed flight's sensors draw the very noise of the same seed's flight without it.

Wind (``sitl.wind``, ``wind=WindConfig(...)``; None: still air, the plant's air velocity is
never set): its ``WindField`` is evaluated once per tick, at the start of ``sensor_step`` at the
tick's time and the vehicle's position, and set as ``Plant.air_velocity_w`` for the whole period
(held over its physics substeps like the command). ``wind_w`` and ``airspeed`` are the tick's
values, for the logs. Its turbulence draws from its own stream of ``seed`` (SeedSequence child
6): a windy flight's sensors draw the very noise of the same seed's flight in still air.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from coax_link.failures import describe
from coax_model.airframe import Airframe
from coax_model.airframes.presets import sensor_config
from coax_model.dynamics import hover_input
from coax_model.frames import Home
from coax_model.samples import TruthSample
from sitl.battery import STATUS_RATE_HZ, BatteryModel
from sitl.disturbance import Push
from sitl.failures import Failures
from sitl.fault_schedule import TICK_TOL_S, Fault
from sitl.plant import Crash, Plant, PlantOptions
from sitl.sensors import SensorSuite, truth_from_plant
from sitl.wind import SteadyWind, WindConfig, WindField

# the simulator's parameters a ground station sets through the autopilot (PX4 SIH's names) -> NED axis
SIH_WIND_AXES = {"SIH_WIND_N": 0, "SIH_WIND_E": 1}


@dataclass(frozen=True)
class SimEvent:
    """A scheduled failure applied, a crash or a fault of the simulated vehicle, as the simulator
    reports it (its log, a STATUSTEXT to the autopilot, the truth log)."""
    t: float  # sim time, s
    severity: int  # MAV_SEVERITY_CRITICAL (crash), MAV_SEVERITY_EMERGENCY (fault), MAV_SEVERITY_WARNING (failure)
    text: str


# how the events' texts begin
CRASH_PREFIX, FAULT_PREFIX, INJECTED_PREFIX = "crash at t = ", "physics stopped: ", "failure injected: "


def crash_text(crash: Crash) -> str:
    """E.g. "crash at t = 12.345 s, impact 6.1 m/s (rotor)"."""
    return f"{CRASH_PREFIX}{crash.t:.3f} s, impact {crash.impact_speed_mps:.1f} m/s ({crash.part})"


def injected_text(unit: int, type_: int, instance: int, t: float) -> str:
    """E.g. "failure injected: gps off at t = 20.000 s" (a failure applied at sim time t, s)."""
    return f"{INJECTED_PREFIX}{describe(unit, type_, instance)} at t = {t:.3f} s"


def fault_text(fault: str) -> str:
    """E.g. "physics stopped: non-finite command [0.1, nan, 0, 0] at t = 3.204 s"."""
    return FAULT_PREFIX + fault


class SimulatorCore:
    """One simulated vehicle, advanced one sensor period at a time.

    ``sensor_step()`` and ``advance()`` must alternate, starting with ``sensor_step()`` (the
    sensors must see every tick); ``apply()`` may be called any number of times in between
    (the last call wins). ``tick`` counts sensor periods; sim time ``t = tick * period``.
    """

    def __init__(self, airframe: Airframe, *, seed: int = 0, sensor_preset: str = "paper",
                 home: Home = Home(), plant_options: PlantOptions = PlantOptions(),
                 x0: np.ndarray | None = None, sensors: bool = True, wind: WindConfig | None = None):
        self.airframe = airframe
        self.home = home
        self.plant = Plant(airframe, plant_options, x0)
        self.sensor_config = sensor_config(airframe, sensor_preset)
        self.sensors = SensorSuite(self.sensor_config, seed, home) if sensors else None
        self.rate_hz = int(self.sensor_config.imu.rate_hz)
        self.period = 1.0 / self.rate_hz
        self.period_us = round(1e6 / self.rate_hz)
        if self.period_us * self.rate_hz != 1_000_000:
            raise ValueError(f"the sensor rate {self.rate_hz} Hz is not a whole number of microseconds")
        self.substeps = int(round(self.period / self.plant.dt))
        if self.substeps < 1 or abs(self.substeps * self.plant.dt - self.period) > 1e-12:
            raise ValueError(f"the physics step {self.plant.dt} s must divide the sensor period {self.period} s")
        s = airframe.servo
        self._hold = s.disarmed == "hold"
        self._kp, self._kd = s.disarmed_kp, s.disarmed_kd
        self.battery = BatteryModel(airframe.battery, airframe.total_mass, float(hover_input(airframe)[2]))
        self.battery_every = max(1, round(self.rate_hz / STATUS_RATE_HZ))
        self.tick = 0
        self.armed = False
        self.command = np.zeros(4)  # [tau_p, tau_r, w1, w2] held while armed
        self._u = np.zeros(4)  # what the plant is given for the period (disarmed: 0 + hold)
        self._sensed = False  # sensor_step() done for this tick
        self._told_crash = self._told_fault = False  # take_events() returned them
        self._at_rest: TruthSample | None = None  # what the sensors see once the plant faulted
        imu = self.sensor_config.imu
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5,)))
        self.failures = Failures(rng, np.radians(imu.gyro_range_dps), imu.accel_range_g * 9.80665)
        self._faults: list[Fault] = []  # scheduled, not yet applied (sorted by t)
        self._applied: list[SimEvent] = []  # scheduled failures applied, not yet returned by take_events()
        self._push: Push | None = None
        self.wind = wind
        self._wind_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(6,)))
        self._wind = WindField(wind, self.period, self._wind_rng) if wind is not None else None
        self.wind_w = np.zeros(3)  # the air's velocity of this tick, m/s in W (z up)

    def set_wind_param(self, name: str, value: float) -> str | None:
        """A ground station's SIH_WIND_N or SIH_WIND_E (relayed by the autopilot): the steady
        wind's north or east part (m/s, the air's velocity) from the next tick; from still air,
        a steady wind. None, or why not (an unknown name, a value not finite)."""
        axis = SIH_WIND_AXES.get(name)
        if axis is None:
            return f"unknown simulator parameter {name!r} (known: {', '.join(SIH_WIND_AXES)})"
        if not math.isfinite(value):
            return f"{name} = {value}: not a finite number"
        config = self.wind or WindConfig()
        if self._wind is None:
            self._wind = WindField(config, self.period, self._wind_rng)
        steady = self._wind.steady_ned
        steady[axis] = value
        self._wind.set_steady_ned(steady)
        n, e, d = (float(x) for x in steady)
        self.wind = replace(config, steady=SteadyWind((n, e, d)))
        return None

    def inject(self, unit: int, type_: int, instance: int) -> str | None:
        """Apply a failure now (``Failures.inject``): None, or why the simulator does not do it."""
        why = self.failures.inject(unit, type_, instance)
        if why is None:
            self.plant.lock_hinges(*self.failures.hinge_locks)
        return why

    def schedule(self, faults) -> None:
        """Apply each Fault (``sitl.fault_schedule``) at the first tick at or after its t."""
        self._faults = sorted([*self._faults, *faults], key=lambda f: f.t)

    def schedule_push(self, push: Push | None) -> None:
        """Apply push's force at the ticks inside it (None: no push; see the module doc)."""
        self._push = push

    @property
    def t(self) -> float:
        """Sim time of the current tick, s."""
        return self.tick / self.rate_hz

    @property
    def time_usec(self) -> int:
        return self.tick * self.period_us

    @property
    def state(self) -> np.ndarray:
        """The plant state [q (8), qd (8), w1, w2] (a view)."""
        return self.plant.state

    @property
    def airspeed(self) -> float:
        """The body CoM's speed through the air this tick, |v - wind_w| (m/s)."""
        return float(np.linalg.norm(self.plant.qd[:3] - self.wind_w))

    @property
    def fault(self) -> str | None:
        """The plant's fault (then the physics has stopped), None while it runs."""
        return self.plant.fault

    def take_events(self) -> list[SimEvent]:
        """The scheduled failures applied, the crash and the fault not returned before (each
        once, in that order)."""
        events, self._applied = self._applied, []
        crash, fault = self.plant.crash, self.plant.fault
        if crash is not None and not self._told_crash:
            self._told_crash = True
            events.append(SimEvent(crash.t, mavlink.MAV_SEVERITY_CRITICAL, crash_text(crash)))
        if fault is not None and not self._told_fault:
            self._told_fault = True
            events.append(SimEvent(self.plant.t, mavlink.MAV_SEVERITY_EMERGENCY, fault_text(fault)))
        return events

    def sensor_step(self, want_truth: bool = True) -> tuple[list, TruthSample | None]:
        """The samples due at this tick (SensorSuite order: IMU, servo, baro, mag, GPS; none
        without sensors; then the BatterySample when due) and the truth they were taken from
        (None without sensors when ``want_truth`` is False: it costs a model evaluation)."""
        if self._sensed:
            raise RuntimeError(f"sensor_step() called twice at tick {self.tick}; call advance() first")
        while self._faults and self._faults[0].t <= self.t + TICK_TOL_S:
            f = self._faults.pop(0)
            why = self.inject(f.unit, f.type_, f.instance)
            if why is not None:
                raise ValueError(f"scheduled fault at t = {f.t} s: {why}")
            self._applied.append(SimEvent(self.t, mavlink.MAV_SEVERITY_WARNING,
                                          injected_text(f.unit, f.type_, f.instance, self.t)))
        if self._push is not None:
            self.plant.external_force_w = self._push.force_w(self.t)
        if self._wind is not None:
            self.wind_w = self._wind.velocity_w(self.t, self.plant.q[:3])
            self.plant.air_velocity_w = self.wind_w
        need = want_truth or self.sensors is not None
        truth = self._truth() if need else None
        samples = self.sensors.update(truth) if self.sensors is not None and truth is not None else []
        t, state = self.t, self.plant.state
        self.battery.update(t, float(state[16]), float(state[17]))
        if self.tick % self.battery_every == 0:
            samples.append(self.battery.sample(t))
        samples = self.failures.apply_samples(t, samples)
        self._sensed = True
        return samples, truth

    def _truth(self) -> TruthSample:
        if self.plant.fault is None:
            return truth_from_plant(self.plant)
        if self._at_rest is None:
            now, zero = truth_from_plant(self.plant), np.zeros(3)
            self._at_rest = replace(now, vel_w=zero, acc_w=zero, omega_b=zero)
        return replace(self._at_rest, t=self.t)

    def apply(self, cmd, armed: bool) -> None:
        """The command [tau_p, tau_r, w1, w2] (N m, N m, rad/s) to hold for the next period, and
        the armed state. The plant saturates torques and rotor speeds itself. Disarmed, ``cmd``
        is ignored (see the module doc)."""
        self.armed = bool(armed)
        if self.armed:
            self.command[:] = cmd
        else:
            self.command[:] = 0.0

    def applied_inputs(self) -> np.ndarray:
        """[tau_p, tau_r, w1, w2] as the rigid body receives them at the start of the period."""
        return self.plant.applied_inputs(self._input())

    def _input(self) -> np.ndarray:
        u = self._u
        if self.armed:
            u[:] = self.command
        else:
            u[:] = 0.0
            if self._hold:
                q, qd = self.plant.state[6:8], self.plant.state[14:16]
                u[0] = -self._kp * q[0] - self._kd * qd[0]
                u[1] = -self._kp * q[1] - self._kd * qd[1]
        if self.failures.any_active:
            self.failures.apply_command(u, self.plant.state)
        return u

    def advance(self) -> None:
        """Integrate one sensor period (``substeps`` physics steps; the plant takes none once it
        faulted) and move to the next tick."""
        if not self._sensed:
            raise RuntimeError(f"advance() without sensor_step() at tick {self.tick}: the sensors must see every tick")
        if self.armed or not self._hold:
            self.plant.step(self._input(), self.substeps)
        else:  # the servos' position loop runs at the physics rate
            for _ in range(self.substeps):
                self.plant.step(self._input(), 1)
        self.tick += 1
        self._sensed = False

