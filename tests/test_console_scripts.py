"""The console scripts exist, answer --help, and fail cleanly on a broken airframe."""
import subprocess
import sys

import pytest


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
