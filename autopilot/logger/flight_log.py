"""Flight records on the autopilot side: per-step rows and the raw sensor samples (as rows
in the paper's frame W, via the frames module), written as npz at the end (the launcher merges
them with the simulator's truth log), and optionally the flight's ULog as it flies."""
from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING

import numpy as np

from coax_model import frames
from coax_model.frames import Home
from coax_model.samples import BaroSample, GpsSample, ImuSample

if TYPE_CHECKING:
    from autopilot.commander.failsafe import FailsafeFlags
    from autopilot.commander.modes import Mode
    from autopilot.flight.stack import FlightStack
    from autopilot.logger.flight_ulog import FlightUlog, SensorSample


class Rows:
    """Rows of ``width`` floats appended into preallocated chunks: no Python object per row (a
    long flight's log neither slows the garbage collector nor grows in small pieces)."""

    CHUNK = 4096

    def __init__(self, width: int):
        self.width = width
        self._chunks: list[np.ndarray] = []
        self._row = self.CHUNK
        self.n = 0

    def next(self) -> np.ndarray:
        """The next row (a view to fill in)."""
        if self._row == self.CHUNK:
            self._chunks.append(np.empty((self.CHUNK, self.width)))
            self._row = 0
        r = self._chunks[-1][self._row]
        self._row += 1
        self.n += 1
        return r

    def array(self) -> np.ndarray:
        """(n, width)."""
        return np.concatenate(self._chunks)[:self.n] if self._chunks else np.zeros((0, self.width))


class SensorLog:
    """Raw sensor samples of a flight, as rows in W (via the frames module): imu [t, accel_frd,
    gyro_frd], gps [t_valid, pos_w, vel_w], baro [t, height above home]."""

    def __init__(self, home: Home, gps_delay_s: float):
        self.home, self.delay = home, gps_delay_s
        self.imu, self.gps, self.baro = Rows(7), Rows(7), Rows(2)

    def add(self, s: object) -> None:
        """A raw sensor sample (IMU, GPS and baro are kept; any other is not)."""
        if isinstance(s, ImuSample):
            r = self.imu.next()
            r[0] = s.t
            r[1:4] = s.accel_frd
            r[4:7] = s.gyro_frd
        elif isinstance(s, GpsSample):
            r = self.gps.next()
            r[0] = s.t - self.delay
            r[1:4] = frames.ned_to_enu(frames.geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_m, self.home))
            r[4:7] = frames.ned_to_enu(s.vel_ned)
        elif isinstance(s, BaroSample):
            r = self.baro.next()
            r[0] = s.t
            r[1] = s.pressure_alt_m - self.home.alt_m

    def arrays(self) -> dict[str, np.ndarray]:
        return {"imu": self.imu.array(), "gps": self.gps.array(), "baro": self.baro.array()}


class AutopilotLog:
    """Per-step rows on the autopilot side (for the launcher's metrics and the logs), written
    into preallocated chunks (one row copy per step). ``save`` writes t, estimate [q, qd] the
    controller saw (16), reference [pos, vel, acc, jerk, snap] (15), reference_yaw (3), q_ref
    (8), command (4), phase, and wall (perf_counter s per step: speed studies only)."""

    _COLUMNS = {"t": (0, 1), "estimate": (1, 17), "reference": (17, 32), "reference_yaw": (32, 35),
                "q_ref": (35, 43), "command": (43, 47), "wall": (47, 48)}

    ESTIMATOR_EVERY = 12  # steps between EKF records in the ULog (~20 Hz at 250 Hz)

    def __init__(self, sensors: SensorLog | None = None, ulog: FlightUlog | None = None):
        self.sensors = sensors  # the raw sensor samples, as rows in W
        self.ulog = ulog  # the flight's ULog, written as it flies (flushed every wall second)
        self._rows = Rows(48)
        self._phase: list[str] = []

    def add_sample(self, s: SensorSample) -> None:
        """A raw sensor sample, into the rows and the ULog."""
        if self.sensors is not None:
            self.sensors.add(s)
        if self.ulog is not None:
            self.ulog.sensor(s)

    @property
    def n(self) -> int:
        return self._rows.n

    def record(self, t: float, stack: FlightStack, cmd: np.ndarray, mode: Mode | None = None,
               failsafe: FailsafeFlags | None = None) -> None:
        """One step's row; into the ULog too, with the failsafe flags (when there are: the MAVLink
        vehicle's commander) on change or at a low rate (``FlightUlog.failsafe``)."""
        r = self._rows.next()
        ref = stack.reference
        r[0] = t
        r[1:9] = stack.q
        r[9:17] = stack.qd
        if ref is not None:
            r[17:32] = ref.stack().ravel()
            r[32:35] = ref.yaw3()
        else:
            r[17:35] = np.nan
        r[35:43] = stack.controller.q_ref
        r[43:47] = cmd
        r[47] = time.perf_counter()
        self._phase.append(stack.phase.value)
        if self.ulog is not None:
            self.ulog.step(t, None, r[1:17], r[17:32], r[32:35], r[35:43], r[43:47], None, stack.phase.value, mode)
            if failsafe is not None:
                self.ulog.failsafe(t, failsafe)
            est = stack.estimator
            if est is not None and est.ekf.aligned and self._rows.n % self.ESTIMATOR_EVERY == 0:
                self.ulog.estimator(t, est.ekf.estimate)

    def close(self) -> None:
        if self.ulog is not None:
            self.ulog.close()

    def arrays(self) -> dict[str, np.ndarray]:
        a = self._rows.array()
        out = {k: a[:, i:j] for k, (i, j) in self._COLUMNS.items()}
        out["t"], out["wall"] = out["t"][:, 0], out["wall"][:, 0]
        out["phase"] = np.array(self._phase, dtype=str)
        return out

    def save(self, path: str | os.PathLike) -> None:
        raw = self.sensors.arrays() if self.sensors is not None else {}
        # the keys are array names, never savez's allow_pickle: mypy checks ** values against it too
        np.savez_compressed(path, **raw, **self.arrays())  # type: ignore[arg-type]
