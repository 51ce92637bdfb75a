"""The commander's and the navigator's parameters: declared beside their modules, one default
per knob, and a change in the parameter store reaches them through its subscription (wired in
``autopilot.app.compose.build_vehicle``), not by polling."""
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.compose import build_vehicle
from autopilot.commander.commander import Commander
from autopilot.commander.config import CommanderConfig
from autopilot.commander.modes import Mode
from autopilot.mavlink.params import ParamStore
from autopilot.navigator.config import NavigatorConfig
from autopilot.parameters import declared
from coax_model.airframe import load_airframe
from sitl.core import SimulatorCore

M = mavlink
AF = load_airframe()
OK = (M.MAV_RESULT_ACCEPTED, "")
INERT = ("COM_OBL_RC_ACT", "COM_RC_IN_MODE")


class Flight:
    """build_vehicle on a SimulatorCore, on the true state."""

    def __init__(self):
        self.core = SimulatorCore(AF, sensors=False)
        self.params = ParamStore()
        self.commander: Commander
        self.commander, _ = build_vehicle(AF, self.params, estimator="truth", home=self.core.home)

    def run(self, seconds: float, until) -> bool:
        core, c = self.core, self.commander
        for _ in range(round(seconds / core.period)):
            core.sensor_step(want_truth=False)
            c.stack.set_truth(core.plant.q.copy(), core.plant.qd.copy())
            core.apply(c.step(core.t), c.armed)
            core.advance()
            if until():
                return True
        return False


def test_declarations_are_px4s_with_one_default_per_knob():
    cmd, nav = CommanderConfig(), NavigatorConfig()
    defs = {d.name: d for d in declared(CommanderConfig) + declared(NavigatorConfig)}
    assert defs["COM_DISARM_PRFLT"].default == cmd.disarm_preflight_s == 10.0  # PX4's 10 s
    assert defs["COM_DISARM_LAND"].default == cmd.disarm_after_land_s == 2.0
    assert defs["MIS_TAKEOFF_ALT"].default == nav.takeoff_alt_m
    assert sorted(n for n, d in defs.items() if d.inert) == sorted(INERT)
    assert all(defs[n].description.startswith("INERT: ") for n in INERT)
    store = ParamStore()
    assert all(store[n] == d.default for n, d in defs.items())  # the store holds these declarations


@pytest.mark.parametrize("delay", [1.0, 4.0])
def test_com_disarm_land_set_in_the_store_changes_the_auto_disarm(delay):
    f = Flight()
    c = f.commander
    f.run(0.1, lambda: False)
    assert c.arm(f.core.t) == OK
    assert f.params.set("COM_DISARM_LAND", delay) is None  # while armed
    t_land = f.core.t
    assert c.land(t_land) == OK
    assert f.run(6.0, lambda: not c.armed)
    assert f.core.t - t_land == pytest.approx(delay, abs=0.01)


def test_com_disarm_prflt_set_in_the_store_reaches_the_arming_state_machine():
    f = Flight()
    c = f.commander
    assert f.params.set("COM_DISARM_PRFLT", 2.0) is None
    assert c.stack.arming.config.disarm_preflight_s == 2.0
    f.run(0.1, lambda: False)
    t_arm = f.core.t
    assert c.arm(t_arm) == OK
    assert f.run(5.0, lambda: not c.armed)
    assert f.core.t - t_arm == pytest.approx(2.0, abs=0.01)


def test_mis_takeoff_alt_set_in_the_store_reaches_the_navigator():
    f = Flight()
    c = f.commander
    assert f.params.set("MIS_TAKEOFF_ALT", 1.2) is None
    f.run(0.1, lambda: False)
    assert c.arm(f.core.t) == OK and c.takeoff(f.core.t) == OK
    assert f.run(20.0, lambda: c.mode is Mode.HOLD)
    assert f.core.plant.q[2] - AF.rest_height == pytest.approx(1.2, abs=0.1)


def test_an_unrelated_parameter_keeps_the_configs():
    f = Flight()
    cmd, nav = f.commander.config, f.commander.navigator.config
    assert f.params.set("BAT_CAPACITY", 4000.0) is None
    assert f.commander.config is cmd and f.commander.navigator.config is nav
