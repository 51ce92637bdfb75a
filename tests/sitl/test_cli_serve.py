"""``coax-sitl`` as a process: the serve default, speed factor, clean stop on SIGTERM / SIGINT
(port released, truth log written), the truth log of a killed simulator, one simulator per
instance and port, the instance's and the ports' ranges."""
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sitl.truth_log import TRUTH_FILE, read_truth
from tests.sitl.rawpeer import RawPeer

pytestmark = pytest.mark.slow  # starts coax-sitl processes

SCRIPT = Path(sys.executable).with_name("coax-sitl")
CMD = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "sitl.cli"]


def start(*args):
    return subprocess.Popen(CMD + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc, sig):
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise AssertionError("coax-sitl did not stop") from None
    return proc.returncode, err


def port_free(port):
    """Nobody listens on the port and a new server can bind it (as ours does, SO_REUSEADDR:
    the closed connection's TIME_WAIT may remain)."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        s.bind(("127.0.0.1", port))
        s.listen(1)
        return True
    except OSError:
        return False
    finally:
        s.close()


def test_serve_is_the_default_and_stops_cleanly_on_sigterm(tmp_path):
    proc = start("--instance", "8", "--speed-factor", "0", "--seed", "1", "--sensor-preset", "paper",
                 "--log-dir", str(tmp_path))
    try:
        peer = RawPeer(4568, connect_timeout=60)
        peer.heartbeat()
        for k in range(50):
            msgs = peer.step(timeout=5)
            assert msgs[-1].time_usec == 4000 * k
            peer.reply(msgs[-1].time_usec, [0.2, 0.2, 0.0, 0.0], armed=k >= 10)
        peer.step()
        rc, err = stop(proc, signal.SIGTERM)
        peer.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert rc == 0, err
    assert "simulator on tcp 127.0.0.1:4568" in err and "stopped at t = 0.200 s after 50 steps" in err
    assert port_free(4568)
    log = read_truth(tmp_path / TRUTH_FILE)
    assert log.t.shape == (50,) and log.state.shape == (50, 18) and log.applied.shape == (50, 4)
    assert np.allclose(np.diff(log.t), 0.004) and log.armed[10] and not log.armed[9] and log.complete
    assert (tmp_path / "sim_stats.json").exists()


def listening(port):
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
        return True
    except OSError:
        return False


def test_sigint_while_waiting_for_an_autopilot():
    proc = start("serve", "--instance", "9", "--quiet")
    try:
        deadline = time.monotonic() + 20
        while not listening(4569) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert listening(4569)
        rc, err = stop(proc, signal.SIGINT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert rc == 0, err
    assert port_free(4569)


def test_speed_factor_paces_sim_time():
    proc = start("--instance", "9", "--speed-factor", "1", "--quiet")
    try:
        peer = RawPeer(4569, connect_timeout=60)
        peer.heartbeat()
        t0 = None
        for k in range(251):
            msgs = peer.step(timeout=5)
            if k == 0:
                t0 = time.monotonic()
            peer.reply(msgs[-1].time_usec)
        wall = time.monotonic() - t0
        peer.close()
        stop(proc, signal.SIGTERM)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    # 250 steps of 4 ms at 1x: 1 s; the pacer catches up a late start (under load the first
    # step came ~35 ms late and the next 50 took 0.166 s), so over a second that is a few per cent
    assert 0.9 < wall < 2.0


def test_bad_options_are_clear_errors():
    r = subprocess.run(CMD + ["--sensor-preset", "nope", "--instance", "9"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "unknown sensor preset" in r.stderr
    r = subprocess.run(CMD + ["open-loop", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--inputs" in r.stdout


def wait_listening(port, proc, timeout=60):
    deadline = time.monotonic() + timeout
    while not listening(port):
        assert proc.poll() is None and time.monotonic() < deadline, "coax-sitl did not start"
        time.sleep(0.05)


def test_a_second_simulator_on_the_same_instance_fails_in_one_line():
    proc = start("--instance", "9", "--quiet")
    try:
        wait_listening(4569, proc)
        r = subprocess.run(CMD + ["--instance", "9"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        assert r.stderr.startswith(f"coax-sitl: error: instance 9 is in use by pid {proc.pid} ")
        assert len(r.stderr.strip().splitlines()) == 1
        assert listening(4569)  # the first one is untouched
        rc, _ = stop(proc, signal.SIGTERM)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert rc == 0


def test_a_taken_port_fails_in_one_line():
    """Linux refuses a second listener on a port even with SO_REUSEADDR on both sockets (that
    option only lets a new server bind over the closed connections' TIME_WAIT)."""
    proc = start("--port", "4569", "--quiet")
    try:
        wait_listening(4569, proc)
        r = subprocess.run(CMD + ["--port", "4569"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        assert r.stderr == "coax-sitl: error: cannot open the simulator link: Address already in use\n"
        stop(proc, signal.SIGTERM)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


@pytest.mark.parametrize("args, message", [
    (["--instance", "-1"], "--instance -1: must be 0..249"),
    (["--instance", "70000"], "--instance 70000: must be 0..249"),
    (["--port", "70000"], "--port 70000: must be 0..65535"),
    (["--udp", "0"], "--udp 0: must be 1..65535")])
def test_out_of_range_instance_and_ports_are_refused(args, message):
    r = subprocess.run(CMD + args, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.startswith(f"coax-sitl: error: {message}"), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
