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
What a controller restart costs, with and without its snapshot: an offline study.

``marine_dp_restart [--scenario current_step] [--controllers paper,pid,backstepping]
[--kill-times 350 400 450 500] [--runs 5] [--downtime 3.5] [--snapshot-period 5]
[--window 150] [--workers 2] [--json out.json]`` runs each suite trial (the seeds of
``marine_dp_evaluate``) with its controller killed at each kill time and started again
``--downtime`` s later (:mod:`marine_dp.core.restart`: the last wrench held for
``--hold`` s, then zero), once resuming the snapshot the dead controller wrote last and
once from theta0, and prints the horizontal position error of the ``--window`` s after
the kill: the mean of each, and the paired relative change (the same seed and kill
time) +- its 95 % interval.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import sys


from marine_dp.core.errors import ConfigError, exits_on_config_error
from marine_dp.core.evaluation import load_suite, summary
from marine_dp.core.restart import restart_trial

METRICS = ('max_error', 'rms_error')


def _trial(case):
    scenario, controller, seed, kill, snapshot, args = case
    return restart_trial(scenario, controller, seed, kill, args['downtime'], args['hold'],
                         snapshot, args['window'])


def study(scenario, controllers, kill_times, runs, downtime=3.5, hold=0.5,
          snapshot_period=5.0, window=150.0, workers=1):
    """Return a row per (controller, seed, kill time): the metrics with and without."""
    args = {'downtime': downtime, 'hold': hold, 'window': window}
    keys, cases = [], []
    for name, controller in controllers.items():
        for seed in range(runs):
            for kill in kill_times:
                for resumed in (True, False):
                    keys.append((name, seed, kill, resumed))
                    cases.append((scenario, controller, seed, kill,
                                  snapshot_period if resumed else None, args))
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_trial, cases))
    else:
        results = [_trial(c) for c in cases]
    rows = {}
    for (name, seed, kill, resumed), result in zip(keys, results):
        row = rows.setdefault((name, seed, kill), {'controller': name, 'seed': seed,
                                                   'kill_time': kill})
        row['snapshot' if resumed else 'theta0'] = result
    return list(rows.values())


def table(rows):
    """Return the study's Markdown table: a row per controller."""
    lines = ['| controller | metric | with the snapshot (m) | from theta0 (m) | change |',
             '|---|---|---|---|---|']
    for name in dict.fromkeys(r['controller'] for r in rows):
        mine = [r for r in rows if r['controller'] == name]
        for m in METRICS:
            a = summary([r['snapshot'][m] for r in mine])
            b = summary([r['theta0'][m] for r in mine])
            change = summary([100.0 * (r['snapshot'][m] / r['theta0'][m] - 1.0)
                              for r in mine])
            lines.append(f"| {name} | {m} | {a['mean']:.3f} +- {a['ci95']:.3f} | "
                         f"{b['mean']:.3f} +- {b['ci95']:.3f} | "
                         f"{change['mean']:+.1f} +- {change['ci95']:.1f} % |")
    return '\n'.join(lines)


@exits_on_config_error('marine_dp_restart')
def main(argv=None):
    """Run the restart study; print its table."""
    ap = argparse.ArgumentParser(prog='marine_dp_restart', description=__doc__.split('\n\n')[0])
    ap.add_argument('--suite', help='suite file (default: the installed)')
    ap.add_argument('--scenario', default='current_step')
    ap.add_argument('--controllers', default='paper,pid,backstepping')
    ap.add_argument('--kill-times', type=float, nargs='+', default=[350.0, 400.0, 450.0, 500.0])
    ap.add_argument('--runs', type=int, default=5, help='seeds 0..runs-1')
    ap.add_argument('--downtime', type=float, default=3.5,
                    help='s from the kill until the new controller answers')
    ap.add_argument('--hold', type=float, default=0.5,
                    help="s the last wrench is applied (vessel_sim's wrench_timeout)")
    ap.add_argument('--snapshot-period', type=float, default=5.0)
    ap.add_argument('--window', type=float, default=150.0,
                    help='s after the kill the errors are of')
    ap.add_argument('--workers', type=int, default=1)
    ap.add_argument('--json', help='write every row here')
    args = ap.parse_args(argv)
    suite = load_suite(args.suite)
    if args.scenario not in suite:
        raise ConfigError('--scenario', f'{args.scenario!r} is not in the suite: '
                                        f'{", ".join(suite)}')
    scenario = suite[args.scenario]
    names = [n for n in args.controllers.split(',') if n]
    unknown = [n for n in names if n not in scenario['controllers']]
    if unknown or not names:
        known = ', '.join(scenario['controllers'])
        raise ConfigError('--controllers', f'{",".join(unknown) or "none"} not of '
                                           f'{args.scenario}: {known}')
    if args.runs < 1 or args.workers < 1:
        raise ConfigError('--runs' if args.runs < 1 else '--workers', 'must be >= 1')
    rows = study(scenario, {n: scenario['controllers'][n] for n in names}, args.kill_times,
                 args.runs, args.downtime, args.hold, args.snapshot_period, args.window,
                 args.workers)
    print(f'{args.scenario}: the controller killed at {args.kill_times} s, answering again '
          f'{args.downtime} s later (the last wrench held {args.hold} s, then zero), seeds '
          f'0-{args.runs - 1}; the horizontal error of the {args.window} s after the kill, '
          'the mean +- its 95 % interval, and the paired change of resuming the snapshot '
          f'(written every {args.snapshot_period} s) against starting from theta0:\n')
    print(table(rows))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump({'arguments': vars(args), 'rows': rows}, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
