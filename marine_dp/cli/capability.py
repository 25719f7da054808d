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
DP capability of a vessel file: DNV-ST-0111 Level 1, intact and after each single failure.

``marine_dp_capability VESSEL.yaml [--step DEG] [--failure NAME ...] [--dynamic-allowance F]
[--output DIR] [--level3 [--controller FILE] [--seeds N] [--duration S] ...]`` reads the
vessel's ``vessel_sim`` section (M, D, the hull terms, the wind and drift coefficients, the
thrusters; later files override earlier ones), finds for every direction the limit wind
speed of the Level-1 environment (:mod:`marine_dp.core.capability`) intact and with each
thruster failed in turn (or those named), and writes ``DIR/level1.json`` and the polar plot
``DIR/capability.png``; it prints the table.  ``--level3`` adds the time-domain limits
(:mod:`marine_dp.core.level3`) of the intact vessel and of Level 1's worst single failure,
by bisection rounds on a process pool (``--workers``) or a Dask scheduler
(``--scheduler``), a round's trials of a case stepped together by the batch engine
(``--engine single``: one trial a task), into ``DIR/level3.json`` and the same plot.
Also ``ros2 run marine_dp marine_dp_capability``.
"""

import argparse
import math
import os
import sys

from marine_dp.cli import cluster
from marine_dp.core.errors import ConfigError, exits_on_config_error

#: Level 3's trials per task of the batch engine (a round has directions x seeds per case).
BATCH_SIZE = 64


def loads_from_params(p, dynamic_allowance=1.0):
    """Return the :class:`~marine_dp.core.capability.Loads` of a validated vessel_sim section."""
    from marine_dp.core.capability import Loads
    from marine_dp.core.model import HullTerms, VesselParameters
    hull = HullTerms(VesselParameters(p['mass_matrix'], p['damping_matrix']),
                     p['rigid_body'] if p['coriolis'] else None, p['quadratic_damping'])
    L = p['length_overall']
    return Loads(hull, (p['wind.coefficients'], p['wind.frontal_area'], p['wind.lateral_area'],
                        L), (p['waves.drift_coefficients'], L), p['environment.froude_scale'],
                 dynamic_allowance)


def vessel_section(paths):
    """
    Return the validated ``vessel_sim`` section of vessel files (later ones override).

    Raises
    ------
    ConfigError
        A bad file, or none with a vessel_sim section.

    """
    from marine_dp.config.files import load_params_file
    from marine_dp.config.schema import validate
    values = {}
    for path in paths:
        values.update(load_params_file(path).get('vessel_sim', {}))
    if not values:
        raise ConfigError(paths[-1], 'has no vessel_sim section (M, D, thrusters)')
    return validate('vessel_sim', values)


def analyse(paths, step=10.0, failures=None, dynamic_allowance=1.0):
    """
    Return the Level-1 result of the vessel files ``paths`` (a dict, what level1.json holds).

    ``failures``: the thrusters to fail one at a time (None: each of them).

    Raises
    ------
    ConfigError
        A bad step, an unknown thruster, a vessel without thrusters or a bad file.

    """
    from marine_dp.core import capability
    from marine_dp.core.assembly import layout_from_params
    if not (math.isfinite(step) and 0.0 < step <= 180.0):
        raise ConfigError('--step', f'must be within (0, 180] degrees, got {step}')
    p = vessel_section(paths)
    thrusters = layout_from_params(p)
    if not thrusters:
        raise ConfigError('thrusters.names', f'{paths[-1]}: the vessel has no thrusters: a '
                                             'capability analysis needs its layout')
    names = [t.name for t in thrusters]
    for name in failures or ():
        if name not in names:
            raise ConfigError('--failure', f'{name!r} is not a thruster of the vessel (one '
                                           f'of {names})')
    loads = loads_from_params(p, dynamic_allowance)
    count = int(round(360.0 / step))
    directions = [i * 360.0 / count for i in range(count)]
    cases = {'intact': ()}
    for name in (names if failures is None else failures):
        cases[f'{name} failed'] = (name,)
    result = capability.level1(thrusters, loads, directions, cases)
    scale = math.sqrt(p['environment.froude_scale'])
    for case in result.values():
        for row in case['directions']:
            row['limit_wind_speed_full_scale'] = row['limit_wind_speed'] * scale
    failed = [c for c in result if c != 'intact']
    worst = None
    if failed:
        worst = min(failed, key=lambda c: (
            min(r['limit_wind_speed'] for r in result[c]['directions']),
            sum(r['limit_wind_speed'] for r in result[c]['directions'])))
        envelope = []
        for i, deg in enumerate(directions):
            case = min(failed, key=lambda c: result[c]['directions'][i]['limit_wind_speed'])
            row = result[case]['directions'][i]
            envelope.append({'direction_deg': deg, 'case': case,
                             'limit_wind_speed': row['limit_wind_speed'],
                             'limit_wind_speed_full_scale': row['limit_wind_speed_full_scale'],
                             'dp_number': row['dp_number']})
    numbers, V, Hs, Tz, Uc = capability.table_rows()
    return {
        'analysis': 'DP capability, DNV-ST-0111 Level 1 (quasi-static), by marine_dp',
        'vessel_files': [os.path.abspath(x) for x in paths],
        'layout': [{'name': t.name, 'kind': t.kind, 'x': t.lx, 'y': t.ly,
                    'alpha_deg': math.degrees(t.alpha), 'f_max': t.f_max, 'f_min': t.f_min}
                   for t in thrusters],
        'froude_scale': p['environment.froude_scale'],
        'directions': 'deg, where the environment comes from, off the bow towards starboard',
        'choices': {**capability.CHOICES, 'dynamic_allowance': dynamic_allowance},
        'table_full_scale': [{'dp_number': int(n), 'wind_speed': v, 'hs': h, 'tz': z,
                              'current': c} for n, v, h, z, c in zip(numbers, V, Hs, Tz, Uc)],
        'cases': result,
        'worst_single_failure': None if worst is None else {
            'case': worst, 'per_direction': envelope,
            'min_dp_number': min(r['dp_number'] for r in envelope)},
        'intact_min_dp_number': min(r['dp_number'] for r in result['intact']['directions']),
    }


def default_controller(paths):
    """Return ``controllers/<first vessel file's name>.yaml`` of the installed config, or None."""
    from marine_dp.config.files import default_config
    stem = os.path.splitext(os.path.basename(paths[0]))[0]
    path = os.path.join(os.path.dirname(default_config()), 'controllers', stem + '.yaml')
    return path if os.path.exists(path) else None


def _batches(jobs, workers, batch_size):
    """
    Split a round's jobs into the batch engine's tasks: of one case each (its failure).

    A task has at most ``batch_size`` jobs, and about the round's share of a worker.
    """
    size = min(batch_size, -(-len(jobs) // max(1, workers)))
    tasks = []
    for case in dict.fromkeys(job[0][0] for job in jobs):
        mine = [job for job in jobs if job[0][0] == case]
        tasks += [mine[i:i + size] for i in range(0, len(mine), size)]
    return tasks


def level3(paths, level1, criteria, controller=None, scenario=None, workers=1,
           scheduler=None, progress=True, extra=(), engine='batch', batch_size=BATCH_SIZE):
    """
    Return the Level-3 result (what level3.json holds) beside a Level-1 ``level1`` result.

    The intact vessel and Level 1's worst single failure, each direction of Level 1: the
    bracket ``[0, min(1.25 Level-1 limit, the table's last wind speed)]`` halved
    ``criteria.bisections`` times, every seed a trial (``--workers`` processes, or the Dask
    scheduler at ``scheduler``).  A direction whose Level-1 limit is 0 is 0 without a trial.

    ``engine`` ``'batch'`` (the default) runs a round's trials of a case as batches of up
    to ``batch_size`` (:func:`~marine_dp.core.level3.run_batch_job`: every direction, wind
    speed and seed in one batch, each run its own sea), spread over the workers; trials the
    batch engine refuses run one at a time, said on stderr.  ``'single'``: one trial a task.
    """
    import time
    from marine_dp.cli.evaluate import run_all
    from marine_dp.config.files import default_config, load_params_file
    from marine_dp.core import capability, level3 as l3
    if engine not in ('batch', 'single'):
        raise ConfigError('--engine', f"{engine!r} is not 'batch' or 'single'")
    if batch_size < 1:
        raise ConfigError('--batch-size', f'must be >= 1, got {batch_size}')
    controller = controller or default_controller(paths)
    if controller is None:
        raise ConfigError('--controller', f'no controllers/ file named after {paths[0]}: '
                                          'give the tuned controller file (marine_dp_tune)')
    config = os.path.dirname(default_config())
    scenario = scenario or os.path.join(config, 'scenarios', 'station_keeping.yaml')
    for path in (controller, scenario, *extra):
        load_params_file(path)  # a bad file is refused now, naming it
    files = [default_config(), *paths, scenario, controller, *extra]
    vessel = vessel_section(paths)
    loads = loads_from_params(vessel)
    top = float(loads.V[-1])
    cases = {'intact': ''}
    worst = level1['worst_single_failure']
    if worst is not None:
        cases[worst['case']] = level1['cases'][worst['case']]['failed'][0]
    brackets = {}  # (case, direction) -> the bracket [lo held, hi lost] and its trials
    for case in cases:
        for row in level1['cases'][case]['directions']:
            v1 = row['limit_wind_speed']
            brackets[case, row['direction_deg']] = {
                'lo': 0.0, 'hi': min(top, 1.25 * v1), 'level1': v1, 'trials': []}
    t0, runs, refused = time.perf_counter(), 0, set()
    for round_ in range(criteria.bisections + 1):
        # Round 0 tries the top of each bracket; each later round its middle.
        jobs = []
        for key, b in brackets.items():
            if b['lo'] >= b['hi']:
                continue  # settled: held the whole bracket, or Level 1's limit is 0
            V = b['hi'] if round_ == 0 else 0.5 * (b['lo'] + b['hi'])
            overrides = l3.environment_overrides(loads, V, key[1], cases[key[0]])
            jobs += [(key, V, seed, files, overrides, criteria)
                     for seed in range(criteria.seeds)]
        if not jobs:
            break
        held = {}
        desc = f'level 3, round {round_ + 1} of {criteria.bisections + 1}'
        if engine == 'batch':
            done = []
            for used, results in run_all(_batches(jobs, workers, batch_size), workers,
                                         progress, scheduler, fn=l3.run_batch_job, desc=desc):
                if used != 'batch':
                    refused.add(used)
                done += results
        else:
            done = run_all(jobs, workers, progress, scheduler, fn=l3.run_job, desc=desc)
        for key, V, seed, (ok, distance, heading) in done:
            held.setdefault((key, V), []).append(ok)
            brackets[key]['trials'].append({'wind_speed': V, 'seed': seed, 'held': ok,
                                            'distance_m': distance, 'heading_deg': heading})
        runs += len(jobs)
        for (key, V), oks in held.items():
            brackets[key]['lo' if all(oks) else 'hi'] = V
    wall = time.perf_counter() - t0
    for why in sorted(refused):
        print(f'marine_dp_capability: level 3: one trial at a time ({why})', file=sys.stderr)
    scale = math.sqrt(vessel['environment.froude_scale'])
    out = {}
    for (case, deg), b in brackets.items():
        b['trials'].sort(key=lambda r: (r['wind_speed'], r['seed']))
        entry = out.setdefault(case, {'failed': [cases[case]] if cases[case] else [],
                                      'directions': []})
        entry['directions'].append({
            'direction_deg': deg, 'limit_wind_speed': b['lo'],
            'limit_wind_speed_full_scale': b['lo'] * scale,
            'dp_number': capability.dp_number(loads, b['lo']),
            'bracket': [b['lo'], b['hi']], 'held_the_whole_bracket': b['lo'] >= b['hi'] > 0.0,
            'level1_limit': b['level1'], 'trials': b['trials']})
    n_dir = len(brackets)
    return {'analysis': 'DP capability, DNV-ST-0111 Level 3 (time domain), by marine_dp',
            'files': [os.path.abspath(f) for f in files], 'criteria': criteria.as_dict(),
            'choices': l3.CHOICES, 'cases': out,
            'cost': {'wall_s': wall, 'trials': runs, 'workers': workers,
                     'engine': engine if not refused else f'{engine}, in part single',
                     'batch_size': batch_size if engine == 'batch' else 1,
                     'scheduler': getattr(scheduler, 'address', scheduler) or '',
                     'wall_s_per_direction': wall / n_dir}}


def table_text(result, level3_result=None):
    """Return the printed table: per direction the intact and worst-failure limits."""
    scale = result['froude_scale']
    unit = 'm/s' if scale == 1.0 else f'm/s full scale (model x sqrt({scale:g}))'
    worst = result['worst_single_failure']
    l3 = None if level3_result is None else level3_result['cases']
    head = f"{'from':>6}  {'L1 intact':>12}"
    if worst is not None:
        head += f"  {'L1 worst single failure':>33}"
    if l3 is not None:
        head += f"  {'L3 intact':>12}" + (f"  {'L3 ' + worst['case']:>20}" if worst else '')
    lines = [f"{result['analysis']}; wind speed limits in {unit}, DP numbers in brackets",
             head]
    for i, row in enumerate(result['cases']['intact']['directions']):
        text = f"{row['direction_deg']:6.1f}  {row['limit_wind_speed_full_scale']:7.2f} " \
               f"({row['dp_number']:2d})"
        if worst is not None:
            w = worst['per_direction'][i]
            text += f"  {w['limit_wind_speed_full_scale']:7.2f} ({w['dp_number']:2d}) " \
                    f"{w['case']:>20}"
        if l3 is not None:
            for case in l3:
                r = l3[case]['directions'][i]
                mark = '+' if r['held_the_whole_bracket'] else ' '
                text += f"  {r['limit_wind_speed_full_scale']:6.2f}{mark}({r['dp_number']:2d})"
        lines.append(text)
    lines.append(f"lowest DP number: intact {result['intact_min_dp_number']}"
                 + ('' if worst is None else
                    f"; worst single failure {worst['min_dp_number']} ({worst['case']})"))
    if l3 is not None:
        c = level3_result['cost']
        lines.append(f"Level 3: {c['trials']} trials in {c['wall_s']:.0f} s "
                     f"({c['wall_s_per_direction']:.1f} s a direction and case); '+': held "
                     'at the top of its bracket (1.25 x Level 1)')
    return '\n'.join(lines)


def plot(result, path, level3_result=None):
    """Write the polar chart (a PNG): the limit per direction, intact and failed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection='polar')
    ax.set_theta_zero_location('N')
    ax.set_theta_direction(-1)  # clockwise: starboard to the right, as the standard draws it

    def curve(rows, key='limit_wind_speed_full_scale'):
        th = [math.radians(r['direction_deg']) for r in rows]
        r = [x[key] for x in rows]
        return th + th[:1], r + r[:1]
    ax.plot(*curve(result['cases']['intact']['directions']), '-', lw=2, color='tab:blue',
            label='Level 1, intact')
    worst = result['worst_single_failure']
    if worst is not None:
        ax.plot(*curve(worst['per_direction']), '--', lw=2, color='tab:red',
                label='Level 1, worst single failure')
    if level3_result is not None:
        for case, body in level3_result['cases'].items():
            intact = case == 'intact'
            ax.plot(*curve(body['directions']), ':' if intact else '-.', lw=2, marker='o',
                    ms=3, color='tab:cyan' if intact else 'tab:orange',
                    label=f'Level 3, {case}')
    rows = result['table_full_scale']
    ax.set_rgrids([x['wind_speed'] for x in rows[1:]],
                  [str(x['dp_number']) for x in rows[1:]], fontsize=7)
    ax.set_ylim(0.0, rows[-1]['wind_speed'])
    names = ', '.join(t['name'] for t in result['layout'])
    files = ' + '.join(os.path.basename(f) for f in result['vessel_files'])
    ax.set_title('DP capability (DNV-ST-0111): the limit wind speed each direction holds '
                 '(full scale),\nthe rings at the DP numbers; environment from the angle '
                 f'off the bow\n{files}; layout: {names}', fontsize=8)
    ax.legend(loc='lower left', bbox_to_anchor=(-0.1, -0.16), fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches='tight')
    plt.close(fig)


def _write_json(directory, name, doc):
    import json
    path = os.path.join(directory, name)
    try:
        os.makedirs(directory, exist_ok=True)
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(doc, f, indent=1)
    except OSError as exc:
        raise ConfigError('--output', f'{directory}: cannot be written '
                                      f'({exc.strerror or exc})') from None
    return path


@exits_on_config_error('marine_dp_capability')
def main(argv=None):
    """Run the analysis; print the table, write the JSON and the plot."""
    from marine_dp.core.level3 import Criteria
    parser = argparse.ArgumentParser(
        description='DP capability (DNV-ST-0111 Levels 1 and 3) of a vessel file')
    parser.add_argument('vessel', nargs='+', help="params files with the vessel's vessel_sim "
                                                  'section (later ones override)')
    parser.add_argument('--step', type=float, default=10.0,
                        help='direction step (deg; default 10)')
    parser.add_argument('--failure', action='append', default=None, metavar='THRUSTER',
                        help='a thruster to fail (repeat; default: each in turn)')
    parser.add_argument('--dynamic-allowance', type=float, default=1.0,
                        help='factor on the mean loads (default 1: none)')
    parser.add_argument('--output', default='capability',
                        help='directory for level1.json, level3.json and capability.png')
    parser.add_argument('--no-plot', action='store_true')
    l3 = parser.add_argument_group('Level 3 (time domain)')
    l3.add_argument('--level3', action='store_true', help='also the time-domain limits')
    l3.add_argument('--controller', default=None,
                    help='the controller file (default: controllers/<vessel>.yaml)')
    l3.add_argument('--scenario', default=None,
                    help='the loop file (default: scenarios/station_keeping.yaml)')
    l3.add_argument('--params-file', action='append', default=[], metavar='FILE',
                    help='more params files after those two (repeat), e.g. '
                         'scenarios/wind_feedforward.yaml')
    l3.add_argument('--seeds', type=int, default=3)
    l3.add_argument('--duration', type=float, default=1200.0, help='s a trial')
    l3.add_argument('--warmup', type=float, default=300.0, help='s left out at the start')
    l3.add_argument('--position-limit', type=float, default=5.0, help='m (default 5)')
    l3.add_argument('--heading-limit', type=float, default=3.0, help='deg (default 3)')
    l3.add_argument('--bisections', type=int, default=5)
    l3.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    l3.add_argument('--engine', default='batch', choices=('batch', 'single'),
                    help="'batch' (default): a round's trials of a case stepped together, "
                         "each its own sea; 'single': one trial at a time")
    l3.add_argument('--batch-size', type=int, default=BATCH_SIZE,
                    help=f'trials per task of the batch engine (default {BATCH_SIZE})')
    cluster.add_arguments(l3)
    l3.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    scheduler = cluster.scheduler_of(args)
    criteria = Criteria(args.position_limit, args.heading_limit, args.warmup, args.duration,
                        args.seeds, args.bisections) if args.level3 else None
    result = analyse(args.vessel, args.step, args.failure, args.dynamic_allowance)
    written = [_write_json(args.output, 'level1.json', result)]
    third = None
    if args.level3:
        third = level3(args.vessel, result, criteria, args.controller, args.scenario,
                       args.workers, scheduler, not args.no_progress, args.params_file,
                       args.engine, args.batch_size)
        written.append(_write_json(args.output, 'level3.json', third))
    print(table_text(result, third))
    if not args.no_plot:
        written.append(os.path.join(args.output, 'capability.png'))
        plot(result, written[-1], third)
    for path in written:
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
