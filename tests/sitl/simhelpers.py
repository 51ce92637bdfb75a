"""Helpers: a HilServer in a background thread (loopback, stopped and joined at the end)."""
import contextlib
import tempfile
import threading
from pathlib import Path

from coax_model.airframe import load_airframe
from sitl.core import SimulatorCore
from sitl.hil_server import HilServer
from sitl.truth_log import TRUTH_FILE, LoggedTruth, TruthLog, read_truth

AF = load_airframe()
INSTANCE = 7  # TCP 4567; the CLI tests use instances 8 and 9


@contextlib.contextmanager
def served(seed: int = 1, airframe=AF, log: bool = False, **kw):
    """``log``: record a truth log (in a scratch folder; ``truth_rows`` reads it)."""
    kw.setdefault("instance", INSTANCE)
    with tempfile.TemporaryDirectory() as scratch:
        truth_log = TruthLog(Path(scratch) / TRUTH_FILE) if log else None
        srv = HilServer(SimulatorCore(airframe, seed=seed), truth_log=truth_log, **kw)
        th = threading.Thread(target=srv.serve, name="hil-server", daemon=True)
        th.start()
        try:
            yield srv
        finally:
            srv.stop()
            th.join(5.0)
            if truth_log is not None:
                truth_log.close()
            assert not th.is_alive(), "the server did not stop"


def truth_rows(srv: HilServer) -> LoggedTruth:
    """What the server's truth log holds so far."""
    assert srv.truth_log is not None
    srv.truth_log.flush()
    return read_truth(srv.truth_log.path)

