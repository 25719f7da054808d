"""A node's own process: realtime_priority (SCHED_FIFO on every thread), as ros2 run runs it."""

import os
import signal
import subprocess
import sys
import textwrap
import time

from marine_dp.core.errors import ConfigError
from marine_dp.runtime import process
import pytest

pytestmark = pytest.mark.ros  # starts the package's nodes as processes

ROOT = os.path.join(os.path.dirname(__file__), '..')


@pytest.mark.parametrize('bad', [100, -1, 1.5, True, '10'])
def test_a_priority_out_of_range_is_refused_naming_the_parameter(bad):
    with pytest.raises(ConfigError, match='0..99') as info:
        process.set_realtime_priority(bad)
    assert info.value.name == 'realtime_priority'


def test_zero_leaves_the_scheduling_as_it_is():
    before = process.scheduling()
    assert process.set_realtime_priority(0) == 0
    after = process.scheduling()
    common = set(before) & set(after)  # the threads alive at both looks
    assert {t: after[t] for t in common} == {t: before[t] for t in common}


def test_not_permitted_is_refused_with_what_to_do(monkeypatch):
    # As a user without CAP_SYS_NICE: the kernel's EPERM (faked here, nothing is changed).
    def refuse(tid, policy, param):
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    with pytest.raises(ConfigError, match='not permitted .*CAP_SYS_NICE') as info:
        process.set_realtime_priority(10)
    assert info.value.name == 'realtime_priority'


CHILD = textwrap.dedent('''
    import json, os, threading
    from marine_dp.runtime import process
    from marine_dp.core.errors import ConfigError
    stop = threading.Event()
    before = threading.Thread(target=stop.wait)
    before.start()
    try:
        n = process.set_realtime_priority(17)
    except ConfigError as exc:
        print(json.dumps({'refused': str(exc)}))
        raise SystemExit(0)
    after = threading.Thread(target=stop.wait)
    after.start()
    ids = {'main': threading.get_native_id(), 'before': before.native_id,
           'after': after.native_id}
    print(json.dumps({'set': n, 'ids': ids, 'sched': process.scheduling()}))
    stop.set()
''')


def test_every_thread_runs_sched_fifo_and_later_threads_inherit_it():
    # In a process of its own (this one keeps its scheduling): a thread started before the
    # call and one started after, with the main thread, all SCHED_FIFO at 17.
    import json
    out = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    if 'refused' in got:  # no CAP_SYS_NICE here: the refusal is what a user gets
        assert got['refused'].startswith('realtime_priority: SCHED_FIFO at 17 is not permitted')
        pytest.skip('not permitted to use SCHED_FIFO here: ' + got['refused'])
    sched = {int(t): tuple(v) for t, v in got['sched'].items()}
    assert got['set'] >= 2
    for name, tid in got['ids'].items():
        assert sched[tid] == (os.SCHED_FIFO, 17), name
    assert all(v == (os.SCHED_FIFO, 17) for v in sched.values())


def _node(*args):
    env = dict(os.environ)
    return subprocess.Popen([sys.executable, '-m', 'marine_dp.ros.entry', 'trajectory',
                             '--ros-args', '--params-file',
                             os.path.join(ROOT, 'config', 'paper.yaml'), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)


def _line_with(proc, words, seconds=30.0):
    """Return the node's first output line holding one of ``words`` ('' if none in time)."""
    import selectors
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if not sel.select(timeout=max(0.0, end - time.monotonic())):
            break
        line = proc.stdout.readline()
        if not line:
            break
        if any(w in line for w in words):
            return line
    return ''


def test_a_node_process_with_realtime_priority_runs_every_thread_sched_fifo():
    # As ros2 run starts it: every thread of the process, the middleware's included, at the
    # priority asked for; it says so; SIGINT ends it with 0.
    proc = _node('-p', 'realtime_priority:=23')
    try:
        line = _line_with(proc, ('realtime_priority', 'refusing'))
        if 'not permitted' in line:
            proc.wait(timeout=30)
            assert proc.returncode == 2 and 'refusing to start: realtime_priority' in line
            pytest.skip('not permitted to use SCHED_FIFO here: ' + line)
        assert 'realtime_priority 23: SCHED_FIFO on every thread' in line, line
        time.sleep(0.5)  # threads the node starts after the call inherit the policy
        sched = process.scheduling(f'/proc/{proc.pid}/task')
        assert len(sched) > 3 and set(sched.values()) == {(os.SCHED_FIFO, 23)}, sched
    finally:
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, rest


def test_a_node_process_without_it_keeps_the_normal_scheduling():
    proc = _node()
    try:
        end = time.monotonic() + 30
        while len(process.scheduling(f'/proc/{proc.pid}/task')) < 4:
            assert time.monotonic() < end and proc.poll() is None, 'the node did not start'
            time.sleep(0.1)
        time.sleep(0.5)
        sched = process.scheduling(f'/proc/{proc.pid}/task')
        assert {policy for policy, _ in sched.values()} == {os.SCHED_OTHER}, sched
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0 and 'realtime_priority' not in out, out


def test_a_priority_out_of_range_stops_the_node_at_start_with_the_reason():
    proc = _node('-p', 'realtime_priority:=120')
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert 'refusing to start: realtime_priority' in out and 'out of range' in out, out


def test_dp_demo_takes_the_highest_priority_its_nodes_ask_for():
    # Three nodes, one process, one scheduling: dp_controller's 21 (the others 0) applies.
    out = subprocess.run([sys.executable, '-m', 'marine_dp.ros.bringup', '--ros-args',
                          '--params-file', os.path.join(ROOT, 'config', 'paper.yaml'),
                          '-p', 'time_mode:=lockstep', '-p', 'vessel_sim:duration:=0.2',
                          '-p', 'dp_controller:realtime_priority:=21'],
                         capture_output=True, text=True, timeout=120, env=dict(os.environ))
    text = out.stdout + out.stderr
    if 'not permitted' in text:
        assert out.returncode == 2 and 'refusing to start: realtime_priority' in text
        pytest.skip('not permitted to use SCHED_FIFO here')
    assert out.returncode == 0, text
    assert '[dp_controller]: realtime_priority 21: SCHED_FIFO on every thread' in text, text
    assert 'simulated 0.2 s: done' in text, text
