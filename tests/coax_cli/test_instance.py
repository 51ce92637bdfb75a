"""The instance number: its range (the system id and every port fit), and the exclusive claim
(a second holder is refused naming the first's pid; a dead holder, even SIGKILLed, frees it)."""
import os
import signal
import subprocess
import sys

import pytest

from autopilot.mavlink.config import MavlinkConfig
from autopilot.mavlink.messages import API_BASE_PORT, API_LOCAL_BASE_PORT, GCS_LOCAL_BASE_PORT
from autopilot.parameters import declared
from coax_cli.command import InputError
from coax_cli.instance import INSTANCE_MAX, RUNTIME_ENV, check_free, check_instance, claim_instance
from coax_link.wire import TCP_BASE_PORT


@pytest.fixture(autouse=True)
def runtime(tmp_path, monkeypatch):
    """Claims in a folder of this test's own (no other run on the machine sees them)."""
    monkeypatch.setenv(RUNTIME_ENV, str(tmp_path))
    return tmp_path


@pytest.mark.parametrize("n", [-1, INSTANCE_MAX + 1, 70000])
def test_an_instance_out_of_range_is_one_line(n):
    with pytest.raises(InputError) as e:
        check_instance(n)
    assert str(e.value).startswith(f"--instance {n}: must be 0..{INSTANCE_MAX}") and "\n" not in str(e.value)


def test_the_last_instance_fits_the_system_id_and_every_port():
    assert check_instance(0) == 0 and check_instance(INSTANCE_MAX) == INSTANCE_MAX
    [sys_id] = [d for d in declared(MavlinkConfig) if d.name == "MAV_SYS_ID"]
    assert 1 + INSTANCE_MAX == sys_id.max  # PX4's MAV_SYS_ID range
    for base in (TCP_BASE_PORT, GCS_LOCAL_BASE_PORT, API_LOCAL_BASE_PORT, API_BASE_PORT):
        assert base + INSTANCE_MAX <= 65535


def test_a_second_claim_names_the_holder_until_it_releases():
    with claim_instance(3, "coax-autopilot"):
        with pytest.raises(InputError) as e:
            claim_instance(3, "coax-autopilot")
        assert str(e.value).startswith(f"instance 3 is in use by pid {os.getpid()} (coax-autopilot")
        with pytest.raises(InputError):
            check_free(3, "coax-sitl", "coax-autopilot")
        with claim_instance(3, "coax-sitl"), claim_instance(4, "coax-autopilot"):  # other programs, instances
            pass
    with claim_instance(3, "coax-autopilot"):  # released
        pass
    check_free(3, "coax-sitl", "coax-autopilot")


def test_a_killed_holder_leaves_the_instance_free(runtime):
    code = ("from coax_cli.instance import claim_instance; c = claim_instance(5, 'coax-sitl'); "
            "print('held', flush=True); input()")
    holder = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              env=dict(os.environ, **{RUNTIME_ENV: str(runtime)}))
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(InputError, match=f"instance 5 is in use by pid {holder.pid}"):
            claim_instance(5, "coax-sitl")
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    assert (runtime / "coax-sitl" / "coax-sitl-5.pid").exists()  # the stale file does not matter
    with claim_instance(5, "coax-sitl"):
        pass


@pytest.mark.parametrize("argv", [["run"], ["fly", "takeoff", "--mode", "split"]])
def test_coax_sim_refuses_an_instance_in_use_before_it_starts_anything(argv, capsys, tmp_path):
    """`coax-sim run` / `fly --mode split` start both processes: an instance either holds is one line."""
    from coax_sim.cli import main
    with claim_instance(55, "coax-autopilot"):
        assert main([*argv, "--instance", "55", "--log-dir" if argv == ["run"] else "--out", str(tmp_path / "o")]) == 2
    lock = tmp_path / "coax-sitl" / "coax-autopilot-55.pid"
    assert capsys.readouterr().err == f"coax-sim: error: instance 55 is in use by pid {os.getpid()} " \
                                      f"(coax-autopilot; lock file {lock})\n"
    assert not (tmp_path / "o").exists()
