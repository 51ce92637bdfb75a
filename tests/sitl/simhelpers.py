"""Helpers: a HilServer in a background thread (loopback, stopped and joined at the end)."""
import contextlib
import threading

from coax_model.airframe import load_airframe
from sitl.core import SimulatorCore, TruthLog
from sitl.hil_server import HilServer

AF = load_airframe()
INSTANCE = 7  # TCP 4567; the CLI tests use instances 8 and 9


@contextlib.contextmanager
def served(seed: int = 1, airframe=AF, log: bool = False, **kw):
    kw.setdefault("instance", INSTANCE)
    srv = HilServer(SimulatorCore(airframe, seed=seed), truth_log=TruthLog() if log else None, **kw)
    th = threading.Thread(target=srv.serve, name="hil-server", daemon=True)
    th.start()
    try:
        yield srv
    finally:
        srv.stop()
        th.join(5.0)
        assert not th.is_alive(), "the server did not stop"

