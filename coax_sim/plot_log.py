"""``coax-sim plot LOG [--out DIR]``: the paper's figures and a metrics summary of a flight log.

Reads the ULog (``autopilot.logger.flight_ulog``), writes the figures of ``coax_sim.plots`` as
PNG and SVG, and ``summary.md``: the run's info and the tracking (``metrics.tracking_metrics``)
and, for EKF flights, estimation (``metrics.estimation_metrics``) metrics of the data read back.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from autopilot.logger.flight_ulog import LoggedFlight, read_flight
from coax_sim import plots
from coax_sim.metrics import estimation_metrics, tracking_metrics

_INTERNAL_INFO = ("coax_home", "coax_tracking", "coax_tau_max", "coax_w_max", "coax_gps_delay_s")


def flight_metrics(data: LoggedFlight) -> dict:
    """tracking_metrics (+ estimation_metrics for EKF flights) of a flight read back."""
    out = tracking_metrics(data, data.tau_max)
    if plots.has_sensors(data):
        out.update(estimation_metrics(data))
    return out


def _fmt(value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def summary(data: LoggedFlight, log_path: Path) -> str:
    """summary.md: run info and the metrics table."""
    dt = float(data.t[1] - data.t[0]) if len(data.t) > 1 else 0.0
    info = {k: v for k, v in data.info.items() if k not in _INTERNAL_INFO}
    info["sim_time_s"] = float(data.t[-1] + dt)
    lines = [f"# Flight {log_path.name}", "", "| run | |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in info.items()]
    lines += ["", "| metric | value |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in flight_metrics(data).items()]
    return "\n".join(lines) + "\n"


def plot_log(log_path: str | Path, out_dir: str | Path | None = None, svg: bool = True) -> list[Path]:
    """Figures (PNG, and SVG) and summary.md of a flight log into out_dir (default: the log's
    folder); returns the paths written."""
    log_path = Path(log_path)
    out = Path(out_dir) if out_dir is not None else log_path.parent
    data = read_flight(log_path)
    if not len(data.t) or np.all(data.truth[:, :8] == 0) or np.isnan(data.truth[:, :8]).all():
        raise ValueError(f"{log_path} has no ground truth (the autopilot's own log): plot the run's "
                         "flight.ulg, which coax-sim writes with the simulator's truth merged in")
    written = plots.plot_flight(data, plots.Limits(data.tau_max, data.w_max), out, svg=svg)
    (out / "summary.md").write_text(summary(data, log_path))
    return [*written, out / "summary.md"]


def _plot(args: argparse.Namespace) -> int:
    for path in plot_log(args.log, args.out, svg=not args.no_svg):
        print(f"wrote {path}")
    return 0


def add_plot_parser(subparsers) -> None:
    """Register ``plot LOG [--out DIR] [--no-svg]`` on a subparsers object."""
    p = subparsers.add_parser("plot", help="figures and summary.md of a flight log (ULog)",
                              description="The paper's figures (PNG, SVG) and summary.md (metrics) "
                                          "of a flight log with ground truth: the flight.ulg that coax-sim fly writes "
                                          "(in process or merged from both processes' logs).")
    p.add_argument("log", metavar="LOG", type=Path, help="the flight's .ulg file")
    p.add_argument("--out", metavar="DIR", type=Path, help="output folder (default: the log's folder)")
    p.add_argument("--no-svg", action="store_true", help="PNG only")
    p.set_defaults(func=_plot)
