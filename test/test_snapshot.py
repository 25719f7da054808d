"""The controller's snapshot: written atomically, resumed only by the controller it is of."""

import json
import os
import signal
import subprocess
import sys
import time

from hypothesis import given, settings, strategies as st
from marine_dp.config import schema
from marine_dp.core.controller import adaptive_state, restore_adaptive_state
from marine_dp.core.errors import ConfigError
from marine_dp.core.simulation import Scenario
from marine_dp.runtime import snapshot
from marine_dp.runtime.controller import ControllerRuntime
import numpy as np
import pytest

from conftest import CONFIG

MS = 10 ** 6
ETA, NU = np.array([0.3, -0.2, 0.1]), np.array([0.05, 0.02, -0.01])


def run_lockstep(rt, paper, first, n):
    """Step ``rt`` in lockstep from step ``first`` for ``n`` steps; return the last wrench."""
    tau = None
    for k in range(first, first + n):
        stamp = k * MS
        eta = ETA + 0.01 * np.sin(0.01 * k)
        rt.on_odom(stamp, eta, NU, 0)
        for event in rt.on_reference(stamp, paper.reference(stamp * 1e-9), 0):
            if event[0] == 'wrench':
                tau = event[2]
    return tau


@pytest.fixture
def keep(paper, tmp_path):
    """Return the paper's controller parameters with a snapshot file every 0.1 s."""
    return {**paper.controller_params, 'time_mode': 'lockstep',
            'snapshot.file': str(tmp_path / 'snap.json'), 'snapshot.period': 0.1}


def test_a_restart_resumes_what_was_learned_bit_for_bit(paper, keep):
    first = ControllerRuntime(keep)
    assert first.snapshot_message[0] == 'none'
    run_lockstep(first, paper, 0, 301)  # snapshots at 0, 0.1, 0.2 and 0.3 s
    assert first.snapshot.written == 4
    learned = adaptive_state(first.controller)
    assert np.abs(learned['W']).max() > 0.0  # the weights moved: there is something to keep
    second = ControllerRuntime(keep)
    outcome, line = second.snapshot_message
    assert outcome == 'resumed', line
    assert 'resumed the adaptive estimates' in line and 'after 301 steps' in line
    for name, value in adaptive_state(second.controller).items():
        np.testing.assert_array_equal(value, learned[name])
    # The restarted controller commands what the one before would have from the same state.
    a = run_lockstep(first, paper, 301, 1)
    b = run_lockstep(second, paper, 301, 1)
    np.testing.assert_array_equal(a, b)
    fresh = ControllerRuntime({**keep, 'snapshot.file': ''})
    assert fresh.snapshot_message[0] == 'off'
    assert not np.array_equal(run_lockstep(fresh, paper, 301, 1), a)
    values = dict(second.diagnostics()[2])
    assert values['snapshot at start'].startswith('resumed (')
    assert values['snapshots written'] == '1'


def test_the_protocol_may_change_across_a_restart(paper, keep):
    run_lockstep(ControllerRuntime(keep), paper, 0, 11)
    changed = {**keep, 'time_mode': 'realtime', 'input_timeout': 2.0,
               'diagnostics_period': 3.0, 'snapshot.period': 1.0}
    assert ControllerRuntime(changed).snapshot_message[0] == 'resumed'


@pytest.mark.parametrize('change, named', [
    ({'theta0': [1.0] * 9}, 'another vessel (theta0 was'),
    ({'safety.max_wrench': [5.0, 5.0, 5.0]}, 'another vessel (safety.max_wrench was'),
    ({'k1': [9.0, 9.0, 9.0]}, 'another controller configuration (k1 was'),
    ({'harmonics': 2}, 'another controller configuration (harmonics was'),
    ({'controller.type': 'backstepping', 'harmonics': 0},
     'another controller configuration ('),
    ({'adaptation.e_modification': 0.5}, '(adaptation.e_modification was'),
])
def test_a_snapshot_of_another_vessel_or_configuration_is_refused_and_kept(
        paper, keep, change, named):
    run_lockstep(ControllerRuntime(keep), paper, 0, 11)
    written = open(keep['snapshot.file']).read()
    rt = ControllerRuntime({**keep, **change})
    outcome, line = rt.snapshot_message
    assert outcome == 'refused'
    assert line.startswith(f"snapshot.file {keep['snapshot.file']} is of ")
    assert named in line and 'not resumed, starting from theta0' in line
    assert line.endswith(f"(kept as {keep['snapshot.file']}.refused)")
    assert open(keep['snapshot.file'] + '.refused').read() == written
    assert not os.path.exists(keep['snapshot.file'])
    np.testing.assert_array_equal(rt.controller.theta_hat, rt.controller.theta0)


def test_an_old_snapshot_is_refused(paper, keep):
    run_lockstep(ControllerRuntime(keep), paper, 0, 11)
    doc = json.load(open(keep['snapshot.file']))
    doc['written'] -= 120.0
    json.dump(doc, open(keep['snapshot.file'], 'w'))
    outcome, line = ControllerRuntime(keep).snapshot_message
    assert outcome == 'refused'
    assert ' old (snapshot.max_age 60 s)' in line


@pytest.mark.parametrize('text, reason', [
    ('{"format": "marine_dp dp_controller snap', 'is not a snapshot (not JSON'),
    ('[1, 2, 3]', 'is not a snapshot (no format line of one)'),
    (b'\xff\xfe\x00', 'is not a snapshot (not JSON'),
    ('x' * (2 << 20), 'is over 1048576 bytes'),
    ('[' * 200000 + ']' * 200000, 'is not a snapshot (nested too deep)'),
])
def test_a_file_that_is_not_a_snapshot_is_refused(keep, text, reason):
    mode = 'wb' if isinstance(text, bytes) else 'w'
    with open(keep['snapshot.file'], mode) as f:
        f.write(text)
    outcome, line = ControllerRuntime(keep).snapshot_message
    assert outcome == 'refused' and reason in line, line


@pytest.mark.parametrize('spoil, reason', [
    (lambda s: s.update(W=s['W'][:-1]), 'does not fit the controller: W has shape'),
    (lambda s: s.update(theta_hat=[float('nan')] * 9), 'theta_hat holds a non-finite value'),
    (lambda s: s.update(xi=[0.0, 0.0, 0.0]), "holds ['W', 'theta_hat', 'xi']"),
    (lambda s: s.update(theta_hat=[1e30] * 9), 'is beyond the safety limits: theta_hat'),
])
def test_a_state_that_does_not_fit_or_is_implausible_is_refused(paper, keep, spoil, reason):
    run_lockstep(ControllerRuntime(keep), paper, 0, 11)
    doc = json.load(open(keep['snapshot.file']))
    spoil(doc['state'])
    json.dump(doc, open(keep['snapshot.file'], 'w'))
    rt = ControllerRuntime(keep)
    outcome, line = rt.snapshot_message
    assert outcome == 'refused' and reason in line, line
    np.testing.assert_array_equal(rt.controller.theta_hat, rt.controller.theta0)
    assert not np.any(rt.controller.W)


def test_the_pid_resumes_its_integral(tmp_path):
    pid = Scenario.from_file(CONFIG, {'dp_controller': {
        'controller.type': 'pid', 'pid.kp': [1.0] * 3, 'pid.ki': [0.5] * 3,
        'pid.kd': [1.0] * 3, 'harmonics': 0}})
    params = {**pid.controller_params, 'time_mode': 'lockstep',
              'snapshot.file': str(tmp_path / 'pid.json'), 'snapshot.period': 0.05}
    first = ControllerRuntime(params)
    run_lockstep(first, pid, 0, 101)
    assert np.abs(first.controller.xi).max() > 0.0
    second = ControllerRuntime(params)
    assert second.snapshot_message[0] == 'resumed'
    np.testing.assert_array_equal(second.controller.xi, first.controller.xi)


def test_a_missing_directory_is_made_and_one_that_cannot_be_is_refused_by_name(
        keep, tmp_path):
    ControllerRuntime({**keep, 'snapshot.file': str(tmp_path / 'runs' / 'snap.json')})
    assert (tmp_path / 'runs').is_dir()
    (tmp_path / 'file').write_text('')
    with pytest.raises(ConfigError, match='^snapshot.file: its directory .* cannot be made'):
        ControllerRuntime({**keep, 'snapshot.file': str(tmp_path / 'file' / 'snap.json')})
    with pytest.raises(ConfigError, match='^snapshot.file: .* is a directory'):
        ControllerRuntime({**keep, 'snapshot.file': str(tmp_path)})


def test_a_failed_write_is_said_once_and_the_controller_goes_on(paper, keep, tmp_path):
    directory = tmp_path / 'gone'
    directory.mkdir()
    rt = ControllerRuntime({**keep, 'snapshot.file': str(directory / 'snap.json')})
    directory.rmdir()
    logs = []
    for k in range(301):  # four writes: at 0, 0.1, 0.2 and 0.3 s
        stamp = k * MS
        rt.on_odom(stamp, ETA, NU, 0)
        logs += [e for e in rt.on_reference(stamp, paper.reference(stamp * 1e-9), 0)
                 if e[0] == 'log']
    assert rt.steps == 301
    assert [e[2] for e in logs] == [
        f"snapshot.file {directory / 'snap.json'}: cannot be written (No such file or "
        'directory); the controller goes on without']
    assert dict(rt.diagnostics()[2])['snapshot write failures'].startswith('4 (')


def test_every_parameter_is_of_the_vessel_the_configuration_or_the_protocol():
    names = {p.name for p in schema.SCHEMAS['dp_controller']}
    assert set(snapshot.VESSEL) <= names and set(snapshot.PROTOCOL) <= names
    vessel, configuration = snapshot.identity(schema.defaults('dp_controller'))
    assert set(vessel) | set(configuration) | set(snapshot.PROTOCOL) == names
    assert 'k1' in configuration and 'controller.type' in configuration
    assert 'snapshot.file' not in configuration


_WRITER = """
import sys
from marine_dp.runtime.snapshot import write_atomic
path, writer = sys.argv[1], int(sys.argv[2])
k = 0
while True:
    write_atomic(path, '{"w": %d, "k": %d, "pad": "%s"}' % (writer, k, 'x' * (k % 5000)))
    if k == 0:
        print('wrote', flush=True)
    k += 1
"""


def test_a_writer_killed_at_any_moment_leaves_a_whole_file(tmp_path):
    path = str(tmp_path / 'snap.json')
    rng = np.random.default_rng(0)
    for writer in range(20):
        proc = subprocess.Popen([sys.executable, '-c', _WRITER, path, str(writer)],
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline() == 'wrote\n'
        time.sleep(0.05 * rng.random())
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        with open(path) as f:
            doc = json.load(f)  # never half a file
        assert doc['w'] == writer and doc['pad'] == 'x' * (doc['k'] % 5000)
    assert set(os.listdir(tmp_path)) <= {'snap.json', '.snap.json.tmp'}  # no pile of them


_PAPER = []


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=9 + 27, max_size=9 + 27))
def test_restore_of_a_state_is_that_state_for_any_finite_values(values):
    if not _PAPER:
        _PAPER.append(Scenario.from_file(CONFIG))
    c = _PAPER[0].controller()
    state = {'theta_hat': values[:9], 'W': np.zeros_like(c.W)}
    state['W'].flat[:27] = values[9:]
    restore_adaptive_state(c, state)
    got = adaptive_state(c)
    np.testing.assert_array_equal(got['theta_hat'], values[:9])
    np.testing.assert_array_equal(got['W'], state['W'])
    state['W'] += 1.0
    np.testing.assert_array_equal(c.W.flat[:27], values[9:])  # a copy, not the caller's


# --- the offline model of a restart (marine_dp_restart) ------------------------------------

def test_a_restart_offline_holds_then_zeroes_then_a_fresh_controller_answers(paper):
    from marine_dp.core.restart import ControllerRestart
    from marine_dp.core.simulation import SampledLoop
    period = paper.controller_params['control_period']
    whole = SampledLoop(Scenario.from_file(CONFIG))
    ref = [whole.step()[4] for _ in range(2000)]  # 2 s of the loop without a restart
    for every in (None, 0.25):
        restart = ControllerRestart(1.0, 1.5, hold_time=0.2, snapshot_period=every)
        loop = SampledLoop(Scenario.from_file(CONFIG), restart=restart)
        got = [loop.step()[4] for _ in range(1501)]
        for k in range(1000):
            np.testing.assert_array_equal(got[k], ref[k])  # the same until the kill
        for k in range(1000, 1200):
            np.testing.assert_array_equal(got[k], ref[999])  # the last wrench, held
        for k in range(1200, 1500):
            assert not np.any(got[k])  # then zero
        if every is None:
            assert restart.snapshot is None
            np.testing.assert_array_equal(loop.controller.theta_hat,
                                          loop.controller.theta0 + period
                                          * loop.controller.last.theta_rate)
        else:
            assert restart.snapshot_at == pytest.approx(0.75)  # the last before the kill
            probe = SampledLoop(Scenario.from_file(CONFIG))
            for _ in range(751):
                probe.step()
            np.testing.assert_array_equal(restart.snapshot['W'], probe.controller.W)


@pytest.mark.parametrize('kwargs, named', [
    ({'kill_time': 2.0, 'restart_time': 1.0}, '^restart_time: must be after kill_time'),
    ({'kill_time': float('nan'), 'restart_time': 1.0}, '^kill_time: must be a finite'),
    ({'kill_time': 1.0, 'restart_time': 2.0, 'snapshot_period': 0.0},
     '^snapshot_period: must be > 0'),
])
def test_a_restart_is_refused_by_name(kwargs, named):
    from marine_dp.core.restart import ControllerRestart
    with pytest.raises(ConfigError, match=named):
        ControllerRestart(**kwargs)


def test_the_restart_study_names_its_table_and_its_control(tmp_path, capsys):
    # The unadapted law learns nothing: resuming its snapshot is starting from theta0.
    from marine_dp.cli import restart
    out = tmp_path / 'r.json'
    assert restart.main(['--controllers', 'backstepping,paper', '--kill-times', '30',
                         '--runs', '1', '--window', '10', '--downtime', '2',
                         '--json', str(out)]) == 0
    text = capsys.readouterr().out
    assert '| backstepping | rms_error |' in text and '| paper | max_error |' in text
    rows = json.load(open(out))['rows']
    (bs,) = [r for r in rows if r['controller'] == 'backstepping']
    assert bs['snapshot'] == bs['theta0']
    (law,) = [r for r in rows if r['controller'] == 'paper']
    assert law['snapshot'] != law['theta0']  # the law had learned something by 30 s
    assert restart.main(['--controllers', 'nope']) == 2
    assert capsys.readouterr().err.strip() == (
        'marine_dp_restart: --controllers: nope not of current_step: paper, backstepping, pid')
