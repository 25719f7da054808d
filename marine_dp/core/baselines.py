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
Baseline controllers beside the paper's law, behind its interface.

Each has the :class:`~marine_dp.core.controller.AdaptiveController` interface the safety
Supervisor, the node and the offline loop use: ``step(dt, eta, nu, reference, adapt)``
returns tau (body FRD), ``last`` holds the sample's ``z1``, ``z2``, ``tau_feedback``,
``Yd`` and ``phi`` (so that ``control_from(last, theta_hat, W)`` is the command),
``theta_hat`` and ``W`` the estimates (fixed here), ``reset()``, ``retune(other)``,
``disturbance_estimate()`` and ``gains.h``.

* :class:`FixedBackstepping`: the paper's backstepping law with theta_hat held at its
  nominal ``theta0`` and no Fourier terms (h = 0, no adaptation): what the adaptation buys.
* :class:`NonlinearPID`: the industry baseline, a nonlinear PID with reference
  feedforward and integral anti-windup (Fossen 2021, Sec. 12.3)::

      e = eta - eta_d (yaw wrapped),  nu_d = R(psi)^T eta_d_dot,
      nu_d_dot = R^T eta_d_ddot - S(r) R^T eta_d_dot,
      tau = M_n nu_d_dot + D_n nu_d - R^T (K_p e + K_i xi) - K_d (nu - nu_d),
      xi_dot = e, each |xi_i| <= integral_limit_i,

  with the nominal ``M_n``, ``D_n`` of ``theta0`` (m11, m22, m23, m33, d11, d22, d23,
  d32, d33).  The integral stops (conditional integration) whenever the supervisor holds
  adaptation: a clipped or short-fallen command, a tracking error beyond its limit.
"""

import numpy as np

from marine_dp.core.controller import (_reference_columns, AdaptiveController, LawSample, P,
                                       THETA_NAMES)
from marine_dp.core.errors import (ConfigError, NonFiniteInput, require_finite,
                                   require_vector)
from marine_dp.core.kinematics import wrap_angle


class FixedBackstepping(AdaptiveController):
    """The paper's law without adaptation: theta_hat = theta0 always, no Fourier terms."""

    state_names = ()  # it learns nothing

    def __init__(self, gains, theta0, **kwargs):
        if gains.h != 0:
            raise ConfigError('harmonics', 'must be 0 for controller.type backstepping (it '
                                           f'has no Fourier terms), got {gains.h}')
        super().__init__(gains, theta0, **kwargs)

    def step(self, dt, eta, nu, reference, adapt=True):
        """Return tau of the law with the estimates held (see AdaptiveController.step)."""
        return super().step(dt, eta, nu, reference, adapt=False)


class PIDGains:
    """The PID's gains, validated: ``kp``, ``kd`` > 0, ``ki`` >= 0, ``integral_limit`` > 0."""

    h = 0  # no Fourier terms (for the interface)

    def __init__(self, kp, ki, kd, integral_limit):
        self.kp = _vector('pid.kp', kp, positive=True)
        self.ki = _vector('pid.ki', ki, positive=False)
        self.kd = _vector('pid.kd', kd, positive=True)
        self.integral_limit = _vector('pid.integral_limit', integral_limit, positive=True)


def _vector(name, value, positive):
    return require_vector(name, value, 3, positive=positive, nonnegative=True,
                          when=' for controller.type pid')


def nominal_model(theta):
    """Return ``(M, D)`` (3x3) of theta = (m11, m22, m23, m33, d11, d22, d23, d32, d33)."""
    m11, m22, m23, m33, d11, d22, d23, d32, d33 = (float(v) for v in theta)
    M = np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])
    D = np.array([[d11, 0.0, 0.0], [0.0, d22, d23], [0.0, d32, d33]])
    return M, D


def theta_of_model(M, D):
    """Return theta (9,) of ``M``, ``D`` (3x3 or 9 row-major): nominal_model's inverse."""
    M, D = np.asarray(M, float).reshape(3, 3), np.asarray(D, float).reshape(3, 3)
    return [M[0, 0], M[1, 1], M[1, 2], M[2, 2], D[0, 0], D[1, 1], D[1, 2], D[2, 1], D[2, 2]]


def pid_law(gains, M, D, eta, nu, reference, xi, dt, adapt):
    """
    Return ``(e, z2, xi, tau)`` of the nonlinear PID for N runs (see the module docstring).

    Parameters
    ----------
    gains : PIDGains
        ``kp``, ``ki``, ``kd`` and ``integral_limit``.
    M, D : numpy.ndarray, shape (3, 3)
        The feedforward's nominal model.
    eta, nu : numpy.ndarray, shape (N, 3)
        Pose (NED) and velocity (FRD) of each run.
    reference : tuple of 3 array_like, shape (3,) or (N, 3)
        ``(eta_d, eta_d_dot, eta_d_ddot)``, shared by the runs, or each run's own.
    xi : numpy.ndarray, shape (N, 3)
        The integrals (m s, m s, rad s); not changed.
    dt : float
        s.
    adapt : numpy.ndarray of bool, shape (N,)
        Where False, the run's integral is held.

    Returns
    -------
    e, z2 : numpy.ndarray, shape (N, 3)
        The pose error (NED, yaw wrapped) and the velocity error (FRD).
    xi : numpy.ndarray, shape (N, 3)
        The new integrals, within ``gains.integral_limit``.
    tau : numpy.ndarray, shape (N, 3)
        N, N, N m; body FRD.

    """
    eta_d, eta_d_dot, eta_d_ddot = (np.asarray(v, float) for v in reference)
    psi, r = eta[:, 2], nu[:, 2]
    c, s = np.cos(psi), np.sin(psi)
    e = eta - eta_d
    e[:, 2] = wrap_angle(e[:, 2])
    # nu_d = R(psi)^T eta_d_dot and nu_d_dot = R(psi)^T eta_d_ddot - S(r) nu_d, a column
    # (N,) each (the reference's columns floats where the runs share it).
    xd, yd, rd = _reference_columns(eta_d_dot)
    xdd, ydd, rdd = _reference_columns(eta_d_ddot)
    ud, vd = c * xd + s * yd, c * yd - s * xd
    zero = 0.0 * c
    nu_d = np.array([ud, vd, rd + zero]).T
    nu_d_dot = np.array([c * xdd + s * ydd + r * vd, c * ydd - s * xdd - r * ud, rdd + zero]).T
    lim = gains.integral_limit
    integrated = np.minimum(np.maximum(xi + dt * e, -lim), lim)  # np.clip's values
    xi = np.where(adapt[:, None], integrated, xi)
    z2 = nu - nu_d
    w = gains.kp * e + gains.ki * xi  # R(psi)^T of it is the feedback's
    w0, w1 = w[:, 0], w[:, 1]
    feedback = np.array([c * w0 + s * w1, c * w1 - s * w0, w[:, 2]]).T
    tau = nu_d_dot @ M.T + nu_d @ D.T - feedback - gains.kd * z2
    return e, z2, xi, tau


class NonlinearPID:
    """
    The nonlinear PID with feedforward; see the module docstring.

    Parameters
    ----------
    gains : PIDGains
    theta0 : array_like, shape (9,)
        The nominal model of the feedforward (zeros: no feedforward).

    """

    theta_names = THETA_NAMES
    state_names = ('xi',)  # its integral (m s, m s, rad s)

    def __init__(self, gains, theta0):
        self.gains = gains
        self.theta0 = np.array(theta0, dtype=float)
        if self.theta0.shape != (P,):
            raise ConfigError('theta0', f'must have {P} entries, got {self.theta0.size}')
        require_finite('theta0', self.theta0)
        self.M, self.D = nominal_model(self.theta0)
        self.reset()

    def reset(self):
        """Zero the integral (and forget the last sample)."""
        self.xi = np.zeros(3)
        self.theta_hat = self.theta0.copy()  # fixed: the nominal model
        self.W = np.zeros((3, 3))            # no disturbance estimate
        self.last = None

    def retune(self, other):
        """Take the gains of ``other`` (a PID built from new parameters)."""
        self.gains = other.gains

    def disturbance_estimate(self, phi=None):
        """Return zeros: the PID has no disturbance estimate (its integral acts instead)."""
        return np.zeros(3)

    def step(self, dt, eta, nu, reference, adapt=True):
        """
        Return tau (body FRD; N, N, N m) for this sample; ``adapt`` False holds the integral.

        Raises
        ------
        NonFiniteInput
            If an input holds NaN or Inf; the integral is untouched then.

        Notes
        -----
        In a batch ``eta``, ``nu`` are (N, 3), ``xi`` is (N, 3) and ``adapt`` may be one
        bool per run (N,): :func:`pid_law`, of which the single run is a batch of one.

        """
        eta_d, eta_d_dot, eta_d_ddot = reference
        inputs = (('eta', eta), ('nu', nu), ('eta_d', eta_d), ('eta_d_dot', eta_d_dot),
                  ('eta_d_ddot', eta_d_ddot))
        # One array says whether all are finite; then each is looked at, to name it.
        if not np.isfinite(np.concatenate([np.ravel(v) for _, v in inputs])).all():
            for name, v in inputs:
                if not np.all(np.isfinite(v)):
                    raise NonFiniteInput(f'{name} holds a non-finite value: {np.asarray(v)}')
        batch = np.ndim(eta) == 2
        if not batch:  # a batch of one
            eta, nu = np.asarray(eta, float)[None], np.asarray(nu, float)[None]
            self.xi = self.xi[None]
        if not isinstance(adapt, np.ndarray):
            adapt = np.full(len(eta), bool(adapt))
        e, z2, self.xi, tau = pid_law(self.gains, self.M, self.D, eta, nu, reference, self.xi,
                                      dt, adapt)
        if not batch:
            e, z2, self.xi, tau = e[0], z2[0], self.xi[0], tau[0]
        self.last = LawSample(e, z2, tau, np.zeros((3, P)), np.zeros(3))
        return tau
