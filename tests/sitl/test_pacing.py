"""The simulator link's pacing policy (sitl/pacing.py) on a fake wall clock: lockstep from the
first step, the start-up grace and free-run, gone, speed factor. Each test breaks if its rule does."""
import math

import pytest

from sitl.pacing import Action, Pacer

PERIOD_US = 4000
WAIT, LOCKSTEP, FREE, GONE = Action.WAIT, Action.LOCKSTEP, Action.FREE, Action.GONE


def pacer(speed_factor=0.0, reply_timeout=1.0, now=100.0, time_usec=0) -> Pacer:
    p = Pacer(speed_factor, reply_timeout, PERIOD_US)
    p.begin(now, time_usec)
    return p


def free_run(p: Pacer, now: float) -> float:
    """Wait out the step in flight without a reply (the socket read once at least); the wall
    time at which it advanced."""
    action, wait = p.next(now)
    while action is WAIT:
        now += wait
        action, wait = p.next(now)
    assert action is FREE
    return now


def test_the_first_step_waits_for_its_reply_however_late_within_the_grace():
    """A first reply later than one step (4 ms) still starts lockstep at the first step: the
    flight does not depend on how fast the autopilot answers."""
    p = pacer(reply_timeout=1.0)
    p.sent(0, 100.0)
    assert p.next(100.0) == (WAIT, pytest.approx(1.0))
    assert p.next(100.5) == (WAIT, pytest.approx(0.5))  # long past the step's 4 ms: still waiting
    p.reply(0, 100.9)
    assert p.next(100.9) == (LOCKSTEP, 0.0) and p.lockstep and not p.free_run


def test_no_first_reply_within_the_grace_free_runs_at_real_time_from_then_on():
    p = pacer(reply_timeout=0.5)
    p.sent(0, 100.0)
    now = free_run(p, 100.0)
    assert now == pytest.approx(100.5) and p.free_run and not p.lockstep
    ends = []
    for k in range(1, 6):  # speed factor 0: the free-run is paced at 1 x, from the grace's end
        p.sent(k * PERIOD_US, now)
        now = free_run(p, now)
        ends.append(now)
    assert ends == pytest.approx([100.5 + 0.004 * k for k in range(1, 6)])


def test_free_run_is_paced_at_the_speed_factor():
    p = pacer(speed_factor=4.0, reply_timeout=0.5, now=10.0, time_usec=80_000)  # a reconnection at 0.08 s
    p.sent(80_000, 10.0)
    assert free_run(p, 10.0) == pytest.approx(10.5)
    p.sent(84_000, 10.5)
    assert p.next(10.5) == (WAIT, pytest.approx(0.001))  # 4 ms of sim time in 1 ms of wall time
    assert p.next(10.501) == (FREE, 0.0)


def test_free_run_behind_its_pace_still_reads_the_socket_once():
    p = pacer(reply_timeout=0.5)
    p.sent(0, 100.0)
    free_run(p, 100.0)
    p.sent(4000, 105.0)  # 5 s behind
    assert p.next(105.0) == (WAIT, 0.0)
    assert p.next(105.0) == (FREE, 0.0)


def test_a_reply_for_the_step_releases_it_at_once():
    p = pacer()
    p.sent(0, 100.0)
    p.reply(0, 100.0001)
    assert p.next(100.0001) == (LOCKSTEP, 0.0)
    assert p.lockstep


def test_lockstep_waits_for_a_reply_with_the_steps_time():
    p = pacer()
    p.sent(0, 100.0)
    p.reply(0, 100.0)
    p.sent(4000, 100.0)
    assert p.next(100.5)[0] is WAIT  # long past the free-run slot: no free-run any more
    p.reply(0, 100.6)  # a stale reply does not release it
    assert p.next(100.6)[0] is WAIT
    p.reply(8000, 100.7)  # newer than the step: releases it
    assert p.next(100.7) == (LOCKSTEP, 0.0)


def test_no_reply_for_reply_timeout_is_gone():
    p = pacer(reply_timeout=0.3)
    p.sent(0, 100.0)
    p.reply(0, 100.0)
    p.sent(4000, 100.0)
    assert p.next(100.0) == (WAIT, pytest.approx(0.3))
    assert p.next(100.2999) == (WAIT, pytest.approx(0.0001))
    assert p.next(100.3) == (GONE, 0.0)


def test_replies_to_earlier_steps_reset_the_gone_timer_but_a_repeat_does_not():
    p = pacer(reply_timeout=0.3)
    p.sent(0, 100.0)
    p.reply(0, 100.0)
    p.sent(40_000, 100.0)  # an autopilot catching up on a backlog
    p.reply(4000, 100.2)
    assert p.next(100.45)[0] is WAIT  # 0.25 s after the last newer reply
    p.reply(4000, 100.45)  # the same again: not newer
    assert p.next(100.5) == (GONE, 0.0)


def test_a_first_reply_to_an_earlier_step_makes_the_step_wait_for_its_own():
    p = pacer(reply_timeout=0.3)
    p.sent(0, 100.0)
    free_run(p, 100.0)  # no reply within the grace: free-run from 100.3
    p.sent(4000, 100.3)
    free_run(p, 100.3)
    p.sent(8000, 100.304)  # free-running step 2, its slot ends at 100.308
    p.reply(0, 100.305)  # the autopilot answers step 0: lockstep from now on
    assert p.lockstep
    assert p.next(100.305)[0] is WAIT
    assert p.next(100.308) == (WAIT, pytest.approx(0.3))  # the slot ended: wait for the reply, not free-run
    assert p.next(100.6)[0] is WAIT
    p.reply(8000, 100.61)
    assert p.next(100.61) == (LOCKSTEP, 0.0)
    p.sent(12_000, 100.61)  # lockstep from the first step on
    assert p.next(100.61) == (WAIT, pytest.approx(0.3))
    assert p.next(100.92) == (GONE, 0.0)


def test_a_reply_to_an_earlier_step_during_the_grace_means_lockstep():
    """After a reconnection the autopilot may answer an older step first: it is there, so its
    silence on the step in flight counts as gone, not as free-run."""
    p = pacer(reply_timeout=0.3, time_usec=40_000)
    p.sent(40_000, 100.0)
    p.reply(36_000, 100.1)
    assert p.next(100.35)[0] is WAIT  # the gone timer restarted at 100.1 + 0.3
    assert p.next(100.4) == (GONE, 0.0)


def test_lockstep_sleeps_to_the_speed_factor_never_in_free_run_or_at_0():
    p = pacer(speed_factor=2.0, now=50.0, time_usec=1_000_000)
    assert p.sleep_s(1_004_000, 50.0) == 0.0  # free-run: its slots pace it
    p.reply(1_000_000, 50.0)
    assert p.sleep_s(1_400_000, 50.1) == pytest.approx(0.1)  # 0.4 s of sim time in 0.2 s of wall
    assert p.sleep_s(1_400_000, 50.3) == 0.0  # behind: never faster than the replies
    fast = pacer(speed_factor=0.0)
    fast.reply(0, 100.0)
    assert fast.sleep_s(4_000_000, 100.0) == 0.0


def test_a_new_connection_starts_the_lockstep_afresh():
    p = pacer(reply_timeout=0.5)
    p.sent(0, 100.0)
    free_run(p, 100.0)
    p.reply(0, 100.6)
    p.begin(200.0, 4000)
    assert not p.lockstep and not p.free_run and p.reply_usec == -1
    p.sent(4000, 200.0)
    assert p.next(200.1)[0] is WAIT  # its first step waits for its reply again
    p.reply(4000, 200.2)
    assert p.next(200.2) == (LOCKSTEP, 0.0)


@pytest.mark.parametrize("speed_factor, reply_timeout, what", [
    (-1.0, 1.0, "speed factor"), (math.nan, 1.0, "speed factor"), (math.inf, 1.0, "speed factor"),
    (0.0, 0.0, "reply timeout"), (0.0, -1.0, "reply timeout"), (0.0, math.nan, "reply timeout"),
    (0.0, math.inf, "reply timeout")])
def test_bad_settings_are_refused(speed_factor, reply_timeout, what):
    with pytest.raises(ValueError, match=what):
        Pacer(speed_factor, reply_timeout, PERIOD_US)
