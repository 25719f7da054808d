"""The batch engine (core/batch.py): N runs as arrays, each equal to its single run."""

import os

from marine_dp.benchmarks.batch_figures import batch_overrides
from marine_dp.core.batch import BatchLoop
from marine_dp.core.batch_allocation import RunByRunAllocator
from marine_dp.core.controller import LAW_PRESETS
from marine_dp.core.errors import ConfigError, NotInBatch
from marine_dp.core.simulation import SampledLoop, Scenario
import numpy as np
import pytest

from conftest import CONFIG, CONTROLLERS


def single(sc, duration, period=None):
    trace = SampledLoop(sc, period, supervised=False).run(duration)
    return trace


@pytest.mark.parametrize('changes, period', [
    (LAW_PRESETS['paper'], None),                                       # the main job's law
    ({}, None),                                                         # the default law
    ({'discretisation.tau_uses': 'before_update',
      'discretisation.integration': 'trapezoidal', 'adaptation.normalisation': 1.0,
      'adaptation.leakage': 0.01}, None),
    ({'harmonics': 0, **CONTROLLERS['backstepping']}, None),             # unadapted
    (CONTROLLERS['pid'], None),                                         # the PID
    ({'control_period': 0.01}, 0.01),                                   # 10 plant steps a sample
])
def test_a_batch_of_one_is_the_single_run_loop(changes, period):
    sc = Scenario.from_file(CONFIG, {'dp_controller': changes})
    trace = single(sc, 8.0, period)
    out = BatchLoop([sc], period).run(8.0)
    for name in ('eta', 'nu', 'z1', 'tau', 'theta_hat'):
        diff = np.abs(out[name][:, 0] - getattr(trace, name)).max()
        assert diff <= 1e-12, (name, diff)
    assert np.abs(trace.tau).max() > 10.0  # a run that moves: the comparison is not trivial


def test_a_batch_of_one_of_our_reconstruction_of_du_et_al_is_its_single_run_to_rounding():
    # Not to the bit: the batch takes Y^T alpha_hat_i as a (3, 6) by (6,) product per run,
    # the single run as the (3, 18) block-diagonal Y_d by (18,), whose sums hold the zeros.
    sc = Scenario.from_file(CONFIG, {'dp_controller': CONTROLLERS['du2018']})
    trace = single(sc, 8.0)
    out = BatchLoop([sc]).run(8.0)
    scale = np.abs(trace.tau).max(axis=0)
    diff = np.abs(out['tau'][:, 0] - trace.tau).max(axis=0)
    print(f'the wrench differs by {diff / scale} of its scale')
    assert np.all(diff <= 1e-12 * scale)
    for name in ('eta', 'nu', 'z1', 'theta_hat'):
        assert np.abs(out[name][:, 0] - getattr(trace, name)).max() <= 1e-12, name
    assert np.abs(trace.tau).max() > 10.0


def test_every_run_of_a_batch_is_its_own_single_run():
    overrides = batch_overrides(5, seed=3)
    scenarios = [Scenario.from_file(CONFIG, o) for o in overrides]
    out = BatchLoop(scenarios).run(5.0)
    finals = []
    for j, sc in enumerate(scenarios):
        trace = single(sc, 5.0)
        # To rounding, not to the bit as a batch of one: numpy's tanh over N x 3 entries
        # (vectorised) differs in the last bit from its tanh over 3 for about half of the
        # arguments (sin and cos do not), and the loop carries that 1e-16 on: measured
        # 3.4e-12 N of a 60 N wrench.  So 1e-12 of each DOF's wrench scale.
        scale = np.abs(trace.tau).max(axis=0)
        assert np.all(np.abs(out['tau'][:, j] - trace.tau).max(axis=0) <= 1e-12 * scale)
        assert np.abs(out['eta'][:, j] - trace.eta).max() <= 1e-12
        finals.append(trace.eta[-1])
    # The runs differ (start and disturbance phases), so the batch is not one run N times.
    assert np.ptp(np.array(finals), axis=0).max() > 1e-3


@pytest.mark.parametrize('overrides, supervised, key', [
    ({'dp_controller': {'feedforward.enabled': True}}, False, 'feedforward.enabled'),
])
def test_what_a_batch_cannot_run_is_refused_naming_it(overrides, supervised, key):
    with pytest.raises(ConfigError) as info:
        BatchLoop([Scenario.from_file(CONFIG, overrides)], supervised=supervised)
    assert info.value.name == key


@pytest.mark.parametrize('overrides, key', [
    ({'vessel_sim': {'integration_step': 0.0005}}, 'vessel_sim.integration_step'),
    ({'dp_controller': {'control_period': 0.002}}, 'dp_controller.control_period'),
])
def test_runs_that_differ_beyond_start_disturbance_and_controller_are_refused(overrides, key):
    a = Scenario.from_file(CONFIG)
    b = Scenario.from_file(CONFIG, overrides)
    with pytest.raises(ConfigError) as info:
        BatchLoop([a, b])
    assert info.value.name == key


def test_runs_the_supervisor_would_act_on_are_flagged():
    # A wrench limit between the two runs' peaks: only the run with the larger start error
    # (a larger initial wrench) goes beyond it.
    tight = {'dp_controller': {'safety.max_wrench': [80.0, 2000.0, 1000.0]}}
    far = {'vessel_sim': {'initial_eta': [3.0, -1.0, 1.0]}, **tight}
    scenarios = [Scenario.from_file(CONFIG, tight), Scenario.from_file(CONFIG, far)]
    loop = BatchLoop(scenarios)
    out = loop.run(2.0)
    peak = np.abs(out['tau'][:, :, 0]).max(axis=0)
    assert peak[0] < 80.0 < peak[1]  # measured 55 and 97 N
    assert loop.supervisor_needed.tolist() == [False, True]


def supply_vessel_in_a_sea(seed, **sim):
    """Return the suite's station keeping of the supply vessel, the law fed the truth."""
    files = [os.path.join(os.path.dirname(CONFIG), f) for f in (
        'paper.yaml', 'vessels/supply_vessel.yaml', 'scenarios/station_keeping.yaml',
        'controllers/supply_vessel.yaml')]
    return Scenario.from_file(files, {'vessel_sim': {
        'environment.sea_state': 'moderate', 'environment.seed': seed,
        'sensors.enabled': False, 'input': 'wrench', 'initial_eta': [0.0, 0.0, 0.0], **sim}})


@pytest.mark.parametrize('sim', [
    {},                                                         # the moderate sea
    {'current.step_time': 20.0, 'current.step_speed': 0.5,      # its current turns
     'current.step_direction': 1.5707963267948966},
])
def test_every_run_of_a_batch_in_a_sea_is_its_own_single_run(sim):
    # Current, gusty wind, waves and their drift, Coriolis and quadratic damping: each run
    # its own sea (seeds 0-2), the hull terms as arrays.
    scenarios = [supply_vessel_in_a_sea(seed, **sim) for seed in (0, 1, 2)]
    out = BatchLoop(scenarios).run(40.0)
    finals = []
    for j, sc in enumerate(scenarios):
        trace = single(sc, 40.0)
        scale = np.abs(trace.tau).max(axis=0)
        diff = np.abs(out['tau'][:, j] - trace.tau).max(axis=0)
        print(f'seed {j}: wrench differs by {diff / scale} of its scale')
        assert np.all(diff <= 1e-9 * scale)
        assert np.abs(out['eta'][:, j] - trace.eta).max() <= 1e-9
        # The wave motion, taken after the run from each sample's heading, is the single
        # run's of each sample.
        assert np.abs(out['wave'][:, j] - trace.wave).max() <= 1e-9
        finals.append(trace.eta[-1])
    # Three seas, not one: the surge differs (the waves and wind come from the bow, so the
    # sway is nearly the same for each).
    assert np.ptp(np.array(finals)[:, 0]) > 0.1


def supply_vessel(seed, controller='supply_vessel', sim=None, estimator=None, law=None,
                  thrusters=True, trajectory=None):
    """
    Return the suite's station keeping of the supply vessel, the law fed the estimate.

    On its thrusters, or (``thrusters`` False) with the wrench applied as commanded.
    """
    files = [os.path.join(os.path.dirname(CONFIG), f) for f in (
        'paper.yaml', 'vessels/supply_vessel.yaml', 'scenarios/station_keeping.yaml',
        f'controllers/{controller}.yaml')]
    return Scenario.from_file(files, {
        'vessel_sim': {'environment.sea_state': 'moderate', 'environment.seed': seed,
                       'initial_eta': [0.5 * seed, -0.3, 0.01],
                       **({} if thrusters else {'input': 'wrench'}), **(sim or {})},
        'state_estimator': {'waves.sea_state': 'moderate', **(estimator or {})},
        'dp_controller': law or {}, 'trajectory': trajectory or {}})


@pytest.mark.parametrize('sim, estimator', [
    ({}, {}),                                                           # the suite's sensors
    ({'current.step_time': 10.0, 'current.step_speed': 0.5,             # the quick bias on
      'current.step_direction': 1.5707963267948966},
     {'bias.reset.enabled': True, 'bias.reset.window': 10.0, 'bias.reset.threshold': 2.0}),
    ({'sensors.wave.enabled': True, 'sensors.wave.latency': 0.2,        # the drift model
      'environment.sea_state': 'rough'},
     {'wave_drift.enabled': True, 'waves.sea_state': 'rough'}),
    ({'sensors.wind.enabled': True, 'sensors.wave.enabled': True,       # the wind model and
      'wind.direction': 1.5707963267948966},                           # the drift model
     {'wind_model.enabled': True, 'wave_drift.enabled': True}),
    ({'sensors.gnss.dropouts': [10.0, 8.0], 'sensors.gnss.bias_sigma': 0.3,
      'sensors.velocity.enabled': True, 'sensors.velocity.sigma': 0.05}, {}),
    ({}, {'innovation.gate': 1.0, 'innovation.reset_after': 2}),        # restarts, run by run
])
def test_every_run_of_a_batch_on_its_sensors_is_its_own_single_run(sim, estimator):
    scenarios = [supply_vessel(seed, sim=sim, estimator=estimator, thrusters=False)
                 for seed in (0, 1, 2)]
    loop = BatchLoop(scenarios)
    out = loop.run(30.0)
    finals = []
    for j, sc in enumerate(scenarios):
        trace = single(sc, 30.0)
        scale = np.abs(trace.tau).max(axis=0)
        diff = np.abs(out['tau'][:, j] - trace.tau).max(axis=0)
        print(f'seed {j}: wrench differs by {diff / scale} of its scale')
        assert np.all(diff <= 1e-9 * scale)
        assert np.abs(out['eta'][:, j] - trace.eta).max() <= 1e-9
        assert np.abs(out['z1'][:, j] - trace.z1).max() <= 1e-9  # the true error, both
        finals.append(trace.eta[-1])
    assert np.ptp(np.array(finals), axis=0).max() > 0.05
    est = loop.estimator
    if estimator.get('bias.reset.enabled'):
        assert all(r.detections >= 1 for r in est.observer.bias_resets)
    if estimator.get('wind_model.enabled'):  # each run's filter on its own anemometer
        wind = np.array(est.wind_model.value)
        print('the last apparent wind per run', wind)
        assert wind.shape == (2, 3) and np.ptp(wind[1]) > 0.1 and np.all(np.abs(wind[1]) > 5)
    if 'innovation.gate' in estimator:  # each run restarts on its own rejections
        print('restarts per run', est.resets)
        assert np.all(est.resets > 0) and len(set(est.resets.tolist())) > 1


def test_runs_of_a_batch_on_gnss_of_their_own_noise_are_each_their_own_single_run():
    # The suite's GNSS (0.5 m) and a DGNSS (0.1 m) in one batch, with a GNSS dropout: each
    # run's filter takes its own fixes' variance, at its start and restart too.
    sigmas = (0.5, 0.1, 0.1, 0.3)
    scenarios = [supply_vessel(seed, sim={'sensors.gnss.sigma': s, 'sensors.gnss.dropouts':
                                          [8.0, 4.0]}, estimator={'innovation.gate': 2.0,
                                                                  'innovation.reset_after': 2})
                 for seed, s in zip((0, 1, 2, 0), sigmas)]
    loop = BatchLoop(scenarios, supervised=True)
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    print('restarts per run', loop.estimator.resets)
    assert np.all(loop.estimator.resets > 0)
    # The same seed on a GNSS five times noisier: a different run, not the same one.
    assert np.abs(out['eta'][-1, 3] - out['eta'][-1, 0]).max() > 1e-3
    with pytest.raises(ConfigError) as info:
        BatchLoop([supply_vessel(0), supply_vessel(1, sim={'sensors.gnss.sigma': 0.0})])
    assert info.value.name == 'vessel_sim.sensors.gnss.sigma'


def test_runs_of_a_batch_each_with_its_own_thruster_failure_are_their_own_single_runs():
    # No failure, the port main at 10 s, a bow tunnel at 5 s, the port main at 20 s.
    failures = (('', 0.0), ('main_port', 10.0), ('bow_1', 5.0), ('main_port', 20.0))
    scenarios = [supply_vessel(seed, sim={'thrusters.failure': name,
                                          'thrusters.failure_time': at})
                 for seed, (name, at) in zip((0, 1, 2, 1), failures)]
    loop = BatchLoop(scenarios, supervised=True)
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    # The plant's thrusts at the end: each failed thruster at zero in its own run only.
    names = [t.name for t in loop.actuators.thrusters]
    port, bow = names.index('main_port'), names.index('bow_1')
    thrust = np.array(loop.actuators.thrust)  # (n, N)
    print('port main per run', thrust[port], 'bow_1 per run', thrust[bow])
    assert thrust[port, 1] == thrust[port, 3] == thrust[bow, 2] == 0.0
    assert thrust[port, 0] != 0.0 and thrust[port, 2] != 0.0 and thrust[bow, 1] != 0.0
    with pytest.raises(ConfigError) as info:
        loop.actuators.fail_per_run(['main_port', 'keel'], [0.0, 0.0])
    assert info.value.name == 'thrusters.failure'


def each_run_is_its_supervised_single_run(loop, out, scenarios, duration):
    """Assert that every run of a supervised batch on thrusters is its single run."""
    f_max = max(t.f_max for t in loop.actuators.thrusters)
    for j, sc in enumerate(scenarios):
        trace = SampledLoop(sc).run(duration)
        scale = np.abs(trace.tau).max(axis=0)
        diff = np.abs(out['tau'][:, j] - trace.tau).max(axis=0)
        print(f'run {j}: wrench differs by {diff / scale} of its scale')
        assert np.all(diff <= 1e-9 * scale)
        assert np.abs(out['eta'][:, j] - trace.eta).max() <= 1e-9
        assert np.abs(out['thrust'][:, j] - trace.thrust).max() <= 1e-9 * f_max
        assert np.array_equal(out['limited'][:, j], trace.limited)


@pytest.mark.parametrize('controller, sim, law, latch', [
    ('supply_vessel', {}, {}, 'saturated'),                             # the suite's column
    ('supply_vessel_backstepping', {'current.step_time': 10.0,          # its current turns
                                    'current.step_speed': 0.5,
                                    'current.step_direction': 1.5707963267948966}, {},
     'actuator_limited'),
    ('supply_vessel', {'thrusters.failure': 'main_port',                # a thruster fails
                       'thrusters.failure_time': 10.0}, {}, 'actuator_limited'),
    ('supply_vessel', {}, {'safety.max_tracking_error': [1.0, 1.0, 0.05]}, 'frozen'),
    ('supply_vessel', {}, {'safety.max_fourier_weight': 1e4}, 'implausible'),
    ('supply_vessel_pid', {'current.step_time': 10.0, 'current.step_speed': 0.5,  # the PID
                           'current.step_direction': 1.5707963267948966}, {},
     'actuator_limited'),
    ('supply_vessel_pid', {}, {'safety.max_tracking_error': [1.0, 1.0, 0.05]}, 'frozen'),
    ('supply_vessel', {}, {'discretisation.integration': 'trapezoidal',  # each run's rates
                           'safety.max_tracking_error': [1.0, 1.0, 0.05]}, 'frozen'),
    ('supply_vessel', {}, {'discretisation.integration': 'trapezoidal',
                           'safety.max_fourier_weight': 1e4}, 'implausible'),
])
def test_every_supervised_run_of_a_batch_is_its_own_single_run(controller, sim, law, latch):
    # Thrusters, allocation, sensors, observer and the supervisor, each run its own.
    scenarios = [supply_vessel(seed, controller, sim, law=law) for seed in (0, 1, 2)]
    loop = BatchLoop(scenarios, supervised=True)
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    if law.get('discretisation.integration') == 'trapezoidal':  # each run's rates of before
        assert len(loop.supervisor.controller._last_rates) == 3
    counts = loop.supervisor.counts[latch]
    print(f'{latch} per run', counts)
    assert counts.sum() > 0  # the safe state is exercised


@pytest.mark.parametrize('time_constant', [0.0, 10.0])
def test_every_run_of_a_batch_with_the_feedforward_is_its_own_single_run(time_constant):
    # The bias, the wind model's and the drift model's forces fed forward, each run on its
    # own anemometer and wave gauge, the wind on the beam; through the low-pass or not.
    sim = {'sensors.wind.enabled': True, 'sensors.wave.enabled': True,
           'wind.direction': 1.5707963267948966}
    estimator = {'wind_model.enabled': True, 'wave_drift.enabled': True,
                 'feedforward.bias': True, 'feedforward.wind': True,
                 'feedforward.wave_drift': True, 'feedforward.time_constant': time_constant}
    names = ('supply_vessel', 'supply_vessel_backstepping', 'supply_vessel_pid')
    scenarios = [supply_vessel(seed, name, sim, estimator=estimator,
                               law={'feedforward.enabled': True})
                 for seed, name in zip((0, 1, 2), names)]
    loop = BatchLoop(scenarios, supervised=True)
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    ff = loop.estimator.feedforward(loop.k * loop._period_ns)
    print('the last feedforward per run', ff)
    assert ff.shape == (3, 3) and np.all(np.abs(ff[:, 1]) > 1e4)  # the beam wind's sway
    with pytest.raises(ConfigError) as info:
        BatchLoop(scenarios)  # the supervisor applies it
    assert info.value.name == 'feedforward.enabled'


def test_runs_of_a_batch_on_an_azimuth_layout_are_each_their_own_single_run():
    # Two aft azimuths: each run's allocation is its own allocator's (run by run), the
    # thrusters' angles each run's; a failure in one run, the current turning.
    files = [os.path.join(os.path.dirname(CONFIG), f) for f in (
        'paper.yaml', 'vessels/supply_vessel.yaml', 'vessels/supply_vessel_azimuth.yaml',
        'scenarios/station_keeping.yaml', 'controllers/supply_vessel.yaml')]
    sims = ({}, {'current.step_time': 10.0, 'current.step_speed': 0.5,
                 'current.step_direction': 1.5707963267948966},
            {'thrusters.failure': 'azimuth_port', 'thrusters.failure_time': 10.0})
    scenarios = [Scenario.from_file(files, {
        'vessel_sim': {'environment.sea_state': 'moderate', 'environment.seed': seed,
                       'initial_eta': [0.5 * seed, -0.3, 0.01], **sim},
        'state_estimator': {'waves.sea_state': 'moderate'}}) for seed, sim in enumerate(sims)]
    loop = BatchLoop(scenarios, supervised=True)
    assert isinstance(loop.allocator, RunByRunAllocator)
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    kinds = [t.kind for t in loop.actuators.thrusters]
    angles = loop.allocator.angles[:, kinds.index('azimuth')]
    print('the port azimuth angle per run', angles)
    assert np.ptp(angles) > 1e-3  # each run steers its own


def test_runs_of_three_controllers_in_one_batch_are_each_their_own_single_run():
    # The suite's three (the law, the unadapted law, the PID; each its own gains, limits and
    # supervisor) in one batch, their runs interleaved; the current turns, so each one's
    # supervisor acts.
    turn = {'current.step_time': 10.0, 'current.step_speed': 0.5,
            'current.step_direction': 1.5707963267948966}
    names = ('supply_vessel', 'supply_vessel_backstepping', 'supply_vessel_pid')
    scenarios = [supply_vessel(seed, name, turn) for seed in (0, 1) for name in names]
    loop = BatchLoop(scenarios, supervised=True)
    # The unadapted law is the law with its estimates held: its runs join the law's group,
    # each with its own K1 and K2; the PID is a group of its own.
    assert [g.runs.tolist() for g in loop.groups] == [[0, 1, 3, 4], [2, 5]]
    assert loop.groups[0].held.tolist() == [False, True, False, True]
    assert loop.controller is None and loop.supervisor is None  # no one controller
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    # Every run's supervisor acted (the anti-windup, on thrusters that cannot follow).
    assert all(g.supervisor.counts['actuator_limited'].min() > 0 for g in loop.groups)
    # The unadapted law's estimates stayed where they started; the law's moved.
    law = loop.groups[0].controller
    assert np.array_equal(law.theta_hat[[1, 3]], np.tile(law.theta0, (2, 1)))
    assert not np.any(law.W[[1, 3]]) and np.all(np.abs(law.W[[0, 2]]).max(axis=(1, 2)) > 0)
    # The controllers differ: the same seed's wrenches are not one controller's.
    assert np.abs(out['tau'][:, 0] - out['tau'][:, 2]).max() > 1e3
    # Unsupervised, each group flags its own runs (a wrench limit only the PID's exceeds).
    pid_peak = np.abs(out['tau'][:, 2, 0]).max()
    tight = [supply_vessel(0, name, turn, law={'safety.max_wrench': [
        0.5 * pid_peak if name.endswith('pid') else 1e12, 1e12, 1e12]}) for name in names]
    loose = BatchLoop(tight)
    loose.run(30.0, record=False)
    assert loose.supervisor_needed.tolist() == [False, False, True]


def test_runs_of_a_batch_each_on_its_own_reference_are_each_their_own_single_run():
    # The suite's heading change beside its station keeping (and an eq. 48 circle), three
    # controllers: each distinct reference taken once a sample, rows (N, 3) to the laws.
    move = {'reference.type': 'waypoints', 'reference.waypoints': [2.0, 4.0, -2.0, 0.5],
            'reference.move_time': 12.0}
    circle = {'reference.type': 'eq48', 'reference.amplitude': [3.0, 3.0, 0.1],
              'reference.frequency': 0.2, 'reference.phase': [0.0, 1.5707963267948966, 0.0],
              'reference.ramp_rate': 0.3}
    names = ('supply_vessel', 'supply_vessel_backstepping', 'supply_vessel_pid')
    scenarios = [supply_vessel(seed, name, trajectory=trajectory)
                 for seed, trajectory in ((0, move), (1, None), (2, circle)) for name in names]
    loop = BatchLoop(scenarios, supervised=True)
    own = [runs.tolist() for _, runs in loop._references]
    assert own == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]
    out = loop.run(16.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 16.0)
    # Each run followed its own: the moved runs' references and poses left the others'.
    eta_d = out['eta'] - out['z1']
    assert np.abs(eta_d[-1, 0, :2] - [4.0, -2.0]).max() < 1e-9
    assert np.abs(eta_d[-1, 3]).max() < 1e-9 and np.ptp(eta_d[:, 6, 0]) > 2.0
    assert out['eta'][-1, 0, 2] > 0.1 > abs(out['eta'][-1, 3, 2])  # turning towards 0.5 rad
    # A reference of each run's own and the law's normalisation: refused, by its name.
    normalised = [supply_vessel(0, law={'adaptation.normalisation': 0.1}), scenarios[0]]
    with pytest.raises(NotInBatch) as info:
        BatchLoop(normalised, supervised=True)
    assert info.value.name == 'dp_controller.adaptation.normalisation'


def test_runs_in_different_seas_of_one_batch_are_each_their_own_single_run():
    # Level 3's batches: each run its own wind speed and direction (hence waves, current and
    # the sea the estimator is told), the intact vessel and a failed thruster (the plant's
    # and the allocator's) together, seeds apart.
    from marine_dp.cli.capability import loads_from_params, vessel_section
    from marine_dp.core.evaluation import seeded_sections
    from marine_dp.core.level3 import environment_overrides
    vessel = [os.path.join(os.path.dirname(CONFIG), 'vessels', 'supply_vessel.yaml')]
    loads = loads_from_params(vessel_section(vessel))
    files = [CONFIG, *vessel, *(os.path.join(os.path.dirname(CONFIG), f) for f in (
        'scenarios/station_keeping.yaml', 'controllers/supply_vessel.yaml'))]
    scenarios = [Scenario.from_file(files, seeded_sections(
        environment_overrides(loads, V, deg, failed), seed))
        for V, deg, seed, failed in ((8.0, 0.0, 0, 'bow_1'), (14.0, 90.0, 1, ''),
                                     (20.0, 225.0, 0, 'bow_1'), (3.0, 300.0, 2, ''))]
    loop = BatchLoop(scenarios, supervised=True)
    assert loop.estimator.observer.model.Phi_w.shape == (4, 6, 6)  # a wave model per run
    bow = [t.name for t in loop.actuators.thrusters].index('bow_1')
    assert loop.allocator.dead[:, bow].tolist() == [True, False, True, False]
    out = loop.run(30.0)
    each_run_is_its_supervised_single_run(loop, out, scenarios, 30.0)
    # The seas differ: the wind of the 20 m/s run moves it further than the 3 m/s run's.
    travel = np.abs(out['eta'][-1] - out['eta'][0])[:, :2].max(axis=1)
    print('travel per run', travel)
    assert travel[2] > 2.0 * travel[3]


def test_only_what_is_asked_is_recorded():
    scenarios = [supply_vessel(seed) for seed in (0, 1)]
    full = BatchLoop(scenarios, supervised=True).run(2.0)
    some = BatchLoop(scenarios, supervised=True).run(2.0, record=('z1', 'limited', 'wave_xy'))
    assert set(some) == {'t', 'z1', 'limited', 'wave_xy'}
    assert np.array_equal(some['z1'], full['z1'])
    assert np.array_equal(some['limited'], full['limited'])
    # The wave motion's horizontal part alone (what the metrics read) is the whole's.
    assert some['wave_xy'].shape == (100, 2, 2) and np.ptp(some['wave_xy']) > 0.01
    assert np.abs(some['wave_xy'] - full['wave'][..., :2]).max() <= 1e-12


def test_waves_in_some_runs_of_a_batch_and_not_in_others_are_refused_by_name():
    calm = supply_vessel(1, sim={'environment.sea_state': '', 'waves.hs': 0.0,
                                 'current.speed': 0.5})
    with pytest.raises(NotInBatch) as info:
        BatchLoop([supply_vessel(0), calm], supervised=True)
    assert info.value.name == 'vessel_sim.waves.hs'


def paper_section5(law, seeds=(0, 1), reference=None):
    """
    Return the suite's paper_section5 runs of its four controllers, ``law`` on each.

    ``reference``: the trajectory overrides of the last seed's runs (their own reference).
    """
    from marine_dp.core.evaluation import load_suite, trial_scenario
    suite = load_suite(os.path.join(os.path.dirname(CONFIG), 'scenarios', 'suite.yaml'))
    sc = suite['paper_section5']
    out = []
    for seed in seeds:
        for name in ('paper', 'du2018', 'pid', 'backstepping'):
            controller = dict(sc['controllers'][name])
            overrides = dict(controller.get('overrides', {}))
            overrides['dp_controller'] = {**overrides.get('dp_controller', {}), **law}
            if reference and seed == seeds[-1]:
                overrides['trajectory'] = {**overrides.get('trajectory', {}), **reference}
            controller['overrides'] = overrides
            out.append(trial_scenario(sc, controller, seed))
    return out


@pytest.mark.parametrize('law, latch, reference', [
    ({}, None, None),
    ({'safety.max_tracking_error': [0.1, 0.1, 0.1]}, 'frozen', None),
    ({'safety.max_fourier_weight': 0.002}, 'implausible', None),
    ({'safety.max_wrench': [40.0, 50.0, 12.0]}, 'saturated', None),
    ({}, None, {'reference.amplitude': [6.0, 12.0, 0.1], 'reference.frequency': 0.3}),
])
def test_runs_of_our_reconstruction_of_du_et_al_in_a_batch_are_each_their_own_single_run(
        law, latch, reference):
    # The paper's Section 5 with its four controllers, our reconstruction of Du et al. (2018)
    # a group of its own, two seeds (their disturbances apart), each run supervised.  The
    # unadapted law (theta0 the vessel's nominal model) joins the law's group (theta0 = 0),
    # each run held at its own.  Last, the second seed's runs on a reference of their own.
    scenarios = paper_section5(law, reference=reference)
    loop = BatchLoop(scenarios, supervised=True)
    assert (loop._references is None) == (reference is None)
    assert [g.runs.tolist() for g in loop.groups] == [[0, 3, 4, 7], [1, 5], [2, 6]]
    assert loop.groups[0].held.tolist() == [False, True, False, True]
    du2018 = loop.groups[1]
    assert type(du2018.controller).__name__ == 'Du2018'
    out = loop.run(10.0)
    for j, sc in enumerate(scenarios):
        trace = SampledLoop(sc).run(10.0)
        scale = np.abs(trace.tau).max(axis=0)
        diff = np.abs(out['tau'][:, j] - trace.tau).max(axis=0)
        print(f'run {j}: wrench differs by {diff / scale} of its scale')
        assert np.all(diff <= 1e-9 * scale)
        assert np.abs(out['eta'][:, j] - trace.eta).max() <= 1e-9
        p = trace.theta_hat.shape[1]  # 18 for the reconstruction, 9 else (NaN beyond)
        assert np.abs(out['theta_hat'][:, j, :p] - trace.theta_hat).max() <= 1e-9
        assert np.all(np.isnan(out['theta_hat'][:, j, p:]))
    counts = du2018.supervisor.counts
    print('the reconstruction\'s safe states per run', counts)
    assert all(v.sum() == 0 for k, v in counts.items() if k != latch)
    if latch is not None:
        assert counts[latch].min() > 0  # the safe state is exercised in both runs


def test_trapezoidal_runs_keep_their_rates_of_before_through_a_refused_input_in_a_batch():
    # The trapezoidal rule takes the mean of this sample's rates and the last one's: a run
    # whose input is refused keeps its rates of before (the single controller refuses the
    # input before touching them), and its next step is its single run's.
    from marine_dp.core.batch_safety import BatchSupervisor
    sc = paper_section5({'discretisation.integration': 'trapezoidal'}, seeds=(0,))[0]
    singles = [sc.supervisor(), sc.supervisor()]
    batch = BatchSupervisor(sc.supervisor(), 2)
    eta = np.array([[0.3, -0.2, 0.1], [0.25, -0.1, 0.05]])
    nu = np.array([[0.1, 0.0, 0.02], [0.05, 0.01, 0.0]])
    reference = sc.reference(0.0)

    def both(eta):
        got = batch.step(0.001, eta, nu, reference)
        want = np.array([s.step(0.001, eta[j], nu[j], reference) for j, s in enumerate(singles)])
        return got, want

    for _ in range(3):
        both(eta)
    bad = eta.copy()
    bad[1, 0] = np.nan
    got, want = both(bad)
    assert np.array_equal(got[1], np.zeros(3)) and batch.counts['non_finite'].tolist() == [0, 1]
    assert batch.controller._last_rates[2].tolist() == [True, True]  # run 1 kept its rates
    for _ in range(2):
        got, want = both(eta)
        assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
        for j, s in enumerate(singles):
            assert np.abs(batch.controller.theta_hat[j] - s.controller.theta_hat).max() <= 1e-12
            assert np.abs(batch.controller.W[j] - s.controller.W).max() <= 1e-12


def test_a_run_of_the_reconstruction_refused_its_input_in_a_batch_keeps_all_it_has():
    # Its regressor filters run even where its estimates hold: a non-finite input stops
    # them as well, as the single controller refuses it; the other run goes on.
    from marine_dp.core.batch_safety import BatchSupervisor
    sc = paper_section5({}, seeds=(0,))[1]
    single = sc.supervisor()
    batch = BatchSupervisor(sc.supervisor(), 2)
    eta = np.array([[0.3, -0.2, 0.1], [0.3, -0.2, 0.1]])
    nu = np.array([[0.1, 0.0, 0.02], [0.1, 0.0, 0.02]])
    reference = sc.reference(0.0)
    for _ in range(3):
        single.step(0.001, eta[0], nu[0], reference)
        batch.step(0.001, eta, nu, reference)
    c = batch.controller
    kept = {name: getattr(c, name)[1].copy() for name in c.state_names}
    eta[1, 0] = np.nan
    tau = batch.step(0.001, eta, nu, reference)
    want = single.step(0.001, eta[0], nu[0], reference)
    assert np.array_equal(tau[1], np.zeros(3)) and batch.counts['non_finite'].tolist() == [0, 1]
    assert np.abs(tau[0] - want).max() <= 1e-12 * np.abs(want).max()
    for name, value in kept.items():
        assert np.array_equal(getattr(c, name)[1], value), name
    assert np.abs(c.filters[0] - kept['filters']).max() > 0.0  # run 0's filters moved on
