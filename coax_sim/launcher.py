"""Start and stop a simulator + autopilot pair (``coax-sitl serve`` and ``coax-autopilot run``)
as the user's SITL: the autopilot is a MAVLink vehicle on the GCS and API UDP links. Used by
``coax-sim run``, ``coax-sim fly --via mavsdk`` and the CI flight tests. Each process writes
its output to a log in the run folder; stopping sends SIGTERM, then SIGKILL after a grace
period, so no process or port is left behind."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from autopilot.mavlink.messages import API_BASE_PORT, API_LOCAL_BASE_PORT, GCS_BASE_PORT, GCS_LOCAL_BASE_PORT
from coax_sim.split import _stop

READY_TIMEOUT_S = 60.0
SIM_READY, AUTOPILOT_READY = "simulator on", "GCS link on"


def _wait_for(line: str, log: Path, proc: subprocess.Popen, name: str, timeout_s: float) -> None:
    t_end = time.monotonic() + timeout_s
    while line not in (log.read_text() if log.exists() else ""):
        if proc.poll() is not None:
            raise RuntimeError(f"{name} exited early (code {proc.returncode}):\n{log.read_text()}")
        if time.monotonic() > t_end:
            raise TimeoutError(f"{name} did not start within {timeout_s:g} s:\n{log.read_text()}")
        time.sleep(0.02)


class Pair:
    """``with Pair(out_dir, instance=i, speed_factor=S) as pair:`` both processes run inside."""

    def __init__(self, out_dir: Path, *, instance: int = 0, speed_factor: float = 1.0, seed: int = 0,
                 airframe: str | None = None, autopilot_airframe: str | None = None, estimator: str = "ekf",
                 sensor_preset: str = "paper", params_file: Path | None = None, cpu: int | None = None,
                 gcs_host: str = "127.0.0.1", sim_args: tuple[str, ...] = (), autopilot_args: tuple[str, ...] = ()):
        self.out_dir, self.instance = Path(out_dir), instance
        py = sys.executable
        self.sim_cmd = [py, "-m", "sitl.cli", "serve", "--instance", str(instance), "--speed-factor",
                        str(speed_factor), "--seed", str(seed), "--sensor-preset", sensor_preset,
                        "--log-dir", str(self.out_dir), *sim_args]
        self.ap_cmd = [py, "-m", "autopilot.app.cli", "run", "--instance", str(instance), "--estimator", estimator,
                       "--log-dir", str(self.out_dir), "--gcs-host", gcs_host, *autopilot_args]
        if airframe:
            self.sim_cmd += ["--airframe", airframe]
        if ap_airframe := autopilot_airframe or airframe:
            self.ap_cmd += ["--airframe", ap_airframe]
        if params_file is not None:
            self.ap_cmd += ["--params-file", str(params_file)]
        if cpu is not None:
            self.sim_cmd += ["--cpu", str(cpu)]
            self.ap_cmd = ["taskset", "-c", str(cpu)] + self.ap_cmd
        self.procs: list[subprocess.Popen] = []
        self._logs: list = []

    @property
    def gcs_url(self) -> str:
        """Where QGroundControl listens (the vehicle sends there from 18570 + i)."""
        return f"udp://127.0.0.1:{GCS_BASE_PORT} (vehicle port {GCS_LOCAL_BASE_PORT + self.instance})"

    @property
    def mavsdk_url(self) -> str:
        return f"udpin://0.0.0.0:{API_BASE_PORT + self.instance}"

    @property
    def mavproxy_master(self) -> str:
        return f"udpout:127.0.0.1:{API_LOCAL_BASE_PORT + self.instance}"

    def _start(self, cmd: list[str], log: Path) -> subprocess.Popen:
        f = open(log, "w")
        self._logs.append(f)
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, text=True,
                                env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self.procs.append(proc)
        return proc

    def __enter__(self) -> Pair:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            sim = self._start(self.sim_cmd, self.out_dir / "sitl.log")
            _wait_for(SIM_READY, self.out_dir / "sitl.log", sim, "coax-sitl", READY_TIMEOUT_S)
            ap = self._start(self.ap_cmd, self.out_dir / "autopilot.log")
            _wait_for(AUTOPILOT_READY, self.out_dir / "autopilot.log", ap, "coax-autopilot", READY_TIMEOUT_S)
        except BaseException:
            self.stop()
            raise
        return self

    def alive(self) -> bool:
        return all(p.poll() is None for p in self.procs)

    def stop(self) -> None:
        for p in reversed(self.procs):
            _stop(p)
        for f in self._logs:
            f.close()
        self.procs, self._logs = [], []

    def __exit__(self, *exc) -> None:
        self.stop()
