"""
The nodes' protocols without DDS: the runtimes fed decoded inputs, their events checked.

Stamps are integer nanoseconds; ``now`` is passed in, so every timeout is exact.
"""

from marine_dp.core import safety
from marine_dp.core.reference import extrapolate
from marine_dp.runtime.controller import ControllerRuntime, EXTRAPOLATED_KEY
from marine_dp.runtime.inputs import InputCounter, InputError, parse_stamp_pairs
from marine_dp.runtime.simulator import build_simulator, HELD_KEY, SimulatorRuntime, STARTED
from marine_dp.runtime.trajectory import TrajectoryRuntime
import numpy as np
import pytest

MS = 1_000_000
S = 1_000_000_000
ETA, NU = np.array([1.0, -1.0, 1.0]), np.zeros(3)


def kinds(events):
    return [e[0] for e in events]


def wrenches(events):
    return [e for e in events if e[0] == 'wrench']


def controller(paper, **changes):
    return ControllerRuntime({**paper.controller_params, **changes})


# --- the controller ------------------------------------------------------------------------

def test_lockstep_waits_for_the_reference_of_the_stamp_and_steps_like_the_core(paper):
    rt, core = controller(paper, time_mode='lockstep'), paper.controller()
    for k in range(3):
        stamp = k * MS
        assert rt.on_odom(stamp, ETA, NU, 0) == []  # no reference of this stamp yet
        events = rt.on_reference(stamp, paper.reference(stamp * 1e-9), 0)
        (_, got_stamp, tau), = wrenches(events)
        assert got_stamp == stamp
        np.testing.assert_array_equal(tau, core.step(0.001, ETA, NU,
                                                     paper.reference(stamp * 1e-9)))
    assert rt.steps == 3


def test_lockstep_reference_ahead_is_kept_until_its_odometry(paper):
    rt = controller(paper, time_mode='lockstep')
    for k in range(3):  # the trajectory may publish ahead of the state
        assert rt.on_reference(k * MS, paper.reference(k * 1e-3), 0) == []
    for k in range(3):
        assert [e[1] for e in wrenches(rt.on_odom(k * MS, ETA, NU, 0))] == [k * MS]
    assert rt.pending_refs == {}


def test_lockstep_resend_gets_the_same_wrench_not_a_second_step(paper):
    rt = controller(paper, time_mode='lockstep')
    rt.on_reference(0, paper.reference(0.0), 0)
    (_, _, tau), = wrenches(rt.on_odom(0, ETA, NU, 0))
    tau = tau.copy()
    again = rt.on_odom(0, ETA + 5.0, NU, 0)  # a resend: the same stamp
    assert kinds(again) == ['wrench'] and again[0][1] == 0
    np.testing.assert_array_equal(again[0][2], tau)
    assert rt.steps == 1 and rt.odom.total_dropped() == 0
    assert rt.on_reference(0, paper.reference(0.0), 0) == []  # its reference again: ignored
    assert rt.ref.total_dropped() == 0
    # Before its odometry: the first reference, the batch ahead, then the first again (the
    # trajectory answers a resent clock): held, so ignored, not dropped as going backwards.
    rt = controller(paper, time_mode='lockstep')
    for k in (0, 1, 2, 0):
        assert rt.on_reference(k * MS, paper.reference(k * 1e-3), 0) == []
    assert rt.ref.total_dropped() == 0
    assert [e[1] for e in wrenches(rt.on_odom(0, ETA, NU, 0))] == [0]


def test_realtime_repeat_of_the_last_odometry_answered_gets_the_same_wrench(paper):
    # The realtime simulator sends its first state again for a recorder that has not
    # written it: the answer is the wrench already sent, not a second step.
    rt = controller(paper)  # realtime, odometry trigger
    rt.on_reference(0, paper.reference(0.0), 0)
    (_, _, tau), = wrenches(rt.on_odom(0, ETA, NU, 0))
    tau = tau.copy()
    again = rt.on_odom(0, ETA + 5.0, NU, 200 * MS)
    assert kinds(again) == ['wrench'] and again[0][1] == 0
    np.testing.assert_array_equal(again[0][2], tau)
    assert rt.steps == 1 and rt.odom.total_dropped() == 0
    # A repeat of the odometry still waiting for the first reference is ignored (not a
    # drop), and the references the trajectory sends again (it answers the resent clock)
    # are ignored as long as they are held; the odometry that waited is answered once.
    rt = controller(paper)
    assert rt.on_odom(0, ETA, NU, 0) == [] and rt.on_odom(0, ETA, NU, MS) == []
    assert rt.odom.total_dropped() == 0 and rt.steps == 0
    assert [e[1] for e in wrenches(rt.on_reference(0, paper.reference(0.0), 2 * MS))] == [0]
    rt.on_reference(10 * MS, paper.reference(0.01), 2 * MS)
    assert rt.on_reference(0, paper.reference(0.0), 3 * MS) == []
    assert rt.on_reference(10 * MS, paper.reference(0.01), 3 * MS) == []
    assert rt.ref.total_dropped() == 0 and rt.steps == 1
    assert [e[1] for e in wrenches(rt.on_odom(0, ETA, NU, 4 * MS))] == [0]  # answered again
    assert rt.steps == 1
    # With the timer trigger, no answer is kept: a repeated stamp is dropped as before.
    rt = controller(paper, realtime_trigger='timer')
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, 0)
    rt.on_timer(now=0)
    assert rt.on_odom(0, ETA, NU, MS) == [] and rt.odom.total_dropped() == 1


def test_stamps_going_backwards_are_dropped_and_counted(paper):
    rt = controller(paper, time_mode='lockstep')
    for k in (0, 2):
        rt.on_reference(k * MS, paper.reference(k * 1e-3), 0)
        rt.on_odom(k * MS, ETA, NU, 0)
    assert rt.on_odom(1 * MS, ETA, NU, 0) == []
    assert rt.on_reference(1 * MS, paper.reference(1e-3), 0) == []
    assert rt.odom.dropped == {'stamp_backwards': 1}
    assert rt.ref.dropped == {'stamp_backwards': 1}
    assert rt.steps == 2
    level, message, values = rt.diagnostics()
    assert (level, message) == (safety.WARN, 'dropped bad input messages')
    assert ('odom dropped (stamp_backwards)', '1') in values


def test_lockstep_feedback_waits_for_the_achieved_wrench_of_the_step_before(paper):
    rt = controller(paper, time_mode='lockstep', actuation_feedback=True,
                    **{'safety.anti_windup_threshold': 0.05})
    for k in range(3):
        rt.on_reference(k * MS, paper.reference(k * 1e-3), 0)
    (_, _, tau0), = wrenches(rt.on_odom(0, ETA, NU, 0))  # the first step: nothing before it
    theta = rt.controller.theta_hat.copy()
    assert rt.on_odom(MS, ETA, NU, 0) == []  # waits for the achieved wrench of stamp 0
    events = rt.on_achieved(0, 0.5 * tau0, 0)  # the thrusters gave half: beyond 5 %
    assert [e[1] for e in wrenches(events)] == [MS]
    assert rt.supervisor.counts['actuator_limited'] == 1
    # The stamp-1 step held the estimates, as the offline loop does after that command.
    np.testing.assert_array_equal(rt.controller.theta_hat, theta)
    (_, _, tau1), = wrenches(rt.on_odom(MS, ETA, NU, 0))  # (the resend's answer)
    assert rt.on_achieved(MS, tau1, 0) == []  # all of it: the next step adapts
    assert len(wrenches(rt.on_odom(2 * MS, ETA, NU, 0))) == 1
    assert not np.array_equal(rt.controller.theta_hat, theta)
    theta = rt.controller.theta_hat.copy()
    assert rt.on_achieved(MS, tau1, 0) == []  # the allocator's answer to a resend: used once
    assert rt.on_achieved(5 * MS, tau0, 0) == []  # a stamp never commanded: ignored
    assert rt.supervisor.counts['actuator_limited'] == 1
    np.testing.assert_array_equal(rt.controller.theta_hat, theta)


def test_feedback_off_ignores_achieved_and_realtime_never_waits_for_it(paper):
    off = controller(paper, time_mode='lockstep', actuation_feedback=False)
    off.on_reference(0, paper.reference(0.0), 0)
    off.on_reference(MS, paper.reference(1e-3), 0)
    (_, _, tau0), = wrenches(off.on_odom(0, ETA, NU, 0))
    assert len(wrenches(off.on_odom(MS, ETA, NU, 0))) == 1  # no wait
    assert off.on_achieved(0, 0.0 * tau0, 0) == []
    assert off.supervisor.counts['actuator_limited'] == 0
    rt = controller(paper, time_mode='realtime', actuation_feedback=True)
    rt.on_reference(0, paper.reference(0.0), 0)
    (_, _, tau0), = wrenches(rt.on_odom(0, ETA, NU, 0))
    assert len(wrenches(rt.on_odom(MS, ETA, NU, MS))) == 1  # realtime: no wait
    assert rt.on_achieved(0, np.zeros(3), MS) == []
    assert rt.supervisor.counts['actuator_limited'] == 1  # but the residual is used


def test_lockstep_feedforward_waits_for_its_stamp_and_comes_off_the_command(paper):
    rt = controller(paper, time_mode='lockstep', **{'feedforward.enabled': True})
    plain, ff = controller(paper, time_mode='lockstep'), np.array([1.0, -2.0, 0.5])
    for r in (rt, plain):
        r.on_reference(0, paper.reference(0.0), 0)
        r.on_reference(MS, paper.reference(1e-3), 0)
    (_, _, tau0), = wrenches(plain.on_odom(0, ETA, NU, 0))
    assert rt.on_odom(0, ETA, NU, 0) == []  # the feedforward of stamp 0 is on its way
    (_, stamp, tau), = wrenches(rt.on_feedforward(0, ff, 0))
    assert stamp == 0
    np.testing.assert_array_equal(tau, tau0 - ff)
    assert rt.on_feedforward(0, ff, 0) == []  # a resend of a step answered
    # The feedforward may come first; the odometry then answers at once.
    assert rt.on_feedforward(MS, 2.0 * ff, 0) == []
    (_, _, tau1), = wrenches(rt.on_odom(MS, ETA, NU, 0))
    (_, _, plain1), = wrenches(plain.on_odom(MS, ETA, NU, 0))
    np.testing.assert_array_equal(tau1, plain1 - 2.0 * ff)
    assert rt.pending_ff == {}
    off = controller(paper, time_mode='lockstep')  # off: the topic is ignored
    assert off.on_feedforward(0, ff, 0) == [] and off.ff_input.received == 0


def test_realtime_feedforward_is_the_latest_and_a_stale_one_is_not_used(paper):
    rt = controller(paper, **{'feedforward.enabled': True, 'feedforward.timeout': 0.5})
    plain, ff = controller(paper), np.array([3.0, 0.0, -1.0])
    for r in (rt, plain):
        r.on_reference(0, paper.reference(0.0), 0)
    (_, _, tau), = wrenches(rt.on_odom(0, ETA, NU, 0))  # none yet: the law alone, WARN
    (_, _, tau0), = wrenches(plain.on_odom(0, ETA, NU, 0))
    np.testing.assert_array_equal(tau, tau0)
    assert rt.status[0] == safety.WARN and 'feedforward.timeout' in rt.status[1]
    rt.on_feedforward(50 * MS, ff, 60 * MS)
    for r in (rt, plain):
        r.on_reference(100 * MS, paper.reference(0.1), 100 * MS)
    (_, _, tau), = wrenches(rt.on_odom(100 * MS, ETA, NU, 100 * MS))
    (_, _, tau1), = wrenches(plain.on_odom(100 * MS, ETA, NU, 100 * MS))
    np.testing.assert_array_equal(tau, tau1 - ff)
    assert rt.status == (safety.OK, 'tracking')
    for r in (rt, plain):
        r.on_reference(600 * MS, paper.reference(0.6), 600 * MS)
    (_, _, tau), = wrenches(rt.on_odom(600 * MS, ETA, NU, 600 * MS))  # 0.55 s old
    (_, _, tau2), = wrenches(plain.on_odom(600 * MS, ETA, NU, 600 * MS))
    np.testing.assert_array_equal(tau, tau2)
    assert rt.ff_missing == 2
    values = dict(rt.diagnostics()[2])
    assert values['steps without feedforward'] == '2'
    assert values['estimate/feedforward received'] == '1'


def test_lockstep_without_require_reference_holds_the_first_pose(paper):
    rt = controller(paper, time_mode='lockstep', require_reference=False)
    (_, _, tau0), = wrenches(rt.on_odom(0, ETA, NU, 0))
    np.testing.assert_array_equal(rt.hold_reference()[0], ETA)
    assert rt.steps == 1 and np.all(np.isfinite(tau0))


def test_realtime_waits_for_the_first_reference_then_answers_the_odometry_that_waited(paper):
    rt = controller(paper)
    assert rt.on_odom(0, ETA, NU, now=0) == []
    assert rt.pending_odom == 0
    events = rt.on_reference(0, paper.reference(0.0), now=2 * MS)
    assert [e[1] for e in wrenches(events)] == [0] and rt.pending_odom is None
    assert rt.status == (safety.OK, 'tracking')


def test_realtime_with_no_reference_holds_the_first_pose_after_the_timeout(paper):
    rt = controller(paper, input_timeout=0.5)
    assert rt.on_odom(0, ETA, NU, now=0) == []
    assert rt.on_odom(400 * MS, ETA, NU, now=400 * MS) == []  # still within the timeout
    events = rt.on_odom(600 * MS, ETA + 0.1, NU, now=600 * MS)
    assert [e[1] for e in wrenches(events)] == [600 * MS]
    assert rt.status[0] == safety.WARN and 'holding the first pose' in rt.status[1]
    np.testing.assert_array_equal(rt.hold_reference()[0], ETA)


def test_realtime_watchdog_zero_wrench_while_odometry_is_lost_then_recovers(paper):
    rt = controller(paper, input_timeout=0.5)
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, 0)
    assert rt.on_timer(now=400 * MS) == []  # within the timeout: only watching
    events = rt.on_timer(now=501 * MS)
    (_, stamp, tau), = wrenches(events)
    assert stamp == 501 * MS and not tau.any()
    assert rt.status[0] == safety.ERROR and 'odometry' in rt.status[1]
    rt.on_reference(600 * MS, paper.reference(0.6), 600 * MS)
    events = rt.on_odom(600 * MS, ETA, NU, 600 * MS)
    assert len(wrenches(events)) == 1 and rt.status == (safety.OK, 'tracking')
    assert rt.last_step_ns == 600 * MS  # the dt after a loss restarts at one period


def test_realtime_wrench_stamps_never_go_backwards(paper):
    # The watchdog's zero wrench is stamped with the node clock; an odometry stamped before
    # it that arrives after it (late, or the one that waited for the first reference) must
    # not make the next wrench older: the simulator would drop it as out of order.
    rt = controller(paper, input_timeout=0.5)
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, 0)
    sent = [e[1] for e in wrenches(rt.on_timer(now=501 * MS))]  # lost: zero at 501 ms
    rt.on_reference(450 * MS, paper.reference(0.45), 502 * MS)
    sent += [e[1] for e in wrenches(rt.on_odom(450 * MS, ETA, NU, 502 * MS))]  # late
    sent += [e[1] for e in wrenches(rt.on_odom(520 * MS, ETA, NU, 522 * MS))]
    assert sent == [501 * MS, 501 * MS, 520 * MS]


def test_realtime_counts_and_names_the_steps_run_on_an_extrapolated_reference(paper):
    rt = controller(paper, control_period=0.01)
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, 0)
    rt.on_reference(10 * MS, paper.reference(0.01), 10 * MS)
    rt.on_odom(10 * MS, ETA, NU, 10 * MS)  # its own reference: exact
    (_, _, tau), = wrenches(rt.on_odom(20 * MS, ETA, NU, 20 * MS))  # reference 20 ms late
    assert rt.extrapolated == 1 and rt.extrapolated_from == [(20 * MS, 10 * MS)]
    values = dict(rt.diagnostics()[2])
    assert values['references extrapolated'] == '1'
    assert parse_stamp_pairs(values[EXTRAPOLATED_KEY]) == [(20 * MS, 10 * MS)]
    # The law ran on the reference of 10 ms carried to 20 ms by its own derivatives.
    core = paper.supervisor()
    core.step(0.01, ETA, NU, paper.reference(0.0))
    core.step(0.01, ETA, NU, paper.reference(0.01))
    expected = core.step(0.01, ETA, NU, extrapolate(paper.reference(0.01), 0.01))
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12)


def test_realtime_reference_lost_is_named(paper):
    rt = controller(paper, input_timeout=0.5)
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, 0)
    rt.on_odom(600 * MS, ETA, NU, 600 * MS)
    assert rt.status[0] == safety.ERROR and rt.status[1].startswith('no reference within')


def test_realtime_clock_mismatch_hints_at_use_sim_time(paper):
    rt = controller(paper)
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, now=1_700_000_000 * S)  # stamps of sim time, a wall-clock node
    assert 'use_sim_time:=true' in rt.status[1]


def test_timer_trigger_steps_on_the_timer_with_the_timer_stamp(paper):
    rt = controller(paper, realtime_trigger='timer')
    rt.on_reference(0, paper.reference(0.0), 0)
    assert rt.on_odom(0, ETA, NU, 0) == []  # odometry only updates the state
    assert [e[1] for e in wrenches(rt.on_timer(now=MS))] == [MS]


def test_tuning_every_decimation_steps_and_diagnostics_at_their_period(paper):
    rt = controller(paper, time_mode='lockstep', tuning_decimation=3, diagnostics_period=0.002)
    seen = []
    for k in range(6):
        rt.on_reference(k * MS, paper.reference(k * 1e-3), 0)
        seen.append(kinds(rt.on_odom(k * MS, ETA, NU, 0)))
    assert [k for k, e in enumerate(seen) if 'tuning' in e] == [0, 3]
    assert [k for k, e in enumerate(seen) if 'diagnostics' in e] == [0, 2, 4]


def test_diagnostics_report_the_worst_status_since_the_last_report(paper):
    rt = controller(paper, time_mode='lockstep')
    rt.on_reference(0, paper.reference(0.0), 0)
    bad = np.array([1.0, np.nan, 0.0])
    events = rt.on_odom(0, ETA, bad, 0)  # the supervisor refuses it: ERROR for this sample
    assert ('log', safety.ERROR) == events[1][:2]
    rt.on_reference(MS, paper.reference(1e-3), 0)
    rt.on_odom(MS, ETA, NU, 0)  # fine again
    level, message, _ = rt.diagnostics()
    assert level == safety.ERROR and message.endswith('(since the last report)')
    assert rt.diagnostics()[0] == safety.OK


# --- the simulator -------------------------------------------------------------------------

def sim_runtime(paper, **changes):
    return SimulatorRuntime({**paper.sim_params, **changes})


def test_lockstep_start_gate_holds_until_connected_for_the_settle_time(paper):
    rt = sim_runtime(paper, time_mode='lockstep')
    settle = int(rt.START_SETTLE * S)
    assert rt.tick(0, connected=False) == []
    assert rt.tick(10 * MS, connected=True) == []
    assert rt.tick(10 * MS + settle - 1, connected=True) == []
    assert rt.tick(20 * MS, connected=False) == []  # a lost match restarts the settle time
    assert rt.tick(30 * MS + settle, connected=True) == []
    events = rt.tick(30 * MS + 2 * settle, connected=True)
    assert kinds(events) == ['log', 'clock', 'disturbance', 'odom', 'diagnostics']
    assert events[0][2].startswith(STARTED)  # the start is logged
    assert all(e[1] == 0 for e in events)


def test_lockstep_advances_only_on_the_wrench_of_the_current_stamp(paper):
    rt = sim_runtime(paper, time_mode='lockstep')
    assert rt.on_wrench(0, np.ones(3), 0) == []  # before the start: ignored
    rt.tick(0, True), rt.tick(S, True)
    assert rt.started and rt.k == 0
    assert rt.on_wrench(5 * MS, np.ones(3), S) == []  # not this step's stamp
    events = rt.on_wrench(0, np.ones(3), S)
    assert rt.k == 1 and [e[1] for e in events if e[0] == 'odom'] == [MS]
    assert rt.on_wrench(0, np.ones(3), S) == []  # the answer to a step already taken


def test_lockstep_resend_after_the_timeout_is_the_same_state(paper):
    rt = sim_runtime(paper, time_mode='lockstep', lockstep_resend_timeout=1.0)
    rt.tick(0, True), rt.tick(S, True)
    first = rt.on_wrench(0, np.ones(3), S)
    odom = [e for e in first if e[0] == 'odom'][0]
    eta, nu = odom[2].copy(), odom[3].copy()
    assert rt.tick(S + S, True) == []  # exactly the timeout: not yet
    again = rt.tick(2 * S + 1, True)
    assert again[0][:2] == ('log', safety.WARN)
    (_, stamp, eta2, nu2), = [e for e in again if e[0] == 'odom']
    assert stamp == MS and rt.k == 1
    np.testing.assert_array_equal(eta2, eta)
    np.testing.assert_array_equal(nu2, nu)


def test_lockstep_ends_at_the_duration(paper):
    rt = sim_runtime(paper, time_mode='lockstep', duration=0.003)
    rt.tick(0, True), rt.tick(S, True)
    for k in range(2):
        assert 'odom' in kinds(rt.on_wrench(k * MS, np.zeros(3), S))
    assert kinds(rt.on_wrench(2 * MS, np.zeros(3), S)) == ['done']
    assert rt.done and rt.tick(10 * S, True) == [] and rt.on_wrench(3 * MS, NU, S) == []


def run_steps(rt, n, wall):
    """Answer the current lockstep state ``n`` times; return the events of the last answer."""
    events = []
    for _ in range(n):
        events = rt.on_wrench(rt.stamp_ns(), np.zeros(3), wall)
    return events


def test_lockstep_waits_for_a_recorder_beyond_the_window_and_at_the_end(paper):
    rt = sim_runtime(paper, time_mode='lockstep', recorder_window=3, duration=0.010)
    assert rt.on_recorder_progress('/recorder', -1, 0) == []  # its report at start
    rt.tick(0, True), rt.tick(S, True)
    # State 1 waits until the recorder has the whole first step (its progress is 0 then).
    assert run_steps(rt, 1, S) == [] and rt.k == 1 and rt.recorder_holds == 1
    released = rt.on_recorder_progress('/recorder', 0, S)
    assert [e[1] for e in released if e[0] == 'odom'] == [MS]
    assert 'odom' in kinds(run_steps(rt, 2, S))  # states 2, 3: 3 steps after /clock(0)
    assert run_steps(rt, 1, S) == [] and rt.k == 4  # state 4 is held: nothing is published
    assert rt.on_wrench(3 * MS, np.zeros(3), S) == []  # the answer to step 3 again: ignored
    assert rt.tick(S + 3 * S, True) == []  # no resend while held (the answer was taken)
    released = rt.on_recorder_progress('/recorder', MS, 2 * S)  # /clock(1 ms) written
    assert [e[1] for e in released if e[0] == 'odom'] == [4 * MS]
    assert run_steps(rt, 1, 2 * S) == [] and rt.k == 5  # 5 - 3 steps is after /clock(1 ms)
    assert rt.on_recorder_progress('/recorder', MS, 2 * S) == []  # no progress: still held
    released = rt.on_recorder_progress('/recorder', 2 * MS, 2 * S)
    assert [e[1] for e in released if e[0] == 'odom'] == [5 * MS] and rt.recorder_holds == 3
    rt.on_recorder_progress('/recorder', 6 * MS, 2 * S)
    assert 'odom' in kinds(run_steps(rt, 4, 2 * S)) and rt.k == 9  # states up to 9 ms
    # The last answer: the run is over only when the recorder has written /clock(9 ms).
    assert run_steps(rt, 1, 2 * S) == [] and not rt.done
    assert rt.on_recorder_progress('/recorder', 8 * MS, 3 * S) == [] and not rt.done
    assert kinds(rt.on_recorder_progress('/recorder', 9 * MS, 3 * S)) == ['done']
    assert rt.done and rt.recorder_holds == 4


def test_lockstep_sends_the_first_step_again_until_every_recorder_has_it(paper):
    # A publisher that matched the recorder only after its first message (the recorder sees
    # its own side of a match alone) answers the first step again, which the bag then has.
    rt = sim_runtime(paper, time_mode='lockstep', recorder_window=200, recorder_timeout=5.0)
    rt.on_recorder_progress('/recorder', -1, 0)
    first = {e[0]: e for e in rt.tick(0, True) + rt.tick(S, True)}
    assert run_steps(rt, 1, S) == [] and rt.k == 1  # answered; state 1 is held
    assert not np.array_equal(rt.sim.eta, first['odom'][2])  # the plant has moved on
    assert rt.tick(2 * S, True) == []  # held for exactly lockstep_resend_timeout (1 s)
    again = rt.tick(2 * S + 1, True)
    assert again[0] == ('log', safety.WARN, 'recorder /recorder has not written the first step '
                                            'within lockstep_resend_timeout: sending it again')
    resent = {e[0]: e for e in again[1:]}
    assert sorted(resent) == ['clock', 'odom'] and resent['clock'] == ('clock', 0)
    assert resent['odom'][1] == 0  # the first state as it went out, not the plant's now
    np.testing.assert_array_equal(resent['odom'][2], first['odom'][2])
    np.testing.assert_array_equal(resent['odom'][3], first['odom'][3])
    assert rt.on_wrench(0, np.zeros(3), 2 * S) == []  # its answer again: ignored
    assert rt.tick(3 * S + 1, True) == []  # a second after the last resend, not before
    assert [e[1] for e in rt.tick(3 * S + 2, True) if e[0] == 'odom'] == [0]
    released = rt.on_recorder_progress('/recorder', 0, 3 * S + 3)  # the bag has it now
    assert [e[1] for e in released if e[0] == 'odom'] == [MS] and rt.k == 1
    # A recorder that never has it is left behind after recorder_timeout, as for any step.
    rt = sim_runtime(paper, time_mode='lockstep', recorder_window=200, recorder_timeout=5.0)
    rt.on_recorder_progress('/recorder', -1, 0)
    rt.tick(0, True), rt.tick(S, True)
    run_steps(rt, 1, S)
    events = rt.tick(6 * S + 1, True)
    assert events[0][:2] == ('log', safety.ERROR) and '/recorder' in events[0][2]
    assert [e[1] for e in events if e[0] == 'odom'] == [MS]
    assert rt.recorders_left == ['/recorder']


def test_lockstep_goes_on_without_a_stalled_recorder_after_the_timeout(paper):
    rt = sim_runtime(paper, time_mode='lockstep', recorder_window=2, recorder_timeout=2.0)
    rt.on_recorder_progress('/fast', -1, 0)
    rt.on_recorder_progress('/stalled', -1, 0)
    rt.tick(0, True), rt.tick(S, True)
    assert run_steps(rt, 1, S) == [] and rt.k == 1  # neither has the first step yet
    rt.on_recorder_progress('/fast', 0, S)
    assert 'odom' in kinds(rt.on_recorder_progress('/stalled', 0, S))
    assert run_steps(rt, 2, S) == [] and rt.k == 3  # state 3 is held
    rt.on_recorder_progress('/fast', 2 * MS, S)  # only one of the two has progressed
    assert rt.tick(3 * S, True) == []  # held for exactly the timeout: waits
    events = rt.tick(3 * S + 1, True)
    assert events[0][:2] == ('log', safety.ERROR) and '/stalled' in events[0][2]
    assert [e[1] for e in events if e[0] == 'odom'] == [3 * MS]  # released
    assert rt.recorders_left == ['/stalled'] and list(rt.recorders) == ['/fast']
    level, message, _ = rt.diagnostics(3 * S)
    assert level == safety.WARN and '/stalled' in message
    # The fast one still counts; a recorder heard of again is waited for again.
    rt.on_recorder_progress('/stalled', 3 * MS, 3 * S)
    assert rt.recorders_left == [] and set(rt.recorders) == {'/fast', '/stalled'}
    assert run_steps(rt, 3, 3 * S) == [] and rt.k == 5  # 5 - 2 steps > the fast one's 2 ms


def test_no_recorder_waits_with_a_zero_window_or_without_publish_clock(paper):
    rt = sim_runtime(paper, time_mode='lockstep', recorder_window=0, duration=0.005)
    rt.on_recorder_progress('/recorder', -1, 0)
    rt.tick(0, True), rt.tick(S, True)
    assert kinds(run_steps(rt, 5, S)) == ['done'] and rt.recorder_holds == 0
    rt = sim_runtime(paper, recorder_window=0)  # realtime: nor at the first state
    rt.on_recorder_progress('/recorder', -1, 0)
    rt.tick(0, True), rt.tick(S, True)
    rt.on_wrench(0, np.zeros(3), S)
    assert 'odom' in kinds(rt.tick(S + MS, True)) and rt.k == 1
    rt = sim_runtime(paper, publish_clock=False)  # realtime on the node clock: no report taken
    assert rt.on_recorder_progress('/recorder', -1, 0) == [] and rt.recorders == {}


def _realtime_answered(paper, **changes):
    """Return a realtime runtime whose first state (sent at 1 s) has its answer, and that state."""
    rt = sim_runtime(paper, **changes)
    rt.on_recorder_progress('/recorder', -1, 0)
    rt.tick(0, True)
    first = {e[0]: e for e in rt.tick(S, True)}
    assert rt.on_wrench(0, np.ones(3), S + MS) == []
    return rt, first


def test_realtime_first_state_waits_until_every_recorder_has_written_it(paper):
    # Realtime cannot hold a later step, so the first is held, as in lockstep, until the
    # recorder has the whole first step: a publisher that matched the recorder after its
    # first message is heard when the first state goes out again.
    rt, first = _realtime_answered(paper, recorder_timeout=5.0)
    assert rt.tick(2 * S, True) == [] and rt.k == 0  # held for exactly the resend timeout
    again = rt.tick(2 * S + 1, True)
    assert again[0] == ('log', safety.WARN, 'recorder /recorder has not written the first '
                                            'state within lockstep_resend_timeout: sending it '
                                            'again')
    resent = {e[0]: e for e in again[1:]}
    assert sorted(resent) == ['clock', 'odom'] and resent['clock'] == ('clock', 0)
    assert resent['odom'][1] == 0 and rt.k == 0
    np.testing.assert_array_equal(resent['odom'][2], first['odom'][2])
    np.testing.assert_array_equal(resent['odom'][3], first['odom'][3])
    assert rt.on_wrench(0, np.ones(3), 2 * S + 2) == []  # its answer again: taken, equal
    assert rt.wrench.total_dropped() == 0
    assert rt.tick(3 * S + 1, True) == []  # a second after the last resend, not before
    assert [e[1] for e in rt.tick(3 * S + 2, True) if e[0] == 'odom'] == [0]
    assert rt.on_recorder_progress('/recorder', 0, 3 * S + 3) == []  # the bag has it now
    events = rt.tick(3 * S + 4, True)
    assert [e[1] for e in events if e[0] == 'odom'] == [MS] and rt.k == 1
    assert rt.late_wrenches == 0 and rt.recorders_left == []
    # Later steps never wait for a recorder in realtime.
    assert rt.on_recorder_progress('/recorder', 0, 3 * S + 5) == []
    assert 'odom' in kinds(rt.tick(3 * S + 4 + 10 * MS, True)) and rt.k == 2
    _, _, values = rt.diagnostics(3 * S + 6)
    assert ('recorders', '/recorder@0') in values
    assert 'recorder waits' not in dict(values)  # a lockstep count


def test_realtime_first_state_goes_on_without_a_recorder_after_the_timeout(paper):
    rt, _ = _realtime_answered(paper, recorder_timeout=2.0)
    rt.tick(2 * S + 1, True)  # a resend
    assert rt.tick(3 * S, True) == [] and rt.k == 0  # 2 s after the start: still waits
    events = rt.tick(3 * S + 1, True)
    assert events[0][:2] == ('log', safety.ERROR) and '/recorder' in events[0][2]
    assert 'recorder_timeout' in events[0][2]
    assert [e[1] for e in events if e[0] == 'odom'] == [MS] and rt.k == 1
    assert rt.recorders_left == ['/recorder']
    level, message, _ = rt.diagnostics(3 * S + 2)
    assert level == safety.WARN and '/recorder' in message
    # A recorder that has the first state when the answer comes does not hold the start.
    rt = sim_runtime(paper)
    rt.on_recorder_progress('/recorder', -1, 0)
    rt.tick(0, True), rt.tick(S, True)
    rt.on_recorder_progress('/recorder', 0, S + MS)
    rt.on_wrench(0, np.ones(3), S + 2 * MS)
    assert [e[1] for e in rt.tick(S + 3 * MS, True) if e[0] == 'odom'] == [MS]


def test_realtime_first_state_without_an_answer_does_not_wait_for_a_recorder(paper):
    # Without the controller's wrench no recorder can have the first step: after
    # first_answer_timeout the run starts at zero wrench as before, the recorder not waited for.
    rt = sim_runtime(paper, recorder_timeout=30.0)
    rt.on_recorder_progress('/recorder', -1, 0)
    rt.tick(0, True), rt.tick(S, True)
    events = rt.tick(S + int(rt.params['first_answer_timeout'] * S), True)
    assert events[0][:2] == ('log', safety.WARN) and rt.k == 1 and rt.late_wrenches == 1


def test_realtime_first_state_waits_for_its_answer_and_repeats_the_clock(paper):
    rt = sim_runtime(paper)  # realtime, publish_clock
    rt.tick(0, True)
    start = rt.tick(S, True)
    assert kinds(start)[:4] == ['log', 'clock', 'disturbance', 'odom']
    assert rt.tick(S + MS, True) == []  # waiting for the answer to state 0
    assert rt.tick(S + 101 * MS, True) == [('clock', 0)]  # /clock(0) again for late joiners
    rt.on_wrench(0, np.ones(3), S + 102 * MS)
    events = rt.tick(S + 103 * MS, True)
    assert rt.k == 1 and [e[1] for e in events if e[0] == 'odom'] == [MS]
    assert rt.late_wrenches == 0
    # No answer within lockstep_resend_timeout: the whole first state goes out again (a
    # writer that matched its reader late: the wrench's, the reference's, the odometry's).
    rt = sim_runtime(paper)
    rt.tick(0, True)
    first = {e[0]: e for e in rt.tick(S, True)}
    assert [e for e in rt.tick(2 * S, True) if e[0] != 'clock'] == []  # exactly 1 s: not yet
    again = rt.tick(2 * S + 1, True)
    assert again[0] == ('log', safety.WARN, 'no wrench for the first state within '
                                            'lockstep_resend_timeout: sending it again')
    resent = {e[0]: e for e in again[1:]}
    assert sorted(resent) == ['clock', 'odom'] and resent['clock'] == ('clock', 0)
    assert resent['odom'][1] == 0 and rt.k == 0
    np.testing.assert_array_equal(resent['odom'][2], first['odom'][2])
    assert rt.tick(2 * S + 2, True) == []  # the clock repeat counts from the resend
    rt.on_wrench(0, np.ones(3), 2 * S + 3)
    assert [e[1] for e in rt.tick(2 * S + 4, True) if e[0] == 'odom'] == [MS]


def test_realtime_first_answer_timeout_starts_with_zero_wrench(paper):
    rt = sim_runtime(paper, first_answer_timeout=12.0)  # (5 s by default)
    rt.tick(0, True), rt.tick(S, True)
    rt.tick(13 * S - 1, True)
    assert rt.k == 0  # still waiting (a resend) just before
    events = rt.tick(13 * S, True)
    assert events[0] == ('log', safety.WARN, 'no wrench for the first state within 12.0 s: '
                                             'starting with zero wrench')
    assert rt.k == 1 and rt.late_wrenches == 1
    assert rt.held == [(0, None)]  # integrated with no wrench at all (zero)


def _past_an_answered_first_step(paper):
    """Return a realtime simulator at 100 Hz whose state 0 is answered, at step 1, and its wall."""
    rt = sim_runtime(paper, step_period=0.01, integration_step=0.01)
    rt.tick(0, True), rt.tick(S, True)
    rt.on_wrench(0, np.zeros(3), S)
    wall = S + 10 * MS
    rt.tick(wall, True)  # step 0 -> 1, answered
    return rt, wall


def test_realtime_counts_late_wrenches_and_overruns(paper):
    rt, wall = _past_an_answered_first_step(paper)
    for k in range(1, 4):  # steps 1..3 never answered
        wall += 10 * MS if k != 2 else 30 * MS  # one tick comes three periods late
        rt.tick(wall, True)
    assert rt.k == 4 and rt.late_wrenches == 3 and rt.overruns == 1
    values = dict(rt.diagnostics(wall)[2])
    assert values['late wrenches'] == '3' and values['step overruns'] == '1'
    # Which wrench each late step was integrated with: the answer to state 0, held.
    assert parse_stamp_pairs(values[HELD_KEY]) == [(10 * MS, 0), (20 * MS, 0), (30 * MS, 0)]


def test_each_report_names_the_late_steps_since_the_one_before(paper):
    # A realtime run under load can have hundreds of late steps: each report names its own,
    # so that a replay has them all (the first 200 alone were named before).
    rt, wall = _past_an_answered_first_step(paper)
    for _ in range(2):  # steps 1 and 2 late
        wall += 10 * MS
        rt.tick(wall, True)
    first = dict(rt.diagnostics(wall)[2])
    wall += 10 * MS
    rt.tick(wall, True)  # step 3 late
    second = dict(rt.diagnostics(wall)[2])
    third = dict(rt.diagnostics(wall)[2])
    assert parse_stamp_pairs(first[HELD_KEY]) == [(10 * MS, 0), (20 * MS, 0)]
    assert parse_stamp_pairs(second[HELD_KEY]) == [(30 * MS, 0)]
    assert parse_stamp_pairs(third[HELD_KEY]) == []
    assert (first['late wrenches'], second['late wrenches'], third['late wrenches']) == (
        '2', '3', '3')


def test_each_report_names_the_extrapolated_references_since_the_one_before(paper):
    rt = controller(paper, control_period=0.01)
    rt.on_reference(0, paper.reference(0.0), 0)
    rt.on_odom(0, ETA, NU, 0)
    rt.on_odom(10 * MS, ETA, NU, 10 * MS)  # no reference of 10 ms: extrapolated
    first = dict(rt.diagnostics()[2])
    rt.on_odom(20 * MS, ETA, NU, 20 * MS)
    second = dict(rt.diagnostics()[2])
    assert parse_stamp_pairs(first[EXTRAPOLATED_KEY]) == [(10 * MS, 0)]
    assert parse_stamp_pairs(second[EXTRAPOLATED_KEY]) == [(20 * MS, 0)]
    assert second['references extrapolated'] == '2'


def test_the_realtime_analysis_joins_the_reports_and_says_how_far_they_are_whole():
    from marine_dp.cli.realtime_run import _events
    from marine_dp.runtime.inputs import format_stamp_pairs

    def report(t, late, held):
        return (t, {HELD_KEY: format_stamp_pairs(held), 'late wrenches': str(late)})
    whole = [report(1.0, 2, [(10 * MS, 0), (20 * MS, None)]),
             report(2.0, 3, [(150 * MS, 140 * MS)])]
    held, extrapolated, through = _events(whole, 100.0)
    assert held == {1: 0, 2: None, 15: 14} and extrapolated == {} and through == 200
    # A report that named fewer than it counted (over its cap): whole only to the one before.
    cut = whole + [report(3.0, 10, [(210 * MS, 200 * MS)]), report(4.0, 10, [])]
    held, _, through = _events(cut, 100.0)
    assert 21 in held and through == 200


def test_realtime_ends_once_the_last_state_has_its_answer(paper):
    # Told the run is done, the controller exits: it must have answered every state first,
    # or its last wrenches (odometry repaired late over a lossy link) never reach a recorder.
    def run(**changes):
        rt = sim_runtime(paper, step_period=0.01, integration_step=0.01, duration=0.03,
                         **changes)
        rt.tick(0, True), rt.tick(S, True)
        wall = S
        for k in range(3):  # states 0, 1, 2; the answers to 0 and 1 in time
            if k < 2:
                rt.on_wrench(k * 10 * MS, np.zeros(3), wall)
            wall += 10 * MS
            events = rt.tick(wall, True)
        return rt, events, wall
    rt, events, wall = run()
    assert events == [] and rt.k == 3 and not rt.done  # the duration, no answer to state 2
    assert rt.tick(wall + 10 * MS, True) == [] and rt.k == 3  # the plant does not move
    assert rt.on_wrench(20 * MS, np.zeros(3), wall + 15 * MS) == []
    done = rt.tick(wall + 20 * MS, True)
    assert kinds(done) == ['done'] and rt.done and rt.k == 3
    assert ', 0.020 s for the last answer)' in done[0][1]
    # Counted from the tick of state 0 to the duration (20 ms wall), not the wait after it.
    assert rt.real_time_factor(wall + S) == pytest.approx(0.03 / 0.02)
    # No answer within LAST_ANSWER_TIMEOUT: the run ends without it, and says so.
    rt, _, wall = run()
    timeout = int(rt.LAST_ANSWER_TIMEOUT * S)
    assert rt.tick(wall + timeout - 1, True) == []
    done = rt.tick(wall + timeout, True)
    assert kinds(done) == ['done'] and 's for the last answer: none came)' in done[0][1]
    # The watchdog holding zero wrench (the controller gone): no wait at all.
    rt, events, _ = run(wrench_timeout=0.005)
    assert kinds(events)[-1] == 'done' and 'for the last answer' not in events[-1][1]
    # On the node clock (no publish_clock) the stamps are not the states': no wait either.
    rt = sim_runtime(paper, step_period=0.01, integration_step=0.01, duration=0.02,
                     publish_clock=False)
    assert kinds(rt.tick(0, True, 0)) != ['done']
    assert kinds(rt.tick(10 * MS, True, 10 * MS))[-1] == 'done'


def test_realtime_below_the_real_time_factor_threshold_is_a_warning(paper):
    # (no wrench after the first: the actuators' watchdog, whose ERROR would win, is off)
    rt = sim_runtime(paper, step_period=0.01, integration_step=0.01, wrench_timeout=0.0)
    rt.tick(0, True), rt.tick(S, True)
    rt.on_wrench(0, np.zeros(3), S)
    wall = S
    for _ in range(150):  # 1.5 s of simulated time in 3 s of wall time
        wall += 20 * MS
        rt.tick(wall, True)
    level, message, values = rt.diagnostics(wall)
    assert level == safety.WARN and 'real-time factor 0.5' in message
    assert float(dict(values)['real-time factor']) == pytest.approx(0.5, abs=0.01)


def test_realtime_watchdog_zero_wrench_after_the_timeout_then_recovers(paper):
    rt = sim_runtime(paper, step_period=0.01, integration_step=0.01, wrench_timeout=0.05)
    rt.tick(0, True), rt.tick(S, True)
    tau = np.array([40.0, -30.0, 10.0])
    rt.on_wrench(0, tau, S)
    wall = S
    ref = build_simulator(rt.params)
    logs = []
    for k in range(12):  # the answer to state 0 only: steps 1.. are late, 6.. beyond 0.05 s
        wall += 10 * MS
        logs += [e for e in rt.tick(wall, True) if e[0] == 'log']
        ref.advance(tau if k <= 5 else np.zeros(3), 0.01)
    np.testing.assert_allclose(rt.sim.x, ref.x, rtol=0, atol=1e-12)  # zero from step 6 on
    assert rt.timeouts == 1 and rt.timed_out == 6
    assert [lv for lv, _ in [e[1:] for e in logs]] == [safety.ERROR]
    assert 'no wrench for 0.060 s (wrench_timeout 0.05 s)' in logs[0][2]
    level, message, values = rt.diagnostics(wall)
    assert level == safety.ERROR and 'zero wrench until one comes' in message
    values = dict(values)
    assert values['wrench timeouts'] == '1'
    assert values['steps at zero wrench (wrench_timeout)'] == '6'
    # Replayable: the zero steps are named as held with no wrench.
    held = dict(parse_stamp_pairs(values[HELD_KEY]))
    assert all(held[k * 10 * MS] is None for k in range(6, 12))
    assert all(held[k * 10 * MS] == 0 for k in range(1, 6))
    rt.on_wrench(12 * 10 * MS, tau, wall)  # a fresh one: used again, the recovery logged
    events = rt.tick(wall + 10 * MS, True)
    assert [e[1] for e in events if e[0] == 'log'] == [safety.WARN]
    level, message, _ = rt.diagnostics(wall)
    assert level == safety.ERROR and 'recovered' in message  # once, after it is over
    assert rt.diagnostics(wall)[0] == safety.OK


def test_realtime_without_publish_clock_stamps_with_the_node_clock(paper):
    rt = sim_runtime(paper, publish_clock=False)
    events = rt.tick(0, False, clock_now=123 * MS)  # no start gate without the sim clock
    assert 'clock' not in kinds(events)
    assert [e[1] for e in events if e[0] == 'odom'] == [123 * MS]


# --- the trajectory ------------------------------------------------------------------------

def _stamps(messages):
    """Return the stamps of each message's points."""
    return [[s for s, _ in points] for points in messages]


def test_trajectory_lockstep_answers_every_clock_with_its_stamp(paper):
    rt = TrajectoryRuntime({**paper.trajectory_params, 'time_mode': 'lockstep',
                            'lockstep_lookahead': False}, False)
    assert rt.on_clock(7 * MS) == [[(7 * MS, 0.007)]]
    assert rt.on_clock(7 * MS) == [[(7 * MS, 0.007)]]  # a resend is answered again
    assert rt.on_clock(8 * MS) == [[(8 * MS, 0.008)]]


def test_trajectory_lockstep_diagnostics_follow_the_clock_stamps_not_the_wall(paper):
    params = {**paper.trajectory_params, 'diagnostics_period': 0.5}
    rt = TrajectoryRuntime({**params, 'time_mode': 'lockstep'}, False)
    due = []
    for k in range(0, 2000, 7):  # as the node: answer the clock, then ask
        rt.on_clock(k * MS)
        if rt.diagnostics_due(k * MS):
            rt.diagnostics()  # published
            due.append(k)
    assert due == [0, 504, 1008, 1512]  # the first clock a period or more after the last
    assert rt.timer_diagnostics(now=123) is None  # clocks came since: the timer is quiet
    assert rt.timer_diagnostics(now=123) == 1995 * MS  # they stalled, unreported: it says
    rt.diagnostics()                                   # so, stamped at the last clock;
    assert rt.timer_diagnostics(now=123) is None       # once said, quiet
    rt.clock.drop('stamp_invalid', 'a test')           # a hostile message last
    assert rt.timer_diagnostics(now=123) is None
    assert rt.timer_diagnostics(now=123) == 1995 * MS
    realtime = TrajectoryRuntime({**params, 'time_mode': 'realtime'}, True)
    assert not any(realtime.diagnostics_due(k * MS) for k in range(0, 2000, 7))  # a timer
    assert realtime.timer_diagnostics(now=123) == 123


def test_trajectory_lockstep_sends_the_next_steps_reference_ahead(paper):
    rt = TrajectoryRuntime({**paper.trajectory_params, 'time_mode': 'lockstep',
                            'lockstep_batch': 1}, False)
    assert _stamps(rt.on_clock(0)) == [[0]]                # the step is not known yet
    assert _stamps(rt.on_clock(MS)) == [[MS], [2 * MS]]    # now it is: one step ahead
    assert _stamps(rt.on_clock(2 * MS)) == [[3 * MS]]      # 2 ms went ahead: only the next
    assert _stamps(rt.on_clock(2 * MS)) == [[2 * MS]]      # a resent clock is answered again
    assert _stamps(rt.on_clock(3 * MS)) == [[4 * MS]]
    assert all(t == s * 1e-9 for m in rt.on_clock(4 * MS) for s, t in m)


def test_trajectory_lockstep_sends_a_batch_ahead_when_the_next_step_has_none(paper):
    rt = TrajectoryRuntime({**paper.trajectory_params, 'time_mode': 'lockstep',
                            'lockstep_batch': 3}, False)
    assert _stamps(rt.on_clock(0)) == [[0]]
    assert _stamps(rt.on_clock(MS)) == [[MS], [2 * MS, 3 * MS, 4 * MS]]  # one message
    assert rt.on_clock(2 * MS) == [] and rt.on_clock(3 * MS) == []
    assert _stamps(rt.on_clock(4 * MS)) == [[5 * MS, 6 * MS, 7 * MS]]
    assert _stamps(rt.on_clock(4 * MS)) == [[4 * MS]]      # a resent clock is answered again
    assert rt.on_clock(5 * MS) == []
    assert all(t == s * 1e-9 for m in rt.on_clock(7 * MS) for s, t in m)


def test_trajectory_on_sim_time_publishes_one_period_ahead_without_repeats(paper):
    params = {**paper.trajectory_params, 'publish_period': 0.01}
    rt = TrajectoryRuntime(params, sim_time=True)
    assert _stamps(rt.on_clock(0)) == [[0], [10 * MS]]
    # A resent clock (the simulator's first state again) is answered again: the same two.
    assert _stamps(rt.on_clock(0)) == [[0], [10 * MS]]
    assert rt.on_clock(5 * MS) == []
    assert _stamps(rt.on_clock(10 * MS)) == [[20 * MS]]
    assert _stamps(rt.on_clock(95 * MS)) == [[90 * MS], [100 * MS]]  # no backlog
    assert all(t == s * 1e-9 for m in rt.on_clock(200 * MS) for s, t in m)


def test_trajectory_on_the_wall_clock_counts_from_its_start(paper):
    rt = TrajectoryRuntime(paper.trajectory_params, sim_time=False, start_ns=5 * S)
    assert not rt.on_clock_messages
    assert rt.on_timer(7 * S) == [[(7 * S, 2.0)]]


# --- inputs --------------------------------------------------------------------------------

def test_input_counter_decode_drops_and_names_the_reason():
    warned = []
    counter = InputCounter('odom', warned.append)

    def convert(x):
        if x < 0:
            raise InputError('non_finite', f'holds {x}')
        return 2 * x
    assert counter.decode(convert, 3) == 6
    assert counter.decode(convert, -1) is None
    assert counter.dropped == {'non_finite': 1}
    assert warned == ['odom: dropped a message (non_finite: holds -1)']
    assert counter.accept_stamp(5) and not counter.accept_stamp(5)
    assert counter.accept_stamp(5, allow_equal=True) and counter.received == 2


def test_a_stamp_an_hour_from_the_clock_is_an_error_naming_use_sim_time(paper):
    # dp_controller on the wall clock, odometry on vessel_sim's: said at once, at most
    # every 10 s of the node's clock, and the input is handled as before (here: taken).
    errors = []
    rt = ControllerRuntime({**paper.controller_params, 'time_mode': 'realtime'},
                           error=errors.append)
    wall = 1_797_000_000 * S
    rt.on_odom(5 * S, ETA, NU, wall)
    assert len(errors) == 1 and 'use_sim_time:=true' in errors[0]
    assert errors[0].startswith('odom: stamped 1.8e+09 s before')
    assert "this node's ros2" in errors[0]
    rt.on_odom(6 * S, ETA, NU, wall + 5 * S)
    assert len(errors) == 1 and rt.odom.clock_mismatches == 2 and rt.odom.received == 2
    rt.on_odom(7 * S, ETA, NU, wall + 10 * S)
    assert len(errors) == 2
    assert ('odom stamped an hour or more from the clock', '3') in rt.odom.status_values()
    # Within the hour: no error (a late or early input is the stamp checks' to judge).
    rt.on_reference(wall + 3000 * S, paper.reference(0.0), wall + 10 * S)
    assert len(errors) == 2
    # vessel_sim on its own clock, a wrench stamped on the wall clock: the sender is named.
    said = []
    sim = SimulatorRuntime({**paper.sim_params, 'time_mode': 'realtime'}, error=said.append)
    sim.started = True
    sim._on_answer(wall, 0, lambda: None)
    assert len(said) == 1 and 'after this node' in said[0] and "its sender's ros2" in said[0]
    assert sim.wrench.dropped == {'stamp_future': 1}
    # thrust_allocator on the wall clock, a wrench on vessel_sim's: allocated all the same.
    from marine_dp.runtime.allocator import AllocatorRuntime
    from marine_dp.config.files import load_params_file
    from marine_dp.config.schema import validate
    import os
    supply = os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels',
                          'supply_vessel.yaml')
    alloc = AllocatorRuntime(validate('thrust_allocator', {
        **load_params_file(supply)['thrust_allocator'], 'time_mode': 'realtime'}),
        error=said.append)
    assert alloc.on_wrench(5 * S, np.array([1e4, 0.0, 0.0]), wall)
    assert len(said) == 2 and said[1].startswith('wrench: stamped') and 'before' in said[1]
    # Lockstep compares no clock.
    lock = ControllerRuntime({**paper.controller_params, 'time_mode': 'lockstep'},
                             error=errors.append)
    lock.on_odom(5 * S, ETA, NU, wall)
    assert len(errors) == 2


def test_a_lockstep_replay_waits_for_its_recorders_as_vessel_sim_does():
    # The player's gate (ROS-free): steps 1..window need the first step written by every
    # recorder heard of, step k > window needs step k - window, the end needs the last.
    from marine_dp.runtime.recorders import ReplayGate
    ms = 1_000_000
    gate = ReplayGate([k * ms for k in range(10)], window=3, timeout_s=2.0, resend_s=0.5)
    assert [gate.need_ns(k) for k in range(11)] == [None, 0, 0, 0, ms, 2 * ms, 3 * ms,
                                                    4 * ms, 5 * ms, 6 * ms, 9 * ms]
    assert gate.check(0, 0, 0) == ('go', '')  # no recorder heard of: nothing to wait for
    gate.recorders.report('/rec', -1)  # connected, the first step not written yet
    assert gate.check(0, 0, 100) == ('wait', '')
    action, text = gate.check(0, 0, 600 * ms)  # over resend_s: the first trigger again
    assert action == 'resend' and '/rec has not written the first step' in text
    assert gate.check(0, 0, 900 * ms) == ('wait', '')  # resent 0.3 s ago
    assert gate.check(0, 0, 1200 * ms)[0] == 'resend'
    gate.recorders.report('/rec', 0)
    assert gate.check(0, 0, 1300 * ms) == ('go', '')
    assert gate.check(4 * ms, 0, 0) == ('wait', '')  # step 7 needs step 4: /rec is at 0
    action, text = gate.check(4 * ms, 0, 2001 * ms)  # held over the timeout: left behind
    assert action == 'go' and text.startswith('recorder /rec reported no step written at '
                                              'or after 0.004000 s within --recorder-timeout')
    assert gate.recorders.left == ['/rec'] and gate.check(9 * ms, 0, 0) == ('go', '')
    gate.recorders.report('/rec', 5 * ms)  # waited for again from its next report
    assert gate.recorders.left == [] and gate.check(9 * ms, 0, 0) == ('wait', '')
    assert ReplayGate([0, ms], window=0, timeout_s=1.0, resend_s=1.0).need_ns(1) is None
    with pytest.raises(ValueError, match='recorder window'):
        ReplayGate([0], window=-1, timeout_s=1.0, resend_s=1.0)


# --- the log throttle --------------------------------------------------------------------

class _Clock:
    """A steady clock the test moves (s)."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_the_log_throttle_holds_back_repeats_of_a_kind_never_another_kind():
    from marine_dp.runtime.logs import kind_of, LogThrottle
    clock = _Clock()
    gate = LogThrottle(clock)
    behind = 'falling behind real time: real-time factor {:.3f} (below 0.95)'
    # The failed outage run's vessel_sim log: a WARN at 5.5 s, its recovery's WARN 2.8 s on
    # under the same 5 s throttle (rclpy's call-site throttle logged only the first).
    clock.now = 5.5
    assert gate.admit(safety.WARN, behind.format(0.930), 5.0) == behind.format(0.930)
    clock.now = 6.7
    lost = 'no wrench for 0.510 s (wrench_timeout 0.5 s): zero wrench until one comes'
    assert gate.admit(safety.ERROR, lost, 5.0) == lost
    clock.now = 8.3
    back = 'wrench back after 1.560 s at zero: using it again'
    assert gate.admit(safety.WARN, back, 5.0) == back
    assert gate.admit(safety.WARN, behind.format(0.941), 5.0) is None  # a repeat: held
    assert gate.admit(safety.WARN, behind.format(0.947), 5.0) is None
    clock.now = 10.6  # 5.1 s after the first: logged, with the count of those held back
    assert gate.admit(safety.WARN, behind.format(0.948), 5.0) == (
        behind.format(0.948) + ' (2 more like it held back)')
    assert gate.admit(safety.WARN, behind.format(0.949), 5.0) is None
    # The same text at another severity is another throttle; a period of 0 holds nothing.
    assert gate.admit(safety.ERROR, behind.format(0.949), 5.0) == behind.format(0.949)
    assert [gate.admit(safety.WARN, f'x {i}', 0.0) for i in range(3)] == ['x 0', 'x 1', 'x 2']
    # A kind is the text with its numbers (signs, decimals, exponents) as '#'.
    assert kind_of('stamp -1.5e-3 after 42, tau[2] = +7') == 'stamp # after #, tau[#] = #'


def test_the_log_throttle_keeps_a_bounded_memory_under_a_flood_of_kinds():
    from marine_dp.runtime.logs import LogThrottle, MAX_KINDS
    clock = _Clock()
    gate = LogThrottle(clock)
    names = [f'frame id {chr(97 + i % 26)}{chr(97 + i // 26 % 26)}{chr(97 + i // 676)}'
             for i in range(3 * MAX_KINDS)]
    logged = [gate.admit(safety.WARN, n, 1.0) for n in names]
    # MAX_KINDS kinds of their own, then the rest share one throttle: one more logged.
    assert sum(text is not None for text in logged) == MAX_KINDS + 1
    assert len(gate._kinds) == MAX_KINDS + 1
    clock.now = 1.0  # every kind could log again and held nothing back: forgotten for new ones
    assert gate.admit(safety.WARN, 'a new kind', 1.0) == 'a new kind'
    assert len(gate._kinds) <= MAX_KINDS
