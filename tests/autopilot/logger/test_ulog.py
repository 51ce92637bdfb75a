"""UlogWriter: what pyulog reads back equals what was written (incl. after a flush and a kill)."""
from __future__ import annotations

import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from autopilot.logger import LogLevel, UlogWriter
from tests.coax_cli.diskfull import fill_disk

REPO = Path(__file__).resolve().parents[3]

INFO = {"sys_name": "coax-sitl", "ver_hw": "SITL", "ver_sw_release": 0x010E00FF,
        "sys_uuid": "0123abcd"}
PARAMS = {"COM_ARM_CHK": 3, "MC_ROLL_P": 6.5, "EKF2_GPS_NOISE": 0.1}
TOPICS = {  # (name, multi_id) -> fields
    ("vehicle_attitude", 0): [("q", "float[4]"), ("rollspeed", "float")],
    ("estimator_states", 0): [("states", "double[3]"), ("covariances", "float[3]"),
                              ("n_fused", "uint32_t"), ("flags", "int32_t")],
    ("vehicle_status", 0): [("nav_state", "uint8_t"), ("armed", "bool")],
    ("actuator_outputs", 0): [("output", "float[2]"), ("count", "uint64_t")],
    ("actuator_outputs", 1): [("output", "float[2]"), ("count", "uint64_t")],
}


def _samples(fields, n: int, rng) -> np.ndarray:
    """n rows of random values valid for the fields' types, flat in field order."""
    cols = []
    for _, type_str in fields:
        base, _, count = type_str.partition("[")
        count = int(count.rstrip("]") or 1)
        if base in ("float", "double"):
            cols.append(rng.normal(0, 100, (n, count)))
        elif base == "bool":
            cols.append(rng.integers(0, 2, (n, count)))
        elif base == "int32_t":
            cols.append(rng.integers(-2**31, 2**31, (n, count)))
        else:  # unsigned
            high = {"uint8_t": 2**8, "uint32_t": 2**32, "uint64_t": 2**63}[base]
            cols.append(rng.integers(0, high, (n, count), dtype=np.uint64))
    return np.hstack([c.astype(object) for c in cols])


_DTYPES = {"float": np.float32, "double": np.float64, "bool": np.int8, "uint8_t": np.uint8,
           "int32_t": np.int32, "uint32_t": np.uint32, "uint64_t": np.uint64}


def _expected_columns(fields, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Flat field name -> values as the file stores them (float32 rounding, bools as 0/1)."""
    out, col = {}, 0
    for name, type_str in fields:
        base, _, count = type_str.partition("[")
        names = [f"{name}[{i}]" for i in range(int(count.rstrip("]")))] if count else [name]
        for flat in names:
            out[flat] = np.array(list(rows[:, col]), _DTYPES[base])
            col += 1
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A log written with every topic, info, params, a text message and changed params."""
    path = tmp_path_factory.mktemp("ulog") / "flight.ulg"
    rng = np.random.default_rng(7)
    expected, times = {}, {}
    with UlogWriter(path, start_time_us=1_000, info=INFO, params=PARAMS) as log:
        topics = {key: log.add_topic(key[0], fields, multi_id=key[1])
                  for key, fields in TOPICS.items()}
        for k, (key, topic) in enumerate(topics.items()):
            n = 50 + 10 * k
            rows = _samples(TOPICS[key], n, rng)
            times[key] = 2_000 + np.arange(n, dtype=np.uint64) * (1_000 + k)
            for i, (t, row) in enumerate(zip(times[key], rows, strict=False)):
                # alternate numpy and list inputs; numpy only where its dtype is lossless
                values = row.astype(float) if i % 2 and key[0] == "vehicle_attitude" else list(row)
                topic.write(int(t), values)
            expected[key] = rows
            if k == 1:
                log.log(LogLevel.WARNING, "GPS glitch: position reset", 123_456)
                log.set_param("MC_ROLL_P", 7.25)
                log.set_param("COM_ARM_CHK", 5)
        log.log(3, "landed", 999_999)
    return path, expected, times


def test_topics_read_back_equal(written):
    path, expected, times = written
    ulog = ULog(str(path))
    assert not ulog.file_corruption
    got = {(d.name, d.multi_id): d for d in ulog.data_list}
    assert set(got) == set(TOPICS)
    for key, fields in TOPICS.items():
        data = got[key].data
        want = _expected_columns(fields, expected[key])
        assert list(data) == ["timestamp", *want]
        np.testing.assert_array_equal(data["timestamp"], times[key])
        for name, values in want.items():
            assert data[name].dtype == values.dtype, name
            np.testing.assert_array_equal(data[name], values, err_msg=f"{key} {name}")


def test_header_info_and_parameters(written):
    path, _, _ = written
    ulog = ULog(str(path))
    assert ulog.start_timestamp == 1_000
    assert ulog.msg_info_dict == INFO
    assert b"uint32_t ver_sw_release" in path.read_bytes()  # PX4's type for this key
    assert ulog.get_version_info_str() == "v1.14.0"
    assert ulog.initial_parameters == {k: float(np.float32(v)) if isinstance(v, float) else v
                                       for k, v in PARAMS.items()}
    assert isinstance(ulog.initial_parameters["COM_ARM_CHK"], int)
    # dated by the last sample logged before the change
    last = 2_000 + 59 * 1_001
    assert ulog.changed_parameters == [(last, "MC_ROLL_P", 7.25), (last, "COM_ARM_CHK", 5)]


def test_text_messages(written):
    path, _, _ = written
    messages = [(m.log_level_str(), m.timestamp, m.message) for m in ULog(str(path)).logged_messages]
    assert messages == [("WARNING", 123_456, "GPS glitch: position reset"),
                        ("ERROR", 999_999, "landed")]


def test_file_parses_after_each_flush(tmp_path):
    path = str(tmp_path / "f.ulg")
    log = UlogWriter(path, flush_interval_s=60)  # only the explicit flushes count here
    topic = log.add_topic("tick", [("i", "uint32_t")])
    log.flush()
    assert ULog(path).data_list == []
    for start, stop in ((0, 10), (10, 25)):
        for i in range(start, stop):
            topic.write(i, [i])
        log.flush()
        (data,) = ULog(path).data_list
        np.testing.assert_array_equal(data.data["i"], np.arange(stop))
    log.close()


def test_background_flush_by_wall_clock(tmp_path):
    path = str(tmp_path / "w.ulg")
    with UlogWriter(path, flush_interval_s=0.2) as log:
        topic = log.add_topic("tick", [("i", "uint32_t")])
        for i in range(30):
            topic.write(i, [i])
        time.sleep(0.6)  # no flush() call: the background thread writes the file
        (data,) = ULog(path).data_list
        np.testing.assert_array_equal(data.data["i"], np.arange(30))


def test_misuse_raises_clear_errors(tmp_path):
    log = UlogWriter(tmp_path / "e.ulg")
    topic = log.add_topic("tick", [("i", "uint32_t"), ("v", "float[2]")])
    with pytest.raises(ValueError, match="unsupported type"):
        log.add_topic("bad", [("x", "float16")])
    with pytest.raises(ValueError, match="field name"):
        log.add_topic("bad", [("timestamp", "float")])
    with pytest.raises(ValueError, match="same fields"):
        log.add_topic("tick", [("i", "uint32_t")], multi_id=1)
    with pytest.raises(struct.error):
        topic.write(0, [1, 2.0])  # three values expected
    topic.write(0, [1, 2.0, 3.0])
    with pytest.raises(RuntimeError, match="before the first write"):
        log.add_topic("late", [("x", "float")])
    log.close()
    with pytest.raises(ValueError, match="closed"):
        topic.write(1, [1, 2.0, 3.0])
    with pytest.raises(ValueError, match="closed"):
        log.log(LogLevel.INFO, "after close", 1)


_CHILD = """
import sys, time
from autopilot.logger import UlogWriter
log = UlogWriter(sys.argv[1])
topic = log.add_topic("tick", [("i", "uint32_t")])
print("started", flush=True)
t0, i = time.time(), 0
while True:
    topic.write(int(time.time() * 1e6), [i])
    i += 1
    time.sleep(max(0.0, t0 + i / 200 - time.time()))  # 200 samples per wall second
"""


@pytest.mark.slow  # starts a writer process and kills it
def test_killed_writer_leaves_log_up_to_last_second(tmp_path):
    path = tmp_path / "killed.ulg"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(path)], cwd=REPO,
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == "started\n"
    time.sleep(2.5)
    kill_us = time.time() * 1e6
    child.send_signal(signal.SIGKILL)
    child.wait()
    child.stdout.close()
    ulog = ULog(str(path))
    (data,) = ulog.data_list
    i, stamps = data.data["i"], data.data["timestamp"]
    np.testing.assert_array_equal(i, np.arange(len(i)))  # no gap, nothing lost before the tail
    assert stamps[-1] >= kill_us - 1.2e6  # every sample older than 1.2 s is in the file
    assert len(i) >= 200


def test_a_disk_that_fills_in_flight_stops_the_log_and_keeps_it_readable(tmp_path):
    """The disk fills in the middle of a sample: warned once, every whole sample before it reads
    back (pyulog skips the cut one), the writer keeps taking samples without error."""
    path = tmp_path / "full.ulg"
    told = []
    log = UlogWriter(path, flush_interval_s=60, on_write_error=told.append)
    topic = log.add_topic("tick", [("i", "uint32_t"), ("x", "double[8]")])
    topic.write(0, [0, *range(8)])  # begins the data section: the definitions are on disk now
    sample = 3 + 2 + 8 + 4 + 64  # message header, msg_id, timestamp, fields
    fill_disk(log, room=100 * sample + 40)
    for i in range(1, 1000):
        topic.write(1000 * i, [i, *range(8)])
        if i % 100 == 0:
            log.flush()
    log.log(LogLevel.ERROR, "after the disk filled", 10**6)
    log.close()
    assert told == ["Log full.ulg stopped: No space left on device"]
    assert log.write_error is not None and "full.ulg: No space left on device" in log.write_error
    (data,) = ULog(str(path)).data_list
    np.testing.assert_array_equal(data.data["i"], np.arange(100))
