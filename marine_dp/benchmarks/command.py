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
  measured in interleaved pairs (``ros_figures.paired``), realtime latency against a bare
  answerer, CPU share and resident memory of each node, the recorder against a bare
  subscriber, a recorded Section 5 run and its report.

``--batch`` instead: the batch engine (``core/batch.py``) against a process pool running
the single-run loop, side by side on the same machine with the same workers, for
``--batch-runs`` (200) runs of ``--batch-duration`` (300) s of Section 5 (each run its own
start offset and disturbance phases): aggregate simulated seconds per wall second of each,
their ratio (target: at least 10), and the largest difference of their final states.
Then the batch allocation (``core/batch_allocation.py``) of ``--batch-runs`` runs of the
supply vessel against each run's own DAQP allocation of the same wrenches: microseconds
per run of each and the largest difference of their commands.  Then the whole stack:
``--batch-runs`` seeds of the suite's station keeping of the supply vessel in the moderate
sea (sea, sensors, state estimator, thrusters and allocation, the supervised law) of
``--stack-duration`` (30) s, a batch per worker against the same shares run singly
(target: at least 10 times), the largest difference of a run's wrench from its single
run's (target: 1e-9 of its scale), and the peak memory of a batch of ``--memory-runs``
(1000) runs (target: 2 GiB) with its share per run.

Targets are reported, never asserted: the exit code is 0 whatever the figures.
"""

import argparse
import os
import sys

from marine_dp.benchmarks.batch_figures import (allocation_figures, batch_figures,
                                                stack_figures)
from marine_dp.benchmarks.core_figures import core_figures
from marine_dp.benchmarks.figures import Figures, table
from marine_dp.benchmarks.ros_figures import ros_figures
from marine_dp.core.errors import exits_on_config_error
from marine_dp.config.files import default_config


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
    parser.add_argument('--stack-duration', type=float, default=30.0)
    parser.add_argument('--memory-runs', type=int, default=1000)
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--json', metavar='FILE', default=None,
                        help='also write every figure, its baseline and target to FILE')
    parser.add_argument('--markdown', metavar='JSON', default=None,
                        help="instead: print the table of a --json FILE's figures "
                             '(docs/performance.md)')
    args = parser.parse_args(argv)
    if args.markdown:
        print(table(args.markdown), end='')
        return 0
    figures = Figures()
    config = args.config or default_config()
    duration = 10.0 if args.quick else 50.0
    try:
        if args.batch:
            batch_figures(figures, config, args.batch_runs, args.batch_duration, args.workers)
            allocation_figures(figures, args.batch_runs)
            stack_figures(figures, args.batch_runs, args.stack_duration, args.workers,
                          args.memory_runs)
        else:
            if not args.ros_only:
                core_figures(figures, config, duration)
            if not args.no_ros:
                ros_figures(figures, config, duration)
    finally:
        if args.json:
            figures.write_json(args.json, ['marine_dp_benchmark',
                                           *(sys.argv[1:] if argv is None else argv)])
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
