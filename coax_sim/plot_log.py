"""``coax-sim plot LOG [--out DIR]``: the paper's figures and a metrics summary of a flight log.

Reads the ULog (``autopilot.logger.flight_ulog``), writes the figures of ``coax_sim.plots`` as
PNG and SVG, and ``summary.md``: the run's info and the tracking (``metrics.tracking_metrics``)
and, for EKF flights, estimation (``metrics.estimation_metrics``) metrics of the data read back.
A file that is missing, empty, not a ULog or no flight log is refused in one line
(``read_log``); a truncated one (a writer killed mid-flight) is plotted as far as it goes,
and the console and summary.md say so.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pyulog.core import ULog
from pyulog.exceptions import ULogException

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


def summary(data: LoggedFlight, log_path: Path, note: str | None = None) -> str:
    """summary.md: run info (and the reader's note on a damaged log) and the metrics table."""
    dt = float(data.t[1] - data.t[0]) if len(data.t) > 1 else 0.0
    info = {k: v for k, v in data.info.items() if k not in _INTERNAL_INFO}
    info["sim_time_s"] = float(data.t[-1] + dt)
    if note:
        info["log"] = note
    lines = [f"# Flight {log_path.name}", "", "| run | |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in info.items()]
    lines += ["", "| metric | value |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in flight_metrics(data).items()]
    return "\n".join(lines) + "\n"


_ULOG_MAGIC = ULog.HEADER_BYTES  # "ULog" 0x01 0x12 0x35, then the version byte
_ULOG_HEADER = 16  # magic, version, uint64 start time
_STEP_SERIES = ("t", "truth", "estimate", "reference", "reference_yaw", "q_ref", "command", "applied", "phase")


def _complete_end(raw: bytes) -> int:
    """Where the last whole message of a ULog ends (each is uint16 size, uint8 type, payload)."""
    end = _ULOG_HEADER
    while end + 3 <= len(raw):
        size = int.from_bytes(raw[end:end + 2], "little")
        if end + 3 + size > len(raw):
            break
        end += 3 + size
    return end


def read_log(path: str | Path) -> tuple[LoggedFlight, str | None]:
    """A flight log read for plotting, and a note if it is damaged (truncated: the steps every
    series holds, up to where the file ends; or parts pyulog skipped). ValueError in one line if
    the file is missing, empty, not a ULog, no coax-sim flight log, or holds no step."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror or e}") from None
    if not raw:
        raise ValueError(f"{path}: empty file (0 bytes), not a flight log")
    if not raw.startswith(_ULOG_MAGIC):
        raise ValueError(f"{path}: not a ULog file (it starts with {raw[:8]!r}); plot a flight.ulg")
    cut = _complete_end(raw) < len(raw) or len(raw) < _ULOG_HEADER
    where = f"truncated at byte {len(raw)}"
    warnings = io.StringIO()
    try:
        with contextlib.redirect_stdout(warnings):  # pyulog prints what it skips
            data = read_flight(path)
    except KeyError as e:
        raise ValueError(f"{path}: {where}, before the flight's first data" if cut else
                         f"{path}: a ULog but not a coax-sim flight log (it has no {e.args[0]!r})") from None
    except (ULogException, OSError, IndexError, ValueError) as e:  # what pyulog raises on a damaged file
        raise ValueError(f"{path}: {where}, before the flight's first data" if cut else
                         f"{path}: a damaged ULog: {e}") from None
    n = min(len(getattr(data, name)) for name in _STEP_SERIES)
    if n == 0:
        raise ValueError(f"{path}: holds no flight step" + (f" ({where})" if cut else ""))
    data = dataclasses.replace(data, **{name: getattr(data, name)[:n] for name in _STEP_SERIES})
    note = None
    if cut:
        note = f"{where}: the first {data.t[-1]:.2f} s of the flight, as far as every series goes"
    elif warnings.getvalue():
        note = f"damaged: pyulog skipped what it could not parse ({warnings.getvalue().splitlines()[0]})"
    return data, note


def plot_log(log_path: str | Path, out_dir: str | Path | None = None, svg: bool = True,
             warn: Callable[[str], None] | None = None) -> list[Path]:
    """Figures (PNG, and SVG) and summary.md of a flight log into out_dir (default: the log's
    folder); returns the paths written. warn: told (one line) when the log is damaged."""
    log_path = Path(log_path)
    out = Path(out_dir) if out_dir is not None else log_path.parent
    data, note = read_log(log_path)
    if np.all(data.truth[:, :8] == 0) or np.isnan(data.truth[:, :8]).all():
        raise ValueError(f"{log_path} has no ground truth (the autopilot's own log): plot the run's "
                         "flight.ulg, which coax-sim writes with the simulator's truth merged in")
    if note and warn:
        warn(f"{log_path}: {note}")
    written = plots.plot_flight(data, plots.Limits(data.tau_max, data.w_max), out, svg=svg)
    (out / "summary.md").write_text(summary(data, log_path, note))
    return [*written, out / "summary.md"]


def _plot(args: argparse.Namespace) -> int:
    for path in plot_log(args.log, args.out, svg=not args.no_svg,
                         warn=lambda line: print(f"coax-sim: warning: {line}", file=sys.stderr)):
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
