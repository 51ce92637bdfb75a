"""The warm-up compiles every kernel a normal flight calls, so none compiles inside the lockstep
(a compile there outlasted the simulator's reply timeout on a fresh machine and ended the demo)."""
import subprocess
import sys

import pytest

# a process of its own with an empty numba cache: what a fresh machine's first flight sees
PROBE = """
from autopilot.app.warmup import warm_up
from autopilot.commander import actuator_check
from coax_model.airframe import load_airframe
warm_up(load_airframe())
print(len(actuator_check._residual_step.signatures))
"""


@pytest.mark.slow  # compiles the kernels from scratch (about 30 s)
def test_the_warm_up_compiles_the_actuator_check(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.split()[-1]) >= 1  # compiled (not left for the first airborne step)
