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
The batch engine's figure.

``core/batch.py`` against a process pool of the single-run loop, on the same workers.
"""

import functools
import math
import time

import numpy as np

from marine_dp.benchmarks.figures import verdict
from marine_dp.core.simulation import SampledLoop, Scenario


def batch_overrides(runs, seed=0):
    """Per-run overrides of Section 5: a start offset and the disturbance's phases."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        offset = rng.normal(0.0, [0.2, 0.2, 0.1])
        out.append({'vessel_sim': {
            'initial_eta': (np.array([1.0, -1.0, 1.0]) + offset).tolist(),
            'disturbance.type': 'sinusoids', 'disturbance.amplitude': [1.0, 1.0, 1.0],
            'disturbance.frequency': [1.0, 1.0, 1.0],
            'disturbance.phase': rng.uniform(0.0, 2.0 * math.pi, 3).tolist()}})
    return out


def _single_runs(config, overrides, duration):
    """Run each override singly (SampledLoop, the law alone); return the final states."""
    finals = []
    for o in overrides:
        loop = SampledLoop(Scenario.from_file(config, o), supervised=False)
        loop.run(duration, record=False)
        finals.append(loop.plant.x.copy())
    return finals


def _batch_runs(config, overrides, duration):
    """Run the overrides as one batch (BatchLoop); return the final states."""
    from marine_dp.core.batch import BatchLoop
    loop = BatchLoop([Scenario.from_file(config, o) for o in overrides])
    loop.run(duration, record=False)
    return list(np.stack(loop.x, axis=-1))


def _pool_race(contenders, shares, runs, duration, workers):
    """
    Time each ``(name, fn)`` of ``contenders`` on a fresh pool of ``workers``; print it.

    ``fn(share, duration)`` runs on each of ``shares`` (``runs`` runs in all).  Returns
    ``{name: (wall s, [fn's result per share])}``.
    """
    from marine_dp.cli import process_pool
    out = {}
    for name, fn in contenders:
        t0 = time.perf_counter()
        with process_pool(workers) as pool:
            parts = list(pool.map(fn, shares, [duration] * len(shares)))
        wall = time.perf_counter() - t0
        out[name] = (wall, parts)
        print(f'  {name:5s}: {wall:8.1f} s wall, {runs * duration / wall:8.1f} simulated s '
              'per wall s')
    return out


def batch_figures(figures, config, runs, duration, workers):
    """Print (and return) the batch engine's throughput against the process pool's."""
    overrides = batch_overrides(runs)
    # Both split the runs into the same shares, every workers-th run one worker's.
    shares = [overrides[i::workers] for i in range(workers)]
    out = {}
    print(f'Batch engine against a process pool of the single-run loop: {runs} runs of '
          f'{duration:g} s (Section 5 at 1 kHz, each its own start and disturbance phases), '
          f'{workers} workers each')
    raced = _pool_race([('batch', functools.partial(_batch_runs, config)),
                        ('pool', functools.partial(_single_runs, config))],
                       shares, runs, duration, workers)
    for name, (wall, parts) in raced.items():
        finals = [None] * runs
        for i, part in enumerate(parts):
            finals[i::workers] = part
        out[name] = {'wall_s': wall, 'sim_s_per_wall_s': runs * duration / wall,
                     'finals': np.array(finals)}
    ratio = out['batch']['sim_s_per_wall_s'] / out['pool']['sim_s_per_wall_s']
    diff = float(np.abs(out['batch']['finals'] - out['pool']['finals']).max())
    print(f'  ratio batch / pool: {ratio:.1f} (target >= 10: {verdict(ratio >= 10.0)}); '
          f'largest difference of the final states: {diff:.3g}')
    figures.add('batch.sim_s_per_wall_s', out['batch']['sim_s_per_wall_s'], 'simulated s / wall s',
                baseline=out['pool']['sim_s_per_wall_s'],
                note=f'baseline: a process pool of the single-run loop; {runs} runs of '
                f'{duration:g} s, {workers} workers')
    figures.add('batch.ratio_to_pool', ratio, '1', target=10.0, better='higher')
    figures.add('batch.final_state_difference', diff, 'm, rad, m/s, rad/s')
    return {'batch_sim_s_per_wall_s': out['batch']['sim_s_per_wall_s'],
            'pool_sim_s_per_wall_s': out['pool']['sim_s_per_wall_s'], 'ratio': ratio,
            'final_state_difference': diff}


def allocation_figures(figures, runs=200, steps=100, seed=0):
    """Print (and return) the batch allocation's time per run against per-run DAQP's."""
    from marine_dp.config.files import default_config, load_params_file
    from marine_dp.config.schema import validate
    from marine_dp.core.assembly import allocator_from_params, layout_from_params
    from marine_dp.core.batch_allocation import BatchAllocator
    import os
    path = os.path.join(os.path.dirname(default_config()), 'vessels', 'supply_vessel.yaml')
    p = validate('thrust_allocator', load_params_file(path)['thrust_allocator'])
    thrusters = layout_from_params(p)
    singles = [allocator_from_params(thrusters, p) for _ in range(runs)]
    batch = BatchAllocator(allocator_from_params(thrusters, p), runs)
    reach = np.abs(batch.B) @ batch.f_max
    rng = np.random.default_rng(seed)
    taus, tau = [], np.zeros((runs, 3))
    for _ in range(steps):  # slowly moving wrenches, up to 1.5 times the reach per DOF
        tau = 0.9 * tau + 0.1 * rng.uniform(-1.0, 1.0, (runs, 3)) * reach * rng.choice(
            [0.05, 0.3, 1.5], (runs, 1))
        taus.append(tau)
    t_batch = t_single = worst = 0.0
    slack = 0
    for tau in taus:
        t0 = time.perf_counter()
        u, _ = batch.allocate(tau)
        t_batch += time.perf_counter() - t0
        slack += int(batch.slack.sum())
        t0 = time.perf_counter()
        want = np.array([a.allocate(tau[i]).u for i, a in enumerate(singles)])
        t_single += time.perf_counter() - t0
        worst = max(worst, float(np.max(np.abs(u - want) / batch.f_max)))
    per_run, baseline = (t_batch / (runs * steps) * 1e6, t_single / (runs * steps) * 1e6)
    share = slack / (runs * steps)
    print(f'Batch allocation (the supply vessel, {runs} runs x {steps} steps, '
          f'{100 * share:.0f} % beyond reach): {per_run:.1f} us per run against per-run '
          f'DAQP {baseline:.1f} us (x{baseline / per_run:.1f}); largest difference '
          f'{worst:.2g} of f_max')
    figures.add('batch.allocation_us_per_run', per_run, 'us', baseline=baseline,
                note=f'baseline: per-run DAQP on the same wrenches; {runs} runs, '
                f'{100 * share:.0f} % beyond reach')
    figures.add('batch.allocation_difference', worst, 'of f_max')
    return {'us_per_run': per_run, 'baseline_us': baseline, 'difference': worst}


def _stack_scenarios(seeds):
    """Return the suite's station keeping in the moderate sea, the package's law, per seed."""
    from marine_dp.core.evaluation import load_suite, trial_scenario
    sc = load_suite()['station_keeping_moderate']
    return [trial_scenario(sc, sc['controllers']['paper'], seed) for seed in seeds]


def _stack_batch(seeds, duration):
    """Run the seeds as one supervised batch; return their wrenches (n, N, 3)."""
    from marine_dp.core.batch import BatchLoop
    return BatchLoop(_stack_scenarios(seeds), supervised=True).run(duration)['tau']


def _stack_single(seeds, duration):
    """Run the seeds one after the other (SampledLoop); return their wrenches (n, N, 3)."""
    return np.stack([SampledLoop(sc).run(duration).tau for sc in _stack_scenarios(seeds)],
                    axis=1)


def _stack_memory(runs, duration):
    """Return the peak resident memory (bytes) of this process before and after a batch."""
    import resource
    from marine_dp.core.batch import BatchLoop
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    loop = BatchLoop(_stack_scenarios(range(runs)), supervised=True)
    loop.run(duration, record=False)
    return before, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def stack_figures(figures, runs, duration, workers, memory_runs=1000):
    """
    Print (and return) the whole stack's batch throughput against the process pool's.

    The suite's station keeping of the supply vessel in the moderate sea (sea, sensors,
    state estimator, thrusters and allocation, the supervised law), ``runs`` seeds of
    ``duration`` s: each worker a batch of its share, against the same shares run one
    after the other; the largest difference of a run's wrench from its single run's, in
    units of that run's wrench scale per DOF; and the peak memory of a batch of
    ``memory_runs`` runs (record off) in a fresh worker, per run.
    """
    from marine_dp.cli import process_pool
    seeds = list(range(runs))
    shares = [seeds[i::workers] for i in range(workers)]
    walls, taus = {}, {}
    print(f'The whole stack in a batch against a process pool of the single-run loop: '
          f'{runs} runs of {duration:g} s (the suite\'s station keeping in the moderate sea, '
          f'the supervised law), {workers} workers each')
    raced = _pool_race([('batch', _stack_batch), ('pool', _stack_single)], shares, runs,
                       duration, workers)
    for name, (wall, parts) in raced.items():
        walls[name] = wall
        tau = np.empty((parts[0].shape[0], runs, 3))
        for share, part in zip(shares, parts):
            tau[:, share] = part
        taus[name] = tau
    ratio = walls['pool'] / walls['batch']
    scale = np.maximum(np.abs(taus['pool']).max(axis=0), 1e-300)  # (runs, 3)
    diff = float((np.abs(taus['batch'] - taus['pool']).max(axis=0) / scale).max())
    with process_pool(1) as pool:
        before, after = pool.submit(_stack_memory, memory_runs, 1.0).result()
    per_run = (after - before) / memory_runs
    print(f'  ratio batch / pool: {ratio:.1f} (target >= 10: {verdict(ratio >= 10.0)}); '
          f'largest difference of a wrench: {diff:.3g} of its scale (target <= 1e-9: '
          f'{verdict(diff <= 1e-9)})')
    print(f'  a batch of {memory_runs} runs: peak resident memory {after / 2 ** 20:.0f} MiB '
          f'({per_run / 1024:.0f} KiB per run above the {before / 2 ** 20:.0f} MiB before it; '
          f'target <= 2048 MiB: {verdict(after <= 2 ** 31)})')
    figures.add('batch.stack_sim_s_per_wall_s', runs * duration / walls['batch'],
                'simulated s / wall s', baseline=runs * duration / walls['pool'],
                note=f'baseline: a process pool of the single-run loop; {runs} runs of '
                f'{duration:g} s of the supply vessel\'s full stack, {workers} workers')
    figures.add('batch.stack_ratio_to_pool', ratio, '1', target=10.0, better='higher')
    figures.add('batch.stack_wrench_difference', diff, 'of the wrench scale', target=1e-9)
    figures.add('batch.stack_peak_memory', after / 2 ** 20, 'MiB', target=2048.0,
                note=f'a batch of {memory_runs} runs, record off, in a fresh process')
    figures.add('batch.stack_memory_per_run', per_run / 1024, 'KiB')
    return {'ratio': ratio, 'difference': diff, 'peak_memory': after, 'per_run': per_run}
