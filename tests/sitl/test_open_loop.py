"""``coax-sitl open-loop``: zero-order hold, output columns, errors on bad input."""
import csv
import subprocess
import sys

import numpy as np
import pytest

from coax_model.airframe import DEFAULT_AIRFRAME, load_airframe
from coax_model.dynamics import hover_input
from sitl.cli import main
from sitl.open_loop import OUTPUT_COLUMNS
from sitl.plant import STATE_NAMES, Plant, PlantOptions
from sitl.step_limit import RK4_RADIUS, rk4_step_limit

AF = load_airframe()


def _inputs(tmp_path, rows):
    f = tmp_path / "in.csv"
    f.write_text("t,tau_p,tau_r,w1,w2\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return f


def test_output_rows_follow_the_zero_order_hold(tmp_path):
    w0 = hover_input(AF)[2]
    rows = [(0, 0, 0, w0, w0), (0.2, 0.01, -0.005, w0 + 1, w0 - 1), (0.3, 0, 0, w0, w0)]
    out = tmp_path / "out.csv"
    assert main(["open-loop", "--inputs", str(_inputs(tmp_path, rows)), "--out", str(out),
                 "--ideal-actuators", "--no-ground", "--x0", "z=10,psi=0.3"]) == 0
    data = list(csv.reader(out.open()))
    assert tuple(data[0]) == OUTPUT_COLUMNS
    arr = np.array(data[1:], float)
    assert len(arr) == 301  # one row per 1 ms step plus the final state
    np.testing.assert_allclose(arr[:, 0], np.arange(301) * 1e-3, atol=1e-12)
    i = OUTPUT_COLUMNS.index
    assert arr[0, i("z")] == 10.0 and arr[0, i("psi")] == 0.3
    np.testing.assert_allclose(arr[:200, i("tau_p")], 0.0)
    np.testing.assert_allclose(arr[200:, i("tau_p")], 0.01)
    np.testing.assert_allclose(arr[200:, i("w1")], w0 + 1)
    # The same run stepped by hand gives the same final state.
    X0 = np.zeros(18)
    X0[2], X0[5] = 10.0, 0.3
    X0[16:] = w0
    plant = Plant(AF, PlantOptions(ideal_actuators=True, ground=False), X0)
    plant.step(rows[0][1:], 200)
    plant.step(rows[1][1:], 100)
    np.testing.assert_array_equal(arr[-1, 1:17], plant.state[:16])
    # Hover holds for the first 0.2 s; then the differential speeds yaw it (reaction torque on +z).
    assert abs(arr[199, i("z")] - 10.0) < 1e-12
    assert arr[-1, i("psi_dot")] > 0


def test_final_state_printed_without_out(tmp_path, capsys):
    rows = [(0, 0, 0, 0, 0), (0.05, 0, 0, 0, 0)]
    assert main(["open-loop", "--inputs", str(_inputs(tmp_path, rows))]) == 0
    text = capsys.readouterr().out
    assert "energy" in text and "theta_r_dot" in text


@pytest.mark.parametrize("body, expect", [
    ("t,tau_p,tau_r,w1,w2\n0,0,0,0,0\n0.1,0,x,0,0\n", "row 3, column 'tau_r'"),
    ("t,tau_p,tau_r,w1,w2\n0,0,0,0,0\n0,0,0,0,0\n", "row 3, column 't'"),
    ("t,tau_p,tau_r,w1,w2\n0,0,0,0,0\n0.1,0,0,0\n", "row 3: expected 5 columns"),
    ("t,tau_p,w1,w2\n0,0,0,0\n", "header"),
    ("t,tau_p,tau_r,w1,w2\n0,0,0,nan,0\n0.1,0,0,0,0\n", "row 2, column 'w1'"),
])
def test_bad_input_files_name_row_and_column(tmp_path, capsys, body, expect):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    assert main(["open-loop", "--inputs", str(f)]) == 2
    assert expect in capsys.readouterr().err


def test_bad_x0(tmp_path, capsys):
    f = _inputs(tmp_path, [(0, 0, 0, 0, 0), (0.01, 0, 0, 0, 0)])
    assert main(["open-loop", "--inputs", str(f), "--x0", "height=3"]) == 2
    assert "--x0" in capsys.readouterr().err


@pytest.mark.slow  # starts the console script
def test_console_script_help():
    for script in ("sitl.cli",):
        r = subprocess.run([sys.executable, "-m", script, "open-loop", "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "--ideal-actuators" in r.stdout


@pytest.mark.parametrize("flags, expect", [
    (["--dt", "0"], "--dt 0.0 s: the step must be a positive number of seconds"),
    (["--dt", "-0.001"], "--dt -0.001 s: the step must be a positive number"),
    (["--dt", "nan"], "--dt nan s: the step must be a positive number"),
    (["--dt", "inf"], "--dt inf s: the step must be a positive number"),
    (["--dt", "0.3"], "--dt 0.3 s: RK4 is unstable above 1.63 ms for this airframe: its stiffest mode, "
                      "|lambda| = 1599/s resting on its feet"),
    (["--dt", "0.006", "--no-ground"], "above 5.05 ms for this airframe: its stiffest mode, |lambda| = 514/s hovering"),
    (["--x0", "z=nan"], "--x0: 'z=nan': not finite"),
    (["--x0", "phi=inf,z=1"], "--x0: 'phi=inf': not finite"),
])
def test_bad_step_and_initial_state_are_one_line_and_exit_2(tmp_path, capsys, flags, expect):
    """The issue's reproductions: --dt 0 divided by zero, --dt -0.001 integrated nothing, --dt 0.3
    gave a wrong answer, --x0 z=nan gave NaN output; all exited 0 or with a traceback."""
    f = _inputs(tmp_path, [(0, 0, 0, 0, 0), (1, 0, 0, 0, 0)])
    out = tmp_path / "out.csv"
    assert main(["open-loop", "--inputs", str(f), "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert expect in err and err.count("\n") == 1, err
    assert not out.exists()


def test_an_airframe_rate_below_the_step_limit_is_named(tmp_path, capsys):
    af = tmp_path / "slow.toml"
    af.write_text(DEFAULT_AIRFRAME.read_text().replace("rate_hz = 1000.0 ", "rate_hz = 250.0 "))
    f = _inputs(tmp_path, [(0, 0, 0, 0, 0), (0.1, 0, 0, 0, 0)])
    assert main(["open-loop", "--inputs", str(f), "--airframe", str(af)]) == 2
    err = capsys.readouterr().err
    assert f"{af}: key 'physics.rate_hz': 250 Hz (a 4 ms step): RK4 is unstable above 1.63 ms" in err


def test_rk4_radius_lies_inside_the_stability_region():
    z = RK4_RADIUS * np.exp(1j * np.linspace(np.pi / 2, np.pi, 2001))
    assert np.all(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1.0)
    z = 2.7 * np.exp(1j * np.radians(120.0))  # the boundary comes closest near 120 deg
    assert np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) > 1.0


def test_the_step_limit_is_where_the_resting_vehicle_goes_unstable():
    """Resting on its feet, a yaw rate of 1e-6 rad/s dies out at 0.9 times the limit and grows
    to the friction law's slip speed at 1.2 times it (the stiffest mode: friction on the feet
    against the yaw inertia)."""
    limit = rk4_step_limit(Plant(AF))
    assert 1e-3 < limit.dt_max < 2e-3  # the default 1 kHz lies inside
    for scale, grows in ((0.9, False), (1.2, True)):
        plant = Plant(AF, PlantOptions(dt=scale * limit.dt_max))
        X = plant.state.copy()
        X[STATE_NAMES.index("psi_dot")] = 1e-6
        plant.set_state(X)
        plant.step(np.zeros(4), 300)
        assert (abs(plant.state[STATE_NAMES.index("psi_dot")]) > 1e-3) == grows, scale


def test_out_into_a_missing_folder_creates_it_and_an_unwritable_one_is_refused(tmp_path, capsys):
    f = _inputs(tmp_path, [(0, 0, 0, 0, 0), (0.01, 0, 0, 0, 0)])
    out = tmp_path / "new" / "folder" / "out.csv"
    assert main(["open-loop", "--inputs", str(f), "--out", str(out)]) == 0
    assert len(out.read_text().splitlines()) == 12  # header + 10 steps + the final state
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["open-loop", "--inputs", str(f), "--out", str(blocker / "out.csv")]) == 2
    err = capsys.readouterr().err
    assert f"--out {blocker / 'out.csv'}: cannot write" in err and err.count("\n") == 1
