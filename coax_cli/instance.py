"""The vehicle instance number the console scripts take (``--instance I``): its valid range, and
an exclusive claim, so that two processes of one kind never run the same instance.

Instance i is PX4 SITL's: the simulator listens on TCP 4560+i, the autopilot binds UDP 18570+i
(GCS link) and 14580+i (API link) and sends to 14540+i, and its MAVLink system id is 1+i.

A claim is a pid file ``<program>-<i>.pid`` in ``runtime_dir()`` locked with ``flock``: the
kernel drops the lock when the process ends, however it ends (SIGKILL included), so a stale
file never blocks a new run; only a live holder does, and the file names its pid.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

from coax_cli.command import InputError

# The system id 1 + i within PX4's MAV_SYS_ID range 1..250 (251..255 are the ground stations':
# QGroundControl and MAVProxy send as 255); every port above then fits in 16 bits as well.
INSTANCE_MAX = 249
RUNTIME_ENV = "XDG_RUNTIME_DIR"


def check_instance(n: int) -> int:
    """n if it is a valid instance number, else InputError (one line)."""
    if not 0 <= n <= INSTANCE_MAX:
        raise InputError(f"--instance {n}: must be 0..{INSTANCE_MAX} (the vehicle's MAVLink system id is "
                         f"1 + instance, 1..{INSTANCE_MAX + 1} as PX4's MAV_SYS_ID)")
    return n


def runtime_dir() -> Path:
    """Where the claims live: ``$XDG_RUNTIME_DIR/coax-sitl``, else ``<tmp>/coax-sitl-<uid>``."""
    base = os.environ.get(RUNTIME_ENV)
    return Path(base) / "coax-sitl" if base else Path(tempfile.gettempdir()) / f"coax-sitl-{os.getuid()}"


class InstanceClaim:
    """Instance ``n`` held for ``program`` until ``release`` (or the process's end)."""

    def __init__(self, n: int, program: str, fd: int):
        self.n, self.program, self._fd = n, program, fd

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = -1

    def __enter__(self) -> InstanceClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _lock(n: int, program: str) -> int:
    """The locked pid file's descriptor; InputError naming the holder if another process has it."""
    path = runtime_dir() / f"{program}-{n}.pid"
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError as e:
        raise InputError(f"instance {n}: cannot create the lock file {path}: {e.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
        os.close(fd)
        by = f"pid {holder}" if holder.isdigit() else "another process"
        raise InputError(f"instance {n} is in use by {by} ({program}; lock file {path})") from None
    return fd


def claim_instance(n: int, program: str) -> InstanceClaim:
    """Claim valid instance ``n`` for ``program`` (its console script's name, e.g. "coax-autopilot")
    and write our pid into the claim; InputError "instance 3 is in use by pid N" if a live
    process holds it."""
    fd = _lock(check_instance(n), program)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return InstanceClaim(n, program, fd)


def check_free(n: int, *programs: str) -> None:
    """InputError if any of ``programs`` holds valid instance ``n`` now (for a launcher that starts
    them: it fails in one line before it starts anything)."""
    for program in programs:
        os.close(_lock(check_instance(n), program))
