"""Each node on its own, against a test node that publishes and listens, over real DDS."""

import functools
import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from marine_dp.core import kinematics as kin
from marine_dp.core import safety
from marine_dp.recording.replay import stamp_to_ns
from marine_dp.ros.diagnostics import drop_warner, log_event
from marine_dp.ros.frames import Frames, UNMEASURED_VARIANCE
from marine_dp.ros.messages import (array_output, clock_output, clock_stamp, odometry_msg,
                                    odometry_output, reference_from_msg, reference_msg,
                                    reference_output, reference_points, references_msg,
                                    state_from_odometry, tau_from_wrench, vector_output,
                                    wrench_msg, wrench_output)
from marine_dp.ros.qos import INPUT_QOS, PROGRESS_QOS, RECORDER_PROGRESS_TOPIC, STREAM_QOS
from marine_dp.ros.sensor_messages import gnss_msg, imu_msg, thrusters_from_msg, thrusters_msg
from marine_dp.ros.serialization import _cdr_codec, SerializedInput, SerializedOutput
from marine_dp.ros.stamps import ns_to_stamp
from marine_dp.runtime.inputs import InputError
from marine_dp.ros.bringup import make_executor, parameter_overrides, spin_until
from marine_dp.core.errors import ConfigError
from marine_dp.config.files import load_params_file
from marine_dp.ros.dp_controller_node import DpControllerNode
from marine_dp.core.simulation import Scenario
from marine_dp.ros.trajectory_node import TrajectoryNode
from marine_dp.ros.vessel_sim_node import VesselSimNode
from marine_dp.runtime.inputs import InputCounter
from marine_dp.runtime.simulator import build_simulator
from nav_msgs.msg import Odometry
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory

ENU = Frames({'frame_convention': 'enu', 'world_frame_id': '', 'body_frame_id': ''})
NED = Frames({'frame_convention': 'ned', 'world_frame_id': '', 'body_frame_id': ''})


class Harness:
    """A test node in the test's context, an executor, and what it heard."""

    def __init__(self, context, *nodes):
        self.node = rclpy.create_node('harness', context=context)
        self.executor = make_executor('single', context)
        self.nodes = list(nodes)
        for n in self.nodes + [self.node]:
            self.executor.add_node(n)
        self.heard = {}

    def listen(self, msg_type, topic):
        self.heard[topic] = []
        self.node.create_subscription(msg_type, topic, self.heard[topic].append,
                                      STREAM_QOS)

    def publisher(self, msg_type, topic):
        return self.node.create_publisher(msg_type, topic, STREAM_QOS)

    def spin_until(self, condition, timeout=10.0):
        return spin_until(self.executor, condition, timeout, step_s=0.01)

    def wait_matched(self, pub, count=1):
        assert self.spin_until(lambda: pub.get_subscription_count() >= count)

    def close(self):
        self.executor.shutdown()
        for n in self.nodes + [self.node]:
            n.destroy_node()


def node_overrides(paper_config, name, **changes):
    # The harness publishes on the wall clock, not vessel_sim's /clock: use_sim_time off,
    # unless the test says otherwise (paper.yaml sets it for the nodes beside vessel_sim).
    values = {**load_params_file(paper_config)[name], 'use_sim_time': False, **changes}
    return parameter_overrides(values)


@pytest.fixture
def harness_factory(ros_context):
    made = []

    def make(*nodes):
        h = Harness(ros_context, *nodes)
        made.append(h)
        return h
    yield make
    for h in made:
        h.close()


# --- vessel_sim ----------------------------------------------------------------------------

def test_vessel_sim_lockstep_waits_for_the_answer_and_integrates_like_the_core(
        ros_context, paper_config, harness_factory):
    sim = VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'vessel_sim', time_mode='lockstep'))
    h = harness_factory(sim)
    h.listen(Odometry, 'odom')
    h.listen(ClockMsg, '/clock')
    wrench = h.publisher(WrenchStamped, 'wrench')
    assert h.spin_until(lambda: len(h.heard['odom']) == 1)
    first = h.heard['odom'][0]
    assert stamp_to_ns(first.header.stamp) == 0
    assert (first.header.frame_id, first.child_frame_id) == ('odom', 'base_link')
    eta, nu = state_from_odometry(first, ENU)
    np.testing.assert_allclose(eta, [1.0, -1.0, 1.0], atol=1e-12)
    # ENU on the wire: x is east (-1), y is north (1), yaw = pi/2 - 1.
    assert first.pose.pose.position.x == -1.0 and first.pose.pose.position.y == 1.0
    # Nothing advances without the answer.
    h.spin_until(lambda: False, timeout=0.2)
    assert len(h.heard['odom']) == 1
    tau = np.array([0.5, -0.2, 0.1])
    wrench.publish(wrench_msg(tau, 0, 'base_link', 'enu'))
    assert h.spin_until(lambda: len(h.heard['odom']) == 2 and len(h.heard['/clock']) == 2)
    second = h.heard['odom'][1]
    assert stamp_to_ns(second.header.stamp) == 1_000_000
    assert stamp_to_ns(h.heard['/clock'][-1].clock) == 1_000_000
    core = build_simulator(sim.params)
    core.advance(tau, 0.001)
    eta2, nu2 = state_from_odometry(second, ENU)
    np.testing.assert_allclose(eta2, core.eta, atol=1e-12)
    np.testing.assert_allclose(nu2, core.nu, atol=1e-12)


def test_vessel_sim_lockstep_waits_for_wait_for_recorders_recorders(
        ros_context, paper_config, harness_factory):
    sim = VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'vessel_sim', time_mode='lockstep', wait_for_recorders=1))
    h = harness_factory(sim)
    h.listen(Odometry, 'odom')
    wrench = h.publisher(WrenchStamped, 'wrench')
    h.wait_matched(wrench)
    # The loop is connected but no recorder has reported: no first state.
    h.spin_until(lambda: False, timeout=0.5)
    assert h.heard['odom'] == []
    assert sim.start_missing() == ['0 of wait_for_recorders 1 recorders heard from']
    progress = h.node.create_publisher(Header, RECORDER_PROGRESS_TOPIC,
                                       PROGRESS_QOS)
    progress.publish(Header(stamp=ns_to_stamp(-1), frame_id='/recorder'))
    assert h.spin_until(lambda: len(h.heard['odom']) == 1)
    assert stamp_to_ns(h.heard['odom'][0].header.stamp) == 0
    assert sim.start_missing() == []


def test_vessel_sim_drops_bad_wrenches(ros_context, paper_config, harness_factory):
    sim = VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'vessel_sim', time_mode='lockstep'))
    h = harness_factory(sim)
    h.listen(Odometry, 'odom')
    wrench = h.publisher(WrenchStamped, 'wrench')
    assert h.spin_until(lambda: len(h.heard['odom']) == 1)
    wrench.publish(wrench_msg([float('nan'), 0.0, 0.0], 0, 'base_link', 'enu'))
    wrench.publish(wrench_msg([1.0, 0.0, 0.0], 0, 'base_link_frd', 'enu'))
    assert h.spin_until(lambda: sum(sim.wrench_monitor.dropped.values()) == 2)
    assert sim.wrench_monitor.dropped == {'non_finite': 1, 'frame': 1}
    assert sim.k == 0 and np.all(np.isfinite(sim.sim.x))


def test_vessel_sim_realtime_on_the_wall_clock_publishes_on_its_timer(
        ros_context, paper_config, harness_factory):
    sim = VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'vessel_sim', step_period=0.01, disturbance_decimation=1,
        publish_clock=False))
    h = harness_factory(sim)
    h.listen(Odometry, 'odom')
    h.listen(WrenchStamped, 'disturbance')
    assert h.spin_until(lambda: len(h.heard['odom']) >= 20
                        and len(h.heard['disturbance']) >= 20)
    stamps = [stamp_to_ns(m.header.stamp) for m in h.heard['odom']]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    # Each tick advances 10 ms of simulated time and publishes d(t) = sin t of that time
    # (FLU: x as in FRD, y and yaw negated).
    for i, d in enumerate(h.heard['disturbance'][:20]):
        t = 0.01 * (i + 1)
        assert d.wrench.force.x == pytest.approx(math.sin(t), abs=1e-12)
        assert d.wrench.torque.z == pytest.approx(-math.sin(t), abs=1e-12)


def test_vessel_sim_realtime_is_the_clock_and_starts_when_step_0_is_answered(
        ros_context, paper_config, harness_factory):
    sim = VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'vessel_sim', step_period=0.01, disturbance_decimation=1))
    h = harness_factory(sim)
    h.listen(Odometry, 'odom')
    h.listen(WrenchStamped, 'disturbance')
    h.listen(ClockMsg, '/clock')
    wrench = h.publisher(WrenchStamped, 'wrench')
    assert h.spin_until(lambda: len(h.heard['odom']) >= 1)
    h.spin_until(lambda: False, timeout=0.3)
    assert len(h.heard['odom']) == 1  # the first state waits for its answer
    wrench.publish(wrench_msg(np.zeros(3), 0, 'base_link', 'enu'))
    assert h.spin_until(lambda: len(h.heard['odom']) >= 20
                        and len({m.clock.nanosec for m in h.heard['/clock']}) >= 20)
    # Simulation time: state k stamped k * 10 ms on odom and /clock alike, d(t) of that time.
    stamps = [stamp_to_ns(m.header.stamp) for m in h.heard['odom'][:20]]
    assert stamps == [10_000_000 * k for k in range(20)]
    clock = list(dict.fromkeys(stamp_to_ns(m.clock) for m in h.heard['/clock']))
    assert clock[:20] == stamps  # (/clock(0) is repeated while step 0 waits)
    for k, d in enumerate(h.heard['disturbance'][:20]):
        assert d.wrench.force.x == pytest.approx(math.sin(0.01 * k), abs=1e-12)
    assert sim.late_wrenches == sim.k - 1  # only step 0 was answered: every later one late


# --- trajectory ----------------------------------------------------------------------------

@pytest.mark.parametrize('batch, sent', [
    # Each clock's own stamp and (lockstep_lookahead, from the second clock on) the next
    # steps' (the stamp plus the last step between two clocks, and its multiples), sent
    # when the next step's is not out yet: lockstep_batch of them in one message.
    (1, [[0], [1_500_000_000], [3_000_000_000], [7_250_000_000], [13_000_000_000]]),
    (3, [[0], [1_500_000_000], [3_000_000_000, 4_500_000_000, 6_000_000_000],
         [7_250_000_000], [13_000_000_000, 18_750_000_000, 24_500_000_000]])])
def test_trajectory_lockstep_answers_the_clock_with_analytic_derivatives(
        ros_context, paper_config, harness_factory, paper, batch, sent):
    traj = TrajectoryNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'trajectory', time_mode='lockstep', lockstep_batch=batch))
    h = harness_factory(traj)
    h.listen(MultiDOFJointTrajectory, 'reference')
    clock = h.publisher(ClockMsg, '/clock')
    h.wait_matched(clock)
    for ns in (0, 1_500_000_000, 7_250_000_000):
        clock.publish(ClockMsg(clock=ns_to_stamp(ns)))
    assert h.spin_until(lambda: len(h.heard['reference']) == len(sent))
    got = [reference_points(msg, ENU) for msg in h.heard['reference']]
    assert [[ns for ns, _ in points] for points in got] == sent
    for msg, stamps in zip(h.heard['reference'], sent):
        assert stamp_to_ns(msg.header.stamp) == stamps[0]  # the first point's
    assert traj.published == sum(map(len, sent))
    for ns, ref in (point for points in got for point in points):
        want = paper.reference(ns * 1e-9)
        np.testing.assert_allclose(ref[0][:2], want[0][:2], atol=1e-12)
        assert abs(kin.wrap_angle(ref[0][2] - want[0][2])) < 1e-12
        np.testing.assert_allclose(ref[1], want[1], atol=1e-12)
        np.testing.assert_allclose(ref[2], want[2], atol=1e-12)


def test_trajectory_parameters_change_at_run_time_or_are_refused(ros_context, paper_config):
    traj = TrajectoryNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'trajectory', time_mode='lockstep'))
    try:
        bad = traj.set_parameters([Parameter('reference.type', value='lissajous')])[0]
        assert not bad.successful and 'reference.type' in bad.reason
        ok = traj.set_parameters([Parameter('reference.type', value='setpoint'),
                                  Parameter('reference.setpoint', value=[2.0, 3.0, 0.5])])
        assert all(r.successful for r in ok)
        np.testing.assert_array_equal(traj.reference(4.0)[0], [2.0, 3.0, 0.5])
    finally:
        traj.destroy_node()


# --- endpoints: no event handlers, the graph checked ---------------------------------------

def test_a_params_file_overrides_the_qos_of_a_publisher_and_a_subscription(
        ros_context, paper_config, tmp_path):
    # QoSOverridingOptions on every endpoint: qos_overrides./<topic>.<kind>.<policy> in a
    # params file changes the depth and the reliability, and the graph shows the endpoint so.
    from rclpy.qos import ReliabilityPolicy
    path = tmp_path / 'qos.yaml'
    path.write_text(
        'trajectory:\n  ros__parameters:\n    qos_overrides:\n      /reference:\n'
        '        publisher: {depth: 7, reliability: best_effort}\n'
        'dp_controller:\n  ros__parameters:\n    qos_overrides:\n      /odom:\n'
        '        subscription: {depth: 3, reliability: best_effort}\n')
    args = ['--ros-args', '--params-file', str(path)]
    traj = TrajectoryNode(context=ros_context, cli_args=args, parameter_overrides=node_overrides(
        paper_config, 'trajectory', time_mode='lockstep'))
    ctl = DpControllerNode(context=ros_context, cli_args=args,
                           parameter_overrides=node_overrides(paper_config, 'dp_controller'))
    try:
        (pub,) = [p for p in traj.publishers if p.topic_name == '/reference']
        assert pub.qos_profile.depth == 7
        assert pub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert traj.get_parameter('qos_overrides./reference.publisher.depth').value == 7
        (sub,) = [s for s in ctl.subscriptions if s.topic_name == '/odom']
        assert sub.qos_profile.depth == 3
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            graph = (traj.get_publishers_info_by_topic('/reference'),
                     ctl.get_subscriptions_info_by_topic('/odom'))
            if all(graph):
                break
            time.sleep(0.05)
        assert graph[0][0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert graph[1][0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        # Without an override an endpoint keeps the package's QoS (reliable), and the
        # package's shared profiles are not changed by an override of one endpoint.
        (diag,) = [p for p in traj.publishers if p.topic_name == '/diagnostics']
        assert diag.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        (ref,) = [s for s in ctl.subscriptions if s.topic_name == '/reference']
        assert ref.qos_profile.depth == INPUT_QOS.depth == 100
        assert INPUT_QOS.reliability == ReliabilityPolicy.RELIABLE
    finally:
        ctl.destroy_node()
        traj.destroy_node()


def test_a_node_throttles_each_kind_of_warning_on_its_own(ros_context, capfd):
    # vessel_sim's log of a failed outage run: its 'falling behind' WARN hid the 'wrench
    # back' 2.8 s later (one rclpy call site, one throttle for every WARN of the node), so
    # the log left the vessel at zero wrench to the end of the run.
    node = rclpy.create_node('log_kinds', context=ros_context)
    behind = 'falling behind real time: real-time factor {} (below 0.95)'
    drop = drop_warner(node)
    try:
        log_event(node, safety.WARN, behind.format('0.930'), throttle=5.0)
        log_event(node, safety.WARN, 'wrench back after 1.560 s at zero: using it '
                  'again', throttle=5.0)
        log_event(node, safety.WARN, behind.format('0.941'), throttle=5.0)
        log_event(node, safety.ERROR, 'no wrench for 0.510 s: zero wrench', 5.0)
        log_event(node, safety.ERROR, 'plant diverged', throttle=5.0)
        t0 = time.monotonic()
        drop('wrench: dropped a message (stamp_backwards: stamp 5 after 6)')
        drop('odom: dropped a message (not_finite: pose)')
        drop('wrench: dropped a message (stamp_backwards: stamp 7 after 8)')
        within = time.monotonic() - t0 < 1.0  # the drops' throttle (a stalled machine: not)
    finally:
        node.destroy_node()
    err = capfd.readouterr().err
    for logged in (behind.format('0.930'), 'wrench back after 1.560 s', 'zero wrench',
                   'plant diverged', 'stamp 5 after 6', 'odom: dropped'):
        assert logged in err, (logged, err)
    assert '0.941' not in err, err  # a repeat of a kind within its 5 s: held back
    if within:  # and a repeat of a drop within its 1 s
        assert 'stamp 7' not in err, err


def test_incompatible_peers_are_named_once_from_the_graph(ros_contexts, paper_config):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Empty
    ctl = controller_node(ros_contexts(), paper_config, control_period=0.01)
    h = Harness(ctl.context, ctl)
    # Another type on a topic needs another participant (Fast DDS refuses it in one).
    other = rclpy.create_node('other', context=ros_contexts())
    try:
        # rclpy's default QoS event handlers (their only work a warning) are not made.
        assert not [e for e in (*ctl.publishers, *ctl.subscriptions) if e.event_handlers]
        best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        h.node.create_publisher(Odometry, 'odom', best_effort)  # offers less than odom needs
        other.create_subscription(Empty, 'wrench', lambda m: None, 10)  # another type
        h.listen(WrenchStamped, 'wrench')  # a good one
        assert h.spin_until(lambda: ctl.count_publishers('/odom') == 1
                            and ctl.count_subscribers('/wrench') == 2)
        found = []
        assert h.spin_until(lambda: found.extend(ctl.check_endpoints()) or len(found) == 2)
        odom, = [f for f in found if "'/odom'" in f]
        assert odom == ("subscription on '/odom' and the publisher of /harness: incompatible "
                        'QoS (Best effort publisher and reliable subscription); no messages '
                        'pass between them')
        wrench, = [f for f in found if "'/wrench'" in f]
        assert wrench == ("publisher on '/wrench' and the subscription of /other: another "
                          'type (std_msgs/msg/Empty, this publisher '
                          'geometry_msgs/msg/WrenchStamped); no messages pass between them')
        h.spin_until(lambda: False, timeout=0.3)
        assert ctl.check_endpoints() == []  # each named once
        assert ctl.endpoint_problems == found
    finally:
        other.destroy_node()
        h.close()


# --- dp_controller -------------------------------------------------------------------------

def controller_node(ctx, paper_config, **changes):
    return DpControllerNode(context=ctx, parameter_overrides=node_overrides(
        paper_config, 'dp_controller', **changes))


def wired_controller(ctx, paper_config, harness_factory, **changes):
    """Return a dp_controller with a harness publishing odom and reference to it."""
    ctl = controller_node(ctx, paper_config, **changes)
    h = harness_factory(ctl)
    h.listen(WrenchStamped, 'wrench')
    odom = h.publisher(Odometry, 'odom')
    ref = h.publisher(MultiDOFJointTrajectory, 'reference')
    h.wait_matched(odom)
    h.wait_matched(ref)
    return ctl, h, odom, ref


@pytest.fixture
def lockstep_controller(ros_context, paper_config, harness_factory):
    """Return a lockstep dp_controller with a harness publishing odom and reference to it."""
    return wired_controller(ros_context, paper_config, harness_factory, time_mode='lockstep')


def test_controller_lockstep_answers_each_stamp_like_the_core(lockstep_controller, paper):
    ctl, h, odom, ref = lockstep_controller
    core = paper.controller()
    eta, nu = np.array([1.0, -1.0, 1.0]), np.zeros(3)
    for k in range(3):
        ns = k * 1_000_000
        odom.publish(odometry_msg(eta, nu, ns, ENU))
        assert not h.spin_until(lambda: len(h.heard['wrench']) > k, timeout=0.1)  # waits
        ref.publish(reference_msg(paper.reference(ns * 1e-9), ns, ENU))
        assert h.spin_until(lambda: len(h.heard['wrench']) == k + 1)
        msg = h.heard['wrench'][k]
        assert stamp_to_ns(msg.header.stamp) == ns
        want = core.step(0.001, eta, nu, paper.reference(ns * 1e-9))
        np.testing.assert_allclose(tau_from_wrench(msg, ENU), want, atol=1e-9)
        eta = eta + 0.001 * np.array([0.1, 0.2, -0.3])
    # A resent odometry of the last step gets the same wrench, not a second step.
    steps = ctl.runtime.steps
    odom.publish(odometry_msg(eta - 0.001 * np.array([0.1, 0.2, -0.3]), nu, 2_000_000,
                              ENU))
    assert h.spin_until(lambda: len(h.heard['wrench']) == 4)
    assert ctl.runtime.steps == steps
    assert h.heard['wrench'][3].wrench == h.heard['wrench'][2].wrench


def test_controller_drops_and_counts_every_kind_of_bad_input(lockstep_controller, paper):
    ctl, h, odom, ref = lockstep_controller
    h.listen(DiagnosticArray, '/diagnostics')
    eta, nu = np.array([1.0, -1.0, 1.0]), np.zeros(3)
    good = odometry_msg(eta, nu, 5_000_000, ENU)
    nan = odometry_msg(eta, [float('nan'), 0.0, 0.0], 6_000_000, ENU)
    inf = odometry_msg([float('inf'), 0.0, 0.0], nu, 6_000_000, ENU)
    quat = odometry_msg(eta, nu, 6_000_000, ENU)
    quat.pose.pose.orientation.w = 2.0
    frame = odometry_msg(eta, nu, 6_000_000, NED)
    older = odometry_msg(eta, nu, 4_000_000, ENU)
    for m in (good, nan, inf, quat, frame, older):
        odom.publish(m)
    bad_ref = reference_msg(paper.reference(0.005), 5_000_000, ENU)
    bad_ref.points[0].accelerations[0].angular.z = float('nan')
    ref.publish(bad_ref)
    assert h.spin_until(lambda: ctl.odom_monitor.total_dropped() == 5
                        and ctl.ref_monitor.total_dropped() == 1)
    assert ctl.odom_monitor.dropped == {'non_finite': 2, 'quaternion': 1, 'frame': 1,
                                        'stamp_backwards': 1}
    assert ctl.ref_monitor.dropped == {'non_finite': 1}
    # The bad reference did not produce a command; the good one does, finite.
    assert h.heard['wrench'] == []
    ref.publish(reference_msg(paper.reference(0.005), 5_000_000, ENU))
    assert h.spin_until(lambda: len(h.heard['wrench']) == 1)
    w = h.heard['wrench'][0].wrench
    assert all(math.isfinite(v) for v in (w.force.x, w.force.y, w.torque.z))
    # The counts reach /diagnostics (the first answer publishes them), with a WARN.
    assert h.spin_until(lambda: any(st.name == 'marine_dp: dp_controller'
                                    for a in h.heard['/diagnostics'] for st in a.status))
    st = next(st for a in h.heard['/diagnostics'] for st in a.status
              if st.name == 'marine_dp: dp_controller')
    keys = {kv.key: kv.value for kv in st.values}
    assert keys['odom dropped (quaternion)'] == '1'
    assert keys['reference dropped (non_finite)'] == '1'
    assert st.level == DiagnosticStatus.WARN and 'dropped' in st.message


def test_controller_drops_and_counts_bytes_that_are_not_its_message_type(
        lockstep_controller, paper):
    from rclpy.serialization import serialize_message
    ctl, h, odom, ref = lockstep_controller
    eta, nu = np.array([1.0, -1.0, 1.0]), np.zeros(3)
    whole = serialize_message(odometry_msg(eta, nu, 0, ENU))
    for data in (whole[:40], whole[:-8], b'\x00\x01\x00\x00' + b'\xff' * 64):
        odom.publish(data)  # rclpy publishes bytes as they are: a broken publisher's
    whole_ref = serialize_message(reference_msg(paper.reference(0.0), 0, ENU))
    ref.publish(whole_ref[:60])
    assert h.spin_until(lambda: ctl.odom_monitor.total_dropped() == 3
                        and ctl.ref_monitor.total_dropped() == 1)
    assert ctl.odom_monitor.dropped == {'malformed': 3}
    assert ctl.ref_monitor.dropped == {'malformed': 1}
    assert h.heard['wrench'] == []
    # The stream goes on: the whole messages of stamp 0 are answered.
    odom.publish(whole)
    ref.publish(whole_ref)
    assert h.spin_until(lambda: len(h.heard['wrench']) == 1)
    want = paper.controller().step(0.001, eta, nu, paper.reference(0.0))
    np.testing.assert_allclose(tau_from_wrench(h.heard['wrench'][0], ENU), want,
                               atol=1e-9)


def test_serialized_input_decodes_every_field_as_rclpy_does(paper):
    """The raw subscriptions' decoder against rclpy's own, on every hot message type."""
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    def fields(m):
        if hasattr(m, 'get_fields_and_field_types'):  # rclpy: the slots of the message
            return {k: fields(getattr(m, k)) for k in m.get_fields_and_field_types()}
        if hasattr(m, '__dataclass_fields__'):  # rosbags: the same without its constants
            return {k: fields(getattr(m, k)) for k in m.__dataclass_fields__
                    if not (k.isupper() or k.startswith('__')
                            or k == 'structure_needs_at_least_one_member')}
        if isinstance(m, (list, tuple)) or hasattr(m, 'tolist'):
            return [fields(v) for v in (m.tolist() if hasattr(m, 'tolist') else m)]
        return m
    odom = odometry_msg([1.5, -2.25, 0.3], [0.1, -0.2, 0.05], 1_234_567_890, NED,
                        covariances=(np.diag([1.0, 2.0, 3.0]),
                                     np.diag([4.0, 5.0, 6.0])))
    odom.twist.twist.linear.z = float('nan')  # kept as it is: the conversion refuses it
    messages = [odom,
                reference_msg(paper.reference(3.7), 3_700_000_000, ENU),
                wrench_msg([1e6, -2.5, 1e-9], 42, 'base_link', 'enu'),
                thrusters_msg(['bow', 'az'], [10.0, -20.0], [0.5, 0.3], 7, ENU),
                Clock(clock=ns_to_stamp(2**31 * 10**9 - 1))]
    for m in messages:
        data = serialize_message(m)
        got = SerializedInput(type(m))(data)
        # rosbags' unless rosbags refuses: rclpy's serialize_message leaves 8 bytes after a
        # JointState with an empty array of doubles (velocity), which rclpy then decodes.
        assert type(got).__module__.startswith('rosbags') != isinstance(m, JointState)
        want = deserialize_message(data, type(m))
        assert str(fields(got)) == str(fields(want))  # NaN compares equal as text
    assert SerializedInput(JointState).type_name == 'sensor_msgs/msg/JointState'
    # What the nodes make of them is the same to the last bit.
    for m, convert in ((messages[1], reference_from_msg),
                       (messages[2], tau_from_wrench)):
        data = serialize_message(m)
        ours = convert(SerializedInput(type(m))(data), ENU)
        theirs = convert(deserialize_message(data, type(m)), ENU)
        for a, b in zip(ours if isinstance(ours, tuple) else [ours],
                        theirs if isinstance(theirs, tuple) else [theirs]):
            np.testing.assert_array_equal(a, b)
    data = serialize_message(odometry_msg([1.5, -2.25, 0.3], [0.1, -0.2, 0.05], 0, NED))
    ours = state_from_odometry(SerializedInput(Odometry)(data), NED)
    theirs = state_from_odometry(deserialize_message(data, Odometry), NED)
    np.testing.assert_array_equal(np.concatenate(ours), np.concatenate(theirs))


def test_serialized_input_decodes_with_rclpy_without_rosbags(monkeypatch):
    from rclpy.serialization import serialize_message
    import marine_dp.recording.serde as serde

    def missing(*_):
        raise ImportError('No module named rosbags')
    monkeypatch.setattr(serde, 'cdr_codec', missing)
    _cdr_codec.cache_clear()
    try:
        msg = odometry_msg([1.5, -2.25, 0.3], [0.1, -0.2, 0.05], 7, NED)
        got = SerializedInput(Odometry)(serialize_message(msg))
        assert type(got) is Odometry and got == msg
    finally:
        _cdr_codec.cache_clear()  # the next use builds rosbags' again


# --- publishing serialized ----------------------------------------------------------------

FRAMES = [ENU, NED, Frames({'frame_convention': 'enu', 'world_frame_id': 'w',
                            'body_frame_id': 'hull_frame_long_name'})]
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
triples = st.lists(floats, min_size=3, max_size=3).map(np.array)
poses = st.lists(finite, min_size=3, max_size=3).map(np.array)  # yaw: sin and cos of it
stamps = st.integers(min_value=0, max_value=2**31 * 10**9 - 1)


@functools.lru_cache(maxsize=None)
def _outputs(frames):
    """(SerializedOutput, strategy of its arguments, the same message built field by field)."""
    conv, world, body = frames.convention, frames.world, frames.body
    refs = st.tuples(poses, triples, triples)
    offsets = (0, 1_000_000, 2_000_000, 3_500_000_000)
    return [
        (odometry_output(frames), st.tuples(poses, triples),
         lambda ns, a: odometry_msg(*a, ns, frames)),
        (wrench_output(body, conv), st.tuples(triples),
         lambda ns, a: wrench_msg(a[0], ns, body, conv)),
        (reference_output(frames), st.tuples(st.lists(refs, min_size=1, max_size=1)),
         lambda ns, a: reference_msg(a[0][0], ns, frames)),
        (reference_output(frames, offsets),
         st.tuples(st.lists(refs, min_size=4, max_size=4)),
         lambda ns, a: references_msg(a[0], ns, offsets, frames)),
        (vector_output(world), st.tuples(triples), lambda ns, a: _vector(ns, world, a[0])),
        (clock_output(), st.tuples(), lambda ns, a: ClockMsg(clock=ns_to_stamp(ns))),
        (array_output((('rows', 7, 21), ('columns', 3, 3))),
         st.tuples(st.lists(floats, min_size=21, max_size=21)), lambda ns, a: _array(a[0]))]


def _vector(ns, frame, xyz):
    from geometry_msgs.msg import Vector3Stamped
    m = Vector3Stamped()
    m.header.stamp, m.header.frame_id = ns_to_stamp(ns), frame
    m.vector.x, m.vector.y, m.vector.z = (float(v) for v in xyz)
    return m


def _array(values):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label='rows', size=7, stride=21),
                    MultiArrayDimension(label='columns', size=3, stride=3)]
    m.data = [float(v) for v in values]
    return m


def _same(a, b):
    """Equal messages, NaN equal to NaN (rclpy's == says NaN != NaN)."""
    return a == b or repr(a) == repr(b)


@pytest.mark.parametrize('frames', FRAMES, ids=['enu', 'ned', 'own_ids'])
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_serialized_output_is_the_message_built_field_by_field(frames, data):
    """The bytes a node publishes decode, by rclpy and by rosbags, to the slow path's message."""
    from rclpy.serialization import deserialize_message
    for out, args, slow in _outputs(frames):
        assert out.serialized, type(out.template).__name__
        ns, a = data.draw(stamps), data.draw(args)
        packed = out(None if type(out.template).__name__ == 'Float64MultiArray' else ns, *a)
        assert isinstance(packed, bytes)
        want = slow(ns, a)
        assert _same(deserialize_message(packed, type(want)), want)
        # rosbags (the nodes' decoder) reads it itself, not through rclpy's fallback
        assert type(_decoder(type(want))(packed)).__module__.startswith('rosbags')


@functools.lru_cache(maxsize=None)
def _decoder(msg_type):
    return SerializedInput(msg_type)


def test_serialized_output_falls_back_to_the_message_where_it_cannot_place_a_field():
    from std_msgs.msg import ColorRGBA  # float32 fields: no float64 marker to find
    out = SerializedOutput(ColorRGBA(), None, ('r', 'g'), list)
    assert not out.serialized
    got = out(None, [0.5, 0.25])
    assert isinstance(got, ColorRGBA) and (got.r, got.g) == (0.5, 0.25)


# --- taking serialized: by layout ----------------------------------------------------------

_ZERO = (np.zeros(3),) * 3
#: The streams read by layout: (index in _outputs, Conversion, args of a first message).
_READ = [(0, state_from_odometry, (np.zeros(3), np.zeros(3))),
         (1, tau_from_wrench, (np.zeros(3),)),
         (2, reference_points, ([_ZERO],)),
         (3, reference_points, ([_ZERO] * 4,)),
         (5, clock_stamp, ())]


def _outcome(take):
    """Return what ``take(monitor)`` makes of a message: ('ok', repr) or ('dropped', why)."""
    monitor = InputCounter('in')
    got = take(monitor)
    if got is None:
        return 'dropped', tuple(monitor.dropped)
    return 'ok', repr(got)  # NaN equal to NaN, -0.0 apart from 0.0


@functools.lru_cache(maxsize=None)
def _learned_input(frames, index):
    """Return a SerializedInput of stream ``index`` of _READ, its layout learned."""
    at, convert, first = _READ[index]
    out = _outputs(frames)[at][0]
    si = SerializedInput(type(out.template))
    extra = () if convert is clock_stamp else (frames,)
    assert si.take_stamped(InputCounter('learn'), out(5, *first), convert, *extra)[0] == 5
    assert len(si._layouts) == 1 and si.read_fast == 0
    return si, extra


@pytest.mark.parametrize('frames', FRAMES, ids=['enu', 'ned', 'own_ids'])
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_serialized_input_reads_by_layout_what_the_conversion_makes_of_the_message(frames,
                                                                                   data):
    """
    Once learned, a stream is read by its layout, and that is the conversion to the last bit.

    For random values (NaN and Inf too) and stamps, the bytes a node publishes give, read
    by layout, what the Conversion makes of rclpy's own decoding of them: the same value
    and stamp, or the same reason to drop it.  rclpy's serialization of the message gives
    the same value too (by layout, or decoded whole where its padding differs).
    """
    from rclpy.serialization import deserialize_message, serialize_message
    for index, (at, convert, _) in enumerate(_READ):
        out, args, slow = _outputs(frames)[at]
        si, extra = _learned_input(frames, index)
        ns, a = data.draw(stamps), data.draw(args)
        packed = out(ns, *a)
        want = _outcome(lambda m: m.decode(lambda msg: convert.convert(msg, extra)[:2],
                                           deserialize_message(packed, type(out.template))))
        before = si.read_fast
        got = _outcome(lambda m: si.take_stamped(m, packed, convert, *extra))
        name = type(out.template).__name__
        assert got == want, name
        assert si.read_fast == before + (want[0] == 'ok'), name  # read by layout
        theirs = _outcome(lambda m: si.take_stamped(m, serialize_message(slow(ns, a)), convert,
                                                    *extra))
        assert theirs == want, name


@pytest.mark.parametrize('frames', FRAMES[:2], ids=['enu', 'ned'])
def test_serialized_input_reads_by_layout_only_what_matches_it(frames):
    """
    Another frame id of the same length or another point count: not by layout; bad stamps.

    A layout holds the bytes of a message its Conversion accepted; a message that differs
    there is decoded whole and refused or accepted as any other, and a stamp read by layout
    is checked as a decoded one is.
    """
    import struct
    odom = odometry_output(frames)
    si = SerializedInput(Odometry)
    monitor = InputCounter('odom')
    eta, nu = np.array([1.0, 2.0, 0.5]), np.array([0.1, 0.2, 0.3])
    first = si.take_stamped(monitor, odom(1000, eta, nu), state_from_odometry, frames)
    second = si.take_stamped(monitor, odom(2000, eta, nu), state_from_odometry, frames)
    assert si.read_fast == 1 and first[0] == 1000 and second[0] == 2000
    np.testing.assert_array_equal(np.concatenate(first[1]), np.concatenate(second[1]))
    # The same bytes but one letter of the world frame id: the frame check refuses it.
    other = bytearray(odom(3000, eta, nu))
    at = other.index(frames.world.encode())
    other[at] ^= 1
    assert si.take_stamped(monitor, bytes(other), state_from_odometry, frames) is None
    assert monitor.dropped == {'frame': 1} and si.read_fast == 1
    # A nanosec of a second or more, read by layout: refused as a decoded one is.
    bad = bytearray(odom(4000, eta, nu))
    struct.pack_into('<I', bad, 8, 1_500_000_000)
    assert si.take_stamped(monitor, bytes(bad), state_from_odometry, frames) is None
    assert monitor.dropped == {'frame': 1, 'stamp_invalid': 1}
    # Another Frames object (another node's parameters): learned again, not taken as read.
    again = Frames({'frame_convention': frames.convention, 'world_frame_id': '',
                    'body_frame_id': ''})
    got = si.take_stamped(monitor, odom(5000, eta, nu), state_from_odometry, again)
    assert got[0] == 5000 and si.read_fast == 1
    # A reference of another number of points is another length: decoded whole, learned.
    refs = InputCounter('reference')
    ri = SerializedInput(MultiDOFJointTrajectory)
    zero = (np.zeros(3),) * 3
    outputs = {n: reference_output(frames, tuple(range(0, 1000 * n, 1000)))
               for n in (1, 3)}
    for n in (1, 3, 3, 1):
        points = ri.take(refs, outputs[n](7000, [zero] * n), reference_points, frames)
        assert [s for s, _ in points] == [7000 + 1000 * i for i in range(n)]
    assert ri.read_fast == 2 and not refs.dropped


def test_reference_points_reads_a_batch_and_refuses_bad_time_from_start(paper):
    refs = [paper.reference(t) for t in (1.0, 1.001, 1.002)]
    msg = references_msg(refs, 1_000_000_000, (0, 1_000_000, 2_000_000), ENU)
    got = reference_points(msg, ENU)
    assert [ns for ns, _ in got] == [1_000_000_000, 1_001_000_000, 1_002_000_000]
    for (_, ref), want in zip(got, refs):
        for a, b in zip(ref, want):
            np.testing.assert_allclose(a, b, atol=1e-12)
    with pytest.raises(InputError, match='one expected|expected one'):
        reference_from_msg(msg, ENU)
    msg.points[2].time_from_start = msg.points[1].time_from_start  # not increasing
    with pytest.raises(InputError, match='time_from_start') as info:
        reference_points(msg, ENU)
    assert info.value.reason == 'shape'
    msg.points[2].time_from_start.nanosec = 1_000_000_000  # not normalised
    with pytest.raises(InputError) as info:
        reference_points(msg, ENU)
    assert info.value.reason == 'stamp_invalid'


@pytest.mark.filterwarnings('ignore::RuntimeWarning')  # overflow on purpose
def test_controller_never_publishes_a_non_finite_wrench(lockstep_controller, paper):
    ctl, h, odom, ref = lockstep_controller
    ctl.controller.theta_hat[:] = 1e308  # estimates blown up: tau overflows to inf
    odom.publish(odometry_msg([1.0, -1.0, 1.0], [5.0, 5.0, 1.0], 0, ENU))
    ref.publish(reference_msg(paper.reference(3.0), 0, ENU))
    assert h.spin_until(lambda: len(h.heard['wrench']) == 1)
    w = h.heard['wrench'][0].wrench
    assert (w.force.x, w.force.y, w.torque.z) == (0.0, 0.0, 0.0)
    assert ctl.supervisor.counts['non_finite'] == 1 and ctl.runtime.status[0] == safety.ERROR
    np.testing.assert_array_equal(ctl.controller.theta_hat, ctl.controller.theta0)


@pytest.mark.parametrize('trigger', ['odometry', 'timer'])
def test_controller_realtime_timeouts_zero_wrench_and_recovery(
        ros_context, paper_config, harness_factory, paper, trigger):
    ctl = controller_node(ros_context, paper_config, control_period=0.01, input_timeout=0.2,
                          diagnostics_period=0.05, realtime_trigger=trigger)
    h = harness_factory(ctl)
    h.listen(WrenchStamped, 'wrench')
    h.listen(DiagnosticArray, '/diagnostics')
    odom = h.publisher(Odometry, 'odom')
    ref = h.publisher(MultiDOFJointTrajectory, 'reference')
    clock = ctl.get_clock()

    def levels():
        return [s.level for a in h.heard['/diagnostics'] for s in a.status
                if s.name == 'marine_dp: dp_controller']

    # No odometry at all: zero wrench, ERROR.
    assert h.spin_until(lambda: len(h.heard['wrench']) >= 3 and DiagnosticStatus.ERROR
                        in levels())
    assert all(m.wrench.force.x == 0.0 for m in h.heard['wrench'])
    # Odometry but never a reference: hold the first pose (WARN), a real command.
    eta = np.array([1.0, -1.0, 1.0])

    def send_odom(e):
        odom.publish(odometry_msg(e, np.zeros(3), clock.now().nanoseconds, ENU))
    send_odom(eta)
    h.spin_until(lambda: False, timeout=0.05)
    n = len(h.heard['wrench'])
    for _ in range(10):
        send_odom(eta + [0.5, 0.0, 0.0])  # pushed 0.5 m north of the held pose
        h.spin_until(lambda: False, timeout=0.02)
    assert ctl.runtime.status[0] == safety.WARN and 'holding' in ctl.runtime.status[1]
    assert h.heard['wrench'][-1].wrench.force.x < 0.0  # pushes back south
    assert len(h.heard['wrench']) > n
    # A reference arrives: tracking, OK.
    for _ in range(10):
        send_odom(eta)
        ref.publish(reference_msg(paper.reference(0.0), clock.now().nanoseconds, ENU))
        h.spin_until(lambda: False, timeout=0.02)
    assert ctl.runtime.status == (safety.OK, 'tracking')
    # Inputs stop: after the timeout, zero wrench and ERROR; then recovery.
    h.spin_until(lambda: False, timeout=0.4)
    assert ctl.runtime.status[0] == safety.ERROR and 'odometry' in ctl.runtime.status[1]
    assert h.heard['wrench'][-1].wrench.force.x == 0.0
    for _ in range(10):
        send_odom(eta)
        ref.publish(reference_msg(paper.reference(0.0), clock.now().nanoseconds, ENU))
        h.spin_until(lambda: False, timeout=0.02)
    assert ctl.runtime.status == (safety.OK, 'tracking')


def test_controller_takes_time_from_its_clock_under_use_sim_time(
        ros_context, paper_config, harness_factory, paper):
    ctl = controller_node(ros_context, paper_config, control_period=0.01, input_timeout=0.2,
                          use_sim_time=True)
    h = harness_factory(ctl)
    h.listen(WrenchStamped, 'wrench')
    clock = h.publisher(ClockMsg, '/clock')
    odom = h.publisher(Odometry, 'odom')
    ref = h.publisher(MultiDOFJointTrajectory, 'reference')
    h.wait_matched(odom)
    h.wait_matched(ref)
    h.wait_matched(clock)
    t1 = 1_000_000_000
    clock.publish(ClockMsg(clock=ns_to_stamp(t1)))
    assert h.spin_until(lambda: ctl.get_clock().now().nanoseconds == t1)
    ref.publish(reference_msg(paper.reference(1.0), t1, ENU))
    h.spin_until(lambda: ctl.runtime.latest_ref_ns is not None)
    odom.publish(odometry_msg([1.0, -1.0, 1.0], np.zeros(3), t1, ENU))
    # (Before the odometry, the watchdog may already have published a zero wrench at t1.)
    assert h.spin_until(lambda: any(stamp_to_ns(m.header.stamp) == t1
                                    and m.wrench.force.x != 0.0 for m in h.heard['wrench']))
    assert ctl.runtime.steps == 1 and ctl.runtime.status == (safety.OK, 'tracking')
    # Half a second of wall time with the simulated clock stopped: no timeout.
    h.spin_until(lambda: False, timeout=0.5)
    assert ctl.runtime.status == (safety.OK, 'tracking')
    # The simulated clock moves past the timeout: inputs are lost, zero wrench.
    clock.publish(ClockMsg(clock=ns_to_stamp(t1 + 300_000_000)))
    assert h.spin_until(lambda: ctl.runtime.status[0] == safety.ERROR)
    assert 'odometry' in ctl.runtime.status[1]
    assert h.spin_until(lambda: h.heard['wrench'][-1].wrench.force.x == 0.0)


def test_controller_waits_for_the_first_reference_then_answers_the_waiting_odometry(
        ros_context, paper_config, harness_factory, paper):
    ctl, h, odom, ref = wired_controller(ros_context, paper_config, harness_factory,
                                         control_period=0.01, input_timeout=5.0)
    stamp = ctl.get_clock().now().nanoseconds
    odom.publish(odometry_msg([1.0, -1.0, 1.0], np.zeros(3), stamp, ENU))
    assert h.spin_until(lambda: ctl.runtime.pending_odom == stamp)
    h.spin_until(lambda: False, timeout=0.2)
    # No command without a reference yet.  A timer tick the executor ran before the
    # odometry's callback found no odometry and sent the watchdog's zero wrench, stamped
    # then; that is all there may be.
    assert ctl.runtime.steps == 0
    zeros = h.heard['wrench'][:]
    assert all(tau_from_wrench(m, ENU).tolist() == [0.0, 0.0, 0.0] for m in zeros)
    ref.publish(reference_msg(paper.reference(0.0), stamp, ENU))
    assert h.spin_until(lambda: len(h.heard['wrench']) == len(zeros) + 1)
    w = h.heard['wrench'][-1]
    # The odometry that waited, stamped so (or as the last zero, if later: never backwards).
    assert stamp_to_ns(w.header.stamp) == max(
        [stamp] + [stamp_to_ns(m.header.stamp) for m in zeros])
    core = paper.supervisor()
    tau = core.step(0.01, np.array([1.0, -1.0, 1.0]), np.zeros(3), paper.reference(0.0))
    assert w.wrench.force.x == pytest.approx(kin.body_to_wire(tau, 'enu')[0], abs=1e-9)
    assert ctl.runtime.status == (safety.OK, 'tracking')


def test_controller_names_use_sim_time_when_odometry_is_on_another_clock(
        ros_context, paper_config, harness_factory):
    ctl = controller_node(ros_context, paper_config, control_period=0.01, input_timeout=0.2)
    h = harness_factory(ctl)
    h.listen(WrenchStamped, 'wrench')
    odom = h.publisher(Odometry, 'odom')
    h.wait_matched(odom)
    # Stamped 5 s: the simulator's clock, while this node runs on the wall clock.
    odom.publish(odometry_msg([1.0, -1.0, 1.0], np.zeros(3), 5_000_000_000, ENU))
    assert h.spin_until(lambda: 'use_sim_time' in ctl.runtime.status[1])
    assert ctl.runtime.status[0] == safety.ERROR
    assert all(m.wrench.force.x == 0.0 for m in h.heard['wrench'])


def test_supervisor_state_reaches_diagnostics(lockstep_controller, paper):
    ctl, h, odom, ref = lockstep_controller
    h.listen(DiagnosticArray, '/diagnostics')
    ctl.controller.theta_hat[3] = 1e6  # finite, absurd: m33 estimate
    odom.publish(odometry_msg([1.0, -1.0, 1.0], np.zeros(3), 0, ENU))
    ref.publish(reference_msg(paper.reference(0.0), 0, ENU))

    def statuses():
        return [s for a in h.heard['/diagnostics'] for s in a.status
                if s.name == 'marine_dp: dp_controller']
    assert h.spin_until(lambda: statuses())
    st = statuses()[0]
    assert st.level == DiagnosticStatus.ERROR and 'theta_hat[m33]' in st.message
    values = {kv.key: kv.value for kv in st.values}
    assert values['safety: implausible'] == '1'
    w = h.heard['wrench'][0].wrench
    assert abs(w.force.x) <= 1000.0 and abs(w.force.y) <= 2000.0  # paper.yaml's limits


def test_trajectory_on_sim_time_publishes_a_period_ahead_from_zero(
        ros_context, paper_config, harness_factory, paper):
    traj = TrajectoryNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'trajectory', publish_period=0.01, use_sim_time=True))
    h = harness_factory(traj)
    h.listen(MultiDOFJointTrajectory, 'reference')
    clock = h.publisher(ClockMsg, '/clock')
    h.wait_matched(clock, 2)  # the node's time source and its publish trigger
    for ns in (0, 5_000_000, 10_000_000, 20_000_000):
        clock.publish(ClockMsg(clock=ns_to_stamp(ns)))
        h.spin_until(lambda: False, timeout=0.05)
    assert h.spin_until(lambda: len(h.heard['reference']) >= 4)
    got = h.heard['reference']
    # One period ahead: at 0 the references of 0 and 10 ms, at 5 ms none, at 10 ms that of
    # 20 ms, at 20 ms that of 30 ms.
    stamps = [stamp_to_ns(m.header.stamp) for m in got]
    assert stamps == [0, 10_000_000, 20_000_000, 30_000_000]
    for m in got:
        t = stamp_to_ns(m.header.stamp) * 1e-9
        eta_d = reference_from_msg(m, ENU)[0]
        np.testing.assert_allclose(eta_d, paper.reference(t)[0], atol=1e-12)


def test_vessel_sim_refuses_use_sim_time_while_it_is_the_clock(ros_context, paper_config):
    with pytest.raises(ConfigError, match='vessel_sim publishes /clock') as info:
        VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
            paper_config, 'vessel_sim', use_sim_time=True))
    assert info.value.name == 'use_sim_time'


@pytest.mark.parametrize('name, value, words', [
    ('k2', [1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0], 'positive definite'),
    ('k1', [1.0, -1.0, 1.0], 'positive'),
    ('harmonics', -2, 'out of range'),
    ('psi_l', [1.0, 1.0], '3 or 3\\*harmonics'),
    ('discretisation.tau_uses', 'sometimes', 'not one of'),
    ('gamma', [1.0] * 8 + [float('nan')], 'finite'),
])
def test_controller_refuses_to_start_with_a_bad_parameter(
        ros_context, paper_config, name, value, words):
    with pytest.raises(ConfigError, match=words) as info:
        controller_node(ros_context, paper_config, **{name: value})
    assert info.value.name == name


def test_controller_refuses_bad_run_time_changes_and_keeps_running(ros_context, paper_config):
    ctl = controller_node(ros_context, paper_config, time_mode='lockstep')
    try:
        K2 = ctl.controller.gains.K2.copy()
        res = ctl.set_parameters([Parameter('k2', value=[1.0, 2.0, 0.0, 2.0, 1.0, 0.0,
                                                         0.0, 0.0, 1.0])])[0]
        assert not res.successful and res.reason.startswith('k2:')
        np.testing.assert_array_equal(ctl.controller.gains.K2, K2)
        assert ctl.get_parameter('k2').value == pytest.approx([6.0, 4.0, 4.5])
        res = ctl.set_parameters([Parameter('harmonics', value=3)])[0]
        assert not res.successful and 'read-only' in res.reason
        res = ctl.set_parameters([Parameter('k2', value=[5.0, 5.0, 5.0])])[0]
        assert res.successful
        np.testing.assert_array_equal(ctl.controller.gains.K2, np.diag([5.0, 5.0, 5.0]))
    finally:
        ctl.destroy_node()


def test_the_controller_applies_gains_only_when_one_of_its_parameters_changes(
        ros_context, paper_config):
    # rclpy declares a qos_overrides.* parameter for every publisher it makes, through the
    # set-parameters callbacks: none of them is a gain, and the start logs no 'gains updated'.
    applied = []

    class Counting(DpControllerNode):
        def _use_gains(self, merged, built):
            applied.append(sorted(merged))
            super()._use_gains(merged, built)

    ctl = Counting(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'dp_controller', time_mode='lockstep'))
    try:
        assert ctl.has_parameter('qos_overrides./wrench.publisher.depth')
        assert applied == []
        assert ctl.set_parameters([Parameter('use_sim_time', value=False)])[0].successful
        assert applied == []
        assert ctl.set_parameters([Parameter('k2', value=[5.0, 5.0, 5.0])])[0].successful
        assert len(applied) == 1
    finally:
        ctl.destroy_node()


def test_parameters_are_declared_with_descriptors(ros_context, paper_config):
    ctl = controller_node(ros_context, paper_config)
    try:
        d = ctl.describe_parameters(['harmonics', 'k1', 'input_timeout'])
        assert d[0].read_only and d[0].integer_range[0].from_value == 0
        assert 'K1' in d[1].description and not d[1].read_only
        assert d[2].floating_point_range[0].from_value == 0.0
    finally:
        ctl.destroy_node()


def test_frames_ned_convention_round_trips_on_the_wire(paper):
    eta, nu = np.array([3.0, -2.0, 0.4]), np.array([1.0, 0.2, -0.1])
    for frames in (ENU, NED):
        got = state_from_odometry(odometry_msg(eta, nu, 0, frames), frames)
        np.testing.assert_allclose(got[0], eta, atol=1e-12)
        np.testing.assert_allclose(got[1], nu, atol=1e-12)
        tau = tau_from_wrench(wrench_msg(nu, 0, frames.body, frames.convention),
                              frames)
        np.testing.assert_allclose(tau, nu)
    msg = odometry_msg(eta, nu, 0, NED)
    assert (msg.header.frame_id, msg.child_frame_id) == ('odom_ned', 'base_link_frd')
    with pytest.raises(InputError) as info:
        state_from_odometry(msg, ENU)
    assert info.value.reason == 'frame'


def test_every_params_file_key_reaches_its_node_with_its_value(ros_context, paper_config):
    # The file the offline run reads is the one the nodes read: each key of a node's
    # section is a declared parameter of that node, holding the file's value.
    sections = load_params_file(paper_config)
    for cls in (VesselSimNode, TrajectoryNode, DpControllerNode):
        node = cls(context=ros_context,
                   parameter_overrides=parameter_overrides(sections[cls.NAME]))
        try:
            for name, value in sections[cls.NAME].items():
                got = node.get_parameter(name).value
                if isinstance(value, str):
                    assert got == value, (cls.NAME, name)
                else:
                    assert list(np.atleast_1d(got)) == pytest.approx(list(np.atleast_1d(value)),
                                                                     abs=0), (cls.NAME, name)
        finally:
            node.destroy_node()
    assert Scenario.from_file(paper_config).controller_params['harmonics'] == sections[
        'dp_controller']['harmonics']


def test_fourier_weights_label_names_only_the_rows_there_are():
    from marine_dp.ros.dp_controller_node import weights_row_label
    assert weights_row_label(0) == 'row: E(3)'  # no empty range D_1..D_0
    assert weights_row_label(1) == 'row: E(3) D_1(3) F_1(3)'
    assert weights_row_label(5) == 'row: E(3) D_1..D_5(3 each) F_1..F_5(3 each)'


def test_vessel_sim_publishes_sensors_truth_and_environment_on_standard_messages(
        ros_context, paper_config, harness_factory):
    # CyberShip II in the calm sea with noisy sensors, in lockstep: what each topic carries.
    import os
    from geometry_msgs.msg import PointStamped, PoseWithCovarianceStamped, Vector3Stamped
    from sensor_msgs.msg import Imu
    cs2 = load_params_file(os.path.join(os.path.dirname(paper_config), 'vessels',
                                        'cybership2.yaml'))['vessel_sim']
    sim = VesselSimNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'vessel_sim', **cs2, time_mode='lockstep',
        **{'environment.sea_state': 'calm', 'sensors.enabled': True,
           'sensors.gnss.rate': 10.0, 'sensors.gnss.sigma': 0.02,
           'sensors.compass.rate': 100.0, 'sensors.compass.sigma': 0.001,
           'sensors.gyro.enabled': True, 'sensors.gyro.sigma': 0.0005,
           'disturbance_decimation': 1}))
    h = harness_factory(sim)
    for msg_type, topic in ((Odometry, 'odom'), (Odometry, 'ground_truth/odom'),
                            (PoseWithCovarianceStamped, 'sensors/gnss'), (Imu, 'sensors/imu'),
                            (WrenchStamped, 'environment/wind'),
                            (WrenchStamped, 'environment/wave_drift'),
                            (WrenchStamped, 'environment/current_force'),
                            (Vector3Stamped, 'environment/current'),
                            (PointStamped, 'environment/wave_elevation')):
        h.listen(msg_type, topic)
    wrench = h.publisher(WrenchStamped, 'wrench')
    for k in range(11):  # answer eleven steps of 10 ms
        assert h.spin_until(lambda: len(h.heard['odom']) == k + 1)
        wrench.publish(wrench_msg(np.zeros(3), k * 10_000_000, 'base_link', 'enu'))
    assert h.spin_until(lambda: len(h.heard['sensors/gnss']) == 2)  # at 0 and 100 ms
    gnss = h.heard['sensors/gnss']
    assert [stamp_to_ns(m.header.stamp) for m in gnss] == [0, 100_000_000]
    assert gnss[0].header.frame_id == 'odom'
    assert gnss[0].pose.covariance[0] == pytest.approx(0.02 ** 2)
    assert gnss[0].pose.covariance[35] == UNMEASURED_VARIANCE
    truth = h.heard['ground_truth/odom'][0]
    assert abs(gnss[0].pose.pose.position.x - truth.pose.pose.position.x) < 0.2
    imu = h.heard['sensors/imu']
    assert len(imu) >= 10 and imu[0].orientation_covariance[8] == pytest.approx(0.001 ** 2)
    assert imu[0].angular_velocity_covariance[8] == pytest.approx(0.0005 ** 2)
    assert imu[0].linear_acceleration_covariance[0] == -1.0  # not measured
    wind = h.heard['environment/wind'][0].wrench.force
    assert math.isfinite(wind.x) and (wind.x, wind.y) != (0.0, 0.0)
    assert math.isfinite(h.heard['environment/wave_elevation'][0].point.z)
    assert h.heard['environment/current'][0].header.frame_id == 'odom'
    force = h.heard['environment/current_force'][-1].wrench.force
    assert math.isfinite(force.x) and (force.x, force.y) != (0.0, 0.0)


def test_sensor_messages_carry_the_axes_variances_in_the_wire_frame():
    from marine_dp.core.sensors import Measurement
    m = Measurement('gnss', 0.0, (10.0, 20.0), (1.0, 4.0))  # NED: north 10 m (var 1)
    enu = gnss_msg(m, 0, ENU)
    assert (enu.pose.pose.position.x, enu.pose.pose.position.y) == (20.0, 10.0)
    assert (enu.pose.covariance[0], enu.pose.covariance[7]) == (4.0, 1.0)
    ned = gnss_msg(m, 0, NED)
    assert (ned.pose.covariance[0], ned.pose.covariance[7]) == (1.0, 4.0)
    imu = imu_msg(Measurement('compass', 0.0, (0.3,), (0.01,), 0.1, 0.0004), 0, ENU)
    yaw = kin.yaw_from_quaternion(imu.orientation.x, imu.orientation.y, imu.orientation.z,
                                  imu.orientation.w)
    assert yaw == pytest.approx(math.pi / 2 - 0.3)  # NED heading 0.3 as ENU yaw
    assert imu.angular_velocity.z == pytest.approx(-0.1)  # FRD r to FLU
    assert imu.orientation_covariance[8] == 0.01 and imu.angular_velocity_covariance[8] == 0.0004


def test_thrust_allocator_node_answers_wrenches_with_thruster_commands(
        ros_context, paper_config, harness_factory):
    import os
    from marine_dp.ros.thrust_allocator_node import ThrustAllocatorNode
    from sensor_msgs.msg import JointState
    supply = os.path.join(os.path.dirname(paper_config), 'vessels', 'supply_vessel.yaml')
    node = ThrustAllocatorNode(context=ros_context, parameter_overrides=parameter_overrides(
        load_params_file(supply)['thrust_allocator']))
    h = harness_factory(node)
    h.listen(JointState, 'thrusters/command')
    h.listen(WrenchStamped, 'wrench/achieved')
    h.listen(DiagnosticArray, '/diagnostics')
    wrench = h.publisher(WrenchStamped, 'wrench')
    h.wait_matched(wrench)
    bad = wrench_msg(np.zeros(3), 1, 'base_link', 'enu')
    bad.wrench.force.x = float('nan')
    wrench.publish(bad)  # dropped and counted, never a non-finite command
    # FRD: ahead, to starboard, turning to starboard; more than the thrust rates give in
    # the first 0.1 s (the mains 79.9 kN each, the tunnels 20 kN)
    tau = np.array([3e5, 1.5e5, 3e6])
    for k in range(20):  # 0.1 s steps: the thrust rate limits need a few from zero
        wrench.publish(wrench_msg(tau, (k + 1) * 100_000_000, 'base_link', 'enu'))
    assert h.spin_until(lambda: len(h.heard['thrusters/command']) == 20
                        and len(h.heard['wrench/achieved']) == 20)
    cmd = h.heard['thrusters/command'][-1]
    assert cmd.name == ['bow_1', 'bow_2', 'stern_1', 'stern_2', 'main_starboard', 'main_port']
    assert stamp_to_ns(cmd.header.stamp) == 2_000_000_000
    assert all(math.isfinite(f) for f in cmd.effort)
    # The achieved wrench is supply.py's T times the commanded thrusts, and reaches tau.
    T = np.array([[0, 0, 0, 0, 1, 1], [1, 1, 1, 1, 0, 0], [30, 22, -22, -30, -8, 8]])
    got = tau_from_wrench(h.heard['wrench/achieved'][-1], ENU)
    np.testing.assert_allclose(got, T @ np.array(cmd.effort), rtol=1e-9)
    np.testing.assert_allclose(got, tau, rtol=1e-6)
    first = tau_from_wrench(h.heard['wrench/achieved'][0], ENU)
    assert np.linalg.norm(first - tau) > 1e3  # the first step was rate-limited
    assert h.spin_until(lambda: any(
        kv.key == 'wrench dropped (non_finite)' and kv.value == '1'
        for a in h.heard['/diagnostics'] for s in a.status for kv in s.values), timeout=3.0)


def test_thruster_commands_round_trip_and_bad_ones_name_the_reason():
    names = ['bow', 'az']
    msg = thrusters_msg(names, [10.0, 20.0], [0.5 * math.pi, 0.3], 7, ENU)
    assert list(msg.position) == pytest.approx([-0.5 * math.pi, -0.3])  # FLU turns to port
    thrusts, angles = thrusters_from_msg(msg, names, ENU)
    assert thrusts == [10.0, 20.0] and angles == pytest.approx([0.5 * math.pi, 0.3])
    for bad, reason in ((thrusters_msg(['az', 'bow'], [1.0, 1.0], [0.0, 0.0], 7, ENU),
                         'names'),
                        (thrusters_msg(names, [float('nan'), 1.0], [0.0, 0.0], 7, ENU),
                         'non_finite')):
        with pytest.raises(InputError) as info:
            thrusters_from_msg(bad, names, ENU)
        assert info.value.reason == reason


def test_a_thruster_failure_needs_thruster_input(paper_config):
    from marine_dp.runtime.simulator import SimulatorRuntime
    from marine_dp.config.schema import validate
    values = {**load_params_file(paper_config)['vessel_sim'], 'thrusters.failure': 'bow'}
    with pytest.raises(ConfigError) as info:
        SimulatorRuntime(validate('vessel_sim', values))
    assert info.value.name == 'thrusters.failure'


def clock_subscriptions(node):
    """Return how many /clock subscriptions ``node`` itself holds (not the domain's graph)."""
    return sum(1 for s in node.subscriptions if s.topic_name == '/clock')


def test_a_lockstep_node_runs_on_the_stamps_with_use_sim_time_off(ros_context, paper_config):
    # paper.yaml puts the node on /clock for real time; in lockstep the stamps are its time,
    # and rclpy's /clock subscription would cost a callback a step: it is turned off.
    node = DpControllerNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'dp_controller', use_sim_time=True, time_mode='lockstep'))
    try:
        assert node.get_parameter('use_sim_time').value is False
        assert clock_subscriptions(node) == 0
    finally:
        node.destroy_node()
    node = DpControllerNode(context=ros_context, parameter_overrides=node_overrides(
        paper_config, 'dp_controller', use_sim_time=True))
    try:
        assert node.get_parameter('use_sim_time').value is True  # real time: as given
        assert clock_subscriptions(node) == 1
    finally:
        node.destroy_node()
