"""marine_dp_benchmark --json: the figures under stable keys, each with its baseline."""

import json

from marine_dp.benchmarks import command, figures as bench_figures, ros_figures


def test_the_json_holds_each_figure_with_its_baseline_and_target(tmp_path):
    path = tmp_path / 'figures.json'
    assert command.main(['--batch', '--batch-runs', '4', '--batch-duration', '0.2',
                         '--stack-duration', '1.0', '--memory-runs', '8', '--workers', '2',
                         '--json', str(path)]) == 0
    doc = json.loads(path.read_text())
    assert doc['schema'] == 1 and doc['machine']['cpus'] >= 1
    figures = doc['figures']
    assert set(figures) == {'batch.sim_s_per_wall_s', 'batch.ratio_to_pool',
                            'batch.final_state_difference', 'batch.allocation_us_per_run',
                            'batch.allocation_difference', 'batch.stack_sim_s_per_wall_s',
                            'batch.stack_ratio_to_pool', 'batch.stack_wrench_difference',
                            'batch.stack_peak_memory', 'batch.stack_memory_per_run'}
    speed = figures['batch.sim_s_per_wall_s']
    assert speed['value'] > 0 and speed['baseline'] > 0 and speed['unit']
    ratio = figures['batch.ratio_to_pool']
    assert ratio['target'] == 10.0 and ratio['meets_target'] == (ratio['value'] >= 10.0)
    assert abs(ratio['value'] - speed['value'] / speed['baseline']) < 1e-9 * ratio['value']
    # The batch and the pool ran the same runs: their final states agree to rounding.
    assert figures['batch.final_state_difference']['value'] < 1e-9
    # The batch allocation and the per-run DAQP allocated the same wrenches alike.
    assert figures['batch.allocation_difference']['value'] < 1e-9
    assert figures['batch.allocation_us_per_run']['baseline'] > 0
    # The whole stack: each run's wrench its single run's to rounding.
    assert figures['batch.stack_wrench_difference']['value'] < 1e-9
    assert figures['batch.stack_sim_s_per_wall_s']['baseline'] > 0


def test_a_ratio_is_the_median_of_interleaved_pairs():
    # Baseline then loop, pair after pair, so a slow minute of the machine falls on both
    # sides of a pair; the figure is the median of the pairs' ratios.
    calls = []
    bases, loops = iter([100.0, 50.0, 200.0]), iter([60.0, 40.0, 90.0])

    def baseline():
        calls.append('baseline')
        return next(bases)

    def loop():
        calls.append('loop')
        return next(loops)
    base, rate, ratios = ros_figures.paired(baseline, loop, 3)
    assert calls == ['baseline', 'loop'] * 3
    assert (base, rate) == (100.0, 60.0)
    assert ratios == [0.6, 0.8, 0.45]
    key = 'lockstep.test'
    run = bench_figures.Figures()
    assert ros_figures._ratio_figures(run, key, base, rate, ratios, 'note') == 0.6
    ratio = run.entries[f'{key}.ratio_to_ping_pong']
    assert ratio['samples'] == ratios and ratio['meets_target'] is True
    assert run.entries[f'{key}.steps_per_s']['baseline'] == 100.0
    # A run's figures are its own: another run starts empty.
    assert bench_figures.Figures().entries == {}


def test_the_markdown_table_renders_each_figure_of_a_json_file(tmp_path):
    doc = {'schema': 1, 'command': ['marine_dp_benchmark', '--quick'],
           'date_utc': '2026-12-21T21:00:00Z',
           'machine': {'cpus': 2, 'python': '3.11.7', 'platform': 'Linux'},
           'figures': {'a.speed': {'value': 50.0, 'unit': 'steps/s', 'baseline': 100.0,
                                   'target': 40.0, 'meets_target': True},
                       'b.latency': {'value': 2.5, 'unit': 'ms', 'note': 'p99 | tail'}}}
    path = tmp_path / 'f.json'
    path.write_text(json.dumps(doc))
    lines = bench_figures.table(str(path)).splitlines()
    assert lines[0] == ('`marine_dp_benchmark --quick`, 2026-12-21T21:00:00Z, 2 CPUs, '
                        'Python 3.11.7, Linux.')
    assert lines[4] == '| `a.speed` | 50 steps/s | 100 | 0.5 | 40 | meets |  |'
    assert lines[5] == '| `b.latency` | 2.5 ms |  |  |  |  | p99 \\| tail |'
    assert command.main(['--markdown', str(tmp_path / 'missing.json')]) == 2


def test_docs_performance_holds_the_table_of_the_committed_figures():
    # docs/performance.md's table is the rendering of docs/benchmark.json, the figures of
    # the run it names; a new run: marine_dp_benchmark --json docs/benchmark.json, then
    # marine_dp_benchmark --markdown docs/benchmark.json into the file.
    import os
    docs = os.path.join(os.path.dirname(__file__), '..', 'docs')
    table = bench_figures.table(os.path.join(docs, 'benchmark.json'))
    with open(os.path.join(docs, 'performance.md')) as f:
        assert table in f.read()
