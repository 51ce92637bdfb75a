"""The flags ``coax-sim fly`` and ``coax-autopilot run`` share (``coax-autopilot gains`` some of
them): the controller's design, the estimator and the scenario parameters."""
from __future__ import annotations

import argparse

from autopilot.flight.control.design import ControllerConfig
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
SCENARIO_FLAGS = ConfigFlags.every(ScenarioParams, Flag("scenario parameter (default %(default)s)"))


def add_estimator_flag(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("--estimator", choices=ESTIMATORS, default=default,
                        help="truth: the controller sees the true state; ekf: sensors, noise and the EKF")
