"""DP capability, DNV-ST-0111 Level 1: against a brute-force search, and its laws."""

import json
import math
import os

from hypothesis import example, given, settings, strategies as st
from marine_dp.cli import capability as cli
from marine_dp.config.files import load_params_file
from marine_dp.config.schema import validate
from marine_dp.core import capability as cap
from marine_dp.core.allocation import configuration_matrix, Thruster
from marine_dp.core.assembly import layout_from_params
import numpy as np
import pytest

VESSELS = os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels')
SUPPLY = [os.path.join(VESSELS, 'supply_vessel.yaml')]
AZIMUTH = SUPPLY + [os.path.join(VESSELS, 'supply_vessel_azimuth.yaml')]
CYBERSHIP = [os.path.join(VESSELS, 'cybership2.yaml')]


def vessel(paths):
    """Return ``(thrusters, loads, froude scale)`` of vessel files."""
    values = {}
    for path in paths:
        values.update(load_params_file(path)['vessel_sim'])
    p = validate('vessel_sim', values)
    return layout_from_params(p), cli.loads_from_params(p), p['environment.froude_scale']


def feasible(thrusters, tau, failed):
    """
    Return whether some allocation gives ``tau``, by its own linear programme (HiGHS).

    Written here from the constraints' definition (docs/capability.md), not from the
    module: each fixed thrust in [f_min, f_max], each azimuth force within the 16-gon whose
    edges face 2 pi j / 16 at f_max cos(pi / 16), a failed thruster zero.  A solution it
    finds is checked: it gives tau and keeps every limit.
    """
    from scipy.optimize import linprog
    B = configuration_matrix(thrusters)
    rows, rhs, bounds, col = [], [], [], 0
    for t in thrusters:
        dead = t.name in failed
        if t.kind == 'azimuth':
            for j in range(16):
                row = np.zeros(B.shape[1])
                th = 2 * math.pi * j / 16
                row[col:col + 2] = math.cos(th), math.sin(th)
                rows.append(row)
                rhs.append(t.f_max * math.cos(math.pi / 16))
            bounds += [(0.0, 0.0)] * 2 if dead else [(-t.f_max, t.f_max)] * 2
            col += 2
        else:
            bounds.append((0.0, 0.0) if dead else (t.f_min, t.f_max))
            col += 1
    res = linprog(np.zeros(B.shape[1]), A_ub=np.array(rows) if rows else None,
                  b_ub=rhs or None, A_eq=B, b_eq=tau, bounds=bounds, method='highs')
    if res.status != 0:
        return False
    u = res.x
    reach = max(t.f_max for t in thrusters)
    assert np.allclose(B @ u, tau, rtol=1e-7, atol=1e-6 * reach)
    for (lo, hi), v in zip(bounds, u):
        assert lo - 1e-6 * max(abs(lo), abs(hi), 1.0) <= v <= hi + 1e-6 * max(abs(hi), 1.0)
    return True


def brute_limit(thrusters, loads, beta, failed, coarse, fine):
    """Return the first wind speed of a scan at which no allocation balances the load."""
    top = loads.V[-1]
    grid = np.arange(0.0, top + coarse, coarse)
    last = 0.0
    for v in grid:
        v = min(v, top)
        if not feasible(thrusters, -loads(v, beta), failed):
            for w in np.arange(last, v + fine, fine):
                if not feasible(thrusters, -loads(min(w, v), beta), failed):
                    return min(w, v)
            return v
        last = v
    return top


@pytest.mark.parametrize('paths, failed, directions', [
    (SUPPLY, (), (45.0, 90.0, 130.0)),
    (SUPPLY, ('bow_1',), (60.0, 200.0, 250.0)),
    (AZIMUTH, ('azimuth_port',), (0.0, 100.0)),
    (CYBERSHIP, (), (35.0, 90.0, 140.0)),
])
def test_level1_equals_a_brute_force_scan_to_1e_3_m_s(paths, failed, directions):
    # The scan: the environment's wind speed in steps of 0.1 m/s (full scale), then 2e-4
    # m/s across the first step that fails, each point an independent allocation problem.
    thrusters, loads, lam = vessel(paths)
    attainable = cap.Attainable(thrusters, failed)
    s = math.sqrt(lam)
    inside = 0
    for deg in directions:
        beta = math.radians(deg)
        exact = cap.limit_wind_speed(attainable, loads, beta)
        scanned = brute_limit(thrusters, loads, beta, failed, 0.1 / s, 2e-4 / s)
        assert abs(exact - scanned) * s <= 1e-3, (deg, exact * s, scanned * s)
        inside += 0.0 < exact < loads.V[-1]  # a limit inside the table, not its cap
    assert inside >= 2


@pytest.mark.parametrize('paths', [SUPPLY, AZIMUTH, CYBERSHIP])
def test_the_thrusters_are_at_their_limit_at_the_limit(paths):
    # The facets and the allocation's linear programme agree: at the limit the least
    # largest share of its limit any thruster needs is 1 (the facet method found it, the LP
    # measures it).
    thrusters, loads, _ = vessel(paths)
    attainable = cap.Attainable(thrusters)
    for deg in range(0, 360, 30):
        beta = math.radians(deg)
        v = cap.limit_wind_speed(attainable, loads, beta)
        t, shares = cap.utilisation(thrusters, -loads(v, beta))
        if v < loads.V[-1]:
            assert abs(t - 1.0) < 1e-6, deg
        else:
            assert t <= 1.0 + 1e-9
        assert max(shares.values()) <= t + 1e-6


@pytest.mark.parametrize('paths', [SUPPLY, AZIMUTH, CYBERSHIP])
def test_no_failure_raises_capability_and_a_symmetric_vessel_has_a_symmetric_plot(paths):
    result = cli.analyse(paths, step=15.0)
    intact = [r['limit_wind_speed'] for r in result['cases']['intact']['directions']]
    for case, body in result['cases'].items():
        for r, whole in zip(body['directions'], intact):
            assert r['limit_wind_speed'] <= whole + 1e-9, case
    worst = result['worst_single_failure']['per_direction']
    assert all(w['limit_wind_speed'] <= i + 1e-9 for w, i in zip(worst, intact))
    assert result['worst_single_failure']['min_dp_number'] <= result['intact_min_dp_number']
    # Port and starboard alike (each of these vessels is: hull, loads and layout mirror).
    n = len(intact)
    for i in range(1, n):
        assert intact[i] == pytest.approx(intact[n - i], rel=1e-9, abs=1e-9), i


thruster = st.builds(
    lambda kind, x, y, alpha, f_max, reverse: (kind, x, y, alpha, f_max, -reverse * f_max),
    st.sampled_from(['tunnel', 'main', 'azimuth']), st.floats(-40.0, 40.0),
    st.floats(0.5, 10.0), st.floats(0.0, math.pi), st.floats(1e4, 5e5), st.floats(0.0, 1.0))


def mirrored(specs):
    """Return the thrusters of ``specs`` and their mirror images (y and alpha negated)."""
    out = []
    for i, (kind, x, y, alpha, f_max, f_min) in enumerate(specs):
        for side, sign in (('s', 1.0), ('p', -1.0)):
            out.append(Thruster(f'{kind}_{i}{side}', kind, (x, sign * y), sign * alpha,
                                f_max, f_min, 1e5, 0.1))
    return out


@settings(max_examples=25, deadline=None)
@given(st.lists(thruster, min_size=1, max_size=3), st.floats(0.0, 360.0))
def test_for_any_mirrored_layout_failures_lower_and_mirror_directions_agree(specs, deg):
    # Any layout that is its own mirror image (on the supply vessel's hull, which is too):
    # capability from deg and from -deg is the same, and no failure raises it.
    thrusters = mirrored(specs)
    _, loads, _ = vessel(SUPPLY)
    intact = cap.Attainable(thrusters)
    here = cap.limit_wind_speed(intact, loads, math.radians(deg))
    there = cap.limit_wind_speed(intact, loads, math.radians(-deg))
    assert here == pytest.approx(there, rel=1e-7, abs=1e-7)
    for t in thrusters:
        failed = cap.Attainable(thrusters, (t.name,))
        assert cap.limit_wind_speed(failed, loads, math.radians(deg)) <= here + 1e-9


@settings(max_examples=25, deadline=None)
@given(st.lists(thruster, min_size=2, max_size=5), st.floats(0.0, 360.0))
# Found by hypothesis: the first tunnel's line lies in the azimuth's plane, which is a plane
# only to rounding (x = 1.6e-13 m), and qhull dropped corners of that sliver.
@example([('tunnel', 0.0, 1.0, 1.0, 88768.0, -0.0),
          ('azimuth', 1.62011877544305e-13, 1.0, 0.0, 10000.0, -0.0),
          ('tunnel', 1.0, 1.0, 1.0, 10000.0, -0.0)], 0.0)
def test_for_any_layout_the_load_is_held_below_the_limit_and_not_above(specs, deg):
    # Each allocation problem solved on its own (feasible above): the limit is where
    # balance is lost, to 1e-3 m/s, for layouts of any shape.
    thrusters = [Thruster(f't{i}', kind, (x, y), alpha, f_max, f_min, 1e5, 0.1)
                 for i, (kind, x, y, alpha, f_max, f_min) in enumerate(specs)]
    _, loads, _ = vessel(SUPPLY)
    beta = math.radians(deg)
    limit = cap.limit_wind_speed(cap.Attainable(thrusters), loads, beta)
    if limit > 1e-3:
        assert feasible(thrusters, -loads(limit - 1e-3, beta), ())
    if limit < loads.V[-1] - 1e-3:
        assert not feasible(thrusters, -loads(limit + 1e-3, beta), ())


def test_the_command_writes_the_json_and_the_plot(tmp_path, capsys):
    out = tmp_path / 'cap'
    assert cli.main([*SUPPLY, '--step', '30', '--failure', 'bow_1', '--output', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'DNV-ST-0111 Level 1' in printed and 'bow_1 failed' in printed
    doc = json.loads((out / 'level1.json').read_text())
    assert set(doc['cases']) == {'intact', 'bow_1 failed'}
    assert [r['direction_deg'] for r in doc['cases']['intact']['directions']] == [
        30.0 * i for i in range(12)]
    assert doc['choices']['dynamic_allowance'] == 1.0
    assert [t['name'] for t in doc['layout']] == [t.name for t in vessel(SUPPLY)[0]]
    assert (out / 'capability.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_a_dynamic_allowance_lowers_every_limit():
    plain = cli.analyse(SUPPLY, step=45.0, failures=[])
    allowed = cli.analyse(SUPPLY, step=45.0, failures=[], dynamic_allowance=1.25)
    for a, b in zip(plain['cases']['intact']['directions'],
                    allowed['cases']['intact']['directions']):
        assert b['limit_wind_speed'] <= a['limit_wind_speed']
        if a['limit_wind_speed'] < 32.6:
            assert b['limit_wind_speed'] < a['limit_wind_speed']


@pytest.mark.parametrize('args, named', [
    ([os.path.join(VESSELS, '..', 'paper.yaml')], 'thrusters.names'),
    ([*SUPPLY, '--step', '0'], '--step'),
    ([*SUPPLY, '--failure', 'bow_9'], '--failure'),
    ([*SUPPLY, '--dynamic-allowance', '0.5'], '--dynamic-allowance'),
    ([os.path.join(VESSELS, 'missing.yaml')], 'missing.yaml'),
])
def test_bad_input_gets_one_line_naming_it_and_exit_2(args, named, capsys, tmp_path):
    assert cli.main([*args, '--output', str(tmp_path), '--no-plot']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('marine_dp_capability: ') and named in err and '\n' not in err


LEVEL3 = [*SUPPLY, '--step', '180', '--failure', 'bow_1', '--level3', '--seeds', '1',
          '--duration', '60', '--warmup', '20', '--bisections', '1', '--no-plot',
          '--no-progress']


def level3_cases(directory):
    """Return the cases of a level3.json, without its cost (wall time)."""
    return json.loads((directory / 'level3.json').read_text())['cases']


@pytest.mark.slow
def test_level3_gives_the_same_limits_here_on_a_pool_and_on_a_dask_cluster(tmp_path):
    # Short trials (60 s): what is checked is the search and the runners, not the limits
    # (docs/capability.md has a run of the defaults' kind).
    from distributed import LocalCluster
    assert cli.main([*LEVEL3, '--workers', '1', '--output', str(tmp_path / 'here')]) == 0
    assert cli.main([*LEVEL3, '--workers', '2', '--output', str(tmp_path / 'pool')]) == 0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        assert cli.main([*LEVEL3, '--scheduler', cluster.scheduler_address,
                         '--output', str(tmp_path / 'dask')]) == 0
    here = level3_cases(tmp_path / 'here')
    assert here == level3_cases(tmp_path / 'pool') == level3_cases(tmp_path / 'dask')
    assert set(here) == {'intact', 'bow_1 failed'}
    level1 = json.loads((tmp_path / 'here' / 'level1.json').read_text())['cases']
    for case, body in here.items():
        for row, one in zip(body['directions'], level1[case]['directions']):
            assert row['level1_limit'] == one['limit_wind_speed']
            lo, hi = row['bracket']
            assert lo == row['limit_wind_speed'] <= hi <= 1.25 * one['limit_wind_speed']
            # Round 0 tried the top, round 1 the middle (if the top did not hold).
            tried = sorted({t['wind_speed'] for t in row['trials']})
            assert tried[-1] == pytest.approx(min(32.6, 1.25 * one['limit_wind_speed']))
            for t in row['trials']:
                assert t['held'] == (t['distance_m'] <= 5.0 and t['heading_deg'] <= 3.0)
                assert (t['wind_speed'] <= lo) == t['held']


@pytest.mark.slow
def test_level3_on_the_batch_engine_gives_the_single_engines_limits(tmp_path, capsys):
    assert cli.main([*LEVEL3, '--workers', '1', '--engine', 'single',
                     '--output', str(tmp_path / 'single')]) == 0
    assert cli.main([*LEVEL3, '--workers', '1', '--output', str(tmp_path / 'batch')]) == 0
    assert 'one trial at a time' not in capsys.readouterr().err
    cost = json.loads((tmp_path / 'batch' / 'level3.json').read_text())['cost']
    assert cost['engine'] == 'batch' and cost['batch_size'] == cli.BATCH_SIZE
    single, batch = level3_cases(tmp_path / 'single'), level3_cases(tmp_path / 'batch')
    assert set(single) == set(batch) == {'intact', 'bow_1 failed'}
    n = 0
    for case in single:
        for one, other in zip(single[case]['directions'], batch[case]['directions']):
            assert one['bracket'] == other['bracket']  # the same search, the same limits
            for a, b in zip(one['trials'], other['trials']):
                n += 1
                assert (a['wind_speed'], a['seed'], a['held']) == (
                    b['wind_speed'], b['seed'], b['held'])
                assert b['distance_m'] == pytest.approx(a['distance_m'], rel=1e-9)
                assert b['heading_deg'] == pytest.approx(a['heading_deg'], rel=1e-9)
    assert n >= 8


def level3_jobs(*overlays, vessel=SUPPLY):
    from marine_dp.config.files import default_config
    from marine_dp.core import level3 as l3
    config = os.path.dirname(default_config())
    files = [default_config(), *vessel,
             os.path.join(config, 'scenarios', 'station_keeping.yaml'),
             os.path.join(config, 'controllers', 'supply_vessel.yaml'),
             *(os.path.join(config, o) for o in overlays)]
    loads = cli.loads_from_params(cli.vessel_section(SUPPLY))
    criteria = l3.Criteria(duration=2.0, warmup=1.0)
    return [(('intact', deg), 10.0, 0, files, l3.environment_overrides(loads, 10.0, deg),
             criteria) for deg in (0.0, 90.0)]


def test_trials_the_batch_engine_refuses_run_one_at_a_time_and_say_why():
    # A trial in no wind (no sea at all: the supply vessel's M and D alone, eq. (1)) beside
    # one in a sea: a batch holds a sea in every run or in none.
    from marine_dp.core import level3 as l3
    jobs = level3_jobs()
    key, _, seed, files, _, criteria = jobs[0]
    loads = cli.loads_from_params(cli.vessel_section(SUPPLY))
    jobs[0] = (key, 0.0, seed, files, l3.environment_overrides(loads, 0.0, key[1]), criteria)
    used, results = l3.run_batch_job(jobs)
    assert 'vessel_sim.environment' in used
    assert results == [l3.run_job(job) for job in jobs]


def test_an_azimuth_layouts_trials_run_in_a_batch_as_they_run_singly():
    from marine_dp.core import level3 as l3
    jobs = level3_jobs(vessel=AZIMUTH)
    used, results = l3.run_batch_job(jobs)
    assert used == 'batch'
    for got, single in zip(results, (l3.run_job(job) for job in jobs)):
        assert got[:3] == single[:3] and got[3][0] == single[3][0]
        assert got[3][1] == pytest.approx(single[3][1], rel=1e-9)


def test_the_wind_feedforward_overlay_runs_in_a_batch_as_it_runs_singly():
    # The anemometer, the estimator's wind model and the controller's feedforward.
    from marine_dp.core import level3 as l3
    jobs = level3_jobs(os.path.join('scenarios', 'wind_feedforward.yaml'))
    used, results = l3.run_batch_job(jobs)
    assert used == 'batch'
    for (key, V, seed, (held, distance, heading)), single in zip(
            results, (l3.run_job(job) for job in jobs)):
        assert (key, V, seed, held) == single[:3] + (single[3][0],)
        assert distance == pytest.approx(single[3][1], rel=1e-9)
        assert heading == pytest.approx(single[3][2], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize('args, named', [
    (['--seeds', '0'], '--seeds'),
    (['--batch-size', '0'], '--batch-size'),
    (['--warmup', '2000'], '--warmup'),
    (['--controller', '/nonexistent.yaml'], 'nonexistent.yaml'),
    (['--params-file', '/nowhere/overlay.yaml'], 'overlay.yaml'),
])
def test_bad_level3_input_gets_one_line_naming_it(args, named, capsys, tmp_path):
    assert cli.main([*SUPPLY, '--step', '180', '--level3', *args, '--output',
                     str(tmp_path), '--no-plot', '--no-progress']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('marine_dp_capability: ') and named in err and '\n' not in err


def test_the_wind_feedforward_overlay_turns_on_the_anemometer_model_and_feedforward():
    # What --level3 --params-file config/scenarios/wind_feedforward.yaml runs with.
    from marine_dp.config.files import default_config, load_scenario
    config = os.path.dirname(default_config())
    sections = load_scenario([default_config(), *SUPPLY,
                              os.path.join(config, 'scenarios', 'station_keeping.yaml'),
                              os.path.join(config, 'controllers', 'supply_vessel.yaml'),
                              os.path.join(config, 'scenarios', 'wind_feedforward.yaml')])
    assert sections['vessel_sim']['sensors.wind.enabled']
    assert sections['state_estimator']['wind_model.enabled']
    assert sections['state_estimator']['feedforward.wind']
    assert sections['dp_controller']['feedforward.enabled']
