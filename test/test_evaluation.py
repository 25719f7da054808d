"""DP trials: metrics on known signals, seeded runs, statistics, the evaluate command."""

import json
import math
import os
import shutil

from marine_dp.cli import evaluate
from marine_dp.core.evaluation import (dp_metrics, load_suite, seeded_sections,
                                       settling_time, summary)
from marine_dp.core.simulation import Trace
import numpy as np
import pytest
from scipy import stats

from conftest import CONFIG

FILES_SUPPLY = [CONFIG, CONFIG.replace('paper.yaml', 'vessels/supply_vessel.yaml'),
                CONFIG.replace('paper.yaml', 'controllers/supply_vessel.yaml')]


def trace(t, z1, thrust=None, limited=None):
    n = t.size
    zeros = np.zeros((n, 3))
    return Trace(t=t, eta=z1, nu=zeros, eta_d=zeros, z1=z1, z2=zeros, tau=zeros, d=zeros,
                 d_hat=zeros, theta_hat=np.zeros((n, 9)), thrust=thrust, limited=limited)


def test_metrics_of_known_signals():
    t = np.arange(0.0, 100.0, 0.1)
    z1 = np.zeros((t.size, 3))
    z1[:, 0] = 2.0 * np.exp(-t / 10.0)        # settles within 0.5 m at 10 ln 4 s
    z1[:, 1] = 0.3                             # a constant offset
    thrust = np.column_stack([np.full(t.size, 4.0), np.where(t < 50.0, 0.0, 9.0)])
    limited = t < 25.0
    m = dp_metrics(trace(t, z1, thrust, limited))
    assert m['iae_y'] == pytest.approx(0.3 * 100.0)
    assert m['iae_x'] == pytest.approx(20.0 * (1 - math.exp(-10.0)), rel=2e-2)  # sum ~ integral
    assert m['max_excursion_x'] == pytest.approx(2.0)
    assert m['settling_time_x'] == pytest.approx(10.0 * math.log(4.0), abs=0.1)
    assert m['settling_time_y'] == 0.0  # 0.3 m is inside the 0.5 m band throughout
    horizontal = np.hypot(z1[:, 0], z1[:, 1])
    assert m['footprint_p95'] == pytest.approx(np.sort(horizontal)[int(0.95 * (t.size - 1))],
                                               rel=1e-2)
    assert m['thrust_energy'] == pytest.approx((8.0 * 100.0) + 27.0 * 50.0, rel=1e-9)
    assert m['wear'] == pytest.approx(9.0)
    assert m['saturated_share'] == pytest.approx(0.25)


def test_settling_time_is_nan_when_it_ends_outside_the_band():
    t = np.arange(0.0, 10.0, 1.0)
    assert math.isnan(settling_time(t, np.linspace(0.0, 2.0, 10), 0.0, 0.5))


def test_the_interval_is_students_t():
    rng = np.random.default_rng(3)
    v = rng.normal(5.0, 2.0, 12)
    s = summary(list(v) + [float('nan')])  # NaN (a run that never settled) left out
    lo, hi = stats.t.interval(0.95, 11, loc=v.mean(), scale=stats.sem(v))
    assert s['n'] == 12 and s['mean'] == pytest.approx(v.mean())
    assert s['ci95'] == pytest.approx((hi - lo) / 2.0)


def test_seeds_change_the_environment_and_the_start_and_repeat_exactly():
    base = {'vessel_sim': {'initial_eta': [1.0, 2.0, 0.0]}}
    a, b, a2 = (seeded_sections(base, s, (1.0, 1.0, 0.1)) for s in (0, 1, 0))
    assert a == a2 and a['vessel_sim']['environment.seed'] == 0
    assert a['vessel_sim']['initial_eta'] != b['vessel_sim']['initial_eta']
    assert base['vessel_sim'] == {'initial_eta': [1.0, 2.0, 0.0]}  # not changed


def test_the_suite_loads_and_names_a_missing_key(tmp_path):
    suite = load_suite()
    assert {'paper_section5', 'station_keeping_moderate', 'thruster_failure'} <= set(suite)
    bad = tmp_path / 'scenarios' / 'suite.yaml'
    bad.parent.mkdir()
    bad.write_text('scenarios:\n  x: {files: [paper.yaml], controllers: {}}\n')
    with pytest.raises(Exception) as info:
        load_suite(str(bad))
    assert 'x.duration' in str(info.value)


@pytest.mark.parametrize('name', ['suite.yaml', 'wave_drift_model.yaml', 'natural_period.yaml',
                                  'estimate_fed.yaml'])
def test_every_trial_of_an_installed_suite_builds(name):
    # Each scenario with each controller validates: a misspelt parameter, a value out of
    # range or two files that disagree would otherwise show only when the suite runs it.
    import os
    from marine_dp.core.evaluation import trial_scenario
    suite = load_suite(os.path.join(os.path.dirname(CONFIG), 'scenarios', name))
    assert suite
    for scenario in suite.values():
        for controller in scenario['controllers'].values():
            assert trial_scenario(scenario, controller, 0).sections


@pytest.mark.slow
def test_evaluate_gives_the_same_numbers_with_one_worker_or_two(tmp_path):
    args = ['--scenarios', 'station_keeping_moderate', '--runs', '2', '--duration', '70',
            '--no-progress', '--no-figures']
    assert evaluate.main(args + ['--workers', '1', '--output', str(tmp_path / 'a')]) == 0
    assert evaluate.main(args + ['--workers', '2', '--output', str(tmp_path / 'b')]) == 0
    a = json.loads((tmp_path / 'a' / 'results.json').read_text())
    b = json.loads((tmp_path / 'b' / 'results.json').read_text())
    assert a == b and len(a) == 6  # 3 controllers x 2 seeds
    assert a[0]['metrics'] != a[1]['metrics']  # the seeds differ
    report = (tmp_path / 'a' / 'report.md').read_text()
    assert '## station_keeping_moderate' in report and 'footprint_p95 (m)' in report


def test_pairs_that_differ_only_in_their_sea_or_controller_share_the_batch_engines_tasks():
    # The controllers' station keeping in three seas, through the current's turn, on a
    # DGNSS and after a thruster failure is one batch's kind of runs; a wave gauge (another
    # estimator) or a move (another reference, another duration) is not.
    suite = load_suite()
    names = ['station_keeping_calm', 'station_keeping_moderate', 'station_keeping_rough',
             'current_step', 'station_keeping_moderate_dgnss', 'thruster_failure',
             'station_keeping_moderate_wave_gauge', 'box_trial']
    tasks = evaluate.trials(suite, names, ['paper', 'pid'], 10, None, 'batch', 25)
    runs = [(t[4], t[5], t[2]) for task, _ in tasks for t in task]
    assert len(runs) == len(set(runs)) == 8 * 2 * 10  # every trial once
    shared = [task for task, _ in tasks if len({t[4] for t in task}) > 1]
    # 120 runs (6 scenarios, 2 controllers) in five tasks of 24, both controllers in each.
    assert sorted(len(task) for task in shared) == [24] * 5
    assert {t[4] for task in shared for t in task} == set(names[:6])
    assert all({t[5] for t in task} == {'paper', 'pid'} for task in shared)
    alone = sorted((task[0][4], len(task)) for task, _ in tasks if len({t[4] for t in task}) == 1)
    assert alone == [('box_trial', 20), ('station_keeping_moderate_wave_gauge', 20)]
    assert tasks[0][0][0][4] == 'box_trial'  # the longest first
    small = evaluate.trials(suite, names[:4], ['paper'], 10, None, 'batch', 12)
    assert sorted(len(task) for task, _ in small) == [10, 10, 10, 10]  # 40 in 4, not 12+
    single = evaluate.trials(suite, names, ['paper'], 2, None, 'single', 25)
    assert all(len(task) == 1 and engine == 'single' for task, engine in single)
    assert len(single) == 8 * 2


@pytest.mark.slow
def test_the_batch_engine_gives_the_single_engines_numbers_run_by_run(tmp_path):
    # The supply vessel on thrusters, sensors and observer through the current's turn
    # (moved to 65 s), on a DGNSS and through a thruster failure (moved to 60 s), in one
    # batch of each controller: its three controllers, three seeds, one worker.
    args = ['--scenarios', 'current_step,station_keeping_moderate_dgnss,thruster_failure',
            '--runs', '3', '--duration', '75',
            '--no-progress', '--no-figures', '--workers', '1']
    shutil.copytree(os.path.dirname(CONFIG), tmp_path / 'config')
    suite = tmp_path / 'config' / 'scenarios' / 'suite.yaml'
    text = suite.read_text()
    assert 'current.step_time: 150.0' in text
    assert 'thrusters.failure_time: 150.0' in text
    suite.write_text(text.replace('step_time: 150.0', 'step_time: 65.0').replace(  # its score
        'thrusters.failure_time: 150.0', 'thrusters.failure_time: 60.0'))
    for engine in ('batch', 'single'):
        assert evaluate.main(args + ['--suite', str(suite), '--engine', engine,
                                     '--output', str(tmp_path / engine)]) == 0
    batch = json.loads((tmp_path / 'batch' / 'results.json').read_text())
    single = json.loads((tmp_path / 'single' / 'results.json').read_text())
    assert len(batch) == len(single) == 3 * 3 * 3
    worst = 0.0
    for b, s in zip(batch, single):
        assert (b['scenario'], b['controller'], b['seed']) == (
            s['scenario'], s['controller'], s['seed'])
        assert (b['engine'], s['engine']) == ('batch', 'single')
        for key, want in s['metrics'].items():
            got = b['metrics'][key]
            if want is None or math.isnan(want):
                assert got is None or math.isnan(got), key
                continue
            worst = max(worst, abs(got - want) / max(abs(want), 1e-12))
    print(f'worst relative difference of a metric: {worst:.2e}')
    assert worst <= 1e-9


def test_a_task_the_batch_engine_does_not_run_runs_singly_and_says_so(tmp_path, capsys):
    # The law with its rates normalised (by the reference's Y_d) on the heading change and
    # the station keeping, which share a task on references of their own: the batch refuses
    # that pair, so the task runs one run at a time, saying which and why.
    shutil.copytree(os.path.dirname(CONFIG), tmp_path / 'config')
    suite = tmp_path / 'config' / 'scenarios' / 'suite.yaml'
    text = suite.read_text()
    line = '      paper: {files: [controllers/supply_vessel.yaml]}\n'
    assert line in text
    suite.write_text(text.replace(line, line + '      normalised: {files: [controllers/'
                                  'supply_vessel.yaml], overrides: {dp_controller: '
                                  '{adaptation.normalisation: 1.0}}}\n', 1))
    args = ['--suite', str(suite), '--scenarios',
            'heading_change_beam_wind,station_keeping_moderate', '--controllers',
            'paper,normalised', '--runs', '1', '--duration', '61', '--no-progress',
            '--no-figures', '--workers', '1', '--output', str(tmp_path / 'out')]
    assert evaluate.main(args) == 0
    err = capsys.readouterr().err
    assert ('heading_change_beam_wind, paper; heading_change_beam_wind, normalised; '
            'station_keeping_moderate, paper; station_keeping_moderate, normalised: one run '
            'at a time (dp_controller.adaptation.normalisation: runs with references of their '
            'own do not run it in a batch)') in err
    rows = json.loads((tmp_path / 'out' / 'results.json').read_text())
    engines = {(r['scenario'], r['controller'], r['engine']) for r in rows}
    assert engines == {(s, c, 'single') for s in ('heading_change_beam_wind',
                                                  'station_keeping_moderate')
                       for c in ('paper', 'normalised')}


def test_our_reconstruction_of_du_et_al_shares_the_batch_of_its_scenario(tmp_path):
    # Du et al.'s runs step in the batch of the paper's Section 5 with the other three.
    tasks = evaluate.trials(load_suite(), ['paper_section5'], None, 3, None)
    assert len(tasks) == 1
    assert sorted({t[5] for t in tasks[0][0]}) == ['backstepping', 'du2018', 'paper', 'pid']
    args = ['--scenarios', 'paper_section5', '--controllers', 'paper,du2018', '--runs', '2',
            '--duration', '0.5', '--no-progress', '--no-figures', '--workers', '1',
            '--output', str(tmp_path)]
    assert evaluate.main(args) == 0
    engines = {r['controller']: r['engine']
               for r in json.loads((tmp_path / 'results.json').read_text())}
    assert engines == {'paper': 'batch', 'du2018': 'batch'}


def test_an_azimuth_layout_runs_in_the_batch_allocated_run_by_run_and_says_so(tmp_path,
                                                                              capsys):
    shutil.copytree(os.path.dirname(CONFIG), tmp_path / 'config')
    suite = tmp_path / 'config' / 'scenarios' / 'suite.yaml'
    suite.write_text(suite.read_text().replace(
        'files: [paper.yaml, vessels/supply_vessel.yaml, scenarios/station_keeping.yaml]',
        'files: [paper.yaml, vessels/supply_vessel.yaml, vessels/supply_vessel_azimuth.yaml, '
        'scenarios/station_keeping.yaml]', 1))
    args = ['--suite', str(suite), '--scenarios', 'station_keeping_calm', '--controllers',
            'paper,pid', '--runs', '2', '--duration', '70', '--no-progress', '--no-figures',
            '--workers', '1', '--output', str(tmp_path / 'out')]
    assert evaluate.main(args) == 0
    err = capsys.readouterr().err
    assert 'station_keeping_calm, paper; station_keeping_calm, pid: allocated run by run' in err
    rows = json.loads((tmp_path / 'out' / 'results.json').read_text())
    assert {r['engine'] for r in rows} == {'batch'} and len(rows) == 4


def test_evaluate_refuses_an_unknown_scenario(capsys):
    assert evaluate.main(['--scenarios', 'nowhere', '--no-progress']) == 2
    assert "'nowhere' is not one of" in capsys.readouterr().err


@pytest.mark.slow
def test_a_dask_cluster_of_two_workers_gives_the_local_numbers(tmp_path):
    from distributed import LocalCluster
    args = ['--scenarios', 'paper_section5', '--runs', '2', '--duration', '2',
            '--no-progress', '--no-figures']
    assert evaluate.main(args + ['--workers', '1', '--output', str(tmp_path / 'local')]) == 0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        assert evaluate.main(args + ['--scheduler', cluster.scheduler_address,
                                     '--output', str(tmp_path / 'dask')]) == 0
    local = json.loads((tmp_path / 'local' / 'results.json').read_text())
    dask = json.loads((tmp_path / 'dask' / 'results.json').read_text())
    assert local == dask and len(local) == 2 * 4  # runs x controllers of paper_section5


def test_a_config_error_crosses_a_process_boundary_intact():
    import pickle
    from marine_dp.core.errors import ConfigError
    err = pickle.loads(pickle.dumps(ConfigError('pid.kp', 'must be > 0')))
    assert (err.name, err.problem, str(err)) == ('pid.kp', 'must be > 0', 'pid.kp: must be > 0')


def test_waypoints_move_smoothly_with_their_derivatives():
    from marine_dp.core.reference import Waypoints
    ref = Waypoints([0.0, 0.0, 0.0], [(10.0, 20.0, 0.0, 0.0), (100.0, 20.0, 20.0, -0.7)],
                    60.0)
    np.testing.assert_allclose(ref(5.0)[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(ref(40.0)[0], [10.0, 0.0, 0.0])  # half way: s(1/2) = 1/2
    np.testing.assert_allclose(ref(90.0)[0], [20.0, 0.0, 0.0])
    np.testing.assert_allclose(ref(500.0)[0], [20.0, 20.0, -0.7])
    for t in (12.0, 40.0, 69.0, 130.0):  # the derivatives are those of the pose
        h = 1e-4
        d1 = (ref(t + h)[0] - ref(t - h)[0]) / (2 * h)
        d2 = (ref(t + h)[1] - ref(t - h)[1]) / (2 * h)
        np.testing.assert_allclose(ref(t)[1], d1, atol=1e-6)
        np.testing.assert_allclose(ref(t)[2], d2, atol=1e-6)
    with pytest.raises(Exception) as info:
        Waypoints([0.0] * 3, [(10.0, 1.0, 0.0, 0.0), (30.0, 2.0, 0.0, 0.0)], 60.0)
    assert 'reference.waypoints' in str(info.value)


def test_a_current_step_changes_the_current_at_its_time():
    from marine_dp.core.simulation import Scenario, SampledLoop
    sc = Scenario.from_file(FILES_SUPPLY, {'vessel_sim': {
        'current.speed': 0.5, 'current.step_time': 2.0, 'current.step_speed': 1.0,
        'current.step_direction': 1.5707963267948966, 'step_period': 0.1,
        'integration_step': 0.05}, 'dp_controller': {'control_period': 0.02}})
    loop = SampledLoop(sc, control_period=0.1)
    for _ in range(19):
        loop.step()
    np.testing.assert_allclose(loop.plant.sea.current_world(), [0.5, 0.0], atol=1e-12)
    for _ in range(2):
        loop.step()
    np.testing.assert_allclose(loop.plant.sea.current_world(), [0.0, 1.0], atol=1e-12)


@pytest.mark.slow
def test_every_trial_of_the_suite_runs_and_scores_finite():
    # Each scenario with each of its controllers, the first 70 s (past every score_from),
    # on two spawned workers (the suite's time: the trials are independent).
    from marine_dp.cli import process_pool
    from marine_dp.core.evaluation import run_trial
    with process_pool(2) as pool:
        runs = {(name, cname): pool.submit(run_trial, sc, ctrl, 1,
                                           duration=min(sc['duration'], 70.0))
                for name, sc in load_suite().items()
                for cname, ctrl in sc['controllers'].items()}
        for (name, cname), run in runs.items():
            m, _ = run.result()
            for key in ('iae_x', 'iae_y', 'iae_psi', 'footprint_p95', 'l2_tau_x'):
                assert math.isfinite(m[key]), (name, cname, key)


def test_each_scenarios_figures_are_drawn_once_its_last_trial_has_come(tmp_path):
    args = ['--scenarios', 'paper_section5', '--controllers', 'paper,pid', '--runs', '2',
            '--duration', '0.5', '--no-progress', '--workers', '1',
            '--output', str(tmp_path / 'out')]
    assert evaluate.main(args) == 0
    for name in ('paper_section5_boxplots.png', 'paper_section5_footprint.png'):
        assert (tmp_path / 'out' / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    rows = [(r['scenario'], r['controller'], r['seed'], r['metrics'], None, r['engine'])
            for r in json.loads((tmp_path / 'out' / 'results.json').read_text())]
    drawn = evaluate.FiguresAsTheyCome({'paper_section5': len(rows)}, str(tmp_path / 'figs'))
    drawn((rows[:1], None))
    assert drawn.paths == [] and not (tmp_path / 'figs').exists()
    drawn((rows[1:], None))
    assert sorted(os.path.basename(p) for p in drawn.paths) == [
        'paper_section5_boxplots.png', 'paper_section5_footprint.png']
    # A figure that fails as its trials come is drawn (and fails) again once the results
    # are written: nothing of the run is lost to it.
    (tmp_path / 'file').write_text('not a directory')
    late = evaluate.FiguresAsTheyCome({'paper_section5': len(rows)}, str(tmp_path / 'file'))
    late((rows, None))
    assert late.later == ['paper_section5'] and late.paths == []
    with pytest.raises(OSError):
        late.finish()
    # On a local pool a scenario complete while every worker is busy waits for an idle one:
    # four tasks on two workers draw nothing until the third has come.
    pooled = evaluate.FiguresAsTheyCome({'paper_section5': len(rows)},
                                        str(tmp_path / 'pooled'), tasks=4, workers=2)
    pooled((rows, None))
    pooled(([], None))
    assert pooled.ready == ['paper_section5'] and pooled.paths == []
    pooled(([], None))
    assert pooled.ready == [] and len(pooled.paths) == 2
