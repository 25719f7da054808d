"""Recording to rosbag2 MCAP, replay, repair and report: checked with independent readers."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import WrenchStamped
from marine_dp.recording.replay import stamp_to_ns
from marine_dp.ros.qos import PROGRESS_QOS, RECORDER_PROGRESS_TOPIC, STREAM_QOS
from marine_dp.ros.stamps import ns_to_stamp
from marine_dp.recording.errors import BagError
from marine_dp.recording.metadata import qos_profile
from marine_dp.recording.reader import open_bag
from marine_dp.recording.repair import repair
from marine_dp.recording.writer import BagWriter
from marine_dp.ros.bringup import lockstep_overrides, make_executor, parameter_overrides, run_loop
from marine_dp.ros.player_node import PlayerNode, schedule
from marine_dp.ros.recorder_node import PACKAGE_TOPICS, RecorderNode
from marine_dp.recording.report import Run, write_report
from marine_dp.config.files import load_params_file
from marine_dp.core.simulation import metrics, SampledLoop
import numpy as np
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
import yaml

ROOT = os.path.join(os.path.dirname(__file__), '..')
#: A listener deep enough for the player's bursts (keep-last histories drop the oldest).
DEEP_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def count_publishes(nodes, counts=None):
    """Wrap every publisher of ``nodes`` so that publishes are counted by topic."""
    counts = {} if counts is None else counts
    for node in nodes:
        for pub in node.publishers:
            topic = pub.topic_name
            counts.setdefault(topic, 0)
            real = pub.publish

            def counted(msg, _real=real, _topic=topic):
                counts[_topic] += 1
                _real(msg)
            pub.publish = counted
    return counts


def recorded_lockstep(ctx, paper_config, bag, duration, overrides=None, count=False,
                      extra=()):
    """Record a lockstep run in-process in ``ctx``; return (bag path, publisher-side counts)."""
    rec = RecorderNode(context=ctx, parameter_overrides=parameter_overrides(
        {'output': str(bag), 'use_sim_time': True, 'source_timestamps': False}))
    counts = {}
    try:
        from marine_dp.ros import bringup
        real_build = bringup.build_nodes

        def build_and_count(*args, **kwargs):
            nodes = real_build(*args, **kwargs)
            if count:
                count_publishes(nodes, counts)
            return nodes
        bringup.build_nodes = build_and_count
        try:
            nodes, finished = run_loop(ctx, paper_config, lockstep_overrides(duration, overrides),
                                       'events', [rec, *extra], timeout_s=300)
        finally:
            bringup.build_nodes = real_build
        assert finished
        for n in nodes:
            n.destroy_node()
    finally:
        rec.close()
        rec.destroy_node()
    return rec.bag_path, counts


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory, module_ros_contexts):
    """One recorded 2 s lockstep run of the paper's scenario, with publish counts."""
    config = os.path.join(ROOT, 'config', 'paper.yaml')
    return recorded_lockstep(module_ros_contexts(), config,
                             tmp_path_factory.mktemp('bags') / 'run', 2.0, count=True)


# --- the format --------------------------------------------------------------------------

def test_bag_is_rosbag2_jazzy_mcap(lockstep_bag):
    path, _ = lockstep_bag
    files = sorted(os.listdir(path))
    assert files == ['metadata.yaml', 'run_0.mcap']
    meta = yaml.safe_load(Path(path, 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    for key in ('version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                'topics_with_message_count', 'compression_format', 'compression_mode',
                'relative_file_paths', 'files', 'custom_data', 'ros_distro'):
        assert key in meta, key
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['ros_distro'] == 'jazzy' and meta['relative_file_paths'] == ['run_0.mcap']
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    odom = topics['/odom']['topic_metadata']
    assert odom['type'] == 'nav_msgs/msg/Odometry' and odom['serialization_format'] == 'cdr'
    assert odom['type_description_hash'].startswith('RIHS01_')
    qos = odom['offered_qos_profiles'][0]
    assert qos['reliability'] == 'reliable' and qos['durability'] == 'volatile'
    assert qos['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    # The MCAP side, read with mcap's own reader.
    from mcap.reader import make_reader
    with open(Path(path, 'run_0.mcap'), 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
    schemas = {s.name: s for s in summary.schemas.values()}
    odom_schema = schemas['nav_msgs/msg/Odometry']
    assert odom_schema.encoding == 'ros2msg'
    text = odom_schema.data.decode()
    assert '\n' + '=' * 80 + '\nMSG: geometry_msgs/PoseWithCovariance\n' in text
    assert 'MSG: std_msgs/Header' in text and 'MSG: builtin_interfaces/Time' in text
    ch = next(c for c in summary.channels.values() if c.topic == '/odom')
    assert ch.message_encoding == 'cdr'
    assert yaml.safe_load(ch.metadata['offered_qos_profiles'])[0]['history'] in (
        'keep_last', 'unknown')
    assert ch.metadata['topic_type_hash'] == odom['type_description_hash']
    rosbag2 = [r for r in records if r.name == 'rosbag2']
    assert len(rosbag2) == 1
    assert yaml.safe_load(rosbag2[0].metadata['serialized_metadata']) == meta


def test_type_hash_is_what_rclpy_reports(lockstep_bag, ros_context):
    from nav_msgs.msg import Odometry
    path, _ = lockstep_bag
    meta = yaml.safe_load(Path(path, 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in meta['topics_with_message_count']}
    node = rclpy.create_node('hash_probe', context=ros_context)
    try:
        node.create_publisher(Odometry, 'probe_odom', 10)
        info = node.get_publishers_info_by_topic('/probe_odom')[0]
        assert str(info.topic_type_hash) == hashes['/odom']
    finally:
        node.destroy_node()


def test_independent_readers_decode_every_message(lockstep_bag):
    path, _ = lockstep_bag
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(path)]) as reader:
        n = 0
        rosbags_wrench = []
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            n += 1
            if conn.topic == '/wrench':
                rosbags_wrench.append((msg.header.stamp.sec, msg.header.stamp.nanosec,
                                       msg.wrench.force.x, msg.wrench.torque.z))
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert n == sum(counts.values()) and len(rosbags_wrench) == 2000
    # mcap_ros2 decodes with the bag's own ros2msg schemas (not a built-in type store).
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    k = 0
    with open(Path(path, 'run_0.mcap'), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        mcap_wrench = []
        for _, channel, _, decoded in reader.iter_decoded_messages():
            k += 1
            if channel.topic == '/odom':
                odom = decoded
            elif channel.topic == '/wrench':
                mcap_wrench.append((decoded.header.stamp.sec, decoded.header.stamp.nanosec,
                                    decoded.wrench.force.x, decoded.wrench.torque.z))
    assert k == n
    assert odom.child_frame_id == 'base_link'
    # The two independent readers decode the same values (rosbags' type store, and mcap_ros2
    # with the bag's own schemas), and they are the lockstep run's: stamps 0, 1, 2 ... ms.
    assert rosbags_wrench == mcap_wrench
    assert [sec * 10**9 + ns for sec, ns, _, _ in mcap_wrench] == [k * 10**6 for k in range(2000)]


def _plain(value):
    """Return a decoded message (either reader's) as nested lists, dicts, numbers, strings."""
    import dataclasses
    if isinstance(value, (bytes, bytearray)):  # mcap_ros2's byte (rosbags: an int), uint8[]
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (str, bool, int, float, np.integer, np.floating)):
        return value.item() if isinstance(value, np.generic) else value
    if dataclasses.is_dataclass(value):  # rosbags
        names = [f.name for f in dataclasses.fields(value)]
    else:
        names = value.__slots__
    # Not message data: constants (UPPER_CASE in ROS IDL; rosbags has them as fields) and
    # the placeholder member rosidl gives an empty message (rosbags shows it).
    return {f: _plain(getattr(value, f)) for f in names
            if not (f.startswith('_') or f.isupper()
                    or f == 'structure_needs_at_least_one_member')}


def _mcap_ros2_messages(bag):
    from mcap_ros2.decoder import DecoderFactory
    factory, decoders = DecoderFactory(), {}
    for m in bag.messages():
        dec = decoders.setdefault(m.topic, factory.decoder_for('cdr', m.schema))
        yield m, dec(m.data)


@pytest.mark.parametrize('fallback', [False, True], ids=['rosbags', 'mcap_ros2_fallback'])
def test_bag_decoded_gives_every_field_as_mcap_ros2_decodes_it(lockstep_bag, monkeypatch,
                                                               fallback):
    # Bag.decoded (what the report reads with): rosbags' decoder on a type store built from
    # the bag's own definitions; with a definition rosbags cannot parse, mcap_ros2's.  Every
    # field of every message (every type the loop records, /diagnostics' strings and byte
    # level included) against mcap_ros2 reading the same bag.
    path, _ = lockstep_bag
    if fallback:
        import rosbags.typesys

        def refuse(text, name):
            raise rosbags.typesys.TypesysError(f'refused {name}')
        monkeypatch.setattr(rosbags.typesys, 'get_types_from_msg', refuse)
    bag = open_bag(path)
    ours = list(bag.decoded())
    theirs = list(_mcap_ros2_messages(bag))
    assert len(ours) == len(theirs) == bag.statistics.message_count
    assert {type(msg).__module__.split('.')[0] for _, msg in ours} == (
        {'mcap_ros2'} if fallback else {'rosbags'})
    for (m, msg), (m2, msg2) in zip(ours, theirs):
        assert (m.topic, m.log_time) == (m2.topic, m2.log_time)
        assert _plain(msg) == _plain(msg2), m.topic
    topics = {m.topic for m, _ in ours}
    assert {'/odom', '/wrench', '/reference', '/clock', '/diagnostics'} <= topics
    # Only the topics asked for are decoded.
    assert {m.topic for m, _ in bag.decoded(['/wrench'])} == {'/wrench'}


def test_bag_decoded_reads_a_message_with_bytes_after_its_end(tmp_path):
    # rclpy's serialize_message leaves 8 bytes after a JointState with an empty array of
    # doubles; rosbags refuses more than 3, so that message is mcap_ros2's to decode.
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    msg = JointState(name=['bow', 'az'], position=[-0.5, -0.3], effort=[10.0, -20.0])
    data = serialize_message(msg)
    w = BagWriter(str(tmp_path / 'bag'))
    w.add_topic('/thrusters', 'sensor_msgs/msg/JointState')
    w.write('/thrusters', data, 1)
    w.write('/thrusters', data[:-8], 2)  # what DDS delivers: the message's own length
    w.close()
    got = [m for _, m in open_bag(str(tmp_path / 'bag')).decoded()]
    assert [type(m).__module__.split('.')[0] for m in got] == ['mcap_ros2', 'rosbags']
    for m in got:
        assert (list(m.name), list(m.position), list(m.velocity), list(m.effort)) == (
            ['bow', 'az'], [-0.5, -0.3], [], [10.0, -20.0])


@pytest.mark.parametrize('chunk_size', [1 << 20, 2000, 64])
def test_bag_messages_come_in_mcaps_log_time_order(tmp_path, chunk_size):
    # Bag.messages reads chunk by chunk with its own heap; any order a writer left (here
    # times going back within and across chunks, overlapping chunks and ties) must come
    # out as mcap's log_time_order reader gives it, for all topics and for some.
    from mcap.reader import make_reader
    rng = np.random.default_rng(7)
    w = BagWriter(str(tmp_path / 'bag'), chunk_size=chunk_size)
    for t in ('/a', '/b', '/c'):
        w.add_topic(t, 'std_msgs/msg/Empty')
    times = np.concatenate([np.arange(300), rng.integers(0, 300, 300), np.full(50, 150)])
    for i, t in enumerate(times):
        w.write(('/a', '/b', '/c')[i % 3], i.to_bytes(4, 'little'), int(t))
    w.close()
    bag = open_bag(str(tmp_path / 'bag'))
    with open(bag.paths[0], 'rb') as f:
        assert len(make_reader(f).get_summary().chunk_indexes) > (1 if chunk_size < 1e6 else 0)
    for topics in (None, ['/b'], ['/a', '/c']):
        ours = [(m.topic, m.log_time, m.data) for m in bag.messages(topics)]
        with open(bag.paths[0], 'rb') as f:
            theirs = [(c.topic, m.log_time, m.data) for _, c, m in
                      make_reader(f).iter_messages(topics=topics, log_time_order=True)]
        assert ours == theirs and len(ours) == (len(times) if topics is None else
                                                sum(1 for i in range(len(times))
                                                    if ('/a', '/b', '/c')[i % 3] in topics))


FOXGLOVE = Path(__file__).resolve().parent / 'foxglove'


@pytest.fixture(scope='module')
def foxglove_reader():
    """Install Foxglove's MCAP and ROS 2 libraries from npm (package-lock.json pins them)."""
    import shutil
    node, npm = shutil.which('node'), shutil.which('npm')
    if node is None or npm is None:
        pytest.skip('node and npm are not installed: the Foxglove readers cannot run')
    if not (FOXGLOVE / 'node_modules' / '@mcap' / 'core').exists():
        out = subprocess.run([npm, 'ci', '--no-audit', '--no-fund'], cwd=FOXGLOVE,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stdout + out.stderr
    return [node, str(FOXGLOVE / 'read_bag.mjs')]


def test_foxglove_libraries_read_and_decode_every_message(lockstep_bag, foxglove_reader):
    # An indexed read of every message with Foxglove's TypeScript MCAP reader, each
    # decoded with the bag's own schema; counts against metadata.yaml, values against
    # rosbags (itself checked against mcap_ros2 above).
    import json
    from rosbags.highlevel import AnyReader
    path, _ = lockstep_bag
    out = subprocess.run([*foxglove_reader, str(Path(path, 'run_0.mcap'))],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    meta = yaml.safe_load(Path(path, 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    want = {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']}
    assert got['counts'] == want and got['decoded'] == meta['message_count']
    with AnyReader([Path(path)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/wrench']
        rosbags_wrench = []
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            rosbags_wrench.append([msg.header.stamp.sec, msg.header.stamp.nanosec,
                                   msg.wrench.force.x, msg.wrench.torque.z])
    assert got['wrench'] == rosbags_wrench


def test_nothing_is_lost_in_lockstep(lockstep_bag):
    path, published = lockstep_bag
    bag = open_bag(path)
    recorded = bag.message_counts()
    assert published['/odom'] == 2000 and published['/wrench'] == 2000
    for topic in ('/odom', '/reference', '/wrench', '/clock', '/disturbance',
                  '/dp_controller/z1', '/dp_controller/theta_hat', '/diagnostics'):
        assert recorded[topic] == published[topic], topic


def test_the_simulator_keeps_within_the_recorders_window(lockstep_bag):
    # In one process the recorder never lags far; still the simulator had heard its progress
    # from the first state on, and every diagnostics shows it within the window.
    from conftest import check_recorder_window
    assert check_recorder_window(lockstep_bag[0], 200 * 1_000_000) == [0, 1_000_000_000]


def test_a_peer_that_can_never_match_does_not_hold_the_start(paper_config, tmp_path,
                                                             ros_contexts):
    # A best-effort odom publisher (a bridge, a stray node) never matches the recorder's
    # reliable subscription; the run's start waited for it until its timeout, once counted.
    from nav_msgs.msg import Odometry
    stray = rclpy.create_node('stray', context=ros_contexts())
    stray.create_publisher(Odometry, 'odom',
                           QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    ctx = ros_contexts()
    probe = rclpy.create_node('probe', context=ctx)  # the run's participant sees the stray
    try:
        end = time.monotonic() + 20.0
        while probe.count_publishers('/odom') < 1 and time.monotonic() < end:
            time.sleep(0.05)
        assert probe.count_publishers('/odom') == 1
        bag, _ = recorded_lockstep(ctx, paper_config, tmp_path / 'stray', 0.2)
    finally:
        probe.destroy_node()
        stray.destroy_node()
    assert open_bag(bag).message_counts()['/odom'] == 200


def _spinning(*pairs):
    """
    Return ``(executors, spin)`` for ``(context, node)`` pairs, one executor each.

    ``spin(seconds, until)`` spins them all in turn until ``until()`` or the time is up.
    """
    executors = []
    for ctx, node in pairs:
        executors.append(make_executor('single', ctx))
        executors[-1].add_node(node)

    def spin(seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while not until() and time.monotonic() < end:
            for ex in executors:
                ex.spin_once(timeout_sec=0.01)
    return executors, spin


def test_the_recorder_reports_only_once_every_publisher_of_the_loop_is_matched(
        tmp_path, ros_contexts, monkeypatch):
    # Its first report (-1 ns) starts a lockstep vessel_sim in another process: before it,
    # a publisher of the loop not yet matched (a lossy link's late discovery) would lose the
    # recorder its first messages (test_multihost, 20 % loss: the first 152 wrenches).
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header
    from marine_dp.ros import recorder_node
    monkeypatch.setattr(recorder_node, 'CONNECT_WARN', 0.5)
    ctx, other = ros_contexts(), ros_contexts()
    rec = RecorderNode(context=ctx, parameter_overrides=parameter_overrides(
        {'output': str(tmp_path / 'bag'), 'use_sim_time': True, 'source_timestamps': False}))
    loop = rclpy.create_node('loop', context=other)
    reports, warned = [], []
    wrench_sub = rec.subscriptions_by_topic['/wrench']
    loop.create_subscription(Header, RECORDER_PROGRESS_TOPIC, lambda m: reports.append(
        (stamp_to_ns(m.stamp), m.frame_id, wrench_sub.get_publisher_count())),
        PROGRESS_QOS)
    real_warn = rec.get_logger().warn
    monkeypatch.setattr(rec.get_logger(), 'warn',
                        lambda text, **kw: (warned.append(text), real_warn(text))[1])
    loop.create_publisher(Odometry, 'odom', STREAM_QOS)
    loop.create_publisher(Clock, '/clock', STREAM_QOS)
    executors, spin = _spinning((ctx, rec), (other, loop))
    try:
        assert rec.waits_for == ['/clock', '/odom', '/wrench']
        spin(20.0, lambda: warned)
        # Odometry and /clock are matched; with no wrench publisher nothing is reported.
        assert rec.unmatched(rec.waits_for) == ['/wrench: no publisher']
        assert reports == [] and not rec.connected
        assert len(warned) == 1 and warned[0].startswith(
            'not connected after 0.5 s, so a lockstep vessel_sim waits: /wrench: no publisher')
        loop.create_publisher(WrenchStamped, 'wrench', STREAM_QOS)
        spin(20.0, lambda: reports)
        assert reports == [(-1, rec.progress_id, 1)]  # the wrench publisher matched first
        assert rec.progress_id.startswith('/recorder (')
        assert rec.connected and rec.ready()
        spin(0.2)
        assert len(reports) == 1 and len(warned) == 1  # said once; reported once
    finally:
        _shut_down(executors, loop, rec)


def test_wait_for_matched_holds_the_first_report_for_the_reference_publisher(
        tmp_path, ros_contexts):
    # A trajectory discovered late lost a recorder its first references: with
    # wait_for_matched: [reference] the first report waits for it, but the progress does
    # not step with the references (they go ahead in batches).
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    ctx, other = ros_contexts(), ros_contexts()
    rec = RecorderNode(context=ctx, parameter_overrides=parameter_overrides(
        {'output': str(tmp_path / 'bag'), 'use_sim_time': True, 'source_timestamps': False,
         'wait_for_matched': ['reference']}))
    loop = rclpy.create_node('loop', context=other)
    reports = []
    loop.create_subscription(Header, RECORDER_PROGRESS_TOPIC,
                             lambda m: reports.append(stamp_to_ns(m.stamp)), PROGRESS_QOS)
    for kind, name in ((Odometry, 'odom'), (Clock, '/clock'), (WrenchStamped, 'wrench')):
        loop.create_publisher(kind, name, STREAM_QOS)
    executors, spin = _spinning((ctx, rec), (other, loop))
    try:
        assert rec.match_first == ['/clock', '/odom', '/reference', '/wrench']
        assert '/reference' not in rec._stepped and '/reference' not in rec.unwritten
        spin(20.0, lambda: rec.unmatched(rec.match_first) == ['/reference: no publisher'])
        spin(1.0)
        assert reports == [] and not rec.connected
        loop.create_publisher(MultiDOFJointTrajectory, 'reference', STREAM_QOS)
        spin(20.0, lambda: reports)
        assert reports == [-1] and rec.connected
    finally:
        _shut_down(executors, loop, rec)


def _shut_down(executors, loop, *recorders):
    """End a recorder test: the executors, the test's loop node, then each recorder's bag."""
    for ex in executors:
        ex.shutdown()
    loop.destroy_node()
    for rec in recorders:
        rec.close()
        rec.destroy_node()


def test_two_recorders_of_one_name_report_as_two(tmp_path, ros_contexts):
    # A vessel_sim waits until it has heard from as many recorders as publish progress: two
    # of one node name (not renamed, or on two hosts) reported as one would hold it for ever.
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header
    ctx, other = ros_contexts(), ros_contexts()
    recs = [RecorderNode(context=ctx, parameter_overrides=parameter_overrides(
        {'output': str(tmp_path / f'bag{i}'), 'source_timestamps': False})) for i in range(2)]
    loop = rclpy.create_node('loop', context=other)
    names = set()
    sub = loop.create_subscription(Header, RECORDER_PROGRESS_TOPIC,
                                   lambda m: names.add(m.frame_id), PROGRESS_QOS)
    for kind, topic in ((Odometry, 'odom'), (Clock, '/clock'), (WrenchStamped, 'wrench')):
        loop.create_publisher(kind, topic, STREAM_QOS)
    executors = [make_executor('single', ctx), make_executor('single', other)]
    for rec in recs:
        executors[0].add_node(rec)
    executors[1].add_node(loop)
    try:
        end = time.monotonic() + 30.0
        while len(names) < 2 and time.monotonic() < end:
            for ex in executors:
                ex.spin_once(timeout_sec=0.01)
        assert [r.get_fully_qualified_name() for r in recs] == ['/recorder', '/recorder']
        assert names == {r.progress_id for r in recs} and len(names) == 2, names
        assert sub.get_publisher_count() == len(names)  # what vessel_sim compares
    finally:
        _shut_down(executors, loop, *recs)


def test_nothing_is_lost_in_real_time_at_1khz_for_30s(paper_config, tmp_path, ros_context):
    ctx = ros_context
    rec = RecorderNode(context=ctx, parameter_overrides=parameter_overrides(
        {'output': str(tmp_path / 'rt'), 'source_timestamps': False}))
    try:
        from marine_dp.ros.bringup import build_nodes
        overrides = {'vessel_sim': {'step_period': 0.001, 'duration': 30.0},
                     'trajectory': {'publish_period': 0.001},
                     'dp_controller': {'control_period': 0.001}}
        nodes = build_nodes(paper_config, overrides, context=ctx)
        published = count_publishes(nodes)
        # Start publishing once the recorder is connected (discovery runs without spinning;
        # the nodes' timers fire only once the executor spins them).
        end = time.monotonic() + 20
        recorded_pubs = [p for n in nodes for p in n.publishers
                         if p.topic_name in rec.subscriptions_by_topic]
        while not (rec.ready() and all(p.get_subscription_count() > 0 for p in recorded_pubs)):
            assert time.monotonic() < end, 'the recorder did not connect'
            time.sleep(0.01)
        ex = make_executor('events', ctx)
        for n in nodes + [rec]:
            ex.add_node(n)
        sim = nodes[0]
        end = time.monotonic() + 120
        while not sim.done and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        # Stop the publishers (trajectory and controller run on), then let the recorder
        # take what is still in flight.
        for n in nodes:
            ex.remove_node(n)
        t_stop = time.monotonic() + 0.5
        while time.monotonic() < t_stop:
            ex.spin_once(timeout_sec=0.01)
        ex.shutdown()
        assert sim.done
        for n in nodes:
            n.destroy_node()
    finally:
        rec.close()
        rec.destroy_node()
    recorded = open_bag(rec.bag_path).message_counts()
    assert published['/odom'] >= 29000  # 30 s at 1 kHz
    for topic, n in published.items():
        if topic in recorded or n:
            assert recorded.get(topic, 0) == n, (topic, recorded.get(topic), n)


# --- signals, kill, disk -----------------------------------------------------------------

def start_recorder(bag, chunk_size=1 << 20, extra=()):
    env = dict(os.environ)
    return subprocess.Popen(
        [sys.executable, '-m', 'marine_dp.ros.recorder_node', '--ros-args', '-p',
         f'output:={bag}', '-p', f'chunk_size:={chunk_size}', '-p', 'topics:=[chatter]',
         '-p', 'discovery_period:=0.1', *extra], env=env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)


def publish_for(ctx_node, pub, seconds, period=0.002):
    from std_msgs.msg import String
    ex = make_executor('single', ctx_node.context)
    ex.add_node(ctx_node)
    n = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(String(data=f'message {n:06d} ' + 'x' * 200))
        n += 1
        ex.spin_once(timeout_sec=period)
    ex.remove_node(ctx_node)
    return n


@pytest.fixture
def chatter(ros_context):
    from std_msgs.msg import String
    node = rclpy.create_node('chatter_pub', context=ros_context)
    pub = node.create_publisher(String, 'chatter', STREAM_QOS)
    yield node, pub
    node.destroy_node()


def wait_subscribed(node, pub, timeout=20.0):
    ex = make_executor('single', node.context)
    ex.add_node(node)
    end = time.monotonic() + timeout
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    ex.remove_node(node)
    assert pub.get_subscription_count() > 0, 'recorder did not subscribe'


def record_then_kill(chatter, bag, **recorder):
    """Record 2 s of chatter in a recorder process, then SIGKILL it; return how many sent."""
    node, pub = chatter
    proc = start_recorder(bag, **recorder)
    try:
        wait_subscribed(node, pub)
        sent = publish_for(node, pub, 2.0)
        time.sleep(0.3)
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    return sent


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_close_the_bag(chatter, tmp_path, sig):
    node, pub = chatter
    bag = tmp_path / 'sig'
    proc = start_recorder(bag)
    try:
        wait_subscribed(node, pub)
        sent = publish_for(node, pub, 1.5)
        time.sleep(0.3)
    finally:
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    b = open_bag(bag)
    assert b.message_counts()['/chatter'] == sent
    assert (bag / 'metadata.yaml').exists()


def test_sigkill_keeps_complete_chunks_and_repair_makes_a_valid_bag(chatter, tmp_path):
    bag = tmp_path / 'killed'
    sent = record_then_kill(chatter, bag, chunk_size=8192)
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagError, match='truncated|repair'):
        open_bag(bag)
    result = repair(str(bag))
    b = open_bag(bag)
    from std_msgs.msg import String
    from rclpy.serialization import deserialize_message
    texts = [deserialize_message(m.data, String).data for m in b.messages()]
    # Every complete chunk survived: most of what was sent, as a gap-free prefix.
    assert result['messages'] == len(texts) > 0.5 * sent
    assert [int(t.split()[1]) for t in texts] == list(range(len(texts)))
    assert (bag / 'metadata.yaml').exists() and (bag / 'killed_0.mcap.damaged').exists()
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        assert sum(c.msgcount for c in reader.connections) == len(texts)


def test_full_disk_fails_at_once_with_the_reason(tmp_path):
    with pytest.raises(BagError, match='No space left on device'):
        BagWriter(str(tmp_path / 'full'), open_file=lambda p: open('/dev/full', 'wb',
                                                                   buffering=0))


def test_unwritable_path_fails_at_once_naming_it(tmp_path):
    with pytest.raises(BagError, match='/dev/null/bag: cannot be written'):
        BagWriter('/dev/null/bag')
    (tmp_path / 'exists').mkdir()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(str(tmp_path / 'exists'))
    out = subprocess.run([sys.executable, '-m', 'marine_dp.ros.recorder_node', '--ros-args', '-p',
                          'output:=/dev/null/bag'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert 'refusing to start: /dev/null/bag: cannot be written (Not a directory)' in out.stdout


# --- bad bags ----------------------------------------------------------------------------

def test_bad_bags_name_the_file_and_the_problem(tmp_path, lockstep_bag):
    with pytest.raises(BagError, match='does not exist'):
        open_bag(str(tmp_path / 'nothing.mcap'))
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='is not a bag'):
        open_bag(str(tmp_path / 'empty'))
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='junk.mcap: is not an MCAP file'):
        open_bag(str(junk))
    data = Path(lockstep_bag[0], 'run_0.mcap').read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match='cut.mcap: .*truncated'):
        open_bag(str(cut))
    # A channel whose schema is not a ros2msg definition.
    from mcap.writer import Writer
    odd = tmp_path / 'odd.mcap'
    with open(odd, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2')
        sid = w.register_schema('x/msg/Y', 'jsonschema', b'{}')
        w.register_channel('/y', 'cdr', sid)
        w.finish()
    with pytest.raises(BagError, match='topic /y: unknown schema'):
        open_bag(str(odd))


# --- replay ------------------------------------------------------------------------------

def play_and_listen(path, context, listen_topic, extra=None, max_loops=None, **player):
    """Play ``path`` with ``player`` options; return (published, wrenches heard, extra heard)."""
    heard, other = [], []
    node = rclpy.create_node('play_listener', context=context)
    node.create_subscription(WrenchStamped, listen_topic, heard.append, DEEP_QOS)
    if extra is not None:
        node.create_subscription(extra[0], extra[1], other.append, 10)
    player_node = PlayerNode(path, context=context, **player)
    ex = make_executor('single', context)
    ex.add_node(node)
    ex.add_node(player_node)
    try:
        assert player_node.wait_for_subscribers(lambda t: ex.spin_once(timeout_sec=t))
        n = player_node.play(lambda t: ex.spin_once(timeout_sec=t), max_loops=max_loops)
        end = time.monotonic() + 3
        while len(heard) < n and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        ex.shutdown()
        player_node.destroy_node()
        node.destroy_node()
    return n, heard, other


def test_player_loops(lockstep_bag, ros_context):
    n, heard, _ = play_and_listen(lockstep_bag[0], ros_context, 'wrench', max_loops=3,
                                  rate=100.0, start_offset=1.9, loop=True, topics=['wrench'])
    # The last 0.1 s of the bag (100 wrenches), three times over, stamps repeating.
    assert n == 300 and len(heard) == 300
    stamps = [stamp_to_ns(m.header.stamp) for m in heard]
    assert stamps[:100] == stamps[100:200] == stamps[200:]


@pytest.mark.parametrize('option, value', [('--wait-for-recorders', '-1'),
                                           ('--wait-for-subscribers', '-0.5'),
                                           ('--wait-for-subscribers', 'nan'),
                                           ('--clock', '-100'), ('--clock', 'inf')])
def test_player_refuses_a_bad_option_at_start_naming_it(option, value, capsys):
    from marine_dp.ros.player_node import parse_args
    with pytest.raises(SystemExit) as stop:
        parse_args(['bag', '--lockstep', 'odom:wrench', option, value])
    assert stop.value.code == 2
    assert f'{option} must be' in capsys.readouterr().err
    args, lockstep = parse_args(['bag', '--lockstep', 'odom:wrench', option, '0'])
    assert getattr(args, option[2:].replace('-', '_')) == 0 and lockstep == ('odom', 'wrench')


def test_player_refuses_a_start_offset_it_cannot_play_from(lockstep_bag, ros_context):
    # NaN and inf made int() raise deep in play(); a negative offset waited before the bag.
    for bad in (-1.0, float('nan'), float('inf')):
        with pytest.raises(BagError, match='--start-offset must be a finite number of '
                                           f'seconds >= 0, got {bad}'):
            PlayerNode(lockstep_bag[0], start_offset=bad, context=ros_context)


def test_schedule_keeps_recorded_spacing_over_the_rate():
    assert schedule(3_000_000_000, 1_000_000_000, 2.0) == pytest.approx(1.0)
    assert schedule(1_500_000_000, 1_000_000_000, 0.5) == pytest.approx(1.0)


def test_replay_into_a_fresh_controller_reproduces_the_wrenches_exactly(
        lockstep_bag, paper_config, ros_context):
    from rclpy.serialization import deserialize_message
    path, _ = lockstep_bag
    recorded = [deserialize_message(m.data, WrenchStamped)
                for m in open_bag(path).messages(topics=['/wrench'])]
    ctx = ros_context
    got = []
    from marine_dp.ros.dp_controller_node import DpControllerNode
    values = {**load_params_file(paper_config)['dp_controller'], 'time_mode': 'lockstep'}
    ctl = DpControllerNode(context=ctx, parameter_overrides=parameter_overrides(values))
    listener = rclpy.create_node('wrench_listener', context=ctx)
    listener.create_subscription(WrenchStamped, 'wrench', got.append, STREAM_QOS)
    player = PlayerNode(path, topics=['odom', 'reference'], lockstep=('odom', 'wrench'),
                        context=ctx)
    ex = make_executor('events', ctx)
    for n in (ctl, listener, player):
        ex.add_node(n)
    assert player.wait_for_subscribers(lambda t: ex.spin_once(timeout_sec=t))
    player.play(lambda t: ex.spin_once(timeout_sec=t))
    end = time.monotonic() + 5
    while len(got) < len(recorded) and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    ex.shutdown()
    for n in (ctl, listener, player):
        n.destroy_node()
    assert len(recorded) == 2000
    # The same stamps and frame ids and bit-identical doubles.  (Not the raw CDR bytes: the
    # alignment padding after the frame id string is not initialised by the serialiser.)
    assert got == recorded


def test_player_knows_every_point_of_the_reference_batches(lockstep_bag, ros_context):
    """What a stuck lockstep replay says is missing counts the points of a batch ahead."""
    from marine_dp.recording.replay import header_stamp_ns
    path, _ = lockstep_bag
    player = PlayerNode(path, topics=['odom', 'reference'], lockstep=('odom', 'wrench'),
                        context=ros_context)
    bag = open_bag(path)
    stamps = player._point_stamps('/reference')
    refs = list(bag.messages(topics=['/reference']))
    points = [s for m in refs for s in stamps(m.data)]
    odom = {header_stamp_ns(m.data) for m in bag.messages(topics=['/odom'])}
    player.destroy_node()
    assert len(points) == len(set(points))  # no stamp twice
    assert odom <= set(points)  # every step's reference is in the bag
    assert len(refs) < len(odom) / 10  # most of them in the batches ahead
    # The header stamps alone would miss most of them.
    assert not odom <= {header_stamp_ns(m.data) for m in refs}


def test_player_selects_remaps_offsets_and_publishes_the_clock(lockstep_bag, ros_context):
    from rosgraph_msgs.msg import Clock
    n, heard, clocks = play_and_listen(
        lockstep_bag[0], ros_context, 'cmd', extra=(Clock, '/clock'), rate=50.0,
        start_offset=1.0, topics=['wrench'], clock_hz=100.0,
        cli_args=['--ros-args', '-r', '/wrench:=cmd'])  # remapped as ros2 run -r does
    # Only the wrench topic, remapped, from 1 s into the bag on.
    assert 950 <= n <= 1000 and len(heard) == n
    first = stamp_to_ns(heard[0].header.stamp)
    assert 0.99e9 <= first <= 1.01e9
    assert clocks and stamp_to_ns(clocks[0].clock) >= 0.99e9


# --- report ------------------------------------------------------------------------------

def test_report_of_a_bag_equals_the_core_metrics(lockstep_bag, paper, tmp_path):
    path, _ = lockstep_bag
    runs, results = write_report([path], str(tmp_path / 'report'))
    want = metrics(SampledLoop(paper).run(2.0))
    got = results['run']['metrics']
    for dof in want:
        for key in want[dof]:
            assert got[dof][key] == pytest.approx(want[dof][key], rel=1e-9, abs=1e-12)
    assert results['run']['harmonics'] == 5
    for name in ('fig1_z1', 'fig2_z2', 'fig3_tau', 'fig4_theta_hat', 'fig5_disturbance'):
        png = tmp_path / 'report' / f'{name}.png'
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
    assert '| run | 5 | y (m) |' in (tmp_path / 'report' / 'metrics.md').read_text()


def test_report_of_several_bags_gives_table_1_by_harmonics(paper_config, tmp_path, ros_contexts):
    bags = [recorded_lockstep(ros_contexts(), paper_config, tmp_path / f'h{h}', 1.0,
                              {'dp_controller': {'harmonics': h}})[0] for h in (0, 3)]
    runs, results = write_report(bags, str(tmp_path / 'report'), with_figures=False)
    from marine_dp.recording.report import paper_comparison
    table1, _ = paper_comparison(runs)
    want = [(h, d) for h in (0, 3) for d in ('x', 'y', 'psi')]
    assert [(r['h'], r['dof']) for r in table1] == want
    assert all('paper_l2_z1' in r for r in table1)
    # More harmonics, less tracking error (over the same first second).
    l2 = {r.harmonics: r.metrics()['y']['l2_z1'] for r in runs}
    assert l2[3] < l2[0]


def test_report_needs_no_ros():
    code = ('import sys\n'
            'class Block:\n'
            '    def find_spec(self, name, path=None, target=None):\n'
            "        if name.split('.')[0] in ('rclpy', 'nav_msgs', 'geometry_msgs'):\n"
            "            raise ImportError('blocked ' + name)\n"
            'sys.meta_path.insert(0, Block())\n'
            'import marine_dp.recording.report, marine_dp.recording.repair, marine_dp.cli.bag\n'
            "print('ok')\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr


def test_recorded_schema_text_is_the_installed_msg_files(lockstep_bag):
    # Against the .msg files the ROS packages install (read here directly), in rosbag2's
    # layout: the type's own text, then each dependency as '=' * 80, 'MSG: pkg/Type', text.
    from marine_dp.recording.definitions import share_prefixes
    path, _ = lockstep_bag
    bag = open_bag(path)
    schema = next(s for s in bag.schemas.values() if s.name == 'geometry_msgs/msg/WrenchStamped')
    parts = schema.data.decode().split('=' * 80 + '\n')

    def msg_file(name):
        pkg, _, typ = name.split('/')
        files = [Path(p, 'share', pkg, 'msg', typ + '.msg') for p in share_prefixes()]
        return next(f for f in files if f.exists()).read_text()
    assert parts[0].strip() == msg_file('geometry_msgs/msg/WrenchStamped').strip()
    deps = {}
    for part in parts[1:]:
        head, _, body = part.partition('\n')
        assert head.startswith('MSG: ')
        deps[head[5:]] = body
    assert set(deps) >= {'std_msgs/Header', 'geometry_msgs/Wrench', 'geometry_msgs/Vector3',
                         'builtin_interfaces/Time'}
    for name, body in deps.items():
        pkg, typ = name.split('/')
        assert body.strip() == msg_file(f'{pkg}/msg/{typ}').strip(), name
    assert qos_profile()['liveliness'] == 'automatic'
    assert set(PACKAGE_TOPICS) >= {'odom', 'wrench', '/clock', '/diagnostics'}


@pytest.mark.parametrize('type_name', sorted(set(PACKAGE_TOPICS.values())))
def test_schema_dependencies_are_the_message_classes_nested_types(type_name):
    # The schema's MSG: sections (rosidl_adapter's parse of the .msg files) against the
    # nested types that rosidl_generator_py compiled into the Python classes.
    from marine_dp.recording.definitions import message_definition
    from marine_dp.ros.recorder_node import message_class

    def nested(name, seen):
        for field_type in message_class(name).get_fields_and_field_types().values():
            base = field_type.split('<')[-1].rstrip('>').split('[')[0]
            if '/' in base and base not in seen:
                seen.add(base)
                pkg, typ = base.split('/')
                nested(f'{pkg}/msg/{typ}', seen)
        return seen
    text = message_definition(type_name)
    sections = {line[5:] for line in text.splitlines() if line.startswith('MSG: ')}
    assert sections == nested(type_name, set())


def test_bag_info_shows_what_ros2_bag_info_shows(lockstep_bag):
    # Every line ros2 bag info prints, each value against the independent rosbags reader.
    from rosbags.rosbag2 import Reader
    path, _ = lockstep_bag
    out = subprocess.run([sys.executable, '-m', 'marine_dp.cli.bag', 'info', str(path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    with Reader(Path(path)) as reader:
        # rosbags' end is exclusive: one ns after the last message (its duration too).
        start, end, total = reader.start_time, reader.end_time - 1, reader.message_count
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
    lines = {line.split(':', 1)[0]: line.split(':', 1)[1].strip()
             for line in text.splitlines() if line and not line.startswith(' ')}
    assert lines['Files'] == 'run_0.mcap' and lines['Storage id'] == 'mcap'
    size = os.path.getsize(Path(path, 'run_0.mcap'))
    assert lines['Bag size'] == f'{size / 1024 ** 2:.1f} MiB' or lines['Bag size'] == (
        f'{size / 1024:.1f} KiB')
    assert lines['ROS Distro'] == 'jazzy'
    assert lines['Messages'] == str(total)
    duration = end - start
    assert lines['Duration'] == f'{duration // 10 ** 9}.{duration % 10 ** 9:09d}s'
    assert lines['Start'].endswith(f'({start // 10 ** 9}.{start % 10 ** 9:09d})')
    assert lines['End'].endswith(f'({end // 10 ** 9}.{end % 10 ** 9:09d})')
    for topic, (msgtype, count) in topics.items():
        assert (f'Topic: {topic} | Type: {msgtype} | Count: {count} | '
                'Serialization Format: cdr') in text
    meta = yaml.safe_load(Path(path, 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    for t in meta['topics_with_message_count']:  # each topic's offered QoS, from the metadata
        q = t['topic_metadata']['offered_qos_profiles'][0]
        assert (f"{t['topic_metadata']['name']}: {q['reliability']}, {q['durability']}, "
                f"{q['history']} {q['depth']}") in text
    assert '/odom: reliable, volatile' in text
    assert '/simulation_done: reliable, transient_local' in text


def test_run_reads_its_signals_in_model_frames(lockstep_bag, monkeypatch):
    run = Run(lockstep_bag[0])
    np.testing.assert_allclose(run.eta[0], [1.0, -1.0, 1.0], atol=1e-12)
    assert run.convention == 'enu' and run.answered.all()
    assert_read_as_decoded(run, monkeypatch)


def assert_read_as_decoded(run, monkeypatch):
    """Check a Run read by layouts against the same bag with every message decoded whole."""
    from marine_dp.recording import report
    with monkeypatch.context() as m:
        m.setattr(report, 'read_columns', lambda datas, decode, encode, stamp, fields: (
            np.zeros(0, int), np.zeros(0, np.int64), np.zeros((0, len(fields)))))
        decoded = Run(run.path)
    for key, value in vars(decoded).items():
        got = getattr(run, key)
        if isinstance(value, np.ndarray):
            assert got.dtype == value.dtype and got.shape == value.shape, key
            assert np.array_equal(got, value, equal_nan=True), key
        else:
            assert got == value, key


def _wrench_cdr(frame, sec, nanosec, values):
    from rclpy.serialization import serialize_message
    msg = WrenchStamped()
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame, sec, nanosec
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = values
    return serialize_message(msg)


def test_read_columns_reads_the_messages_of_one_layout_and_leaves_the_others():
    from marine_dp.recording.definitions import message_definition
    from marine_dp.recording.serde import cdr_codec
    from marine_dp.recording.layout import read_columns
    name = 'geometry_msgs/msg/WrenchStamped'
    codec = cdr_codec(name, message_definition(name))
    fields = ('wrench.force.x', 'wrench.force.y', 'wrench.torque.z')
    rng = np.random.default_rng(3)
    values = rng.normal(size=(8, 3)) * 1e3
    stamps = [(5, 10), (-1, 999_999_999), (0, 0), (7, 3), (2 ** 31 - 1, 1), (8, 8), (9, 9),
              (3, 4)]
    # Two of another frame id of the same length (other bytes between the fields), one of
    # a longer frame id (another length): left to be decoded whole.
    frames = ['base_link', 'base_link', 'base_lonk', 'base_link', 'base_link_frd',
              'base_link', 'base_lonk', 'base_link']
    # As the nodes write them: rclpy's bytes once, the fields written in (the same padding
    # bytes every time; rclpy's own leave what was in memory there): here rosbags' (zeros).
    decode, encode = codec
    datas = [encode(decode(_wrench_cdr(f, s, n, v)))
             for f, (s, n), v in zip(frames, stamps, values)]
    read, got_stamps, got = read_columns(datas, *codec, 'header.stamp', fields)
    want = [i for i, f in enumerate(frames) if f == 'base_link']
    assert read.tolist() == want
    assert got_stamps.tolist() == [stamps[i][0] * 10 ** 9 + stamps[i][1] for i in want]
    assert np.array_equal(got, values[want])  # the bytes' own doubles: exact
    # Other padding bytes (after the frame id) are other bytes too: that message is left.
    padded = list(datas)
    padded[3] = padded[3][:26] + b'\xd5\x63' + padded[3][28:]
    assert decode(padded[3]).header.stamp.sec == 7
    assert read_columns(padded, *codec, 'header.stamp', fields)[0].tolist() == [0, 1, 5, 7]
    # A path that is not a float64 field of the type, or bytes rosbags cannot decode: none.
    for bad_fields, bad_datas in ((('header.frame_id',), datas), (fields, [b'\x00\x01\x00\x00'])):
        read, got_stamps, got = read_columns(bad_datas, *codec, 'header.stamp', bad_fields)
        assert read.size == got_stamps.size == got.shape[0] == 0


def test_report_of_a_run_in_a_sea_shows_the_environment(paper_config, tmp_path,
                                                        ros_contexts, monkeypatch):
    # CyberShip II in the moderate sea with GNSS: the environment's figures are written,
    # and the spectrum the report draws is the recorded elevation's.
    cs2 = load_params_file(os.path.join(ROOT, 'config', 'vessels',
                                        'cybership2.yaml'))['vessel_sim']
    overrides = {'vessel_sim': {**cs2, 'environment.sea_state': 'moderate',
                                'sensors.enabled': True, 'sensors.gnss.sigma': 0.01,
                                'disturbance_decimation': 1},
                 'dp_controller': {'control_period': 0.01},
                 'trajectory': {'reference.type': 'setpoint'}}
    bag, _ = recorded_lockstep(ros_contexts(), paper_config, tmp_path / 'sea', 60.0, overrides)
    runs, _ = write_report([bag], str(tmp_path / 'report'))
    run = runs[0]
    assert run.wind.shape == (6000, 3) and run.gnss.shape[0] == 60
    assert set(run.sea) == {'waves.hs', 'waves.tp', 'waves.gamma'}
    assert run.sea['waves.hs'] == pytest.approx(3.0 / 70.0)
    for name in ('fig6_environment', 'fig7_wave_spectrum', 'fig8_measured_position'):
        png = tmp_path / 'report' / f'{name}.png'
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
    # The measured position is the true one plus the wave motion and the noise: close.
    idx = np.searchsorted(run.truth_t, run.gnss_t)
    err = run.gnss[:, :2] - run.truth[idx, :2]
    assert np.abs(err).max() < 0.1 and np.abs(err).max() > 0.0
    assert_read_as_decoded(run, monkeypatch)


def test_report_of_a_run_on_thrusters_shows_each_thrust_against_its_limits(
        paper_config, tmp_path, ros_contexts, monkeypatch):
    # The supply vessel on thrusters capped at 40 N (the paper's gains ask more): the report
    # reads each thruster's commands, the limits from thrust_allocator's diagnostics and the
    # achieved wrench, and these are the offline loop's, step by step.
    from conftest import thruster_overrides
    from marine_dp.core.simulation import SampledLoop, Scenario
    from marine_dp.ros.thrust_allocator_node import ThrustAllocatorNode
    path, sections = thruster_overrides(paper_config, f_max=40.0)
    ctx = ros_contexts()
    alloc = ThrustAllocatorNode(context=ctx, parameter_overrides=parameter_overrides(
        {**sections['thrust_allocator'], 'time_mode': 'lockstep'}))
    nodes = {k: v for k, v in sections.items() if k != 'thrust_allocator'}
    try:
        bag, _ = recorded_lockstep(ctx, paper_config, tmp_path / 'thr', 4.0, nodes,
                                   extra=[alloc])
    finally:
        alloc.destroy_node()
    runs, results = write_report([bag], str(tmp_path / 'report'))
    run = runs[0]
    assert run.thruster_names == ['bow_1', 'bow_2', 'stern_1', 'stern_2', 'main_starboard',
                                  'main_port']
    assert run.thruster_limits == {n: (-40.0, 40.0) for n in run.thruster_names}
    loop = SampledLoop(Scenario.from_file([paper_config, path], sections))
    thrusts, achieved = [], []
    for _ in range(200):
        loop.step()
        thrusts.append([f for f, _ in loop.actuators.command])
        achieved.append(loop.achieved.copy())
    np.testing.assert_allclose(run.thr_cmd, thrusts, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.achieved, achieved, rtol=0, atol=1e-9)
    at_limit = np.mean(np.abs(np.array(thrusts)) >= 40.0 - 4e-5, axis=0)
    got = results[run.name]['thrusters']
    assert [got[n]['share_at_limit'] for n in run.thruster_names] == pytest.approx(at_limit)
    assert max(at_limit) > 0.1 and run.thr_state.shape[1] == 6
    for name in ('fig9_thrusters', 'fig10_achieved_wrench'):
        png = tmp_path / 'report' / f'{name}.png'
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
    assert 'main_port | -40 .. 40 |' in (tmp_path / 'report' / 'metrics.md').read_text()
    assert_read_as_decoded(run, monkeypatch)


def test_report_of_a_run_through_the_state_estimator_scores_the_true_pose(
        paper_config, tmp_path, ros_contexts, monkeypatch):
    # odom is then the estimate: the report's z1 is the true pose's (as the offline loop's
    # trace), and fig11 draws the estimate against the truth.
    from conftest import observer_nodes
    from marine_dp.core.simulation import SampledLoop, Scenario
    ctx = ros_contexts()
    est, overrides, files, sections = observer_nodes(ctx, paper_config)
    try:
        bag, _ = recorded_lockstep(ctx, paper_config, tmp_path / 'est', 10.0, overrides,
                                   extra=[est])
    finally:
        est.destroy_node()
    runs, _ = write_report([bag], str(tmp_path / 'report'))
    run = runs[0]
    assert run.estimated is not None
    trace = SampledLoop(Scenario.from_file(files, sections)).run(10.0)
    np.testing.assert_allclose(run.z1, trace.z1, rtol=0, atol=1e-9)
    assert np.abs(run.estimated - run.eta).max() > 0.01  # the estimate is not the truth
    png = tmp_path / 'report' / 'fig11_estimate.png'
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert_read_as_decoded(run, monkeypatch)


# --- split bags ----------------------------------------------------------------------------

def _strings(n):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    return [serialize_message(String(data=f'message {i:06d} ' + 'y' * (i % 97)))
            for i in range(n)]


def _texts(bag):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String
    return [deserialize_message(m.data, String).data for m in bag.messages()]


def _metadata(bag):
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def _rosbags_count(bag):
    """Count the messages as rosbags (an independent reader, of every file) reads them."""
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        return sum(1 for _ in reader.messages())


def test_bag_split_by_size_lists_every_file_and_reads_as_one(tmp_path):
    bag = tmp_path / 'sized'
    w = BagWriter(str(bag), chunk_size=4096, max_bag_size=20_000)
    w.add_topic('/chatter', 'std_msgs/msg/String', [qos_profile()])
    data = _strings(1500)
    for i, d in enumerate(data):
        w.write('/chatter', d, 1_000_000_000 + i * 1_000_000)
    w.close()
    files = sorted(p.name for p in bag.glob('*.mcap'))
    meta = _metadata(bag)
    assert len(files) >= 3 and sorted(meta['relative_file_paths']) == files
    assert meta['relative_file_paths'] == [f'sized_{i}.mcap' for i in range(len(files))]
    assert [f['path'] for f in meta['files']] == meta['relative_file_paths']
    assert sum(f['message_count'] for f in meta['files']) == meta['message_count'] == 1500
    for f in meta['relative_file_paths'][:-1]:  # every file but the last reached the size
        assert (bag / f).stat().st_size >= 20_000
    starts = [f['starting_time']['nanoseconds_since_epoch'] for f in meta['files']]
    assert starts == sorted(starts) and starts[0] == 1_000_000_000
    texts = _texts(open_bag(bag))
    assert texts == [f'message {i:06d} ' + 'y' * (i % 97) for i in range(1500)]
    assert open_bag(bag).message_counts() == {'/chatter': 1500}
    assert _rosbags_count(bag) == 1500  # an independent reader sees the same bag


def test_bag_split_by_duration(tmp_path):
    bag = tmp_path / 'timed'
    w = BagWriter(str(bag), chunk_size=4096, max_bag_duration=2.0)
    w.add_topic('/chatter', 'std_msgs/msg/String', [qos_profile()])
    for i, d in enumerate(_strings(100)):  # 10 s at 10 Hz
        w.write('/chatter', d, i * 100_000_000)
    w.close()
    meta = _metadata(bag)
    assert [f['message_count'] for f in meta['files']] == [20] * 5
    assert [f['starting_time']['nanoseconds_since_epoch'] for f in meta['files']] == [
        k * 2_000_000_000 for k in range(5)]
    assert all(f['duration']['nanoseconds'] == 1_900_000_000 for f in meta['files'])
    assert len(_texts(open_bag(bag))) == 100


def test_sigkill_in_the_middle_of_a_split_bag_repair_recovers_every_complete_file(
        chatter, tmp_path):
    bag = tmp_path / 'killed'
    sent = record_then_kill(chatter, bag, chunk_size=4096,
                            extra=['-p', 'max_bag_size:=40000', '-p', 'compression:=none'])
    on_disk = sorted((p.name for p in bag.glob('*.mcap')),
                     key=lambda n: int(n[:-5].rsplit('_', 1)[1]))
    assert len(on_disk) >= 3, on_disk
    # metadata.yaml, written at each split, lists the files closed before the kill: the
    # bag reads as far as them at once, without a repair.
    listed = _metadata(bag)['relative_file_paths']
    assert listed == on_disk[:-1]
    before = _texts(open_bag(bag))
    assert len(before) == _metadata(bag)['message_count'] > 0
    result = repair(str(bag))
    # The file being written when the kill came is rebuilt from its complete chunks; if it
    # had none yet (a file's schemas and channels go out with its first chunk), nothing of
    # it is readable: it is left out, kept aside as .damaged.
    assert result['rebuilt'] + result['unreadable'] == [on_disk[-1]], result
    assert result['files'] == on_disk[:-1] + result['rebuilt']
    assert (bag / f'{on_disk[-1]}.damaged').exists()
    after = _texts(open_bag(bag))
    # Every complete file whole, and the readable part of the last: a gap-free prefix.
    assert after[:len(before)] == before and len(after) >= len(before)
    assert [int(t.split()[1]) for t in after] == list(range(len(after)))
    assert result['messages'] == len(after) > 0.5 * sent
    meta = _metadata(bag)
    assert meta['relative_file_paths'] == result['files']
    assert sum(f['message_count'] for f in meta['files']) == len(after)
    assert _rosbags_count(bag) == len(after)


def test_the_recorder_reports_a_step_only_once_its_wrench_is_written(tmp_path, ros_contexts):
    # The end of a lockstep run waits for this report: a recorder that reported the last
    # /clock while a lost datagram held back its last 35 wrenches (a reliable stream delivers
    # in order) was told the run was done, and its stop lost them (test_multihost, one CI
    # run on two busy cores).
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header
    ctx, other = ros_contexts(), ros_contexts()
    rec = RecorderNode(context=ctx, parameter_overrides=parameter_overrides(
        {'output': str(tmp_path / 'bag'), 'use_sim_time': True, 'source_timestamps': False}))
    loop = rclpy.create_node('loop', context=other)
    reports = []
    loop.create_subscription(Header, RECORDER_PROGRESS_TOPIC,
                             lambda m: reports.append(stamp_to_ns(m.stamp)),
                             PROGRESS_QOS)
    pubs = {topic: loop.create_publisher(kind, topic, STREAM_QOS)
            for kind, topic in ((Clock, '/clock'), (Odometry, 'odom'), (WrenchStamped, 'wrench'))}
    executors = [make_executor('single', ctx), make_executor('single', other)]
    executors[0].add_node(rec)
    executors[1].add_node(loop)

    def spin(until, seconds=30.0):
        end = time.monotonic() + seconds
        while not until() and time.monotonic() < end:
            for ex in executors:
                ex.spin_once(timeout_sec=0.01)
        return until()

    def send(topic, ns):
        msg = pubs[topic].msg_type()
        stamp = ns_to_stamp(ns)
        if topic == '/clock':
            msg.clock = stamp
        else:
            msg.header.stamp = stamp
        pubs[topic].publish(msg)

    def written(topic, n):
        return lambda: rec.received.get(topic, 0) >= n
    try:
        assert spin(lambda: reports == [-1])  # connected: every publisher matched
        assert rec.progress_ns() == -1
        for k in range(3):  # three whole steps, each /clock and odometry, then the wrench
            send('/clock', k * 1_000_000)
            send('odom', k * 1_000_000)
            assert spin(written('/odom', k + 1))
            send('wrench', k * 1_000_000)
            assert spin(written('/wrench', k + 1))
        assert spin(lambda: reports[-1] == 2_000_000) and rec.progress_ns() == 2_000_000
        # Step 3: its /clock and odometry are written, its wrench is not yet.
        send('/clock', 3_000_000)
        send('odom', 3_000_000)
        assert spin(written('/odom', 4))
        spin(lambda: False, seconds=0.3)  # a report would have gone out by now (20 ms)
        assert rec.progress_ns() == 2_000_000 and reports[-1] == 2_000_000, reports[-3:]
        send('wrench', 3_000_000)
        assert spin(lambda: reports[-1] == 3_000_000), reports[-3:]
        assert sorted(set(reports)) == [-1, 0, 1_000_000, 2_000_000, 3_000_000]
    finally:
        _shut_down(executors, loop, rec)
