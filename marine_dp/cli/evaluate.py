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
Which controller wins, where: N seeded runs per (scenario, controller), with statistics.

``marine_dp_evaluate [--suite FILE] [--scenarios A,B] [--controllers X,Y] [--runs N]
[--duration S] [--workers W] [--engine batch|single] [--output DIR]`` runs every trial of
the suite
(``config/scenarios/suite.yaml``: scenarios as params files, each with the controllers it
compares) offline, seed ``0..N-1`` each (the environment's seed: wave phases, gusts,
current, sensor noise; and the initial pose's offset), in a process pool with a progress
bar (tasks of up to ``--batch-size`` runs of the pairs (scenario, controller) one batch may
hold, :func:`trials`: the batch engine steps them together,
:class:`~marine_dp.core.batch.BatchLoop`, each run equal to its single run to rounding; a
pair the batch engine does not run, and every pair with ``--engine single``, runs one
seed after the other, and the output says which), and writes
``results.json`` (every run's metrics and engine), ``report.md`` (per scenario and metric
the mean, standard deviation and 95 % interval per controller, and the winner),
``report.json`` (the same), box plots of the main metrics per controller and a footprint
plot per scenario.  ``--scheduler ADDRESS`` runs the trials on a Dask distributed cluster
instead (``tls://`` with ``--tls-ca-file``, ``--tls-cert``, ``--tls-key``:
:mod:`marine_dp.cli.cluster`).  A run's numbers depend only on its (scenario, controller,
seed): the same with any number of workers, here or on a cluster.
"""

import argparse
from collections import Counter
import json
import os
import sys

from marine_dp.cli import cluster, even_parts
from marine_dp.core.errors import ConfigError, exits_on_config_error, NotInBatch
from marine_dp.core.evaluation import load_suite, run_trials, summary

#: The metrics the report ranks by (lower is better), with their units.
HEADLINE = {'footprint_p95': 'm', 'footprint_total_p95': 'm', 'wave_floor_p95': 'm',
            'iae_x': 'm s', 'iae_y': 'm s', 'iae_psi': 'rad s',
            'max_excursion_x': 'm', 'max_excursion_y': 'm', 'thrust_energy': 'N^1.5 s',
            'wear': 'N', 'saturated_share': '', 'settling_time_x': 's', 'settling_time_y': 's',
            'settling_time_psi': 's'}
TRACK_EVERY = 50


#: Runs a task of the batch engine steps at most.  A batch's fixed cost a step is most of a
#: task of 30 runs (docs/controllers.md), so the suite's station keeping is one task; its
#: memory, what the metrics read of its record: about 2 MB per run of 300 s at 50 Hz.
BATCH_SIZE = 256
#: The runs whose share of a batch's step costs as much as its fixed share: about 100 on
#: the suite's tasks here (0.75 ms a sample and 7.5 us a run a sample), so a task of 40
#: runs of 50 000 samples comes before one of 240 runs of 15 000 (:func:`trials`).
RUNS_AS_A_STEP = 100.0


def _pairs(trials):
    """Return ``'scenario, controller; ...'`` of the pairs of ``trials``, in order."""
    return '; '.join(dict.fromkeys(f'{t[4]}, {t[5]}' for t in trials))


def _trials(args):
    """Run a task's trials; return ``(rows, engine note)``: rows as ``run_all`` gives them."""
    tasks, engine = args
    try:
        rows, fallback = run_trials([t[:3] for t in tasks], tasks[0][3], TRACK_EVERY, engine)
    except ConfigError as exc:  # name the trials as well as the parameter
        seeds = sorted({t[2] for t in tasks})
        raise ConfigError(f'{_pairs(tasks)}, seeds {seeds[0]}-{seeds[-1]}: {exc.name}',
                          exc.problem) from None
    singly = isinstance(fallback, NotInBatch)  # else None, or what the batch says
    used = 'single' if engine == 'single' or singly else 'batch'
    note = (None if fallback is None else f'{_pairs(tasks)}: one run at a time ({fallback})'
            if singly else f'{_pairs(tasks)}: {fallback}')
    return [(t[4], t[5], t[2], metrics, track, used)
            for t, (metrics, track) in zip(tasks, rows)], note


def trials(suite, scenarios, controllers, runs, duration, engine='batch',
           batch_size=BATCH_SIZE):
    """
    Return the tasks, ``(trials, engine)`` each.

    A trial is ``(scenario, controller, seed, duration, scenario name, controller name)``.
    The single engine runs a trial a task.  The batch engine runs together the trials of
    every pair whose runs one batch may hold (the same
    :func:`~marine_dp.core.batch.batch_key` and duration: a scenario's controllers, and the
    suite's station keeping in its three seas, on the DGNSS, through the current's turn and
    the thruster failure), pair after pair, in tasks of at most ``batch_size`` runs and of
    nearly equal size (a task the batch engine refuses runs its trials one at a time:
    :func:`~marine_dp.core.evaluation.run_trials`).  The costliest first, so that the pool
    ends together: a batch task's cost is its samples times ``1 + runs / RUNS_AS_A_STEP``.
    """
    from marine_dp.core.batch import batch_key
    from marine_dp.core.evaluation import trial_scenario
    groups, samples = {}, {}
    for name in scenarios:
        sc = suite[name]
        for cname, controller in sc['controllers'].items():
            if controllers and cname not in controllers:
                continue
            d = sc['duration'] if duration is None else duration
            pair = [(sc, controller, seed, d, name, cname) for seed in range(runs)]
            try:
                first = trial_scenario(sc, controller, 0)
                key = None if engine == 'single' else (batch_key(first), d)
            except ConfigError as exc:
                raise ConfigError(f'{name}, {cname}: {exc.name}', exc.problem) from None
            if key is None:
                keys = [(name, cname, seed) for seed in range(runs)]
                groups.update({k: [t] for k, t in zip(keys, pair)})
            else:
                keys = [key]
                groups.setdefault(key, []).extend(pair)
            samples.update(dict.fromkeys(keys, d / first.controller_params['control_period']))
    out = [(part, engine, samples[key]) for key, group in groups.items()
           for part in even_parts(group, batch_size)]
    out.sort(key=lambda task: -task[2] * (1.0 + len(task[0]) / RUNS_AS_A_STEP))
    return [task[:2] for task in out]


def run_all(jobs, workers, progress=True, scheduler=None, fn=_trials, desc='tasks',
            on_result=None):
    """
    Run ``fn(job)`` of each of ``jobs``; return their results (in no particular order).

    On the Dask distributed scheduler ``scheduler`` (a :class:`~marine_dp.cli.cluster.
    Scheduler`, or a ``tcp://`` address) if given, else in a process pool when ``workers``
    > 1, else here.  ``fn`` is a module-level function (the pool and Dask send it by name).
    ``on_result``, if given, is called with each result as it comes, here (while the
    others run); without it the process pool gives the results in the jobs' order.
    """
    from tqdm import tqdm
    bar = tqdm(total=len(jobs), desc=desc, unit='task', disable=not progress,
               file=sys.stderr)
    results = []
    if scheduler:
        from distributed import as_completed
        from marine_dp.cli.cluster import Scheduler
        if isinstance(scheduler, str):
            scheduler = Scheduler(scheduler)
        with scheduler.client() as client:
            for future in as_completed(client.map(fn, jobs, pure=False)):
                results.append(future.result())
                _arrived(results[-1], bar, on_result)
    elif workers <= 1:
        for job in jobs:
            results.append(fn(job))
            _arrived(results[-1], bar, on_result)
    else:
        from concurrent.futures import as_completed
        from marine_dp.cli import process_pool
        with process_pool(workers) as pool:
            # In the jobs' order without on_result (Level 3 writes its trials in it), else
            # each as it comes.
            done = (pool.map(fn, jobs, chunksize=1) if on_result is None else
                    (f.result() for f in as_completed([pool.submit(fn, j) for j in jobs])))
            for r in done:
                results.append(r)
                _arrived(r, bar, on_result)
    bar.close()
    return results


def _arrived(result, bar, on_result):
    bar.update()
    if on_result is not None:
        on_result(result)


def per_seed(results):
    """Return ``{scenario: {controller: {seed: metrics}}}``."""
    out = {}
    for name, cname, seed, metrics, *_ in results:
        out.setdefault(name, {}).setdefault(cname, {})[seed] = metrics
    return out


def aggregate(results):
    """Return ``{scenario: {controller: {metric: summary}}}`` of the runs."""
    out = {}
    for name, ctrls in per_seed(results).items():
        out[name] = {}
        for cname, runs in ctrls.items():
            rows = list(runs.values())
            out[name][cname] = {k: summary([r[k] for r in rows]) for k in rows[0]}
    return out


def winner(stats, metric, runs=None):
    """
    Return the verdict on ``metric`` (lower wins), or None if no controller has it.

    ``(names, ratio, clear)``: the controllers with the lowest mean (several when equal to
    4 significant digits), their mean over the runner-up's, and whether the difference is
    clear: with ``runs`` (``{controller: {seed: metrics}}``), the 95 % interval of the
    paired difference over the seeds both ran (the same sea, noise and start) lies below
    zero; without, the two intervals do not overlap.
    """
    rows = sorted((s[metric]['mean'], 0.0 if s[metric]['ci95'] != s[metric]['ci95']
                   else s[metric]['ci95'], c) for c, s in stats.items()
                  if s[metric]['n'] > 0)
    if not rows:
        return None
    best, ci = rows[0][0], rows[0][1]
    tied = [c for m, _, c in rows if f'{m:.4g}' == f'{best:.4g}']
    rest = [r for r in rows if r[2] not in tied]
    if not rest:  # all equal, or the others have no value (a time that never came)
        return tied, float('nan'), len(rows) < len(stats)
    ratio = best / rest[0][0] if rest[0][0] else float('nan')
    if runs is not None:
        a, b = runs[tied[0]], runs[rest[0][2]]
        diff = summary([a[k][metric] - b[k][metric] for k in sorted(set(a) & set(b))])
        if diff['n'] > 1:
            return tied, ratio, diff['mean'] + diff['ci95'] < 0.0
    return tied, ratio, best + ci < rest[0][0] - rest[0][1]


def verdict(w):
    """Format a winner() verdict."""
    if w is None:
        return '-'
    names, ratio, clear = w
    if ratio != ratio:
        return f"{' = '.join(names)}, the only one with a value" if clear else 'all equal'
    return (f"{' = '.join(names)}, x{ratio:.2f} of the next"
            f"{'' if clear else ' (not clear)'}")


def fmt(s):
    """Format a summary as mean +- half-width of the 95 % interval."""
    if s['n'] == 0:
        return '-'
    if s['n'] == 1 or s['ci95'] != s['ci95']:
        return f"{s['mean']:.4g}"
    return f"{s['mean']:.4g} ± {s['ci95']:.2g}"


def report_markdown(suite, stats, runs, seeds=None):
    """Return the report as Markdown (``seeds``: per_seed(results), for paired verdicts)."""
    lines = [f'# marine_dp_evaluate: {runs} seeded runs per scenario and controller', '',
             'Mean ± half-width of the 95 % interval of the mean (Student t). Lower is '
             "better; the winner's mean is given as a share of the next controller's, and "
             'the win is clear when the 95 % interval of the paired difference (the same '
             'seeds: the same sea, noise and start) lies below zero.', '']
    for name, ctrls in stats.items():
        names = list(ctrls)
        lines += [f"## {name}", '', suite[name]['description'], '',
                  '| metric | ' + ' | '.join(names) + ' | winner |',
                  '|---|' + '---|' * len(names) + '---|']
        for metric, unit in HEADLINE.items():
            if all(ctrls[c][metric]['n'] == 0 for c in names):  # (no thrusters)
                continue
            label = f'{metric} ({unit})' if unit else metric
            lines.append(f'| {label} | ' + ' | '.join(fmt(ctrls[c][metric]) for c in names)
                         + f' | {verdict(winner(ctrls, metric, (seeds or {}).get(name)))} |')
        lines.append('')
    return '\n'.join(lines)


def headline_markdown(stats, seeds=None,
                      metrics=('footprint_p95', 'iae_x', 'iae_psi', 'thrust_energy')):
    """Return the headline: per scenario and main metric, the winner and by how much."""
    lines = ['| scenario | ' + ' | '.join(metrics) + ' |',
             '|---|' + '---|' * len(metrics)]
    for name, ctrls in stats.items():
        paired = (seeds or {}).get(name)
        cells = [verdict(winner(ctrls, m, paired)) if any(ctrls[c][m]['n'] for c in ctrls)
                 else '-' for m in metrics]
        lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


class FiguresAsTheyCome:
    """
    Draw each scenario's figures once its trials have come (``run_all``'s on_result).

    ``expected`` is ``{scenario: trials}``; :attr:`paths` the figures written.  With
    ``tasks`` and ``workers`` (a local pool's), a scenario's figures wait until fewer
    tasks are left than workers: drawing is then on a core the pool leaves idle, not on
    one a run needs (the figures are all drawn here, in the pool's parent).  Without
    them (a cluster's workers are elsewhere), each is drawn as its last trial comes.  A
    scenario whose figures fail here is drawn again by :meth:`finish`, once the results
    are written, so that such a failure loses no result.
    """

    def __init__(self, expected, directory, tasks=None, workers=None):
        self.expected, self.directory = dict(expected), directory
        self.rows = {name: [] for name in self.expected}
        self.paths = []
        self.later = []
        self.ready = []  # scenarios whose trials have all come, not yet drawn
        self.left = tasks  # tasks still to come (None: not counted)
        self.workers = workers

    def __call__(self, result):
        for row in result[0]:
            rows = self.rows[row[0]]
            rows.append(row)
            if len(rows) == self.expected[row[0]]:
                self.ready.append(row[0])
        if self.left is not None:
            self.left -= 1
            if self.left >= self.workers:  # every worker still busy: wait
                return
        while self.ready:
            name = self.ready.pop(0)
            try:
                self._draw(name)
            except Exception:  # finish() draws it again, and raises then
                self.later.append(name)

    def _draw(self, name):
        rows = sorted(self.rows[name], key=lambda r: (r[1], r[2]))
        os.makedirs(self.directory, exist_ok=True)
        self.paths += scenario_figures(name, aggregate(rows)[name], rows, self.directory)

    def finish(self):
        """Draw what is left, and the figures that failed before (their error raised now)."""
        while self.ready or self.later:
            self._draw((self.ready or self.later).pop(0))


def scenario_figures(name, ctrls, results, directory):
    """
    Write scenario ``name``'s box plots and footprint plot; return their paths.

    ``ctrls`` is its entry of :func:`aggregate`; ``results`` rows of any scenarios, sorted.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out = []
    names = list(ctrls)
    metrics = [m for m in ('footprint_p95', 'iae_x', 'iae_y', 'thrust_energy')
               if any(ctrls[c][m]['n'] for c in names)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.6),
                             squeeze=False)
    for ax, m in zip(axes[0], metrics):
        data = [[r[3][m] for r in results if r[0] == name and r[1] == c] for c in names]
        ax.boxplot(data)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=20)
        ax.set_title(f'{m} ({HEADLINE.get(m, "")})', fontsize=9)
        ax.grid(True, alpha=0.3)
    fig.suptitle(name)
    fig.tight_layout()
    path = os.path.join(directory, f'{name}_boxplots.png')
    fig.savefig(path, dpi=100)
    plt.close(fig)
    out.append(path)
    fig, ax = plt.subplots(figsize=(5, 5))
    for r in results:
        if r[0] == name and r[4]:
            xy = list(zip(*r[4]))
            ax.plot(xy[1], xy[0], lw=0.8, label=f'{r[1]} (seed 0)')  # east, north
    ax.set_xlabel('east error [m]')
    ax.set_ylabel('north error [m]')
    ax.set_aspect('equal', 'datalim')
    ax.grid(True, alpha=0.3)
    if ax.lines:  # (no seed 0 among the rows: no track)
        ax.legend(fontsize=8)
    ax.set_title(f'{name}: footprint')
    fig.tight_layout()
    path = os.path.join(directory, f'{name}_footprint.png')
    fig.savefig(path, dpi=100)
    plt.close(fig)
    out.append(path)
    return out


@exits_on_config_error('marine_dp_evaluate')
def main(argv=None):
    """Console entry point."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--suite', default=None, help='suite file (default: the installed)')
    parser.add_argument('--scenarios', default='', help='comma-separated (default: all)')
    parser.add_argument('--controllers', default='', help='comma-separated (default: all)')
    parser.add_argument('--runs', type=int, default=10, help='seeded runs per pair')
    parser.add_argument('--duration', type=float, default=None,
                        help="override every scenario's duration (s)")
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--engine', default='batch', choices=('batch', 'single'),
                        help="'batch' steps a task's runs together (default), 'single' "
                             'runs them one at a time')
    parser.add_argument('--batch-size', type=int, default=BATCH_SIZE,
                        help=f'runs per task of the batch engine (default {BATCH_SIZE})')
    cluster.add_arguments(parser)
    parser.add_argument('--output', default='evaluation')
    parser.add_argument('--no-progress', action='store_true')
    parser.add_argument('--no-figures', action='store_true')
    args = parser.parse_args(argv)
    try:
        suite = load_suite(args.suite)
        scenarios = [s for s in args.scenarios.split(',') if s] or list(suite)
        for s in scenarios:
            if s not in suite:
                raise ConfigError('--scenarios', f'{s!r} is not one of {list(suite)}')
        if args.runs < 1:
            raise ConfigError('--runs', f'must be >= 1, got {args.runs}')
        if args.batch_size < 1:
            raise ConfigError('--batch-size', f'must be >= 1, got {args.batch_size}')
        controllers = [c for c in args.controllers.split(',') if c]
        jobs = trials(suite, scenarios, controllers, args.runs, args.duration, args.engine,
                      args.batch_size)
        if not jobs:
            raise ConfigError('--controllers', f'{controllers} match no controller of '
                                               f'{scenarios}')
        scheduler = cluster.scheduler_of(args)
        local = not scheduler and args.workers > 1
        drawn = None if args.no_figures else FiguresAsTheyCome(
            Counter(t[4] for job, _ in jobs for t in job), args.output,
            len(jobs) if local else None, args.workers if local else None)
        done = run_all(jobs, args.workers, not args.no_progress, scheduler, on_result=drawn)
    except ConfigError as exc:
        print(f'marine_dp_evaluate: {exc}', file=sys.stderr)
        return 2
    results = [row for rows, _ in done for row in rows]
    for note in sorted({note for _, note in done if note}):
        print(f'marine_dp_evaluate: {note}', file=sys.stderr)
    results.sort(key=lambda r: (scenarios.index(r[0]), r[1], r[2]))
    stats = aggregate(results)
    os.makedirs(args.output, exist_ok=True)
    with open(os.path.join(args.output, 'results.json'), 'w', encoding='utf-8') as f:
        json.dump([{'scenario': r[0], 'controller': r[1], 'seed': r[2], 'engine': r[5],
                    'metrics': r[3]} for r in results], f, indent=1)
    with open(os.path.join(args.output, 'report.json'), 'w', encoding='utf-8') as f:
        json.dump(stats, f, indent=1)
    seeds = per_seed(results)
    text = report_markdown(suite, stats, args.runs, seeds)
    with open(os.path.join(args.output, 'report.md'), 'w', encoding='utf-8') as f:
        f.write(text + '\n\n## Headline\n\n' + headline_markdown(stats, seeds) + '\n')
    if drawn is not None:
        drawn.finish()
    print(text)
    print(f'\nwrote {os.path.abspath(args.output)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
