"""The flags ``coax-sim fly`` and ``coax-autopilot run`` share (``coax-autopilot gains`` some of
them): the controller's design, the estimator and the scenario parameters."""
from __future__ import annotations

import argparse

from autopilot.flight.control.design import CONTROLLER_PRESETS, ControllerConfig
from autopilot.flight.stack import ESTIMATORS
from coax_cli.flags import ConfigFlags, Flag
from coax_sim.scenarios import ScenarioParams

_CONTROLLER = {
    "rate_hz": Flag("controller rate, Hz", name="rate"),
    "delay_samples": Flag("design for this many samples of command latency", choices=(0, 1)),
    "feedforward": Flag("the paper's design: no feedforward"),
    "integral": Flag("no integral action on position"),
    "rotor_lag": Flag("design without the rotor lag"),
}
# What a flight takes (the rate is the sensors'; the rotor lag is always designed for).
CONTROLLER_FLAGS = ConfigFlags(ControllerConfig, {f: _CONTROLLER[f] for f in ("feedforward", "integral",
                                                                             "delay_samples")})
# What a design study varies (coax-autopilot gains).
DESIGN_FLAGS = ConfigFlags(ControllerConfig, {f: _CONTROLLER[f] for f in ("rate_hz", "delay_samples", "integral",
                                                                         "rotor_lag")})
SCENARIO_FLAGS = ConfigFlags(ScenarioParams, {name: Flag(f"{text} (default %(default)s)") for name, text in {
    "height": "m above the ground: the takeoff, the hover, the helix's start, the square's altitude",
    "climb_speed": "m/s of the takeoff climb (every scenario)",
    "hover_time": "s held after the takeoff (hover only)",
    "radius": "m (helix only)",
    "period": "s per turn (helix only)",
    "climb_rate": "m/s (helix only)",
    "t_start": "s: the path starts (helix, square)",
    "t_end": "s: the circle ends (helix only)",
    "side": "m (square only)",
    "speed": "m/s along the sides (square only)",
    "settle": "s after reaching the height before the tracking counts (takeoff, hover)",
    "yaw": "rad: the heading of the whole flight (paper frame: 0 = body x east)",
}.items()})


def add_estimator_flag(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("--estimator", choices=ESTIMATORS, default=default,
                        help="truth: the controller sees the true state; ekf: sensors, noise and the EKF")


def add_controller_flag(parser: argparse.ArgumentParser, what: str) -> None:
    """``--controller NAME``: a preset of the controller's parameters (CONTROLLER_PRESETS);
    ``what`` says how this program applies it."""
    parser.add_argument("--controller", choices=tuple(CONTROLLER_PRESETS), default=None,
                        help="the controller's design: default (ours: docs/control.md) or paper (the paper's "
                             f"weights, no position filter); {what}")
