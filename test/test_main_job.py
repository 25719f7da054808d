"""The README's first command, run_paper, as a user runs it (its console script)."""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def run_paper(out, *args):
    exe = shutil.which('run_paper', path=os.path.dirname(sys.executable))
    assert exe, 'the run_paper console script is not installed next to this Python'
    res = subprocess.run([exe, '--harmonics', '0', '5', '--duration', '0.5', '--output',
                          str(out), *args], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ))
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def test_run_paper_in_parallel_processes_gives_the_sequential_numbers(tmp_path):
    # Each run its own process and ROS domain (--jobs 2), against one after the other in
    # this process (--jobs 1): lockstep makes a run's numbers independent of its neighbours.
    parallel = run_paper(tmp_path / 'parallel', '--jobs', '2')
    sequential = run_paper(tmp_path / 'sequential', '--jobs', '1')
    for out in ('parallel', 'sequential'):
        root = tmp_path / out
        assert (root / 'bag_h0' / 'metadata.yaml').exists()
        assert (root / 'bag_h5' / 'metadata.yaml').exists()
        for run in ('bag_h0', 'bag_h5'):
            assert (root / 'report' / run / 'fig1_z1.png').exists()
    metrics = [json.loads((tmp_path / out / 'report' / 'metrics.json').read_text())
               for out in ('parallel', 'sequential')]
    for run in ('bag_h0', 'bag_h5'):
        assert metrics[0][run]['metrics'] == metrics[1][run]['metrics']
        assert metrics[0][run]['harmonics'] == int(run[-1])
    assert 'Table 1' in parallel and 'Table 1' in sequential
    # The printed tables are the same but for nothing (same numbers, same layout).
    assert parallel.split('Lockstep ROS run')[1] == sequential.split('Lockstep ROS run')[1]
    assert pathlib.Path(tmp_path / 'parallel' / 'report' / 'paper_tables.md').exists()
