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
The models of validated node parameters: the one place of core that reads their names.

The models of core take typed values (arguments, :class:`~marine_dp.core.sensors.
SensorConfig`); the nodes and the offline loop hold their parameters as the schema of
:mod:`marine_dp.config.schema` names them (``waves.hs``, ``sensors.gnss.rate``).  Each
function here builds one model of a node's validated section, so that the ``vessel_sim``
node and the offline Scenario (the ``state_estimator`` node and the offline loop, and so
on) build the same thing.  The controllers' builders are :mod:`~marine_dp.core.registry`'s.
"""

import math

import numpy as np

from marine_dp.config.sea_states import named_sea_state, sea_values
from marine_dp.core.allocation import Allocator, Thruster, ThrusterDynamics
from marine_dp.core.bias_reset import BiasReset
from marine_dp.core.environment import Current, Sea, Waves, Wind
from marine_dp.core.errors import ConfigError
from marine_dp.core.model import HullTerms, make_disturbance, VesselParameters
from marine_dp.core.observer import (Estimator, Observer, wave_tuning, WaveDrift,
                                     WindModel)
from marine_dp.core.reference import RampedSinusoid, Setpoint, Waypoints
from marine_dp.core.registry import make_controller
from marine_dp.core.safety import SafetyLimits, Supervisor
from marine_dp.core.sensors import Channel, SensorConfig, Sensors


# The vessel and its sea (vessel_sim).

def vessel_from_params(p):
    """
    Build the plant of validated ``vessel_sim`` parameters.

    The one place that reads them: the offline Scenario and the ``vessel_sim`` node both call
    it, so they simulate the same vessel.

    Returns
    -------
    tuple
        ``(VesselParameters, eta0, nu0, Disturbance)``; ``eta0`` in rad whatever
        ``initial_yaw_unit`` says.

    """
    eta0 = np.array(p['initial_eta'], dtype=float)
    if p['initial_yaw_unit'] == 'deg':
        eta0[2] = math.radians(eta0[2])
    disturbance = make_disturbance(p['disturbance.type'], p['disturbance.bias'],
                                   p['disturbance.amplitude'], p['disturbance.frequency'],
                                   p['disturbance.phase'])
    return (VesselParameters(p['mass_matrix'], p['damping_matrix']), eta0,
            np.array(p['initial_nu'], dtype=float), disturbance)


def make_sea(p, params):
    """
    Build a fresh Sea of validated ``vessel_sim`` parameters, or None.

    None when the vessel is the paper's (no Coriolis, no quadratic damping, no current,
    wind or waves): the plant then runs the paper's model exactly as before.  Each call
    gives a new Sea seeded with ``environment.seed``: two simulators of one configuration
    see the same sea.
    """
    p = sea_values(p)
    current = wind = waves = None
    step = None
    if p['current.step_time'] > 0.0:
        step = (p['current.step_time'], p['current.step_speed'], p['current.step_direction'])
    if p['current.speed'] > 0.0 or p['current.speed_sigma'] > 0.0 or step:
        current = Current(p['current.speed'], p['current.direction'], p['current.speed_sigma'],
                          p['current.direction_sigma'], p['current.time_constant'],
                          np.random.default_rng([p['environment.seed'], 1]), step)
    if p['wind.speed'] > 0.0 or p['wind.gust_sigma'] > 0.0:
        wind = Wind(p['wind.speed'], p['wind.direction'], p['wind.gust_sigma'],
                    p['wind.gust_time_constant'], p['wind.coefficients'],
                    p['wind.frontal_area'], p['wind.lateral_area'], p['length_overall'],
                    np.random.default_rng([p['environment.seed'], 2]))
    if p['waves.hs'] > 0.0:
        waves = Waves(p['waves.hs'], p['waves.tp'], p['waves.gamma'], p['waves.direction'],
                      p['waves.spreading'], p['waves.components'], p['length_overall'],
                      p['waves.drift_coefficients'],
                      np.random.default_rng([p['environment.seed'], 3]))
    quadratic = p['quadratic_damping']
    if not (p['coriolis'] or any(quadratic) or current or wind or waves):
        return None
    hull = HullTerms(params, p['rigid_body'] if p['coriolis'] else None, quadratic)
    return Sea(hull, current, wind, waves, p['environment.update_period'])


# The sensors (vessel_sim).

def sensors_config(p):
    """
    Return the SensorConfig of validated ``vessel_sim`` params (``sensors.*``).

    Raises
    ------
    ConfigError
        ``sensors.gnss.dropouts`` not in pairs.

    """
    def channel(name, latency=True):
        return Channel(p[f'sensors.{name}.rate'], p[f'sensors.{name}.sigma'],
                       p[f'sensors.{name}.latency'] if latency else 0.0)

    def optional(name, latency=True):
        return channel(name, latency) if p[f'sensors.{name}.enabled'] else None

    drops = list(p['sensors.gnss.dropouts'])
    if len(drops) % 2:
        raise ConfigError('sensors.gnss.dropouts', 'must be pairs [start, duration >= 0] '
                                                   f'(s), got {drops}')
    return SensorConfig(
        p['step_period'], channel('gnss'), channel('compass'),
        gnss_bias_sigma=p['sensors.gnss.bias_sigma'],
        gnss_bias_time_constant=p['sensors.gnss.bias_time_constant'],
        gnss_dropouts=tuple(zip(drops[0::2], drops[1::2])),
        gyro_sigma=p['sensors.gyro.sigma'] if p['sensors.gyro.enabled'] else None,
        velocity=optional('velocity', latency=False), wave=optional('wave'),
        wind=optional('wind'))


def make_sensors(p):
    """Build the Sensors of validated ``vessel_sim`` params, or None if they are off."""
    return Sensors(sensors_config(p), p['environment.seed']) if p['sensors.enabled'] else None


# The thrusters (vessel_sim, thrust_allocator).

#: The ``thrusters.*`` lists of one entry per thruster of ``thrusters.names``.


LAYOUT_KEYS = ('kinds', 'x', 'y', 'alpha', 'f_max', 'f_min', 'rate', 'azimuth_rate',
               'time_constant')


def layout_from_params(p):
    """
    Return the thrusters of validated parameters (``thrusters.*``), or [] for none.

    Raises
    ------
    ConfigError
        A list whose length is not that of ``thrusters.names``, naming it, or a bad
        thruster (see :class:`~marine_dp.core.allocation.Thruster`).

    """
    names = list(p['thrusters.names'])
    if names == ['']:
        return []
    for key in LAYOUT_KEYS:
        if len(p[f'thrusters.{key}']) != len(names):
            raise ConfigError(f'thrusters.{key}', f'must have {len(names)} entries (one per '
                                                  f'thruster of thrusters.names), got '
                                                  f'{len(p[f"thrusters.{key}"])}')
    if len(set(names)) != len(names) or '' in names:
        raise ConfigError('thrusters.names', f'must be distinct and non-empty, got {names}')
    out = []
    for i, name in enumerate(names):
        def get(key):
            return p[f'thrusters.{key}'][i]
        out.append(Thruster(name, get('kinds'), (get('x'), get('y')), get('alpha'),
                            get('f_max'), get('f_min'), get('rate'), get('azimuth_rate')))
        if not get('time_constant') > 0.0:
            raise ConfigError(f'thrusters.{name}.time_constant',
                              f"must be > 0 s, got {get('time_constant')}")
    return out


def actuators_from_params(p):
    """
    Return the ThrusterDynamics of validated ``vessel_sim`` params, or None for a wrench.

    Raises
    ------
    ConfigError
        ``input: thrusters`` without a layout, or ``thrusters.failure`` without thrusters.

    """
    if p['input'] != 'thrusters':
        if p['thrusters.failure']:
            raise ConfigError('thrusters.failure', "needs input 'thrusters'")
        return None
    layout = layout_from_params(p)
    if not layout:
        raise ConfigError('thrusters.names', "input 'thrusters' needs a layout")
    return ThrusterDynamics(layout, p['thrusters.time_constant'], p['thrusters.failure'],
                            p['thrusters.failure_time'])


def allocator_from_params(thrusters, p, period=None):
    """
    Return the Allocator of ``thrusters`` with validated ``thrust_allocator`` params.

    The thrusters of ``allocation.unavailable`` are left out from the start.
    """
    alloc = Allocator(thrusters, p['allocation.period'] if period is None else period,
                      p['allocation.slack_weight'], p['allocation.solver'])
    names = [t.name for t in thrusters]
    for name in p['allocation.unavailable']:
        if name and name not in names:
            raise ConfigError('allocation.unavailable', f'{name!r} is not one of {names}')
        if name:
            alloc.fail(name)
    return alloc


# The state estimator.


def wave_model_from_params(p):
    """
    Return ``(omega_0, sigma_w)`` of validated ``state_estimator`` params.

    From the named sea state ``waves.sea_state`` (Froude-scaled) or ``waves.hs`` and
    ``waves.tp``; ``tp`` 0 turns the wave model off (sigma 0).
    """
    hs, tp = p['waves.hs'], p['waves.tp']
    if p['waves.sea_state']:
        sea = named_sea_state(p['waves.sea_state'], p['waves.froude_scale'])
        hs, tp = sea['waves.hs'], sea['waves.tp']
    if tp == 0.0:
        return (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)
    omega, sigma = wave_tuning(hs, tp, p['waves.length'])
    return (omega,) * 3, sigma


def observer_from_params(p):
    """Build the Observer of validated ``state_estimator`` params."""
    omega_0, sigma = wave_model_from_params(p)
    return Observer(p['model.mass_matrix'], p['model.damping_matrix'],
                    p['model.quadratic_damping'], p['control_period'], omega_0,
                    (p['waves.damping'],) * 3, sigma, p['bias.time_constant'], p['bias.noise'],
                    p['velocity_noise'], p['innovation.gate'], p['innovation.reset_after'],
                    bias_reset_from_params(p))


def bias_reset_from_params(p):
    """Build the BiasReset of validated ``state_estimator`` params, or None if it is off."""
    if not p['bias.reset.enabled']:
        return None
    return BiasReset(p['bias.reset.window'], p['bias.reset.threshold'], p['bias.reset.sigma'],
                     p['bias.reset.position_sigma'], p['bias.reset.velocity_sigma'],
                     p['bias.reset.spread_window'], p['bias.reset.spread_gate'])


def wave_drift_from_params(p):
    """Build the WaveDrift of validated ``state_estimator`` params, or None if it is off."""
    if not p['wave_drift.enabled']:
        return None
    return WaveDrift(p['wave_drift.coefficients'], p['wave_drift.direction'],
                     p['waves.length'], int(round(p['wave_drift.timeout'] * 1e9)))


def wind_model_from_params(p):
    """Build the WindModel of validated ``state_estimator`` params, or None if it is off."""
    if not p['wind_model.enabled']:
        return None
    return WindModel(p['wind_model.coefficients'], p['wind_model.frontal_area'],
                     p['wind_model.lateral_area'], p['waves.length'],
                     int(round(p['wind_model.timeout'] * 1e9)))


def feedforward_terms(p):
    """
    Return the terms of ``estimate/feedforward`` the validated params select, in order.

    Raises
    ------
    ConfigError
        ``feedforward.wind`` without ``wind_model.enabled``, ``feedforward.wave_drift``
        without ``wave_drift.enabled``.

    """
    for term, model in (('wind', 'wind_model'), ('wave_drift', 'wave_drift')):
        if p[f'feedforward.{term}'] and not p[f'{model}.enabled']:
            raise ConfigError(f'feedforward.{term}', f'needs {model}.enabled: true (the '
                                                     'force it feeds forward is its model\'s)')
    return tuple(t for t in ('bias', 'wind', 'wave_drift') if p[f'feedforward.{t}'])


def estimator_from_params(p):
    """Build the Estimator (filter, measured loads, feedforward) of ``state_estimator`` params."""
    return Estimator(observer_from_params(p), p['control_period'],
                     (p['dead_reckoning.warn_after'], p['dead_reckoning.error_after']),
                     wave_drift_from_params(p), wind_model_from_params(p),
                     feedforward_terms(p), p['feedforward.time_constant'])


# The reference (trajectory).


def make_reference(params):
    """Build the reference described by validated ``trajectory`` parameters."""
    kind = params['reference.type']
    if kind == 'setpoint':
        return Setpoint(params['reference.setpoint'])
    if kind == 'waypoints':
        flat = list(params['reference.waypoints'])
        if len(flat) % 4 or not flat:
            raise ConfigError('reference.waypoints', 'must be groups of 4 (t s, north m, east m, '
                                                     f'yaw rad), got {len(flat)} numbers')
        return Waypoints(params['reference.setpoint'],
                         [flat[i:i + 4] for i in range(0, len(flat), 4)],
                         params['reference.move_time'])
    amplitude = list(params['reference.amplitude'])
    if params['reference.yaw_unit'] == 'deg':
        amplitude[2] = math.radians(amplitude[2])
    return RampedSinusoid(amplitude, params['reference.frequency'],
                          params['reference.phase'], params['reference.ramp_rate'])


# The safety supervisor (dp_controller).

def safety_limits_from_params(p):
    """Build the SafetyLimits of validated ``dp_controller`` parameters (``safety.*``)."""
    return SafetyLimits(p['safety.max_wrench'], p['safety.max_tracking_error'],
                        p['safety.max_parameter_estimate'], p['safety.max_fourier_weight'],
                        p['safety.health_window'], p['safety.anti_windup_threshold'])


def make_supervisor(params):
    """Build the Supervisor and its controller from validated ``dp_controller`` params."""
    return Supervisor(make_controller(params), safety_limits_from_params(params))
