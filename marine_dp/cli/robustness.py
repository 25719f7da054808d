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
Robustness study of the sampled law: control rate x start x horizon, stable or not.

``marine_dp_robustness [--laws paper default] [--rates 50 100 200 500 1000]
[--starts ...] [--references ...] [--horizon 600] [--jobs 2] [--json out.json]``
runs the offline :class:`~marine_dp.core.simulation.SampledLoop` (plant RK4 at 1 ms) for
every combination and prints one Markdown table per law and reference: a row per
start, a column per rate, each cell the largest |z1| (m or rad) of the last
``--final-window`` seconds, or where the run diverged (an error above 1e3 or a
non-finite value) and when the health monitor had warned.  The law is measured on
its own (the supervisor's safe states off); a :class:`~marine_dp.core.safety.HealthMonitor`
with the configured limits watches each run for its first warning after the start-up
transient.  ``--supervised`` steps it through the safety supervisor instead, as
``dp_controller`` does, and counts the samples in each safe state.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from marine_dp.config.files import load_scenario, section
from marine_dp.config.schema import validate
from marine_dp.core.controller import LAW_PRESETS
from marine_dp.core.model import VesselParameters
from marine_dp.core.assembly import safety_limits_from_params
from marine_dp.core.safety import HealthMonitor
from marine_dp.core.simulation import metrics, SampledLoop, Scenario
from marine_dp.core.errors import exits_on_config_error

#: Controller variants, as ``dp_controller`` overrides.
LAWS = {
    **LAW_PRESETS,
    'e-mod 0.05': {'adaptation.e_modification': 0.05},
    'sigma 0.05': {'adaptation.e_modification': 0.0, 'adaptation.leakage': 0.05},
    'normalised 1': {'adaptation.e_modification': 0.0, 'adaptation.normalisation': 1.0},
}

#: Perturbed starts: reference time shift (s), initial pose offset (NED: m, m, rad),
#: plant M and D scaled (the controller is not told).
STARTS = {
    'nominal': {},
    'shift 0.06 s': {'shift': 0.06},
    'shift 0.1 s': {'shift': 0.1},
    'shift 0.5 s': {'shift': 0.5},
    'shift 1 s': {'shift': 1.0},
    'shift 2 s': {'shift': 2.0},
    'offset 5 m, -5 m, 2 rad': {'offset': [5.0, -5.0, 2.0]},
    'offset -10 m, 10 m, -3 rad': {'offset': [-10.0, 10.0, -3.0]},
    'plant M x2': {'mass_scale': 2.0},
    'plant M x0.5': {'mass_scale': 0.5},
    'plant D x5': {'damping_scale': 5.0},
}

#: References, as ``trajectory`` overrides.
REFERENCES = {
    'eq48': {},
    'eq48-deg': {'reference.yaw_unit': 'deg'},
    'setpoint': {'reference.type': 'setpoint'},
}

DIVERGED = 1e3
TRANSIENT = 30.0   # s: warnings before this are the start-up transient's


def scenario_for(config, law, start, reference):
    """Build the Scenario of one case (config path, and keys of LAWS, STARTS, REFERENCES)."""
    sections = load_scenario(config)
    law_section = section(sections, 'dp_controller', 'the study runs the law')
    sections['dp_controller'] = validate('dp_controller', {**law_section, **LAWS[law]})
    sections['trajectory'] = validate('trajectory',
                                      {**sections['trajectory'], **REFERENCES[reference]})
    sc = Scenario(sections)
    s = STARTS[start]
    if s.get('shift'):
        ref, shift = sc.reference, s['shift']
        sc.reference = lambda t: ref(t + shift)
    if s.get('offset'):
        sc.eta0 = sc.eta0 + np.array(s['offset'])
    if s.get('mass_scale') or s.get('damping_scale'):
        sc.params = VesselParameters(sc.params.M * s.get('mass_scale', 1.0),
                                     sc.params.D * s.get('damping_scale', 1.0))
    return sc


def run_case(case):
    """
    Run one case; return its result row.

    ``case`` is a dict with ``config``, ``law``, ``start``, ``reference``, ``rate_hz``,
    ``horizon`` and ``final_window`` (s).
    """
    t0 = time.perf_counter()
    sc = scenario_for(case['config'], case['law'], case['start'], case['reference'])
    period = 1.0 / case['rate_hz']
    supervised = case.get('supervised', False)
    loop = SampledLoop(sc, period, min(period, sc.sim_params['integration_step']),
                       supervised=supervised)
    # The law alone is watched by a monitor of its own; supervised, by the supervisor's.
    monitor = (loop.supervisor.health if supervised
               else HealthMonitor(safety_limits_from_params(sc.controller_params)))
    c = loop.controller
    n = int(round(case['horizon'] / period))
    final_from = n - int(round(case['final_window'] / period))
    worst = final = 0.0
    warned = diverged = None
    with np.errstate(all='ignore'):
        for k in range(n):
            t, _, _, _, tau = loop.step()
            z1 = c.last.z1
            e = float(np.abs(z1).max())
            if not math.isfinite(e) or e > DIVERGED or not np.all(np.isfinite(tau)):
                diverged = t
                break
            if not supervised:
                monitor.update(period, z1.tolist(), False, c.theta_hat, c.W)
            if warned is None and t >= TRANSIENT and monitor.warning:
                warned = t
            if t >= TRANSIENT:
                worst = max(worst, e)
            if k >= final_from:
                final = max(final, e)
    return {**{k: case[k] for k in ('law', 'start', 'reference', 'rate_hz', 'horizon')},
            'stable': diverged is None, 'final_max_abs_z1': None if diverged else final,
            'worst_abs_z1_after_transient': None if diverged else worst,
            'diverged_at_s': diverged, 'first_warning_s': warned,
            'first_warning': monitor.warning if warned else None,
            'supervised': supervised,
            'safe_states': dict(loop.supervisor.counts) if supervised else None,
            'wall_s': round(time.perf_counter() - t0, 2)}


def cell(row):
    """Format one result as a table cell."""
    warn = f", warned {row['first_warning_s']:.0f} s" if row['first_warning_s'] else ''
    acted = sum((row.get('safe_states') or {}).values())
    if acted:
        warn += f", {acted} safe-state samples"
    if not row['stable']:
        return f"**diverged {row['diverged_at_s']:.0f} s**{warn}"
    return f"{row['final_max_abs_z1']:.2g}{warn}"


def format_tables(rows, final_window):
    """Return the study as Markdown: one table per law and reference."""
    out = []
    rates = sorted({r['rate_hz'] for r in rows})
    groups = []
    for r in rows:
        if (r['law'], r['reference'], r['horizon']) not in groups:
            groups.append((r['law'], r['reference'], r['horizon']))
    for law, ref, horizon in groups:
        sub = [r for r in rows if (r['law'], r['reference'], r['horizon']) == (law, ref, horizon)]
        how = 'supervised' if sub[0].get('supervised') else 'the law alone'
        out += [f'law `{law}` ({how}), reference `{ref}`, {horizon:g} s: max |z1| of the '
                f'last {final_window:g} s (m or rad)', '',
                '| start | ' + ' | '.join(f'{r:g} Hz' for r in rates) + ' |',
                '|---|' + '---|' * len(rates)]
        for start in dict.fromkeys(r['start'] for r in sub):
            cells = []
            for rate in rates:
                hit = [r for r in sub if r['start'] == start and r['rate_hz'] == rate]
                cells.append(cell(hit[0]) if hit else '')
            out.append(f'| {start} | ' + ' | '.join(cells) + ' |')
        out.append('')
    return '\n'.join(out)


def study(config, laws, rates, starts, references, horizon, final_window=50.0, jobs=1,
          log=print, supervised=False):
    """Run every combination; return the rows (in a stable order)."""
    cases = [{'config': config, 'law': law, 'start': s, 'reference': ref, 'rate_hz': rate,
              'horizon': horizon, 'final_window': final_window, 'supervised': supervised}
             for law in laws for ref in references for s in starts for rate in rates]
    rows = []
    if jobs > 1:
        from marine_dp.cli import process_pool
        with process_pool(jobs) as pool:
            for row in pool.map(run_case, cases):
                rows.append(row)
                log(_line(row))
    else:
        for case in cases:
            rows.append(run_case(case))
            log(_line(rows[-1]))
    return rows


def _line(row):
    return (f"{row['law']:>12s} {row['reference']:>8s} {row['start']:>26s} "
            f"{row['rate_hz']:6g} Hz: {cell(row)} ({row['wall_s']:.0f} s wall)")


def table1_cost(config, laws, rate, log=print):
    """
    Section 5 (50 s, h = 0, 1, 3, 5) with each law sampled at ``rate`` Hz: Table 1's cost.

    Returns ``{law: table1 rows}`` as :func:`marine_dp.core.paper.compare` builds them (L2
    and max of z1 beside the paper's, and L2 of tau).
    """
    from marine_dp.core.paper import compare, PAPER_TABLE1
    out = {}
    for law in laws:
        results = {}
        for h in sorted(PAPER_TABLE1):
            sc = Scenario.from_file(config, {'dp_controller': {
                **LAWS[law], 'harmonics': h, 'control_period': 1.0 / rate}})
            with np.errstate(all='ignore'):
                results[h] = metrics(SampledLoop(sc).run(sc.offline['duration']))
        out[law], _ = compare(results)
        for r in out[law]:
            log(f"{law:>12s} {rate:g} Hz h = {r['h']} {r['dof']:>3s}: L2 z1 {r['l2_z1']:.4f} "
                f"({100 * r['rel_l2_z1']:+.2f} % against the paper), max z1 {r['max_z1']:.4f}, "
                f"L2 tau {r['l2_tau']:.4f}")
    return out


@exits_on_config_error('marine_dp_robustness')
def main(argv=None):
    """Console entry point."""
    from marine_dp.config.files import default_config
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--config', default=None, help='params file (config/paper.yaml)')
    parser.add_argument('--laws', nargs='+', default=['paper', 'default'], choices=list(LAWS))
    parser.add_argument('--rates', nargs='+', type=float, default=[50, 100, 200, 500, 1000])
    parser.add_argument('--starts', nargs='+', default=list(STARTS), choices=list(STARTS))
    parser.add_argument('--references', nargs='+', default=['eq48'], choices=list(REFERENCES))
    parser.add_argument('--horizon', type=float, default=600.0, help='simulated s per run')
    parser.add_argument('--final-window', type=float, default=50.0,
                        help='s at the end over which the error is reported')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--json', default='robustness.json', help='JSON file to write')
    parser.add_argument('--supervised', action='store_true',
                        help='step the law through the safety supervisor, as dp_controller '
                             'does (default: the law alone)')
    parser.add_argument('--table1', type=float, metavar='HZ', default=None,
                        help="instead: each law's cost on Table 1 (Section 5, 50 s) at HZ")
    args = parser.parse_args(argv)
    if args.final_window >= args.horizon:
        parser.error('--final-window must be shorter than --horizon')
    config = args.config or default_config()
    t0 = time.perf_counter()
    if args.table1:
        cost = table1_cost(config, args.laws, args.table1)
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump({'table1_cost': {'rate_hz': args.table1, 'laws': cost}}, f, indent=2)
        print(f'wrote {os.path.abspath(args.json)} ({time.perf_counter() - t0:.0f} s)')
        return 0
    rows = study(config, args.laws, args.rates, args.starts, args.references, args.horizon,
                 args.final_window, args.jobs, supervised=args.supervised)
    print()
    print(format_tables(rows, args.final_window))
    with open(args.json, 'w', encoding='utf-8') as f:
        json.dump({'setup': {'config': os.path.abspath(config), 'horizon_s': args.horizon,
                             'final_window_s': args.final_window, 'diverged_above': DIVERGED,
                             'laws': {k: LAWS[k] for k in args.laws},
                             'starts': {k: STARTS[k] for k in args.starts},
                             'references': {k: REFERENCES[k] for k in args.references}},
                   'rows': rows}, f, indent=2)
    print(f'wrote {os.path.abspath(args.json)} ({time.perf_counter() - t0:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
