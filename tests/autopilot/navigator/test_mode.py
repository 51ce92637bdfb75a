"""The navigator's mode protocol: on_activation at a switch (and at arming), on_active every
step, on_inactive when left (and at disarming); a mode that is done hands over and only the
commander switches."""
import numpy as np
import pytest

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import AF, NAV, OK, REST, Loop, airborne


@pytest.fixture
def calls(monkeypatch):
    """Install a recorder on every mode of a loop's navigator: (hook, Mode) per call."""
    log: list[tuple[str, Mode]] = []

    def spy(loop: Loop) -> list[tuple[str, Mode]]:
        for mode, m in loop.navigator.modes.items():
            for hook in ("on_activation", "on_active", "on_inactive"):
                def wrapped(_orig=getattr(m, hook), _hook=hook, _mode=mode):
                    log.append((_hook, _mode))
                    _orig()
                monkeypatch.setattr(m, hook, wrapped)
        return log
    return spy


def test_a_switch_deactivates_the_old_mode_and_activates_the_new(calls):
    loop = airborne(1.5)
    c = loop.commander
    log = calls(loop)
    assert c.set_mode(loop.t, Mode.POSITION) == OK
    assert log == [("on_inactive", Mode.HOLD), ("on_activation", Mode.POSITION)]
    log.clear()
    assert c.set_mode(loop.t, Mode.POSITION) == OK  # the same mode again: nothing
    assert log == []
    loop.run(0.1)
    assert log == [("on_active", Mode.POSITION)] * 25  # once per step (250 Hz)
    log.clear()
    assert c.land(loop.t) == OK and c.land(loop.t) == OK  # a command restarts its mode
    assert log == [("on_inactive", Mode.POSITION), ("on_activation", Mode.LAND),
                   ("on_inactive", Mode.LAND), ("on_activation", Mode.LAND)]
    log.clear()
    assert c.disarm(force=True) == OK
    assert log == [("on_inactive", Mode.LAND)] and loop.navigator.active is None
    loop.run(0.1)
    assert log == [("on_inactive", Mode.LAND)]  # disarmed: no mode runs


def test_arming_activates_the_selected_mode_and_disarmed_switches_only_select(calls):
    loop = Loop()
    c = loop.commander
    log = calls(loop)
    loop.run(0.1)
    assert c.set_mode(loop.t, Mode.POSITION) == OK and c.takeoff(loop.t) == OK
    assert log == [] and c.mode is Mode.TAKEOFF
    assert c.arm(loop.t) == OK
    assert log == [("on_activation", Mode.TAKEOFF)]


def test_a_finished_mode_hands_over_and_the_commander_switches(calls):
    loop = Loop()
    c = loop.commander
    loop.run(0.1)
    assert c.arm(loop.t) == OK and c.takeoff(loop.t) == OK
    log = calls(loop)
    assert loop.run(20.0, lambda lp: c.mode is Mode.HOLD)
    assert log[-2:] == [("on_inactive", Mode.TAKEOFF), ("on_activation", Mode.HOLD)]
    assert loop.kinds("mode") == [Mode.TAKEOFF, Mode.HOLD]


def test_the_navigator_alone_never_leaves_a_mode():
    """Without the commander the Takeoff mode stays active when done: it only hands over."""
    from autopilot.commander.events import Events
    from autopilot.flight.stack import FlightStack
    from autopilot.navigator.navigator import Navigator
    from sitl.core import SimulatorCore

    core = SimulatorCore(AF, sensors=False)
    stack = FlightStack(AF, estimator="truth", home=core.home)
    nav = Navigator(stack, NAV, core.home, Events())
    stack.set_truth(core.plant.q.copy(), core.plant.qd.copy())
    assert stack.arm(0.0)[0]
    nav.home = nav.geodetic(stack.q[:3])
    nav.activate(Mode.TAKEOFF, 0.0)
    while nav.handover is None and core.t < 20.0:
        t = core.t
        core.sensor_step(want_truth=False)
        stack.set_truth(core.plant.q.copy(), core.plant.qd.copy())
        nav.step(t)
        core.apply(stack.step(t), stack.arming.armed)
        core.advance()
    assert nav.handover is Mode.HOLD and nav.active is nav.takeoff
    assert core.plant.q[2] - REST == pytest.approx(NAV.takeoff_alt_m, abs=0.1)
    assert np.linalg.norm(core.plant.q[:2]) < 0.01
