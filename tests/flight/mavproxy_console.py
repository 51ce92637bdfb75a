"""MAVProxy's console through a pipe, for tests: its --cmd runs before the vehicle is known, so
tests type into it as a user would. MAVProxy is installed by `make setup` next to this
interpreter (the venv's bin, maybe not on PATH)."""
from __future__ import annotations

import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

MAVPROXY = shutil.which("mavproxy.py", path=os.path.dirname(sys.executable)) or shutil.which("mavproxy.py")


class MavproxyConsole:
    """MAVProxy on ``master`` (e.g. udpout:127.0.0.1:18570) as system ``source_system``, talking
    to ``target_system``, started in ``cwd`` (it writes mav.tlog and mav.parm there). A context
    manager: leaving it stops MAVProxy."""

    def __init__(self, master: str, target_system: int, cwd: Path, source_system: int = 254):
        assert MAVPROXY is not None, "MAVProxy is installed by make setup"
        self.proc = subprocess.Popen([MAVPROXY, f"--master={master}", "--nowait", f"--target-system={target_system}",
                                      f"--source-system={source_system}"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=cwd)
        self._lines: queue.SimpleQueue[str] = queue.SimpleQueue()
        self.seen: list[str] = []  # every line read so far
        stdout = self.proc.stdout
        assert stdout is not None
        threading.Thread(target=lambda: [self._lines.put(line) for line in stdout], daemon=True).start()

    def wait_for(self, text: str, timeout: float = 60.0) -> str:
        """The first line from now on that holds ``text`` (wall seconds); AssertionError with the
        last 40 lines if none comes."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            try:
                self.seen.append(self._lines.get(timeout=0.5))
            except queue.Empty:
                continue
            if text in self.seen[-1]:
                return self.seen[-1]
        raise AssertionError(f"MAVProxy never printed {text!r}:\n{self.tail()}")

    def say(self, cmd: str) -> None:
        """Type a console command."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()

    def tail(self, n: int = 40) -> str:
        return "".join(self.seen[-n:])

    def __enter__(self) -> MavproxyConsole:
        return self

    def __exit__(self, *_) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
