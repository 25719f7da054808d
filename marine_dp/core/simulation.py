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
Closed-loop runs (plant + controller + reference + disturbance) and their metrics.

Two forms of the same loop:

* :func:`run_continuous`: the paper's continuous-time law; the plant state and the
  adaptive estimates form one ODE, integrated by fixed-step RK4 or by
  ``scipy.integrate.solve_ivp``.
* :class:`SampledLoop`: the controller at a fixed control period with zero-order
  hold, the plant integrated by :class:`~marine_dp.core.model.VesselSimulator` in
  between.  The ROS nodes reproduce this loop message for message in lockstep.
"""

import numpy as np

from marine_dp.config.files import load_scenario, section
from marine_dp.config.schema import validate
from marine_dp.core.assembly import (actuators_from_params, allocator_from_params,
                                     estimator_from_params, make_reference, make_sea,
                                     make_sensors, make_supervisor, vessel_from_params)
from marine_dp.core.controller import control_from, evaluate_law, P
from marine_dp.core.errors import ConfigError
from marine_dp.core.kinematics import wrap_angle
from marine_dp.core.model import _plant_rhs, rk4_step, VesselSimulator
from marine_dp.core.observer import pending_of
from marine_dp.core.reference import extrapolate
from marine_dp.core.registry import make_controller

DOF = ('x', 'y', 'psi')


class Scenario:
    """
    Everything a run needs, built from validated params-file sections.

    Attributes
    ----------
    params : VesselParameters
    eta0, nu0 : numpy.ndarray, shape (3,)
    disturbance : Disturbance
    reference : callable
    controller_params : dict
        Validated ``dp_controller`` parameters.
    sim_params, offline : dict
        Validated ``vessel_sim`` and ``offline_run`` parameters.

    """

    def __init__(self, sections):
        why = 'a run needs the plant, the controller and the reference'
        sim = section(sections, 'vessel_sim', why)
        self.sections = sections
        self.sim_params = sim
        self.controller_params = section(sections, 'dp_controller', why)
        self.trajectory_params = sections['trajectory']
        self.offline = sections['offline_run']
        self.params, self.eta0, self.nu0, self.disturbance = vessel_from_params(sim)
        self.reference = make_reference(self.trajectory_params)
        make_sea(sim, self.params)  # refuses a bad environment now, not in the first step
        make_sensors(sim)

    def sea(self):
        """Return a fresh Sea of this scenario (None: the paper's plant)."""
        return make_sea(self.sim_params, self.params)

    @classmethod
    def from_file(cls, path, overrides=None):
        """Load a params file; ``overrides`` is ``{section: {name: value}}``."""
        sections = load_scenario(path)
        for node, values in (overrides or {}).items():
            sections[node] = {**sections.get(node, {}), **values}
        return cls({node: validate(node, values) for node, values in sections.items()})

    def controller(self):
        """Return a fresh controller of this scenario (the one controller.type names)."""
        return make_controller(self.controller_params)

    def supervisor(self):
        """Return a fresh safety Supervisor (with its AdaptiveController) of this scenario."""
        return make_supervisor(self.controller_params)


class Trace:
    """
    Sampled signals of a run, each an array with one row per sample.

    Attributes: ``t`` (n,), ``eta``, ``nu``, ``eta_d``, ``z1``, ``z2``, ``tau``,
    ``d``, ``d_hat`` (n, 3) and ``theta_hat`` (n, the controller's entries: 9, 18 for
    the reconstruction of Du et al.); a run on thrusters also ``thrust``
    (n, thrusters; the commanded thrusts, N) and ``limited`` (n,; the command clipped by
    the supervisor or beyond the thrusters), else those are None; a run in a sea with waves
    ``wave`` (n, 3): the first-order wave motion (m, m, rad; NED) on top of ``eta``, the
    low-frequency pose (what a DP system must not fight, and what a GNSS antenna sees
    beside it).
    """

    FIELDS = ('t', 'eta', 'nu', 'eta_d', 'z1', 'z2', 'tau', 'd', 'd_hat', 'theta_hat')
    OPTIONAL = ('thrust', 'limited', 'wave')

    def __init__(self, **arrays):
        for name in self.FIELDS:
            setattr(self, name, np.asarray(arrays[name]))
        for name in self.OPTIONAL:
            value = arrays.get(name)
            setattr(self, name, None if value is None else np.asarray(value))


def continuous_rhs(t, x, scenario_params, disturbance, reference, gains, h_rows):
    """
    Right side of the continuous-time closed loop, ``x_dot = f(t, x)``.

    Parameters
    ----------
    t : float
        Time (s).
    x : numpy.ndarray, shape (6 + 9 + 9 (2h+1),)
        ``[eta, nu, theta_hat, W.ravel()]``.  Not modified.
    scenario_params : VesselParameters
        M and D of the plant.
    disturbance : callable
        ``disturbance(t, eta, nu) -> d`` (body frame).
    reference : callable
        ``reference(t) -> (eta_d, eta_d_dot, eta_d_ddot)``.
    gains : Gains
        Controller gains and harmonic limit.
    h_rows : int
        ``3 (2h + 1)``, the rows of W.

    """
    return _continuous_rates(t, x, scenario_params, disturbance, reference, gains, h_rows)[0]


def _continuous_rates(t, x, scenario_params, disturbance, reference, gains, h_rows):
    """Return ``(x_dot, reference, law, tau, d)`` of :func:`continuous_rhs` at (t, x)."""
    eta, nu = x[0:3], x[3:6]
    theta_hat = x[6:6 + P]
    W = x[6 + P:].reshape(h_rows, 3)
    ref = reference(t)
    law = evaluate_law(eta, nu, *ref, theta_hat, W, gains)
    tau = control_from(law, theta_hat, W)
    d = disturbance(t, eta, nu)
    p = scenario_params
    out = np.empty_like(x)
    # The plant's one formula (model._plant_rhs), as the sampled loop integrates it.
    out[0:6] = _plant_rhs(x[0:6].tolist(), tau.tolist(), [float(v) for v in d],
                          p.M_inv_rows, p.M_inv_D_rows)
    out[6:6 + P] = law.theta_rate
    out[6 + P:] = law.W_rate.ravel()
    return out, ref, law, tau, d


def _time_disturbance(disturbance):
    return lambda t, eta, nu: disturbance(t)


def _continuous_horizon(scenario, duration, dt):
    """Return the horizon and step of a continuous-time run; refuse a plant with a sea."""
    if scenario.sea() is not None:
        raise ConfigError('offline_run.control', "'continuous' integrates the paper's plant "
                                                 "only; a vessel with a sea needs 'sampled'")
    return (scenario.offline['duration'] if duration is None else duration,
            scenario.offline['integration_step'] if dt is None else dt)


def run_continuous(scenario, duration=None, dt=None, method='rk4', rtol=1e-8, atol=1e-10,
                   disturbance=None, theta0=None):
    """
    Integrate the continuous-time closed loop; return a :class:`Trace`.

    Parameters
    ----------
    scenario : Scenario
        Plant, reference, disturbance and controller settings.
    duration : float, optional
        Horizon (s); default ``offline_run.duration``.
    dt : float, optional
        Output (and, for 'rk4', integration) step (s); default
        ``offline_run.integration_step``.
    method : {'rk4', 'RK45', 'DOP853', ...}
        Fixed-step RK4, or a ``solve_ivp`` method (its output sampled every ``dt``).
    rtol, atol : float
        Tolerances of ``solve_ivp``.
    disturbance : callable, optional
        ``d(t, eta, nu)``; default the scenario's ``d(t)``.
    theta0 : array_like, optional
        Initial estimate; default the scenario's ``theta0``.

    """
    duration, dt = _continuous_horizon(scenario, duration, dt)
    controller = scenario.controller()
    gains = controller.gains
    rows = controller.W.shape[0]
    dist = disturbance or _time_disturbance(scenario.disturbance)
    theta_init = controller.theta0 if theta0 is None else np.asarray(theta0, float)
    x0 = np.concatenate([scenario.eta0, scenario.nu0, theta_init, np.zeros(rows * 3)])
    n = int(round(duration / dt))
    t_grid = np.arange(n + 1) * dt
    args = (scenario.params, dist, scenario.reference, gains, rows)
    rec = {k: [] for k in Trace.FIELDS if k not in ('t', 'eta', 'nu', 'theta_hat')}
    if method == 'rk4':
        xs = np.empty((n + 1, x0.size))
        x = x0
        for k in range(n + 1):
            # The rates at the sample: recorded, and the first of the RK4 step from it.
            xs[k] = x
            x_dot = _record_sample(rec, t_grid[k], x, args)
            if k < n:
                x = rk4_step(continuous_rhs, t_grid[k], x, dt, *args, k1=x_dot)
    else:
        from scipy.integrate import solve_ivp
        sol = solve_ivp(continuous_rhs, (0.0, t_grid[-1]), x0, method=method, t_eval=t_grid,
                        args=args, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f'solve_ivp failed: {sol.message}')
        xs = sol.y.T
        for t, x in zip(t_grid, xs):
            _record_sample(rec, t, x, args)
    return Trace(t=t_grid, eta=xs[:, 0:3], nu=xs[:, 3:6], theta_hat=xs[:, 6:6 + P], **rec)


def _record_sample(rec, t, x, args):
    """Append the signals of state ``x`` at ``t`` to ``rec``; return its ``x_dot``."""
    x_dot, ref, law, tau, d = _continuous_rates(t, x, *args)
    rec['eta_d'].append(ref[0])
    rec['z1'].append(law.z1)
    rec['z2'].append(law.z2)
    rec['tau'].append(tau)
    rec['d'].append(d)
    rec['d_hat'].append(x[6 + P:].reshape(args[-1], 3).T @ law.phi)
    return x_dot


def _controller_rhs(t, x, plant, dist, reference, controller):
    """``x_dot`` of ``[eta, nu, controller state]`` for a controller with ``derivative``."""
    return _controller_rates(t, x, plant, dist, reference, controller)[0]


def _controller_rates(t, x, plant, dist, reference, controller):
    """Return ``(x_dot, tau, sample, reference, d)`` of :func:`_controller_rhs` at (t, x)."""
    eta, nu = x[0:3], x[3:6]
    out = np.empty_like(x)
    ref = reference(t)
    tau, sample = controller.derivative(eta, nu, ref, x[6:], out[6:])
    d = dist(t, eta, nu)
    out[0:6] = _plant_rhs(x[0:6].tolist(), tau.tolist(), [float(v) for v in d],
                          plant.M_inv_rows, plant.M_inv_D_rows)
    return out, tau, sample, ref, d


def run_continuous_controller(scenario, duration=None, dt=None):
    """
    Integrate the plant with a continuous-time controller other than the paper's law.

    The controller (``scenario.controller()``) gives ``state()`` and
    ``derivative(eta, nu, reference, x) -> (tau, x_dot, sample)`` (the reconstruction of
    Du et al. 2018 does); fixed-step RK4 as :func:`run_continuous`.  Returns a :class:`Trace`
    (``theta_hat`` with the controller's entries).
    """
    duration, dt = _continuous_horizon(scenario, duration, dt)
    controller = scenario.controller()
    if not hasattr(controller, 'derivative'):
        raise ConfigError('controller.type', f'{scenario.controller_params["controller.type"]!r}'
                                             ' has no continuous-time form here')
    dist = _time_disturbance(scenario.disturbance)
    x = np.concatenate([scenario.eta0, scenario.nu0, controller.state()])
    n = int(round(duration / dt))
    t_grid = np.arange(n + 1) * dt
    args = (scenario.params, dist, scenario.reference, controller)
    rec = {k: np.empty((n + 1, 3)) for k in Trace.FIELDS if k != 't'}
    rec['theta_hat'] = np.empty((n + 1, controller.theta_hat.size))
    for k in range(n + 1):
        t = t_grid[k]
        # The rates at the sample: recorded, and the first of the RK4 step from it.
        x_dot, tau, s, ref, d = _controller_rates(t, x, *args)
        theta_hat, W, _ = controller.split(x[6:])
        rec['eta'][k], rec['nu'][k], rec['eta_d'][k] = x[0:3], x[3:6], ref[0]
        rec['z1'][k], rec['z2'][k], rec['tau'][k] = s.z1, s.z2, tau
        rec['d'][k], rec['d_hat'][k] = d, W.T @ s.phi
        rec['theta_hat'][k] = theta_hat
        if k < n:
            x = rk4_step(_controller_rhs, t, x, dt, *args, k1=x_dot)
    return Trace(t=t_grid, **rec)


class SampledLoop:
    """
    The sampled closed loop: one supervised controller step, then the plant over one period.

    Parameters
    ----------
    scenario : Scenario
    control_period : float, optional
        Controller period (s); default ``dp_controller.control_period``.
    integration_step : float, optional
        Plant RK4 step (s); default ``vessel_sim.integration_step``.
    supervised : bool
        Step the controller through the safety Supervisor (as ``dp_controller`` does);
        False runs the law alone (the robustness study).
    held : dict, optional
        ``{k: j}``: at step k the plant applies the command of step j (None: zero), not its
        own: the late wrenches of a realtime run, as vessel_sim reports them, replayed.
    reference_from : dict, optional
        ``{k: j}``: step k's reference is step j's extrapolated to it
        (:func:`~marine_dp.core.reference.extrapolate`), as ``dp_controller`` does in
        realtime when a reference is late.
    restart : ControllerRestart, optional
        The controller dies and is started again
        (:class:`~marine_dp.core.restart.ControllerRestart`): from its kill time the
        plant gets the last wrench, then zero; from its restart time a fresh controller,
        from theta0 or from its last snapshot, answers.

    """

    def __init__(self, scenario, control_period=None, integration_step=None, supervised=True,
                 held=None, reference_from=None, restart=None):
        self.scenario = scenario
        self.period = (scenario.controller_params['control_period']
                       if control_period is None else float(control_period))
        step = (scenario.sim_params['integration_step']
                if integration_step is None else integration_step)
        self.plant = VesselSimulator(scenario.params, scenario.eta0, scenario.nu0,
                                     scenario.disturbance, step, sea=scenario.sea())
        self.supervised = supervised
        self._use(scenario.supervisor())
        self.restart = restart
        self._sent = np.zeros(3)  # with restart: the last wrench the controller sent
        self.k = 0
        self.held = dict(held or {})
        self.reference_from = dict(reference_from or {})
        self._commands = {}  # with held: step -> its command, for a later step to apply
        # On thrusters (vessel_sim input 'thrusters'): the allocator between the law and
        # the thrusters' dynamics, as thrust_allocator and vessel_sim run it.
        self.actuators = actuators_from_params(scenario.sim_params)
        self.achieved = np.zeros(3)
        self.feedback = scenario.controller_params['actuation_feedback']
        self.allocator = None if self.actuators is None else allocator_from_params(
            self.actuators.thrusters, scenario.sections['thrust_allocator'], self.period)
        # With sensors on and publish_odom off, the controller sees the state estimator's
        # estimate (core.observer.Estimator, as state_estimator runs it), not the truth.
        sp = scenario.sim_params
        self.sensors = self.estimator = None
        self.estimate = None  # the last (eta, nu, pose covariance, velocity covariance)
        if sp['sensors.enabled'] and not sp['publish_odom']:
            self.sensors = make_sensors(sp)
            self.estimator = estimator_from_params(section(
                scenario.sections, 'state_estimator',
                'vessel_sim runs on its sensors without odometry (sensors.enabled true, '
                'publish_odom false): the state estimator closes the loop'))
            self._period_ns = int(round(self.period * 1e9))
            self._tau = np.zeros(3)
        # dp_controller feedforward.enabled: the estimator's estimate/feedforward of the
        # step's stamp is taken off the command (Supervisor.step), as the nodes do.
        self.feedforward = scenario.controller_params['feedforward.enabled']
        self._feedforward = None
        if self.feedforward and not supervised:
            raise ConfigError('feedforward.enabled', 'is applied by the safety supervisor: '
                                                     'the unsupervised law takes none')
        if self.feedforward and (self.estimator is None
                                 or not self.estimator.feedforward_terms):
            raise ConfigError('feedforward.enabled', 'needs the state estimator with a '
                                                     'feedforward.* term on (and vessel_sim '
                                                     'sensors.enabled, publish_odom false)')

    @property
    def t(self):
        """Time of the current sample (s): ``k * period``, free of accumulated rounding."""
        return self.k * self.period

    def _use(self, supervisor):
        """Step ``supervisor`` (and its controller) from now on."""
        self.supervisor = supervisor
        self.controller = supervisor.controller
        self._step = supervisor.step if self.supervised else self.controller.step

    def _dead(self, k):
        """With a restart: return the wrench the plant gets while the controller is down."""
        kill, back, zero_from, _ = self.restart.steps(self.period)
        if k == back:
            self._use(self.restart.restarted(self.scenario.supervisor()))
        if not kill <= k < back:
            return None
        return self._sent if k < zero_from else np.zeros(3)

    def _estimate(self, eta, nu):
        """Sample the sensors, step the estimator; return its (eta, nu), or None."""
        plant, stamp = self.plant, self.k * self._period_ns
        sea, ts = plant.sea, plant.t
        wave = (0.0, 0.0, 0.0) if sea is None else (lambda: sea.wave_motion(ts, eta[2]))
        elevation = 0.0 if sea is None else (lambda: sea.elevation(ts))
        wind = None if sea is None else (lambda: sea.apparent_wind(eta[2], nu[0], nu[1]))
        pending = pending_of(self.sensors.sample(ts, eta, nu, wave, elevation, wind), stamp, ts)
        self.estimate, _ = self.estimator.step(stamp, self._tau, pending)
        if self.estimate is None:
            raise ConfigError('state_estimator', f'no GNSS fix and heading by t = {ts} s: '
                                                 'the estimator cannot start')
        if self.feedforward:
            self._feedforward = self.estimator.feedforward(stamp)
        return self.estimate[0], self.estimate[1]

    def step(self):
        """Run one control period; return ``(t, eta, nu, reference, tau)`` of its start."""
        t, k = self.t, self.k
        eta, nu = self.plant.eta.copy(), self.plant.nu.copy()
        if k in self.reference_from:
            j = self.reference_from[k]
            ref = extrapolate(self.scenario.reference(j * self.period), (k - j) * self.period)
        else:
            ref = self.scenario.reference(t)
        down = None if self.restart is None else self._dead(k)
        if self.estimator is None:
            tau = down if down is not None else self._step(self.period, eta, nu, ref)
        else:  # the controller acts on the estimate; eta, nu stay the truth (recorded)
            est = self._estimate(eta, nu)
            if down is not None:
                tau = down  # the estimator keeps the last wrench it was sent
            elif self.feedforward:
                tau = self.supervisor.step(self.period, *est, ref,
                                           feedforward=self._feedforward)
            else:
                tau = self._step(self.period, *est, ref)
            if down is None:
                self._tau = tau
        if self.restart is not None and down is None:
            self._sent = tau
            self.restart.after_step(k, self.controller, self.period)
        self.plant.t = t
        applied = tau
        if self.held:
            self._commands[k] = tau
            if k in self.held:
                j = self.held[k]
                applied = np.zeros(3) if j is None else self._commands[j]
        if self.allocator is not None:
            a = self.allocator.allocate(applied)
            self.achieved = a.achieved
            if self.feedback:  # the anti-windup, as dp_controller reads wrench/achieved
                self.supervisor.report_actuation(tau, a.achieved)
            self.actuators.set_command(a.thrust, a.angle)
        self.plant.advance(applied, self.period, self.actuators)
        self.k += 1
        return t, eta, nu, ref, tau

    def run(self, duration, record=True):
        """Run for ``duration`` seconds; return a :class:`Trace` (or None)."""
        n = int(round(duration / self.period))
        if not record:
            for _ in range(n):
                self.step()
            return None
        rec = {k: np.empty((n, 3)) for k in Trace.FIELDS}
        rec['t'] = np.empty(n)
        rec['theta_hat'] = np.empty((n, self.controller.theta_hat.size))
        if self.actuators is not None:
            rec['thrust'] = np.empty((n, len(self.actuators.thrusters)))
            rec['limited'] = np.empty(n, bool)
        sea = self.plant.sea
        waves = sea is not None and sea.waves is not None
        if waves:
            rec['wave'] = np.empty((n, 3))
        c, dist = self.controller, self.scenario.disturbance
        true_error = self.estimator is not None or self.restart is not None
        for k in range(n):
            t, eta, nu, ref, tau = self.step()
            if self.restart is not None:
                c = self.controller  # the new one after the restart
            law = c.last
            rec['t'][k] = t
            rec['eta'][k], rec['nu'][k], rec['eta_d'][k] = eta, nu, ref[0]
            rec['z1'][k], rec['z2'][k], rec['tau'][k] = law.z1, law.z2, tau
            if true_error:  # the true error, not the law's (on the estimate; or stale)
                rec['z1'][k] = eta - ref[0]
                rec['z1'][k, 2] = wrap_angle(rec['z1'][k, 2])
            rec['d'][k] = self.plant.lumped_disturbance(t) if self.plant.sea else dist.values(t)
            rec['d_hat'][k] = c.disturbance_estimate()
            rec['theta_hat'][k] = c.theta_hat
            if waves:
                rec['wave'][k] = sea.wave_motion(t, eta[2])
            if self.actuators is not None:
                rec['thrust'][k] = [f for f, _ in self.actuators.command]
                sup = self.supervisor
                rec['limited'][k] = sup.saturated or (
                    np.linalg.norm(tau - self.achieved) > 1e-6 * max(np.linalg.norm(tau), 1e-9))
        return Trace(**rec)


def l2_norm(t, y, kind='integral'):
    """
    Per-column L2 norm of samples ``y`` (n, k) over times ``t`` (n,).

    ``'integral'``: ``sqrt(int y^2 dt)`` by the trapezoidal rule; ``'rms'``:
    ``sqrt(mean y^2)`` over the samples.
    """
    y = np.asarray(y, dtype=float)
    if kind == 'rms':
        return np.sqrt(np.mean(y * y, axis=0))
    sq = y * y
    dt = np.diff(t)[:, None]
    return np.sqrt(np.sum(0.5 * (sq[1:] + sq[:-1]) * dt, axis=0))


def metrics(trace, l2='integral'):
    """
    Per-DOF metrics of a run.

    Returns
    -------
    dict
        ``{dof: {'max_z1', 'l2_z1', 'l2_tau', 'rms_z1', 'final_z1'}}`` for dof in
        ('x', 'y', 'psi').  ``max_z1`` is the largest signed value, as Table 1
        reports it (z1_y starts at -1 and its maximum is its overshoot);
        ``final_z1`` is the error at the last sample.  Units: m for x and y, rad for psi;
        tau in N or N m.

    """
    l2_z1 = l2_norm(trace.t, trace.z1, l2)
    l2_tau = l2_norm(trace.t, trace.tau, l2)
    rms = l2_norm(trace.t, trace.z1, 'rms')
    out = {}
    for i, dof in enumerate(DOF):
        out[dof] = {'max_z1': float(trace.z1[:, i].max()),
                    'l2_z1': float(l2_z1[i]),
                    'l2_tau': float(l2_tau[i]),
                    'rms_z1': float(rms[i]),
                    'final_z1': float(trace.z1[-1, i])}
    return out
