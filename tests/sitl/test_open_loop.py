"""``coax-sitl open-loop``: zero-order hold, output columns, errors on bad input."""
import csv
import subprocess
import sys

import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from sitl.cli import main
from sitl.open_loop import OUTPUT_COLUMNS
from sitl.plant import Plant, PlantOptions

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
