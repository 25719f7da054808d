# Copyright 2026 marine_dp authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The ``recorder`` node: topics to a rosbag2 MCAP bag, serialized CDR, never deserialised.

The package's own topics (``odom``, ``reference``, ``wrench``, ``disturbance``, the
controller's tuning topics), ``/clock`` and ``/diagnostics`` are subscribed at start
(their types are known), so a lockstep run can wait for the recorder before its first
step; other topics (``topics`` or ``all_topics``) are found by discovery.  The log
time of a message is its receive time on the node clock (simulation time under
``use_sim_time``); its publish time is the DDS source timestamp.  SIGINT and SIGTERM
close the bag; a write error (full disk) stops the node with the reason.  While it records
``/clock`` or a stamped topic of ``wait_for_publishers`` it publishes its progress on
``recorder_progress`` (std_msgs/Header: the stamp through which those it records are all
written, -1 ns before the first step; frame_id :func:`progress_id`), every PROGRESS_EVERY
clocks and within PROGRESS_FLUSH wall seconds of a change: a lockstep ``vessel_sim`` in
another process waits for it (``recorder_window``), and so does a lockstep replay
(``marine_dp_player --lockstep``), so the recorder is never so far behind that its history
overflows.  The first report (-1 ns) goes out once the recorder is connected: each
recorded topic of ``wait_for_publishers`` and of ``wait_for_matched`` (``[reference]`` for a
loop with a trajectory) has a matched publisher and every publisher the graph shows on a
recorded topic is matched, so a simulator that waits for it does not start while a message
of the loop could still pass the recorder by.  The progress stays -1 until a message of
each topic of ``wait_for_publishers`` is written: the simulator holds
its second step, and sends the first again, until the recorder has the whole first step
(a publisher's side of a match is not in the recorder's graph).  With
``max_bag_size`` or ``max_bag_duration`` the bag is split into ``<name>_<i>.mcap`` files as
rosbag2 splits, metadata.yaml rewritten at every split.
"""

import importlib
import itertools
import os
import socket

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from marine_dp.ros.parameters import declare_schema
from marine_dp.ros.qos import PROGRESS_QOS, RECORDER_PROGRESS_TOPIC, SIMULATION_DONE_TOPIC
from marine_dp.ros.runner import run_node
from marine_dp.ros.stamps import ns_to_stamp
from marine_dp.runtime.inputs import (DISTURBANCE_TOPIC, FEEDFORWARD_TOPIC, GNSS_TOPIC,
                                      GROUND_TRUTH_TOPIC, IMU_TOPIC, ODOM_TOPIC, REFERENCE_TOPIC,
                                      SENSOR_STEP_TOPIC, VELOCITY_TOPIC, WAVE_TOPIC, WIND_TOPIC,
                                      WRENCH_TOPIC)
from marine_dp.recording.errors import BagError
from marine_dp.recording.metadata import INFINITE, qos_profile
from marine_dp.recording.writer import BagWriter, default_bag_name
from marine_dp.recording.replay import header_stamp_ns
from marine_dp.ros.endpoints import CheckedEndpoints

#: Progress goes out after this many /clock messages written ...
PROGRESS_EVERY = 20
#: ... and after this many wall seconds if a /clock was written since the last report.
PROGRESS_FLUSH = 0.02
#: Wall seconds without being connected after which the recorder says what it waits for.
CONNECT_WARN = 5.0

_RECORDERS = itertools.count(1)  # recorders made in this process


def progress_id(name):
    """
    Return a recorder's name on ``recorder_progress``: node name, host, pid and a count.

    A simulator tells recorders apart by it: two of one node name (two hosts, or a second
    ``marine_dp_recorder`` not renamed) are two, each waited for.
    """
    return f'{name} ({socket.gethostname()} pid {os.getpid()}.{next(_RECORDERS)})'


#: What the package publishes, with types: recorded by default.
PACKAGE_TOPICS = {
    ODOM_TOPIC: 'nav_msgs/msg/Odometry',
    REFERENCE_TOPIC: 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    WRENCH_TOPIC: 'geometry_msgs/msg/WrenchStamped',
    DISTURBANCE_TOPIC: 'geometry_msgs/msg/WrenchStamped',
    'dp_controller/z1': 'geometry_msgs/msg/Vector3Stamped',
    'dp_controller/z2': 'geometry_msgs/msg/Vector3Stamped',
    'dp_controller/disturbance_estimate': 'geometry_msgs/msg/WrenchStamped',
    'dp_controller/theta_hat': 'std_msgs/msg/Float64MultiArray',
    'dp_controller/fourier_weights': 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    SIMULATION_DONE_TOPIC: 'std_msgs/msg/Empty',
    GROUND_TRUTH_TOPIC: 'nav_msgs/msg/Odometry',
    'thrusters/command': 'sensor_msgs/msg/JointState',
    'wrench/achieved': 'geometry_msgs/msg/WrenchStamped',
    'thrusters/state': 'sensor_msgs/msg/JointState',
    'wrench/applied': 'geometry_msgs/msg/WrenchStamped',
    GNSS_TOPIC: 'geometry_msgs/msg/PoseWithCovarianceStamped',
    IMU_TOPIC: 'sensor_msgs/msg/Imu',
    VELOCITY_TOPIC: 'geometry_msgs/msg/TwistWithCovarianceStamped',
    WAVE_TOPIC: 'geometry_msgs/msg/PointStamped',
    WIND_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    FEEDFORWARD_TOPIC: 'geometry_msgs/msg/WrenchStamped',
    SENSOR_STEP_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    'environment/wind': 'geometry_msgs/msg/WrenchStamped',
    'environment/wave_drift': 'geometry_msgs/msg/WrenchStamped',
    'environment/current_force': 'geometry_msgs/msg/WrenchStamped',
    'environment/current': 'geometry_msgs/msg/Vector3Stamped',
    'environment/wave_elevation': 'geometry_msgs/msg/PointStamped',
}


def stamped(type_name):
    """Return True if messages of ``type_name`` start with a stamp (a Header, or a Time)."""
    fields = message_class(type_name).get_fields_and_field_types()
    first = next(iter(fields.values()), '')
    return first in ('std_msgs/Header', 'builtin_interfaces/Time')


def message_class(type_name):
    """Import the Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _duration(d):
    ns = d.nanoseconds
    if ns >= 9223372036854775807 or ns < 0:
        return dict(INFINITE)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def offered_profile(qos):
    """Serialise an rclpy QoSProfile as rosbag2 version 9 does."""
    def name(policy):
        return policy.name.lower()
    return qos_profile(reliability=name(qos.reliability), durability=name(qos.durability),
                       history=name(qos.history), depth=qos.depth,
                       deadline=_duration(qos.deadline), lifespan=_duration(qos.lifespan),
                       liveliness=name(qos.liveliness),
                       lease=_duration(qos.liveliness_lease_duration),
                       avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


class RecorderNode(CheckedEndpoints, Node):
    """Record topics into a bag; see the module docstring."""

    NAME = 'recorder'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.params = declare_schema(self, 'recorder')
        p = self.params
        output = p['output'] or os.path.join('runs', default_bag_name())
        self.writer = BagWriter(output, compression=p['compression'],
                                chunk_size=p['chunk_size'], max_bag_size=p['max_bag_size'],
                                max_bag_duration=p['max_bag_duration'])
        self.bag_path = self.writer.directory
        self.received = {}
        self.subscriptions_by_topic = {}
        wanted = [t for t in p['topics'] if t] or list(PACKAGE_TOPICS)
        self.wanted = {self.resolve_topic_name(t): t for t in wanted}
        # The topics whose publishers the first report waits for: those recorded.
        listed = {self.resolve_topic_name(t) for t in p['wait_for_publishers'] if t}
        self.waits_for = sorted(t for t in listed
                                if t in self.wanted or p['all_topics'])
        # The topics whose publisher the first report also waits for, without stepping.
        also = {self.resolve_topic_name(t) for t in p['wait_for_matched'] if t}
        self.match_first = sorted(set(self.waits_for) | {
            t for t in also if t in self.wanted or p['all_topics']})
        # The progress is the stamp through which /clock and every stamped topic of
        # wait_for_publishers (the loop's: odom, wrench) are written (:meth:`progress_ns`).
        self._stepped = set(self.waits_for) | {'/clock'}
        self.written_ns = {}     # stepped topic -> the stamp of its last message written
        # By resolved name: topics:=[/wrench] is the package's wrench, typed at start too.
        known = {self.resolve_topic_name(t): type_name for t, type_name in PACKAGE_TOPICS.items()}
        for resolved in self.wanted:
            type_name = known.get(resolved)
            if type_name is not None:
                self.subscribe(resolved, type_name)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p['discovery_period'], self.discover, clock=self._wall)
        self.progress_pub = None
        self.progress_id = progress_id(self.get_fully_qualified_name())
        self._clocks_unreported = 0
        self._reported_ns = None  # the progress last published
        self.connected = False   # the first report has gone out
        self.unwritten = set(self.waits_for)  # no message written yet: progress stays -1
        self._waiting_since = self._wall.now().nanoseconds
        self._said_waiting = False
        # The progress of a recorder of the loop: /clock or a stamped topic of
        # wait_for_publishers (a replay's recorder of the wrenches alone: the player waits).
        if p['publish_progress'] and self.written_ns:
            self.progress_pub = self.create_publisher(Header, RECORDER_PROGRESS_TOPIC,
                                                      PROGRESS_QOS)
            self.create_timer(PROGRESS_FLUSH, self.flush_progress, clock=self._wall)
        self.get_logger().info(f'recording to {self.bag_path}')

    def subscribe(self, topic, type_name, reliable=True, transient_local=False):
        """Subscribe raw to ``topic``; its channel is registered at the first message."""
        qos = QoSProfile(depth=self.params['qos_depth'], history=HistoryPolicy.KEEP_LAST,
                         reliability=(ReliabilityPolicy.RELIABLE if reliable
                                      else ReliabilityPolicy.BEST_EFFORT),
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                                     else DurabilityPolicy.VOLATILE))
        self.received[topic] = 0
        if topic in self._stepped and stamped(type_name):
            self.written_ns[topic] = -1
        if self.params['source_timestamps']:
            def callback(data, info):
                self.on_message(topic, type_name, data, info)
        else:
            def callback(data):
                self.on_message(topic, type_name, data, {})
        self.subscriptions_by_topic[topic] = self.create_subscription(
            message_class(type_name), topic, callback, qos, raw=True)

    def discover(self):
        """Subscribe to wanted (or, with all_topics, any) topics that have appeared."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or not types:
                continue
            if topic not in self.wanted and not self.params['all_topics']:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for i in infos)
            self.subscribe(topic, types[0], reliable, latched)

    def on_message(self, topic, type_name, data, info):
        """Write one serialized message with its receive time on the node clock."""
        now = self.get_clock().now().nanoseconds
        if topic not in self.writer.topics:
            infos = self.get_publishers_info_by_topic(topic)
            offered = [offered_profile(i.qos_profile) for i in infos]
            tth = str(infos[0].topic_type_hash) if infos else None
            self.writer.add_topic(topic, type_name, offered, tth or None)
        self.writer.write(topic, data, now, info.get('source_timestamp') or now,
                          info.get('publication_sequence_number') or 0)
        self.received[topic] += 1
        if self.progress_pub is None:
            return
        if topic in self.written_ns:
            try:
                self.written_ns[topic] = header_stamp_ns(data)  # Clock starts as a Header does
            except ValueError:
                pass  # too short to hold a stamp: written, but no progress from it
        if topic == '/clock':
            self.connected = True  # the run has started: its simulator waits for reports
            self._clocks_unreported += 1
        if self.unwritten and topic in self.unwritten:
            self.unwritten.discard(topic)
            if not self.unwritten:  # the first step is whole: say so at once
                self.publish_progress()
                return
        if self._clocks_unreported >= PROGRESS_EVERY:
            self.publish_progress()

    def progress_ns(self):
        """
        Return the stamp (ns) through which the loop is written, or -1 before the first step.

        The least of the last stamps written of /clock and of each stamped topic of
        ``wait_for_publishers``: in lockstep the wrench of a step comes after its /clock, and
        a recorder that has the last /clock may still wait for the wrenches before it (a
        reliable stream delivers in order: one datagram lost to a busy reader holds back
        every later one until its repair).  The simulator ends the run only on this.
        """
        if self.unwritten or not self.written_ns:
            return -1
        return min(self.written_ns.values())

    def publish_progress(self):
        """Publish :meth:`progress_ns` on recorder_progress."""
        ns = self.progress_ns()
        self.progress_pub.publish(Header(stamp=ns_to_stamp(ns),
                                         frame_id=self.progress_id))
        self._clocks_unreported = 0
        self._reported_ns = ns

    def flush_progress(self):
        """
        Publish the progress if a /clock was written since the last report (the timer).

        Before the first report: publish it (-1 ns) once :meth:`unmatched` finds nothing,
        and say what is missing after CONNECT_WARN s.
        """
        if not self.connected:
            missing = self.unmatched(self.match_first)
            if not missing:
                self.connected = True
                self.get_logger().info('connected (every publisher of a recorded topic '
                                       'matched): a lockstep vessel_sim may start')
                self.publish_progress()
            elif (not self._said_waiting
                  and self._wall.now().nanoseconds - self._waiting_since > CONNECT_WARN * 1e9):
                self._said_waiting = True
                self.get_logger().warn(
                    f'not connected after {CONNECT_WARN:g} s, so a lockstep vessel_sim waits: '
                    f'{"; ".join(missing)} (wait_for_publishers: {self.waits_for}, '
                    f'wait_for_matched: {self.match_first})')
            return
        if self.progress_ns() != self._reported_ns:
            self.publish_progress()

    def unmatched(self, required=()):
        """
        Return what the recorder still waits for before it can record the loop, as text.

        Every subscription has matched every publisher the graph shows that it can match,
        and each topic of ``required`` (resolved names) has matched at least one.
        """
        missing = []
        for topic, s in self.subscriptions_by_topic.items():
            peers = self.compatible_peers('subscription', topic)
            matched = s.get_publisher_count()
            if peers is None:
                missing.append(f'{topic}: the subscription is not in the graph yet')
            elif matched < peers:
                missing.append(f'{topic}: {matched} of {peers} publishers matched')
            elif topic in required and matched == 0:
                missing.append(f'{topic}: no publisher')
        missing += [f'{t}: no publisher' for t in required
                    if t not in self.subscriptions_by_topic]
        return missing

    def ready(self):
        """Return True when every subscription has matched every publisher it can match."""
        return not self.unmatched()

    def close(self):
        """Close the bag (metadata record, summary, metadata.yaml)."""
        if not self.writer.closed:
            self.writer.close()
            text = f'closed {self.bag_path}: {self.writer.message_count()} messages'
            if self.context.ok():
                self.get_logger().info(text)
            else:  # after a signal: rosout is gone with the context
                print(f'[{self.get_name()}] {text}', flush=True)


def main(args=None):
    """Run the recorder until SIGINT or SIGTERM; a write error stops it with the reason."""
    return run_node(RecorderNode, args, start_errors=(BagError,),
                    stop_errors=(BagError,), close=RecorderNode.close)


if __name__ == '__main__':
    raise SystemExit(main())
