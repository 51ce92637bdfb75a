"""FlushingFile's failure policy: a failed write is warned once (log line and callback), the
file keeps what was written before it, later records are dropped (bounded memory) and the
flushing thread lives on; a queue the disk does not drain drops its oldest records, warned."""
import logging
import time

import pytest

from coax_cli import logfile
from coax_cli.logfile import FlushingFile
from tests.coax_cli.diskfull import fill_disk

RECORD = bytes(range(100))


def test_a_full_disk_is_warned_once_and_the_written_part_stays(tmp_path, caplog):
    told = []
    f = FlushingFile(tmp_path / "x.log", interval_s=0.05, on_write_error=told.append)
    disk = fill_disk(f, room=250)
    with caplog.at_level(logging.WARNING, logger="coax_cli.logfile"):
        for _ in range(3):
            f.append(RECORD)
        f.flush()  # 300 bytes for 250 of room: cut in the third record
        for _ in range(20):  # the background thread keeps flushing: into nothing
            for _ in range(1000):
                f.append(RECORD)
            time.sleep(0.01)
        time.sleep(0.2)
        assert len(f._pending) == 0  # dropped, not kept
        assert f._thread.is_alive()
        f.close()
    assert told == ["Log x.log stopped: No space left on device"]
    assert disk.failed_writes == 1  # nothing was tried after the error
    assert [r.getMessage() for r in caplog.records] == [f.error]
    assert f.error.startswith(f"cannot write log {tmp_path / 'x.log'}: No space left on device; logging to it stopped")
    assert (tmp_path / "x.log").read_bytes() == (RECORD * 3)[:250]


def test_dev_full_fails_at_the_first_flush_without_raising():
    told = []
    f = FlushingFile("/dev/full", interval_s=60, on_write_error=told.append)
    f.append(RECORD)
    f.flush()
    f.append(RECORD)
    f.close()
    assert told == ["Log full stopped: No space left on device"]


def test_a_queue_the_disk_does_not_drain_drops_its_oldest_records(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(logfile, "MAX_PENDING", 8)
    told = []
    f = FlushingFile(tmp_path / "slow.log", interval_s=60, on_write_error=told.append)
    with caplog.at_level(logging.WARNING, logger="coax_cli.logfile"):
        for i in range(20):
            f.append(bytes([i]))
        f.flush()
        f.append(bytes([20]))
        f.close()
    assert (tmp_path / "slow.log").read_bytes() == bytes(range(12, 21))  # the newest 8, then the next one
    assert told == ["Log slow.log: records dropped"] and f.error is None
    assert "the disk did not keep up" in caplog.text


def test_interval_must_be_positive(tmp_path):
    with pytest.raises(ValueError, match="flush interval"):
        FlushingFile(tmp_path / "x.log", interval_s=0)


def test_a_failing_callback_does_not_stop_the_flushing_thread(tmp_path, caplog):
    def broken(_text):
        raise RuntimeError("the app's handler is broken")

    f = FlushingFile(tmp_path / "x.log", interval_s=0.05, on_write_error=broken)
    fill_disk(f, room=0)
    with caplog.at_level(logging.WARNING, logger="coax_cli.logfile"):
        f.append(RECORD)
        time.sleep(0.3)
        for _ in range(1000):
            f.append(RECORD)
        time.sleep(0.3)
    assert f._thread.is_alive() and len(f._pending) == 0 and f.error is not None
    assert "on_write_error failed" in caplog.text
    f.close()
