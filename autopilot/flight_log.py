"""Flight records on the autopilot side: per-step rows and the raw sensor samples (as rows
in the paper's frame W, via the frames module). Written as npz; the launcher merges them with
the simulator's truth log."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from coax_model import frames
from coax_model.frames import Home
from coax_model.samples import BaroSample, GpsSample, ImuSample


class SensorLog:
    """Raw sensor samples of a flight, as rows in W (via the frames module)."""

    def __init__(self, home: Home, gps_delay_s: float):
        self.home, self.delay = home, gps_delay_s
        self.imu: list = []
        self.gps: list = []
        self.baro: list = []

    def add(self, s) -> None:
        if isinstance(s, ImuSample):
            self.imu.append([s.t, *s.accel_frd, *s.gyro_frd])
        elif isinstance(s, GpsSample):
            pos = frames.ned_to_enu(frames.geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_m, self.home))
            self.gps.append([s.t - self.delay, *pos, *frames.ned_to_enu(s.vel_ned)])
        elif isinstance(s, BaroSample):
            self.baro.append([s.t, s.pressure_alt_m - self.home.alt_m])

    def arrays(self) -> dict[str, np.ndarray]:
        return {"imu": np.array(self.imu).reshape(-1, 7), "gps": np.array(self.gps).reshape(-1, 7),
                "baro": np.array(self.baro).reshape(-1, 2)}



@dataclass
class AutopilotLog:
    """Per-step rows on the autopilot side (for the launcher's metrics and the logs)."""
    t: list = field(default_factory=list)
    estimate: list = field(default_factory=list)  # [q, qd] the controller saw
    reference: list = field(default_factory=list)  # [pos, vel, acc, jerk, snap] (15)
    reference_yaw: list = field(default_factory=list)
    q_ref: list = field(default_factory=list)
    command: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    wall: list = field(default_factory=list)  # wall clock (perf_counter, s) per step: speed studies only
    sensors: "SensorLog | None" = None  # the raw sensor samples, as rows in W

    def record(self, t: float, stack: FlightStack, cmd: np.ndarray) -> None:
        ref = stack.reference
        self.t.append(t)
        self.estimate.append(np.concatenate([stack.q, stack.qd]))
        self.reference.append(ref.stack().ravel() if ref else np.full(15, np.nan))
        self.reference_yaw.append(ref.yaw3() if ref else np.full(3, np.nan))
        self.q_ref.append(stack.controller.q_ref.copy())
        self.command.append(np.array(cmd))
        self.phase.append(stack.phase.value)
        self.wall.append(time.perf_counter())

    def save(self, path) -> None:
        raw = self.sensors.arrays() if self.sensors is not None else {}
        np.savez_compressed(path, **raw, t=np.array(self.t), estimate=np.array(self.estimate).reshape(-1, 16),
                            reference=np.array(self.reference).reshape(-1, 15),
                            reference_yaw=np.array(self.reference_yaw).reshape(-1, 3),
                            q_ref=np.array(self.q_ref).reshape(-1, 8),
                            command=np.array(self.command).reshape(-1, 4), phase=np.array(self.phase, dtype=str),
                            wall=np.array(self.wall))
