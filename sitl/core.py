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
"""
from __future__ import annotations

import numpy as np

from coax_model.airframe import Airframe
from coax_model.airframes.presets import sensor_config
from coax_model.dynamics import hover_input
from coax_model.frames import Home
from coax_model.samples import TruthSample
from sitl.battery import STATUS_RATE_HZ, BatteryModel
from sitl.plant import Plant, PlantOptions
from sitl.sensors import SensorSuite, truth_from_plant


class SimulatorCore:
    """One simulated vehicle, advanced one sensor period at a time.

    ``sensor_step()`` and ``advance()`` must alternate, starting with ``sensor_step()`` (the
    sensors must see every tick); ``apply()`` may be called any number of times in between
    (the last call wins). ``tick`` counts sensor periods; sim time ``t = tick * period``.
    """

    def __init__(self, airframe: Airframe, *, seed: int = 0, sensor_preset: str = "paper",
                 home: Home = Home(), plant_options: PlantOptions = PlantOptions(),
                 x0: np.ndarray | None = None, sensors: bool = True):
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

    def sensor_step(self, want_truth: bool = True) -> tuple[list, TruthSample | None]:
        """The samples due at this tick (SensorSuite order: IMU, servo, baro, mag, GPS; none
        without sensors; then the BatterySample when due) and the truth they were taken from
        (None without sensors when ``want_truth`` is False: it costs a model evaluation)."""
        if self._sensed:
            raise RuntimeError(f"sensor_step() called twice at tick {self.tick}; call advance() first")
        need = want_truth or self.sensors is not None
        truth = truth_from_plant(self.plant) if need else None
        samples = self.sensors.update(truth) if self.sensors is not None and truth is not None else []
        t, state = self.t, self.plant.state
        self.battery.update(t, float(state[16]), float(state[17]))
        if self.tick % self.battery_every == 0:
            samples.append(self.battery.sample(t))
        self._sensed = True
        return samples, truth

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
        return u

    def advance(self) -> None:
        """Integrate one sensor period (``substeps`` physics steps) and move to the next tick."""
        if not self._sensed:
            raise RuntimeError(f"advance() without sensor_step() at tick {self.tick}: the sensors must see every tick")
        if self.armed or not self._hold:
            self.plant.step(self._input(), self.substeps)
        else:  # the servos' position loop runs at the physics rate
            for _ in range(self.substeps):
                self.plant.step(self._input(), 1)
        self.tick += 1
        self._sensed = False


class TruthLog:
    """Per-period rows of a flight on the simulator side: t, the plant state at the start of
    the period, the inputs the rigid body receives, the held command and the armed flag.
    ``save(path)`` writes an npz (t, state (n, 18), applied (n, 4), command (n, 4), armed)."""

    CHUNK = 4096

    def __init__(self) -> None:
        self._chunks: list[np.ndarray] = []
        self._row = self.CHUNK
        self.n = 0

    def record(self, core: SimulatorCore) -> None:
        if self._row == self.CHUNK:
            self._chunks.append(np.empty((self.CHUNK, 28)))
            self._row = 0
        r = self._chunks[-1][self._row]
        r[0] = core.t
        r[1:19] = core.plant.state
        r[19:23] = core.applied_inputs()
        r[23:27] = core.command
        r[27] = core.armed
        self._row += 1
        self.n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        a = np.concatenate(self._chunks)[:self.n] if self._chunks else np.zeros((0, 28))
        return {"t": a[:, 0], "state": a[:, 1:19], "applied": a[:, 19:23], "command": a[:, 23:27],
                "armed": a[:, 27].astype(bool)}

    def save(self, path) -> None:
        np.savez_compressed(path, **self.arrays())  # type: ignore[arg-type]  # numpy's stub: **kwds as bool
