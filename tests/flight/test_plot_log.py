"""coax-sim plot: the figures of a flight log exist, draw the log's data (same ranges, same time
axis, the actuator limits), and summary.md holds the flight's metrics."""
from __future__ import annotations

import argparse
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from pyulog import ULog

from autopilot.logger.flight_ulog import read_flight, write_flight
from coax_model.airframe import load_airframe
from coax_sim import plots
from coax_sim.cli import main as coax_sim
from coax_sim.plot_log import _complete_end, add_plot_parser, plot_log, read_log
from coax_sim.runner import fly

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

AF = load_airframe()
STEMS = ("trajectory_3d", "position", "attitude", "controls", "tracking_error", "imu", "gps_baro",
         "estimation_error")


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    result = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=2)
    path = tmp_path_factory.mktemp("plot") / "flight.ulg"
    write_flight(result.data, path, {}, {"scenario": "takeoff", "seed": 2, "estimator": "ekf"}, airframe=AF)
    topics = {d.name: d.data for d in ULog(str(path)).data_list}
    return result, path, topics


def _lines(fig, label: str) -> list:
    return [line for ax in fig.axes for line in ax.get_lines() if line.get_label() == label]


def _span(lines) -> tuple[float, float]:
    y = np.concatenate([np.asarray(line.get_ydata(), float) for line in lines])
    return float(np.nanmin(y)), float(np.nanmax(y))


def test_every_figure_and_the_summary_are_written(logged, tmp_path):
    _, path, _ = logged
    written = plot_log(path, tmp_path, svg=True)
    expected = [f"{s}.{e}" for s in STEMS for e in ("png", "svg")] + ["summary.md"]
    assert sorted(p.name for p in written) == sorted(expected)
    for p in written:
        assert p.stat().st_size > (20_000 if p.suffix == ".png" else 300), p


def test_figures_draw_the_logs_data(logged):
    _, path, topics = logged
    figs = plots.figures(read_flight(path), plots.Limits(AF.servo.tau_max, AF.rotor.w_max))
    try:
        assert set(figs) == set(STEMS)
        t = topics["coax_state_estimate"]["timestamp"] / 1e6
        for name, fig in figs.items():  # one time axis: the whole flight on every panel
            if name != "trajectory_3d":
                for ax in fig.axes:
                    assert ax.get_xlim() == (t[0], t[-1]), name
                    assert ax.get_xlabel() in ("", "time [s]") and ax.get_ylabel(), name
        gt = topics["coax_state_groundtruth"]
        x_truth = _lines(figs["position"], "truth")[0]  # panel x east: W x = NED east = the log's q[0]
        assert _span([x_truth]) == (gt["q[0]"].min(), gt["q[0]"].max())
        z_truth = figs["position"].axes[2].get_lines()[1]
        assert _span([z_truth]) == (gt["q[2]"].min(), gt["q[2]"].max()) and gt["q[2]"].max() > 1.0
        yaw = figs["attitude"].axes[2].get_lines()[1]
        assert _span([yaw]) == pytest.approx(np.degrees((gt["q[5]"].min(), gt["q[5]"].max())))
        cmd = topics["coax_actuator_command"]
        controls = figs["controls"]
        for ax, field in zip(controls.axes, ("tau_p", "tau_r", "w1", "w2"), strict=False):
            assert _span(ax.get_lines()[:1]) == (cmd[field].min(), cmd[field].max())
        limits = sorted(line.get_ydata()[0] for line in controls.axes[0].get_lines()[2:])
        assert limits == [-AF.servo.tau_max, AF.servo.tau_max]
        assert _span(_lines(figs["imu"], "gyro (raw)")) == pytest.approx(
            np.degrees(_span_of(topics["sensor_combined"], "gyro_rad")))
        gps = _lines(figs["gps_baro"], "GPS (valid time)")
        assert len(gps[0].get_xdata()) == len(topics["vehicle_gps_position"]["timestamp"])
        est = topics["coax_state_estimate"]
        err = _lines(figs["estimation_error"], "z")[0]
        assert _span([err]) == _span_from(est["q[2]"] - gt["q[2]"])
    finally:
        for fig in figs.values():
            plt.close(fig)


def _span_of(data: dict, name: str) -> tuple[float, float]:
    a = np.column_stack([data[f"{name}[{i}]"] for i in range(3)]).astype(float)
    return float(a.min()), float(a.max())


def _span_from(a: np.ndarray) -> tuple[float, float]:
    return float(np.nanmin(a)), float(np.nanmax(a))


def test_envelope_keeps_the_extremes_and_the_gaps():
    t = np.arange(100_000) * 1e-3
    y = np.sin(t) + np.random.default_rng(0).normal(0, 0.1, t.size)
    y[:5000] = np.nan
    te, ye = plots.envelope(t, y)
    assert len(te) <= 2 * plots.ENVELOPE_BUCKETS and np.all(np.diff(te) >= 0)
    assert (np.nanmin(ye), np.nanmax(ye)) == (np.nanmin(y), np.nanmax(y))
    assert np.isnan(ye[0]) and not np.isnan(ye[-1])


def test_summary_has_the_flights_metrics(logged, tmp_path):
    result, path, _ = logged
    plot_log(path, tmp_path, svg=False)
    text = (tmp_path / "summary.md").read_text()
    table = dict(re.findall(r"^\| (\w+) \| (.+) \|$", text, re.M))
    got = (table["scenario"], table["seed"], table["estimator"], table["coax_airframe"])
    assert got == ("takeoff", "2", "ekf", AF.name)
    assert float(table["sim_time_s"]) == pytest.approx(result.metrics["sim_time_s"], rel=1e-6)
    for key in ("rms_pos_err_m", "max_pos_err_m", "rms_alt_err_m", "rms_att_err_deg", "servo_sat_fraction",
                "ekf_rms_pos_err_m", "ekf_rms_vel_err_mps", "ekf_rms_yaw_err_deg", "gps_rms_horiz_err_m",
                "baro_rms_err_m"):
        assert float(table[key]) == pytest.approx(result.metrics[key], rel=1e-5, abs=1e-12), key
    assert table["landed_and_disarmed"] == str(result.metrics["landed_and_disarmed"])


def test_plot_command_defaults_to_the_logs_folder(logged):
    _, path, _ = logged
    parser = argparse.ArgumentParser()
    add_plot_parser(parser.add_subparsers())
    args = parser.parse_args(["plot", str(path), "--no-svg"])
    assert args.func(args) == 0
    assert (path.parent / "summary.md").exists() and (path.parent / "controls.png").exists()


def test_a_log_without_ground_truth_is_refused_clearly(tmp_path):
    """The autopilot's own autopilot.ulg has no truth: plot says which log to plot instead."""
    from autopilot.logger.flight_ulog import FlightUlog
    path = tmp_path / "autopilot.ulg"
    with FlightUlog(path, {}, {"scenario": "gcs"}, airframe=AF) as log:
        for k in range(50):
            log.step(k * 0.004, None, np.zeros(16), np.zeros(15), np.zeros(3), np.zeros(8), np.zeros(4), None,
                     "disarmed")
    with pytest.raises(ValueError, match="no ground truth"):
        plot_log(path, tmp_path / "out")


def test_a_truncated_log_plots_what_it_holds_and_says_so(logged, tmp_path, capsys):
    """A log cut in half (a writer killed mid-flight): the steps every series holds up to the
    cut are plotted, and the console and summary.md say the log is truncated."""
    _, path, _ = logged
    raw = path.read_bytes()
    cut = len(raw) // 2
    if _complete_end(raw[:cut]) == cut:  # half way is a message boundary: cut inside the next header
        cut += 1
    half = tmp_path / "half.ulg"
    half.write_bytes(raw[:cut])
    assert coax_sim(["plot", str(half), "--out", str(tmp_path / "out"), "--no-svg"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{half}: truncated at byte {cut}: the first" in err
    data, note = read_log(half)
    full = read_flight(path)
    n = len(data.t)
    assert 0 < n < len(full.t) and note.startswith("truncated") and f"{data.t[-1]:.2f} s" in note
    for name in ("t", "truth", "estimate", "command", "applied"):  # the full log's first n steps
        got, want = getattr(data, name), getattr(full, name)[:n]
        assert len(got) == n and np.array_equal(got, want, equal_nan=True), name
    assert list(data.phase) == list(full.phase[:n])
    table = dict(re.findall(r"^\| (\w+) \| (.+) \|$", (tmp_path / "out" / "summary.md").read_text(), re.M))
    assert table["log"] == note
    assert (tmp_path / "out" / "position.png").stat().st_size > 20_000


def test_a_file_that_is_no_flight_log_is_refused_in_one_line(logged, tmp_path, capsys):
    """Missing, empty, not a ULog, cut before any data, a ULog of something else: one line
    naming the problem, exit 2 (was: a traceback, or "has no ground truth")."""
    from autopilot.logger.ulog import UlogWriter
    _, path, _ = logged
    (tmp_path / "empty.ulg").write_bytes(b"")
    (tmp_path / "flight.csv").write_text("t,x\n0,1\n")
    (tmp_path / "head.ulg").write_bytes(path.read_bytes()[:100])
    other = UlogWriter(tmp_path / "px4.ulg", 0, {"sys_name": "PX4"}, {})
    other.close()
    cases = {"missing.ulg": "cannot read: No such file or directory",
             "empty.ulg": "empty file (0 bytes), not a flight log",
             "flight.csv": "not a ULog file (it starts with b't,x\\n0,1\\n'); plot a flight.ulg",
             "head.ulg": "truncated at byte 100, before the flight's first data",
             "px4.ulg": "a ULog but not a coax-sim flight log (it has no 'coax_home')"}
    for name, expect in cases.items():
        assert coax_sim(["plot", str(tmp_path / name), "--out", str(tmp_path / "out")]) == 2, name
        err = capsys.readouterr().err
        assert err == f"coax-sim: error: {tmp_path / name}: {expect}\n", err
