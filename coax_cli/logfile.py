"""Append-only log files flushed by wall clock, and what they do when the disk fails them.

Writers append whole, encoded records (bytes) to a bounded in-memory queue; a background
thread writes the queued records to the file every `interval_s` seconds of wall time (and
`flush()` / `close()` write them at once). Appending takes no lock (`collections.deque.append`
is thread-safe), so the per-record cost stays a few hundred nanoseconds. Data reach the OS
(page cache) at each flush, which survives a killed process; no fsync, so not an OS crash.

Failure policy (PX4's logger stops a log on a write error, too): the first write that fails
(disk full, I/O error: any OSError) is warned once, as a log line with the path and as
``on_write_error(text)``, a short text for a STATUSTEXT ("Log NAME stopped: CAUSE"). The file
keeps what was written before it (whole records, perhaps a cut last one, which the readers
tolerate) and every later record is dropped, so the process keeps running and its memory stays
bounded. The queue holds at most ``MAX_PENDING`` records: if a stalled disk lets it fill, the
oldest are dropped (warned once as well).
"""
from __future__ import annotations

import logging
import os
import threading
from collections import deque
from collections.abc import Callable
from typing import Self

log = logging.getLogger(__name__)

MAX_PENDING = 1 << 18  # queued records; an autopilot ULog queues ~4000 a second
WriteErrorHandler = Callable[[str], None]  # gets a short warning (<= 50 characters for a short name and cause)


class FlushingFile:
    """Binary file written by a background thread at least every `interval_s` s of wall time;
    ``on_write_error``: told once, from the thread that flushed, when writing fails (see the
    module doc); ``error``: the log line's text (None while writing works)."""

    def __init__(self, path: str | os.PathLike, interval_s: float = 1.0,
                 on_write_error: WriteErrorHandler | None = None):
        if interval_s <= 0:
            raise ValueError(f"flush interval must be > 0 s, got {interval_s}")
        self.path = os.fspath(path)
        self.name = os.path.basename(self.path)
        self._file = open(path, "wb", buffering=0)  # no hidden buffer: a flush is all on disk, or it failed
        self._pending: deque[bytes] = deque(maxlen=MAX_PENDING)
        self.append = self._pending.append  # append(record: bytes): queue one whole record
        self.on_write_error = on_write_error
        self.error: str | None = None
        self._overflowed = False
        self._lock = threading.Lock()  # serialises the writes of the thread and of flush()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(interval_s,), daemon=True,
                                        name=f"flush {self.path}")
        self._thread.start()

    @property
    def closed(self) -> bool:
        return self._file.closed

    def _run(self, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            self.flush()

    def flush(self) -> None:
        """Write every queued record to the file (in order) and hand it to the OS; after a
        write error, drop them."""
        with self._lock:
            due = self._write_queued()
        for text, short in due:  # outside the lock: the callback may take its time
            self._warn(text, short)

    def _write_queued(self) -> list[tuple[str, str]]:
        """Write (after a write error: drop) the queued records; -> the warnings now due, as
        (log line, short text)."""
        pending = self._pending
        n = len(pending)
        if n == 0:
            return []
        if self.error is not None:
            pending.clear()
            return []
        due = []
        if n == pending.maxlen and not self._overflowed:
            self._overflowed = True
            due.append((f"log {self.path}: the disk did not keep up, the oldest queued records were dropped",
                        f"Log {self.name}: records dropped"))
        pop = pending.popleft
        data = memoryview(b"".join([pop() for _ in range(n)]))
        try:
            while data:
                data = data[self._file.write(data):]
        except OSError as e:
            self.error = (f"cannot write log {self.path}: {e.strerror or e}; logging to it stopped "
                          "(what was written stays readable)")
            due.append((self.error, f"Log {self.name} stopped: {e.strerror or e}"))
        return due

    def _warn(self, text: str, short: str) -> None:
        log.warning(text)
        if self.on_write_error is not None:
            try:
                self.on_write_error(short)
            except Exception:  # the flushing thread must live on, or the queue would grow
                log.exception("%s: on_write_error failed", self.path)

    def close(self) -> None:
        """Stop the thread, write what is queued and close the file (idempotent)."""
        if self._file.closed:
            return
        self._stop.set()
        self._thread.join()
        self.flush()
        self._file.close()


class LogFile:
    """Base of the log writers: flush/close of their sink, and use as a context manager."""

    def __init__(self, path: str | os.PathLike, flush_interval_s: float = 1.0,
                 on_write_error: WriteErrorHandler | None = None):
        self._sink = FlushingFile(path, flush_interval_s, on_write_error)

    @property
    def path(self) -> str:
        return self._sink.path

    @property
    def write_error(self) -> str | None:
        """Why writing stopped (the warning's text), or None while it works."""
        return self._sink.error

    def flush(self) -> None:
        """Write everything logged so far to the file now."""
        self._sink.flush()

    def close(self) -> None:
        """Write everything logged and close the file (idempotent)."""
        self._sink.close()

    def _check_open(self) -> None:
        if self._sink.closed:
            raise ValueError(f"{type(self).__name__} is closed")

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
