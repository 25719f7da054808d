"""The sea beyond the paper's model: hull terms, current, wind and waves (ROS-free)."""

import math
import os

from hypothesis import given, settings, strategies as st
from marine_dp.config.sea_states import named_sea_state
from marine_dp.core.batch_sea import BatchProcesses
from marine_dp.core.environment import (Current, drift_from_elevation, GaussMarkov, jonswap,
                                        wave_motion, Waves, Wind)
from marine_dp.core.errors import ConfigError
from marine_dp.core.model import HullTerms, VesselParameters
from marine_dp.config.files import load_params_file
from marine_dp.config.schema import SCHEMAS, validate
from marine_dp.core.simulation import SampledLoop, Scenario
import numpy as np
import pytest
from scipy.signal import welch

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')
CS2 = os.path.join(CONFIG, 'vessels', 'cybership2.yaml')
SUPPLY = os.path.join(CONFIG, 'vessels', 'supply_vessel.yaml')
PAPER = os.path.join(CONFIG, 'paper.yaml')


def cs2_hull(quadratic=(0.0, 0.0, 0.0)):
    p = validate('vessel_sim', load_params_file(CS2)['vessel_sim'])
    params = VesselParameters(p['mass_matrix'], p['damping_matrix'])
    return HullTerms(params, p['rigid_body'], quadratic), params


speed = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(u=speed, v=speed, r=speed, psi=st.floats(-4.0, 4.0))
def test_coriolis_terms_do_no_work(u, v, r, psi):
    # nu' C_RB(nu) nu = 0 and nu_r' C_A(nu_r) nu_r = 0: both matrices are skew-symmetric.
    hull, _ = cs2_hull()
    w = hull.wrench([0.0, 0.0, psi, u, v, r], (0.0, 0.0))
    assert abs(u * w[0] + v * w[1] + r * w[2]) <= 1e-9 * (1.0 + abs(u) + abs(v) + abs(r)) ** 3


def test_coriolis_terms_are_fossens_matrices():
    hull, params = cs2_hull()
    m, xg, iz = 23.8, 0.046, 1.76
    u, v, r = 0.3, -0.2, 0.1
    C_RB = np.array([[0, 0, -m * (xg * r + v)], [0, 0, m * u], [m * (xg * r + v), -m * u, 0]])
    M_A = params.M - np.array([[m, 0, 0], [0, m, m * xg], [0, m * xg, iz]])
    np.testing.assert_allclose(M_A, np.diag([2.0, 10.0, 1.0]), atol=1e-12)  # the source's
    a11, a22, a23 = M_A[0, 0], M_A[1, 1], M_A[1, 2]
    C_A = np.array([[0, 0, -(a22 * v + a23 * r)], [0, 0, a11 * u],
                    [a22 * v + a23 * r, -a11 * u, 0]])
    nu = np.array([u, v, r])
    np.testing.assert_allclose(hull.wrench([0, 0, 0, u, v, r], (0.0, 0.0)),
                               C_RB @ nu + C_A @ nu, rtol=1e-12)


def test_a_rigid_body_heavier_than_m_is_refused():
    params = VesselParameters(np.diag([25.8, 33.8, 2.76]), np.eye(3))
    with pytest.raises(ConfigError, match='negative eigenvalue') as info:
        HullTerms(params, (30.0, 0.0, 1.76))
    assert info.value.name == 'rigid_body'


def test_free_vessel_drifts_with_the_current():
    # No thrust, a constant current: the relative velocity decays, the vessel moves over
    # ground with the current.  The supply vessel (stable linear damping; its slowest
    # time constant is about 90 s, so 1500 s are 16 of them).  CyberShip II's published
    # damping turns it in a current instead (N_v: it weathervanes without heading control).
    sc = Scenario.from_file([PAPER, SUPPLY], {'vessel_sim': {
        'initial_eta': [0.0, 0.0, 0.3], 'current.speed': 0.5, 'current.direction': 1.0}})
    plant = SampledLoop(sc).plant
    for _ in range(1500):
        plant.advance([0.0, 0.0, 0.0], 1.0)
    psi = plant.eta[2]
    u, v = plant.nu[0], plant.nu[1]
    ground = (math.cos(psi) * u - math.sin(psi) * v, math.sin(psi) * u + math.cos(psi) * v)
    np.testing.assert_allclose(ground, (0.5 * math.cos(1.0), 0.5 * math.sin(1.0)), atol=1e-3)


def test_gauss_markov_has_its_stationary_statistics_and_its_seed():
    def series(seed):
        gm = GaussMarkov(2.0, 0.5, 10.0, np.random.default_rng(seed), 'x')
        return np.array([gm.step(0.5) for _ in range(200_000)])
    a = series(7)
    assert np.array_equal(a, series(7)) and not np.array_equal(a, series(8))
    assert a.mean() == pytest.approx(2.0, abs=0.02)
    assert a.std() == pytest.approx(0.5, rel=0.03)
    lag = int(10.0 / 0.5)  # the autocorrelation at one time constant is 1/e
    x = a - a.mean()
    assert np.dot(x[:-lag], x[lag:]) / np.dot(x, x) == pytest.approx(math.exp(-1.0), abs=0.03)


def test_a_batch_of_gauss_markov_processes_is_each_run_s_processes_bit_for_bit():
    # Runs of a current (two processes, one generator), one whose direction is constant,
    # one without any; over more steps than a block of draws, and a step change on the way.
    def currents():
        return [Current(0.5, 1.0, 0.1, 0.2, 60.0, np.random.default_rng([seed, 1]))
                for seed in (0, 1)] + [
                Current(0.3, 2.0, 0.1, 0.0, 60.0, np.random.default_rng([2, 1])), None]
    single, batch = currents(), currents()
    procs = BatchProcesses([None if c is None else (c.speed, c.direction) for c in batch],
                           2, 0.05)
    for k in range(2 * BatchProcesses.BLOCK + 7):
        procs.step()
        for c in single:
            if c is not None:
                c.step(0.05)
        if k == 300:
            single[1].speed.mean = single[1].speed.value = 0.9
            procs.reset(np.array([False, True, False, False]), 0, 0.9)
        want = [(c.speed.value, c.direction.value) if c else (0.0, 0.0) for c in single]
        assert np.array_equal(procs.value, np.array(want)), k
    assert procs.value[2, 1] == 2.0 and procs.value[0, 0] != 0.5


@settings(max_examples=60, deadline=None)
@given(t=st.floats(0.0, 5000.0), psi=st.floats(-10.0, 10.0), seed=st.integers(0, 10 ** 6))
def test_the_wave_yaw_is_the_sum_over_components_for_every_heading(t, psi, seed):
    # The heading is taken out of the sum by sin(2 (beta + pi - psi)) = sin 2beta cos 2psi
    # - cos 2beta sin 2psi: the yaw of a spread sea equals the sum over its components.
    w = Waves(3.0, 9.0, 3.3, 0.7, 2.0, 50, 76.2, (0.0, 0.0, 0.0), np.random.default_rng(seed))
    s = w.amplitude * w.rao * np.sin(w.omega * t + w.phase)
    direct = np.dot(s, 0.5 * w.k * np.sin(2.0 * (w.direction + math.pi - psi)))
    scale = np.dot(w.amplitude * w.rao, 0.5 * w.k)
    assert abs(w.motion(t, psi)[2] - direct) <= 1e-14 * scale
    # A batch of headings is each heading's own.
    many = wave_motion(*(np.tile(a, (3, 1)) for a in (
        w.amplitude * w.rao, w.omega, w.phase, w._cos, w._sin, w._yaw_sin, w._yaw_cos)), t,
        np.array([psi, psi + 1.0, -psi]))
    for j, p in enumerate((psi, psi + 1.0, -psi)):
        assert np.allclose([m[j] for m in many], w.motion(t, p), rtol=0.0, atol=1e-14 * scale)


def test_current_is_its_mean_without_variation():
    c = Current(0.5, math.radians(30.0), 0.0, 0.0, 600.0, np.random.default_rng(0))
    c.step(10.0)
    np.testing.assert_allclose(c.world(), (0.5 * math.cos(math.radians(30.0)),
                                           0.5 * math.sin(math.radians(30.0))))


def wind(speed=10.0, direction=0.0):
    return Wind(speed, direction, 0.0, 30.0, (0.7, 0.8, 0.1), 250.0, 900.0, 76.2,
                np.random.default_rng(0))


def test_wind_pushes_the_way_it_blows():
    q = 0.5 * 1.225 * 10.0 ** 2
    head = wind(direction=0.0).force(0.0, 0.0, 0.0)  # from the north onto the bow
    np.testing.assert_allclose(head, (-q * 0.7 * 250.0, 0.0, 0.0), atol=1e-9)
    beam = wind(direction=0.5 * math.pi).force(0.0, 0.0, 0.0)  # from the east: to port
    np.testing.assert_allclose(beam, (0.0, -q * 0.8 * 900.0, 0.0), atol=1e-6)
    quarter = wind(direction=0.25 * math.pi).force(0.0, 0.0, 0.0)  # 45 deg off the bow
    assert quarter[0] < 0 and quarter[1] < 0 and quarter[2] == pytest.approx(
        -q * 0.1 * 900.0 * 76.2, rel=1e-9)  # sin(2 gamma) = -1: the bow turns away
    # The relative wind: a vessel moving ahead at the wind's speed in a tail wind feels none.
    assert wind(direction=math.pi).force(0.0, 10.0, 0.0) == pytest.approx((0.0, 0.0, 0.0))


@settings(max_examples=200, deadline=None)
@given(beta=st.floats(-7.0, 7.0), psi=st.floats(-7.0, 7.0), turn=st.floats(-7.0, 7.0),
       u=st.floats(-5.0, 5.0), v=st.floats(-5.0, 5.0))
def test_the_wind_force_is_a_function_of_the_apparent_wind_alone(beta, psi, turn, u, v):
    # What an anemometer reads is all the force needs (the estimator's wind model takes
    # nothing else): turning the wind and the vessel together changes neither, and a calm
    # with the vessel moving is the head wind of its own speed.
    from marine_dp.core.environment import apparent_wind, wind_force
    w, turned = wind(direction=beta), wind(direction=beta + turn)
    a = w.apparent(psi, u, v)
    np.testing.assert_allclose(turned.apparent(psi + turn, u, v), a, atol=1e-9)
    np.testing.assert_allclose(turned.force(psi + turn, u, v), w.force(psi, u, v),
                               rtol=1e-7, atol=1e-4)
    assert w.force(psi, u, v) == wind_force(a, (0.7, 0.8, 0.1), 250.0, 900.0, 76.2)
    np.testing.assert_allclose(wind_force(apparent_wind(0.0, beta, psi, u, v),
                                          (0.7, 0.8, 0.1), 250.0, 900.0, 76.2),
                               wind_force(apparent_wind(math.hypot(u, v), math.atan2(v, u),
                                                        0.0, 0.0, 0.0),
                                          (0.7, 0.8, 0.1), 250.0, 900.0, 76.2),
                               rtol=1e-7, atol=1e-4)


def test_jonswap_holds_its_significant_height():
    for hs, tp, gamma in ((1.0, 6.5, 3.3), (3.0, 9.0, 3.3), (5.0, 11.0, 1.0), (2.0, 8.0, 7.0)):
        w = np.linspace(1e-3, 20.0, 400_000)
        m0 = np.trapezoid(jonswap(w, hs, tp, gamma), w)
        # DNV's A_gamma = 1 - 0.287 ln(gamma) keeps m0 = Hs^2 / 16 to about 1 %.
        assert 4.0 * math.sqrt(m0) == pytest.approx(hs, rel=0.015), (hs, tp, gamma)


def test_generated_elevation_has_the_jonswap_spectrum():
    # Three hours at 2 Hz of the realised sea: Welch's estimate against the spectrum.
    hs, tp, gamma = 3.0, 9.0, 3.3
    waves = Waves(hs, tp, gamma, 0.0, 0.0, 400, 76.2, (0.0, 0.0, 0.0),
                  np.random.default_rng(11))
    fs = 2.0
    t = np.arange(0.0, 3 * 3600.0, 1.0 / fs)
    zeta = np.zeros_like(t)
    for a, w, p in zip(waves.amplitude, waves.omega, waves.phase):
        zeta += a * np.cos(w * t + p)
    for k in (0, 1234, 20000):  # the vectorised sum is the object's elevation
        assert zeta[k] == pytest.approx(waves.elevation(t[k]), abs=1e-9)
    assert 4.0 * zeta.std() == pytest.approx(hs, rel=0.05)
    f, s_f = welch(zeta, fs=fs, nperseg=4096)
    omega, s_w = 2 * np.pi * f, s_f / (2 * np.pi)
    wp = 2 * np.pi / tp
    band = (omega > 0.8 * wp) & (omega < 1.2 * wp)
    fine = np.linspace(0.8 * wp, 1.2 * wp, 2001)
    want = np.trapezoid(jonswap(fine, hs, tp, gamma), fine)
    got = np.trapezoid(s_w[band], omega[band])
    assert got == pytest.approx(want, rel=0.10)


def test_mean_drift_is_the_average_of_the_slowly_varying_drift_and_pushes_downwave():
    waves = Waves(3.0, 9.0, 3.3, 0.5 * math.pi, 0.0, 200, 76.2, (0.05, 0.2, 0.02),
                  np.random.default_rng(3))  # from the east, beam on at psi = 0
    t = np.arange(0.0, 3 * 3600.0, 0.5)
    y = np.array([waves.drift(ti, 0.0)[1] for ti in t[::4]])
    mean = waves.mean_drift(0.0)
    assert mean[1] < 0.0 and abs(mean[0]) < 1e-6 * abs(mean[1])  # pushed to port (west)
    assert y.mean() == pytest.approx(mean[1], rel=0.05)
    assert mean[1] == pytest.approx(-1025 * 9.81 * 76.2 * 0.2 * waves.significant_height() ** 2
                                    / 16.0, rel=1e-9)


@settings(max_examples=100, deadline=None)
@given(t=st.floats(0.0, 3600.0), psi=st.floats(-4.0, 4.0), direction=st.floats(-4.0, 4.0),
       seed=st.integers(0, 1000))
def test_the_drift_of_the_elevation_is_newmans_drift_in_a_long_crested_sea(
        t, psi, direction, seed):
    # The estimator's drift model (from the elevation at the hull) and the simulator's
    # (Newman's sum over the components): one formula in a long-crested sea.
    coefficients = (0.05, 0.2, 0.02)
    waves = Waves(3.0, 9.0, 3.3, direction, 0.0, 50, 76.2, coefficients,
                  np.random.default_rng(seed))
    want = waves.drift(t, psi)
    got = drift_from_elevation(waves.elevation(t), direction + math.pi - psi, coefficients,
                               76.2)
    scale = 1025 * 9.81 * 76.2 * 0.2 * 76.2 * waves.significant_height() ** 2
    assert np.allclose(got, want, rtol=1e-9, atol=1e-12 * scale)


def test_the_drift_of_the_elevation_misses_some_of_a_spread_sea():
    # With spreading each component has its own direction: the elevation's square is then
    # an approximation.  Measured here: the slowly varying surge drift of head seas (s = 4)
    # and its estimate from the elevation, over an hour, correlate closely, and the estimate
    # is too large on average (the components off the mean direction drift less).
    coefficients = (0.05, 0.2, 0.02)
    waves = Waves(3.0, 9.0, 3.3, 0.0, 4.0, 200, 76.2, coefficients, np.random.default_rng(2))
    t = np.arange(0.0, 3600.0, 1.0)
    true = np.array([waves.drift(ti, 0.0)[0] for ti in t])
    est = np.array([drift_from_elevation(waves.elevation(ti), math.pi, coefficients, 76.2)[0]
                    for ti in t])
    kernel = np.ones(30) / 30.0  # the slowly varying part: a 30 s running mean
    lf_true, lf_est = np.convolve(true, kernel, 'valid'), np.convolve(est, kernel, 'valid')
    r = np.corrcoef(lf_true, lf_est)[0, 1]
    print(f'spread sea s = 4: correlation {r:.3f}, means {lf_true.mean():.4g} and '
          f'{lf_est.mean():.4g} N')
    assert r > 0.9
    assert 1.02 < lf_est.mean() / lf_true.mean() < 1.25


def test_first_order_wave_motion_follows_the_wave_direction():
    waves = Waves(3.0, 9.0, 3.3, 0.0, 0.0, 200, 76.2, (0.0, 0.0, 0.0),
                  np.random.default_rng(5))  # from the north: motion along north-south
    xs = np.array([waves.motion(t, 0.0) for t in np.arange(0.0, 600.0, 0.5)])
    assert xs[:, 0].std() > 0.2 and xs[:, 1].std() < 1e-9 * xs[:, 0].std()


def test_named_sea_states_and_their_froude_scaling():
    full = named_sea_state('moderate')
    model = named_sea_state('moderate', 70.0)
    assert model['waves.hs'] == pytest.approx(full['waves.hs'] / 70.0)
    assert model['waves.tp'] == pytest.approx(full['waves.tp'] / math.sqrt(70.0))
    assert model['wind.speed'] == pytest.approx(full['wind.speed'] / math.sqrt(70.0))
    assert model['waves.gamma'] == full['waves.gamma']


@pytest.mark.parametrize('key, value, words', [
    ('waves.hs', -1.0, '>= 0.0'),
    ('waves.tp', 0.0, 'positive'),
    ('waves.gamma', 0.5, '>= 1.0'),
    ('waves.gamma', 7.5, '<= 7.0'),
    # Magnitudes no sea has, which the plant turned into NaN (a pass over the schema).
    ('current.speed', 1e9, '<= 10.0'),
    ('wind.speed', 1e9, '<= 100.0'),
    ('waves.hs', 1e9, '<= 30.0'),
    ('wind.coefficients', [1e9, 0.0, 0.0], '<= 10.0'),
    ('waves.drift_coefficients', [0.0, 1e9, 0.0], '<= 10.0'),
    ('wind.lateral_area', 1e9, '<= 100000.0'),
    ('current.speed_sigma', -0.1, '>= 0.0'),
    ('wind.gust_sigma', -1.0, '>= 0.0'),
    ('current.speed', float('nan'), 'finite'),
    ('environment.sea_state', 'stormy', 'not one of'),
    ('environment.update_period', 0.0, 'positive'),
    ('waves.components', 0, '>= 1'),
])
def test_bad_environment_is_refused_naming_the_key(key, value, words):
    # waves.gamma at most 7: the normalisation of jonswap holds to 7 (core.environment).
    values = {**load_params_file(PAPER)['vessel_sim'], key: value}
    with pytest.raises(ConfigError, match=words) as info:
        validate('vessel_sim', values)
    assert info.value.name == key


@pytest.mark.parametrize('gamma', [0.9, 7.01, 20.0, 40.0])
def test_waves_refuse_a_gamma_their_spectrum_does_not_hold_for(gamma):
    # At 20 the realised Hs would be 22 % low; above 32.6 every amplitude NaN.
    with pytest.raises(ConfigError, match='within 1') as info:
        Waves(3.0, 9.0, gamma, 0.0, 0.0, 100, 76.2, (0.0, 0.0, 0.0), np.random.default_rng(0))
    assert info.value.name == 'waves.gamma'


def test_a_sea_state_and_one_of_its_keys_together_are_refused():
    with pytest.raises(ConfigError, match='set by environment.sea_state') as info:
        Scenario.from_file([PAPER, CS2], {'vessel_sim': {'environment.sea_state': 'calm',
                                                         'waves.hs': 2.0}})
    assert info.value.name == 'waves.hs'


def test_every_environment_key_is_in_the_schema():
    names = {p.name for p in SCHEMAS['vessel_sim']}
    for key in named_sea_state('calm'):
        assert key in names


def sea_run(seed, duration=20.0):
    sc = Scenario.from_file([PAPER, CS2], {
        'vessel_sim': {'environment.sea_state': 'moderate', 'environment.seed': seed,
                       'initial_eta': [0.0, 0.0, 0.0], 'waves.direction': 0.7,
                       'wind.direction': 0.9, 'current.direction': 2.0,
                       'current.speed_sigma': 0.01},
        'trajectory': {'reference.type': 'setpoint'},
        'dp_controller': {'control_period': 0.01}})
    return SampledLoop(sc).run(duration)


def test_a_sea_is_reproducible_bit_for_bit_and_its_seed_matters():
    a, b, c = sea_run(1), sea_run(1), sea_run(2)
    assert np.array_equal(a.eta, b.eta) and np.array_equal(a.tau, b.tau)
    assert not np.array_equal(a.eta, c.eta)
    # The lumped disturbance the trace records is the sea's (wind, drift, current, hull).
    assert np.abs(a.d).max() > 0.1


def test_the_papers_vessel_has_no_sea():
    sc = Scenario.from_file(PAPER)
    assert sc.sea() is None  # so the paper's plant runs exactly as before


def test_continuous_run_refuses_a_sea():
    from marine_dp.core.simulation import run_continuous
    sc = Scenario.from_file([PAPER, CS2])
    with pytest.raises(ConfigError) as info:
        run_continuous(sc, duration=0.1)
    assert info.value.name == 'offline_run.control'


def test_supply_vessel_file_is_the_sources_model():
    # M = m T^-1 Mbis T^-1 and D = m sqrt(g/L) T^-1 Dbis T^-1 (Fossen 2021, App. D).
    p = load_params_file(SUPPLY)['vessel_sim']
    m, L, g = 6.0e6, 76.2, 9.81
    T = np.diag([1.0, 1.0, L])
    Mbis = np.array([[1.1274, 0, 0], [0, 1.8902, -0.0744], [0, -0.0744, 0.1278]])
    Dbis = np.array([[0.0358, 0, 0], [0, 0.1183, -0.0124], [0, -0.0041, 0.0308]])
    np.testing.assert_allclose(np.reshape(p['mass_matrix'], (3, 3)), m * T @ Mbis @ T,
                               rtol=1e-5)
    np.testing.assert_allclose(np.reshape(p['damping_matrix'], (3, 3)),
                               m * math.sqrt(g / L) * T @ Dbis @ T, rtol=1e-5)


def test_the_parts_add_up_to_the_lumped_disturbance():
    # d_lumped - d(t) = hull terms at rest water - wind - drift - current force (all body).
    sc = Scenario.from_file([PAPER, CS2], {'vessel_sim': {
        'environment.sea_state': 'moderate', 'initial_nu': [0.05, -0.02, 0.01],
        'disturbance.type': 'paper'}})
    loop = SampledLoop(sc)
    plant = loop.plant
    for _ in range(50):
        plant.advance([0.1, 0.0, 0.0], 0.01)
    sea, x = plant.sea, plant.x.tolist()
    lumped = plant.lumped_disturbance()
    hull = sea.hull.wrench(x, (0.0, 0.0))
    parts = [sea.tau_wind, sea.tau_waves, sea.current_force(x)]
    d = sc.disturbance.values(plant.t)
    want = [d[i] + hull[i] - sum(p[i] for p in parts) for i in range(3)]
    np.testing.assert_allclose(lumped, want, rtol=1e-12, atol=1e-12)
    assert all(any(abs(v) > 0 for v in p) for p in parts)
