"""Flags generated from config dataclasses: names and defaults from the fields, parsed back into
the config, and turned into the argv that gives a config to another process. The shared flags
of ``coax-sim fly`` and ``coax-autopilot run`` are a contract: their names and defaults."""
import argparse
from dataclasses import dataclass

import pytest

from autopilot.app.cli import build_parser as autopilot_parser
from autopilot.flight.control.design import ControllerConfig, LqrWeights
from coax_cli.flags import ConfigFlags, Flag
from coax_cli.flight_flags import CONTROLLER_FLAGS, SCENARIO_FLAGS
from coax_sim.cli import build_parser as sim_parser
from coax_sim.scenarios import ScenarioParams


@dataclass(frozen=True)
class Toy:
    rotor_lag: bool = True
    verbose: bool = False
    rate_hz: float = 250.0
    step_s: float | None = None
    mode: int = 0


TOY = ConfigFlags(Toy, {"rotor_lag": Flag(), "verbose": Flag(), "rate_hz": Flag(name="rate"), "step_s": Flag(),
                        "mode": Flag(choices=(0, 1))})


def toy_parser():
    p = argparse.ArgumentParser(exit_on_error=False)
    TOY.add_to(p)
    return p


def test_flag_names_and_defaults_come_from_the_fields():
    p = toy_parser()
    assert TOY.build(p.parse_args([])) == Toy()
    got = TOY.build(p.parse_args(["--no-rotor-lag", "--verbose", "--rate", "100", "--step-s", "0.001", "--mode", "1"]))
    assert got == Toy(rotor_lag=False, verbose=True, rate_hz=100.0, step_s=0.001, mode=1)
    with pytest.raises(argparse.ArgumentError):
        p.parse_args(["--mode", "2"])


def test_argv_gives_the_config_back_exactly():
    c = Toy(rotor_lag=False, rate_hz=0.1 + 0.2, step_s=1e-3, mode=1)
    assert TOY.argv(c) == ["--no-rotor-lag", "--rate", repr(0.1 + 0.2), "--step-s", "0.001", "--mode", "1"]
    assert TOY.build(toy_parser().parse_args(TOY.argv(c))) == c
    assert TOY.argv(Toy()) == ["--rate", "250.0", "--mode", "0"]  # defaults: no switch flags, no None value


def test_argv_refuses_a_setting_no_flag_carries():
    with pytest.raises(ValueError, match="ControllerConfig: no command-line flag for rate_hz, weights"):
        CONTROLLER_FLAGS.argv(ControllerConfig(rate_hz=500.0, weights=LqrWeights(q_int=(1.0, 1.0, 1.0))))


def subparser(parser, name):
    [sub] = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices[name]


def options(parser):
    """option -> (dest, default, type, choices, action) of a parser."""
    return {a.option_strings[0]: (a.dest, a.default, a.type, a.choices, type(a).__name__)
            for a in parser._actions if a.option_strings and a.dest != "help"}


SHARED = {
    "--no-feedforward": ("no_feedforward", False, None, None, "_StoreTrueAction"),
    "--no-integral": ("no_integral", False, None, None, "_StoreTrueAction"),
    "--delay-samples": ("delay_samples", 0, int, (0, 1), "_StoreAction"),
    "--height": ("height", 2.0, float, None, "_StoreAction"),
    "--climb-speed": ("climb_speed", 0.5, float, None, "_StoreAction"),
    "--hover-time": ("hover_time", 20.0, float, None, "_StoreAction"),
    "--radius": ("radius", 2.0, float, None, "_StoreAction"),
    "--period": ("period", 20.0, float, None, "_StoreAction"),
    "--climb-rate": ("climb_rate", 0.1, float, None, "_StoreAction"),
    "--t-start": ("t_start", 15.0, float, None, "_StoreAction"),
    "--t-end": ("t_end", 60.0, float, None, "_StoreAction"),
    "--side": ("side", 4.0, float, None, "_StoreAction"),
    "--speed": ("speed", 0.5, float, None, "_StoreAction"),
    "--settle": ("settle", 5.0, float, None, "_StoreAction"),
    "--yaw": ("yaw", 0.0, float, None, "_StoreAction"),
}


@pytest.mark.parametrize("parser, estimator", [(lambda: subparser(sim_parser(), "fly"), "truth"),
                                               (lambda: subparser(autopilot_parser(), "run"), "ekf")])
def test_fly_and_run_share_the_contract_flags(parser, estimator):
    opts = options(parser())
    assert {k: opts[k] for k in SHARED} == SHARED
    assert opts["--estimator"][:2] == ("estimator", estimator) and set(opts["--estimator"][3]) == {"truth", "ekf"}


def test_what_fly_split_passes_the_autopilot_process_is_what_it_builds():
    controller = ControllerConfig(feedforward=False, integral=False, delay_samples=1)
    params = ScenarioParams(height=1.0 / 3.0, yaw=-2.5)
    args = subparser(autopilot_parser(), "run").parse_args(CONTROLLER_FLAGS.argv(controller)
                                                           + SCENARIO_FLAGS.argv(params))
    assert CONTROLLER_FLAGS.build(args) == controller and SCENARIO_FLAGS.build(args) == params
