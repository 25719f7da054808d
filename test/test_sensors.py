"""The simulated sensors: rates, latency, dropouts, noise, bias, and their messages."""

import math
import os

from marine_dp.core.errors import ConfigError
from marine_dp.config.files import load_params_file
from marine_dp.config.schema import validate
from marine_dp.core.assembly import sensors_config
from marine_dp.core.sensors import Sensors
from marine_dp.runtime.simulator import SimulatorRuntime
import numpy as np
import pytest

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')
PAPER = os.path.join(CONFIG, 'paper.yaml')
CS2 = os.path.join(CONFIG, 'vessels', 'cybership2.yaml')
S = 1_000_000_000


def params(**changes):
    values = {**load_params_file(PAPER)['vessel_sim'], 'sensors.enabled': True,
              'step_period': 0.01, 'integration_step': 0.01}
    values.update({k.replace('__', '.'): v for k, v in changes.items()})
    return validate('vessel_sim', values)


def run(sensors, seconds, step=0.01, eta=(1.0, 2.0, 0.5), nu=(0.1, 0.0, 0.02), wave=None):
    out = []
    for k in range(int(round(seconds / step)) + 1):
        t = k * step
        w = wave(t) if wave else (0.0, 0.0, 0.0)
        out += [(t, m) for m in sensors.sample(t, eta, nu, w)]
    return out


def test_each_sensor_samples_at_its_rate_on_the_step_grid():
    p = params(**{'sensors.gnss.rate': 2.0, 'sensors.compass.rate': 10.0,
                  'sensors.velocity.enabled': True, 'sensors.velocity.rate': 5.0})
    got = run(Sensors(sensors_config(p), 0), 10.0)
    times = {kind: [m.t for _, m in got if m.kind == kind] for kind in
             ('gnss', 'compass', 'velocity')}
    assert times['gnss'] == pytest.approx([0.5 * n for n in range(21)])
    assert times['compass'] == pytest.approx([0.1 * n for n in range(101)])
    assert times['velocity'] == pytest.approx([0.2 * n for n in range(51)])
    # Noise-free: the truth itself.
    m = next(m for _, m in got if m.kind == 'gnss')
    assert m.value == (1.0, 2.0) and m.variance == (0.0, 0.0)


def test_latency_delays_delivery_and_keeps_the_time_taken():
    p = params(**{'sensors.gnss.rate': 1.0, 'sensors.gnss.latency': 0.25})
    got = [(t, m) for t, m in run(Sensors(sensors_config(p), 0), 5.0) if m.kind == 'gnss']
    assert [m.t for _, m in got] == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0])
    assert [t for t, _ in got] == pytest.approx([0.25, 1.25, 2.25, 3.25, 4.25])


def test_no_gnss_inside_a_dropout():
    p = params(**{'sensors.gnss.rate': 1.0, 'sensors.gnss.dropouts': [3.0, 4.0, 12.0, 1.0]})
    times = [m.t for _, m in run(Sensors(sensors_config(p), 0), 15.0) if m.kind == 'gnss']
    assert times == pytest.approx([0, 1, 2, 7, 8, 9, 10, 11, 13, 14, 15])


def test_noise_bias_and_their_reported_variance():
    p = params(**{'sensors.gnss.rate': 10.0, 'sensors.gnss.sigma': 0.5,
                  'sensors.gnss.bias_sigma': 2.0, 'sensors.gnss.bias_time_constant': 50.0,
                  'sensors.compass.sigma': 0.01, 'sensors.gyro.enabled': True,
                  'sensors.gyro.sigma': 0.002})
    got = run(Sensors(sensors_config(p), 3), 4000.0, step=0.1)
    x = np.array([m.value[0] for _, m in got if m.kind == 'gnss']) - 1.0
    assert x.std() == pytest.approx(math.hypot(0.5, 2.0), rel=0.15)  # bias + white
    white = np.diff(x) / math.sqrt(2.0)  # the bias barely moves in 0.1 s
    assert white.std() == pytest.approx(0.5, rel=0.05)
    m = next(m for _, m in got if m.kind == 'gnss')
    assert m.variance == pytest.approx((0.5 ** 2 + 2.0 ** 2,) * 2)
    heading = np.array([m.value[0] for _, m in got if m.kind == 'compass'])
    assert (heading - 0.5).std() == pytest.approx(0.01, rel=0.05)
    rate = np.array([m.rate for _, m in got if m.kind == 'compass'])
    assert (rate - 0.02).std() == pytest.approx(0.002, rel=0.05)


def test_the_measured_pose_carries_the_wave_motion_and_the_heading_wraps():
    p = params(**{'sensors.gnss.rate': 10.0, 'sensors.compass.rate': 10.0})

    def wave(t):
        return (0.3 * math.sin(t), -0.2 * math.cos(t), 0.05)
    got = run(Sensors(sensors_config(p), 0), 5.0, eta=(1.0, 2.0, math.pi - 0.01), wave=wave)
    for _, m in got:
        if m.kind == 'gnss':
            w = wave(m.t)
            assert m.value == pytest.approx((1.0 + w[0], 2.0 + w[1]))
        else:
            assert m.value[0] == pytest.approx(math.pi - 0.01 + 0.05 - 2 * math.pi)


def test_the_anemometer_reads_the_apparent_wind_with_its_noise_on_its_own_stream():
    p = params(**{'sensors.gnss.rate': 10.0, 'sensors.gnss.sigma': 0.5})
    windy = params(**{'sensors.gnss.rate': 10.0, 'sensors.gnss.sigma': 0.5,
                      'sensors.wind.enabled': True, 'sensors.wind.rate': 2.0,
                      'sensors.wind.sigma': 0.4})
    apparent = (-9.0, 3.0)
    plain, with_wind = Sensors(sensors_config(p), 4), Sensors(sensors_config(windy), 4)
    got, base = [], []
    for k in range(20001):
        t = k * 0.1
        got += with_wind.sample(t, (1.0, 2.0, 0.5), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0,
                                lambda: apparent)
        base += plain.sample(t, (1.0, 2.0, 0.5), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
    wind = np.array([m.value for m in got if m.kind == 'wind'])
    assert [m.t for m in got if m.kind == 'wind'] == pytest.approx([0.5 * n for n in range(4001)])
    assert wind.mean(axis=0) == pytest.approx(apparent, abs=0.03)
    assert wind.std(axis=0) == pytest.approx((0.4, 0.4), rel=0.05)
    assert next(m for m in got if m.kind == 'wind').variance == pytest.approx((0.16, 0.16))
    # The other sensors' noise is as it was without the anemometer.
    assert [m.value for m in got if m.kind != 'wind'] == [m.value for m in base]
    # Without a wind callable (no sea): the calm's apparent wind, -u and -v.
    exact = params(**{'sensors.wind.enabled': True, 'sensors.wind.sigma': 0.0})
    calm = Sensors(sensors_config(exact), 4).sample(0.0, (0.0, 0.0, 0.0), (2.0, -1.0, 0.0),
                                                    (0.0, 0.0, 0.0))
    assert [m.value for m in calm if m.kind == 'wind'] == [(-2.0, 1.0)]


def test_sensors_are_seeded():
    p = params(**{'sensors.gnss.sigma': 1.0, 'sensors.compass.sigma': 0.1})
    a = [m.value for _, m in run(Sensors(sensors_config(p), 1), 20.0)]
    assert a == [m.value for _, m in run(Sensors(sensors_config(p), 1), 20.0)]
    assert a != [m.value for _, m in run(Sensors(sensors_config(p), 2), 20.0)]


@pytest.mark.parametrize('key, value, words', [
    ('sensors.gnss.rate', 0.0, 'positive'),
    ('sensors.compass.rate', -1.0, 'positive'),
    ('sensors.gnss.sigma', -0.1, '>= 0.0'),
    ('sensors.gnss.latency', -0.1, '>= 0.0'),
    ('sensors.gyro.sigma', float('nan'), 'finite'),
])
def test_bad_sensor_parameters_are_refused_naming_the_key(key, value, words):
    with pytest.raises(ConfigError, match=words) as info:
        params(**{key: value})
    assert info.value.name == key


@pytest.mark.parametrize('key, value, words', [
    ('sensors.compass.rate', 200.0, 'faster than the simulator'),
    ('sensors.gnss.dropouts', [1.0, 2.0, 3.0], 'pairs'),
])
def test_sensor_settings_the_schema_cannot_see_are_refused_too(key, value, words):
    with pytest.raises(ConfigError, match=words) as info:
        Sensors(sensors_config(params(**{key: value})), 0)
    assert info.value.name == key


def test_the_simulator_samples_each_step_once_and_a_resend_repeats_no_measurement():
    p = {**params(**{'sensors.gnss.rate': 100.0, 'sensors.compass.rate': 100.0}),
         'time_mode': 'lockstep'}
    rt = SimulatorRuntime(p)
    rt.tick(0, True)
    first = rt.tick(S, True)
    assert [e[0] for e in first].count('measurement') == 2
    assert ('ground_truth' in [e[0] for e in first])
    resend = rt.tick(3 * S, True)  # no answer within the resend timeout
    kinds = [e[0] for e in resend]
    assert kinds[:4] == ['log', 'clock', 'sensor_step', 'odom']  # the counts repeat as well
    assert 'measurement' not in kinds and 'ground_truth' not in kinds
    assert [e for e in first if e[0] == 'sensor_step'][0][2] == dict(
        [e for e in resend if e[0] == 'sensor_step'][0][2])
    step = rt.on_wrench(0, np.zeros(3), 3 * S)
    stamps = [e[1] for e in step if e[0] == 'measurement']
    assert stamps == [10_000_000, 10_000_000]


def test_without_publish_odom_the_truth_is_only_on_ground_truth():
    p = {**params(), 'time_mode': 'lockstep', 'publish_odom': False}
    rt = SimulatorRuntime(p)
    rt.tick(0, True)
    kinds = [e[0] for e in rt.tick(S, True)]
    assert 'odom' not in kinds and 'ground_truth' in kinds
