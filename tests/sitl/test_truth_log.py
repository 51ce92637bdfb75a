"""The simulator's truth log: streamed as the flight goes, read back bit for bit with its events,
readable up to a cut last record (a killed simulator, a full disk) and never lost at stop."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coax_model.airframe import load_airframe
from sitl.core import SimulatorCore
from sitl.truth_log import MAGIC, TRUTH_FILE, TruthLog, read_truth
from tests.coax_cli.diskfull import fill_disk
from tests.sitl.rawpeer import RawPeer

AF = load_airframe()
ROW_BYTES = 1 + 32 * 8


def fly(log: TruthLog, n: int, events: dict[int, str] | None = None) -> np.ndarray:
    """n periods recorded into log (armed from period 10, events at the periods given);
    returns the rows as recorded."""
    core = SimulatorCore(AF, seed=1)
    rows = []
    for k in range(n):
        core.sensor_step()
        core.apply(np.array([0.01, -0.01, 60.0, 55.0]), k >= 10)
        log.record(core)
        rows.append([core.t, *core.state, *core.applied_inputs(), *core.command, core.armed])
        if events and k in events:
            log.event(core.t, events[k])
        core.advance()
    return np.array(rows)


def test_rows_and_events_read_back_exactly(tmp_path):
    path = tmp_path / TRUTH_FILE
    with TruthLog(path) as log:
        want = fly(log, 600, {100: "crash at t = 0.400 s, impact 3.1 m/s (rotor)", 450: "non-finite state: é"})
    got = read_truth(path)
    assert got.complete
    np.testing.assert_array_equal(got.t, want[:, 0])
    np.testing.assert_array_equal(got.state, want[:, 1:19])
    np.testing.assert_array_equal(got.applied, want[:, 19:23])
    np.testing.assert_array_equal(got.command, want[:, 23:27])
    assert not got.armed[9] and got.armed[10] and got.command[10, 2] == 60.0
    assert got.events == [(want[100, 0], "crash at t = 0.400 s, impact 3.1 m/s (rotor)"),
                          (want[450, 0], "non-finite state: é")]
    assert np.abs(got.state[-1, 16:18]).min() > 10  # the rotors spun up: real rows, not zeros


def test_rows_are_on_disk_as_the_flight_goes_and_an_event_at_once(tmp_path):
    path = tmp_path / TRUTH_FILE
    log = TruthLog(path, flush_interval_s=0.1)
    assert read_truth(path).t.shape == (0,)  # a valid, empty log from the start
    fly(log, 50)
    time.sleep(0.4)
    assert len(read_truth(path).t) == 50  # no flush() call, no close(): the thread wrote them
    slow = TruthLog(tmp_path / "slow.bin", flush_interval_s=60)
    slow.event(1.5, "crash")
    assert read_truth(tmp_path / "slow.bin").events == [(1.5, "crash")]
    log.close()
    slow.close()


def test_a_cut_file_reads_up_to_its_last_whole_record(tmp_path):
    path = tmp_path / TRUTH_FILE
    with TruthLog(path) as log:
        want = fly(log, 20, {9: "fault"})
    data = path.read_bytes()
    event_at = len(MAGIC) + 10 * ROW_BYTES
    event_bytes = 1 + 8 + 2 + len("fault")
    for cut, rows, events in [(len(MAGIC), 0, 0), (len(MAGIC) + 5 * ROW_BYTES + 100, 5, 0),
                              (event_at, 10, 0), (event_at + 4, 10, 0), (event_at + event_bytes - 1, 10, 0),
                              (event_at + event_bytes, 10, 1), (len(data) - 1, 19, 1), (len(data), 20, 1)]:
        (tmp_path / "cut.bin").write_bytes(data[:cut])
        got = read_truth(tmp_path / "cut.bin")
        assert len(got.t) == rows and len(got.events) == events, cut
        np.testing.assert_array_equal(got.state, want[:rows, 1:19])
        assert got.complete == (cut in (len(MAGIC), event_at, event_at + event_bytes, len(data)))


def test_other_files_are_refused(tmp_path):
    (tmp_path / "x.npz").write_bytes(b"PK\x03\x04" + bytes(100))
    with pytest.raises(ValueError, match="not a coax-sitl truth log"):
        read_truth(tmp_path / "x.npz")


def test_a_disk_that_fills_stops_the_truth_log_and_keeps_its_rows(tmp_path):
    path = tmp_path / TRUTH_FILE
    told = []
    log = TruthLog(path, flush_interval_s=60, on_write_error=told.append)
    fill_disk(log, room=10 * ROW_BYTES + 50)
    want = fly(log, 30)
    log.flush()
    fly(log, 30, {5: "crash"})  # taken, dropped
    log.close()
    assert told == ["Log sim_truth.bin stopped: No space left on device"]
    got = read_truth(path)
    assert not got.complete and got.events == []
    np.testing.assert_array_equal(got.state, want[:10, 1:19])


PORT = 4585  # instance 25: no other test's
SCRIPT = Path(sys.executable).with_name("coax-sitl")
CMD = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "sitl.cli"]


@pytest.mark.slow  # starts coax-sitl and kills it
def test_a_killed_simulator_leaves_its_truth_log(tmp_path):
    proc = subprocess.Popen(CMD + ["--instance", "25", "--quiet", "--log-dir", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        peer = RawPeer(PORT, connect_timeout=60)
        peer.heartbeat()
        for k in range(100):
            msgs = peer.step(timeout=5)
            peer.reply(msgs[-1].time_usec, [0.5, 0.5, 0.0, 0.0], armed=k >= 10)  # rotors at half speed
        time.sleep(1.5)  # more than the flush interval
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=10)
        peer.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    got = read_truth(tmp_path / TRUTH_FILE)
    assert len(got.t) == 100 and got.complete
    np.testing.assert_allclose(got.t, 0.004 * np.arange(100), rtol=0, atol=1e-12)
    assert got.armed[10] and not got.armed[9] and got.state[-1, 16] > 1.0  # the rotors spin up
