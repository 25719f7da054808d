"""
The state estimator: wave filtering, dead reckoning, the closed loop, bad measurements.

The vessel is the supply vessel (vessels/supply_vessel.yaml) in the moderate sea (Hs 3 m,
Tp 9 s) with a 1 Hz GNSS of 0.5 m noise, a 10 Hz compass and gyro, at 50 Hz, on the
paper's law tuned for it (controllers/supply_vessel.yaml).
"""

import math
import os
import warnings

from hypothesis import given, settings, strategies as st
from marine_dp.core.observer import Observer
from marine_dp.core.simulation import metrics, SampledLoop, Scenario
from marine_dp.core import safety
from marine_dp.runtime.estimator import EstimatorRuntime
import numpy as np
import pytest
from scipy.signal import welch

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')
FILES = [os.path.join(CONFIG, 'paper.yaml'), os.path.join(CONFIG, 'vessels', 'supply_vessel.yaml'),
         os.path.join(CONFIG, 'controllers', 'supply_vessel.yaml')]
S = 1_000_000_000


def sensors(observer=True, **extra):
    return {'environment.sea_state': 'moderate', 'initial_eta': [2.0, -2.0, 0.05],
            'step_period': 0.02, 'integration_step': 0.02, 'sensors.enabled': True,
            'sensors.gnss.rate': 1.0, 'sensors.gnss.sigma': 0.5, 'sensors.compass.rate': 10.0,
            'sensors.compass.sigma': 0.002, 'sensors.gyro.enabled': True,
            'sensors.gyro.sigma': 0.0005, 'publish_odom': not observer, **extra}


def scenario(sim=None, estimator=None, observer=True):
    return Scenario.from_file(FILES, {
        'vessel_sim': sensors(observer, **(sim or {})),
        'trajectory': {'reference.type': 'setpoint'},
        'state_estimator': {'control_period': 0.02, 'waves.sea_state': 'moderate',
                            **(estimator or {})}})


def recorded(loop, steps):
    """Step ``loop``; return (t, true eta, estimated eta, GNSS fixes (t, x, y), statuses)."""
    fixes, real = [], loop.sensors.sample

    def sample(*args):
        out = real(*args)
        fixes.extend((m.t, *m.value) for m in out if m.kind == 'gnss')
        return out
    loop.sensors.sample = sample
    t, true, est, status = [], [], [], []
    for _ in range(steps):
        tk, eta, _, _, _ = loop.step()
        t.append(tk)
        true.append(eta)
        est.append(loop.estimate[0])
        status.append(loop.estimator.status)
    return np.array(t), np.array(true), np.array(est), np.array(fixes), status


def test_the_prediction_is_the_plant_model():
    # No sea, no measurements: the filter's prediction follows the plant (linear M, D).
    sc = Scenario.from_file(FILES[:2], {'vessel_sim': {'initial_eta': [0.0, 0.0, 0.3]}})
    from marine_dp.core.model import VesselSimulator
    plant = VesselSimulator(sc.params, np.array([0.0, 0.0, 0.3]), np.zeros(3), None, 0.1)
    p = sc.sections['state_estimator']
    obs = Observer(p['model.mass_matrix'], p['model.damping_matrix'], [0.0] * 3, 0.1,
                   [1.0] * 3, [0.1] * 3, [0.0] * 3, [1e9] * 3, [1.0] * 3, [1e-4] * 3)
    obs.start([0.0, 0.0, 0.3])
    for k in range(3000):  # 300 s of a varying wrench
        tau = np.array([2e5 * math.sin(0.01 * k), 1e5, 2e6 * math.cos(0.02 * k)])
        plant.t = 0.1 * k
        plant.advance(tau, 0.1, None)
        obs.predict(tau)
    # Euler against RK4 over 300 s: within 0.5 % of the distance run.
    assert np.linalg.norm(obs.eta[:2] - plant.eta[:2]) < 5e-3 * np.linalg.norm(plant.eta[:2])
    assert abs(obs.eta[2] - plant.eta[2]) < 5e-3 * abs(plant.eta[2])


#: A wave gauge at the hull and the estimator's drift model (docs/estimation.md).
WAVE_GAUGE = ({'sensors.wave.enabled': True}, {'wave_drift.enabled': True})


@pytest.mark.slow
@pytest.mark.parametrize('drift_model', [False, True], ids=['bias', 'drift_model'])
def test_the_estimate_does_not_follow_the_wave_motion(drift_model):
    # 1200 s: at the wave peak frequency the estimated position's spectrum is at least
    # 20 dB below the measured one's, in x and in y; with the drift model too (its input,
    # the elevation squared, has no power at the wave frequency, only at the difference ones).
    sc = scenario(*WAVE_GAUGE) if drift_model else scenario()
    loop = SampledLoop(sc)
    t, true, est, fixes, _ = recorded(loop, 60000)
    fp = 1.0 / loop.plant.sea.waves.tp
    for axis in (0, 1):
        f, measured = welch(fixes[:, 1 + axis], fs=1.0, nperseg=256)
        _, estimated = welch(est[::50, axis], fs=1.0, nperseg=256)
        i = int(np.argmin(np.abs(f - fp)))
        ratio_db = 10.0 * math.log10(estimated[i] / measured[i])
        print(f'axis {axis}: estimate {ratio_db:.1f} dB against the GNSS at {f[i]:.4f} Hz')
        assert ratio_db <= -20.0
    # And it is the low-frequency pose: closer to the truth than the fixes are.
    err = np.sqrt(np.mean((est[3000:, :2] - true[3000:, :2]) ** 2, axis=0))
    assert np.all(err < 0.5)


def test_dead_reckoning_through_a_30_s_dropout_warns_then_errs_then_recovers():
    sc = scenario(sim={'sensors.gnss.dropouts': [300.0, 30.0]},
                  estimator={'dead_reckoning.warn_after': 5.0,
                             'dead_reckoning.error_after': 20.0})
    loop = SampledLoop(sc)
    t, true, est, _, status = recorded(loop, int(360.0 / 0.02))
    err = np.linalg.norm(est[:, :2] - true[:, :2], axis=1)
    at = {s: int(round(s / 0.02)) for s in (300.0, 330.0)}
    before = err[at[300.0] - 3000:at[300.0]].mean()
    print(f'position error: mean {before:.3f} m over the 60 s before the dropout, '
          f'{err[at[330.0] - 1]:.3f} m at its end (30 s), '
          f'max {err[at[300.0]:at[330.0]].max():.3f} m within it')
    levels = [s[0] for s in status]
    # The first fix of the dropout would have been at 300 s: WARN after 5 s without,
    # ERROR after 20 s, OK again once fixes return.
    assert levels[at[300.0] + 200] == safety.OK  # 304 s: 4 s since the 299 s fix
    assert levels[at[300.0] + 400] == safety.WARN and 'dead reckoning' in status[
        at[300.0] + 400][1]
    assert levels[at[330.0] - 10] == safety.ERROR
    assert levels[at[330.0] + 100] == safety.OK
    assert np.all(np.isfinite(est))
    assert err[at[300.0]:at[330.0]].max() < 3.0  # bounded: the model and tau carry it


def closed_loop_metrics(observer, duration=600.0, drift_model=False):
    loop = SampledLoop(scenario(*WAVE_GAUGE, observer=observer) if drift_model
                       else scenario(observer=observer))
    trace = loop.run(duration)
    settled = trace.t >= 120.0  # after the 2 m start offset has settled
    from types import SimpleNamespace
    return metrics(SimpleNamespace(t=trace.t[settled], z1=trace.z1[settled],
                                   tau=trace.tau[settled]))


@pytest.mark.slow
def test_the_paper_law_on_the_estimate_holds_the_vessel_like_on_the_truth():
    from marine_dp.cli import process_pool
    with process_pool(2) as pool:  # the runs side by side (the suite's time)
        truth, estimate, drift = pool.map(closed_loop_metrics, (False, True, True),
                                          (600.0,) * 3, (False, False, True))
    for d in ('x', 'y', 'psi'):
        print(f'{d}: truth max {abs(truth[d]["max_z1"]):.3f} RMS {truth[d]["rms_z1"]:.3f} '
              f'L2 tau {truth[d]["l2_tau"]:.4g}; estimate max {abs(estimate[d]["max_z1"]):.3f} '
              f'RMS {estimate[d]["rms_z1"]:.3f} L2 tau {estimate[d]["l2_tau"]:.4g}; '
              f'with the drift model max {abs(drift[d]["max_z1"]):.3f} '
              f'RMS {drift[d]["rms_z1"]:.3f} L2 tau {drift[d]["l2_tau"]:.4g}')
    horizontal = {name: math.hypot(m['x']['rms_z1'], m['y']['rms_z1'])
                  for name, m in (('truth', truth), ('estimate', estimate), ('drift', drift))}
    print('horizontal RMS / the truth-fed one: estimate '
          f'{horizontal["estimate"] / horizontal["truth"]:.2f}, with the drift model '
          f'{horizontal["drift"] / horizontal["truth"]:.2f}')
    # Held: within 2 m and 0.05 rad over the last 480 s.  Fed the 0.5 m GNSS through the
    # filter it holds less tightly than on the truth (docs/estimation.md gives both).
    for d, hold in (('x', 2.0), ('y', 2.0), ('psi', 0.05)):
        for m in (truth, estimate, drift):
            assert abs(m[d]['max_z1']) < hold
    assert horizontal['drift'] < horizontal['estimate']


def drift_model_metrics(seed, drift_model):
    sim = {'environment.seed': seed, **(WAVE_GAUGE[0] if drift_model else {})}
    loop = SampledLoop(scenario(sim, WAVE_GAUGE[1] if drift_model else None))
    from marine_dp.core.evaluation import dp_metrics
    return dp_metrics(loop.run(600.0), score_from=120.0)


@pytest.mark.slow
def test_the_drift_model_shrinks_the_footprint_on_every_seed():
    # Paired seeds (the same sea, sensor noise and start), with the gauge and the drift
    # model and without: the 95 % footprint of the low-frequency pose and of the hull with
    # the wave motion on top.  The model's coefficients are the simulator's: its best case
    # (docs/estimation.md measures them 30 % off).
    from marine_dp.cli import process_pool
    runs = [(seed, on) for seed in (0, 1, 2) for on in (False, True)]
    with process_pool(2) as pool:
        got = dict(zip(runs, pool.map(drift_model_metrics, *zip(*runs))))
    for seed in (0, 1, 2):
        off, on = got[(seed, False)], got[(seed, True)]
        print(f'seed {seed}: footprint {off["footprint_p95"]:.3f} -> {on["footprint_p95"]:.3f} m, '
              f'with the waves {off["footprint_total_p95"]:.3f} -> '
              f'{on["footprint_total_p95"]:.3f} m')
        assert on['footprint_p95'] < 0.6 * off['footprint_p95']
        assert on['footprint_total_p95'] < off['footprint_total_p95']


# --- the protocol, without DDS -----------------------------------------------------------

def runtime(**changes):
    sc = scenario()
    return EstimatorRuntime({**sc.sections['state_estimator'], 'time_mode': 'lockstep',
                             **changes})


FIX = ((10.0, -5.0), (0.25, 0.25))


def test_lockstep_answers_a_step_once_its_measurements_and_the_last_wrench_came():
    rt = runtime()
    assert rt.on_step(0, {'gnss': 1, 'imu': 1, 'velocity': 0}) == []  # none came yet
    assert rt.on_step(0, {'gnss': 1, 'imu': 1, 'velocity': 0}) == []  # a resend: waits too
    assert rt.step_input.dropped == {}
    assert rt.on_gnss(0, *FIX) == []
    (odom,) = [e for e in rt.on_imu(0, 0.1, 4e-6, 0.0, 2.5e-7) if e[0] == 'odom']
    np.testing.assert_allclose(odom[2], [10.0, -5.0, 0.1])
    stamp = S // 50
    assert rt.on_step(stamp, {'gnss': 1, 'imu': 1, 'velocity': 0}) == []  # no wrench yet
    assert [e[0] for e in rt.on_wrench(0, np.zeros(3))] == ['odom']
    assert rt.on_step(stamp, {'gnss': 1, 'imu': 1, 'velocity': 0})[0][1] == stamp  # resend


def test_lockstep_waits_for_the_wave_elevation_the_step_counts():
    rt = runtime(**{'wave_drift.enabled': True})
    rt.on_gnss(0, *FIX)
    rt.on_imu(0, 0.1, 4e-6, 0.0, 2.5e-7)
    assert rt.on_step(0, {'gnss': 1, 'imu': 1, 'velocity': 0, 'wave': 1}) == []
    (odom,) = [e for e in rt.on_wave(0, 1.5) if e[0] == 'odom']
    assert rt.estimator.wave_drift.value == 1.5


def test_the_drift_model_is_off_and_warns_without_a_fresh_elevation():
    from marine_dp.core.environment import drift_from_elevation
    from marine_dp.core.assembly import estimator_from_params
    p = {**scenario().sections['state_estimator'], 'wave_drift.enabled': True,
         'wave_drift.direction': 0.5}
    est = estimator_from_params(p)
    drift = est.wave_drift
    psi = 0.3
    assert np.all(drift.force(psi, 0) == 0.0)  # no elevation yet
    start = {'gnss': [(0, FIX)], 'imu': [(0, (psi, 4e-6, None, None))]}
    est.step(0, np.zeros(3), start)
    assert est.status[0] == safety.WARN and 'no wave elevation yet' in est.status[1]
    est.step(S // 50, np.zeros(3), {'wave': [(S // 50, 2.0)]})
    assert est.status == (safety.OK, 'estimating')
    want = drift_from_elevation(2.0, 0.5 + math.pi - psi, p['wave_drift.coefficients'],
                                p['waves.length'])
    assert np.allclose(drift.force(psi, S), want) and np.linalg.norm(want) > 0.0
    # held for wave_drift.timeout (2 s), then zero with a WARN
    assert np.allclose(drift.force(psi, S // 50 + 2 * S), want)
    assert np.all(drift.force(psi, S // 50 + 2 * S + 1) == 0.0)
    est.step(3 * S, np.zeros(3), {'gnss': [(3 * S, FIX)]})
    assert est.status[0] == safety.WARN and 'for 3.0 s' in est.status[1]


def test_the_drift_input_moves_the_prediction_as_a_wrench_would():
    # The drift force enters the model's input: a step with it predicts as the step with
    # tau + drift (at the estimated heading) and no gauge does.
    from marine_dp.core.assembly import estimator_from_params
    base = scenario().sections['state_estimator']
    with_model = estimator_from_params({**base, 'wave_drift.enabled': True})
    without = estimator_from_params(base)
    start = {'gnss': [(0, FIX)], 'imu': [(0, (0.3, 4e-6, None, None))]}
    with_model.step(0, np.zeros(3), {**start, 'wave': [(0, 3.0)]})
    without.step(0, np.zeros(3), start)
    drift = with_model.wave_drift
    for k in range(1, 50):
        tau = drift.force(without.observer.x[2], (k - 1) * S // 50)
        a, _ = with_model.step(k * S // 50, np.zeros(3), {'wave': [(k * S // 50, 3.0)]})
        b, _ = without.step(k * S // 50, tau, {})
    assert np.allclose(a[0], b[0], rtol=0.0, atol=1e-9) and np.allclose(a[1], b[1], atol=1e-12)
    assert np.linalg.norm(a[1]) > 1e-4  # it moved


def test_the_wind_model_is_the_simulators_wind_force_of_the_measured_apparent_wind():
    # The same formula (core/environment.py wind_force) of the anemometer's reading: in a
    # wind of the simulator's sea, its force at the apparent wind the sea gives is the
    # sea's wind force; held for wind_model.timeout, then zero with a WARN.
    from marine_dp.core.assembly import estimator_from_params
    sc = scenario(sim={'environment.sea_state': 'moderate', 'wind.direction': 0.7})
    sea = sc.sea()
    sea.begin_step(0.0, np.array([0.0, 0.0, 0.3, 0.4, -0.2, 0.0]), 0.02)
    assert sea.wind is not None
    est = estimator_from_params({**sc.sections['state_estimator'], 'wind_model.enabled': True})
    model = est.wind_model
    apparent = sea.apparent_wind(0.3, 0.4, -0.2)
    start = {'gnss': [(0, FIX)], 'imu': [(0, (0.3, 4e-6, None, None))]}
    est.step(0, np.zeros(3), start)
    assert est.status[0] == safety.WARN and 'no apparent wind yet' in est.status[1]
    est.step(S // 50, np.zeros(3), {'wind': [(S // 50, apparent)]})
    assert est.status == (safety.OK, 'estimating')
    np.testing.assert_allclose(model.force(0.3, S), sea.tau_wind, rtol=1e-12)
    assert abs(sea.tau_wind[0]) > 1e3  # a head-ish wind of 12 m/s on 250 m^2
    assert np.all(model.force(0.3, S // 50 + 3 * S + 1) == 0.0)  # wind_model.timeout 3 s
    est.step(4 * S, np.zeros(3), {'gnss': [(4 * S, FIX)]})
    assert est.status[0] == safety.WARN and 'wind model is off' in est.status[1]


def test_the_feedforward_is_the_sum_of_the_terms_selected():
    from marine_dp.core.errors import ConfigError
    from marine_dp.core.assembly import estimator_from_params
    base = {**scenario().sections['state_estimator'], 'wind_model.enabled': True,
            'wave_drift.enabled': True}
    start = {'gnss': [(0, FIX)], 'imu': [(0, (0.3, 4e-6, None, None))],
             'wave': [(0, 2.0)], 'wind': [(0, (-12.0, 3.0))]}
    parts = {}
    for terms in (('bias',), ('wind',), ('wave_drift',), ('bias', 'wind', 'wave_drift')):
        est = estimator_from_params({**base, **{f'feedforward.{t}': True for t in terms}})
        assert est.feedforward(0) is None  # before the filter has started
        est.step(0, np.zeros(3), start)
        est.observer.x[6:9] = [4e3, -2e3, 1e5]  # a bias (NED world frame)
        parts[terms] = est.feedforward(0)
    psi = 0.3
    c, s_ = math.cos(psi), math.sin(psi)
    np.testing.assert_allclose(parts[('bias',)], [c * 4e3 - s_ * 2e3, -s_ * 4e3 - c * 2e3, 1e5])
    np.testing.assert_allclose(parts[('wind',)], est.wind_model.force(psi, 0))
    np.testing.assert_allclose(parts[('wave_drift',)], est.wave_drift.force(psi, 0))
    np.testing.assert_allclose(parts[('bias', 'wind', 'wave_drift')],
                               sum(parts[(t,)] for t in ('bias', 'wind', 'wave_drift')))
    assert all(np.linalg.norm(parts[(t,)]) > 1e2 for t in ('bias', 'wind', 'wave_drift'))
    assert estimator_from_params(base).feedforward(0) is None  # no term: no feedforward
    # feedforward.time_constant: a first-order low-pass of the sum, once per stamp.
    est = estimator_from_params({**base, 'feedforward.bias': True,
                                 'feedforward.time_constant': 10.0})
    est.step(0, np.zeros(3), start)
    assert np.all(est.feedforward(0) == 0.0)  # the bias starts at zero
    est.observer.x[6:9] = [4e3, -2e3, 1e5]
    raw = est._feedforward_raw(S)
    got = est.feedforward(S)
    np.testing.assert_allclose(got, (1.0 - math.exp(-0.1)) * raw, rtol=1e-12)
    np.testing.assert_array_equal(est.feedforward(S), got)  # the same stamp again
    np.testing.assert_allclose(est.feedforward(11 * S), (1.0 - math.exp(-1.1)) * raw,
                               rtol=1e-9)
    for term, model in (('wind', 'wind_model'), ('wave_drift', 'wave_drift')):
        with pytest.raises(ConfigError, match=f'feedforward.{term}.*{model}.enabled'):
            estimator_from_params({**base, f'{model}.enabled': False, f'feedforward.{term}': True})


def test_lockstep_waits_for_the_apparent_wind_and_answers_with_the_feedforward():
    rt = runtime(**{'wind_model.enabled': True, 'feedforward.wind': True})
    rt.on_gnss(0, *FIX)
    rt.on_imu(0, 0.1, 4e-6, 0.0, 2.5e-7)
    assert rt.on_step(0, {'gnss': 1, 'imu': 1, 'velocity': 0, 'wind': 1}) == []
    events = rt.on_wind(0, (-10.0, 0.0))
    assert [e[0] for e in events if e[0] != 'diagnostics'] == ['odom', 'feedforward']
    (ff,) = [e for e in events if e[0] == 'feedforward']
    assert ff[1] == 0 and ff[2][0] < -1e3  # a head wind pushes the vessel aft
    again = rt.on_step(0, {'gnss': 1, 'imu': 1, 'velocity': 0, 'wind': 1})  # a resend
    assert [e[0] for e in again] == ['odom', 'feedforward']


def test_bad_stamps_are_dropped_and_counted_by_reason():
    rt = runtime(time_mode='realtime')
    rt.on_gnss(5 * S, *FIX, now=5 * S)
    rt.on_gnss(4 * S, *FIX, now=5 * S)  # backwards
    rt.on_gnss(7 * S, *FIX, now=5 * S)  # 2 s in the future
    assert rt.inputs['gnss'].dropped == {'stamp_backwards': 1, 'stamp_future': 1}
    level, message, values = (lambda d: d)(rt.diagnostics())
    assert dict(values)['sensors/gnss dropped (stamp_future)'] == '1'


def test_a_diverging_estimate_is_restarted_with_an_error():
    rt = runtime(time_mode='realtime')
    rt.on_gnss(0, *FIX, now=0)
    rt.on_imu(0, 0.1, 4e-6, now=0)
    rt.on_timer(0)
    events = []
    for k in range(1, 8):  # the vessel "jumps" 500 m: every fix beyond the gate
        rt.on_gnss(k * S, (510.0, -5.0), (0.25, 0.25), now=k * S)
        rt.on_imu(k * S, 0.1, 4e-6, now=k * S)  # the compass goes on
        events += rt.on_timer(k * S)
    logs = [e for e in events if e[0] == 'log' and e[1] == safety.ERROR]
    assert logs and 'diverged' in logs[0][2]
    assert rt.estimator.resets == 1
    odom = [e for e in events if e[0] == 'odom']
    assert abs(odom[-1][2][0] - 510.0) < 1.0  # restarted at the fixes


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e12, 1e12), st.floats(-1e12, 1e12),
                          st.floats(1e-300, 1e12), st.floats(-1e3, 1e3),
                          st.floats(1e-300, 1e6), st.floats(-1e12, 1e12)),
                min_size=1, max_size=30))
def test_the_estimate_is_never_non_finite(seq):
    # Finite but extreme measurements, variances and wrenches, any order of magnitude.
    rt = runtime(time_mode='realtime')
    for k, (x, y, var, psi, psi_var, force) in enumerate(seq):
        now = k * S // 10
        rt.on_gnss(now, (x, y), (var, var), now=now)
        rt.on_imu(now, psi, psi_var, now=now)
        rt.on_wrench(now, np.array([force, force, force]), now=now)
        for e in rt.on_timer(now):
            if e[0] == 'odom':
                for a in e[2:]:
                    assert np.all(np.isfinite(a))


def test_a_wrench_that_overflows_the_filter_restarts_it_without_a_numpy_warning():
    # 1e300 N is finite (the node's decoder accepts it): the prediction overflows P to inf,
    # the step restarts the filter at the latest fix (an ERROR) and publishes a finite
    # estimate; numpy's overflow warning would be an exception under -W error.
    rt = runtime(time_mode='realtime')
    events = []
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        for k in range(4):
            now = k * S // 10
            rt.on_gnss(now, (10.0, -5.0), (0.25, 0.25), now=now)
            rt.on_imu(now, 0.1, 0.01, now=now)
            rt.on_wrench(now, np.array([1e300, -1e300, 1e300]), now=now)
            events += rt.on_timer(now)
    logs = [e[2] for e in events if e[0] == 'log' and e[1] == safety.ERROR]
    assert logs and all(m.startswith('non-finite estimate: restarted') for m in logs), events
    odom = [e for e in events if e[0] == 'odom']
    assert len(odom) == 4 and all(np.all(np.isfinite(a)) for e in odom for a in e[2:])


def test_decoding_drops_nan_a_covariance_not_positive_definite_and_no_heading():
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from marine_dp.ros.frames import Frames
    from marine_dp.ros.sensor_messages import (gnss_from_msg, imu_from_msg,
                                               wave_elevation_from_msg, wind_from_msg, wind_msg)
    from marine_dp.runtime.inputs import InputError
    from sensor_msgs.msg import Imu
    frames = Frames({'frame_convention': 'enu', 'world_frame_id': '',
                     'body_frame_id': ''})

    def gnss(x, cov):
        m = PoseWithCovarianceStamped()
        m.header.frame_id = 'odom'
        m.pose.pose.position.x = x
        m.pose.covariance = cov + [0.0] * (36 - len(cov))
        return m
    good = [0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.36]
    assert gnss_from_msg(gnss(1.0, good), frames) == ((0.0, 1.0), (0.36, 0.25))
    for msg, reason in ((gnss(float('nan'), good), 'non_finite'),
                        (gnss(1.0, [0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.1]), 'covariance'),
                        (gnss(1.0, [0.25, 0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.25]), 'covariance'),
                        (gnss(1.0, [0.25, 0.1, 0.0, 0.0, 0.0, 0.0, 0.1 + 1e-6, 0.36]),
                         'covariance'),
                        # finite, but their difference overflows (numpy warned there)
                        (gnss(1.0, [0.25, 1.7e308, 0.0, 0.0, 0.0, 0.0, -1.7e308, 0.36]),
                         'covariance')):
        with warnings.catch_warnings():
            warnings.simplefilter('error')  # refused as bad input, without a warning
            with pytest.raises(InputError) as info:
                gnss_from_msg(msg, frames)
        assert info.value.reason == reason
    # symmetric to 1e-9 of its size: kept, as np.allclose(rtol=1e-9) kept it
    near = [0.25, 0.1, 0.0, 0.0, 0.0, 0.0, 0.1 * (1.0 + 1e-12), 0.36]
    assert gnss_from_msg(gnss(1.0, near), frames) == ((0.0, 1.0), (0.36, 0.25))
    from geometry_msgs.msg import PointStamped

    def elevation(z, frame='odom'):
        m = PointStamped()
        m.header.frame_id, m.point.z = frame, z
        return m
    assert wave_elevation_from_msg(elevation(-1.25), frames) == (-1.25,)
    for msg, reason in ((elevation(float('nan')), 'non_finite'),
                        (elevation(float('inf')), 'non_finite'),
                        (elevation(1e3), 'range'), (elevation(0.5, 'base_link'), 'frame')):
        with pytest.raises(InputError) as info:
            wave_elevation_from_msg(msg, frames)
        assert info.value.reason == reason
    from geometry_msgs.msg import Vector3Stamped
    from marine_dp.core.sensors import Measurement

    def wind(x, y, frame='base_link', z=0.0):
        m = Vector3Stamped()
        m.header.frame_id = frame
        m.vector.x, m.vector.y, m.vector.z = x, y, z
        return m
    sent = wind_msg(Measurement('wind', 0.0, (-8.0, 2.5), (0.25, 0.25)), 0, frames)
    assert (sent.vector.x, sent.vector.y) == (-8.0, -2.5)  # FRD to the wire's FLU
    assert wind_from_msg(sent, frames) == ((-8.0, 2.5),)
    for msg, reason in ((wind(float('nan'), 0.0), 'non_finite'),
                        (wind(1.0, 0.0, z=float('inf')), 'non_finite'),
                        (wind(80.0, 80.0), 'range'), (wind(1.0, 0.0, 'odom'), 'frame')):
        with pytest.raises(InputError) as info:
            wind_from_msg(msg, frames)
        assert info.value.reason == reason
    imu = Imu()
    imu.header.frame_id = 'base_link'
    imu.orientation.w = 1.0
    imu.orientation_covariance = [-1.0] + [0.0] * 8  # "no orientation"
    with pytest.raises(InputError) as info:
        imu_from_msg(imu, frames)
    assert info.value.reason == 'covariance'


@pytest.mark.parametrize('name', ['paper.yaml', 'vessels/supply_vessel.yaml'])
def test_the_estimator_model_in_a_file_is_its_vessel(name):
    # Written twice (no YAML anchors in ROS 2 params files): the two must stay equal.
    from marine_dp.config.files import load_params_file
    sections = load_params_file(os.path.join(CONFIG, name))
    for key in ('mass_matrix', 'damping_matrix'):
        assert sections['state_estimator'][f'model.{key}'] == sections['vessel_sim'][key]
    est, sim = sections['state_estimator'], sections['vessel_sim']
    if 'wave_drift.coefficients' in est:
        assert est['wave_drift.coefficients'] == sim['waves.drift_coefficients']
    if 'wind_model.coefficients' in est:
        assert est['waves.length'] == sim['length_overall']  # the wind model's L_oa too
        for key in ('coefficients', 'frontal_area', 'lateral_area'):
            assert est[f'wind_model.{key}'] == sim[f'wind.{key}']


# --- a load that steps: the bias widened -------------------------------------------------

def test_white_innovations_are_seldom_a_load_change_and_a_step_is_found_a_window_on():
    from marine_dp.core.bias_reset import BiasReset
    rng = np.random.default_rng(0)
    S = np.diag([0.25, 0.3])
    reset = BiasReset(60.0, 20.0, [1e5, 1e5, 2e6])
    white = [reset.take(rng.normal(0.0, np.sqrt(np.diag(S))), S, 1.0) for _ in range(20000)]
    # q beyond 20 has a chance of 4.5e-5 for a chi-square with 2 dof: about 1 in 20000 fixes
    # if they were independent (the mean's are not).
    print(f'white innovations: {sum(white)} detections in 20000 fixes')
    assert sum(white) <= 5
    reset.restart()
    step = [reset.take(np.array([1.0, 0.0]) + rng.normal(0.0, 0.5, 2), S, 1.0)
            for _ in range(120)]
    assert step.index(True) == 59  # at the first fix a window after the start
    assert reset.statistic > 100.0
    assert sum(step) == 2  # and one window after that: the mean starts again from zero
    assert reset.detections == sum(white) + 2
    # What a detection adds: the horizontal position's and velocity's variances, the bias's.
    assert reset.added.tolist() == [0.0] * 6 + [1e10, 1e10, 4e12]
    widened = BiasReset(60.0, 20.0, [1e5, 1e5, 2e6], 1.0, 0.2).added
    assert widened.tolist() == pytest.approx([1.0, 1.0, 0.0, 0.04, 0.04, 0.0, 1e10, 1e10, 4e12])


def coloured_innovations(reset, seed, fixes, sigma=0.15, step_at=None):
    """Feed ``reset`` white GNSS innovations plus a 120 s Gauss-Markov error; return its q."""
    rng = np.random.default_rng(seed)
    S = np.diag([0.25, 0.3])
    phi, slow, found = math.exp(-1.0 / 120.0), np.zeros(2), []
    for k in range(fixes):
        slow = phi * slow + math.sqrt(1.0 - phi * phi) * sigma * rng.normal(size=2)
        step = np.array([1.0, 0.0]) if step_at is not None and k >= step_at else 0.0
        if reset.take(slow + step + rng.normal(0.0, np.sqrt(np.diag(S))), S, 1.0):
            found.append(k)
    return found


def test_the_spread_keeps_a_coloured_error_from_firing_and_a_step_is_still_found():
    # Innovations with a slow error of 0.15 m beside the white 0.5 m (the filter's S does
    # not know it): the plain statistic crosses its bound, the one normalised by the mean's
    # own spread does not; a step of 1 m after 1200 s is found by both within a window.
    from marine_dp.core.bias_reset import BiasReset
    plain = coloured_innovations(BiasReset(60.0, 20.0, [1e5, 1e5, 2e6]), 0, 20000)
    spread = coloured_innovations(
        BiasReset(60.0, 20.0, [1e5, 1e5, 2e6], spread_window=600.0, spread_gate=5.0), 0, 20000)
    print(f'coloured innovations: {len(plain)} detections, {len(spread)} with the spread')
    assert len(plain) > 20
    assert len(spread) == 0
    reset = BiasReset(60.0, 20.0, [1e5, 1e5, 2e6], spread_window=600.0, spread_gate=5.0)
    found = coloured_innovations(reset, 2, 1300, step_at=1200)
    # (This seed fires twice before the step, at 445 and 561 s, while the spread has less
    # than two thirds of its weight.)
    after = [k for k in found if k >= 1200]
    assert after and after[0] < 1260, found
    white = BiasReset(60.0, 20.0, [1e5, 1e5, 2e6], spread_window=600.0)
    assert coloured_innovations(white, 1, 20000, sigma=0.0) == []


@pytest.mark.parametrize('name, value, what', [
    ('spread_window', -1.0, 'bias.reset.spread_window: must be a finite number >= 0 s'),
    ('spread_window', float('inf'), 'bias.reset.spread_window: must be a finite number'),
    ('spread_gate', 0.0, 'bias.reset.spread_gate: must be > 0'),
    ('window', 0.0, 'bias.reset.window: must be > 0 s'),
    ('threshold', -1.0, 'bias.reset.threshold: must be > 0'),
    ('sigma', [1.0, 0.0, 1.0], 'bias.reset.sigma: must be 3 values > 0'),
    ('sigma', [1.0, 1.0], 'bias.reset.sigma: must be 3 values > 0'),
    ('position_sigma', -0.1, 'bias.reset.position_sigma: must be >= 0'),
    ('velocity_sigma', float('nan'), 'bias.reset.velocity_sigma: must be >= 0')])
def test_a_bad_bias_reset_is_refused_by_name(name, value, what):
    from marine_dp.core.bias_reset import BiasReset
    from marine_dp.core.errors import ConfigError
    args = {'window': 60.0, 'threshold': 20.0, 'sigma': [1.0, 1.0, 1.0],
            'position_sigma': 1.0, 'velocity_sigma': 0.2, name: value}
    with pytest.raises(ConfigError, match=what):
        BiasReset(**args)


def current_step_run(seed, reset, step=True):
    from marine_dp.core.evaluation import dp_metrics
    sim = {'environment.seed': seed, 'initial_eta': [0.0, 0.0, 0.0]}
    if step:
        sim.update({'current.step_time': 150.0, 'current.step_speed': 0.5,
                    'current.step_direction': math.pi / 2})
    loop = SampledLoop(scenario(sim, {'bias.reset.enabled': reset}))
    out = dp_metrics(loop.run(300.0), 150.0 if step else 0.0, score_from=60.0)
    found = loop.estimator.observer.bias_reset
    return out, (found.detections if found else 0)


@pytest.mark.slow
def test_the_bias_follows_a_current_that_turns_and_is_not_widened_in_station_keeping():
    # The suite's current step (0.5 m/s from the bow to the beam at 150 s) on the tuned
    # law, seeds 0 and 1 paired: the footprint with the detector against without; and in
    # the moderate sea without the step, seeds 0-2, no detection in 300 s.
    from marine_dp.cli import process_pool
    runs = [(s, on, True) for s in (0, 1) for on in (False, True)]
    runs += [(s, True, False) for s in (0, 1, 2)]
    with process_pool(2) as pool:
        got = dict(zip(runs, pool.map(current_step_run, *zip(*runs))))
    for seed in (0, 1):
        (off, _), (on, found) = got[(seed, False, True)], got[(seed, True, True)]
        print(f'seed {seed}: footprint {off["footprint_p95"]:.3f} -> {on["footprint_p95"]:.3f} '
              f'm, max y {off["max_excursion_y"]:.3f} -> {on["max_excursion_y"]:.3f} m, '
              f'{found} detections')
        # One detection: the widened filter settles on the new load without a swing that
        # would set it off again (the bias widened alone fired 3 and 2 times here).
        assert found == 1
        assert on['footprint_p95'] < 0.8 * off['footprint_p95']
        assert on['max_excursion_y'] < off['max_excursion_y']
    for seed in (0, 1, 2):
        assert got[(seed, True, False)][1] == 0
