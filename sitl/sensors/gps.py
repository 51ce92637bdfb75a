"""GPS receiver: delayed WGS84 fix and NED velocity, white + Gauss-Markov position error."""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from coax_model.airframe import GpsSensor
from coax_model.frames import Home, enu_to_ned, ned_to_geodetic
from coax_model.samples import GpsSample, TruthSample
from sitl.sensors.noise import GaussMarkov

FIX_3D = 3


class GpsModel:
    """A fix delivered at tick k is the truth of tick k - delay_ticks (the receiver latency).

    ``record`` must see every tick of the sensor clock (the suite does this); until the
    history spans the delay ``sample`` returns None (no fix yet). Position error per NED axis:
    white (pos_noise_h/v) + Gauss-Markov (correlated_sigma_h/v, correlated_tau, stepped once
    per fix, started stationary); velocity error white. eph/epv report the per-axis 1-sigma
    of the total error. Draws per fix: 3 (correlated) + 3 (white position) + 3 (velocity).
    """

    def __init__(self, cfg: GpsSensor, home: Home, clock_hz: float, rng: np.random.Generator):
        self._cfg = cfg
        self._home = home
        self._rng = rng
        self._delay_ticks = round(cfg.delay_s * clock_hz)
        self._history: deque[TruthSample] = deque(maxlen=self._delay_ticks + 1)
        self._white_ned = np.array([cfg.pos_noise_h_m, cfg.pos_noise_h_m, cfg.pos_noise_v_m])
        sigma = [cfg.correlated_sigma_h_m, cfg.correlated_sigma_h_m, cfg.correlated_sigma_v_m]
        self._correlated = GaussMarkov(sigma, cfg.correlated_tau_s, 3, rng, stationary=True)
        self.eph_m = math.hypot(cfg.pos_noise_h_m, cfg.correlated_sigma_h_m)
        self.epv_m = math.hypot(cfg.pos_noise_v_m, cfg.correlated_sigma_v_m)

    @property
    def correlated_error_ned(self) -> np.ndarray:
        """Current Gauss-Markov part of the position error, NED, m."""
        return self._correlated.x

    def record(self, truth: TruthSample) -> None:
        """Keep the truth of this tick for the delayed fix."""
        self._history.append(truth)

    def sample(self, t: float) -> GpsSample | None:
        if len(self._history) <= self._delay_ticks:
            return None
        fix = self._history[0]
        err = self._correlated.step(1.0 / self._cfg.rate_hz) + self._white_ned * self._rng.standard_normal(3)
        lat, lon, alt = ned_to_geodetic(enu_to_ned(fix.pos_w) + err, self._home)
        vel_ned = enu_to_ned(fix.vel_w) + self._cfg.vel_noise_mps * self._rng.standard_normal(3)
        return GpsSample(t, lat, lon, alt, vel_ned, FIX_3D, self.eph_m, self.epv_m, self._cfg.satellites)
