"""``coax-sim``: launcher and experiment front end (``fly`` flies a scenario in one process)."""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from autopilot.app.cli import PROG as AUTOPILOT
from autopilot.flight.control.design import ControllerConfig, preset
from autopilot.mavlink.sysid_policy import parse_sysids
from autopilot.parameters import param_values
from coax_cli.command import InputError, run_command
from coax_cli.flight_flags import CONTROLLER_FLAGS, SCENARIO_FLAGS, add_controller_flag, add_estimator_flag
from coax_cli.instance import check_free
from coax_cli.logdir import check_log_dir
from coax_cli.signing_key import read_key_file
from coax_model.airframe import Airframe, load_airframe
from coax_model.airframes.presets import PRESETS
from coax_sim.metrics import fault_summary, goal_report
from coax_sim.runner import PUSH_DELAY_S, FlightResult, fly, fly_pushed, push_start_s
from coax_sim.scenarios import SCENARIOS, ScenarioParams
from coax_sim.split import fly_split
from sitl.cli import PROG as SIMULATOR
from sitl.cli import add_fault_flag, add_wind_flags, fault_argv, fault_flags, wind_argv, wind_flags
from sitl.disturbance import Push, parse_push
from sitl.fault_schedule import Fault
from sitl.wind import WindConfig

INSTANCE_USERS = (SIMULATOR, AUTOPILOT)  # the processes a run starts: each claims the instance
FLY_FAULT_NOTE = ("Split mode passes them to coax-sitl; in process (the default) there is no commander, "
                  "so its failsafes act only in split mode: the flight stack's guarded fallback and the "
                  "EKF's checks act in both")


def _add_fly(sub) -> None:
    p = sub.add_parser("fly", help="fly a scenario (takeoff, hover, helix, square)",
                       description="Fly one of the paper's scenarios and write DIR/metrics.json "
                                   "and DIR/flight.npz (time series).")
    p.add_argument("scenario", choices=SCENARIOS)
    add_estimator_flag(p, "truth")
    p.add_argument("--sensor-preset", choices=tuple(PRESETS), default="paper",
                   help="sensor noise (paper: white GPS noise; px4-gazebo: plus correlated GPS error)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", "--log-dir", dest="out", metavar="DIR", default=None,
                   help="the run's folder: metrics, logs, figures (default runs/SCENARIO)")
    p.add_argument("--airframe", metavar="F", help="the simulated vehicle (default: the paper's)")
    p.add_argument("--autopilot-airframe", metavar="F", help="the autopilot's model (default: --airframe)")
    p.add_argument("--plant-mass-scale", type=float, default=1.0,
                   help="scale the simulated vehicle's masses (model-error study)")
    p.add_argument("--plant-inertia-scale", type=float, default=1.0)
    for axis, way in (("x", "forward"), ("y", "left")):
        p.add_argument(f"--plant-com-offset-{axis}", type=float, default=0.0, metavar="M",
                       help=f"shift the simulated body's CoM {way} by M metres (|offset| <= 0.05 m; the plant "
                            "applies its gravity moment: docs/model.md \"CoM offset\")")
    CONTROLLER_FLAGS.add_to(p)
    add_controller_flag(p, "(default: default) split and --via mavsdk: passed on to coax-autopilot")
    p.add_argument("--plot", action="store_true", help="write the flight's figures (PNG) into DIR")
    p.add_argument("--mode", choices=("inprocess", "split"), default="inprocess",
                   help="inprocess: one loop in this process; split: coax-sitl + coax-autopilot over "
                        "the PX4 simulator protocol (lockstep)")
    p.add_argument("--instance", type=int, default=0, help="split: TCP port 4560 + instance")
    p.add_argument("--speed-factor", type=float, default=None,
                   help="split: sim time / wall time (0: as fast as lockstep allows; default 0, 10 with --via mavsdk)")
    p.add_argument("--via", choices=("script", "mavsdk"), default="script",
                   help="split: script = the autopilot plays the scenario itself; mavsdk = its gcs_script flies "
                        "it through MAVSDK (uploads a mission, arms, starts it) and the flight is judged from "
                        "ground truth against the script's path")
    p.add_argument("--cpu", type=int, help="split: pin both processes to this CPU")
    add_fault_flag(p, FLY_FAULT_NOTE)
    add_wind_flags(p, "Split mode passes the wind flags to coax-sitl; metrics.json gets them (key wind)")
    p.add_argument("--push", metavar="F,T",
                   help=f"push the vehicle with F newtons towards +x (east; signed, |F| <= 100) for T s, from "
                        f"{PUSH_DELAY_S:g} s into the tracking window, and fly the same seed without it: "
                        f"metrics.json gets push_peak_dev_m, the peak horizontal distance between the two "
                        f"flights' true positions (in process only; a negative F: --push=-0.3,5)")
    SCENARIO_FLAGS.add_to(p)
    p.set_defaults(func=_fly)


@dataclass(frozen=True)
class FlySetup:
    """The flight inputs ``coax-sim fly``'s options build (every mode)."""
    faults: list[Fault]
    plant_airframe: Airframe  # the simulated vehicle: --plant-mass-scale, --plant-inertia-scale, --plant-com-offset-*
    autopilot_airframe: Airframe
    params: ScenarioParams
    flags: ControllerConfig  # the controller flags alone
    controller: ControllerConfig  # the --controller preset with the flags
    push: Push | None
    wind: WindConfig | None = None  # --wind, --turbulence, --gust (None: still air)


def fly_setup(args: argparse.Namespace) -> FlySetup:
    """Check the fly options against each other and build the flight's inputs (ValueError: bad input)."""
    faults = fault_flags(args.fault)
    plant_af = load_airframe(args.airframe)
    wind = wind_flags(args, plant_af)
    if args.push is not None and args.mode == "split":
        raise InputError("--push flies in process only (it flies the seed twice, with and without the push): "
                         "drop --mode split")
    if args.plant_mass_scale != 1.0 or args.plant_inertia_scale != 1.0:
        plant_af_scaled = plant_af.scaled(args.plant_mass_scale, args.plant_inertia_scale)
    else:
        plant_af_scaled = plant_af
    com = (args.plant_com_offset_x, args.plant_com_offset_y)
    if com != (0.0, 0.0):
        try:
            plant_af_scaled = plant_af_scaled.com_shifted(*com)
        except ValueError as e:
            raise InputError(f"--plant-com-offset-x/-y {com[0]:g},{com[1]:g}: {e}") from None
    ap_af = load_airframe(args.autopilot_airframe) if args.autopilot_airframe else plant_af
    params = SCENARIO_FLAGS.build(args)
    flags = CONTROLLER_FLAGS.build(args)
    ctl = preset(args.controller or "default", flags)
    push = parse_push(args.push, push_start_s(args.scenario, params, ap_af)) if args.push is not None else None
    if args.mode == "split" and plant_af_scaled is not plant_af:
        raise ValueError("--plant-mass-scale/--plant-inertia-scale/--plant-com-offset-x/-y: give the simulator an "
                         "--airframe file in split mode")
    if args.via == "mavsdk" and args.mode != "split":
        raise ValueError("--via mavsdk needs --mode split (MAVSDK talks to the autopilot process)")
    if args.via == "mavsdk" and flags != ControllerConfig():
        raise ValueError("--no-feedforward, --no-integral and --delay-samples set the controller of a scripted "
                         "flight; through MAVSDK the vehicle follows its parameters (COAX_FF_EN, COAX_INT_EN)")
    return FlySetup(faults, plant_af_scaled, ap_af, params, flags, ctl, push, wind)


def fly_case(args: argparse.Namespace, setup: FlySetup | None = None,
             progress: Callable[[str], None] | None = None) -> FlightResult:
    """The in-process flight ``coax-sim fly ARGS`` makes (``--mode inprocess``), printing nothing and
    writing no files: ``_fly`` and each case of a sweep (coax_sim/sweep.py). SETUP: ``fly_setup(args)``."""
    if args.mode != "inprocess":
        raise InputError("--mode split starts processes: a case flies in process")
    s = setup or fly_setup(args)
    common = dict(params=s.params, plant_airframe=s.plant_airframe, autopilot_airframe=s.autopilot_airframe,
                  controller=s.controller, estimator=args.estimator, sensor_preset=args.sensor_preset,
                  seed=args.seed, progress=progress, faults=s.faults, wind=s.wind)
    if s.push is not None:
        return fly_pushed(args.scenario, s.push.force_n, s.push.duration_s, **common)[0]
    return fly(args.scenario, **common)


def _fly(args: argparse.Namespace) -> int:
    setup = fly_setup(args)
    faults, flags, ctl, push = setup.faults, setup.flags, setup.controller, setup.push
    plant_af_scaled = setup.plant_airframe
    if args.mode == "split":  # the two processes it starts must find their instance free
        check_free(args.instance, *INSTANCE_USERS)
    params = setup.params
    out = Path(args.out or f"runs/{args.scenario}")
    check_log_dir(out)
    print(f"flying {args.scenario} (estimator {args.estimator}, seed {args.seed}, {args.mode}) -> {out}")
    if args.via == "mavsdk":
        from coax_sim.via_mavsdk import fly_via_mavsdk
        m, _ = fly_via_mavsdk(args.scenario, out_dir=out, params=params, instance=args.instance,
                           speed_factor=10.0 if args.speed_factor is None else args.speed_factor, seed=args.seed,
                           airframe=args.airframe, estimator=args.estimator, faults=faults,
                           controller=args.controller, wind=setup.wind)
        print(f"done: script exit {m['script_exit_code']}; sim {m['sim_time_s']:.1f} s in {m['wall_time_s']:.1f} s "
              f"(rtf {m['rtf']:.1f}x); path error rms {m['path_rms_m'] * 1e3:.1f} mm, "
              f"max {m['path_max_m'] * 1e3:.1f} mm; "
              f"landed {m['landed']}, disarmed {m['disarmed']}")
        print(f"wrote {out / 'metrics.json'} and {out / 'flight.ulg'} (and the processes' logs)")
        if args.plot:
            from coax_sim.plot_log import plot_log
            for path in plot_log(out / "flight.ulg", out):
                print(f"wrote {path}")
        return 0 if m["script_exit_code"] == 0 and m["landed"] and m["disarmed"] else 1
    if args.mode == "split":
        result = fly_split(args.scenario, out_dir=out, params=params, airframe_path=args.airframe,
                           autopilot_airframe_path=args.autopilot_airframe, estimator=args.estimator,
                           sensor_preset=args.sensor_preset, seed=args.seed, instance=args.instance,
                           speed_factor=args.speed_factor or 0.0, controller=flags,
                           controller_preset=args.controller, cpu=args.cpu,
                           progress=print, faults=faults, wind=setup.wind)
    else:
        result = fly_case(args, setup, progress=print)
    result.data.save(out / "flight.npz")
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    m = result.metrics
    tracked = ("no tracking window flown" if m["rms_pos_err_m"] is None else
               f"position error rms {m['rms_pos_err_m'] * 1e3:.2f} mm, max {m['max_pos_err_m'] * 1e3:.2f} mm; "
               f"attitude rms {m['rms_att_err_deg']:.3f} deg")
    print(f"done: sim {m['sim_time_s']:.1f} s in {m['wall_time_s']:.2f} s (rtf {m['rtf']:.0f}x); {tracked}; "
          f"servo saturation {m['servo_sat_fraction']:.3f}")
    if faults:
        print(f"faults: {fault_summary(m['faults'])}")
    if push is not None:
        print(f"push {push.force_n:g} N east for {push.duration_s:g} s from t = {push.start_s:g} s: peak horizontal "
              f"deviation {m['push_peak_dev_m'] * 1e3:.1f} mm from the same flight without it")
    from autopilot.logger.flight_ulog import write_flight
    write_flight(result.data, out / "flight.ulg", param_values(ctl),
                 {"scenario": args.scenario, "seed": args.seed, "estimator": args.estimator,
                  "sensor_preset": args.sensor_preset, "mode": args.mode}, airframe=plant_af_scaled,
                 texts=result.events)
    print(f"wrote {out / 'metrics.json'}, {out / 'flight.npz'} and {out / 'flight.ulg'}")
    if args.plot:
        from coax_sim.plot_log import plot_log
        for path in plot_log(out / "flight.ulg", out):
            print(f"wrote {path}")
    if not m["goal_reached"]:  # the flight ran, but did not do what the scenario asks: exit 1
        print(f"coax-sim: {args.scenario} did not reach its goal: {goal_report(m)}", file=sys.stderr)
        return 1
    return 0


def _add_run(sub) -> None:
    p = sub.add_parser("run", help="run the SITL (simulator + autopilot) until Ctrl-C",
                       description="Start coax-sitl and coax-autopilot as a PX4-style SITL vehicle: "
                                   "QGroundControl, MAVSDK and MAVProxy connect over UDP. Ctrl-C stops both.")
    p.add_argument("--instance", type=int, default=0, help="vehicle i: sim TCP 4560+i, API UDP 14540+i, sysid 1+i")
    p.add_argument("--speed-factor", type=float, default=1.0,
                   help="sim time / wall time (1: real time, for QGroundControl; 0: as fast as lockstep allows)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--airframe", metavar="F", help="the simulated vehicle (default: the paper's)")
    p.add_argument("--autopilot-airframe", metavar="F", help="the autopilot's model (default: --airframe)")
    p.add_argument("--sensor-preset", choices=tuple(PRESETS), default="paper")
    p.add_argument("--log-dir", metavar="DIR", help="where both processes log (default runs/sitl-<instance>)")
    p.add_argument("--gcs-host", default="127.0.0.1", help="address the GCS/API links bind to (0.0.0.0: all)")
    p.add_argument("--allow-sysid", metavar="LIST",
                   help="comma-separated MAVLink system ids (1..255) the vehicle hears (passed on to coax-autopilot; "
                        "default: any)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key file (64 hex characters, chmod 600), passed on to coax-autopilot")
    add_fault_flag(p, "Passed on to coax-sitl")
    add_wind_flags(p, "Passed on to coax-sitl")
    add_controller_flag(p, "passed on to coax-autopilot, which sets the preset's parameters at start")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import signal
    import time

    from coax_sim.launcher import Pair

    faults = fault_flags(args.fault)
    wind = wind_flags(args, load_airframe(args.airframe))  # the flags' or the airframe file's
    sim_args = (*fault_argv(faults), *wind_argv(wind))
    autopilot_args: tuple[str, ...] = ()  # the flags passed on to coax-autopilot
    if args.allow_sysid is not None:  # checked here: a bad LIST stops before any process starts
        autopilot_args = ("--allow-sysid", ",".join(map(str, sorted(parse_sysids(args.allow_sysid)))))
    if args.signing_key:  # checked here: a bad key file stops before any process starts
        read_key_file(args.signing_key)
        autopilot_args += ("--signing-key", str(Path(args.signing_key).resolve()))
    if args.controller:
        autopilot_args += ("--controller", args.controller)
    check_free(args.instance, *INSTANCE_USERS)
    out = check_log_dir(args.log_dir or f"runs/sitl-{args.instance}")
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):  # explicit: a shell may start us with SIGINT ignored
        signal.signal(sig, lambda *_: stop.append(1))
    with Pair(out, instance=args.instance, speed_factor=args.speed_factor, seed=args.seed, airframe=args.airframe,
              autopilot_airframe=args.autopilot_airframe, sensor_preset=args.sensor_preset,
              gcs_host=args.gcs_host, sim_args=sim_args, autopilot_args=autopilot_args) as pair:
        print(f"coax-sitl vehicle {args.instance + 1} running (speed factor {args.speed_factor:g}; logs in {out})")
        print(f"  QGroundControl: automatic on {pair.gcs_url}")
        print(f"  MAVSDK:         {pair.mavsdk_url}")
        print(f"  MAVProxy:       mavproxy.py --master={pair.mavproxy_master}")
        if wind is not None:
            print("  wind: set FD_ACT_EN 0 before flying (the actuator check does not know the wind and reads "
                  "its load on the hinges as a servo failure: docs/failures.md)")
        print("Ctrl-C stops both processes.", flush=True)
        while pair.alive() and not stop:
            time.sleep(0.2)
        failed = not pair.alive()
    print("stopped" + (" (a process had exited: see the logs)" if failed else ""))
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="coax-sim", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    _add_fly(sub)
    _add_run(sub)
    from coax_sim.plot_log import add_plot_parser
    add_plot_parser(sub)
    from coax_sim.sweep import add_sweep_parser
    add_sweep_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
