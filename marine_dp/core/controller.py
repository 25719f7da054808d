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
The paper's adaptive backstepping law with periodic disturbance estimation.

Eqs. (6)-(28), re-derived (the paper's typos are noted where they matter)::

    z1 = eta - eta_d   (yaw row wrapped to [-pi, pi))       (6)
    alpha = J(psi)^T (eta_d_dot - K1 z1)                    (8)
    z2 = nu - alpha                                         (7)
    tau = -K2 z2 - J^T z1 + Y_d theta_hat + d_hat           (24)
    d_hat = E^T Tanh(z2) + sum_l D_l^T Cos(l z2) + F_l^T Sin(l z2)
    theta_hat_dot = -Gamma Y_d^T z2                         (25)
    E_hat_dot = -psi Tanh(z2) z2^T Lambda                   (26)
    D_l_hat_dot = -psi_l Cos(l z2) z2^T Lambda              (27)
    F_l_hat_dot = -psi_l Sin(l z2) z2^T Lambda              (28)

``Y_d theta = M nu_d_dot + D nu_d`` (eq. 5) with the desired body velocity
``nu_d = J(psi_d)^T eta_d_dot`` and ``nu_d_dot = J(psi_d)^T eta_d_ddot - S(r_d) nu_d``,
``r_d = psi_d_dot`` (``J_dot(eta_d) J(eta_d)^T = S(r_d)`` in 3 DOF).  The parameter
vector (p = 9) is ``theta = [m11, m22, m23, m33, d11, d22, d23, d32, d33]``.

Typos in the paper that this code does not copy: (16)-(17) write ``eta_d_dot`` for
the ``eta_d_ddot`` term (the missing dot), and (36) writes ``- Y_d theta_tilde``
where, with ``theta_tilde = theta_hat - theta`` of (30), the closed loop has
``+ Y_d theta_tilde``; the update law (25) is the one that cancels that term in
``V_dot``, so (25) is right as printed.  The Lyapunov test checks all of this.

The Fourier weights are stored stacked: ``W = [E; D_1; ...; D_h; F_1; ...; F_h]``,
shape ``(3 (2h + 1), 3)``, with the basis ``phi = [Tanh(z2), Cos(z2), ..., Cos(h z2),
Sin(z2), ..., Sin(h z2)]`` of length ``3 (2h + 1)``, so that ``d_hat = W^T phi`` and
eqs. (26)-(28) are the one outer product ``W_dot = -(psi_all * phi) (Lambda z2)^T``.

``Lambda = diag(adaptation.output_gain)`` is the package's extension (docs/tuning.md):
the paper's psi scales a row of W (a basis function), so the rate at which d_hat moves is
the same in every output DOF, N/s and N m/s alike; Lambda scales a column (an output DOF).
With ``V_W = 1/2 sum_ji W~_ji^2 / (psi_j Lambda_i)`` in place of the paper's
``1/2 tr(W~^T psi^-1 W~)`` the cross term cancels as before, so Theorem 1's argument holds
unchanged (``Gains.weight_gain`` is ``psi_j Lambda_i``).  ``Lambda = I`` is the paper's law.
"""

import math

import numpy as np

from marine_dp.config.schema import INTEGRATIONS, TAU_USES
from marine_dp.core import kinematics as kin
from marine_dp.core.errors import ConfigError, NonFiniteInput, NotInBatch, require_finite


#: Number of uncertain parameters: four distinct entries of M, five of D.
P = 9

THETA_NAMES = ('m11', 'm22', 'm23', 'm33', 'd11', 'd22', 'd23', 'd32', 'd33')

#: A tracking error (m, m/s) or a term of the regressor Y_d beyond this is no vessel's
#: state: the law refuses it as it refuses NaN (NonFiniteInput), before its products can
#: overflow (the estimates are held within the safety limits, far below).
_BEYOND = 1e100

#: Named laws as ``dp_controller`` overrides: the paper's unmodified law, and the package's
#: default (the e-modification of ``adaptation.e_modification``; docs/robustness.md, Robustness).
LAW_PRESETS = {'paper': {'adaptation.e_modification': 0.0}, 'default': {}}


def _desired_body(psi_d, eta_d_dot, eta_d_ddot):
    """
    Return ``(nu_d, nu_d_dot)`` of the reference as six floats.

    ``nu_d = J(psi_d)^T eta_d_dot`` and ``nu_d_dot = J^T eta_d_ddot - S(r_d) nu_d`` with
    ``r_d = psi_d_dot``: the body-frame velocity and acceleration in eq. (5).
    """
    return _body_from_floats(float(psi_d), *(float(v) for v in eta_d_dot),
                             *(float(v) for v in eta_d_ddot))


def _body_from_floats(psi_d, xd, yd, rd, xdd, ydd, rdd, cos=math.cos, sin=math.sin):
    """
    :func:`_desired_body` of the reference's nine floats.

    Or arrays with one entry per run (a batch's references of their own, with numpy's
    ``cos`` and ``sin``).
    """
    c, s = cos(psi_d), sin(psi_d)
    ud, vd = c * xd + s * yd, -s * xd + c * yd
    return ud, vd, rd, c * xdd + s * ydd + rd * vd, -s * xdd + c * ydd - rd * ud, rdd


def regressor(eta_d, eta_d_dot, eta_d_ddot):
    """
    Return Y_d of eq. (5), shape (3, 9), with ``Y_d theta = M nu_d_dot + D nu_d``.

    Parameters
    ----------
    eta_d, eta_d_dot, eta_d_ddot : array_like, shape (3,)
        Desired NED pose (m, m, rad) and its first two time derivatives.

    """
    return _regressor_matrix(*_desired_body(float(eta_d[2]), eta_d_dot, eta_d_ddot))


def _regressor_matrix(b1, b2, b3, a1, a2, a3):
    """Y_d from ``nu_d = (b1, b2, b3)`` and ``nu_d_dot = (a1, a2, a3)`` (eq. 5)."""
    return np.array([[a1, 0.0, 0.0, 0.0, b1, 0.0, 0.0, 0.0, 0.0],
                     [0.0, a2, a3, 0.0, 0.0, b2, b3, 0.0, 0.0],
                     [0.0, 0.0, a2, a3, 0.0, 0.0, 0.0, b2, b3]])


def _floats(x):
    """Return a 3-vector (numpy array, list or tuple) as a list of floats."""
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]


def _reference_columns(x):
    """
    Return a batch's reference term as three columns.

    Three floats of a 3-vector the runs share, or the three columns (N,) of an (N, 3)
    array: a reference of each run's own.
    """
    if isinstance(x, np.ndarray) and x.ndim == 2:
        return x[:, 0], x[:, 1], x[:, 2]
    return _floats(x)


def alpha_dot(eta, nu, eta_d, eta_d_dot, eta_d_ddot, k1):
    """
    Return the time derivative of alpha, eq. (15), shape (3,).

    ``alpha_dot = -S J^T eta_d_dot + S J^T K1 z1 + J^T eta_d_ddot - J^T K1 eta_dot
    + J^T K1 eta_d_dot`` with ``S = S(r)``, ``J = J(psi)``, computed on floats as
    ``S J^T (K1 z1 - eta_d_dot) + J^T (eta_d_ddot + K1 (eta_d_dot - eta_dot))``.  The
    regressor of the Du et al. (2018) reconstruction, chi of eq. (34) in tests; the paper's
    control law does not need it.
    """
    e0, e1, psi = _floats(eta)
    n0, n1, r = _floats(nu)
    d0, d1, _ = _floats(eta_d)
    return np.array(alpha_dot_floats(e0, e1, psi, n0, n1, r, d0, d1, *_floats(eta_d_dot),
                                     *_floats(eta_d_ddot), *_floats(k1)))


def alpha_dot_floats(e0, e1, psi, n0, n1, r, d0, d1, v0, v1, v2, w0, w1, w2, k0, k1_, k2,
                     cos=math.cos, sin=math.sin):
    """
    :func:`alpha_dot` on floats: the state, the reference and K1's diagonal.

    Or the state as arrays with one entry per run (a batch, with numpy's ``cos`` and
    ``sin``), as :func:`tracking_errors` takes them.
    """
    c, s = cos(psi), sin(psi)
    # K1 z1 - eta_d_dot; its yaw entry is not needed: S has a zero third row and column.
    u0, u1 = k0 * (e0 - d0) - v0, k1_ * (e1 - d1) - v1
    q0 = w0 + k0 * (v0 - (c * n0 - s * n1))      # eta_dot = J nu
    q1 = w1 + k1_ * (v1 - (s * n0 + c * n1))
    q2 = w2 + k2 * (v2 - r)
    return (-r * (-s * u0 + c * u1) + (c * q0 + s * q1),
            r * (c * u0 + s * u1) + (-s * q0 + c * q1),
            q2)


def state_floats(eta, nu, eta_d, eta_d_dot, eta_d_ddot):
    """
    Return one state and its reference as 15 floats ``(eta, nu, eta_d, eta_d_dot, eta_d_ddot)``.

    Raises
    ------
    NonFiniteInput
        If an input holds NaN or Inf (or their sum overflows).

    """
    f = _floats(eta) + _floats(nu) + _floats(eta_d) + _floats(eta_d_dot) + _floats(eta_d_ddot)
    if not math.isfinite(sum(f)):
        raise NonFiniteInput('eta, nu or the reference holds NaN or Inf (or overflows)')
    return f


def tracking_errors(e0, e1, psi, n0, n1, n2, d0, d1, d2, v0, v1, v2, gains, cos=math.cos,
                    sin=math.sin):
    """
    Return ``(z1, z2, tau_feedback)`` of eqs. (6)-(8) and (24), each three numbers.

    ``z1 = eta - eta_d`` (yaw wrapped), ``z2 = nu - alpha`` with
    ``alpha = J^T (eta_d_dot - K1 z1)``, and the feedback ``-K2 z2 - J^T z1``.  The inputs
    are floats (one run, ``cos`` and ``sin`` of math) or arrays with one entry per run (a
    batch, numpy's); ``gains`` gives ``k1_rows`` and ``K2_rows``.
    """
    c, s = cos(psi), sin(psi)
    z1x, z1y = e0 - d0, e1 - d1
    z1r = kin.wrap_angle(psi - d2)
    k1 = gains.k1_rows
    # alpha = J^T (eta_d_dot - K1 z1), eq. (8)
    px = v0 - k1[0] * z1x
    py = v1 - k1[1] * z1y
    z = (n0 - (c * px + s * py), n1 - (-s * px + c * py), n2 - (v2 - k1[2] * z1r))
    K = gains.K2_rows
    # -K2 z2 - J^T z1 (its parts kept as they are for eq. 24, in control_from)
    feedback = (-(K[0] * z[0] + K[1] * z[1] + K[2] * z[2]) - (c * z1x + s * z1y),
                -(K[3] * z[0] + K[4] * z[1] + K[5] * z[2]) - (-s * z1x + c * z1y),
                -(K[6] * z[0] + K[7] * z[1] + K[8] * z[2]) - z1r)
    return (z1x, z1y, z1r), z, feedback


class Gains:
    """
    Gains and harmonic limit of the law, validated.

    Parameters
    ----------
    k1 : array_like, shape (3,)
        Diagonal of K1 (1/s), > 0.
    k2 : array_like, shape (3,) or (9,)
        Diagonal of K2, or K2 row-major (symmetric positive definite).
    gamma : array_like, shape (9,)
        Diagonal of Gamma, > 0.
    psi : array_like, shape (3,)
        Diagonal of psi (eq. 26), > 0.
    psi_l : array_like, shape (3,) or (3 h,)
        Diagonal of psi_l (eqs. 27-28): one for all harmonics, or one per harmonic.
    harmonics : int
        Harmonic limit h >= 0.
    output_gain : array_like, shape (3,), optional
        Diagonal of Lambda, > 0: the Fourier weights' rate per output DOF (the package's
        extension; default ones, the paper's law).

    Raises
    ------
    ConfigError
        Naming the gain and the problem.

    """

    def __init__(self, k1, k2, gamma, psi, psi_l, harmonics, output_gain=(1.0, 1.0, 1.0)):
        if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)):
            raise ConfigError('harmonics', f'must be an integer, got {harmonics!r}')
        if harmonics < 0:
            raise ConfigError('harmonics', f'must be >= 0, got {harmonics}')
        self.h = int(harmonics)
        self.k1 = _positive('k1', k1, 3)
        k2 = np.array(k2, dtype=float).reshape(-1)
        if k2.size == 3:
            self.K2 = np.diag(_positive('k2', k2, 3))
        elif k2.size == 9:
            K2 = k2.reshape(3, 3)
            require_finite('k2', K2)
            if not np.allclose(K2, K2.T):
                raise ConfigError('k2', 'must be symmetric')
            if np.linalg.eigvalsh(K2).min() <= 0.0:
                raise ConfigError('k2', 'must be positive definite')
            self.K2 = K2
        else:
            raise ConfigError('k2', f'must have 3 or 9 entries, got {k2.size}')
        self.gamma = _positive('gamma', gamma, P)
        self.psi = _positive('psi', psi, 3)
        psi_l = np.array(psi_l, dtype=float).reshape(-1)
        if psi_l.size == 3:
            psi_l = np.tile(psi_l, max(self.h, 1))[:3 * self.h]
        elif psi_l.size != 3 * self.h:
            raise ConfigError(
                'psi_l', f'must have 3 or 3*harmonics = {3 * self.h} entries, got {psi_l.size}')
        self.psi_l = _positive('psi_l', psi_l, 3 * self.h).reshape(self.h, 3)
        self.output_gain = _positive('adaptation.output_gain', output_gain, 3)
        #: Lambda = I (the paper's law): z2 enters the weights' rates unscaled.
        self.unit_output = bool(np.all(self.output_gain == 1.0))
        # Gains of the stacked weight rows [E; D_1..D_h; F_1..F_h].
        self.psi_all = np.concatenate([self.psi, self.psi_l.ravel(), self.psi_l.ravel()])
        self.neg_psi_all = -self.psi_all
        self.psi_column = self.psi_all[:, None]
        self.psi_full = np.repeat(self.psi_column, 3, axis=1)  # psi_all in every column
        #: psi_j Lambda_i: the rate gain of weight W_ji (psi_full when Lambda = I); V of
        #: Theorem 1 weighs W~_ji^2 by its inverse.
        self.weight_gain = self.psi_column * self.output_gain[None, :]
        # Plain-float copies for the per-sample scalar arithmetic of evaluate_law.
        self.k1_rows = tuple(float(v) for v in self.k1)
        self.K2_rows = tuple(float(v) for v in self.K2.ravel())
        self.gamma_rows = tuple(float(v) for v in self.gamma)
        self.neg_gamma_rows = tuple(-v for v in self.gamma_rows)
        self.ell = np.arange(1, self.h + 1, dtype=float)[:, None]


def _positive(name, value, n):
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.size != n:
        raise ConfigError(name, f'must have {n} entries, got {arr.size}')
    require_finite(name, arr)
    if not np.all(arr > 0.0):
        raise ConfigError(name, f'must be positive definite (all entries > 0), got {arr.tolist()}')
    return arr


class Workspace:
    """
    Preallocated arrays of one controller's sampled step (no allocation per step).

    ``phi`` (3 (2h+1),) and ``W_rate`` (3 (2h+1), 3) are overwritten by the next
    evaluation: a LawOutput evaluated with a workspace is valid until then.
    """

    def __init__(self, h):
        rows = 3 * (2 * h + 1)
        self.h = h
        self.lz = np.empty((h, 3))
        self.phi = np.empty(rows)
        self.tanh = self.phi[:3]
        self.cos = self.phi[3:3 + 3 * h].reshape(h, 3)
        self.sin = self.phi[3 + 3 * h:].reshape(h, 3)
        self.scaled = np.empty(rows)
        self.scaled_column = self.scaled[:, None]
        self.W_rate = np.empty((rows, 3))
        self.dW = np.empty((rows, 3))
        self.leak_full = np.empty((rows, 3))


def fourier_basis(z2, ell, work=None):
    """
    Return ``phi = [Tanh(z2), Cos(l z2) for l, Sin(l z2) for l]``, shape (3 (2h+1),).

    Parameters
    ----------
    z2 : numpy.ndarray, shape (3,) or (N, 3)
        Auxiliary error of eq. (7) (a batch: one row per run; phi then (N, 3 (2h+1))).
    ell : numpy.ndarray, shape (h, 1)
        Harmonic numbers 1..h as a column.
    work : Workspace, optional
        Where to write phi (one run); a fresh one if not given.

    """
    if z2.ndim == 2:  # a batch: the same products and functions, one row per run
        lz = (ell * z2[:, None, :]).reshape(z2.shape[0], -1)
        return np.concatenate([np.tanh(z2), np.cos(lz), np.sin(lz)], axis=1)
    if work is None:
        work = Workspace(ell.shape[0])
    np.multiply(ell, z2, out=work.lz)
    np.tanh(z2, out=work.tanh)
    np.cos(work.lz, out=work.cos)
    np.sin(work.lz, out=work.sin)
    return work.phi


class LawSample:
    """
    One sample of a controller in :class:`LawOutput`'s shape, for :func:`control_from`.

    ``z1``, ``z2``, ``tau_feedback`` (shape (3,)), ``Yd`` (shape (3, 9)) and ``phi``: what
    the baselines and the reconstruction fill in, so the supervisor can rebuild a command.
    """

    __slots__ = ('z1', 'z2', 'tau_feedback', 'Yd', 'phi')

    def __init__(self, z1=None, z2=None, tau_feedback=None, Yd=None, phi=None):
        self.z1, self.z2, self.tau_feedback, self.Yd, self.phi = z1, z2, tau_feedback, Yd, phi


class LawOutput:
    """
    What one evaluation of the law gives: tau and its parts, and the adaptive rates.

    Attributes
    ----------
    z1, z2 : numpy.ndarray, shape (3,)
        Errors of eqs. (6)-(7).
    tau_feedback : numpy.ndarray, shape (3,)
        ``-K2 z2 - J^T z1``.
    Yd : numpy.ndarray, shape (3, 9)
        Regressor (built when first read).
    yd_parts : tuple of float
        ``(nu_d, nu_d_dot)`` of the reference, the six numbers Y_d is made of.
    phi : numpy.ndarray, shape (3 (2h+1),)
        Fourier basis.
    theta_rate : numpy.ndarray, shape (9,)
        Right side of eq. (25) (with the optional robustness terms).
    W_rate : numpy.ndarray, shape (3 (2h+1), 3)
        Right side of eqs. (26)-(28).

    """

    __slots__ = ('z1', 'z2', 'tau_feedback', '_feedback', 'yd_parts', '_Yd', 'phi', 'theta_rate',
                 'W_rate')

    @property
    def Yd(self):
        """Y_d of eq. (5), shape (3, 9)."""
        if self._Yd is None:
            self._Yd = _regressor_matrix(*self.yd_parts)
        return self._Yd


def _yd_times(parts, th):
    """
    Return ``Y_d theta`` (three floats, or arrays for a batch) from Y_d's six numbers.

    ``th`` is theta's nine entries (floats, or rows of a batch); the zeros of Y_d left
    out, as in the rates of eq. (25).
    """
    b1, b2, b3, a1, a2, a3 = parts
    return (a1 * th[0] + b1 * th[4], a2 * th[1] + a3 * th[2] + b2 * th[5] + b3 * th[6],
            a2 * th[2] + a3 * th[3] + b2 * th[7] + b3 * th[8])


def evaluate_law(eta, nu, eta_d, eta_d_dot, eta_d_ddot, theta_hat, W, gains, theta0=None,
                 normalisation=0.0, leakage=0.0, e_modification=0.0, work=None):
    """
    Evaluate the law's errors, feedback part and adaptive rates (no state change).

    Parameters
    ----------
    eta : array_like, shape (3,)
        NED pose (m, m, rad).
    nu : array_like, shape (3,)
        FRD body velocity (m/s, m/s, rad/s).
    eta_d, eta_d_dot, eta_d_ddot : array_like, shape (3,)
        Reference and its derivatives (NED).
    theta_hat : numpy.ndarray, shape (9,)
        Parameter estimate.
    W : numpy.ndarray, shape (3 (2h+1), 3)
        Stacked Fourier weights.
    gains : Gains
        Gains and harmonic limit.
    theta0 : numpy.ndarray, optional
        Leakage target (the initial estimate).
    normalisation : float
        kappa >= 0: rates divided by ``1 + kappa |Y_d|^2`` (resp. ``|phi|^2``);
        0 is the paper's law.
    leakage : float
        sigma >= 0: sigma-modification ``-sigma Gamma (theta_hat - theta0)``
        (resp. ``-sigma psi W``); 0 is the paper's law.
    e_modification : float
        nu >= 0 (s/m): e-modification (Narendra and Annaswamy, 1987)
        ``-nu |z2| Gamma (theta_hat - theta0)`` (resp. ``-nu |z2| psi W``, without Lambda:
        its rate is the same in every output DOF, so the bound it puts on each |d_hat_i|,
        about ``3 h Lambda_i / nu``, scales with Lambda_i; docs/tuning.md): a leakage that
        fades as the error does; 0 is the paper's law.
    work : Workspace, optional
        Preallocated arrays for phi and W_rate (one run; valid until the next use).

    Returns
    -------
    LawOutput

    Raises
    ------
    NonFiniteInput
        If an input holds NaN or Inf, or (one run) the tracking errors or the terms of
        Y_d lie beyond 1e100 (no vessel's: their products would overflow); nothing has
        changed then.

    Notes
    -----
    A batch of runs (the batch engine, ``core/batch.py``): ``eta`` and ``nu`` of shape
    (N, 3), ``theta_hat`` (N, 9), ``W`` (N, 3 (2h+1), 3), and the reference one for all
    (3,), or each run's own (N, 3); every output then has a leading axis N (``Yd`` is the
    shared reference's: ``yd_parts`` are arrays (N,) where each run has its own), computed
    by the same expressions on arrays.  A batch is not checked for NaN (its engine flags
    such runs).

    """
    one = not (isinstance(eta, np.ndarray) and eta.ndim == 2)
    if one:
        # Plain floats for the 3-vectors: numpy's per-call overhead is most of a step else.
        f = state_floats(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        e0, e1, psi, n0, n1, n2, d0, d1, d2, v0, v1, v2 = f[:12]
        w = f[12:]
        cos, sin, stack = math.cos, math.sin, np.array
    else:  # a batch: a component per column, one entry per run
        d0, d1, d2 = _reference_columns(eta_d)
        v0, v1, v2 = _reference_columns(eta_d_dot)
        w = _reference_columns(eta_d_ddot)
        e0, e1, psi = eta[:, 0], eta[:, 1], eta[:, 2]
        n0, n1, n2 = nu[:, 0], nu[:, 1], nu[:, 2]
        cos, sin = np.cos, np.sin

        def stack(parts):
            return np.array(parts).T  # (N, k): a view of the (k, N) rows
    z1, z, out_feedback = tracking_errors(e0, e1, psi, n0, n1, n2, d0, d1, d2, v0, v1, v2,
                                          gains, cos, sin)
    z2 = stack(z)
    out = LawOutput()
    out.z1 = stack(z1)
    out.z2 = z2
    out._feedback = out_feedback
    out.tau_feedback = stack(out_feedback)
    own = isinstance(d2, np.ndarray)  # a batch's references of their own
    parts = _body_from_floats(d2, v0, v1, v2, w[0], w[1], w[2],
                              *((np.cos, np.sin) if own else ()))
    b1, b2, b3, a1, a2, a3 = parts
    if one:
        u = _BEYOND  # errors and regressor this large are no vessel's: refused, as NaN is
        if not (-u < z1[0] < u and -u < z1[1] < u and -u < z[0] < u and -u < z[1] < u
                and -u < z[2] < u and -u < b1 < u and -u < b2 < u and -u < b3 < u
                and -u < a1 < u and -u < a2 < u and -u < a3 < u):
            raise NonFiniteInput(f'the tracking errors or the reference are beyond {u:g}: '
                                 f'z1 = {list(z1)}, z2 = {list(z)}, Y_d parts = {list(parts)}')
    out.yd_parts, out._Yd = parts, None
    if one:  # into the workspace
        work = work or Workspace(gains.h)
        phi = fourier_basis(z2, gains.ell, work)
    else:
        phi = fourier_basis(z2, gains.ell)
    g, ng = gains.gamma_rows, gains.neg_gamma_rows
    # -Gamma Y_d^T z2, eq. (25), with the zeros of Y_d left out; a float (or a batch's
    # column) each, so that the robustness terms below cost no array of their own.
    rates = [ng[0] * (a1 * z[0]), ng[1] * (a2 * z[1]), ng[2] * (a3 * z[1] + a2 * z[2]),
             ng[3] * (a3 * z[2]), ng[4] * (b1 * z[0]), ng[5] * (b2 * z[1]),
             ng[6] * (b3 * z[1]), ng[7] * (b2 * z[2]), ng[8] * (b3 * z[2])]
    # (-psi phi) (Lambda z2)^T
    z2_out = z2 if gains.unit_output else z2 * gains.output_gain
    if one:
        np.multiply(gains.neg_psi_all, phi, out=work.scaled)
        W_rate = np.multiply(work.scaled_column, z2_out, out=work.W_rate)
    else:
        W_rate = (gains.neg_psi_all * phi)[:, :, None] * z2_out[:, None, :]
    if normalisation > 0.0:
        if own:
            raise NotInBatch('adaptation.normalisation', 'runs with references of their own '
                                                         'do not run it in a batch')
        scale = 1.0 + normalisation * float(np.sum(out.Yd * out.Yd))
        rates = [r / scale for r in rates]
        W_rate /= (1.0 + normalisation * np.einsum('...i,...i->...', phi, phi))[..., None, None]
    if leakage > 0.0 or e_modification > 0.0:
        # leak = sigma + nu |z2|: a float, or one per run
        leak = leakage + e_modification * (math.sqrt if one else np.sqrt)(
            z[0] * z[0] + z[1] * z[1] + z[2] * z[2])
        th, t0 = (theta_hat.tolist(), theta0.tolist()) if one else (theta_hat.T, theta0)
        rates = [r - (leak * gi) * (a - b) for r, gi, a, b in zip(rates, g, th, t0)]
        if one:  # W_rate -= (leak psi) W, in the workspace (same-shape arrays: no broadcast)
            np.multiply(gains.psi_full, leak, out=work.leak_full)
            W_rate -= np.multiply(work.leak_full, W, out=work.dW)
        else:
            W_rate -= leak[:, None, None] * gains.psi_column * W
    theta_rate = stack(rates)
    out.phi, out.theta_rate, out.W_rate = phi, theta_rate, W_rate
    return out


def control_from(law, theta_hat, W):
    """Return tau of eq. (24) from an evaluated law and the estimates to use (or a batch's)."""
    parts = getattr(law, 'yd_parts', None)  # the baselines' samples carry Yd itself
    if theta_hat.ndim == 1:
        if parts is None:
            return law.tau_feedback + law.Yd @ theta_hat + W.T @ law.phi
        # On floats, the same sums in the same order as the batch's arrays below.
        f0, f1, f2 = law._feedback
        y0, y1, y2 = _yd_times(parts, theta_hat.tolist())
        d0, d1, d2 = (W.T @ law.phi).tolist()
        return np.array([f0 + y0 + d0, f1 + y1 + d1, f2 + y2 + d2])
    # A batch: Y_d theta per run from the same products, W^T phi by numpy's stacked matmul
    # (the same matrix-vector product per run), so a batch of one is the single run to the
    # last bit.
    return (law.tau_feedback + np.array(_yd_times(parts, theta_hat.T)).T
            + (np.swapaxes(W, 1, 2) @ law.phi[:, :, None])[:, :, 0])


def rows_with_rates(last_rates, runs):
    """
    Return which runs of a batch have the rates of the sample before (N,) bool.

    ``last_rates`` is a trapezoidal controller's ``_last_rates``: None (none has them),
    ``(theta rates, W rates)`` of every run, or ``(theta rates, W rates, had)``.
    """
    if last_rates is None:
        return np.zeros(runs, bool)
    return last_rates[2] if len(last_rates) == 3 else np.ones(runs, bool)


class AdaptiveController:
    """
    The sampled controller: the law at a fixed period with its own adaptive state.

    Parameters
    ----------
    gains : Gains
    theta0 : array_like, shape (9,)
        Initial estimate of theta.
    integration : {'forward_euler', 'trapezoidal'}
        How eqs. (25)-(28) are integrated over a period: with the rates of this
        sample held (explicit Euler), or with the mean of this and the previous
        sample's rates.
    tau_uses : {'before_update', 'after_update'}
        Whether tau of this sample uses the estimates before or after this sample's
        update.
    normalisation, leakage, e_modification : float
        Optional robustness terms (see :func:`evaluate_law`); 0 is the paper's law.

    """

    INTEGRATIONS = INTEGRATIONS
    theta_names = THETA_NAMES
    TAU_USES = TAU_USES
    #: What the controller learns: its adaptive state (:func:`adaptive_state`).
    state_names = ('theta_hat', 'W')

    def __init__(self, gains, theta0=None, integration='forward_euler',
                 tau_uses='after_update', normalisation=0.0, leakage=0.0, e_modification=0.0):
        if integration not in self.INTEGRATIONS:
            raise ConfigError('discretisation.integration',
                              f'{integration!r} is not one of {list(self.INTEGRATIONS)}')
        if tau_uses not in self.TAU_USES:
            raise ConfigError('discretisation.tau_uses',
                              f'{tau_uses!r} is not one of {list(self.TAU_USES)}')
        for name, v in (('adaptation.normalisation', normalisation),
                        ('adaptation.leakage', leakage),
                        ('adaptation.e_modification', e_modification)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(name, f'must be a finite number >= 0, got {v}')
        self.gains = gains
        self.theta0 = np.zeros(P) if theta0 is None else np.array(theta0, dtype=float)
        if self.theta0.shape != (P,):
            raise ConfigError('theta0', f'must have {P} entries, got {self.theta0.size}')
        require_finite('theta0', self.theta0)
        self.integration = integration
        self.tau_uses = tau_uses
        self.normalisation = float(normalisation)
        self.leakage = float(leakage)
        self.e_modification = float(e_modification)
        self.reset()

    def reset(self):
        """Set the estimates back to theta0 and zero Fourier weights."""
        self.theta_hat = self.theta0.copy()
        self.W = np.zeros((3 * (2 * self.gains.h + 1), 3))
        self._last_rates = None
        self.last = None
        self._work = Workspace(self.gains.h)

    def step(self, dt, eta, nu, reference, adapt=True):
        """
        Compute tau for this sample and advance the estimates by ``dt``.

        Parameters
        ----------
        dt : float
            Control period (s).
        eta, nu : array_like, shape (3,)
            Measured NED pose and FRD velocity.
        reference : tuple
            ``(eta_d, eta_d_dot, eta_d_ddot)``.
        adapt : bool, or numpy.ndarray of bool, shape (N,)
            False holds the estimates (the safety supervisor's frozen adaptation); in a
            batch (``eta`` of shape (N, 3)) one per run, held where False.

        Raises
        ------
        NonFiniteInput
            If an input holds NaN or Inf; the estimates are untouched then.

        Returns
        -------
        numpy.ndarray, shape (3,)
            tau in the body frame (FRD; N, N, N m).

        """
        # The workspace holds this sample's phi and W_rate; trapezoidal integration keeps
        # the rates of the sample before, so it evaluates into fresh arrays.
        work = self._work
        if self.integration == 'trapezoidal' or (isinstance(eta, np.ndarray) and eta.ndim == 2):
            work = None
        elif work.h != self.gains.h:
            work = self._work = Workspace(self.gains.h)
        law = evaluate_law(eta, nu, *reference, self.theta_hat, self.W, self.gains,
                           self.theta0, self.normalisation, self.leakage, self.e_modification,
                           work)
        if isinstance(adapt, np.ndarray):  # a batch's, one per run
            if self.integration == 'trapezoidal' or (adapt.any() and not adapt.all()):
                return self._step_some(dt, law, adapt)
            adapt = bool(adapt.all())
        if self.tau_uses == 'before_update' or not adapt:
            tau = control_from(law, self.theta_hat, self.W)
            if not adapt:
                self._last_rates = None
                self.last = law
                return tau
        rates = (law.theta_rate, law.W_rate)
        if self.integration == 'trapezoidal':
            prev = self._last_rates if self._last_rates is not None else rates
            self._last_rates = rates
            self.theta_hat = self.theta_hat + (0.5 * dt) * (rates[0] + prev[0])
            self.W = self.W + (0.5 * dt) * (rates[1] + prev[1])
        elif work is not None:  # W in place: dt W_rate into the workspace, then added
            self.theta_hat = self.theta_hat + dt * rates[0]
            np.add(self.W, np.multiply(rates[1], dt, out=work.dW), out=self.W)
        else:
            self.theta_hat = self.theta_hat + dt * rates[0]
            self.W = self.W + dt * rates[1]
        if self.tau_uses == 'after_update':
            tau = control_from(law, self.theta_hat, self.W)
        self.last = law
        return tau

    def _step_some(self, dt, law, adapt):
        """
        Step a batch whose runs ``adapt`` (N,) adapt and whose others hold.

        Trapezoidal integration keeps each run's rates of the sample before, and whether
        it has them (``_last_rates`` is then ``(theta rates, W rates, had)``): a run that
        held, or was reset, takes this sample's rates alone at its next step, as the
        single controller does after ``_last_rates = None``.
        """
        # A run that holds keeps its estimates, so the command after the update is its
        # command before: one evaluation of eq. (24) gives every run's.
        before = (control_from(law, self.theta_hat, self.W)
                  if self.tau_uses == 'before_update' else None)
        if self.integration == 'trapezoidal':
            rates = (law.theta_rate, law.W_rate)
            had = rows_with_rates(self._last_rates, len(adapt))
            last = rates if self._last_rates is None else self._last_rates
            prev = (np.where(had[:, None], last[0], rates[0]),
                    np.where(had[:, None, None], last[1], rates[1]))
            theta = self.theta_hat + (0.5 * dt) * (rates[0] + prev[0])
            W = self.W + (0.5 * dt) * (rates[1] + prev[1])
            self._last_rates = (rates[0], rates[1], adapt.copy())
        else:
            theta = self.theta_hat + dt * law.theta_rate
            W = self.W + dt * law.W_rate
        self.theta_hat = np.where(adapt[:, None], theta, self.theta_hat)
        self.W = np.where(adapt[:, None, None], W, self.W)
        self.last = law
        if before is not None:
            return before
        return control_from(law, self.theta_hat, self.W)

    def retune(self, other):
        """Take the gains and robustness terms of ``other`` (built from new parameters)."""
        self.gains = other.gains
        self.normalisation, self.leakage = other.normalisation, other.leakage
        self.e_modification = other.e_modification

    def disturbance_estimate(self, phi=None):
        """Return d_hat = W^T phi (N, N, N m) at the last sample's z2 (or at ``phi``)."""
        if phi is None:
            if self.last is None:
                return np.zeros(3)
            phi = self.last.phi
        return self.W.T @ phi


def adaptive_state(controller):
    """
    Return a copy of what ``controller`` has learned.

    Parameters
    ----------
    controller : AdaptiveController, NonlinearPID or Du2018
        Any controller with ``state_names``: the attributes it adapts.

    Returns
    -------
    dict
        ``{name: numpy.ndarray}``, one entry per name of ``controller.state_names``
        (the paper's law: ``theta_hat`` (9,) and ``W`` (3 (2h + 1), 3); the PID: its
        integral ``xi`` (3,), m s, m s, rad s).

    """
    return {name: np.array(getattr(controller, name), dtype=float)
            for name in controller.state_names}


def restore_adaptive_state(controller, state):
    """
    Set what ``controller`` has learned to ``state``, checked first.

    Parameters
    ----------
    controller : AdaptiveController, NonlinearPID or Du2018
        The controller to set (in place).
    state : dict
        ``{name: array_like}`` as :func:`adaptive_state` returns.

    Raises
    ------
    ValueError
        Naming the entry that is missing, extra, of another shape or not finite; the
        controller is untouched then.

    """
    names = tuple(controller.state_names)
    if set(state) != set(names):
        raise ValueError(f'holds {sorted(state)}, the controller learns {sorted(names)}')
    values = {}
    for name in names:
        have = np.shape(getattr(controller, name))
        try:
            value = np.array(state[name], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f'{name} is not an array of numbers') from None
        if value.shape != have:
            raise ValueError(f'{name} has shape {value.shape}, the controller {have}')
        if not np.all(np.isfinite(value)):
            raise ValueError(f'{name} holds a non-finite value')
        values[name] = value
    for name, value in values.items():
        setattr(controller, name, value)
    if hasattr(controller, '_last_rates'):
        controller._last_rates = None
    controller.last = None
