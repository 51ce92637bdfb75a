"""The flight log (ULog, PX4's format): its schema, the per-step recorder and the reader.

Topics (timestamps in µs of sim time; PX4 topic and field names where PX4 has one):

MAVLink side, local NED (x north, y east, z down, m, origin at home), body FRD:
- ``vehicle_local_position_groundtruth``, ``vehicle_local_position`` (truth, EKF-fed controller
  state): x, y, z (m), vx, vy, vz (m/s), heading (rad, from north, clockwise). float.
- ``vehicle_attitude_groundtruth``, ``vehicle_attitude``: q[4] [w, x, y, z], FRD -> NED. float.
- ``trajectory_setpoint``: position[3] (m), velocity[3] (m/s), acceleration[3] (m/s^2), jerk[3]
  (m/s^3), yaw (rad), yawspeed (rad/s); NaN before arming (no reference). float.
- ``estimator_states``: states[N_NOMINAL] = the EKF's nominal state, n_states = N_NOMINAL,
  covariances[N_ERROR] = its error-state covariance diagonal (``Estimate.cov_diag``); sizes and
  layouts: autopilot/flight/estimator/kernels.py (position, velocity, quaternion FRD -> NED,
  gyro and accel bias FRD, baro offset; SI units). float.
- ``estimator_innovations``, ``estimator_innovation_variances``,
  ``estimator_innovation_test_ratios`` (same fields, as PX4): gps_hpos[2] (N, E m), gps_hvel[2]
  (N, E m/s), gps_vvel (D m/s), baro_vpos (m), heading (rad). Innovation = measured - predicted
  (PX4's sign is the opposite); a group's one test ratio fills each of its fields; NaN until
  tested. float.
- ``sensor_combined``: gyro_rad[3] (rad/s), accelerometer_m_s2[3] (specific force, m/s^2). FRD.
- ``vehicle_gps_position``: timestamp = delivery, timestamp_sample = valid time (timestamp minus
  the receiver delay); latitude_deg, longitude_deg, altitude_msl_m (WGS84, double), vel_n_m_s,
  vel_e_m_s, vel_d_m_s, eph, epv (m, NaN: unknown), fix_type, satellites_used.
- ``vehicle_air_data``: baro_alt_meter (ISA pressure altitude, m AMSL), baro_temp_celcius (deg C),
  baro_pressure_pa (Pa); NaN: unknown.
- ``sensor_mag``: x, y, z (gauss, FRD).
- ``vehicle_status``: nav_state (PX4 NAVIGATION_STATE of the mode, 255: none), arming_state
  (1 standby, 2 armed), coax_phase (index into PHASES, the commander's Phase values); written
  when it changes.
- ``mavlink_signing``: unsigned[2], bad[2], replayed[2] (uint32_t, index = link id: 0 GCS, 1 API):
  the frames each link dropped since start (``autopilot.mavlink.signing``); written when one
  is dropped (no rows: none dropped).
- ``failsafe_flags`` (PX4's topic, our fields: ``autopilot.commander.failsafe.FailsafeFlags``):
  one uint8_t per condition the commander's failsafes watch (1: it holds; battery_warning 0-3);
  written when a flag changes and at least every FAILSAFE_FLAGS_PERIOD_S.

Our own, the paper's frame W (z up, x east, y north), double, so that the paper's figures and
metrics come out of the log without re-deriving anything:
- ``coax_state_groundtruth``: q[8] = [x, y, z (m), phi, theta, psi, theta_p, theta_r (rad)],
  qd[8] (their rates), w[2] (rotor speeds, rad/s).
- ``coax_state_estimate``: q[8], qd[8]: the state the controller saw.
- ``coax_reference``: flat[15] = [pos, vel, acc, jerk, snap] (m, m/s, ...), yaw[3] = [psi,
  psi_dot, psi_ddot] (rad, rad/s, rad/s^2), q_ref[8] (feedforward coordinates).
- ``coax_actuator_command``, ``coax_actuator_applied`` (as commanded; as the plant applied them
  after saturation and rotor lag): tau_p, tau_r (N m), w1, w2 (rad/s).
- ``coax_hinge_encoder``: theta_p, theta_r (rad), the raw servo encoder angles.
- ``coax_wind``: wind_ned[3] (the air's velocity at the vehicle, m/s NED: the simulator's
  truth), airspeed (the body CoM's speed through the air, m/s); double; one row per step of a
  flight with wind, none in still air.

INFO: sys_name, ver_hw, the caller's keys (e.g. scenario, seed, estimator), and ours as text
(exact reprs): coax_airframe, coax_tau_max (N m), coax_w_max (rad/s), coax_gps_delay_s (s),
coax_home ("lat lon alt"), coax_tracking ("t0 t1", s).
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from autopilot.commander.arming import Phase
from autopilot.commander.failsafe import FLAG_NAMES, FailsafeFlags
from autopilot.commander.modes import Mode
from autopilot.flight.estimator.kernels import ACCEL_BIAS, BARO_OFFSET, GYRO_BIAS, N_ERROR, N_NOMINAL, POS, QUAT, VEL
from autopilot.flight.estimator.status import Estimate
from autopilot.logger.ulog import LogLevel, UlogWriter
from autopilot.mavlink.signing import Drops
from coax_cli.logfile import WriteErrorHandler
from coax_model import frames
from coax_model.airframe import Airframe
from coax_model.frames import Home
from coax_model.samples import BaroSample, BatterySample, GpsSample, ImuSample, MagSample, ServoSample

if TYPE_CHECKING:
    from coax_sim.runner import FlightData

PHASES = tuple(p.value for p in (Phase.DISARMED, Phase.ARMED, Phase.FLYING, Phase.LANDING))  # coax_phase numbers
NAV_STATE = {Mode.POSITION: 2, Mode.MISSION: 3, Mode.HOLD: 4, Mode.RETURN: 5, Mode.OFFBOARD: 14,
             Mode.TAKEOFF: 17, Mode.LAND: 18}  # PX4 vehicle_status NAVIGATION_STATE_*
NAV_STATE_NONE = 255
FAILSAFE_FLAGS_PERIOD_S = 1.0  # failsafe_flags is written at least this often (sim s), and on a change
ARMING_STANDBY, ARMING_ARMED = 1, 2

_LOCAL_POSITION = [(n, "float") for n in ("x", "y", "z", "vx", "vy", "vz", "heading")]
_ATTITUDE = [("q", "float[4]")]
_ACTUATORS = [(n, "double") for n in ("tau_p", "tau_r", "w1", "w2")]
_INNOVATIONS = [("gps_hpos", "float[2]"), ("gps_hvel", "float[2]"), ("gps_vvel", "float"),
                ("baro_vpos", "float"), ("heading", "float")]

TOPICS: dict[str, list[tuple[str, str]]] = {
    "vehicle_local_position_groundtruth": _LOCAL_POSITION,
    "vehicle_attitude_groundtruth": _ATTITUDE,
    "coax_state_groundtruth": [("q", "double[8]"), ("qd", "double[8]"), ("w", "double[2]")],
    "vehicle_local_position": _LOCAL_POSITION,
    "vehicle_attitude": _ATTITUDE,
    "coax_state_estimate": [("q", "double[8]"), ("qd", "double[8]")],
    "trajectory_setpoint": [("position", "float[3]"), ("velocity", "float[3]"),
                            ("acceleration", "float[3]"), ("jerk", "float[3]"), ("yaw", "float"),
                            ("yawspeed", "float")],
    "coax_reference": [("flat", "double[15]"), ("yaw", "double[3]"), ("q_ref", "double[8]")],
    "coax_actuator_command": _ACTUATORS,
    "coax_actuator_applied": _ACTUATORS,
    "vehicle_status": [("nav_state", "uint8_t"), ("arming_state", "uint8_t"), ("coax_phase", "uint8_t")],
    "failsafe_flags": [(name, "uint8_t") for name in FLAG_NAMES],
    "estimator_states": [("states", f"float[{N_NOMINAL}]"), ("n_states", "uint8_t"),
                         ("covariances", f"float[{N_ERROR}]")],
    "estimator_innovations": _INNOVATIONS,
    "estimator_innovation_variances": _INNOVATIONS,
    "estimator_innovation_test_ratios": _INNOVATIONS,
    "sensor_combined": [("gyro_rad", "float[3]"), ("accelerometer_m_s2", "float[3]")],
    "vehicle_gps_position": [("timestamp_sample", "uint64_t"), ("latitude_deg", "double"),
                             ("longitude_deg", "double"), ("altitude_msl_m", "double"),
                             ("vel_n_m_s", "float"), ("vel_e_m_s", "float"), ("vel_d_m_s", "float"),
                             ("eph", "float"), ("epv", "float"), ("fix_type", "uint8_t"),
                             ("satellites_used", "uint8_t")],
    "vehicle_air_data": [("baro_alt_meter", "float"), ("baro_temp_celcius", "float"),
                         ("baro_pressure_pa", "float")],
    "sensor_mag": [("x", "float"), ("y", "float"), ("z", "float")],
    "coax_hinge_encoder": [("theta_p", "double"), ("theta_r", "double")],
    "coax_wind": [("wind_ned", "double[3]"), ("airspeed", "double")],
    "battery_status": [("voltage_v", "float"), ("current_a", "float"), ("discharged_mah", "float"),
                       ("remaining", "float")],
    "mavlink_signing": [("unsigned", "uint32_t[2]"), ("bad", "uint32_t[2]"), ("replayed", "uint32_t[2]")],
}
_NAN7 = [math.nan] * 7

SensorSample = ImuSample | GpsSample | BaroSample | MagSample | ServoSample | BatterySample  # what the log records
TopicWrite = Callable[[int, Sequence[float]], None]  # a topic's ``write``: (timestamp µs, flat field values)


def _us(t: float) -> int:
    return round(t * 1e6)


def _quat_zyx(roll: float, pitch: float, yaw: float) -> list[float]:
    """[w, x, y, z] of Rz(yaw) Ry(pitch) Rx(roll) (rad): the FRD -> NED attitude of MAVLink Euler
    angles (frames.euler_ned_from_paper), without building the matrix (a few µs cheaper)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


class FlightUlog:
    """Records one flight into a ULog file (schema: the module docstring). Per-step methods
    take paper-frame arrays (truth, controller state, reference) and the MAVLink-frame samples
    and estimates; they convert through ``coax_model.frames``. ``airframe``: the limits, GPS
    delay and name written into INFO; ``tracking``: the metrics window (s); ``on_write_error``:
    told once when a write fails (the log stops; coax_cli/logfile.py)."""

    def __init__(self, path: str | os.PathLike, params: dict[str, int | float],
                 info: dict[str, str | int], *, airframe: Airframe, home: Home = Home(),
                 tracking: tuple[float, float] = (0.0, 0.0), start_time_us: int = 0,
                 on_write_error: WriteErrorHandler | None = None):
        ours = {"coax_airframe": airframe.name, "coax_tau_max": repr(airframe.servo.tau_max),
                "coax_w_max": repr(airframe.rotor.w_max),
                "coax_gps_delay_s": repr(airframe.sensors.gps.delay_s),
                "coax_home": f"{home.lat_deg!r} {home.lon_deg!r} {home.alt_m!r}",
                "coax_tracking": f"{float(tracking[0])!r} {float(tracking[1])!r}"}
        self._log = UlogWriter(path, start_time_us, {"sys_name": "coax-sitl", "ver_hw": "SITL",
                                                     **info, **ours}, params,
                               on_write_error=on_write_error)
        self._home, self._gps_delay = home, airframe.sensors.gps.delay_s
        w = {name: self._log.add_topic(name, fields).write for name, fields in TOPICS.items()}
        self._w = w
        self._status: tuple[str, Mode | None] | None = None
        self._failsafe: tuple[FailsafeFlags, float] | None = None  # the last written, and when (s)
        self._by_type: dict[type, Callable[[Any], None]] = {  # the writer of each sample type
            ImuSample: self._imu, GpsSample: self._gps, BaroSample: self._baro, MagSample: self._mag,
            ServoSample: self._servo, BatterySample: self._battery}

    # ---------------------------------------------------------------- per step
    def step(self, t: float, truth: np.ndarray | None, estimate: np.ndarray, reference: np.ndarray,
             reference_yaw: np.ndarray, q_ref: np.ndarray, command: np.ndarray,
             applied: np.ndarray | None, phase: str, mode: Mode | None = None) -> None:
        """One controller step at sim time t (s). truth (18,) [q, qd, w1, w2] or None (not
        known here); estimate (16,) [q, qd]; reference (15,) flat output and reference_yaw (3,)
        (NaN before arming); q_ref (8,); command, applied (4,) [tau_p, tau_r, w1, w2] (applied:
        None if not known); phase: the commander phase (PHASES); mode: the flight mode."""
        ts = _us(t)
        w = self._w
        if truth is not None:
            true_x = truth.tolist()
            self._state(ts, true_x, w["vehicle_local_position_groundtruth"], w["vehicle_attitude_groundtruth"])
            w["coax_state_groundtruth"](ts, true_x)
        est_x = estimate.tolist()
        self._state(ts, est_x, w["vehicle_local_position"], w["vehicle_attitude"])
        w["coax_state_estimate"](ts, est_x)
        ned = frames.enu_to_ned(reference[:12].reshape(4, 3)).ravel().tolist()
        psi, psi_dot = float(reference_yaw[0]), float(reference_yaw[1])
        yaw = frames.euler_ned_from_paper(0.0, 0.0, psi)[2]
        w["trajectory_setpoint"](ts, [*ned, yaw, -psi_dot])  # heading = pi/2 - psi: rate -psi_dot
        w["coax_reference"](ts, [*reference.tolist(), *reference_yaw.tolist(), *q_ref.tolist()])
        w["coax_actuator_command"](ts, command.tolist())
        if applied is not None:
            w["coax_actuator_applied"](ts, applied.tolist())
        if (phase, mode) != self._status:
            self._status = (phase, mode)
            w["vehicle_status"](ts, [NAV_STATE_NONE if mode is None else NAV_STATE[mode],
                                     ARMING_STANDBY if phase == Phase.DISARMED.value else ARMING_ARMED,
                                     PHASES.index(phase)])

    def failsafe(self, t: float, flags: FailsafeFlags) -> None:
        """The failsafe flags at sim time t (s): written if they changed or FAILSAFE_FLAGS_PERIOD_S
        has passed since the last row."""
        last = self._failsafe
        if last is not None and last[0] == flags and t - last[1] < FAILSAFE_FLAGS_PERIOD_S:
            return
        self._failsafe = (flags, t)
        self._w["failsafe_flags"](_us(t), flags.values())

    def _state(self, ts: int, x: list[float], position: TopicWrite, attitude: TopicWrite) -> None:
        """Local position and attitude (NED/FRD) of a paper state x = [q, qd, ...] (list)."""
        ned = frames.enu_to_ned(np.array((x[0:3], x[8:11]))).ravel().tolist()
        roll, pitch, yaw = frames.euler_ned_from_paper(x[3], x[4], x[5])
        position(ts, [*ned, yaw])
        attitude(ts, _quat_zyx(roll, pitch, yaw))

    def estimator(self, t: float, est: Estimate) -> None:
        """The EKF's state, covariance diagonal and last innovations at sim time t (s)."""
        ts, w = _us(t), self._w
        x = np.empty(N_NOMINAL)
        x[POS], x[VEL], x[QUAT] = est.pos_ned, est.vel_ned, est.quat_ned_frd
        x[GYRO_BIAS], x[ACCEL_BIAS], x[BARO_OFFSET] = est.gyro_bias_frd, est.accel_bias_frd, est.baro_offset_m
        w["estimator_states"](ts, [*x.tolist(), N_NOMINAL, *est.cov_diag.tolist()])
        value, variance, ratio = list(_NAN7), list(_NAN7), list(_NAN7)
        for key, (i, j) in (("gps_pos", (0, 2)), ("gps_vel", (2, 5)), ("baro", (5, 6)), ("mag", (6, 7))):
            inn = est.innovations.get(key)
            if inn is not None:
                value[i:j], variance[i:j] = inn.value.tolist(), inn.variance.tolist()
                ratio[i:j] = [inn.test_ratio] * (j - i)
        w["estimator_innovations"](ts, value)
        w["estimator_innovation_variances"](ts, variance)
        w["estimator_innovation_test_ratios"](ts, ratio)

    def sensor(self, sample: SensorSample) -> None:
        """One raw sensor sample (MAVLink frames), at its own time."""
        try:
            write = self._by_type[type(sample)]
        except KeyError:
            raise TypeError(f"not a sensor sample: {type(sample).__name__}") from None
        write(sample)

    def _imu(self, s: ImuSample) -> None:
        self._w["sensor_combined"](_us(s.t), [*s.gyro_frd.tolist(), *s.accel_frd.tolist()])

    def _gps(self, s: GpsSample) -> None:
        ts = _us(s.t)
        self._w["vehicle_gps_position"](ts, [ts - _us(self._gps_delay), s.lat_deg, s.lon_deg, s.alt_m,
                                             *s.vel_ned.tolist(), s.eph_m, s.epv_m, s.fix_type, s.satellites])

    def _battery(self, s: BatterySample) -> None:
        self._w["battery_status"](_us(s.t), [s.voltage_v, s.current_a, s.used_mah, s.remaining])

    def _baro(self, s: BaroSample) -> None:
        self._w["vehicle_air_data"](_us(s.t), [s.pressure_alt_m, s.temperature_c, s.pressure_pa])

    def _mag(self, s: MagSample) -> None:
        self._w["sensor_mag"](_us(s.t), s.field_frd_gauss.tolist())

    def _servo(self, s: ServoSample) -> None:
        self._w["coax_hinge_encoder"](_us(s.t), s.angles.tolist())

    # ---------------------------------------------------------------- events
    def wind(self, t: float, wind_w: np.ndarray, airspeed: float) -> None:
        """The air's velocity wind_w (m/s, W z up) and the airspeed (m/s) at sim time t (s)."""
        self._w["coax_wind"](_us(t), [*frames.enu_to_ned(wind_w), airspeed])

    def param(self, name: str, value: int | float) -> None:
        """A parameter changed (dated by the samples logged before it)."""
        self._log.set_param(name, value)

    def signing(self, t: float, drops: Sequence[Drops]) -> None:
        """The signing drop counters of each link (index = link id) at sim time t (s)."""
        self._w["mavlink_signing"](_us(t), [*(d.unsigned for d in drops), *(d.bad for d in drops),
                                            *(d.replayed for d in drops)])

    def text(self, t: float, severity: LogLevel | int, msg: str) -> None:
        """A text message (syslog severity 0..7) at sim time t (s)."""
        self._log.log(severity, msg, _us(t))

    def close(self) -> None:
        self._log.close()

    def __enter__(self) -> FlightUlog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_flight(data: FlightData, path: str | os.PathLike, params: dict[str, int | float],
                 info: dict[str, str | int], *, airframe: Airframe, home: Home = Home(),
                 texts: Iterable[tuple[float, int, str]] = ()) -> None:
    """Write an in-process flight (a ``coax_sim.runner.FlightData``) as a ULog, through the
    same recorder. Its raw sensor rows become samples again (GPS: fix 3, eph/epv and
    satellites unknown; baro: pressure and temperature unknown); it holds no EKF internals
    and no magnetometer, so those topics stay empty; its wind rows (if any) go to ``coax_wind``.
    ``texts``: logged messages (t s, syslog
    severity = MAV_SEVERITY, text), e.g. the simulator's crash."""
    delay = airframe.sensors.gps.delay_s
    with FlightUlog(path, params, info, airframe=airframe, home=home, tracking=data.tracking) as log:
        for k in range(len(data.t)):
            log.step(float(data.t[k]), data.truth[k], data.estimate[k], data.reference[k],
                     data.reference_yaw[k], data.q_ref[k], data.command[k], data.applied[k],
                     str(data.phase[k]))
        for r in data.imu:
            log.sensor(ImuSample(float(r[0]), r[1:4], r[4:7]))
        for r in data.gps:
            lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(r[1:4]), home)
            log.sensor(GpsSample(float(r[0]) + delay, lat, lon, alt, frames.enu_to_ned(r[4:7]), 3,
                                 math.nan, math.nan, 0))
        for r in data.baro:
            log.sensor(BaroSample(float(r[0]), math.nan, math.nan, float(r[1]) + home.alt_m))
        for k in range(len(data.wind)):
            log.wind(float(data.t[k]), data.wind[k], float(data.airspeed[k]))
        for t, severity, text in texts:
            log.text(t, severity, text)


@dataclass
class EstimatorSeries:
    """The EKF topics read back (MAVLink frames; layouts as in the module docstring)."""
    t: np.ndarray  # (m,) s
    states: np.ndarray  # (m, N_NOMINAL)
    covariances: np.ndarray  # (m, N_ERROR)
    innovations: np.ndarray  # (m, 7) [gps_hpos(2), gps_hvel(2), gps_vvel, baro_vpos, heading]
    variances: np.ndarray  # (m, 7)
    test_ratios: np.ndarray  # (m, 7)


@dataclass
class LoggedFlight:
    """A flight read back from its ULog: ``FlightData``'s fields (paper frames, SI units; rows
    of the steps, raw sensor rows in W), plus what only the log holds."""
    t: np.ndarray
    truth: np.ndarray  # (n, 18), NaN where the log has no ground truth
    estimate: np.ndarray
    reference: np.ndarray
    reference_yaw: np.ndarray
    q_ref: np.ndarray
    command: np.ndarray
    applied: np.ndarray  # (n, 4), NaN where not logged
    phase: np.ndarray
    tracking: tuple[float, float]
    imu: np.ndarray  # [t, accel_frd(3), gyro_frd(3)]
    gps: np.ndarray  # [t_valid, pos_w(3), vel_w(3)]
    baro: np.ndarray  # [t, height above home]
    mag: np.ndarray  # [t, field_frd(3)] gauss
    ekf: EstimatorSeries
    tau_max: float  # servo torque limit, N m
    w_max: float  # rotor speed limit, rad/s
    info: dict[str, Any] = field(default_factory=dict)
    params: dict[str, int | float] = field(default_factory=dict)
    # coax_wind's rows, one per step from the first (as FlightData's; none in still air)
    wind: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the air's velocity, m/s W z up
    airspeed: np.ndarray = field(default_factory=lambda: np.zeros(0))  # m/s


def read_flight(path: str | os.PathLike) -> LoggedFlight:
    """Read a flight log written by :class:`FlightUlog` (pyulog)."""
    from pyulog import ULog

    ulog = ULog(os.fspath(path), list(TOPICS))
    topics = {d.name: d.data for d in ulog.data_list}
    info = dict(ulog.msg_info_dict)
    home = Home(*map(float, info["coax_home"].split()))

    def cols(topic: str, name: str, n: int | None = None, rows: int = 0) -> np.ndarray:
        """(m, n) float64 of an array field (n given) or (m,) of a scalar; NaN rows if not logged."""
        d = topics.get(topic)
        if d is None:
            return np.full((rows, n) if n else rows, np.nan)
        if n is None:
            return d[name].astype(float)
        return np.column_stack([d[f"{name}[{i}]"] for i in range(n)]).astype(float)

    def times(topic: str) -> np.ndarray:
        d = topics.get(topic)
        return d["timestamp"] / 1e6 if d is not None else np.zeros(0)

    def rows(topic: str, *names: str) -> np.ndarray:
        return np.column_stack([times(topic), *(cols(topic, n, rows=len(times(topic))) for n in names)])

    t = times("coax_state_estimate")
    n = len(t)
    status_t, phase_ids = times("vehicle_status"), cols("vehicle_status", "coax_phase").astype(int)
    phase = np.array(PHASES)[phase_ids[np.searchsorted(status_t, t, side="right") - 1]]
    gps = topics.get("vehicle_gps_position")
    gps_t = gps["timestamp_sample"] / 1e6 if gps is not None else np.zeros(0)
    gps_pos = frames.ned_to_enu(frames.geodetic_to_ned(cols("vehicle_gps_position", "latitude_deg"),
                                                       cols("vehicle_gps_position", "longitude_deg"),
                                                       cols("vehicle_gps_position", "altitude_msl_m"), home).T)
    gps_vel = frames.ned_to_enu(np.column_stack([cols("vehicle_gps_position", f"vel_{a}_m_s") for a in "ned"]))
    ekf_t = times("estimator_states")
    t0, t1 = (float(v) for v in info["coax_tracking"].split())
    innov = [np.column_stack([cols(topic, "gps_hpos", 2, len(ekf_t)), cols(topic, "gps_hvel", 2, len(ekf_t)),
                              *(cols(topic, f, rows=len(ekf_t)) for f in ("gps_vvel", "baro_vpos", "heading"))])
             for topic in ("estimator_innovations", "estimator_innovation_variances",
                           "estimator_innovation_test_ratios")]
    return LoggedFlight(
        t=t,
        truth=np.column_stack([cols("coax_state_groundtruth", "q", 8, n), cols("coax_state_groundtruth", "qd", 8, n),
                               cols("coax_state_groundtruth", "w", 2, n)]),
        estimate=np.column_stack([cols("coax_state_estimate", "q", 8), cols("coax_state_estimate", "qd", 8)]),
        reference=cols("coax_reference", "flat", 15), reference_yaw=cols("coax_reference", "yaw", 3),
        q_ref=cols("coax_reference", "q_ref", 8),
        command=np.column_stack([cols("coax_actuator_command", f) for f in ("tau_p", "tau_r", "w1", "w2")]),
        applied=np.column_stack([cols("coax_actuator_applied", f, rows=n) for f in ("tau_p", "tau_r", "w1", "w2")]),
        phase=phase, tracking=(t0, t1),
        imu=np.column_stack([times("sensor_combined"), cols("sensor_combined", "accelerometer_m_s2", 3, 0),
                             cols("sensor_combined", "gyro_rad", 3, 0)]).reshape(-1, 7),
        gps=np.column_stack([gps_t, gps_pos.reshape(-1, 3), gps_vel.reshape(-1, 3)]),
        baro=np.column_stack([times("vehicle_air_data"),
                              cols("vehicle_air_data", "baro_alt_meter", rows=0) - home.alt_m]),
        mag=rows("sensor_mag", "x", "y", "z"),
        ekf=EstimatorSeries(ekf_t, cols("estimator_states", "states", N_NOMINAL, len(ekf_t)),
                            cols("estimator_states", "covariances", N_ERROR, len(ekf_t)), *innov),
        tau_max=float(info["coax_tau_max"]), w_max=float(info["coax_w_max"]),
        info=info, params=dict(ulog.initial_parameters),
        wind=frames.ned_to_enu(cols("coax_wind", "wind_ned", 3, 0).reshape(-1, 3)),
        airspeed=cols("coax_wind", "airspeed", rows=0))
