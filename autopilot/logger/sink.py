"""Append-only log file flushed by wall clock: what a killed process leaves behind is readable.

Writers append whole, encoded records (bytes) to an in-memory queue; a background thread
writes the queued records to the file every `interval_s` seconds of wall time (and `flush()`
/ `close()` write them at once). Appending takes no lock (`collections.deque.append` is
thread-safe), so the per-record cost stays a few hundred nanoseconds. Data reach the OS
(page cache) at each flush, which survives a killed process; no fsync, so not an OS crash.
"""
from __future__ import annotations

import os
import threading
from collections import deque
from typing import Self


class FlushingFile:
    """Binary file written by a background thread at least every `interval_s` s of wall time."""

    def __init__(self, path: str | os.PathLike, interval_s: float = 1.0):
        if interval_s <= 0:
            raise ValueError(f"flush interval must be > 0 s, got {interval_s}")
        self._file = open(path, "wb")
        self._pending: deque[bytes] = deque()
        self.append = self._pending.append  # append(record: bytes): queue one whole record
        self._lock = threading.Lock()  # serialises the writes of the thread and of flush()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(interval_s,), daemon=True,
                                        name=f"flush {os.fspath(path)}")
        self._thread.start()

    @property
    def closed(self) -> bool:
        return self._file.closed

    def _run(self, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            self.flush()

    def flush(self) -> None:
        """Write every queued record to the file (in order) and hand it to the OS."""
        with self._lock:
            n = len(self._pending)
            if n:
                pop = self._pending.popleft
                self._file.write(b"".join([pop() for _ in range(n)]))
                self._file.flush()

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

    def __init__(self, path: str | os.PathLike, flush_interval_s: float = 1.0):
        self._sink = FlushingFile(path, flush_interval_s)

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
