"""Error-state EKF (PX4 EKF2-like) fusing IMU, GPS, barometer and magnetometer heading.

Structure (docs/estimator.md): the filter state lives on a *fusion horizon* that lags the newest
IMU sample by the largest sensor delay (EkfConfig.horizon_s). IMU samples wait in a ring buffer
until the horizon reaches them; every measurement is queued by its valid time (delivery time minus
its delay) and fused when the horizon gets there, so the 120 ms-late GPS meets the state of the
instant it describes. The output state at the newest IMU time is the horizon state propagated
through the buffered IMU samples, recomputed exactly after each fusion. filterpy's KalmanFilter
holds the error covariance and performs the (Joseph-form) measurement updates.
"""
from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from autopilot.flight.estimator import kernels
from autopilot.flight.estimator.alignment import Aligner, Alignment
from autopilot.flight.estimator.config import EkfConfig, chi2_threshold
from autopilot.flight.estimator.kernels import (
    ACCEL_BIAS,
    BARO_OFFSET,
    ERR_ACCEL_BIAS,
    ERR_BARO_OFFSET,
    ERR_POS,
    ERR_THETA,
    ERR_VEL,
    GYRO_BIAS,
    N_ERROR,
    N_NOMINAL,
    POS,
    QUAT,
    VEL,
)
from autopilot.flight.estimator.status import EkfHealth, Estimate, Innovation, SensorHealth, SensorStatus
from coax_model.frames import Home, geodetic_to_ned, wrap_pi
from coax_model.jit import all_finite
from coax_model.samples import BaroSample, GpsSample, ImuSample, MagSample, ServoSample

_MAX_IMU_RATE_HZ = 2000.0  # sizes the IMU ring buffer
SENSORS = ("gps", "baro", "mag")  # the aiding sensors, as EkfHealth names them
IMU_PARTS = ("gyro", "accel")  # the IMU's parts, as EkfHealth.imu_lost names them
# PX4's sensor DataValidator: a sensor whose axis values repeat (within STALE_TOLERANCE, in its
# unit) more than STALE_COUNT times in a row is stale (ERROR_FLAG_STALE_DATA); a 3-axis sample
# counts 3, so a stuck magnetometer is stale after 34 samples, a stuck baro after 101, a stuck
# GPS fix (NED position m and velocity m/s: 6 axes; PX4 does not check its GPS so) after 17
STALE_COUNT = 100  # VALUE_EQUAL_COUNT_DEFAULT
STALE_TOLERANCE = 1e-6


class _ImuBuffer:
    """Preallocated ring buffer of IMU steps (time s, gyro rad/s, accel m/s^2, interval s)."""

    def __init__(self, capacity: int) -> None:
        self.t = np.zeros(capacity)
        self.gyro = np.zeros((capacity, 3))
        self.accel = np.zeros((capacity, 3))
        self.dt = np.zeros(capacity)
        self.start = 0
        self.count = 0

    def push(self, t: float, gyro: np.ndarray, accel: np.ndarray, dt: float) -> int:
        cap = self.dt.shape[0]
        if self.count == cap:
            raise OverflowError("IMU buffer full: IMU rate above _MAX_IMU_RATE_HZ")
        i = (self.start + self.count) % cap
        self.t[i], self.dt[i] = t, dt
        self.gyro[i] = gyro
        self.accel[i] = accel
        self.count += 1
        return i

    def pop(self) -> int:
        i = self.start
        self.start = (i + 1) % self.dt.shape[0]
        self.count -= 1
        return i


@dataclass
class _Record:
    """Mutable counters of one aiding sensor. ``last_t``: delivery time of the last usable
    sample; ``last_fused_t``: valid time of the last fused one. A rejection starts an
    *episode* (``episode_since``, its first rejection's valid time) that ends when samples pass
    for ``recover_s`` in a row (``passing_since``: the first of those); ``failed`` (set by the
    Ekf: tested, not fused) ends with it. ``stale``: the delivered values repeat (``observe``;
    also not fused). Seconds."""
    timeout_s: float
    recover_s: float
    last_t: float = math.nan
    fused: int = 0
    rejected: int = 0
    last_fused_t: float = math.nan
    last_rejected: bool = False
    failed: bool = False
    episode_since: float = math.nan
    passing_since: float = math.nan
    equal_count: int = 0  # axis values equal to the previous sample's, in a row
    last_value: tuple[float, ...] = ()

    def observe(self, values: tuple[float, ...]) -> None:
        """The values of a delivered sample, counted as PX4's DataValidator does: each axis
        equal to its previous value adds one, any other resets the count."""
        if len(values) == len(self.last_value):
            for a, b in zip(values, self.last_value, strict=True):
                self.equal_count = self.equal_count + 1 if abs(a - b) < STALE_TOLERANCE else 0
        self.last_value = values

    @property
    def stale(self) -> bool:
        return self.equal_count > STALE_COUNT

    @property
    def dropped(self) -> bool:
        """Not fused: FAILED by its gate or stale."""
        return self.failed or self.stale

    @property
    def in_episode(self) -> bool:
        return not math.isnan(self.episode_since)

    def count(self, passed: bool, t_valid: float) -> None:
        """One sample's gate verdict at its valid time; it was fused if it passed and the sensor
        was not dropped."""
        self.last_rejected = not passed
        if passed:
            if not self.dropped:
                self.fused += 1
                self.last_fused_t = t_valid
            if math.isnan(self.passing_since):
                self.passing_since = t_valid
            if t_valid - self.passing_since >= self.recover_s:
                self.failed, self.episode_since = False, math.nan
        else:
            self.rejected += 1
            self.passing_since = math.nan
            if math.isnan(self.episode_since):
                self.episode_since = t_valid

    def timed_out(self, t_now: float) -> bool:
        return not t_now - self.last_t <= self.timeout_s  # also when nothing arrived yet (nan)

    def status(self, t_now: float) -> SensorStatus:
        if self.timed_out(t_now):
            health = SensorHealth.TIMED_OUT
        elif self.dropped:
            health = SensorHealth.FAILED
        else:
            health = SensorHealth.REJECTED if self.last_rejected else SensorHealth.OK
        return SensorStatus(health, self.last_t, self.fused, self.rejected, self.last_fused_t)


def _inverse(S: np.ndarray) -> np.ndarray:
    """Inverse of an innovation covariance (filterpy's `inv` hook), direct for scalars."""
    return 1.0 / S if S.shape[0] == 1 else np.linalg.inv(S)


def _selector(rows: int, first_column: int) -> np.ndarray:
    """(rows, N_ERROR) measurement matrix picking error-state entries first_column.. first_column+rows."""
    H = np.zeros((rows, N_ERROR))
    H[:, first_column:first_column + rows] = np.eye(rows)
    return H


class Ekf:
    """Error-state EKF. Feed samples in time order through `handle` (or the typed methods).

    Args:
        config: noise assumptions, delays, gates, timeouts.
        home: origin of the NED frame (GPS fixes are converted about it).
    """

    def __init__(self, config: EkfConfig | None = None, home: Home | None = None) -> None:
        self.config = config = config or EkfConfig()
        self.home = home or Home()
        self._psd = config.process_noise_psd()
        self._g = config.gravity_mps2
        self._kf = KalmanFilter(dim_x=N_ERROR, dim_z=1)
        self._kf.inv = _inverse
        self._x = np.full(N_NOMINAL, np.nan)  # nominal state at the fusion horizon
        self._x_out = np.full(N_NOMINAL, np.nan)  # nominal state at the newest IMU sample
        self._buf = _ImuBuffer(int(math.ceil(config.horizon_s * _MAX_IMU_RATE_HZ)) + 16)
        self._pending: list[tuple[float, int, Callable[..., None], tuple]] = []
        self._seq = itertools.count()
        self._aligner: Aligner | None = Aligner(config)
        self._t = math.nan  # newest IMU time, s
        self._t_d = math.nan  # fusion horizon time, s
        self._dt = 0.0  # latest IMU interval, s
        self._gyro = np.full(3, np.nan)
        self._baro_ref = math.nan
        self._dirty = False
        recover = config.sensor_recover_s
        self._records = {"gps": _Record(config.gps_timeout_s, recover),
                         "baro": _Record(config.baro_timeout_s, recover),
                         "mag": _Record(config.mag_timeout_s, recover)}
        self._inconsistent_t = math.nan  # valid time of the last evidence that the IMU is inconsistent, s
        self._psd_bad_accel = config.process_noise_psd(bad_accel=True)
        # the IMU parts: last value delivered (held while NaN comes) and its time, s
        self._held: dict[str, np.ndarray | None] = dict.fromkeys(IMU_PARTS)
        self._held_t = dict.fromkeys(IMU_PARTS, math.nan)
        self._clock = math.nan  # time of the newest ImuSample, delivered parts or not, s
        self._innovations: dict[str, Innovation] = {}
        self._threshold = {"gps_pos": chi2_threshold(config.gps_pos_gate, 2),
                           "gps_vel": chi2_threshold(config.gps_vel_gate, 3),
                           "gps_hgt": chi2_threshold(config.gps_pos_gate, 1),
                           "baro": chi2_threshold(config.baro_gate, 1),
                           "mag": chi2_threshold(config.mag_gate, 1)}
        self._H_pos, self._H_vel = _selector(2, ERR_POS.start), _selector(3, ERR_VEL.start)
        self._H_hgt = _selector(1, ERR_POS.start + 2)  # GPS height reads p_down (NED)
        self._H_baro = np.zeros((1, N_ERROR))
        self._H_baro[0, ERR_POS.start + 2], self._H_baro[0, ERR_BARO_OFFSET] = -1.0, 1.0  # baro reads -z + offset
        self._H_mag = np.zeros((1, N_ERROR))
        tan_i, decl = math.tan(config.mag_inclination_rad), config.mag_declination_rad
        self._H_mag[0, ERR_THETA] = tan_i * math.cos(decl), tan_i * math.sin(decl), -1.0
        self._R_vel = np.eye(3) * config.gps_vel_std_mps ** 2
        self._R_baro = np.array([[config.baro_std_m ** 2]])
        self._zero_dx = np.zeros((N_ERROR, 1))  # filterpy's x: the error state, zero between updates
        self._handlers: dict[type, Callable] = {ImuSample: self.predict, GpsSample: self.fuse_gps,
                                                BaroSample: self.fuse_baro, MagSample: self.fuse_mag}

    # ------------------------------------------------------------------ inputs

    def handle(self, sample: ImuSample | GpsSample | BaroSample | MagSample | ServoSample) -> None:
        """Dispatch a sample by type (servo encoder samples are ignored); in delivery-time order."""
        handler = self._handlers.get(type(sample))
        if handler is None:
            if isinstance(sample, ServoSample):
                return
            raise TypeError(f"the EKF does not use {type(sample).__name__}")
        handler(sample)

    def predict(self, imu: ImuSample) -> None:
        """Advance the filter with one IMU sample (aligning first, while on the ground at rest).

        A gyro or accel vector with a NaN is "no new value" (the simulator link's cleared
        fields_updated group): the last one delivered is held; after ``imu_timeout_s`` that part
        is lost (``fault``). Alignment averages complete samples only."""
        self._clock = imu.t
        gyro, new_gyro = self._hold("gyro", imu.gyro_frd, imu.t)
        accel, new_accel = self._hold("accel", imu.accel_frd, imu.t)
        if self._aligner is not None:
            if new_gyro and new_accel:
                self._aligner.add_imu(imu)
                if self._aligner.ready:
                    self._start(self._aligner.solve())
            return
        assert gyro is not None and accel is not None  # the alignment had both
        dt = imu.t - self._t
        if not dt > 0.0:
            return
        self._t, self._dt, self._gyro = imu.t, dt, gyro
        buf = self._buf
        i = buf.push(imu.t, gyro, kernels.NO_ACCEL if self.bad_accel else accel, dt)
        kernels.propagate(self._x_out, buf.gyro[i], buf.accel[i], dt, self._g)
        horizon = imu.t - self.config.horizon_s + 1e-9
        while buf.count and buf.t[buf.start] <= horizon:
            self._fuse_due()
            j = buf.pop()
            accel_j = buf.accel[j]
            psd = self._psd_bad_accel if math.isnan(accel_j[0]) else self._psd
            kernels.predict(self._x, self._kf.P, buf.gyro[j], accel_j, buf.dt[j], self._g, psd)
            self._t_d = buf.t[j]
        self._fuse_due()
        self._refresh_output()

    def _hold(self, part: str, value: np.ndarray, t: float) -> tuple[np.ndarray | None, bool]:
        """(value, True) for a delivered IMU part, which is then held; (the held one or None,
        False) for one with a NaN."""
        if kernels.has_nan(value):
            return self._held[part], False
        self._held[part], self._held_t[part] = value, t
        return value, True

    def fuse_gps(self, gps: GpsSample) -> None:
        """Queue a GPS fix (valid at gps.t - gps_delay_s): north/east position and NED velocity,
        and its height while the baro is failed or timed out (``height_source``).

        The baro is the height reference (as PX4's EKF2_HGT_REF = baro); GPS height is PX4's
        fallback. Fixes below 3D are ignored.
        """
        if gps.fix_type < 3:
            return
        cfg = self.config
        pos = geodetic_to_ned(gps.lat_deg, gps.lon_deg, gps.alt_m, self.home)
        vel = np.asarray(gps.vel_ned, float)
        std_h = max(cfg.gps_pos_h_std_m, gps.eph_m)
        self._observe("gps", gps.t, (*pos.tolist(), *vel.tolist()))
        if self._aligner is not None:
            self._aligner.add_gps(pos[0:2], std_h)
            return
        std_v = max(cfg.gps_pos_v_std_m, gps.epv_m)  # an unknown (NaN) epv: the floor
        self._queue(gps.t - cfg.gps_delay_s, self._fuse_gps_now, pos, vel, np.eye(2) * std_h ** 2, std_v ** 2)

    def fuse_baro(self, baro: BaroSample) -> None:
        """Queue a baro height: pressure altitude relative to the reference captured at alignment."""
        self._observe("baro", baro.t, (baro.pressure_pa,))
        if self._aligner is not None:
            self._aligner.add_baro(baro.pressure_alt_m)
            return
        self._queue(baro.t - self.config.baro_delay_s, self._fuse_baro_now, baro.pressure_alt_m - self._baro_ref)

    def _observe(self, name: str, t: float, values: tuple[float, ...]) -> None:
        """A delivered aiding sample's time and values (the stale check). Until it turned
        stale the sensor passed its tests and was followed: when the baro (the height) turns
        stale, or any while others fail their gates (it pulled the estimate away from them),
        the vertical estimate is reset to the others (``_reset_covariance``; horizontally the
        position check would fail at once) and their episodes restart."""
        record = self._records[name]
        record.last_t = t
        was_stale = record.stale
        record.observe(values)
        if not record.stale or was_stale or self._aligner is not None:
            return
        victims = [r for k, r in self._records.items() if k != name and r.in_episode]
        if victims or name == "baro":
            self._reset_covariance(vertical=True)
        for r in victims:
            r.episode_since = r.passing_since = math.nan

    def fuse_mag(self, mag: MagSample) -> None:
        """Queue a magnetometer sample, fused as a heading."""
        field = np.asarray(mag.field_frd_gauss, float)
        self._observe("mag", mag.t, tuple(field.tolist()))
        if self._aligner is not None:
            self._aligner.add_mag(field)
            return
        self._queue(mag.t - self.config.mag_delay_s, self._fuse_mag_now, field)

    # ------------------------------------------------------------------ outputs

    @property
    def aligned(self) -> bool:
        return self._aligner is None

    @property
    def health(self) -> EkfHealth:
        t_now = self._t if self._aligner is None else self._aligner.t
        gps, baro, mag = (self._records[k].status(t_now) for k in SENSORS)
        return EkfHealth(self.aligned, gps, baro, mag, self.fault(), self.imu_lost())

    def imu_lost(self) -> tuple[str, ...]:
        """The IMU parts ("gyro", "accel") with no value delivered for ``imu_timeout_s`` up to
        the newest ImuSample (or none ever)."""
        return tuple(p for p in IMU_PARTS if self._lost(p))

    def imu_fresh(self) -> bool:
        """The newest ImuSample delivered both the gyro and the accel (none of them held)."""
        return all(self._held_t[p] == self._clock for p in IMU_PARTS)

    def _lost(self, part: str) -> bool:
        return not self._clock - self._held_t[part] <= self.config.imu_timeout_s  # also never (nan)

    @property
    def imu_inconsistent(self) -> bool:
        """Two aiding sensors failed their gates together (``_judge``) at most
        ``bad_imu_probation_s`` ago (at the fusion horizon): the prediction is to blame, so
        neither was FAILED (PX4: two height sources of different types failing at once make a
        bad vertical accel likely)."""
        return self._t_d - self._inconsistent_t <= self.config.bad_imu_probation_s

    @property
    def bad_accel(self) -> bool:
        """The accel is lost or the IMU inconsistent: new IMU steps are predicted without it (an
        unaccelerated vehicle, ``kernels.NO_ACCEL``) with velocity process noise
        ``bad_accel_noise`` (PX4's bad_acc_vertical inflates the noise only)."""
        return self.imu_inconsistent or self._lost("accel")

    def failed(self, sensor: str) -> bool:
        """``sensor`` (one of SENSORS) is not fused: FAILED by its gate, stale, or timed out."""
        r = self._records[sensor]
        return r.dropped or r.timed_out(self._t)

    @property
    def height_source(self) -> str | None:
        """What the height is fused from: "baro" (the reference), "gps" while the baro is failed
        or timed out (PX4's height fallback, EKF2_HGT_REF = baro with GPS height as backup), or
        None when both are."""
        if not self.failed("baro"):
            return "baro"
        return None if self.failed("gps") else "gps"

    def fault(self) -> str | None:
        """Why the aligned filter is unhealthy, None if it is not (or not aligned yet): its state
        or covariance not finite, a variance not positive, a gyro or accel lost (``imu_lost``:
        predicting on a held value), a position or velocity variance beyond ``pos_var_max_m2`` /
        ``vel_var_max``, the IMU inconsistent (``imu_inconsistent``). An aiding sensor FAILED or
        timed out is not a fault: the filter goes on without it (``failed``). Short (it goes
        into a 50-character STATUSTEXT); the per-step check (a few us)."""
        if self._aligner is not None:
            return None
        if not (all_finite(self._x_out) and all_finite(self._x)):
            return "state not finite"
        P = self._kf.P
        if not all_finite(P):
            return "covariance not finite"
        var = P.diagonal().tolist()
        if min(var) <= 0.0:
            return "covariance not positive"
        cfg = self.config
        for part in IMU_PARTS:
            if self._lost(part):
                return f"{part} lost"
        if self.imu_inconsistent:
            return "IMU inconsistent"
        if max(var[ERR_POS]) > cfg.pos_var_max_m2:
            return "position variance too large"
        if max(var[ERR_VEL]) > cfg.vel_var_max:
            return "velocity variance too large"
        return None

    def finite(self) -> bool:
        """The nominal states (horizon and output) and the covariance are all finite."""
        return all_finite(self._x_out) and all_finite(self._x) and all_finite(self._kf.P)

    def since_fused(self, sensor: str) -> float:
        """Seconds from the valid time of the last fused sample of ``sensor`` (one of SENSORS)
        to the newest IMU sample; inf if none was fused."""
        last = self._records[sensor].last_fused_t
        return math.inf if math.isnan(last) else self._t - last

    @property
    def eph(self) -> float:
        """Horizontal position accuracy, m: sqrt(var_north + var_east) at the fusion horizon, as
        PX4's eph; nan before alignment."""
        if self._aligner is not None:
            return math.nan
        P = self._kf.P
        i = ERR_POS.start
        return math.sqrt(max(P[i, i] + P[i + 1, i + 1], 0.0))

    def output_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, gyro): the nominal state (N_NOMINAL,) at the newest IMU time (layout in ``kernels``) and
        that sample's gyro reading (FRD, rad/s); views, read only. The cheap per-step read
        (``estimate`` builds the full record)."""
        return self._x_out, self._gyro

    @property
    def estimate(self) -> Estimate:
        x = self._x_out.copy()
        cov = np.diag(self._kf.P).copy() if self.aligned else np.full(N_ERROR, np.nan)
        return Estimate(t=self._t, pos_ned=x[POS], vel_ned=x[VEL], quat_ned_frd=x[QUAT],
                        gyro_bias_frd=x[GYRO_BIAS], accel_bias_frd=x[ACCEL_BIAS],
                        omega_frd=self._gyro - x[GYRO_BIAS], baro_offset_m=float(x[BARO_OFFSET]),
                        cov_diag=cov, innovations=dict(self._innovations),
                        health=self.health)

    def nees(self, true_pos_ned: np.ndarray, true_vel_ned: np.ndarray, true_quat: np.ndarray) -> float:
        """9-dim NEES of (position, velocity, attitude) at the newest IMU time.

        Attitude error is the NED rotation vector of R_true R_est^T; the covariance is the filter's
        (at the fusion horizon, which lags by EkfConfig.horizon_s).
        """
        x = self._x_out
        q_err = Rotation.from_quat(true_quat, scalar_first=True) * Rotation.from_quat(x[QUAT], scalar_first=True).inv()
        err = np.concatenate([true_pos_ned - x[POS], true_vel_ned - x[VEL], q_err.as_rotvec()])
        P = self._kf.P
        block = np.r_[ERR_POS, ERR_VEL, ERR_THETA]
        return float(err @ np.linalg.solve(P[np.ix_(block, block)], err))

    # ------------------------------------------------------------------ internals

    def _start(self, a: Alignment) -> None:
        self._aligner = None
        self._x[:] = a.x
        self._x_out[:] = a.x
        self._kf.P = a.P
        self._t = self._t_d = a.t
        self._dt = a.dt
        self._gyro = a.x[GYRO_BIAS].copy()  # the mean gyro at rest: the rate output is 0 until the next IMU sample
        self._baro_ref = a.baro_ref_m

    def _queue(self, t_valid: float, fuse: Callable[..., None], *args) -> None:
        heapq.heappush(self._pending, (t_valid, next(self._seq), fuse, args))
        self._fuse_due()
        self._refresh_output()

    def _fuse_due(self) -> None:
        """Fuse the queued measurements whose valid time is nearest the horizon state (or older)."""
        limit = self._t_d + 0.5 * self._dt
        while self._pending and self._pending[0][0] <= limit:
            t_valid, _, fuse, args = heapq.heappop(self._pending)
            if t_valid >= self._t_d - self._dt:  # older ones predate the filter: dropped
                fuse(t_valid, *args)

    def _refresh_output(self) -> None:
        if self._dirty:
            b = self._buf
            kernels.reintegrate(self._x_out, self._x, b.gyro, b.accel, b.dt, b.start, b.count, self._g)
            self._dirty = False

    def _update(self, name: str, t_valid: float, y: np.ndarray, H: np.ndarray, R: np.ndarray,
                fuse: bool = True) -> bool:
        """Gate one measurement with innovation y (k,) = measured - predicted and fuse it if it
        passes and ``fuse`` (False: a dropped sensor, tested only); True if it passed."""
        kf = self._kf
        prior = kf.P
        kf.update(y.reshape(-1, 1), R, H)
        ratio = kf.mahalanobis ** 2 / self._threshold[name]
        self._innovations[name] = Innovation(t_valid, y, kf.S.diagonal().copy(), ratio)
        if ratio > 1.0 or not fuse:
            kf.P = prior
        else:
            kernels.inject(self._x, kf.x.ravel())
            self._dirty = True
        kf.x = self._zero_dx
        return ratio <= 1.0

    def _fuse_gps_now(self, t_valid: float, pos: np.ndarray, vel: np.ndarray, R_pos: np.ndarray,
                      var_hgt: float) -> None:
        """North/east position and velocity; the height too while the baro is not fused."""
        record = self._records["gps"]
        fuse = not record.dropped
        x = self._x
        ok = self._update("gps_pos", t_valid, pos[0:2] - x[POS][:2], self._H_pos, R_pos, fuse)
        ok &= self._update("gps_vel", t_valid, vel - x[VEL], self._H_vel, self._R_vel, fuse)
        if self.failed("baro"):
            ok &= self._update("gps_hgt", t_valid, np.array([pos[2] - x[POS][2]]), self._H_hgt,
                               np.array([[var_hgt]]), fuse)
        self._judge("gps", ok, t_valid)

    def _judge(self, name: str, passed: bool, t_valid: float) -> None:
        """Count a sample's verdict and weigh the rejections (episodes) of the aiding sensors
        (not timed out): ``name`` rejected with another one rejecting too blames the prediction
        (``imu_inconsistent``) once both episodes last ``imu_inconsistent_s`` (neither dropped:
        FAILED or stale) or ``name``'s lasts ``innovation_fail_s``; alone for
        ``innovation_fail_s``, ``name`` is FAILED. At the onset of an inconsistency the estimate
        is reset to the aiding sensors (``_reset_covariance``)."""
        record = self._records[name]
        record.count(passed, t_valid)
        if passed or record.dropped:
            return
        cfg = self.config
        own = t_valid - record.episode_since
        others = [r for k, r in self._records.items() if k != name and r.in_episode and not r.timed_out(self._t)]
        if not others:
            record.failed = own >= cfg.innovation_fail_s
            return
        together = max((t_valid - r.episode_since for r in others if not r.dropped), default=0.0)
        if own >= cfg.innovation_fail_s or min(own, together) >= cfg.imu_inconsistent_s:
            if not self.imu_inconsistent:
                self._reset_covariance()
            self._inconsistent_t = t_valid

    def _reset_covariance(self, vertical: bool = False) -> None:
        """Position, velocity and accel bias (``vertical``: only their down / body z entries)
        uncorrelated, with variances ``reset_pos_std_m``, ``reset_vel_std_mps`` and
        ``reset_accel_bias_std`` squared (at least their own): the next aiding samples reset them."""
        P, cfg = self._kf.P, self.config
        for block, std in ((ERR_POS, cfg.reset_pos_std_m), (ERR_VEL, cfg.reset_vel_std_mps),
                           (ERR_ACCEL_BIAS, cfg.reset_accel_bias_std)):
            for i in range(block.start + 2 if vertical else block.start, block.stop):
                var = max(P[i, i], std ** 2)
                P[i, :] = 0.0
                P[:, i] = 0.0
                P[i, i] = var

    def _fuse_baro_now(self, t_valid: float, height: float) -> None:
        fuse = not self._records["baro"].dropped
        y = np.array([height - (self._x[BARO_OFFSET] - self._x[POS][2])])
        self._judge("baro", self._update("baro", t_valid, y, self._H_baro, self._R_baro, fuse), t_valid)

    def _fuse_mag_now(self, t_valid: float, field_frd: np.ndarray) -> None:
        """Heading of the field rotated into NED with the full estimated attitude.

        With R_true = Exp(dtheta) R_est the innovation is tan(I) (cos D dtheta_n + sin D dtheta_e)
        - dtheta_d (I inclination, D declination): the tilt terms carry the error a tilt error leaks
        into the measured heading. H uses the configured field direction, not the noisy sample,
        whose noise would otherwise rotate H against the near-singular tilt/accel-bias covariance.
        """
        m = kernels.rotation(self._x[QUAT]) @ field_frd
        y = np.array([wrap_pi(math.atan2(m[1], m[0]) - self.config.mag_declination_rad)])
        R = np.array([[self.config.mag_std_gauss ** 2 / (m[0] ** 2 + m[1] ** 2)]])
        fuse = not self._records["mag"].dropped
        self._judge("mag", self._update("mag", t_valid, y, self._H_mag, R, fuse), t_valid)
