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
Speed figures of the package, each beside a baseline measured in the same run.

``benchmark [--config config/paper.yaml] [--quick]`` prints:

* microseconds per controller step at h = 0, 5, 20, 50 (target: at most 10 us at
  h = 5, growing at most linearly in h);
* wall time and real-time factor of the offline Section 5 run (h = 5, 50 s, control
  at 1 kHz), against the continuous-time law through ``solve_ivp`` (RK45, rtol 1e-8)
  as the baseline, with the ratio and the L2 of z1 of both (target: at least 50 times
  faster than real time, L2 within 1 %);
* the sea, thrust allocation and the state estimator against their baselines;
* the ROS figures (unless ``--no-ros``): the lockstep loop against a bare ping-pong,
  measured in interleaved pairs (:func:`paired`), realtime latency against a bare
  answerer, CPU share and resident memory of each node, the recorder against a bare
  subscriber, a recorded Section 5 run and its report.

``--batch`` instead: the batch engine (``core/batch.py``) against a process pool running
the single-run loop, side by side on the same machine with the same workers, for
``--batch-runs`` (200) runs of ``--batch-duration`` (300) s of Section 5 (each run its own
start offset and disturbance phases): aggregate simulated seconds per wall second of each,
their ratio (target: at least 10), and the largest difference of their final states.

Targets are reported, never asserted: the exit code is 0 whatever the figures.
"""

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

from marine_dp.core.controller import LAW_PRESETS
from marine_dp.core.params import default_config
from marine_dp.core.simulation import DOF, metrics, run_continuous, SampledLoop, Scenario
from marine_dp.core.errors import exits_on_config_error


def controller_step_us(scenario, harmonics=(0, 5, 20, 50), steps=200, rounds=30):
    """
    Return ``{(h, supervised): microseconds of one controller step}`` for each of ``harmonics``.

    ``supervised``: the safety Supervisor's step (what ``dp_controller`` runs) instead of the
    bare AdaptiveController's.  Each figure is the best of ``rounds`` rounds of ``steps``
    steps from a reset; a round times every case once, one after the other, so a slow
    stretch of the machine falls on all of them alike and the cost per harmonic is taken
    between figures measured side by side (the best round: the step's own cost, the least
    disturbed by the rest of the machine).
    """
    cases = {}
    for h in harmonics:
        sc = Scenario({**scenario.sections,
                       'dp_controller': {**scenario.controller_params, 'harmonics': h}})
        cases[h, False], cases[h, True] = sc.controller(), sc.supervisor()
    refs = [scenario.reference(0.01 * k) for k in range(steps)]
    eta, nu = np.array([1.0, -1.0, 0.5]), np.array([0.1, 0.2, 0.01])
    best = dict.fromkeys(cases, math.inf)
    for _ in range(rounds):
        for key, ctl in cases.items():
            ctl.reset()
            t0 = time.perf_counter()
            for ref in refs:
                ctl.step(0.001, eta, nu, ref)
            best[key] = min(best[key], (time.perf_counter() - t0) / steps * 1e6)
    return best


def offline_run(scenario, duration):
    """Return (wall s, metrics) of the sampled loop at 1 kHz over ``duration``."""
    loop = SampledLoop(scenario, control_period=0.001)
    t0 = time.perf_counter()
    trace = loop.run(duration)
    return time.perf_counter() - t0, metrics(trace)


def solve_ivp_run(scenario, duration):
    """Return (wall s, metrics) of the continuous law through solve_ivp RK45, rtol 1e-8."""
    t0 = time.perf_counter()
    trace = run_continuous(scenario, duration=duration, dt=0.001, method='RK45', rtol=1e-8,
                           atol=1e-10)
    return time.perf_counter() - t0, metrics(trace)


def verdict(ok):
    """Return 'meets target' or 'MISSES target'."""
    return 'meets target' if ok else 'MISSES target'


#: Every figure of this run under its stable key (``--json`` writes them; docs/performance.md).
FIGURES = {}


def figure(key, value, unit, baseline=None, target=None, better='lower', note='',
           samples=None):
    """
    Record one figure under ``key``; return ``value``.

    ``value`` (``unit``), its ``baseline`` measured in the same run (or None), its
    ``target`` and whether ``better`` is 'lower' or 'higher'; ``samples``, the
    measurements ``value`` is the median of (if it is one).
    """
    entry = {'value': float(value), 'unit': unit}
    if baseline is not None:
        entry['baseline'] = float(baseline)
    if samples is not None:
        entry['samples'] = [float(v) for v in samples]
    if target is not None:
        entry['target'] = float(target)
        entry['meets_target'] = bool(value <= target if better == 'lower' else value >= target)
    if note:
        entry['note'] = note
    FIGURES[key] = entry
    return value


# --- ROS figures (rclpy imported only here) -----------------------------------------------

def _fresh_context():
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx)
    return ctx


def ping_pong_rate(kind, n=3000):
    """
    Round trips per second of a bare rclpy Odometry -> WrenchStamped ping-pong.

    Two nodes in one process on one executor of ``kind``, the QoS of the package's
    streams: the baseline of the lockstep loop.
    """
    import rclpy
    from rclpy.task import Future
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from marine_dp.ros import io as ros_io
    from marine_dp.ros.bringup import make_executor, spin_until
    ctx = _fresh_context()
    ping = rclpy.create_node('bench_ping', context=ctx)
    pong = rclpy.create_node('bench_pong', context=ctx)
    qos = ros_io.STREAM_QOS
    odom_pub = ping.create_publisher(Odometry, 'bench_odom', qos)
    wrench_pub = pong.create_publisher(WrenchStamped, 'bench_wrench', qos)
    count, all_back = [0], Future()

    def on_odom(msg):
        answer = WrenchStamped()
        answer.header = msg.header
        answer.wrench.force.x = msg.twist.twist.linear.x
        wrench_pub.publish(answer)

    def on_wrench(msg):
        count[0] += 1
        if count[0] < n:
            out = Odometry()
            out.header.stamp = ros_io.ns_to_stamp(count[0])
            odom_pub.publish(out)
        elif not all_back.done():
            all_back.set_result(True)

    # Publishers and subscriptions with the nodes' QoS (ros_io.STREAM_QOS, INPUT_QOS).
    pong.create_subscription(Odometry, 'bench_odom', on_odom, ros_io.INPUT_QOS)
    ping.create_subscription(WrenchStamped, 'bench_wrench', on_wrench, ros_io.INPUT_QOS)
    ex = make_executor(kind, ctx)
    ex.add_node(ping)
    ex.add_node(pong)
    spin_until(ex, lambda: odom_pub.get_subscription_count() and
               wrench_pub.get_subscription_count(), 10.0, 0.01)
    t0 = time.perf_counter()
    odom_pub.publish(Odometry())
    # Spun as run_loop spins the lockstep loop: no return to Python between callbacks.
    ex.spin_until_future_complete(all_back, timeout_sec=120.0)
    rate = count[0] / (time.perf_counter() - t0)
    ex.shutdown()
    ping.destroy_node()
    pong.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return rate


def lockstep_rate(config, kind, duration):
    """Return (steps per wall second, wall seconds) of the three-node lockstep loop."""
    import rclpy
    from marine_dp.ros.bringup import lockstep_overrides, run_loop
    ctx = _fresh_context()
    nodes, finished = run_loop(ctx, config, lockstep_overrides(duration), kind,
                               timeout_s=max(600.0, 10 * duration))
    rt = nodes[0].runtime  # vessel_sim's protocol: it times the run on the wall clock
    wall = (rt.wall_done_ns - rt.wall_started_ns) * 1e-9 if finished else float('nan')
    steps = rt.k
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return steps / wall, wall


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def realtime_latency(config, seconds=10.0, warmup=2.0, priority=0):
    """
    Realtime at 100 Hz, each node its own process: odometry-to-wrench delay, CPU, memory.

    The simulator runs on the wall clock here (``publish_clock: false``), so that stamps are
    publish times; with the default (the simulator is the clock) the messages are the same.

    Returns ``(delays_ms, sim_ms, {node: cpu share}, {node: resident MiB})``; a delay is
    the wrench's reception time by the middleware here minus the DDS source timestamp (the
    publish time) of the odometry it answers, which this node also receives; ``sim_ms`` is
    each odometry's publish time minus its stamp, the simulator's own work between the two
    (its plant step).  Each node spins its default executor (``executor: events``).
    ``priority`` > 0: every node with ``realtime_priority`` at it, and this process too
    while it measures (SCHED_FIFO; it must be permitted).
    """
    import subprocess
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from marine_dp.ros import io as ros_io
    from marine_dp.ros.bringup import spin_until
    from rclpy.executors import SingleThreadedExecutor
    env = dict(os.environ)
    # The wall-clock simulator (publish_clock false): a wrench's stamp is then the wall time
    # its odometry was published, which is what the delay is measured against.
    mods = {'vessel_sim': ['-p', 'step_period:=0.01', '-p', 'publish_clock:=false'],
            'trajectory': ['-p', 'publish_period:=0.01', '-p', 'use_sim_time:=false'],
            'dp_controller': ['-p', 'control_period:=0.01', '-p', 'use_sim_time:=false']}
    for extra in mods.values():
        extra += ['-p', f'realtime_priority:={priority}']
    procs = {name: subprocess.Popen(
        [sys.executable, '-m', f'marine_dp.ros.{name}_node', '--ros-args', '--params-file',
         config, *extra], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for name, extra in mods.items()}
    ctx = _fresh_context()
    node = rclpy.create_node('bench_latency', context=ctx)
    delays, sim_ms, measuring = [], [], [False]
    published = _published_times(node, Odometry, 'odom', sim_ms, measuring)
    _measure_at(priority)

    def on_wrench(msg, info):
        # The middleware's reception time, not this callback's: the measuring side's own
        # executor latency stays out of the figure (a callback with message info needs the
        # SingleThreadedExecutor; rclpy's EventsExecutor does not pass it).
        sent = published.pop(ros_io.stamp_to_ns(msg.header.stamp), None)
        if measuring[0] and sent is not None and (msg.wrench.force.x or msg.wrench.force.y
                                                  or msg.wrench.torque.z):
            delays.append((info['received_timestamp'] - sent) * 1e-6)

    node.create_subscription(WrenchStamped, 'wrench', on_wrench, ros_io.INPUT_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    spin_until(ex, lambda: False, warmup, 0.01)
    cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
    t0 = time.monotonic()
    measuring[0] = True
    spin_until(ex, lambda: False, seconds, 0.01)
    measuring[0] = False
    wall = time.monotonic() - t0
    share = {n: (_cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
    rss = {n: _rss_mib(p.pid) for n, p in procs.items()}
    _measure_at(priority, done=True)
    for p in procs.values():
        p.send_signal(2)
    for p in procs.values():
        p.wait(timeout=20)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return delays, sim_ms, share, rss


def _measure_at(priority, done=False):
    """
    Put this process's threads under SCHED_FIFO at ``priority`` (``done``: back to normal).

    With ``priority`` 0 nothing changes (a benchmark run under ``chrt`` keeps its policy).
    """
    from marine_dp.runtime.process import set_normal_scheduling, set_realtime_priority
    if priority and done:
        set_normal_scheduling()
    elif priority:
        set_realtime_priority(priority)


def realtime_priority_permitted(priority):
    """Return '' if this process may use SCHED_FIFO at ``priority``, else the reason."""
    import subprocess
    out = subprocess.run([sys.executable, '-c', 'import sys; from marine_dp.runtime.process '
                          'import set_realtime_priority as s; s(int(sys.argv[1]))',
                          str(priority)], capture_output=True, text=True, timeout=60)
    return '' if out.returncode == 0 else (out.stderr.strip().splitlines() or ['?'])[-1]


def _published_times(node, msg_type, topic, stamp_lag_ms, measuring, keep=1000):
    """
    Subscribe to ``topic``; return ``{header stamp ns: DDS source timestamp ns}``.

    The publish time of each message, as the middleware stamps it at the writer (the
    latency's start); ``stamp_lag_ms`` gets each one's publish time minus its header stamp
    while ``measuring[0]``.  Only the last ``keep`` are kept.
    """
    from marine_dp.ros import io as ros_io
    sent = {}

    def on_message(msg, info):
        stamp = ros_io.stamp_to_ns(msg.header.stamp)
        sent[stamp] = info['source_timestamp']
        if measuring[0]:
            stamp_lag_ms.append((info['source_timestamp'] - stamp) * 1e-6)
        if len(sent) > keep:
            del sent[next(iter(sent))]

    node.create_subscription(msg_type, topic, on_message, ros_io.INPUT_QOS)
    return sent


def cross_process_ping_pong(seconds=10.0, warmup=2.0, rate_hz=100.0, priority=0):
    """
    Return the realtime latency's baseline: a bare answerer in another process (ms).

    Odometry stamped with the wall time of its publish, at ``rate_hz``, to
    ``marine_dp.cli.pong`` (its own process, the EventsExecutor), which sends each back as a
    WrenchStamped; the delay is the answer's reception time by the middleware here minus
    the odometry's publish time (its DDS source timestamp, this node subscribing to its own
    odometry as :func:`realtime_latency` does to the simulator's), as that measures
    ``dp_controller``.  ``priority`` > 0: both processes under SCHED_FIFO at it.
    """
    import subprocess
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from marine_dp.ros import io as ros_io
    from marine_dp.ros.bringup import spin_until
    from rclpy.executors import SingleThreadedExecutor
    proc = subprocess.Popen([sys.executable, '-m', 'marine_dp.cli.pong',
                             str(warmup + seconds + 5.0), str(priority)], env=dict(os.environ),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = _fresh_context()
    node = rclpy.create_node('bench_ping', context=ctx)
    pub = node.create_publisher(Odometry, 'bench_odom', ros_io.STREAM_QOS)
    out, delays, lag, measuring = Odometry(), [], [], [False]
    published = _published_times(node, Odometry, 'bench_odom', lag, measuring)
    _measure_at(priority)

    def tick():
        out.header.stamp = ros_io.ns_to_stamp(time.time_ns())
        pub.publish(out)

    def on_wrench(msg, info):
        sent = published.pop(ros_io.stamp_to_ns(msg.header.stamp), None)
        if measuring[0] and sent is not None:
            delays.append((info['received_timestamp'] - sent) * 1e-6)

    node.create_subscription(WrenchStamped, 'bench_wrench', on_wrench, ros_io.INPUT_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    spin_until(ex, lambda: pub.get_subscription_count() > 0, 20.0, 0.01)
    node.create_timer(1.0 / rate_hz, tick)
    spin_until(ex, lambda: False, warmup, 0.01)
    measuring[0] = True
    spin_until(ex, lambda: False, seconds, 0.01)
    measuring[0] = False
    _measure_at(priority, done=True)
    _end_ping(proc, ex, node, ctx)
    return delays


def cross_process_round_trips(n=3000):
    """
    Round trips per second of a bare Odometry -> WrenchStamped ping-pong across processes.

    The answerer is ``marine_dp.cli.pong`` in its own process (EventsExecutor); here the
    next Odometry goes out as each answer comes (EventsExecutor): the baseline of the
    lockstep loop with one process per node.
    """
    import subprocess
    import rclpy
    from rclpy.task import Future
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from marine_dp.ros import io as ros_io
    from marine_dp.ros.bringup import make_executor, spin_until
    proc = subprocess.Popen([sys.executable, '-m', 'marine_dp.cli.pong', '120'],
                            env=dict(os.environ), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ctx = _fresh_context()
    node = rclpy.create_node('bench_ping', context=ctx)
    pub = node.create_publisher(Odometry, 'bench_odom', ros_io.STREAM_QOS)
    out, count, all_back = Odometry(), [0], Future()

    def on_wrench(msg):
        count[0] += 1
        if count[0] < n:
            out.header.stamp = ros_io.ns_to_stamp(count[0])
            pub.publish(out)
        elif not all_back.done():
            all_back.set_result(True)

    node.create_subscription(WrenchStamped, 'bench_wrench', on_wrench, ros_io.INPUT_QOS)
    ex = make_executor('events', ctx)
    ex.add_node(node)
    spin_until(ex, lambda: pub.get_subscription_count() > 0, 20.0, 0.01)
    spin_until(ex, lambda: False, 1.0, 0.01)  # the answerer's subscription settles
    t0 = time.perf_counter()
    pub.publish(out)
    ex.spin_until_future_complete(all_back, timeout_sec=60.0)
    rate = count[0] / (time.perf_counter() - t0)
    _end_ping(proc, ex, node, ctx)
    return rate


def _end_ping(proc, executor, node, context):
    """Stop the answerer process and this side's executor, node and context."""
    import rclpy
    proc.terminate()
    proc.wait(timeout=20)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def lockstep_processes_rate(config, duration=10.0):
    """
    Return the steps per wall second of the lockstep loop, each node its own process.

    vessel_sim, trajectory and dp_controller as ``ros2 run`` starts them (their default
    EventsExecutor), the reference one step ahead; the rate is vessel_sim's own count over
    its wall time from the first step to the last (its closing log line).
    """
    import re
    import subprocess
    common = ['--ros-args', '--params-file', config, '-p', 'time_mode:=lockstep']
    extra = {'vessel_sim': ['-p', f'duration:={duration}'], 'trajectory': [],
             'dp_controller': []}
    procs = {name: subprocess.Popen(
        [sys.executable, '-m', f'marine_dp.ros.{name}_node', *common, *args],
        env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for name, args in extra.items()}
    outs = {name: p.communicate(timeout=max(120.0, 20 * duration))[0]
            for name, p in procs.items()}
    found = re.search(r'(\d+) lockstep steps, (\d+) steps per wall second', outs['vessel_sim'])
    return float(found.group(2)) if found else float('nan')


def _rss_mib(pid):
    """Resident set size of process ``pid`` (MiB), from /proc."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def recorder_throughput(rate_hz, seconds=5.0):
    """
    Kept messages of the recorder and of a bare counting subscriber on one stream.

    A separate process publishes small messages (rosgraph_msgs/Clock) at ``rate_hz``;
    here one EventsExecutor spins a bare subscriber that only counts and the recorder.
    Returns ``(sent, bare kept, recorder kept)``.
    """
    import subprocess
    import tempfile
    import rclpy
    from marine_dp.ros import io as ros_io
    from marine_dp.ros.bringup import make_executor, parameter_overrides, spin_until
    from marine_dp.ros.recorder_node import RecorderNode
    from rosgraph_msgs.msg import Clock
    ctx = _fresh_context()
    counted = [0]
    bare = rclpy.create_node('bench_bare', context=ctx)
    bare.create_subscription(Clock, 'bench_stream', lambda m: counted.__setitem__(
        0, counted[0] + 1), ros_io.STREAM_QOS)
    with tempfile.TemporaryDirectory() as tmp:
        rec = RecorderNode(context=ctx, parameter_overrides=parameter_overrides({
            'output': os.path.join(tmp, 'bag'), 'topics': ['bench_stream'],
            'discovery_period': 0.05, 'source_timestamps': False}))
        ex = make_executor('events', ctx)
        ex.add_node(bare)
        ex.add_node(rec)
        proc = subprocess.Popen([sys.executable, '-m', 'marine_dp.cli.blaster', str(rate_hz),
                                 str(seconds)],
                                stdout=subprocess.PIPE, text=True, env=dict(os.environ))
        while proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        spin_until(ex, lambda: False, 0.5, 0.01)
        sent = int(proc.stdout.read().strip() or 0)
        kept = rec.received.get(rec.resolve_topic_name('bench_stream'), 0)
        ex.shutdown()
        rec.close()
        rec.destroy_node()
    bare.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return sent, counted[0], kept


def recording_figures(config):
    """Print the recorder and report figures of the recording issue."""
    import shutil
    import tempfile
    print('\nRecorder against a bare subscriber on the same stream (small messages, 5 s)')
    for rate in (1000, 5000, 10000, 20000):
        sent, bare, kept = recorder_throughput(rate)
        ratio = kept / bare if bare else float('nan')
        print(f'  offered {rate:6d}/s: sent {sent / 5:8.0f}/s, bare subscriber kept '
              f'{bare / 5:8.0f}/s, recorder kept {kept / 5:8.0f}/s, ratio {ratio:.2f} '
              f'(target >= 0.80: {verdict(ratio >= 0.8)})')
        figure(f'recorder.kept_per_s.at_{rate}', kept / 5, 'messages/s', baseline=bare / 5,
               note='baseline: a bare counting subscriber on the same stream')
    from marine_dp.cli.paper_run import record_run
    from marine_dp.recording.report import write_report
    tmp = tempfile.mkdtemp()
    try:
        t0 = time.perf_counter()
        bag = record_run(config, os.path.join(tmp, 'bag'), 5, 50.0, show_progress=False)
        t_rec = time.perf_counter() - t0
        t0 = time.perf_counter()
        write_report([bag], os.path.join(tmp, 'report'))
        t_rep = time.perf_counter() - t0
        from marine_dp.recording.bag import open_bag
        n = sum(open_bag(bag).message_counts().values())
        print(f'\nSection 5 (h = 5, 50 s, 1 kHz) recorded in lockstep: {t_rec:.1f} s wall, '
              f'{n} messages; report (metrics, 5 figures): {t_rep:.1f} s')
        figure('recording.section5_lockstep_wall_s', t_rec, 's')
        figure('recording.report_wall_s', t_rep, 's')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


#: Interleaved (baseline, loop) measurements behind each lockstep ratio.
PAIRS = 3


def paired(baseline, loop, pairs=PAIRS):
    """
    Measure ``baseline()`` then ``loop()``, ``pairs`` times; return the medians and ratios.

    Returns ``(median baseline, median loop, [loop / baseline of each pair])``.  This
    machine's speed drifts by up to two times within minutes (docs/performance.md): one baseline
    then one loop can put a slow minute on one side only.  The two of a pair run seconds
    apart, and the figure is the median of the pairs' ratios.
    """
    bases, loops = [], []
    for _ in range(pairs):
        bases.append(baseline())
        loops.append(loop())
    return (statistics.median(bases), statistics.median(loops),
            [v / b for v, b in zip(loops, bases)])


def _ratio_figures(key, base, loop, ratios, note):
    """Record ``key.steps_per_s`` and ``key.ratio_to_ping_pong`` of :func:`paired`."""
    figure(f'{key}.steps_per_s', loop, 'steps/s', baseline=base, note=note)
    return figure(f'{key}.ratio_to_ping_pong', statistics.median(ratios), '1', target=0.5,
                  better='higher', samples=ratios,
                  note=f'median of {len(ratios)} interleaved pairs')


def ros_figures(config, duration):
    """Print the ROS figures of the nodes issue."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 200))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    print(f'\nLockstep loop against a bare rclpy ping-pong (one process, one executor; '
          f'{PAIRS} pairs, each the ping-pong then the loop: medians)')
    for kind in ('events', 'single'):
        base, loop, ratios = paired(lambda: ping_pong_rate(kind),
                                    lambda: lockstep_rate(config, kind, 2.0)[0])
        ratio = _ratio_figures(f'lockstep.{kind}', base, loop, ratios,
                               'baseline: bare ping-pong round trips/s, same executor')
        print(f'  {kind:6s} executor: ping-pong {base:8.0f} round trips/s, lockstep loop '
              f'{loop:7.0f} steps/s, ratio {ratio:.2f} (pairs '
              f'{" / ".join(f"{r:.2f}" for r in ratios)}; target >= 0.50: '
              f'{verdict(ratio >= 0.5)})')
    base, loop, ratios = paired(cross_process_round_trips,
                                lambda: lockstep_processes_rate(config, 5.0))
    ratio = _ratio_figures('lockstep.processes', base, loop, ratios,
                           'baseline: a bare ping-pong across two processes '
                           '(marine_dp.cli.pong)')
    print(f'  one process per node (EventsExecutor each): cross-process ping-pong {base:8.0f} '
          f'round trips/s, lockstep loop {loop:7.0f} steps/s, ratio {ratio:.2f} (pairs '
          f'{" / ".join(f"{r:.2f}" for r in ratios)}; target >= 0.50: '
          f'{verdict(ratio >= 0.5)})')
    steps, wall = lockstep_rate(config, 'events', duration)
    print(f'  Section 5 in lockstep, {duration:g} s at 1 kHz, events executor: {wall:.1f} s '
          f'wall, {duration / wall:.2f}x real time (target > 1: {verdict(duration / wall > 1)})')
    figure('lockstep.section5_realtime_factor', duration / wall, 'x real time', target=1.0,
           better='higher')
    delays, sim_ms, share, rss = realtime_latency(config)
    if delays:
        p50, p99 = np.percentile(delays, [50, 99])
        print(f'\nRealtime, 100 Hz, one process per node: {len(delays)} wrenches, odometry '
              f'publish to wrench arrival p50 {p50:.3f} ms, p99 {p99:.3f} ms '
              f'(targets p50 < 0.25 ms: {verdict(p50 < 0.25)}, p99 < 0.5 ms: '
              f'{verdict(p99 < 0.5)})')
        s50, s99 = np.percentile(sim_ms, [50, 99])
        print(f'  before that, the simulator from the step\'s stamp to its odometry\'s publish '
              f'(its plant step): p50 {s50:.3f} ms, p99 {s99:.3f} ms')
        figure('realtime.sim_stamp_to_publish_p50_ms', s50, 'ms')
        figure('realtime.sim_stamp_to_publish_p99_ms', s99, 'ms')
        base = cross_process_ping_pong()
        b50, b99 = np.percentile(base, [50, 99]) if base else (float('nan'),) * 2
        print(f'  baseline, a bare answerer in its own process measured alike: {len(base)} '
              f'answers, p50 {b50:.3f} ms, p99 {b99:.3f} ms')
        figure('realtime.latency_p50_ms', p50, 'ms', baseline=b50, target=0.25,
               note='baseline: a bare cross-process ping-pong (marine_dp.cli.pong)')
        figure('realtime.latency_p99_ms', p99, 'ms', baseline=b99, target=0.5)
    else:
        print('\nRealtime, 100 Hz: no wrench arrived (the nodes did not connect)')
    realtime_priority_figures(config, 50)
    late_wrench_figure(config, duration)
    print('  CPU share: ' + ', '.join(f'{n} {100 * s:.1f} %' for n, s in share.items()))
    print('  resident memory: ' + ', '.join(f'{n} {m:.1f} MiB' for n, m in rss.items()))
    for n in share:
        figure(f'realtime.cpu_share.{n}', share[n], 'share of one core')
        figure(f'realtime.rss_mib.{n}', rss[n], 'MiB')
    recording_figures(config)


def late_wrench_figure(config, duration):
    """
    Print the share of late wrenches of marine_dp_realtime's run (marine_dp_realtime).

    100 Hz on the simulator's clock, one process per node with the recorder, ``duration``
    simulated seconds: the steps the simulator integrated before the answer to the state
    before had come (it holds the last wrench), from its ``/diagnostics``.  A timing figure
    (it grows with the machine's load), so measured here, not asserted in test_realtime.
    """
    import tempfile
    from marine_dp.cli import realtime_run
    with tempfile.TemporaryDirectory() as tmp:
        bag, _ = realtime_run.run(config, 100.0, duration, 'default', os.path.join(tmp, 'rt'),
                                  log=lambda *_: None)
        s = realtime_run.analyse(bag, config, 100.0)
    share = s['late_wrenches'] / max(s['steps'], 1)
    print(f"  marine_dp_realtime's run (marine_dp_realtime, {duration:g} s, the simulator's "
          f"clock): {s['late_wrenches']} late wrenches in {s['steps']} steps, "
          f'{100 * share:.2f} % (target < 1 %: {verdict(share < 0.01)}), real-time factor '
          f"{s['real_time_factor']}")
    figure('realtime.late_wrench_share', share, '1', target=0.01,
           note="marine_dp_realtime's run at 100 Hz: steps integrated with a held wrench")


def realtime_priority_figures(config, priority):
    """Print the realtime latency with every process under SCHED_FIFO at ``priority``."""
    why = realtime_priority_permitted(priority)
    if why:
        print(f'  with realtime_priority {priority}: not measured, SCHED_FIFO is not '
              f'permitted here ({why})')
        return
    from marine_dp.cli import process_pool
    # Measured from a fresh process: every thread of the measuring side goes SCHED_FIFO
    # while it measures, and this one has threads of its own by now (earlier figures').
    # Measured from here once, the bare answerer's p99 came out 235 ms; from fresh
    # processes 0.64-3.6 ms (5 runs).
    with process_pool(1) as pool:
        delays, base = pool.submit(_fifo_latency, config, priority,
                                   os.environ.get('ROS_DOMAIN_ID')).result()
    if not delays or not base:
        print(f'  with realtime_priority {priority}: no wrench arrived')
        return
    p50, p99 = np.percentile(delays, [50, 99])
    b50, b99 = np.percentile(base, [50, 99])
    print(f'  with realtime_priority {priority} (every node, and the measuring side, '
          f'SCHED_FIFO): p50 {p50:.3f} ms, p99 {p99:.3f} ms; the bare answerer alike p50 '
          f'{b50:.3f} ms, p99 {b99:.3f} ms')
    key = f'realtime.fifo{priority}'
    figure(f'{key}.latency_p50_ms', p50, 'ms', baseline=b50, target=0.25,
           note='baseline: the bare answerer, both processes under SCHED_FIFO')
    figure(f'{key}.latency_p99_ms', p99, 'ms', baseline=b99, target=0.5)


def _fifo_latency(config, priority, domain):
    """Return the loop's and the bare answerer's delays (ms) at ``priority`` (a worker)."""
    if domain:
        os.environ['ROS_DOMAIN_ID'] = domain
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    delays = realtime_latency(config, priority=priority)[0]
    return delays, cross_process_ping_pong(priority=priority)


def batch_overrides(runs, seed=0):
    """Per-run overrides of Section 5: a start offset and the disturbance's phases."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        offset = rng.normal(0.0, [0.2, 0.2, 0.1])
        out.append({'vessel_sim': {
            'initial_eta': (np.array([1.0, -1.0, 1.0]) + offset).tolist(),
            'disturbance.type': 'sinusoids', 'disturbance.amplitude': [1.0, 1.0, 1.0],
            'disturbance.frequency': [1.0, 1.0, 1.0],
            'disturbance.phase': rng.uniform(0.0, 2.0 * math.pi, 3).tolist()}})
    return out


def _single_runs(config, overrides, duration):
    """Run each override singly (SampledLoop, the law alone); return the final states."""
    finals = []
    for o in overrides:
        loop = SampledLoop(Scenario.from_file(config, o), supervised=False)
        loop.run(duration, record=False)
        finals.append(loop.plant.x.copy())
    return finals


def _batch_runs(config, overrides, duration):
    """Run the overrides as one batch (BatchLoop); return the final states."""
    from marine_dp.core.batch import BatchLoop
    loop = BatchLoop([Scenario.from_file(config, o) for o in overrides])
    loop.run(duration, record=False)
    return list(np.stack(loop.x, axis=-1))


def batch_figures(config, runs, duration, workers):
    """Print (and return) the batch engine's throughput against the process pool's."""
    from marine_dp.cli import process_pool
    overrides = batch_overrides(runs)
    # Both split the runs into the same contiguous shares, one per worker.
    shares = [overrides[i::workers] for i in range(workers)]
    out = {}
    print(f'Batch engine against a process pool of the single-run loop: {runs} runs of '
          f'{duration:g} s (Section 5 at 1 kHz, each its own start and disturbance phases), '
          f'{workers} workers each')
    for name, fn in (('batch', _batch_runs), ('pool', _single_runs)):
        t0 = time.perf_counter()
        with process_pool(workers) as pool:
            parts = list(pool.map(fn, [config] * workers, shares, [duration] * workers))
        wall = time.perf_counter() - t0
        finals = [None] * runs
        for i, part in enumerate(parts):
            finals[i::workers] = part
        out[name] = {'wall_s': wall, 'sim_s_per_wall_s': runs * duration / wall,
                     'finals': np.array(finals)}
        print(f'  {name:5s}: {wall:8.1f} s wall, {runs * duration / wall:8.1f} simulated s '
              'per wall s')
    ratio = out['batch']['sim_s_per_wall_s'] / out['pool']['sim_s_per_wall_s']
    diff = float(np.abs(out['batch']['finals'] - out['pool']['finals']).max())
    print(f'  ratio batch / pool: {ratio:.1f} (target >= 10: {verdict(ratio >= 10.0)}); '
          f'largest difference of the final states: {diff:.3g}')
    figure('batch.sim_s_per_wall_s', out['batch']['sim_s_per_wall_s'], 'simulated s / wall s',
           baseline=out['pool']['sim_s_per_wall_s'],
           note=f'baseline: a process pool of the single-run loop; {runs} runs of '
                f'{duration:g} s, {workers} workers')
    figure('batch.ratio_to_pool', ratio, '1', target=10.0, better='higher')
    figure('batch.final_state_difference', diff, 'm, rad, m/s, rad/s')
    return {'batch_sim_s_per_wall_s': out['batch']['sim_s_per_wall_s'],
            'pool_sim_s_per_wall_s': out['pool']['sim_s_per_wall_s'], 'ratio': ratio,
            'final_state_difference': diff}


@exits_on_config_error('marine_dp_benchmark')
def main(argv=None):
    """Print the figures."""
    parser = argparse.ArgumentParser(description='marine_dp speed figures')
    parser.add_argument('--config', default=None)
    parser.add_argument('--quick', action='store_true', help='10 s runs instead of 50 s')
    parser.add_argument('--no-ros', action='store_true', help='only the core figures')
    parser.add_argument('--ros-only', action='store_true', help='only the ROS figures')
    parser.add_argument('--batch', action='store_true',
                        help='instead: the batch engine against a process pool')
    parser.add_argument('--batch-runs', type=int, default=200)
    parser.add_argument('--batch-duration', type=float, default=300.0)
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--json', metavar='FILE', default=None,
                        help='also write every figure, its baseline and target to FILE')
    parser.add_argument('--markdown', metavar='JSON', default=None,
                        help="instead: print the table of a --json FILE's figures "
                             '(docs/performance.md)')
    args = parser.parse_args(argv)
    if args.markdown:
        print(figures_table(args.markdown), end='')
        return 0
    try:
        if args.batch:
            batch_figures(args.config or default_config(), args.batch_runs,
                          args.batch_duration, args.workers)
        else:
            core_and_ros_figures(args)
    finally:
        if args.json:
            write_json(args.json, argv)
    return 0


def figures_table(path):
    """
    Return the Markdown table of the figures in a ``--json`` file, with its run's header.

    One row a figure: its key, value and unit, the baseline of the same run and the ratio
    to it, the target and whether it was met, the note.
    """
    import json
    from marine_dp.core.errors import ConfigError
    try:
        with open(path, encoding='utf-8') as f:
            doc = json.load(f)
        figures, machine = doc['figures'], doc['machine']
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError('--markdown', f'{path} is not a benchmark --json file ({exc})')

    def num(v):
        return f'{v:.4g}'
    out = [f"`{' '.join(doc['command'])}`, {doc['date_utc']}, {machine['cpus']} CPUs, "
           f"Python {machine['python']}, {machine['platform']}.", '',
           '| figure | value | baseline | ratio | target | met | note |',
           '|---|---|---|---|---|---|---|']
    for key in sorted(figures):
        e = figures[key]
        base = e.get('baseline')
        ratio = num(e['value'] / base) if base else ''
        target = '' if 'target' not in e else num(e['target'])
        met = '' if 'meets_target' not in e else ('meets' if e['meets_target'] else 'MISSES')
        note = e.get('note', '').replace('|', '\\|')
        unit = '' if e['unit'] == '1' else f" {e['unit']}"  # '1': a plain ratio
        out.append(f"| `{key}` | {num(e['value'])}{unit} | "
                   f"{'' if base is None else num(base)} | {ratio} | {target} | {met} | "
                   f'{note} |')
    return '\n'.join(out) + '\n'


def write_json(path, argv):
    """Write FIGURES with the machine and the command line (docs/performance.md: the keys)."""
    import json
    import platform
    doc = {'schema': 1, 'command': ['marine_dp_benchmark', *(sys.argv[1:] if argv is None
                                                             else argv)],
           'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
           'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                       'platform': platform.platform()},
           'figures': FIGURES}
    with open(path, 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=2, sort_keys=True)
    print(f'\nwrote {os.path.abspath(path)}')


def core_and_ros_figures(args):
    """Print the default figures: controller, offline loop, sea, allocation, observer, ROS."""
    if args.ros_only:
        ros_figures(args.config or default_config(), 10.0 if args.quick else 50.0)
        return
    scenario = Scenario.from_file(args.config or default_config())
    duration = 10.0 if args.quick else 50.0

    print('Controller step (the best of 30 rounds of 200 steps, every case in each round; '
          'the law, then supervised as the node runs it)')
    step = controller_step_us(scenario)
    us = {h: v for (h, supervised), v in step.items() if not supervised}
    sup = {h: v for (h, supervised), v in step.items() if supervised}
    for h, v in us.items():
        print(f'  h = {h:2d}: {v:7.2f} us/step, supervised {sup[h]:7.2f} us/step '
              f'(ratio {sup[h] / v:.2f})')
        figure(f'controller_step.h{h}_us', v, 'us', target=10.0 if h == 5 else None)
        figure(f'controller_step.h{h}_supervised_us', sup[h], 'us', baseline=v)
    # Linear growth: the cost per harmonic from 20 to 50 is no steeper than from 5 to 20
    # (50 % slack for timer noise, 0.05 us absolute).
    slope_low, slope_high = (us[20] - us[5]) / 15.0, (us[50] - us[20]) / 30.0
    linear = slope_high <= 1.5 * slope_low + 0.05
    figure('controller_step.us_per_harmonic_5_to_20', slope_low, 'us')
    figure('controller_step.us_per_harmonic_20_to_50', slope_high, 'us',
           baseline=slope_low, note='linear in h: at most 1.5 x the baseline + 0.05 us')
    print(f'  target h = 5 <= 10 us: {verdict(us[5] <= 10.0)}; cost per harmonic '
          f'{slope_low:.3f} us (5->20), {slope_high:.3f} us (20->50): '
          f'{"linear" if linear else "steeper than linear"}')

    print(f"\nSection 5 run, h = 5, {duration:g} s, the paper's law (as solve_ivp integrates it)")
    paper = Scenario.from_file(args.config or default_config(),
                               {'dp_controller': LAW_PRESETS['paper']})
    wall, m = offline_run(paper, duration)
    base_wall, base_m = solve_ivp_run(paper, duration)
    rtf = duration / wall
    print(f'  sampled loop at 1 kHz (RK4 plant): {wall:7.2f} s wall, {rtf:6.1f}x real time')
    print(f'  baseline solve_ivp RK45 rtol 1e-8: {base_wall:7.2f} s wall, '
          f'{duration / base_wall:6.1f}x real time')
    print(f'  ratio baseline / sampled loop: {base_wall / wall:.2f}')
    worst = 0.0
    for d in DOF:
        r = m[d]['l2_z1'] / base_m[d]['l2_z1'] - 1.0
        worst = max(worst, abs(r))
        print(f'  L2 z1 {d:3s}: {m[d]["l2_z1"]:.5f} vs {base_m[d]["l2_z1"]:.5f} '
              f'({100 * r:+.3f} %)')
    print(f'  target >= 50x real time: {verdict(rtf >= 50.0)}; '
          f'L2 within 1 % of solve_ivp: {verdict(worst <= 0.01)}')
    figure('offline_1khz.realtime_factor', rtf, 'x real time', baseline=duration / base_wall,
           target=50.0, better='higher', note='baseline: solve_ivp RK45 rtol 1e-8')
    figure('offline_1khz.l2_z1_worst_relative_to_solve_ivp', worst, '1', target=0.01)
    sea_figures(args.config or default_config(), duration)
    allocation_figures()
    observer_figures(args.config or default_config())
    if not args.no_ros:
        ros_figures(args.config or default_config(), duration)
    return 0


def sea_figures(config, duration):
    """Print the cost of the environment: the offline step with and without the sea."""
    import os
    vessel = os.path.join(os.path.dirname(config), 'vessels', 'cybership2.yaml')
    common = {'integration_step': 0.001, 'step_period': 0.001}

    def wall(sim):
        from marine_dp.core.sensors import make_sensors
        sc = Scenario.from_file([config, vessel], {
            'vessel_sim': {**common, **sim}, 'trajectory': {'reference.type': 'setpoint'},
            'dp_controller': {'control_period': 0.001}})
        loop = SampledLoop(sc)
        sensors = make_sensors(sc.sim_params)  # sampled every step, as vessel_sim does
        plant = loop.plant
        t0 = time.perf_counter()
        for _ in range(int(round(duration / 5.0 / 0.001))):
            loop.step()
            if sensors is not None:
                sensors.sample(plant.t, plant.eta, plant.nu,
                               lambda: plant.sea.wave_motion(plant.t, plant.x[2]))
        return time.perf_counter() - t0
    runs = {'paper': [], 'hull': [], 'sea': []}
    for _ in range(3):  # interleaved, median of three: the same machine load for all
        runs['paper'].append(wall({'coriolis': False, 'quadratic_damping': [0.0, 0.0, 0.0]}))
        runs['hull'].append(wall({}))
        runs['sea'].append(wall({'environment.sea_state': 'moderate',
                                 'current.speed_sigma': 0.01, 'sensors.enabled': True,
                                 'sensors.gnss.rate': 5.0, 'sensors.gnss.sigma': 0.01,
                                 'sensors.gnss.bias_sigma': 0.01, 'sensors.compass.rate': 50.0,
                                 'sensors.compass.sigma': 0.001, 'sensors.gyro.enabled': True,
                                 'sensors.velocity.enabled': True}))
    med = {k: statistics.median(v) for k, v in runs.items()}
    print(f'\nThe sea (CyberShip II, 1 kHz plant and control, {duration / 5.0:g} s, median of 3)')
    print(f"  the paper's plant (M, D only):        {med['paper']:6.2f} s wall")
    print(f"  + Coriolis, quadratic damping (hull): {med['hull']:6.2f} s wall "
          f"(ratio {med['hull'] / med['paper']:.2f})")
    print(f"  + current, wind, waves, sensors:       {med['sea']:6.2f} s wall "
          f"(ratio to the hull alone {med['sea'] / med['hull']:.2f})")
    print(f"  target the sea <= 1.5 x without it: {verdict(med['sea'] <= 1.5 * med['hull'])}")
    figure('sea.wall_ratio_to_hull', med['sea'] / med['hull'], '1', target=1.5,
           note='baseline: the same run with the hull terms only')


def allocation_figures(n=500):
    """Print the time of one thrust allocation, DAQP against scipy's SLSQP."""
    from marine_dp.core.allocation import Allocator, Thruster
    rad = math.radians(30.0)
    layout = [Thruster('bow1', 'tunnel', (30.0, 0.0), 0.5 * math.pi, 150e3, -150e3, 1e5, 0.0),
              Thruster('bow2', 'tunnel', (22.0, 0.0), 0.5 * math.pi, 150e3, -150e3, 1e5, 0.0),
              Thruster('aft_port', 'azimuth', (-33.0, -6.0), 0.0, 450e3, 0.0, 3e5, rad),
              Thruster('aft_stbd', 'azimuth', (-33.0, 6.0), 0.0, 450e3, 0.0, 3e5, rad)]
    rng = np.random.default_rng(0)
    taus = rng.normal(size=(n, 3)) * np.array([3e5, 2e5, 1e7])  # some beyond reach
    print('\nThrust allocation (2 tunnels + 2 azimuths, 10 Hz rate limits, '
          f'{n} random wrenches, some beyond reach)')
    us = {}
    for solver in ('daqp', 'slsqp'):
        alloc = Allocator(layout, 0.1, solver=solver)
        t0 = time.perf_counter()
        failed = sum(not alloc.allocate(tau).ok for tau in taus)
        us[solver] = (time.perf_counter() - t0) / n * 1e6
        print(f'  {solver:5s}: {us[solver]:8.1f} us per allocation, {failed} not solved')
    print(f"  ratio slsqp / daqp: {us['slsqp'] / us['daqp']:.1f}; target daqp <= 300 us: "
          f"{verdict(us['daqp'] <= 300.0)}")
    figure('allocation.daqp_us', us['daqp'], 'us', baseline=us['slsqp'], target=300.0,
           note='baseline: scipy SLSQP on the same programme')


def observer_figures(config, steps=5000):
    """Print the time of one state-estimator step against a bare covariance propagation."""
    import os
    from marine_dp.core.observer import Estimator
    files = [config, os.path.join(os.path.dirname(config), 'vessels', 'supply_vessel.yaml')]
    sc = Scenario.from_file(files, {'state_estimator': {'control_period': 0.02,
                                                        'waves.sea_state': 'moderate'}})
    est = Estimator(sc.sections['state_estimator'])
    rng = np.random.default_rng(1)
    # 50 Hz steps, a 10 Hz compass with gyro and a 1 Hz GNSS, as the tests' vessel.
    schedule = []
    for k in range(steps):
        pending = {'gnss': [], 'imu': [], 'velocity': []}
        if k % 50 == 0:
            pending['gnss'].append((k, (tuple(rng.normal(0.0, 0.5, 2)), (0.25, 0.25))))
        if k % 5 == 0:
            pending['imu'].append((k, (float(rng.normal(0.0, 0.002)), 4e-6, 0.0, 2.5e-7)))
        schedule.append(pending)
    tau = np.array([1e4, 2e4, 1e5])
    est.step(0, tau, schedule[0])
    t0 = time.perf_counter()
    for k in range(1, steps):
        est.step(k * 20_000_000, tau, schedule[k])
    mean = (time.perf_counter() - t0) / (steps - 1) * 1e6
    full = {'gnss': schedule[0]['gnss'], 'imu': schedule[0]['imu'], 'velocity': []}
    t0 = time.perf_counter()
    for k in range(steps, steps + 1000):
        est.step(k * 20_000_000, tau, full)
    worst = (time.perf_counter() - t0) / 1000 * 1e6
    F, P = np.eye(15), est.observer.P.copy()
    t0 = time.perf_counter()
    for _ in range(steps):
        P = F @ P @ F.T
    floor = (time.perf_counter() - t0) / steps * 1e6
    print('\nState estimator (EKF, 15 states; 50 Hz steps, compass + gyro 10 Hz, GNSS 1 Hz)')
    print(f'  mean step: {mean:6.1f} us; a step with every sensor at once: {worst:6.1f} us')
    print(f'  baseline F P F^T alone (numpy, 15 x 15): {floor:5.1f} us; ratio {mean / floor:.1f}')
    print(f'  target mean step <= 50 us: {verdict(mean <= 50.0)}')
    figure('observer.mean_step_us', mean, 'us', baseline=floor, target=50.0,
           note='baseline: F P F^T alone')
    figure('observer.all_sensors_step_us', worst, 'us', baseline=floor)


if __name__ == '__main__':
    raise SystemExit(main())
