"""marine_dp_benchmark --json: the figures under stable keys, each with its baseline."""

import json

from marine_dp.cli import benchmark


def test_the_json_holds_each_figure_with_its_baseline_and_target(tmp_path):
    path = tmp_path / 'figures.json'
    assert benchmark.main(['--batch', '--batch-runs', '4', '--batch-duration', '0.2',
                           '--workers', '2', '--json', str(path)]) == 0
    doc = json.loads(path.read_text())
    assert doc['schema'] == 1 and doc['machine']['cpus'] >= 1
    figures = doc['figures']
    assert set(figures) == {'batch.sim_s_per_wall_s', 'batch.ratio_to_pool',
                            'batch.final_state_difference'}
    speed = figures['batch.sim_s_per_wall_s']
    assert speed['value'] > 0 and speed['baseline'] > 0 and speed['unit']
    ratio = figures['batch.ratio_to_pool']
    assert ratio['target'] == 10.0 and ratio['meets_target'] == (ratio['value'] >= 10.0)
    assert abs(ratio['value'] - speed['value'] / speed['baseline']) < 1e-9 * ratio['value']
    # The batch and the pool ran the same runs: their final states agree to rounding.
    assert figures['batch.final_state_difference']['value'] < 1e-9
