"""``coax-autopilot``: the flight-stack process (EKF, LQR, commander, navigator)."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from autopilot.flight.control.design import ControllerConfig, closed_loop_eigenvalues, design, preset, state_weights
from autopilot.parameters import param_values
from coax_cli.command import InputError, run_command
from coax_cli.flight_flags import (
    CONTROLLER_FLAGS,
    DESIGN_FLAGS,
    SCENARIO_FLAGS,
    add_controller_flag,
    add_estimator_flag,
)
from coax_cli.instance import claim_instance
from coax_cli.logdir import check_log_dir
from coax_cli.signing_key import read_key_file
from coax_model.airframe import load_airframe

PROG = "coax-autopilot"


def _gains(args: argparse.Namespace) -> int:
    af = load_airframe(args.airframe)
    cfg = preset(args.controller or "default", DESIGN_FLAGS.build(args))
    d = design(af, cfg)
    eig = closed_loop_eigenvalues(d, cfg.delay_samples)
    worst = eig[np.argmax(np.abs(eig))]
    print(f"airframe {af.name} ({af.source}); controller {cfg.rate_hz:g} Hz, design delay {cfg.delay_samples}")
    w_hover, w_max = d.u0[2], af.rotor.w_max  # design() refused an airframe whose actuators cannot hold it
    print(f"hover at {w_hover:.1f} rad/s of w_max {w_max:g}: thrust-to-weight {(w_max / w_hover) ** 2:.2f}")
    q = state_weights(cfg, af.environment.g)
    print(f"horizontal loop: COAX_XY_BW {cfg.xy_bandwidth_hz:g} Hz -> weights x, y {q[0]:.4g}, their rates "
          f"{q[8]:.4g}, roll/pitch {q[3]:g}; position filter COAX_XY_TAU {cfg.xy_filter_tau_s:g} s (EKF flights)")
    print(f"design state: 16 rigid-body + {d.n_plant - 16} rotor-speed + {d.n_int} integral"
          f" + {4 * d.delay_samples} delayed-command = {d.K.shape[1]}")
    verdict = "stable" if abs(worst) < 1 else "UNSTABLE"
    print(f"largest closed-loop eigenvalue |z| = {abs(worst):.6f} "
          f"({abs(np.angle(worst)) * cfg.rate_hz / (2 * np.pi):.2f} Hz) -> {verdict}")
    with np.printoptions(precision=4, suppress=True, linewidth=200):
        print("K (rows tau_p, tau_r, w1, w2) =")
        print(d.K)
    return 0


def _run(args: argparse.Namespace) -> int:
    with claim_instance(args.instance, PROG):  # a second autopilot on the instance: one line, exit 2
        return _fly(args)


def _fly(args: argparse.Namespace) -> int:
    import signal
    import time
    from pathlib import Path

    from pymavlink.dialects.v20 import common as mavlink

    from autopilot.app.compose import MavlinkPilot, Vehicle
    from autopilot.app.hil_client import HilClient, Pilot, ScenarioPilot
    from autopilot.app.warmup import warm_up
    from autopilot.flight.stack import FlightStack
    from autopilot.logger.flight_log import AutopilotLog, SensorLog
    from autopilot.mavlink.link import GCS
    from autopilot.mavlink.params import ParamStore, apply_preset, default_params_path
    from autopilot.mavlink.sysid_policy import SysidPolicy, ignoring_text, parse_sysids
    from autopilot.mavlink.udp import UdpEndpoint, open_links
    from coax_link.wire import TCP_BASE_PORT
    from coax_model.frames import Home
    from coax_sim.scenarios import ScenarioDriver, build_script, ground_position

    policy = SysidPolicy(None if args.allow_sysid is None else parse_sysids(args.allow_sysid))
    if args.log_dir:
        check_log_dir(args.log_dir)
    if args.signing_key and args.scenario:
        raise InputError("--signing-key signs the MAVLink vehicle's links: a --scenario flight has none")
    key = read_key_file(args.signing_key) if args.signing_key else None
    af = load_airframe(args.airframe)
    sim = args.sim or f"tcp:127.0.0.1:{TCP_BASE_PORT + args.instance}"
    proto, _, hostport = sim.partition(":")
    host, _, port = hostport.rpartition(":")
    if proto != "tcp" or not host or not port.isdigit():
        raise ValueError(f"--sim must look like tcp:HOST:PORT, got {sim!r}")
    ctl = CONTROLLER_FLAGS.build(args)
    if args.scenario:
        ctl = preset(args.controller or "default", ctl)
    by_param = [f"--no-{f}" for f in ("feedforward", "integral") if getattr(ctl, f) != getattr(ControllerConfig(), f)]
    if by_param and not args.scenario:  # the vehicle's controller follows COAX_FF_EN / COAX_INT_EN
        raise ValueError(f"{' and '.join(by_param)} only set a --scenario flight's controller; the MAVLink "
                         "vehicle follows its parameters COAX_FF_EN and COAX_INT_EN (set them from the "
                         "ground station or in --params-file)")
    endpoints: dict[int, UdpEndpoint] = {}
    tap = None
    pilot: Pilot

    def warn(text: str) -> None:  # a log write failed (called once per log, from its flusher thread)
        pilot.notify(mavlink.MAV_SEVERITY_WARNING, text)

    def ignoring(sysid: int) -> None:  # the first message of a system id not in --allow-sysid
        print(f"coax-autopilot: {ignoring_text(sysid)}", flush=True)
        pilot.notify(mavlink.MAV_SEVERITY_WARNING, ignoring_text(sysid))
    policy.on_first = ignoring
    if args.scenario:
        script = build_script(args.scenario, ground_position(af), SCENARIO_FLAGS.build(args))

        def scenario() -> tuple[FlightStack, ScenarioDriver]:
            stack = FlightStack(af, ctl, estimator=args.estimator)
            return stack, ScenarioDriver(stack, script)
        pilot = ScenarioPilot(scenario)
    else:  # a MAVLink vehicle on the GCS and API links, flown by whoever connects
        store = ParamStore(path=Path(args.params_file) if args.params_file else default_params_path(args.instance))
        if args.controller:  # the preset's parameters, set (and stored) as by a PARAM_SET
            print(f"coax-autopilot: {apply_preset(store, args.controller)}", flush=True)
        vehicle = Vehicle(af, store, instance=args.instance, estimator=args.estimator, base=ctl)
        module = vehicle.module
        if key is not None:  # replaces the stored key (and is stored)
            print(f"coax-autopilot: {module.signing.set_key(key)}", flush=True)
        if args.log_dir:  # the GCS link's traffic, both ways, as QGroundControl records it (wall-clock stamps)
            from autopilot.logger.tlog import TlogWriter
            tlog = TlogWriter(Path(args.log_dir) / "gcs.tlog", on_write_error=warn)
            tap = lambda link, data: tlog.write(data, time.time_ns() // 1000) if link == GCS else None  # noqa: E731
        try:
            endpoints = open_links(args.instance, module.sysid, module.compid, host=args.gcs_host, tap=tap,
                                   policy=policy)
        except OSError as e:  # a port taken by another program (coax-autopilot holds its instance's claim)
            raise InputError(f"cannot open the GCS and API links: {e.strerror or e}") from None
        pilot = MavlinkPilot(vehicle, endpoints)
    log = None
    if args.log_dir:
        from autopilot.logger.flight_ulog import FlightUlog
        values = param_values(ctl) if args.scenario else dict(store)
        info = {"scenario": args.scenario or "gcs", "estimator": args.estimator, "process": "coax-autopilot"}
        ulog = FlightUlog(Path(args.log_dir) / "autopilot.ulg", values, info, airframe=af, on_write_error=warn)
        if not args.scenario:
            store.subscribe(ulog.param)
            module.signing.on_drops = ulog.signing
        log = AutopilotLog(sensors=SensorLog(Home(), af.sensors.gps.delay_s), ulog=ulog)
    client = HilClient(pilot, host=host, port=int(port), instance=args.instance, log=log)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: client.stop())
    print(f"coax-autopilot: connecting to {sim} (estimator {args.estimator}"
          f"{', scenario ' + args.scenario if args.scenario else ''})", flush=True)
    for link, ep in endpoints.items():
        name = ("GCS", "API")[link]
        print(f"coax-autopilot: {name} link on udp {ep.sock.getsockname()[0]}:{ep.sock.getsockname()[1]} "
              f"-> {ep.remote[0]}:{ep.remote[1]} (sysid {module.sysid})", flush=True)
    warm_up(af, ctl)  # compile before the simulator's clock starts (it free-runs until the first reply)
    try:
        ok = client.run(until_done=args.scenario is not None)
    finally:
        for ep in endpoints.values():
            ep.close()
        if not args.scenario:
            module.signing.save()  # the timestamp reached: never reused after a restart
        if tap is not None:
            tlog.close()
        for (link, sysid), n in sorted(policy.ignored.items()):
            print(f"coax-autopilot: ignored {n} messages from system {sysid} on the {('GCS', 'API')[link]} link",
                  flush=True)
    if log is not None:
        log.close()
        rows = Path(args.log_dir) / "autopilot.npz"
        try:
            log.save(rows)
            print(f"coax-autopilot: wrote {rows} ({client.steps} steps)", flush=True)
        except OSError as e:  # e.g. the disk filled up in flight
            print(f"coax-autopilot: cannot write {rows}: {e.strerror or e}", file=sys.stderr, flush=True)
    return 0 if ok or client.stopping else 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("gains", help="design the LQR for an airframe and print the gain and stability")
    g.add_argument("--airframe", metavar="F", help="airframe TOML (default: the paper's)")
    DESIGN_FLAGS.add_to(g)
    add_controller_flag(g, "(default: default)")
    g.set_defaults(func=_gains)

    from coax_sim.scenarios import SCENARIOS
    r = sub.add_parser("run", help="the flight-stack process: connect to coax-sitl and fly",
                       description="Connect to the simulator (PX4 simulator protocol, lockstep) and run the "
                                   "flight stack; with --scenario, fly that scenario and exit when landed; "
                                   "without, be a PX4-style MAVLink vehicle on the GCS link (18570+i -> UDP "
                                   "14550, QGroundControl) and the API link (14580+i -> 14540+i, MAVSDK).")
    r.add_argument("--sim", metavar="tcp:HOST:PORT", help="simulator address (default tcp:127.0.0.1:4560+instance)")
    r.add_argument("--instance", type=int, default=0)
    r.add_argument("--airframe", metavar="F", help="the autopilot's airframe file (default: the paper's)")
    add_estimator_flag(r, "ekf")
    r.add_argument("--scenario", choices=SCENARIOS)
    r.add_argument("--log-dir", metavar="DIR")
    r.add_argument("--gcs-host", default="127.0.0.1",
                   help="address the GCS (18570+i) and API (14580+i) links bind to; 0.0.0.0 opens them up")
    r.add_argument("--allow-sysid", metavar="LIST",
                   help="comma-separated MAVLink system ids (1..255) the links hear, e.g. 255,245 (QGroundControl, "
                        "MAVSDK); messages from others are ignored and reported once (default: any)")
    r.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key: 64 hex characters in a file only you may read (chmod 600); "
                        "stored with the parameters; MAV_SIGN_CFG=1 turns signing on")
    r.add_argument("--params-file", metavar="F",
                   help="where parameters persist (default: per instance, under $COAX_SITL_DATA or ~/.local/share)")
    CONTROLLER_FLAGS.add_to(r)
    add_controller_flag(r, "a --scenario flight flies it (default: default); the MAVLink vehicle sets the "
                           "preset's parameters at start and stores them (without the flag: as stored)")
    SCENARIO_FLAGS.add_to(r, hidden=True)  # coax-sim fly --mode split passes them
    r.set_defaults(func=_run)
    return ap


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
