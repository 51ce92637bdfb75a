"""``coax-autopilot run``'s refusals, each one line and exit 2: controller flags without a
scenario (the MAVLink vehicle follows its parameters), an instance out of range, an instance
another autopilot holds (issue 12, reproduction 5), and a link port another program holds."""
import os
import socket
import subprocess
import sys
import time

import pytest

from autopilot.app.cli import PROG, main
from autopilot.mavlink.messages import GCS_LOCAL_BASE_PORT
from coax_cli.instance import RUNTIME_ENV, claim_instance

NO_SIM = "tcp:127.0.0.1:1"  # nothing listens there


@pytest.fixture(autouse=True)
def runtime(tmp_path, monkeypatch):
    """Instance claims in this test's own folder."""
    monkeypatch.setenv(RUNTIME_ENV, str(tmp_path / "run"))
    return tmp_path / "run"


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{PROG}: error: "), err
    return err


@pytest.mark.parametrize("flag", ["--no-feedforward", "--no-integral"])
def test_controller_flags_without_a_scenario_are_refused_in_one_line(flag, capsys, tmp_path):
    code = main(["run", flag, "--params-file", str(tmp_path / "p.json"), "--sim", NO_SIM])
    assert code == 2
    err = one_line_error(capsys)
    assert flag in err and "COAX_FF_EN" in err
    assert not (tmp_path / "p.json").exists()  # nothing stored


@pytest.mark.parametrize("n", ["-1", "70000"])
def test_an_instance_out_of_range_is_refused(n, capsys):
    """-1 ran as system id 0; 70000 raised OverflowError (a port beyond 16 bits)."""
    assert main(["run", "--instance", n, "--sim", NO_SIM]) == 2
    assert f"--instance {n}: must be 0..249" in one_line_error(capsys)


def test_an_instance_held_by_another_autopilot_is_refused(capsys, tmp_path):
    with claim_instance(51, PROG):
        assert main(["run", "--instance", "51", "--sim", NO_SIM, "--params-file", str(tmp_path / "p.json")]) == 2
    assert f"instance 51 is in use by pid {os.getpid()}" in one_line_error(capsys)


def test_a_link_port_held_by_another_program_is_refused(capsys, tmp_path):
    """The links bind exclusively: with SO_REUSEADDR two vehicles shared the ports."""
    port = GCS_LOCAL_BASE_PORT + 52
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))
        assert main(["run", "--instance", "52", "--sim", NO_SIM, "--params-file", str(tmp_path / "p.json")]) == 2
    assert f"cannot open the GCS and API links: udp 127.0.0.1:{port}: Address already in use" in one_line_error(capsys)


@pytest.mark.slow  # starts two autopilot processes
def test_a_second_autopilot_process_on_an_instance_exits_2_and_the_first_flies_on(tmp_path, runtime):
    env = dict(os.environ, **{RUNTIME_ENV: str(runtime)}, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "autopilot.app.cli", "run", "--instance", "53", "--sim", NO_SIM,
           "--params-file", str(tmp_path / "p.json")]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        t_end = time.monotonic() + 120
        while "GCS link on" not in first.stdout.readline():  # bound its links
            assert first.poll() is None and time.monotonic() < t_end
        second = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
        assert second.returncode == 2
        assert second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
        assert f"{PROG}: error: instance 53 is in use by pid {first.pid}" in second.stderr
        assert first.poll() is None
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, pytest.raises(OSError):
            s.bind(("127.0.0.1", GCS_LOCAL_BASE_PORT + 53))  # its GCS port is its alone
    finally:
        first.terminate()
        first.wait(30)
