"""The console scripts exist, answer --help, and fail cleanly on a broken airframe."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # starts the console scripts as processes


@pytest.mark.parametrize("module, words", [("sitl.cli", "open-loop"), ("autopilot.app.cli", "gains"),
                                           ("coax_sim.cli", "fly")])
def test_help(module, words):
    r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and words in r.stdout


def test_gains_reports_a_stable_design():
    r = subprocess.run([sys.executable, "-m", "autopilot.app.cli", "gains"], capture_output=True, text=True)
    assert r.returncode == 0 and "-> stable" in r.stdout


def test_broken_airframe_is_a_clear_error(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("name = 'x'\n")
    r = subprocess.run([sys.executable, "-m", "autopilot.app.cli", "gains", "--airframe", str(f)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "missing key 'environment'" in r.stderr and str(f) in r.stderr


def test_gains_flags_set_the_design():
    r = subprocess.run([sys.executable, "-m", "autopilot.app.cli", "gains", "--rate", "100", "--no-integral",
                        "--delay-samples", "1"], capture_output=True, text=True)
    assert r.returncode == 0 and "controller 100 Hz, design delay 1" in r.stdout
    assert "+ 0 integral + 4 delayed-command" in r.stdout and "-> stable" in r.stdout


def test_a_bad_shared_flag_value_is_one_line_and_exit_2():
    r = subprocess.run([sys.executable, "-m", "coax_sim.cli", "fly", "hover", "--delay-samples", "2"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "argument --delay-samples: invalid choice: 2" in r.stderr and not r.stdout
