"""The reference flights: the four scenarios, on true state and on the EKF, in one process and
split across the two processes, seed 3 (recorded for the layout refactor, issue 11; re-recorded
for the quaternion plant of issue 12, which changed every flight in its last bits, and for the
controller designed for the estimate of issue 15, which changed every flight, and for the
aerodynamic plant and feedforward of issue 16, which changed every flight). ``record`` flies them
and returns per flight the metrics that do not depend on the wall clock and a SHA-256 of the
flight's time series (truth, estimate, command, applied, reference): equal digests mean
bit-identical flights.

``python tests/flight/baseline.py`` rewrites ``tests/flight/data/baseline_flights.json``; do
that only for a change that is meant to change flights, and say so in its commit.
"""
from __future__ import annotations

import hashlib
import json
import platform
import random
import socket
import sys
import tempfile
from pathlib import Path

import numpy as np

from coax_link.wire import TCP_BASE_PORT

SCENARIOS = ("takeoff", "hover", "helix", "square")
ESTIMATORS = ("truth", "ekf")
MODES = ("inprocess", "split")
SEED = 3
WALL_KEYS = ("wall_time_s", "rtf")  # measured, not flown
SERIES = ("t", "truth", "estimate", "command", "applied", "reference")
RECORD = Path(__file__).parent / "data" / "baseline_flights.json"
SPLIT_INSTANCES = range(60, 250)  # TCP 4620-4809: away from the other tests' fixed instances (< 60)


def cpu_model() -> str:
    """The host CPU: its model name and a digest of its feature flags. numba compiles for the
    host (vector widths, FMA), so bit-identity is promised only on the same CPU."""
    name, flags = platform.processor(), ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and name == platform.processor():
                name = line.split(":", 1)[1].strip()
            elif line.startswith("flags") and not flags:
                flags = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return f"{name} [{hashlib.sha256(flags.encode()).hexdigest()[:12]}]"


def digest(data) -> str:
    h = hashlib.sha256()
    for key in SERIES:
        h.update(np.ascontiguousarray(getattr(data, key), dtype=np.float64).tobytes())
    return h.hexdigest()


def free_instance() -> int:
    """A simulator instance whose TCP port is free now, from a random start (several runs of
    this file may fly at once)."""
    start = random.randrange(len(SPLIT_INSTANCES))
    for k in range(len(SPLIT_INSTANCES)):
        i = SPLIT_INSTANCES[(start + k) % len(SPLIT_INSTANCES)]
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", TCP_BASE_PORT + i))
            except OSError:
                continue
        return i
    raise RuntimeError("no free simulator port")


def fly_one(scenario: str, estimator: str, mode: str) -> dict:
    """One recorded flight: {"metrics": ..., "digest": ...}."""
    from coax_model.airframe import load_airframe
    from coax_sim.runner import fly
    from coax_sim.split import fly_split

    if mode == "split":
        with tempfile.TemporaryDirectory() as d:
            r = fly_split(scenario, out_dir=Path(d), estimator=estimator, seed=SEED, instance=free_instance())
    else:
        r = fly(scenario, plant_airframe=load_airframe(), estimator=estimator, seed=SEED)
    return {"metrics": {k: v for k, v in r.metrics.items() if k not in WALL_KEYS}, "digest": digest(r.data)}


def key(scenario: str, estimator: str, mode: str) -> str:
    return f"{scenario}/{estimator}/{mode}"


def record() -> dict:
    flights = {key(s, e, m): fly_one(s, e, m) for s in SCENARIOS for e in ESTIMATORS for m in MODES}
    return {"cpu": cpu_model(), "seed": SEED, "flights": flights}


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else RECORD
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {out}")
