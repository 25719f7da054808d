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
State estimation for DP: an extended Kalman filter with a wave model and a bias.

The DP observer of Fossen (2021, Sec. 13.3; Fossen and Perez 2009), ROS-free.  State
``x`` (15,) = ``[eta (3), nu (3), b (3), xi_1 (3), xi_2 (3)]``:

* ``eta = [x, y, psi]`` (m, m, rad; NED): the low-frequency (LF) pose, the one the
  controller must act on; ``nu = [u, v, r]`` (m/s, m/s, rad/s; FRD body): LF velocity;
* ``b`` (N, N, N m; NED world frame): a slowly varying bias force, everything the model
  lacks (current, mean wind and wave drift, unmodelled damping), ``b_dot = -b / T_b + w_b``;
* per DOF a linear second-order wave model of the first-order wave motion
  ``eta_w = xi_2``: ``xi_1_dot = xi_2``, ``xi_2_dot = -omega_0^2 xi_1 - 2 lambda omega_0
  xi_2 + K_w w`` (the transfer ``K_w s / (s^2 + 2 lambda omega_0 s + omega_0^2)``, peak
  at ``omega_0``), with ``K_w = sigma_w sqrt(4 lambda omega_0)`` so that the stationary
  standard deviation of ``xi_2`` is ``sigma_w``.

The LF model is the paper's with the vessel's quadratic damping, ``M nu_dot + D nu +
D_q |nu| nu = tau + R(psi)^T b``, ``eta_dot = R(psi) nu`` (``D_q`` diagonal; no Coriolis:
small at DP speeds, left to the bias).  The measurements see the total motion: GNSS
``[x, y] + eta_w[0:2]``, the compass ``psi + eta_w[2]``, the gyro ``r``, a velocity
sensor ``[u, v]``.  So the filter splits the measured position into the LF part and the
wave part, and ``eta`` does not follow the wave-frequency motion (wave filtering);
between GNSS fixes, and through a dropout, it predicts from the model and the commanded
tau (dead reckoning).

Discretisation at the step ``h``: the wave model exactly (its transition and noise
matrices by Van Loan's method, once), the LF part by explicit Euler with its Jacobian
(``h`` is the control period, far below the LF time constants).  Each measurement is an
update with its own variance (the covariance as ``P - K S K^T``, kept symmetric); one
whose normalised innovation squared (NIS) exceeds ``innovation_gate`` is rejected, and
``divergence_count`` rejections in a row mark the filter diverged (the caller restarts
it at the latest measurements: :class:`Estimator`).

Why an EKF and not the nonlinear passive observer of Fossen and Strand (1999): the
sensors come at their own rates (GNSS at 1 Hz, compass at 10 Hz, a control step at
10-100 Hz), and an EKF takes each when it comes, with the variance the sensor reports; it
gives the covariance nav_msgs/Odometry carries and the innovation statistics that tell a
diverging estimate from noise.  Its tuning comes from the sea state (``omega_0 = 2 pi /
T_p``; ``sigma_w`` from ``H_s``, see :func:`wave_tuning`).
"""

import math

import numpy as np
from scipy.linalg import expm

from marine_dp.core.environment import drift_from_elevation, wind_force
from marine_dp.core.errors import ConfigError
from marine_dp.core.kinematics import wrap_angle
from marine_dp.core.safety import ERROR, OK, WARN

G = 9.81
ETA, NU, BIAS = slice(0, 3), slice(3, 6), slice(6, 9)
XI1, XI2 = slice(9, 12), slice(12, 15)  # the wave model: xi_1, xi_2 = eta_w
N_STATE = 15

#: NIS bound of one measurement: above it the measurement is rejected.  25 is beyond the
#: 99.999 % point of chi-square with 1 dof (19.5) and with 2 dof (23.0).
DEFAULT_GATE = 25.0


def wave_tuning(hs, tp, length):
    """
    Return ``(omega_0, sigma_w)`` of the wave model for a sea of ``hs`` (m), ``tp`` (s).

    ``omega_0 = 2 pi / T_p`` (rad/s); ``sigma_w = [s, s, s k_p / 2]`` with ``s = H_s / 4
    exp(-k_p L / 4)`` (m, m, rad), ``k_p = omega_0^2 / g``: the elevation's standard
    deviation, attenuated as a hull of length ``length`` (m) averages waves shorter than
    itself, and the yaw a wave slope gives.  An estimate for tuning (the filter needs the
    order of magnitude), not a hydrodynamic response.
    """
    if not (tp > 0.0 and hs >= 0.0 and length > 0.0):
        raise ConfigError('waves', f'needs tp > 0, hs >= 0 and a length > 0; got tp {tp}, '
                                   f'hs {hs}, length {length}')
    omega = 2.0 * math.pi / tp
    k = omega * omega / G
    s = 0.25 * hs * math.exp(-k * length / 4.0)
    return omega, (s, s, 0.5 * k * s)


def _body_bias(c, s, bx, by, bn):
    """
    Return ``R(psi)^T b`` of a world-frame bias ``(bx, by, bn)``, ``c, s = cos, sin psi``.

    Floats give shape (3,); arrays of shape (N,) give (N, 3), one row per run.
    """
    if np.ndim(c) == 0:  # the single filter's predict: np.array is the cheaper there
        return np.array([c * bx + s * by, -s * bx + c * by, bn])
    return np.stack([c * bx + s * by, -s * bx + c * by, bn], axis=-1)


def ekf_predict(obs, x, P, tau):
    """
    Return the prediction ``(x, P)`` over one step ``h`` of a batch of filters.

    :meth:`Observer.predict` is its scalar form, kept for the single filter's speed.

    Parameters
    ----------
    obs : Observer
        The filter whose model and noise the batch shares; or its copy whose ``_F``,
        ``Phi_w`` and ``Q`` are stacked per run, shapes (N, 15, 15), (N, 6, 6) and
        (N, 15, 15) (runs in different seas: ``batch_estimation.stack_observers``).
    x : numpy.ndarray, shape (N, 15)
        The states (see the module docstring), one row per run.
    P : numpy.ndarray, shape (N, 15, 15)
        Their covariances.
    tau : numpy.ndarray, shape (N, 3)
        The commanded wrench (N, N, N m; body FRD) of each run.

    Returns
    -------
    x, P : numpy.ndarray, shapes (N, 15) and (N, 15, 15)
        New arrays; the inputs are not changed.

    """
    h = obs.h
    psi, u, v, r = x[:, 2], x[:, 3], x[:, 4], x[:, 5]
    bx, by = x[:, 6], x[:, 7]
    c, s = np.cos(psi), np.sin(psi)
    hc, hs = h * c, h * s
    nu = x[:, NU]
    quad = obs.Dq * np.abs(nu)
    bb = _body_bias(c, s, bx, by, x[:, 8])  # R(psi)^T b, the bias force in the body frame
    Mh = obs._Mh
    F = np.empty((len(x), N_STATE, N_STATE))
    F[:] = obs._F
    F[:, 0, 2] = -hs * u - hc * v
    F[:, 1, 2] = hc * u - hs * v
    F[:, 0, 3], F[:, 0, 4], F[:, 1, 3], F[:, 1, 4] = hc, -hs, hs, hc
    # Mh times d(R^T b)/d psi = [-s b_x + c b_y, -c b_x - s b_y, 0], and times R^T's
    # columns of b_x and b_y: column by column, each an outer product over the runs.
    m0, m1 = Mh[:, 0], Mh[:, 1]
    F[:, NU, 2] = (c * by - s * bx)[:, None] * m0 - (c * bx + s * by)[:, None] * m1
    F[:, NU, 6] = c[:, None] * m0 - s[:, None] * m1
    F[:, NU, 7] = s[:, None] * m0 + c[:, None] * m1
    F[:, NU, NU] = obs._F_nunu - Mh * (2.0 * quad)[:, None, :]  # d(D_q |nu| nu)/d nu
    nu_dot = (tau + bb - quad * nu) @ obs.Minv.T - nu @ obs.MinvD.T
    new = np.empty_like(x)
    new[:, 0] = x[:, 0] + h * (c * u - s * v)
    new[:, 1] = x[:, 1] + h * (s * u + c * v)
    new[:, 2] = x[:, 2] + h * r
    new[:, NU] = nu + h * nu_dot
    new[:, BIAS] = obs.bias_decay * x[:, BIAS]
    if obs.Phi_w.ndim == 2:
        new[:, 9:] = x[:, 9:] @ obs.Phi_w.T
    else:  # per run
        new[:, 9:] = np.einsum('nij,nj->ni', obs.Phi_w, x[:, 9:])
    P = F @ P @ F.transpose(0, 2, 1)
    P += obs.Q
    return new, 0.5 * (P + P.transpose(0, 2, 1))


def ekf_update(gate, x, P, rows, z, var, angle=False):
    """
    Return one measurement update of a batch of filters.

    :meth:`Observer._update` is its scalar form, kept for the single filter's speed: the
    measurement ``z_k = sum of x[rows[k]] + noise(var[k])``, ``k < m <= 2``.

    Parameters
    ----------
    gate : float
        The NIS above which a measurement is rejected (and the run's state kept).
    x, P : numpy.ndarray, shapes (N, 15) and (N, 15, 15)
        The states and covariances.
    rows : list of lists of int
        Per measured value, the state rows whose sum it measures.
    z : numpy.ndarray, shape (N, m)
        The measurements (the rows' units).
    var : sequence of m floats or arrays of shape (N,)
        Their variances.
    angle : bool
        The innovation of the first value is an angle (wrapped to [-pi, pi)).

    Returns
    -------
    nis : numpy.ndarray, shape (N,)
        The normalised innovation squared.
    ok : numpy.ndarray of bool, shape (N,)
        Accepted: finite and within the gate.
    x, P : numpy.ndarray
        The updated states and covariances (a rejected run's unchanged).
    innovation, S : numpy.ndarray, shapes (N, m) and (N, m, m)
        The innovation and its covariance.

    """
    # P H^T, column k the sum of P's columns rows[k]; S = H P H^T + R.
    PHt = np.stack([P[:, :, idx[0]] if len(idx) == 1 else P[:, :, idx[0]] + P[:, :, idx[1]]
                    for idx in rows], axis=2)
    S = np.stack([PHt[:, idx, :].sum(axis=1) for idx in rows], axis=1)
    nu_z = np.empty(z.shape)
    for k, idx in enumerate(rows):
        S[:, k, k] += var[k]
        nu_z[:, k] = z[:, k] - sum(x[:, i] for i in idx)
    if angle:
        nu_z[:, 0] = wrap_angle(nu_z[:, 0])
    if len(rows) == 1:
        Sinv = 1.0 / S
    else:
        det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
        adjugate = np.stack([np.stack([S[:, 1, 1], -S[:, 0, 1]], axis=-1),
                             np.stack([-S[:, 1, 0], S[:, 0, 0]], axis=-1)], axis=1)
        Sinv = adjugate / det[:, None, None]
    nis = np.einsum('nk,nkl,nl->n', nu_z, Sinv, nu_z)
    ok = np.isfinite(nis) & (nis <= gate)
    K = PHt @ Sinv
    new_x = x + (K @ nu_z[:, :, None])[:, :, 0]
    new_P = P - K @ PHt.transpose(0, 2, 1)  # P - K S K^T
    new_P = 0.5 * (new_P + new_P.transpose(0, 2, 1))
    return (nis, ok, np.where(ok[:, None], new_x, x), np.where(ok[:, None, None], new_P, P),
            nu_z, S)


class Observer:
    """
    The DP extended Kalman filter; see the module docstring.

    Parameters
    ----------
    M, D : array_like, shape (3, 3)
        The model's inertia (kg, kg m, kg m^2) and linear damping.
    quadratic_damping : array_like, shape (3,)
        The diagonal of ``D_q`` (kg/m, kg/m, kg m^2); zeros for a linear model.
    period : float
        The prediction step h (s).
    omega_0, wave_damping, wave_sigma : array_like, shape (3,)
        The wave model per DOF: peak frequency (rad/s), relative damping lambda, and the
        standard deviation of the wave motion (m, m, rad); ``wave_sigma`` 0 turns the wave
        model of that DOF off.
    bias_time_constant : array_like, shape (3,)
        ``T_b`` (s).
    bias_noise : array_like, shape (3,)
        Intensity of ``w_b`` (N/sqrt(s), N/sqrt(s), N m/sqrt(s)).
    velocity_noise : array_like, shape (3,)
        Intensity of the LF model's process noise on ``nu_dot`` (m/s^2/sqrt(s), rad/s^2/
        sqrt(s)).
    innovation_gate : float
        NIS above which a measurement is rejected.
    divergence_count : int
        Rejections in a row that reset the filter.
    bias_reset : BiasReset, optional
        The detector of a load change in the GNSS innovations, whose detections widen the
        covariance of the low-frequency states (:mod:`~marine_dp.core.bias_reset`); None:
        the bias moves at ``bias_noise`` alone.

    """

    def __init__(self, M, D, quadratic_damping, period, omega_0, wave_damping, wave_sigma,
                 bias_time_constant, bias_noise, velocity_noise, innovation_gate=DEFAULT_GATE,
                 divergence_count=5, bias_reset=None):
        M, D = np.asarray(M, float).reshape(3, 3), np.asarray(D, float).reshape(3, 3)
        self.Dq = np.asarray(quadratic_damping, float)
        if self.Dq.shape != (3,) or np.any(self.Dq < 0.0):
            raise ConfigError('quadratic_damping', f'must be 3 values >= 0, got {self.Dq}')
        if not period > 0.0:
            raise ConfigError('control_period', f'must be > 0 s, got {period}')
        self.h = float(period)
        self.Minv = np.linalg.inv(M)
        self.MinvD = self.Minv @ D
        self.gate = float(innovation_gate)
        self.divergence_count = int(divergence_count)
        omega_0 = np.asarray(omega_0, float)
        lam = np.asarray(wave_damping, float)
        sigma = np.asarray(wave_sigma, float)
        t_b = np.asarray(bias_time_constant, float)
        if np.any(omega_0 <= 0.0) or np.any(lam <= 0.0) or np.any(sigma < 0.0):
            raise ConfigError('waves', 'needs omega_0 > 0, damping > 0 and sigma >= 0')
        if np.any(t_b <= 0.0):
            raise ConfigError('bias_time_constant', f'must be > 0 s, got {t_b}')
        self.wave_on = sigma > 0.0
        self.omega_0 = omega_0
        # The wave block: exact transition and noise over h (Van Loan), per DOF.
        self.Phi_w = np.zeros((6, 6))
        self.Q_w = np.zeros((6, 6))
        for i in range(3):
            w0, z = omega_0[i], lam[i]
            A = np.array([[0.0, 1.0], [-w0 * w0, -2.0 * z * w0]])
            k_w = sigma[i] * math.sqrt(4.0 * z * w0)
            Gq = np.array([[0.0, 0.0], [0.0, k_w * k_w]])
            big = expm(np.block([[-A, Gq], [np.zeros((2, 2)), A.T]]) * self.h)
            phi = big[2:, 2:].T
            q = phi @ big[:2, 2:]
            idx = [i, 3 + i]  # xi_1 of DOF i, xi_2 of DOF i (within the wave block)
            self.Phi_w[np.ix_(idx, idx)] = phi if self.wave_on[i] else np.zeros((2, 2))
            self.Q_w[np.ix_(idx, idx)] = 0.5 * (q + q.T) if self.wave_on[i] else 0.0
        self.bias_decay = 1.0 - self.h / t_b
        self.Q = np.zeros((N_STATE, N_STATE))
        self.Q[NU, NU] = np.diag(np.asarray(velocity_noise, float) ** 2) * self.h
        self.Q[BIAS, BIAS] = np.diag(np.asarray(bias_noise, float) ** 2) * self.h
        self.Q[9:, 9:] = self.Q_w
        self.wave_sigma = sigma
        self.bias_scale = np.asarray(bias_noise, float) * np.sqrt(t_b / 2.0)  # stationary
        self._F = np.eye(N_STATE)  # the Jacobian; predict() fills its state-dependent part
        self._F[9:, 9:] = self.Phi_w
        self._F[BIAS, BIAS] = np.diag(self.bias_decay)
        self._F[2, 5] = self.h
        self._F[3:6, 8] = self.h * self.Minv[:, 2]
        self._F_nunu = np.eye(3) - self.h * self.MinvD
        self._Mh = self.h * self.Minv
        self.x = np.zeros(N_STATE)
        self.P = np.eye(N_STATE)
        self.initialised = False
        self.rejected_in_a_row = {}  # per measurement kind
        self.counts = {'updates': 0, 'rejected': 0}
        self.bias_reset = bias_reset
        self._since_fix = 0.0  # s predicted since the last GNSS fix taken
        self._innovation = None  # (nu_z, S) of the last update

    # --- state ------------------------------------------------------------------------

    @property
    def eta(self):
        """Return the LF pose estimate (NED), shape (3,)."""
        return self.x[ETA].copy()

    @property
    def nu(self):
        """Return the LF body velocity estimate (FRD), shape (3,)."""
        return self.x[NU].copy()

    @property
    def bias(self):
        """Return the bias force estimate (NED world frame), shape (3,)."""
        return self.x[BIAS].copy()

    def body_bias(self):
        """Return the bias force estimate in the body frame, ``R(psi_hat)^T b_hat``, (3,)."""
        x = self.x
        return _body_bias(math.cos(x[2]), math.sin(x[2]), x[6], x[7], x[8])

    @property
    def wave_motion(self):
        """Return the wave motion estimate ``eta_w`` (NED), shape (3,)."""
        return self.x[XI2].copy()

    def start(self, eta, nu=None, eta_variance=(1.0, 1.0, 0.01)):
        """
        Start (or restart) the filter at the pose ``eta`` (NED), ``nu`` (FRD) or at rest.

        The covariance starts at ``eta_variance`` on the pose, 1 (m/s)^2 or (rad/s)^2 on
        the velocity, the stationary variances of the bias and the wave model.
        """
        self.x = np.zeros(N_STATE)
        self.x[ETA] = eta
        if nu is not None:
            self.x[NU] = nu
        self.P = np.diag(self.start_variance(eta_variance))
        self.initialised = True
        self.rejected_in_a_row = {}
        self._since_fix = 0.0
        if self.bias_reset is not None:
            self.bias_reset.restart()

    def start_variance(self, eta_variance):
        """Return the diagonal (15,) of the covariance :meth:`start` gives."""
        return np.concatenate([np.asarray(eta_variance, float), np.ones(3),
                               np.maximum(self.bias_scale, 1e-9) ** 2,
                               (np.maximum(self.wave_sigma, 1e-9) / self.omega_0) ** 2,
                               np.maximum(self.wave_sigma, 1e-9) ** 2])

    # --- the filter -------------------------------------------------------------------

    def predict(self, tau):
        """
        Advance the estimate by one step ``h`` with the commanded ``tau`` (body FRD).

        The scalar form of :func:`ekf_predict` (a batch of one through it costs about twice
        as much; test_batch holds the two equal, run by run, to 1e-9 of the wrench).
        """
        x, h = self.x, self.h
        psi = x[2]
        c, s = math.cos(psi), math.sin(psi)
        u, v, r = x[3], x[4], x[5]
        bx, by = x[6], x[7]
        quad = self.Dq * np.abs(x[NU])
        # R(psi)^T b (the bias force in the body frame) and its derivative in psi.
        bb = _body_bias(c, s, bx, by, x[8])
        dbb = np.array([-s * bx + c * by, -c * bx - s * by, 0.0])
        F, Mh = self._F, self._Mh
        F[0, 2] = h * (-s * u - c * v)
        F[1, 2] = h * (c * u - s * v)
        F[0, 3], F[0, 4], F[1, 3], F[1, 4] = h * c, -h * s, h * s, h * c
        F[NU, 2] = Mh @ dbb
        F[3:6, 6:8] = Mh[:, :2] @ np.array([[c, s], [-s, c]])
        F[NU, NU] = self._F_nunu - Mh * (2.0 * quad)  # d(D_q |nu| nu)/d nu = 2 D_q |nu|
        nu_dot = self.Minv @ (np.asarray(tau, float) + bb - quad * x[NU]) - self.MinvD @ x[NU]
        new = np.empty(N_STATE)
        new[0] = x[0] + h * (c * u - s * v)
        new[1] = x[1] + h * (s * u + c * v)
        new[2] = x[2] + h * r
        new[NU] = x[NU] + h * nu_dot
        new[BIAS] = self.bias_decay * x[BIAS]
        new[9:] = self.Phi_w @ x[9:]
        self.x = new
        P = F @ self.P @ F.T
        P += self.Q
        self.P = 0.5 * (P + P.T)
        self._since_fix += h

    def _update(self, kind, z, var, angle=False):
        """
        One measurement update: ``z_k = sum of x[rows[k]] + noise(var[k])``, k < 2.

        ``rows`` are :meth:`measured_rows` of ``kind``.  Returns the NIS and whether the
        measurement was accepted.
        """
        rows = self.measured_rows(kind)
        P, x = self.P, self.x
        m = len(rows)
        # P H^T, column k the sum of P's columns rows[k]; S = H P H^T + R.
        PHt = np.empty((N_STATE, m))
        for k, idx in enumerate(rows):
            PHt[:, k] = P[:, idx[0]] if len(idx) == 1 else P[:, idx[0]] + P[:, idx[1]]
        S = np.empty((m, m))
        nu_z = np.empty(m)
        for k, idx in enumerate(rows):
            S[k] = PHt[idx].sum(axis=0)
            S[k, k] += var[k]
            nu_z[k] = z[k] - sum(x[i] for i in idx)
        if angle:
            nu_z[0] = wrap_angle(nu_z[0])
        if m == 1:
            Sinv = np.array([[1.0 / S[0, 0]]])
        else:
            det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
            Sinv = np.array([[S[1, 1], -S[0, 1]], [-S[1, 0], S[0, 0]]]) / det
        nis = float(nu_z @ Sinv @ nu_z)
        self._innovation = (nu_z, S)
        if not math.isfinite(nis) or nis > self.gate:
            self.counts['rejected'] += 1
            self.rejected_in_a_row[kind] = self.rejected_in_a_row.get(kind, 0) + 1
            return nis, False
        self.rejected_in_a_row[kind] = 0
        K = PHt @ Sinv
        self.x = x + K @ nu_z
        P = P - K @ PHt.T  # P - K S K^T
        self.P = 0.5 * (P + P.T)
        self.counts['updates'] += 1
        return nis, True

    def _xi2(self, i):
        """Return the state rows of DOF i's measured pose: LF, plus the wave if modelled."""
        return [i, 12 + i] if self.wave_on[i] else [i]

    def measured_rows(self, kind):
        """
        Return the state rows each component of a ``kind`` measurement sums.

        ``kind``: 'position' (x, y), 'heading', 'yaw_rate' or 'velocity' (u, v).
        """
        if kind == 'position':
            return [self._xi2(0), self._xi2(1)]
        if kind == 'heading':
            return [self._xi2(2)]
        return {'yaw_rate': [[5]], 'velocity': [[3], [4]]}[kind]

    def update_position(self, xy, variance):
        """
        Take a GNSS fix ``[x, y]`` (NED, m) with its variances (m^2); return (nis, ok).

        An accepted fix's innovation goes to ``bias_reset``, if any; a detection adds its
        ``added`` to the variances of the pose, velocity and bias.
        """
        nis, ok = self._update('position', xy, variance)
        reset = self.bias_reset
        if ok and reset is not None and self._since_fix > 0.0:
            if reset.take(*self._innovation, self._since_fix):
                self.P[:9, :9] += np.diag(reset.added)
            self._since_fix = 0.0
        return nis, ok

    def update_heading(self, psi, variance):
        """Take a compass heading (rad, NED) with its variance; return (nis, ok)."""
        return self._update('heading', [psi], [variance], angle=True)

    def update_yaw_rate(self, r, variance):
        """Take a gyro yaw rate (rad/s, FRD) with its variance; return (nis, ok)."""
        return self._update('yaw_rate', [r], [variance])

    def update_velocity(self, uv, variance):
        """Take a body velocity ``[u, v]`` (m/s, FRD) with its variances; return (nis, ok)."""
        return self._update('velocity', uv, variance)

    @property
    def diverged(self):
        """Return True once ``divergence_count`` measurements of a kind in a row were rejected."""
        return max(self.rejected_in_a_row.values(), default=0) >= self.divergence_count

    def pose_covariance(self):
        """Return the covariance of ``eta`` (NED), shape (3, 3)."""
        return self.P[ETA, ETA].copy()

    def velocity_covariance(self):
        """Return the covariance of ``nu`` (FRD), shape (3, 3)."""
        return self.P[NU, NU].copy()


#: The order a step applies measurements in: GNSS, heading (and yaw rate), velocity, waves,
#: wind.
ORDER = ('gnss', 'imu', 'velocity', 'wave', 'wind')


def pending_of(measurements, stamp, t):
    """
    Return the sensors' ``measurements`` delivered at ``t`` (s) as an Estimator's ``pending``.

    ``stamp`` (ns) is the step's stamp at ``t``; each measurement is stamped with the time it
    was taken (``stamp`` less its age).  Its values are floats, or arrays of a batch.
    """
    pending = {kind: [] for kind in ORDER}
    for m in measurements:
        at = stamp - int(round((t - m.t) * 1e9))
        if m.kind == 'gnss':
            pending['gnss'].append((at, (m.value, m.variance)))
        elif m.kind == 'compass':
            pending['imu'].append((at, (m.value[0], m.variance[0], m.rate, m.rate_variance)))
        elif m.kind == 'wave':
            pending['wave'].append((at, m.value[0]))
        elif m.kind == 'wind':
            pending['wind'].append((at, m.value))
        else:
            pending['velocity'].append((at, (m.value, m.variance)))
    return pending


class _MeasuredLoad:
    """
    An environmental force of a measurement, held between samples: an input of the model.

    The latest sample is taken with :meth:`take`; :meth:`force` is zero before the first
    and once the latest is older than ``timeout_ns``.
    """

    def __init__(self, timeout_ns):
        self.timeout_ns = int(timeout_ns)
        self.value = self.stamp = None

    def take(self, stamp, value):
        """Take a sample ``value`` measured at ``stamp`` (ns)."""
        self.value, self.stamp = value, stamp

    def age_ns(self, now):
        """Return the age of the latest sample at ``now`` (ns), or None before the first."""
        return None if self.stamp is None else now - self.stamp

    def fresh(self, now):
        """Return True if the latest sample is within the timeout at ``now`` (ns)."""
        age = self.age_ns(now)
        return age is not None and age <= self.timeout_ns

    def force(self, psi, now):
        """Return the wrench (N, N, N m; body FRD) at heading ``psi`` (rad), ``now`` (ns)."""
        if not self.fresh(now):
            return np.zeros(3)
        return np.array(self._wrench(psi))


class WaveDrift(_MeasuredLoad):
    """
    The wave drift force of a measured wave elevation: an input of the filter's model.

    The slowly varying drift moves a DP vessel at periods of 30-100 s, where the bias
    model of the filter cannot follow it without letting the wave motion through; a wave
    gauge at the hull gives it directly.  Newman's approximation of a long-crested sea
    (:func:`~marine_dp.core.environment.drift_from_elevation`) from the latest elevation
    ``zeta`` (m), the waves' mean direction ``direction`` (rad, NED, where they come from)
    and the estimated heading, with the drift ``coefficients`` (c_dx, c_dy, c_dn) and the
    hull ``length`` (m).  Held between samples; zero once the latest is older than
    ``timeout_ns``.  An estimate of the hull's drift, as good as its coefficients.
    """

    name, what = 'drift', 'wave elevation'

    def __init__(self, coefficients, direction, length, timeout_ns):
        super().__init__(timeout_ns)
        self.coefficients = tuple(float(c) for c in coefficients)
        self.direction, self.length = float(direction), float(length)

    def _wrench(self, psi):
        beta_rel = self.direction + math.pi - psi
        return drift_from_elevation(self.value, beta_rel, self.coefficients, self.length)


class WindModel(_MeasuredLoad):
    """
    The wind force of a measured apparent wind: an input of the filter's model.

    Fossen's coefficient form (:func:`~marine_dp.core.environment.wind_force`) of the
    latest apparent wind ``(-u_rw, -v_rw)`` (m/s, body FRD, an anemometer's), with the
    wind ``coefficients`` (c_x, c_y, c_n), the projected areas ``frontal_area`` and
    ``lateral_area`` (m^2) and the hull ``length`` (m).  The apparent wind is in the body
    frame: the force needs no heading.  Held between samples; zero once the latest is
    older than ``timeout_ns``.  An estimate of the hull's wind load, as good as its
    coefficients; gusts faster than the anemometer's rate are missed.
    """

    name, what = 'wind', 'apparent wind'

    def __init__(self, coefficients, frontal_area, lateral_area, length, timeout_ns):
        super().__init__(timeout_ns)
        self.coefficients = tuple(float(c) for c in coefficients)
        self.areas = (float(frontal_area), float(lateral_area))
        self.length = float(length)

    def _wrench(self, psi):
        if np.ndim(self.value[0]):  # a batch's sample: a value per run, numpy's functions
            return wind_force(self.value, self.coefficients, *self.areas, self.length,
                              np.cos, np.sin, np.arctan2)
        return wind_force(self.value, self.coefficients, *self.areas, self.length)


class Estimator:
    """
    One step of state estimation, as the ``state_estimator`` node and the offline loop run it.

    ``step(stamp_ns, tau, pending)`` predicts the Observer to ``stamp_ns`` in whole
    ``control_period`` steps (one per step in lockstep) with the commanded ``tau`` (body FRD),
    plus the force of each measured load it is given (the drift of the latest wave elevation,
    :class:`WaveDrift`; the wind force of the latest apparent wind, :class:`WindModel`),
    applies ``pending`` (``{kind: [(stamp_ns, value)]}`` for the kinds of :data:`ORDER`: GNSS
    ``(xy, variances)``, IMU ``(heading, variance, rate or None, rate variance)``, velocity
    ``(uv, variances)``, wave ``zeta``, wind ``(x, y)``) in that order, and returns
    ``(estimate, logs)``: ``estimate`` is ``(eta, nu, pose_covariance, velocity_covariance)``
    or None before the filter has started (it starts at the first GNSS fix and heading),
    ``logs`` a list of ``(level, message)``.  ``status`` is the ``(level, message)`` after the
    step: dead reckoning (no fix used for ``dead_reckoning[0]`` / ``[1]`` s) is WARN / ERROR,
    and a measured load without a sample within its timeout is WARN (its input is zero then); a
    filter that rejected the Observer's ``reset_after`` measurements of a sensor in a row, or
    went non-finite, restarts at once at the latest GNSS fix and heading (the rejected ones:
    the filter, not the sensors, is taken to be wrong), with an ERROR, so an estimate is
    published at every step once the filter has started.

    Parameters
    ----------
    observer : Observer
        The filter.
    control_period : float
        The prediction step h (s), > 0.
    dead_reckoning : (float, float)
        Seconds without a fix used before the status is WARN, and ERROR.
    wave_drift : WaveDrift, optional
        The drift model (an input of the filter's model), or None.
    wind_model : WindModel, optional
        The wind model, or None.
    feedforward_terms : tuple of str
        What :meth:`feedforward` sums, of ``'bias'``, ``'wind'``, ``'wave_drift'``; each
        model term needs its model.
    feedforward_time_constant : float
        The feedforward's first-order low-pass (s), 0 for none.

    """

    def __init__(self, observer, control_period, dead_reckoning, wave_drift=None,
                 wind_model=None, feedforward_terms=(), feedforward_time_constant=0.0):
        self.observer = observer
        self.wave_drift, self.wind_model = wave_drift, wind_model
        self.loads = tuple(m for m in (self.wave_drift, self.wind_model) if m is not None)
        for term, model in (('wind', wind_model), ('wave_drift', wave_drift)):
            if term in feedforward_terms and model is None:
                raise ValueError(f'feedforward term {term!r} needs its model')
        self.feedforward_terms = tuple(feedforward_terms)
        self._ff = self._ff_stamp = None  # the low-passed feedforward and its stamp
        self._ff_time_constant = float(feedforward_time_constant)
        self.h_ns = int(round(control_period * 1e9))
        self.warn_after, self.error_after = (float(v) for v in dead_reckoning)
        self.last_ns = None         # the stamp of the last estimate
        self.predicted_ns = None    # the time the filter's prediction has reached
        self.last_fix_ns = None     # the stamp of the last GNSS fix the filter used
        self.latest_fix = self.latest_heading = None
        self.rejected = {k: 0 for k in ('gnss', 'imu', 'velocity')}  # innovation-gated
        self.resets = 0
        self.status = (WARN, 'waiting for a GNSS fix and a heading')

    def step(self, stamp, tau, pending):
        """Run one step; see the class docstring."""
        obs, logs = self.observer, []
        # Finite but extreme inputs (a wrench of 1e300 N) can overflow the filter to inf:
        # found below, and the filter restarts, so numpy's warning is not wanted (under
        # -W error it would be an exception out of the node's callback instead).
        with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
            if obs.initialised:
                # Whole steps of h up to the stamp: the filter's time keeps to the clock's
                # (realtime jitter does not accumulate); after a long gap it catches up 100.
                n = round((stamp - self.predicted_ns) / self.h_ns)
                u = tau
                if n > 0:
                    for load in self.loads:
                        u = np.asarray(u, float) + load.force(obs.x[2], self.predicted_ns)
                for _ in range(max(0, min(100, n))):
                    obs.predict(u)
                self.predicted_ns = (stamp if n > 100
                                     else self.predicted_ns + max(0, n) * self.h_ns)
            self._apply(pending)
        if obs.initialised and obs.diverged:
            kind = max(obs.rejected_in_a_row, key=obs.rejected_in_a_row.get)
            logs.append(self._restart(f'estimate diverged ({obs.divergence_count} {kind} '
                                      'measurements in a row beyond innovation.gate)'))
        if obs.initialised and not (np.all(np.isfinite(obs.x)) and np.all(np.isfinite(obs.P))):
            logs.append(self._restart('non-finite estimate'))  # never published
        if not obs.initialised:
            self._start()
            self.predicted_ns = stamp
        if not obs.initialised:
            if self.status[0] == OK:
                self.status = (WARN, 'waiting for a GNSS fix and a heading')
            return None, logs
        self.last_ns = stamp
        if logs:
            self.status = (ERROR, logs[-1][1])
        else:
            self._dead_reckoning(stamp)
        return (obs.eta, obs.nu, obs.pose_covariance(), obs.velocity_covariance()), logs

    def _restart(self, why):
        self.resets += 1
        self.observer.initialised = False  # started again below, at the latest measurements
        self.status = (ERROR, f'{why}: restarted at the latest fix and heading')
        return self.status

    def _apply(self, pending):
        obs = self.observer
        for stamp, (xy, var) in pending.get('gnss', ()):
            if obs.initialised:
                if obs.update_position(xy, var)[1]:
                    self.last_fix_ns = stamp
                else:
                    self.rejected['gnss'] += 1
            self.latest_fix = (stamp, xy, var)
        for _, (psi, var, rate, rate_var) in pending.get('imu', ()):
            if obs.initialised:
                if not obs.update_heading(psi, var)[1]:
                    self.rejected['imu'] += 1
                if rate is not None and not obs.update_yaw_rate(rate, rate_var)[1]:
                    self.rejected['imu'] += 1
            self.latest_heading = (psi, var)
        for _, (uv, var) in pending.get('velocity', ()):
            if obs.initialised and not obs.update_velocity(uv, var)[1]:
                self.rejected['velocity'] += 1
        for model, kind in ((self.wave_drift, 'wave'), (self.wind_model, 'wind')):
            if model is not None:
                for stamp, value in pending.get(kind, ()):
                    model.take(stamp, value)

    def _start(self):
        if self.latest_fix is None or self.latest_heading is None:
            return
        stamp, xy, var = self.latest_fix
        psi, psi_var = self.latest_heading
        self.observer.start([xy[0], xy[1], psi], eta_variance=(var[0], var[1], psi_var))
        self.last_fix_ns = stamp

    def _dead_reckoning(self, stamp):
        age = (stamp - self.last_fix_ns) * 1e-9
        if age > self.error_after:
            self.status = (ERROR, f'dead reckoning: no GNSS fix for {age:.1f} s')
        elif age > self.warn_after:
            self.status = (WARN, f'dead reckoning: no GNSS fix for {age:.1f} s')
        else:
            self.status = (OK, 'estimating')
        for load in self.loads:
            if self.status[0] == OK and not load.fresh(stamp):
                age = load.age_ns(stamp)
                since = 'yet' if age is None else f'for {age * 1e-9:.1f} s'
                self.status = (WARN, f'no {load.what} {since}: the {load.name} model is off')

    def feedforward(self, stamp):
        """
        Return the feedforward wrench at ``stamp`` (ns): N, N, N m, body FRD, or None.

        The sum of the terms ``feedforward_terms`` selects: the
        bias estimate ``R(psi_hat)^T b_hat``, the wind model's force, the drift model's
        force; the estimate of the environment's wrench on the hull that ``dp_controller``
        (``feedforward.enabled``) takes off its command.  Through a first-order low-pass
        of ``feedforward_time_constant`` (0: none), so that what the vessel's inertia
        filters anyway (the drift's sum-frequency part, the anemometer's noise) does not
        reach the thrusters.  None when no term is selected or before the filter has
        started.  Called again with the same stamp it returns the same wrench.
        """
        if stamp == self._ff_stamp:
            return None if self._ff is None else self._ff.copy()
        raw = self._feedforward_raw(stamp)
        if raw is None:
            return None
        tc = self._ff_time_constant
        if self._ff is None or tc == 0.0:
            self._ff = raw
        else:
            self._ff = self._ff + (1.0 - math.exp(-(stamp - self._ff_stamp) * 1e-9 / tc)) * (
                raw - self._ff)
        self._ff_stamp = stamp
        return self._ff.copy()

    def _feedforward_raw(self, stamp):
        obs = self.observer
        if not self.feedforward_terms or not obs.initialised:
            return None
        psi = obs.x[2]
        out = np.zeros(3)
        for term in self.feedforward_terms:
            if term == 'bias':
                out += obs.body_bias()
            else:
                model = self.wind_model if term == 'wind' else self.wave_drift
                out += model.force(psi, stamp)
        return out

    def status_values(self):
        """Return ``[(key, value)]`` for diagnostics."""
        obs = self.observer
        values = [(f'{k} rejected (innovation)', str(n)) for k, n in self.rejected.items()]
        values.append(('resets', str(self.resets)))
        if obs.bias_reset is not None:
            values.append(('load changes (bias widened)', str(obs.bias_reset.detections)))
        if obs.initialised:
            sd = np.sqrt(np.diag(obs.pose_covariance()))
            values += [('position sigma (m)', f'{math.hypot(sd[0], sd[1]):.4g}'),
                       ('heading sigma (rad)', f'{sd[2]:.4g}')]
            if self.last_ns is not None and self.last_fix_ns is not None:
                values.append(('since the last fix (s)',
                               f'{(self.last_ns - self.last_fix_ns) * 1e-9:.3g}'))
        return values
