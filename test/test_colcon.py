"""`colcon build` puts the executables where `ros2 run` looks and the YAML in share/."""

import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
BIN = os.path.dirname(sys.executable)
EXECUTABLES = ('reproduce_paper', 'benchmark')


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
