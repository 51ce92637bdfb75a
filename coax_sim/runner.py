"""In-process flight runner: the truth plant and the flight stack in one loop, deterministic.

Per controller period (1 / rate, 4 ms by default): the flight stack reads the state, returns a
command, and the plant integrates its 1 kHz physics substeps with that command held. A crash or a
plant fault (``sitl.core``) ends the flight there, with its text in the result. Scheduled faults
(``sitl.fault_schedule``) are the core's (``SimulatorCore.schedule``); there is no commander here,
so only the flight stack (its guarded fallback, the EKF's checks) answers them.

A push (``sitl.disturbance.Push``) is the core's too (``SimulatorCore.schedule_push``);
``fly_pushed`` flies a scenario with one and the same seed without it, and adds the pushed
flight's deviation from the free one to its metrics (``metrics.push_metrics``).

Wind (``sitl.wind.WindConfig``) is the core's as well; a windy flight's data get the air's
velocity and the airspeed per step (``FlightData.wind``, ``airspeed``; empty in still air) and its
metrics the settings (key "wind").
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from autopilot.commander.arming import Phase
from autopilot.flight.control.design import ControllerConfig
from autopilot.flight.stack import ESTIMATORS, FlightStack
from autopilot.logger.flight_log import SensorLog
from coax_link.wire import ActuatorScaling, quantize_command, quantize_samples
from coax_model.airframe import Airframe
from coax_sim.metrics import push_metrics, run_metrics
from coax_sim.scenarios import ScenarioDriver, ScenarioParams, build_script, ground_position
from sitl.core import SimulatorCore, crash_text, fault_text
from sitl.disturbance import Push
from sitl.fault_schedule import Fault
from sitl.wind import WindConfig

# sim s after the script's land command before an in-process flight gives up waiting for the
# disarm (the flight ends at the disarm; an EKF helix lands from its top in about 21 s)
LAND_TIMEOUT_S = 60.0
PUSH_DELAY_S = 5.0  # a push starts this long into the scenario's tracking window, s


@dataclass
class FlightData:
    """Time series, one row per controller step (paper frames, SI units)."""
    t: np.ndarray  # (n,) s
    truth: np.ndarray  # (n, 18) plant state [q, qd, w1, w2]
    estimate: np.ndarray  # (n, 16) the state the controller saw [q, qd]
    reference: np.ndarray  # (n, 15) flat output [pos, vel, acc, jerk, snap]
    reference_yaw: np.ndarray  # (n, 3) [yaw, yaw_rate, yaw_acc]
    q_ref: np.ndarray  # (n, 8) feedforward reference coordinates
    command: np.ndarray  # (n, 4) [tau_p, tau_r, w1, w2] as commanded
    applied: np.ndarray  # (n, 4) as the plant applied them (saturation, rotor lag)
    phase: np.ndarray  # (n,) commander phase names
    tracking: tuple[float, float] = (0.0, 0.0)
    # raw sensors (EKF flights): IMU rows [t, accel_frd(3), gyro_frd(3)]; GPS rows
    # [t_valid, pos_w(3), vel_w(3)] (converted to W z-up, at the fix's valid time); baro rows
    # [t, height_w] (ISA altitude above home)
    imu: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    gps: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    baro: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    # the air's velocity (m/s, W z up) and the body CoM's airspeed (m/s) per step; no rows in still air
    wind: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    airspeed: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def save(self, path) -> None:
        np.savez_compressed(path, **{k: v for k, v in self.__dict__.items()})


@dataclass
class FlightResult:
    data: FlightData
    metrics: dict = field(default_factory=dict)
    crash: str | None = None  # "crash at t = ..., impact ... m/s (part)" if the vehicle crashed
    fault: str | None = None  # "physics stopped: <the plant's fault>" if the plant faulted
    # the simulator's (t s, MAV_SEVERITY, text): failures applied, the crash, the fault
    events: list[tuple[float, int, str]] = field(default_factory=list)


def fly(scenario: str, *, params: ScenarioParams = ScenarioParams(), plant_airframe: Airframe,
        autopilot_airframe: Airframe | None = None, controller: ControllerConfig = ControllerConfig(),
        estimator: str = "truth", sensor_preset: str = "paper", seed: int = 0,
        progress: Callable[[str], None] | None = None,
        progress_every_s: float = 10.0, max_time_s: float | None = None,
        command_delay: int = 0, faults: Sequence[Fault] = (), push: Push | None = None,
        wind: WindConfig | None = None) -> FlightResult:
    """Fly a scenario in one process and return the flight data and metrics.

    ``command_delay`` (0 or 1 controller periods) makes the loop's latency real: the command
    computed at step k acts during step k + 1. ``faults`` are applied at their sim times, the
    ``push`` during its interval; ``wind``: the air (None: still air).
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"unknown estimator {estimator!r}; choose from {', '.join(ESTIMATORS)}")
    wall0 = time.perf_counter()
    ap_airframe = autopilot_airframe or plant_airframe
    core = SimulatorCore(plant_airframe, seed=seed, sensor_preset=sensor_preset, sensors=estimator == "ekf",
                         wind=wind)
    core.schedule(faults)
    core.schedule_push(push)
    plant = core.plant
    stack = FlightStack(ap_airframe, controller, estimator=estimator, home=core.home)
    log = SensorLog(core.home, core.sensor_config.gps.delay_s)
    dt = 1.0 / controller.rate_hz
    if abs(dt - core.period) > 1e-12:
        raise ValueError("the controller runs at the sensor rate")
    # each side scales the actuator controls with its own airframe, as over the wire
    ap_scaling, sim_scaling = ActuatorScaling.from_airframe(ap_airframe), ActuatorScaling.from_airframe(plant_airframe)
    script = build_script(scenario, ground_position(ap_airframe), params)
    t_stop = max_time_s if max_time_s is not None else script.t_land + LAND_TIMEOUT_S
    n_max = int(np.ceil(t_stop / dt)) + 1
    rows = {k: np.zeros((n_max,) + s) for k, s in dict(
        t=(), truth=(18,), estimate=(16,), reference=(15,), reference_yaw=(3,), q_ref=(8,),
        command=(4,), applied=(4,)).items()}
    phases = np.empty(n_max, dtype=object)
    n_air = n_max if wind is not None else 0
    air = {"wind": np.zeros((n_air, 3)), "airspeed": np.zeros(n_air)}
    next_report = progress_every_s
    events: list[tuple[float, int, str]] = []
    disarmed_at = None
    driver = ScenarioDriver(stack, script)
    k = 0
    pending = np.zeros(4)
    for k in range(n_max):
        t = core.t
        samples, _ = core.sensor_step(want_truth=False)
        if estimator == "truth":
            stack.set_truth(plant.q.copy(), plant.qd.copy())
        if samples:
            for sample in quantize_samples(samples):  # exactly what crosses the wire
                stack.handle(sample)
                log.add(sample)
        driver.update(t)
        cmd = stack.step(t)
        armed = stack.arming.armed
        ref = stack.reference  # None until armed
        rows["t"][k] = t
        rows["truth"][k] = plant.state
        rows["estimate"][k, :8], rows["estimate"][k, 8:] = stack.q, stack.qd
        rows["reference"][k] = ref.stack().ravel() if ref else np.nan
        rows["reference_yaw"][k] = ref.yaw3() if ref else np.nan
        rows["q_ref"][k] = stack.controller.q_ref
        rows["command"][k] = cmd
        wire_cmd = quantize_command(cmd, ap_scaling, armed, sim_scaling)
        if command_delay:
            wire_cmd, pending = pending, wire_cmd  # what acts now was computed one period ago
        core.apply(wire_cmd, armed)
        rows["applied"][k] = core.applied_inputs()
        if wind is not None:
            air["wind"][k], air["airspeed"][k] = core.wind_w, core.airspeed
        phases[k] = phase = stack.phase.value
        core.advance()
        for event in core.take_events():
            events.append((event.t, event.severity, event.text))
            if progress:
                progress(event.text)
        if plant.crash is not None or plant.fault is not None:
            break
        if progress and t >= next_report:
            next_report += progress_every_s
            rtf = t / max(time.perf_counter() - wall0, 1e-9)
            progress(f"t = {t:6.1f} s  rtf {rtf:5.0f}x  phase {stack.phase.value:9s} "
                     f"pos = ({plant.q[0]:+.3f}, {plant.q[1]:+.3f}, {plant.q[2]:+.3f}) m")
        if driver.done and phase == Phase.DISARMED.value:
            disarmed_at = disarmed_at if disarmed_at is not None else t
            if t - disarmed_at >= 0.5:
                break
    n = k + 1
    data = FlightData(**{key: v[:n] for key, v in rows.items()}, phase=phases[:n].astype(str),
                      tracking=script.tracking, **log.arrays(), **{key: v[:n] for key, v in air.items()})
    crash = crash_text(plant.crash) if plant.crash is not None else None
    out = run_metrics(data, plant_airframe, scenario=scenario, seed=seed, estimator=estimator,
                      feedforward=controller.feedforward, dt=dt, wall_time_s=time.perf_counter() - wall0,
                      sensor_preset=sensor_preset, crash=crash, faults=faults)
    if wind is not None:
        out["wind"] = wind.settings()
    return FlightResult(data, out, crash, fault_text(plant.fault) if plant.fault is not None else None, events)


def push_start_s(scenario: str, params: ScenarioParams, airframe: Airframe) -> float:
    """When a scenario's push starts: PUSH_DELAY_S into its tracking window (sim s), for the
    autopilot's airframe (the script's ground position is its)."""
    return build_script(scenario, ground_position(airframe), params).tracking[0] + PUSH_DELAY_S


def fly_pushed(scenario: str, force_n: float, duration_s: float, *, plant_airframe: Airframe,
               params: ScenarioParams = ScenarioParams(), autopilot_airframe: Airframe | None = None,
               progress: Callable[[str], None] | None = None, **fly_args) -> tuple[FlightResult, FlightResult]:
    """Fly a scenario pushed by force_n (N, towards +x = east) for duration_s (s) from
    ``push_start_s``, then the same flight (seed, controller, ...: ``fly_args`` go to both
    ``fly`` calls) without the push. Returns (pushed, free); the pushed flight's metrics get
    ``push_metrics`` (push_peak_dev_m and the push)."""
    push = Push(force_n, duration_s, push_start_s(scenario, params, autopilot_airframe or plant_airframe))
    args = dict(params=params, plant_airframe=plant_airframe, autopilot_airframe=autopilot_airframe,
                progress=progress, **fly_args)
    pushed = fly(scenario, push=push, **args)
    if progress:
        progress("the same flight without the push")
    free = fly(scenario, **args)
    pushed.metrics.update(push_metrics(pushed.data, free.data, push))
    return pushed, free
