"""`colcon build` puts the executables where `ros2 run` looks and the YAML in share/."""

import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # starts the package's nodes as processes

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
BIN = os.path.dirname(sys.executable)
EXECUTABLES = ('vessel_sim', 'trajectory', 'dp_controller', 'thrust_allocator', 'dp_demo',
               'marine_dp_recorder',
               'marine_dp_player', 'marine_dp_report', 'marine_dp_bag', 'run_paper',
               'reproduce_paper', 'marine_dp_benchmark', 'marine_dp_robustness',
               'marine_dp_realtime', 'marine_dp_capability', 'marine_dp_restart')


def colcon():
    """Return the colcon executable beside this Python, or on PATH."""
    here = os.path.join(BIN, 'colcon')
    return here if os.path.exists(here) else shutil.which('colcon')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    if colcon() is None:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    ws = tmp_path_factory.mktemp('ws')
    ignore = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', '__pycache__',
                                    '*.egg-info', '.pytest_cache', '.hypothesis', 'runs')
    shutil.copytree(ROOT, ws / 'src' / 'marine_dp', ignore=ignore)
    env = {**os.environ, 'PATH': BIN + os.pathsep + os.environ.get('PATH', '')}
    out = subprocess.run([colcon(), 'build', '--event-handlers', 'console_direct-'], cwd=ws,
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return ws


def installed_env(ws):
    """Environment of a sourced install/ (what `source install/setup.bash` sets)."""
    prefix = ws / 'install' / 'marine_dp'
    site = next(prefix.glob('lib/python3*/site-packages'))
    return {**os.environ, 'AMENT_PREFIX_PATH': str(prefix),
            'PYTHONPATH': str(site) + os.pathsep + os.environ.get('PYTHONPATH', ''),
            'PATH': BIN + os.pathsep + os.environ.get('PATH', '')}


def test_layout_is_what_ros2_run_expects(workspace):
    prefix = workspace / 'install' / 'marine_dp'
    for exe in EXECUTABLES:
        path = prefix / 'lib' / 'marine_dp' / exe
        assert path.exists() and os.access(path, os.X_OK), path
    assert (prefix / 'share' / 'marine_dp' / 'config' / 'paper.yaml').exists()
    for sub in ('vessels/cybership2.yaml', 'vessels/supply_vessel.yaml',
                'environment/sea_states.yaml'):
        assert (prefix / 'share' / 'marine_dp' / 'config' / sub).exists(), sub
    assert (prefix / 'share' / 'marine_dp' / 'package.xml').exists()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'marine_dp').exists()


def test_installed_executable_runs_with_the_installed_config(workspace, tmp_path):
    exe = workspace / 'install' / 'marine_dp' / 'lib' / 'marine_dp' / 'reproduce_paper'
    out = subprocess.run([str(exe), '--harmonics', '0', '--duration', '2',
                          '--output', str(tmp_path / 't.json')],
                         env=installed_env(workspace), capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert 'Table 1' in out.stdout
    # It found the config through the ament index of the install, not the source tree.
    import json
    setup = json.loads((tmp_path / 't.json').read_text())['setup']
    assert setup['config'].startswith(str(workspace / 'install'))


def run_installed(ws, exe, *args, seconds=None, timeout=60):
    """Start an installed executable; after ``seconds`` send SIGINT; return (rc, output)."""
    import signal
    path = ws / 'install' / 'marine_dp' / 'lib' / 'marine_dp' / exe
    proc = subprocess.Popen([str(path), *args], env=installed_env(ws), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    if seconds is not None:
        try:
            out, _ = proc.communicate(timeout=seconds)
            return proc.returncode, out  # it ended by itself
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        # A node that does not end: its threads' stacks go into the failure, to say where.
        proc.send_signal(signal.SIGUSR1)  # run_nodes: every thread's stack to the output
        time.sleep(1.0)
        proc.kill()
        raise AssertionError(f'{exe} did not end within {timeout} s; its output and stacks:\n'
                             f'{proc.communicate()[0][-20000:]}')
    return proc.returncode, out


@pytest.mark.parametrize('exe', ['vessel_sim', 'trajectory', 'dp_controller'])
def test_installed_nodes_run_with_the_installed_params_file(workspace, exe):
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    rc, out = run_installed(workspace, exe, '--ros-args', '--params-file', str(config),
                            seconds=3.0)
    assert rc == 0, out
    assert 'refusing' not in out and 'Traceback' not in out, out


def test_installed_node_refuses_a_bad_params_file_with_the_reason(workspace, tmp_path):
    import yaml
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    doc = yaml.safe_load(config.read_text())
    doc['dp_controller']['ros__parameters']['k2'] = [1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0,
                                                     1.0]
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(doc))
    rc, out = run_installed(workspace, 'dp_controller', '--ros-args', '--params-file',
                            str(bad), timeout=60)
    assert rc == 2, out
    assert 'k2: must be positive definite' in out, out
    del doc['dp_controller']['ros__parameters']['k2']
    bad.write_text(yaml.safe_dump(doc))
    rc, out = run_installed(workspace, 'dp_controller', '--ros-args', '--params-file',
                            str(bad), timeout=60)
    assert rc == 2, out
    assert 'dp_controller.k2: required: no value given' in out, out


def test_installed_node_refuses_a_typo_naming_the_parameter_meant(workspace):
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    rc, out = run_installed(workspace, 'dp_controller', '--ros-args', '--params-file',
                            str(config), '-p', 'harmonic:=3', timeout=60)
    assert rc == 2, out
    assert "harmonic: not a parameter of dp_controller" in out, out
    assert "did you mean 'harmonics'?" in out, out


def test_installed_node_with_no_parameters_runs_the_installed_paper_file(workspace):
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    rc, out = run_installed(workspace, 'dp_controller', seconds=3.0)
    assert rc == 0, out
    first = out.strip().splitlines()[0]
    assert f'no parameters given: using {config}' in first, out


def run_processes(ws, commands):
    """
    Start each installed executable of ``{exe: args}`` as its own process, as from a shell.

    Return ``{exe: output}`` once every one has ended by itself with code 0 (else fail,
    after a SIGINT to all of them).
    """
    import signal
    lib = ws / 'install' / 'marine_dp' / 'lib' / 'marine_dp'
    procs = {exe: subprocess.Popen([str(lib / exe), *args], env=installed_env(ws),
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for exe, args in commands.items()}
    outs = {}
    for exe, proc in procs.items():
        try:
            outs[exe] = proc.communicate(timeout=90)[0]
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGUSR1)  # run_nodes: every thread's stack to the output
            time.sleep(1.0)
            for p in procs.values():
                p.send_signal(signal.SIGINT)
            try:
                stuck = proc.communicate(timeout=20)[0]
            except subprocess.TimeoutExpired:
                proc.kill()
                stuck = proc.communicate()[0]
            raise AssertionError(f'{exe} did not end by itself; its output and stacks:\n'
                                 f'{stuck[-20000:]}')
        assert proc.returncode == 0, (exe, outs[exe])
        assert 'Traceback' not in outs[exe], outs[exe]
    return outs


def test_installed_lockstep_nodes_all_end_when_the_run_is_done(workspace):
    # Three processes as a user starts them from a shell: each exits 0 by itself.
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    common = ['--ros-args', '--params-file', str(config), '-p', 'time_mode:=lockstep']
    outs = run_processes(workspace, {exe: [*common, *extra] for exe, extra in (
        ('trajectory', []), ('dp_controller', []), ('vessel_sim', ['-p', 'duration:=0.5']))})
    assert 'simulated 0.5 s: done' in outs['vessel_sim']
    for exe in ('trajectory', 'dp_controller'):
        assert 'the simulator says its run is done: exiting' in outs[exe], outs[exe]


def test_installed_state_estimation_workflow_runs_as_the_readme_starts_it(workspace):
    # docs/estimation.md, State estimation: four processes, realtime on the simulator's clock, the
    # supply vessel's files; vessel_sim ends after 3 s and says so, the others follow.
    share = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config'
    paper, supply = share / 'paper.yaml', share / 'vessels' / 'supply_vessel.yaml'
    gains = share / 'controllers' / 'supply_vessel.yaml'

    def files(*paths):
        return [a for p in paths for a in ('--params-file', str(p))]
    sim_time = ['-p', 'use_sim_time:=true']
    commands = {
        'state_estimator': [*files(paper, supply), '-p', 'control_period:=0.02',
                            '-p', 'waves.sea_state:=moderate', *sim_time],
        'dp_controller': [*files(paper, gains), *sim_time],
        'trajectory': [*files(paper), '-p', 'reference.type:=setpoint', *sim_time],
        'vessel_sim': [*files(paper, supply), '-p', 'publish_odom:=false',
                       '-p', 'sensors.enabled:=true', '-p', 'sensors.gnss.sigma:=0.5',
                       '-p', 'environment.sea_state:=moderate', '-p', 'duration:=3.0']}
    outs = run_processes(workspace, {exe: ['--ros-args', *args]
                                     for exe, args in commands.items()})
    for exe, out in outs.items():
        assert '[ERROR]' not in out, (exe, out)
    assert 'stamp_backwards' not in outs['vessel_sim'], outs['vessel_sim']
    assert 'simulated 3.0 s: done' in outs['vessel_sim'], outs['vessel_sim']
    for exe in ('state_estimator', 'dp_controller', 'trajectory'):
        assert 'the simulator says its run is done: exiting' in outs[exe], outs[exe]


def test_installed_realtime_nodes_as_the_readme_starts_them_keep_wrench_stamps_in_order(
        workspace):
    # docs/nodes.md, The nodes: three processes in real time on the simulator's clock (3 s);
    # vessel_sim drops no wrench as out of order.  (The drop a user saw at start with ros2
    # run did not happen here even before the fix, in 3 runs: test_runtime's
    # test_realtime_wrench_stamps_never_go_backwards pins the mechanism.)
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    common = ['--ros-args', '--params-file', str(config)]
    sim_time = ['-p', 'use_sim_time:=true']
    outs = run_processes(workspace, {
        'trajectory': [*common, *sim_time], 'dp_controller': [*common, *sim_time],
        'vessel_sim': [*common, '-p', 'duration:=3.0']})
    assert 'simulated 3.0 s: done' in outs['vessel_sim'], outs['vessel_sim']
    assert 'stamp_backwards' not in outs['vessel_sim'], outs['vessel_sim']


def test_installed_demo_runs_the_lockstep_loop_to_its_end(workspace, tmp_path):
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config' / 'paper.yaml'
    rc, out = run_installed(
        workspace, 'dp_demo', '--ros-args', '--params-file', str(config),
        '-p', 'time_mode:=lockstep', '-p', 'vessel_sim:duration:=0.5', timeout=120)
    assert rc == 0, out
    assert 'simulated 0.5 s: done' in out, out


# --- the real ros2 command line (shared/tools/install-ros2-cli) -------------------------

ROS2_SETUP = os.path.join(sys.prefix, 'ros2-cli-ws', 'install', 'setup.bash')


def ros2(ws, *args, timeout=120):
    """Run ``ros2 ARGS`` with the CLI's and the workspace's setup sourced; (rc, output)."""
    import shlex
    return ros2_script(ws, f"ros2 {' '.join(shlex.quote(str(a)) for a in args)}", timeout)


def ros2_script(ws, commands, timeout=120):
    """Run bash ``commands`` with the CLI's and the workspace's setup sourced; (rc, output)."""
    if not (os.path.exists(os.path.join(BIN, 'ros2')) and os.path.exists(ROS2_SETUP)):
        pytest.skip('the ros2 command line is not installed here '
                    '(../shared/tools/install-ros2-cli VENV)')
    import shlex
    script = (f'source {shlex.quote(ROS2_SETUP)} && '
              f"source {shlex.quote(str(ws / 'install' / 'setup.bash'))} && {commands}")
    env = {**os.environ, 'PATH': BIN + os.pathsep + os.environ.get('PATH', ''),
           'PYTHONUNBUFFERED': '1'}
    out = subprocess.run(['bash', '-c', script], env=env, capture_output=True, text=True,
                         timeout=timeout, cwd=ws)
    return out.returncode, out.stdout + out.stderr


def test_ros2_run_and_ros2_pkg_find_the_installed_executables(workspace, tmp_path):
    rc, out = ros2(workspace, 'pkg', 'executables', 'marine_dp')
    assert rc == 0, out
    listed = {line.split()[1] for line in out.splitlines() if line.startswith('marine_dp ')}
    assert set(EXECUTABLES) <= listed, set(EXECUTABLES) - listed
    rc, out = ros2(workspace, 'run', 'marine_dp', 'reproduce_paper', '--harmonics', '0',
                   '--duration', '1', '--no-du2018', '--output', tmp_path / 'r.json')
    assert rc == 0 and 'Table 1' in out, out
    # The capability analysis of an installed vessel file (docs/capability.md).
    vessel = (workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config'
              / 'vessels' / 'supply_vessel.yaml')
    rc, out = ros2(workspace, 'run', 'marine_dp', 'marine_dp_capability', vessel, '--step',
                   '90', '--output', tmp_path / 'cap')
    assert rc == 0 and 'DNV-ST-0111 Level 1' in out, out
    for name in ('level1.json', 'capability.png'):
        assert (tmp_path / 'cap' / name).exists(), name


def test_ros2_launch_paper_in_lockstep_records_the_offline_loop(workspace, tmp_path):
    # Three processes and a recorder in lockstep: every wrench the offline loop computes.
    from conftest import bag_wrenches
    from marine_dp.core.simulation import SampledLoop, Scenario
    bag = tmp_path / 'paper_lockstep'
    rc, out = ros2(workspace, 'launch', 'marine_dp', 'paper.launch.py', 'time_mode:=lockstep',
                   'duration:=1.0', 'record:=true', f'bag:={bag}')
    assert rc == 0, out
    assert 'simulated 1.0 s: done (1000 lockstep steps' in out, out
    wrenches = bag_wrenches(bag)
    assert len(wrenches) == 1000
    config = workspace / 'install' / 'marine_dp' / 'share' / 'marine_dp' / 'config'
    loop = SampledLoop(Scenario.from_file(str(config / 'paper.yaml')))
    flu = np.array([1.0, -1.0, -1.0])  # the law's FRD wrench on the wire's FLU body frame
    for k in range(1000):
        tau = loop.step()[4]
        np.testing.assert_allclose(wrenches[k * 1_000_000], flu * tau, rtol=1e-9, atol=1e-9)


def test_ros2_launch_paper_in_real_time_on_the_simulators_clock(workspace, tmp_path):
    bag = tmp_path / 'paper_realtime'
    rc, out = ros2(workspace, 'launch', 'marine_dp', 'paper.launch.py', 'rate:=100.0',
                   'duration:=3.0', 'record:=true', f'bag:={bag}')
    assert rc == 0, out
    assert 'simulated 3.0 s: done (real-time factor' in out, out
    assert 'use_sim_time' not in out and 'dropped' not in out, out  # one clock for all
    from marine_dp.recording.reader import open_bag
    assert sum(1 for _ in open_bag(bag).messages(topics=['/wrench'])) >= 250


def _descendants(pid):
    """Return ``{pid: command line}`` of every process below ``pid`` (from /proc)."""
    parents = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    parents[int(entry)] = int(f.read().rsplit(')', 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    below, todo = {}, [pid]
    while todo:
        parent = todo.pop()
        for child, p in parents.items():
            if p == parent:
                try:
                    with open(f'/proc/{child}/cmdline') as f:
                        below[child] = f.read().replace('\0', ' ')
                except OSError:
                    continue
                todo.append(child)
    return below


def _snapshot_stamp(path):
    """Return the stamp (s) of the snapshot at ``path``, or -1 if there is none yet."""
    import json
    try:
        with open(path) as f:
            return json.load(f)['stamp_ns'] * 1e-9
    except (OSError, ValueError, KeyError):
        return -1.0


def test_ros2_launch_respawns_a_killed_controller_which_resumes_its_snapshot(
        workspace, tmp_path):
    # The paper's loop in real time; dp_controller is SIGKILLed twice, once its snapshot
    # is of 12 s or later (15 s: one every 5 s) and once it is of 24 s or later, and each
    # restart resumes the snapshot.  The respawn delay (3 s) keeps each controller down for
    # several wrench timeouts of the simulator's time even while a busy machine slows it.
    # (A restart from theta0 is measured offline, marine_dp_restart; in real time here it
    # went out beyond the 10 m limit in two runs of three, docs/deployment.md.)
    import signal
    from marine_dp.recording.reader import open_bag
    from marine_dp.recording.report import Run
    if not os.path.exists(ROS2_SETUP):
        pytest.skip('the ros2 command line is not installed here '
                    '(../shared/tools/install-ros2-cli VENV)')
    snap, bag = tmp_path / 'controller.json', tmp_path / 'respawn'
    script = (f'source {ROS2_SETUP} && source {workspace / "install" / "setup.bash"} && '
              'exec ros2 launch marine_dp paper.launch.py rate:=100.0 duration:=50.0 '
              f'respawn:=true respawn_delay:=3.0 snapshot:={snap} record:=true bag:={bag}')
    env = {**os.environ, 'PATH': BIN + os.pathsep + os.environ.get('PATH', ''),
           'PYTHONUNBUFFERED': '1'}
    log = tmp_path / 'launch.log'
    proc = subprocess.Popen(['bash', '-c', script], env=env, cwd=workspace,
                            stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    killed = []
    try:
        for at in (12.0, 24.0):
            deadline = time.time() + 90
            while _snapshot_stamp(snap) < at and time.time() < deadline:
                time.sleep(0.02)
            assert _snapshot_stamp(snap) >= at, log.read_text()
            controllers = [pid for pid, cmd in _descendants(proc.pid).items()
                           if 'lib/marine_dp/dp_controller' in cmd]
            assert len(controllers) == 1, _descendants(proc.pid)
            killed.append(time.time())  # the log's stamps are this clock's (realtime)
            os.kill(controllers[0], signal.SIGKILL)
        assert proc.wait(timeout=120) == 0, log.read_text()
    finally:
        if proc.poll() is None:  # a failure above: the launch ends its nodes on SIGINT
            left = _descendants(proc.pid)
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
            for pid in left:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
    out = log.read_text()
    lines = out.splitlines()
    timeout = '(wrench_timeout 0.5 s): zero wrench until one comes'
    resumed = f'snapshot.file {snap}: resumed the adaptive estimates'

    def stamps(text):
        """Return the ROS log time (s) of each line that says ``text``."""
        return [float(re.search(r'\] \[(\d+\.\d+)\] \[', line).group(1))
                for line in lines if text in line]

    for at in killed:
        # Each kill: the simulator's watchdog, then the restart from the snapshot, by the
        # nodes' stamps (a busy machine may print launch's word of the death after them).
        back = min(t for t in stamps(resumed) if t > at)
        assert any(at < t < back for t in stamps(timeout)), out
    assert out.count(resumed) == 2, out
    # A busy machine may stall the realtime loop past the watchdog besides the kills: each
    # is said (and counted in the simulator's late wrenches), not a failure of the restart.
    print(f'zero-wrench intervals: {out.count(timeout)} (2 kills)')
    # The controller that exits cleanly at the run's end is not started again.
    starts = [line for line in out.splitlines()
              if '[dp_controller-' in line and 'process started with pid' in line]
    assert len(starts) == 3, out
    assert out.count(f'snapshot.file {snap}: none yet, starting from theta0') == 1, out
    assert 'Traceback' not in out, out
    # What /diagnostics said: the simulator's two zero-wrench intervals, the controller's
    # start from its snapshot.
    said = {}
    for _, msg in open_bag(bag).decoded(topics=['/diagnostics']):
        for status in msg.status:
            for kv in status.values:
                said.setdefault(kv.key, set()).add(kv.value)
    starts = said['snapshot at start']
    assert any(v.startswith('resumed (') for v in starts), starts
    assert any(v.startswith('no snapshot yet at') for v in starts), starts
    assert '2' in said['wrench timeouts'], said['wrench timeouts']
    # The loop is closed again after the second restart and the vessel is back: over the
    # last 5 s every step has its wrench and the error is below 5 cm.  (A recorder finds a
    # restarted controller's publisher seconds late, so this bag cannot time a restart.)
    run = Run(bag)
    answered = ~np.isnan(run.tau[:, 0])
    error = np.hypot(run.z1[:, 0], run.z1[:, 1])
    assert answered[-500:].all(), answered[-500:].mean()
    assert error[-500:].max() < 0.05, error[-500:].max()


def test_ros2_launch_refuses_a_respawn_delay_that_is_not_seconds(workspace):
    rc, out = ros2(workspace, 'launch', 'marine_dp', 'paper.launch.py', 'respawn_delay:=soon',
                   'duration:=1.0')
    assert rc != 0, out
    assert "respawn_delay: must be a number of seconds, got 'soon'" in out, out
    assert 'process started' not in out, out  # refused before any node, none left behind


def test_ros2_launch_supply_vessel_dp_runs_the_five_nodes_to_the_end(workspace, tmp_path):
    # With the wave gauge and the wind feedforward: vessel_sim starts only once the
    # estimator has subscribed to them, and each lockstep step of the controller waits for
    # the estimator's estimate/feedforward of its stamp (a run without it does not end).
    # quick_bias:=true reaches the estimator: its /diagnostics count the load changes.
    from marine_dp.recording.reader import open_bag
    bag = tmp_path / 'supply'
    rc, out = ros2(workspace, 'launch', 'marine_dp', 'supply_vessel_dp.launch.py',
                   'time_mode:=lockstep', 'duration:=5.0', 'controller:=supply_vessel_pid',
                   'sea_state:=rough', 'wave_gauge:=true', 'wind_feedforward:=true',
                   'quick_bias:=true', 'record:=true', f'bag:={bag}', timeout=180)
    assert rc == 0, out
    assert 'simulated 5.0 s: done (250 lockstep steps' in out, out
    for node in ('state_estimator', 'dp_controller', 'trajectory'):
        assert f'[{node}]: the simulator says its run is done: exiting' in out, out
    assert 'ERROR' not in out and 'Traceback' not in out, out
    said = {kv.key: kv.value for _, msg in open_bag(bag).decoded(topics=['/diagnostics'])
            for status in msg.status for kv in status.values}
    assert said.get('load changes (bias widened)') == '0', said


def three_ros2_runs(ws, duration, followers=''):
    """
    Run trajectory and dp_controller, then vessel_sim, each by ``ros2 run`` with paper.yaml.

    ``followers``: more ``--ros-args`` of the first two.  Return (rc, output) once all end.
    """
    config = 'install/marine_dp/share/marine_dp/config/paper.yaml'
    return ros2_script(ws, (
        f'(ros2 run marine_dp trajectory --ros-args --params-file {config} {followers} & '
        f'ros2 run marine_dp dp_controller --ros-args --params-file {config} {followers} & '
        f'sleep 1; ros2 run marine_dp vessel_sim --ros-args --params-file {config} '
        f'-p duration:={duration}; wait)'))


def test_ros2_run_of_the_three_nodes_with_the_installed_file_closes_the_loop(workspace):
    # As a user starts them, one terminal each, no flags: paper.yaml puts trajectory and
    # dp_controller on vessel_sim's /clock, so no wrench is dropped and all three end.
    rc, out = three_ros2_runs(workspace, 3.0)
    assert rc == 0, out
    assert 'simulated 3.0 s: done (real-time factor' in out, out
    for node in ('dp_controller', 'trajectory'):
        assert f'[{node}]: the simulator says its run is done: exiting' in out, out
    assert 'dropped' not in out and 'ERROR' not in out, out


def test_a_node_off_the_simulators_clock_says_so_naming_use_sim_time(workspace):
    # The old way to get it wrong: dp_controller and trajectory on the wall clock.  Both
    # sides say, at ERROR and at once, which flag is missing and on which node.
    rc, out = three_ros2_runs(workspace, 2.0, '-p use_sim_time:=false')
    assert rc == 0, out
    errors = [line for line in out.splitlines() if line.startswith('[ERROR]')]
    sim = [e for e in errors if '[vessel_sim]: wrench: stamped' in e]
    ctl = [e for e in errors if '[dp_controller]: odom: stamped' in e]
    assert sim and "its sender's ros2 run ... --ros-args -p use_sim_time:=true" in sim[0], out
    assert ctl and "this node's ros2 run ... --ros-args -p use_sim_time:=true" in ctl[0], out
