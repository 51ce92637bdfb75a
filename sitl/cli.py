"""``coax-sitl``: the simulator process (physics, sensors, PX4 simulator link).

Without a subcommand (or with ``serve``) it runs the simulator: it listens on TCP
4560+instance for one autopilot speaking PX4's simulator protocol (docs/protocol.md), in
lockstep. ``open-loop`` integrates the plant under an input table. ``--fault`` schedules
failures in sim time (``add_fault_flag``, shared with ``coax-sim fly`` and ``run``); ``--wind``
(or ``--wind-speed`` / ``--wind-dir``), ``--turbulence`` and ``--gust`` set the air
(``add_wind_flags``, shared the same way).
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import math
import signal
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from coax_cli.command import InputError, run_command
from coax_cli.flags import ConfigFlags, Flag
from coax_cli.instance import check_instance, claim_instance
from coax_cli.logdir import check_log_dir
from coax_link.failures import ACTUATOR_TYPES, BATTERY_TYPES, TYPES, UNITS, describe
from coax_model.airframe import Airframe, load_airframe
from sitl.fault_schedule import Fault, parse_faults
from sitl.open_loop import OUTPUT_COLUMNS, open_loop
from sitl.plant import PlantOptions
from sitl.step_limit import check_step
from sitl.wind import W20_KNOTS, SteadyWind, Turbulence, WindConfig, parse_gust, parse_wind

if TYPE_CHECKING:
    from sitl.core import SimulatorCore
    from sitl.hil_server import HilServer

PROG = "coax-sitl"
PORT_MAX = 65535

PLANT_FLAGS = ConfigFlags(PlantOptions, {
    "ideal_actuators": Flag("no rotor lag, no saturation"), "ground": Flag("no ground contact"),
    "dt": Flag("integration step, s (default: the airframe's physics rate)")})


_TYPE_NAMES = {v: k for k, v in TYPES.items()}
FAULT_GRAMMAR = (
    "a failure at sim time T s, t=T:UNIT:TYPE (repeatable), e.g. t=20:gps:off, t=35:servo1:stuck. "
    f"UNIT: {', '.join(u for u in UNITS if u not in ('motor', 'servo'))}, motor1 / motor2 (upper / lower "
    f"rotor), servo1 / servo2 (pitch / roll hinge), motor / servo (both); TYPE: {', '.join(TYPES)} "
    f"(motors and servos: {', '.join(_TYPE_NAMES[t] for t in ACTUATOR_TYPES)}; battery: "
    f"{', '.join(_TYPE_NAMES[t] for t in BATTERY_TYPES)}). Applied at the first sensor tick at or after T "
    "and logged as a failure injected over MAVLink is (docs/failures.md)")


def add_fault_flag(parser: argparse.ArgumentParser, note: str = "") -> None:
    """``--fault SPEC`` (repeatable): the grammar as its help, then ``note``."""
    parser.add_argument("--fault", action="append", default=[], metavar="t=T:UNIT:TYPE",
                        help=FAULT_GRAMMAR + (f". {note}" if note else ""))


def fault_flags(specs: Sequence[str]) -> list[Fault]:
    """The ``--fault`` specs as Faults sorted by time; InputError (one line naming the spec and
    what is allowed) for a bad one."""
    try:
        return parse_faults(specs)
    except ValueError as e:
        raise InputError(str(e)) from None


def fault_argv(faults: Sequence[Fault]) -> list[str]:
    """``--fault`` flags that schedule faults (exactly: the time as repr), for a coax-sitl command line."""
    specs = (f"t={f.t!r}:{describe(f.unit, f.type_, f.instance).replace(' ', ':')}" for f in faults)
    return [a for spec in specs for a in ("--fault", spec)]


def add_wind_flags(parser: argparse.ArgumentParser, note: str = "") -> None:
    """``--wind N,E,D`` or ``--wind-speed S`` [``--wind-dir DEG``], ``--turbulence SEVERITY``,
    ``--gust T,DUR,N,E,D`` (repeatable), then ``note`` in the first's help (docs/model.md "Wind")."""
    parser.add_argument("--wind", metavar="N,E,D",
                        help="steady wind: the air's velocity, m/s NED (PX4 SIH's convention: 5,0,0 is air moving "
                             "north, pushing the vehicle north; a negative first value: --wind=-5,0,0)"
                             + (f". {note}" if note else ""))
    parser.add_argument("--wind-speed", type=float, metavar="M/S",
                        help="steady horizontal wind by speed, m/s (ArduPilot's SIM_WIND_SPD; instead of --wind)")
    parser.add_argument("--wind-dir", type=float, metavar="DEG",
                        help="the direction --wind-speed's wind comes FROM, deg clockwise from north (ArduPilot's "
                             "SIM_WIND_DIR; default 0: from the north, air moving south)")
    parser.add_argument("--turbulence", choices=tuple(W20_KNOTS),
                        help="Dryden turbulence, MIL-F-8785C low altitude: W20 = 15 / 30 / 45 kt")
    parser.add_argument("--gust", action="append", default=[], metavar="T,DUR,N,E,D",
                        help="a 1-cosine gust from T s for DUR s, peaking at N,E,D m/s (NED) at T + DUR/2 "
                             "(repeatable), e.g. 10,2,0,4,0")


def wind_flags(args: argparse.Namespace, airframe: Airframe | None = None) -> WindConfig | None:
    """The air the wind flags ask for; with none given, the airframe's ``[wind]`` (None: still
    air). InputError (one line naming the flag and its value) for a bad one."""
    if args.wind_dir is not None and args.wind_speed is None:
        raise InputError("--wind-dir needs --wind-speed (the direction of which wind)")
    if args.wind is not None and args.wind_speed is not None:
        raise InputError("--wind and --wind-speed both set the steady wind: give one")
    if args.wind is None and args.wind_speed is None and args.wind_dir is None and args.turbulence is None \
            and not args.gust:
        if airframe is None or airframe.wind.still:
            return None
        w = airframe.wind
        return WindConfig(steady=SteadyWind(w.steady_ned),
                          turbulence=Turbulence(w.turbulence) if w.turbulence else None)
    try:
        steady = (parse_wind(args.wind) if args.wind is not None else
                  _speed_dir_wind(args.wind_speed, args.wind_dir) if args.wind_speed is not None else
                  WindConfig().steady)
        gusts = tuple(parse_gust(g) for g in args.gust)
    except ValueError as e:
        raise InputError(str(e)) from None
    turbulence = Turbulence(args.turbulence) if args.turbulence is not None else None
    return WindConfig(steady=steady, turbulence=turbulence, gusts=gusts)


def _speed_dir_wind(speed: float, direction: float | None) -> SteadyWind:
    """ArduPilot's SIM_WIND_SPD / SIM_WIND_DIR: ``speed`` m/s from ``direction`` deg clockwise
    from north, i.e. the air's NED velocity (-S cos DIR, -S sin DIR, 0); ValueError naming the flag."""
    if not (math.isfinite(speed) and speed >= 0.0):
        raise ValueError(f"--wind-speed {speed!r}: must be finite and >= 0 m/s")
    deg = 0.0 if direction is None else direction
    if not math.isfinite(deg):
        raise ValueError(f"--wind-dir {deg!r}: must be finite (deg clockwise from north)")
    a = math.radians(deg)
    try:
        return SteadyWind((-speed * math.cos(a), -speed * math.sin(a), 0.0))
    except ValueError as e:
        raise ValueError(f"--wind-speed {speed!r}: {e}") from None


def wind_argv(wind: WindConfig | None) -> list[str]:
    """The wind flags that ask for ``wind`` (exactly: numbers as repr), for a coax-sitl command
    line; ValueError for what no flag carries (a height profile, a turbulence altitude)."""
    if wind is None:
        return []
    turbulence = wind.turbulence
    if wind.profile is not None or (turbulence is not None and turbulence != Turbulence(turbulence.severity)):
        raise ValueError("no coax-sitl flag carries a wind height profile or a turbulence altitude")
    argv = ["--wind=" + ",".join(map(repr, wind.steady.ned_mps))]
    if wind.turbulence is not None:
        argv += ["--turbulence", wind.turbulence.severity]
    for g in wind.gusts:
        argv.append("--gust=" + ",".join(map(repr, (g.start_s, g.duration_s, *g.peak_ned_mps))))
    return argv


def _open_loop(args: argparse.Namespace) -> int:
    from sitl.core import crash_text, fault_text

    airframe = load_airframe(args.airframe)
    plant, final = open_loop(args.inputs, airframe, PLANT_FLAGS.build(args), args.x0, args.out)
    if plant.crash is not None:
        print(f"coax-sitl: {crash_text(plant.crash)}", file=sys.stderr)
    if plant.fault is not None:  # the rows from the fault on hold the last finite state
        print(f"coax-sitl: {fault_text(plant.fault)}", file=sys.stderr)
    if args.out:
        print(f"wrote {args.out}")
    else:
        values = [plant.t, *final[:16], *plant.applied_inputs(), plant.energy()]
        for name, v in zip(OUTPUT_COLUMNS, values, strict=True):
            print(f"{name:>12} = {v:.15g}")
    return 0 if plant.fault is None else 1


def _serve(args: argparse.Namespace) -> int:
    faults = fault_flags(args.fault)  # a bad spec: exit 2 before anything starts
    wind_flags(args)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO,
                        format="coax-sitl: %(message)s", stream=sys.stderr)
    with _claim(args):
        return _simulate(args, faults)


def build_core(airframe: Airframe, args: argparse.Namespace, faults: Sequence[Fault]) -> SimulatorCore:
    """The simulated vehicle serve flies: seed and sensor preset of ``args``, the faults scheduled
    (``SimulatorCore.schedule``), each logged."""
    from sitl.core import SimulatorCore

    wind = wind_flags(args, airframe)
    core = SimulatorCore(airframe, seed=args.seed, sensor_preset=args.sensor_preset, wind=wind)
    if wind is not None:
        logging.info("wind: %s", wind.settings())
    core.schedule(faults)
    for f in faults:
        logging.info("scheduled: %s at t = %g s", describe(f.unit, f.type_, f.instance), f.t)
    return core


def _simulate(args: argparse.Namespace, faults: Sequence[Fault]) -> int:
    from pymavlink.dialects.v20 import common as mavlink

    from sitl.hil_server import HilServer, pin_to_cpu, write_outputs
    from sitl.truth_log import TRUTH_FILE, TruthLog

    log_dir = check_log_dir(args.log_dir) if args.log_dir else None
    if args.cpu is not None:
        pin_to_cpu(args.cpu)
    airframe = load_airframe(args.airframe)
    _warm_up(airframe, args.sensor_preset)
    core = build_core(airframe, args, faults)
    check_step(core.plant)  # the airframe's physics.rate_hz against RK4's stability limit
    stopper = _StopOnSignal()
    previous = {sig: signal.signal(sig, stopper) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        def warn(text: str) -> None:  # the truth log's write failed (once, from its flusher thread)
            server.notify(mavlink.MAV_SEVERITY_WARNING, text)

        truth_log = TruthLog(log_dir / TRUTH_FILE, on_write_error=warn) if log_dir else None
        try:
            server = HilServer(core, instance=args.instance, host=args.host, port=args.port, udp_port=args.udp,
                               speed_factor=args.speed_factor, reply_timeout=args.reply_timeout,
                               max_time_s=args.max_time, truth_log=truth_log)
        except OSError as e:  # e.g. the port is taken
            raise ValueError(f"cannot open the simulator link: {e.strerror or e}") from None
        stopper.attach(server)
        try:
            server.serve()
        finally:
            if log_dir:
                write_outputs(server, log_dir)
                print(f"coax-sitl: wrote {log_dir / TRUTH_FILE}", file=sys.stderr)
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)
    return 0


def _claim(args: argparse.Namespace) -> contextlib.AbstractContextManager:
    """Check the instance and the ports; claim the instance (held in the ``with``) when it names
    the TCP port: a second ``coax-sitl --instance 3`` then fails at once, "instance 3 is in use
    by pid N", before its warm-up."""
    check_instance(args.instance)
    for flag, port, lo in (("--port", args.port, 0), ("--udp", args.udp, 1)):
        if port is not None and not lo <= port <= PORT_MAX:
            raise InputError(f"{flag} {port}: must be {lo}..{PORT_MAX}")
    if args.port is None and args.udp is None:
        return claim_instance(args.instance, PROG)
    return contextlib.nullcontext()


class _StopOnSignal:
    """The SIGINT/SIGTERM handler, installed before the port is bound: a Ctrl-C that comes as
    soon as the port answers (or before) stops the server cleanly instead of a traceback."""

    def __init__(self) -> None:
        self.server: HilServer | None = None
        self.requested = False

    def __call__(self, *_: object) -> None:
        self.requested = True
        if self.server is not None:
            self.server.stop()

    def attach(self, server: HilServer) -> None:
        self.server = server
        if self.requested:
            server.stop()


def _warm_up(airframe, preset: str) -> None:
    """Compile / load the JIT kernels on a scratch vehicle, so the first real steps are fast."""
    import numpy as np

    from sitl.core import SimulatorCore
    scratch = SimulatorCore(airframe, sensor_preset=preset)
    for armed in (False, True):
        scratch.sensor_step()
        scratch.apply(np.zeros(4), armed)
        scratch.advance()


def _add_serve_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--instance", type=int, default=0, metavar="I", help="TCP port 4560 + I (default 0)")
    p.add_argument("--port", type=int, help="TCP port to listen on instead of 4560 + instance")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on / to send to (default 127.0.0.1)")
    p.add_argument("--udp", type=int, metavar="PORT",
                   help="use UDP instead of TCP: the autopilot has bound PORT (PX4 simulator_mavlink -u)")
    p.add_argument("--speed-factor", type=float, default=0.0, metavar="S",
                   help="pace sim time to S x wall time; 0 (default) = as fast as lockstep allows")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed (default 0)")
    p.add_argument("--airframe", metavar="F", help="airframe TOML (default: the paper's)")
    p.add_argument("--sensor-preset", default="paper", help="sensor noise preset: paper (default) or px4-gazebo")
    p.add_argument("--reply-timeout", type=float, default=1.0, metavar="S",
                   help="wall seconds without HIL_ACTUATOR_CONTROLS before the autopilot counts as gone (default 1)")
    p.add_argument("--max-time", type=float, metavar="T", help="stop by itself at sim time T s")
    p.add_argument("--log-dir", metavar="DIR", help="write DIR/sim_truth.bin (t, state, applied inputs, events) "
                                                    "as it flies and DIR/sim_stats.json when it stops")
    p.add_argument("--cpu", type=int, metavar="N", help="pin the process to CPU N")
    p.add_argument("--quiet", action="store_true", help="log warnings only")
    add_fault_flag(p)
    add_wind_flags(p)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Without a subcommand the options are those of 'serve', e.g.\n"
               "  coax-sitl --instance 0 --speed-factor 0 --seed 1 --sensor-preset paper")
    sub = ap.add_subparsers(dest="command", required=True)
    sv = sub.add_parser("serve", help="run the simulator on the PX4 simulator link (the default)",
                        description="Listen on TCP 4560+instance (or UDP) for one autopilot speaking PX4's "
                                    "simulator protocol and fly the vehicle in lockstep (docs/protocol.md). "
                                    "Ctrl-C / SIGTERM stop it cleanly.")
    _add_serve_options(sv)
    sv.set_defaults(func=_serve)
    ol = sub.add_parser("open-loop", help="integrate the plant under an input table (CSV)",
                        description="Run the plant open loop. IN.csv columns t,tau_p,tau_r,w1,w2 "
                                    "(zero-order hold; the last row's t is the end time).")
    ol.add_argument("--inputs", required=True, metavar="IN.csv")
    ol.add_argument("--out", metavar="OUT.csv", help="one row per step; without it only the final state is printed")
    ol.add_argument("--airframe", metavar="F", help="airframe TOML (default: the paper's)")
    ol.add_argument("--x0", metavar="NAME=V,...", help='initial state overrides, e.g. "z=10,phi=0.1"')
    PLANT_FLAGS.add_to(ol)
    ol.set_defaults(func=_open_loop)
    return ap


SUBCOMMANDS = ("serve", "open-loop")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0] not in SUBCOMMANDS and argv[0] not in ("-h", "--help")):
        argv.insert(0, "serve")  # no subcommand: run the simulator
    return run_command(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
