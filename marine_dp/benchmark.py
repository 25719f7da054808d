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

* microseconds per controller step at h = 0, 5, 20, 50 (target: at most 30 us at
  h = 5, growing at most linearly in h);
* wall time and real-time factor of the offline Section 5 run (h = 5, 50 s, control
  at 1 kHz), against the continuous-time law through ``solve_ivp`` (RK45, rtol 1e-8)
  as the baseline, with the ratio and the L2 of z1 of both (target: at least 25 times
  faster than real time, L2 within 1 %).

Targets are reported, never asserted: the exit code is 0 whatever the figures.
"""

import argparse
import statistics
import time

import numpy as np

from marine_dp.reproduce import default_config
from marine_dp.simulation import DOF, metrics, run_continuous, SampledLoop, Scenario


def controller_step_us(scenario, harmonics, steps=2000, repeats=5):
    """Return the median microseconds of one AdaptiveController.step at ``harmonics``."""
    sc = Scenario({**scenario.sections,
                   'dp_controller': {**scenario.controller_params, 'harmonics': harmonics}})
    ctl = sc.controller()
    refs = [sc.reference(0.01 * k) for k in range(steps)]
    eta, nu = np.array([1.0, -1.0, 0.5]), np.array([0.1, 0.2, 0.01])
    times = []
    for _ in range(repeats):
        ctl.reset()
        t0 = time.perf_counter()
        for ref in refs:
            ctl.step(0.001, eta, nu, ref)
        times.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(times)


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


def main(argv=None):
    """Print the figures."""
    parser = argparse.ArgumentParser(description='marine_dp speed figures')
    parser.add_argument('--config', default=None)
    parser.add_argument('--quick', action='store_true', help='10 s runs instead of 50 s')
    args = parser.parse_args(argv)
    scenario = Scenario.from_file(args.config or default_config())
    duration = 10.0 if args.quick else 50.0

    print('Controller step (median of 5 x 2000 steps)')
    us = {h: controller_step_us(scenario, h) for h in (0, 5, 20, 50)}
    for h, v in us.items():
        print(f'  h = {h:2d}: {v:7.2f} us/step')
    # Linear growth: the cost per harmonic from 20 to 50 is no steeper than from 5 to 20
    # (50 % slack for timer noise, 0.05 us absolute).
    slope_low, slope_high = (us[20] - us[5]) / 15.0, (us[50] - us[20]) / 30.0
    linear = slope_high <= 1.5 * slope_low + 0.05
    print(f'  target h = 5 <= 30 us: {verdict(us[5] <= 30.0)}; cost per harmonic '
          f'{slope_low:.3f} us (5->20), {slope_high:.3f} us (20->50): '
          f'{"linear" if linear else "steeper than linear"}')

    print(f'\nSection 5 run, h = 5, {duration:g} s')
    wall, m = offline_run(scenario, duration)
    base_wall, base_m = solve_ivp_run(scenario, duration)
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
    print(f'  target >= 25x real time: {verdict(rtf >= 25.0)}; '
          f'L2 within 1 % of solve_ivp: {verdict(worst <= 0.01)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
