"""Lockstep replay: which messages make a step (header stamps, not log times)."""

import struct

import pytest

from marine_dp.recording.replay import (describe_wait, header_stamp_ns, lockstep_steps,
                                        starts_with_header)


class Msg:
    """A recorded message: topic, log time (ns) and CDR data with a header stamp."""

    def __init__(self, topic, stamp_ns, log_time, stamped=True):
        self.topic, self.log_time = topic, log_time
        body = struct.pack('<iI', stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        self.data = b'\x00\x01\x00\x00' + (body if stamped else b'\x00' * 8) + b'\x00' * 8
        self.stamp = stamp_ns


MS = 1_000_000
STAMPED = {'/odom', '/reference'}


def test_header_stamp_is_read_from_real_cdr_messages():
    # The offsets against rclpy's own serialisation of the three stamped types.
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    for cls in (Odometry, WrenchStamped, MultiDOFJointTrajectory):
        m = cls()
        m.header.stamp.sec, m.header.stamp.nanosec = 12, 345_678_901
        m.header.frame_id = 'odom'
        assert header_stamp_ns(serialize_message(m)) == 12_345_678_901


def test_schemas_with_and_without_a_header():
    assert starts_with_header('# comment\n\nstd_msgs/Header header\nfloat64 x\n')
    assert starts_with_header('Header header  # old style\n')
    assert not starts_with_header('builtin_interfaces/Time clock\n')
    assert not starts_with_header('# only comments\n')


def test_steps_follow_stamps_when_log_times_do_not():
    # As recorded across processes: the reference of 170 ms logged after the odometry of
    # 171 ms; a lockstep resend repeats odometry 172 ms.
    msgs = [Msg('/odom', 169 * MS, 1000), Msg('/reference', 169 * MS, 1001),
            Msg('/odom', 170 * MS, 1010), Msg('/odom', 171 * MS, 1020),
            Msg('/reference', 170 * MS, 1021), Msg('/reference', 171 * MS, 1022),
            Msg('/odom', 172 * MS, 1030), Msg('/odom', 172 * MS, 1040),
            Msg('/reference', 172 * MS, 1041), Msg('/reference', 173 * MS, 1042)]
    steps, rest = lockstep_steps(msgs, '/odom', STAMPED)
    assert [s.stamp_ns for s in steps] == [169 * MS, 170 * MS, 171 * MS, 172 * MS]
    for s in steps:  # each step sends the reference of its own stamp before its odometry
        assert [m.stamp for m in s.before] == [s.stamp_ns]
        assert s.trigger.topic == '/odom' and s.trigger.stamp == s.stamp_ns
    assert steps[3].trigger.log_time == 1030  # the first of the repeated stamp
    assert [(m.topic, m.stamp) for m in rest] == [('/reference', 173 * MS)]
    assert [s.index for s in steps] == [1, 2, 3, 4]


def test_unstamped_messages_keep_their_log_order_before_the_next_trigger():
    msgs = [Msg('/odom', 0, 10), Msg('/clock', 0, 15, stamped=False),
            Msg('/odom', 1 * MS, 20), Msg('/clock', 0, 25, stamped=False)]
    steps, rest = lockstep_steps(msgs, '/odom', {'/odom'})
    assert steps[0].before == [] and [m.log_time for m in steps[1].before] == [15]
    assert [m.log_time for m in rest] == [25]


def test_a_stalled_replay_names_what_it_waits_for_and_what_is_missing():
    msgs = [Msg('/odom', 0, 10), Msg('/reference', 0, 11), Msg('/odom', 1 * MS, 20)]
    steps, _ = lockstep_steps(msgs, '/odom', STAMPED)
    said = describe_wait(steps[1], '/wrench', len(steps), {'/reference': {0}})
    assert 'waiting for /wrench stamped 0.001000000 s' in said
    assert 'the answer to /odom stamped 0.001000000 s (step 2 of 2)' in said
    assert 'the bag has no /reference stamped 0.001000000 s' in said


def test_a_trigger_without_a_header_is_refused():
    with pytest.raises(ValueError, match='no header stamp'):
        lockstep_steps([], '/clock', STAMPED)


@pytest.mark.ros
def test_replay_of_a_bag_recorded_across_processes_reproduces_the_wrenches(tmp_path):
    # The workflow, one process per node: record a 2 s lockstep run with the
    # recorder, trajectory, dp_controller and vessel_sim each in its own process; then
    # replay its odom and reference into a fresh dp_controller process with
    # `player --lockstep odom:wrench` while another recorder process records /wrench.
    import os
    import signal
    import time
    import numpy as np
    from marine_dp.recording.reader import open_bag
    from marine_dp.cli.realtime_run import Process
    from marine_dp.ros.player_node import PLAYING
    from marine_dp.recording.replay import header_stamp_ns
    from conftest import CONFIG, ros_domain
    env = {**os.environ, 'ROS_DOMAIN_ID': ros_domain(5),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PYTHONUNBUFFERED': '1'}
    ros = ['--ros-args', '--params-file', CONFIG, '-p', 'time_mode:=lockstep']
    orig, again = str(tmp_path / 'orig'), str(tmp_path / 'again')

    def stop(procs):
        return {p.module: (p.stop(), p.lines) for p in procs}

    # wait_for_matched: a recorder that discovered the trajectory late lost its first
    # references (a loaded machine: 1.6 s of them).
    rec = Process('marine_dp.ros.recorder_node',
                  ['--ros-args', '-p', f'output:={orig}', '-p', 'use_sim_time:=true',
                   '-p', 'wait_for_matched:=[reference]'], env)
    others = [Process('marine_dp.ros.trajectory_node', ros, env),
              Process('marine_dp.ros.dp_controller_node', ros, env)]
    sim = Process('marine_dp.ros.vessel_sim_node',
                  ros + ['-p', 'duration:=2.0', '-p', 'wait_for_subscribers:=2',
                         '-p', 'wait_for_recorders:=1'], env)
    done = sim.done.wait(120.0)
    codes = stop([sim] + others + [rec])
    assert done, codes
    assert all(c == 0 for c, _ in codes.values()), codes

    # The same bag with every reference logged after the odometry of the next step: the
    # worst case of what a recorder on its own clock (this one, or `ros2 bag record`) logs;
    # and with the first state three times more, as vessel_sim sends it again every second
    # while a recorder lacks it (a CI run's bag had it four times: odometry, /clock and its
    # reference). The replay takes a stamp's first message.
    from marine_dp.recording.writer import BagWriter
    src = open_bag(orig)
    odom_log = {header_stamp_ns(m.data): m.log_time for m in src.messages(topics=['/odom'])}
    late = str(tmp_path / 'late')
    w = BagWriter(late)
    for topic in ('/odom', '/reference'):
        w.add_topic(topic, src.topics[topic])
    moved = 0
    for m in src.messages(topics=['/odom', '/reference']):
        t = m.log_time
        if m.topic == '/reference' and header_stamp_ns(m.data) + 1_000_000 in odom_log:
            t, moved = odom_log[header_stamp_ns(m.data) + 1_000_000] + 1, moved + 1
        for _ in range(4 if header_stamp_ns(m.data) == 0 else 1):  # the first state
            w.write(m.topic, m.data, t)
    w.close()
    # Every reference message moved: the own stamps of the first two clocks, then one
    # message of lockstep_batch (20) steps ahead every 20 steps (a first state sent again
    # repeats the first: stamps, not messages, are counted).
    refs = list(src.messages(topics=['/reference']))
    assert moved == len(refs)
    assert len({header_stamp_ns(m.data) for m in refs}) == 2 + 2000 // 20
    assert [header_stamp_ns(m.data) for m in open_bag(late).messages(
        topics=['/odom'])].count(0) >= 4

    def replay(bag, out, stall=0.0):
        # As a user would: the recorder first, then the controller, then the player.
        # ``stall``: seconds the recorder is stopped (SIGSTOP) early in the replay, as a busy
        # machine stalls it (without the replay's wait for it, answers were lost).
        rec2 = Process('marine_dp.ros.recorder_node',
                       ['--ros-args', '-p', f'output:={out}', '-p', 'topics:=[/wrench]'], env)
        ctl = Process('marine_dp.ros.dp_controller_node', ros, env)
        end = time.monotonic() + 30.0
        while not any('recording to' in line for line in rec2.lines) and (
                time.monotonic() < end):
            time.sleep(0.05)
        time.sleep(2.0)  # discovery between the recorder and the controller
        player = Process('marine_dp.ros.player_node',
                         [bag, '--topics', 'odom', 'reference', '--lockstep', 'odom:wrench',
                          '--wait-for-subscribers', '10', '--wait-for-recorders', '1'], env)
        if stall:
            end = time.monotonic() + 60.0
            while not any(PLAYING in line for line in player.lines) and (
                    time.monotonic() < end):
                time.sleep(0.01)
            time.sleep(0.1)
            os.kill(rec2.proc.pid, signal.SIGSTOP)
            time.sleep(stall)
            os.kill(rec2.proc.pid, signal.SIGCONT)
        code = player.proc.wait(120.0)
        player.stop()
        codes = stop([ctl, rec2])
        assert code == 0, player.lines[-5:]
        assert all(c == 0 for c, _ in codes.values()), codes
        return player.lines

    from conftest import bag_wrenches as wrenches, check_recorder_window
    recorded = wrenches(orig)
    assert len(recorded) == 2000
    # Nothing lost because the simulator never went over 200 steps (recorder_window) ahead
    # of what the recorder had written.
    assert check_recorder_window(orig, 200 * 1_000_000) == [0, 1_000_000_000]
    for bag, out, stall in ((orig, again, 0.0), (late, str(tmp_path / 'again_late'), 0.0),
                            (orig, str(tmp_path / 'again_stalled'), 2.0)):
        lines = replay(bag, out, stall)
        replayed = wrenches(out)
        assert sorted(replayed) == sorted(recorded), (bag, stall)  # the same stamps
        a = np.array([recorded[s] for s in sorted(recorded)])
        b = np.array([replayed[s] for s in sorted(recorded)])
        assert np.array_equal(a, b), bag  # bit-identical values
        started = [line for line in lines if PLAYING in line]
        assert started and 'recorders /recorder (' in started[0], lines  # it knew the recorder
