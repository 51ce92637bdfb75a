"""Split flights: the same scenario through the two processes (``coax-sitl`` and
``coax-autopilot run``) over PX4's simulator protocol, merged into the same FlightData and
metrics as an in-process flight. Processes are started and stopped here; nothing is left
running (SIGTERM, then SIGKILL after a grace period)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.flight.control.design import ControllerConfig
from coax_cli.flight_flags import CONTROLLER_FLAGS, SCENARIO_FLAGS
from coax_model.airframe import load_airframe
from coax_sim.metrics import run_metrics
from coax_sim.runner import FlightData, FlightResult
from coax_sim.scenarios import ScenarioParams, build_script, ground_position
from sitl.cli import fault_argv, wind_argv
from sitl.core import CRASH_PREFIX, FAULT_PREFIX
from sitl.fault_schedule import Fault
from sitl.truth_log import TRUTH_FILE, read_truth
from sitl.wind import WindConfig

READY_TIMEOUT_S = 30.0


def _stop(proc: subprocess.Popen, grace_s: float = 5.0) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def fly_split(scenario: str, *, out_dir: Path, params: ScenarioParams = ScenarioParams(),
              airframe_path: str | None = None, autopilot_airframe_path: str | None = None,
              estimator: str = "ekf", sensor_preset: str = "paper", seed: int = 0, instance: int = 0,
              speed_factor: float = 0.0, controller: ControllerConfig = ControllerConfig(),
              controller_preset: str | None = None, cpu: int | None = None, timeout_s: float = 600.0,
              progress=None, faults: Sequence[Fault] = (), wind: WindConfig | None = None) -> FlightResult:
    """Run both processes for one scenario; returns the merged flight and its metrics. The
    autopilot gets ``params``, ``controller`` and ``controller_preset`` (``--controller``) as its
    flags (ValueError for a controller setting no flag carries), the simulator ``faults`` as its
    ``--fault`` flags and ``wind`` as its wind flags (the data then get the truth log's wind and
    airspeed, the metrics the settings)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    py = sys.executable
    sim_cmd = [py, "-m", "sitl.cli", "serve", "--instance", str(instance), "--speed-factor", str(speed_factor),
               "--seed", str(seed), "--sensor-preset", sensor_preset, "--log-dir", str(out_dir), *fault_argv(faults),
               *wind_argv(wind)]
    ap_cmd = [py, "-m", "autopilot.app.cli", "run", "--instance", str(instance), "--scenario", scenario,
              "--estimator", estimator, "--log-dir", str(out_dir), *SCENARIO_FLAGS.argv(params),
              *CONTROLLER_FLAGS.argv(controller), *(("--controller", controller_preset) if controller_preset else ())]
    if airframe_path:
        sim_cmd += ["--airframe", airframe_path]
    ap_airframe_path = autopilot_airframe_path or airframe_path
    if ap_airframe_path:
        ap_cmd += ["--airframe", ap_airframe_path]
    if cpu is not None:  # both on one core: the cheapest lockstep round trips (docs/px4-reference.md#lockstep-costs)
        sim_cmd += ["--cpu", str(cpu)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    wall0 = time.perf_counter()
    sim_log_path = out_dir / "sitl.log"
    sim_log = open(sim_log_path, "w")
    sim = subprocess.Popen(sim_cmd, stdout=sim_log, stderr=subprocess.STDOUT, text=True, env=env)
    ap = None
    try:
        t_ready = time.monotonic() + READY_TIMEOUT_S
        while "simulator on" not in sim_log_path.read_text():  # it has bound its port
            if sim.poll() is not None:
                raise RuntimeError(f"coax-sitl exited early (code {sim.returncode}):\n{sim_log_path.read_text()}")
            if time.monotonic() > t_ready:
                raise TimeoutError("coax-sitl did not start")
            time.sleep(0.02)
        pre = ["taskset", "-c", str(cpu)] if cpu is not None else []
        ap = subprocess.Popen(pre + ap_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              bufsize=1)
        lines, t_end = [], time.monotonic() + timeout_s
        assert ap.stdout is not None  # stdout=PIPE
        for line in ap.stdout:  # progress lines to the console as they come
            lines.append(line)
            if line.startswith("autopilot: t =") and progress is not None:
                progress(line.rstrip())
            if time.monotonic() > t_end:
                raise TimeoutError(f"coax-autopilot did not finish within {timeout_s:g} s")
        ap.wait()
        ap_out = "".join(lines)
        if ap.returncode != 0:
            raise RuntimeError(f"coax-autopilot failed (code {ap.returncode}):\n{ap_out}")
    finally:
        if ap is not None:
            _stop(ap)
        _stop(sim)
        sim_log.close()
    wall = time.perf_counter() - wall0
    ap_af = load_airframe(ap_airframe_path)
    plant_af = load_airframe(airframe_path)
    script = build_script(scenario, ground_position(ap_af), params)
    data = merge_logs(out_dir, script.tracking, wind=wind is not None)
    events = simulator_events(out_dir)
    crash = next((text for _, _, text in events if text.startswith(CRASH_PREFIX)), None)
    fault = next((text for _, _, text in events if text.startswith(FAULT_PREFIX)), None)
    out = run_metrics(data, plant_af, scenario=scenario, seed=seed, estimator=estimator,
                      feedforward=controller.feedforward, dt=data.t[1] - data.t[0],
                      wall_time_s=wall, sensor_preset=sensor_preset, mode="split", crash=crash, faults=faults)
    if wind is not None:
        out["wind"] = wind.settings()
    (out_dir / "metrics.json").write_text(json.dumps(out, indent=2) + "\n")
    return FlightResult(data, out, crash, fault, events)


def simulator_events(out_dir: Path) -> list[tuple[float, int, str]]:
    """The simulator's events in the run folder's truth log as ``FlightResult.events`` has them:
    (t s, MAV_SEVERITY as the simulator sent it: CRITICAL for a crash, EMERGENCY for a fault,
    WARNING for a failure injected)."""
    def severity(text: str) -> int:
        if text.startswith(FAULT_PREFIX):
            return mavlink.MAV_SEVERITY_EMERGENCY
        return mavlink.MAV_SEVERITY_CRITICAL if text.startswith(CRASH_PREFIX) else mavlink.MAV_SEVERITY_WARNING
    return [(t, severity(text), text) for t, text in read_truth(out_dir / TRUTH_FILE).events]


def merge_logs(out_dir: Path, tracking: tuple[float, float], wind: bool = False) -> FlightData:
    """One FlightData from the simulator's truth log and the autopilot's log, rows matched by
    time stamp: the steps both logged (the simulator also logs the steps it free-ran before the
    autopilot's first reply, or held while it was gone). ``wind``: with the truth log's wind and
    airspeed rows (else none, as an in-process flight in still air). Raises if they share none."""
    sim = read_truth(out_dir / TRUTH_FILE)
    with np.load(out_dir / "autopilot.npz") as ap:
        us_sim, us_ap = np.round(sim.t * 1e6).astype(np.int64), np.round(ap["t"] * 1e6).astype(np.int64)
        _, i, j = np.intersect1d(us_sim, us_ap, assume_unique=True, return_indices=True)
        if len(i) == 0:
            raise ValueError("the two logs share no time stamp")
        empty = {"imu": np.zeros((0, 7)), "gps": np.zeros((0, 7)), "baro": np.zeros((0, 2))}
        raw = {k: ap[k] if k in ap.files else v for k, v in empty.items()}
        if wind:
            raw.update(wind=sim.wind[i], airspeed=sim.airspeed[i])
        return FlightData(t=ap["t"][j], truth=sim.state[i], estimate=ap["estimate"][j],
                          reference=ap["reference"][j], reference_yaw=ap["reference_yaw"][j],
                          q_ref=ap["q_ref"][j], command=ap["command"][j], applied=sim.applied[i],
                          phase=ap["phase"][j], tracking=tracking, **raw)
