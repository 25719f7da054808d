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
The 3-DOF vessel model, its fixed-step integrator and the disturbances.

Paper eqs. (1)-(2)::

    eta_dot = J(psi) nu
    M nu_dot + D nu + d(t) = tau

with ``eta = [x, y, psi]`` in the world frame (NED; m, m, rad), ``nu = [u, v, r]``
in the body frame (FRD; m/s, m/s, rad/s), ``tau`` the control wrench and ``d`` the
disturbance wrench, both in the body frame (N, N, N m).  The state vector is
``x = [eta, nu]``, shape (6,).
"""

import math

import numpy as np

from marine_dp.config.schema import DISTURBANCE_TYPES
from marine_dp.core.errors import ConfigError, require_finite


class VesselParameters:
    """
    Inertia and damping of a 3-DOF vessel, validated at construction.

    Parameters
    ----------
    M : array_like, shape (3, 3)
        Mass-inertia matrix including added mass (kg, kg m, kg m^2); must be
        symmetric positive definite.
    D : array_like, shape (3, 3)
        Linear damping matrix (kg/s, ...); any finite matrix.

    Raises
    ------
    ConfigError
        Naming ``mass_matrix`` or ``damping_matrix`` and the problem.

    """

    def __init__(self, M, D):
        self.M = _matrix3('mass_matrix', M)
        self.D = _matrix3('damping_matrix', D)
        if not np.allclose(self.M, self.M.T, rtol=0.0, atol=1e-12 * max(1.0, abs(self.M).max())):
            raise ConfigError('mass_matrix', 'is not symmetric')
        eig = np.linalg.eigvalsh(self.M)
        if eig.min() <= 0.0:
            raise ConfigError(
                'mass_matrix', f'is not positive definite (smallest eigenvalue {eig.min():.6g})')
        self.M_inv = np.linalg.inv(self.M)
        self.M_inv_D = self.M_inv @ self.D
        # Row-major float tuples for the plain-float plant kernel.
        self.M_inv_rows = tuple(float(v) for v in self.M_inv.ravel())
        self.M_inv_D_rows = tuple(float(v) for v in self.M_inv_D.ravel())
        self.M.setflags(write=False)
        self.D.setflags(write=False)

    def theta(self):
        """
        Return the true parameter vector theta of the regressor, shape (9,).

        Order: ``[m11, m22, m23, m33, d11, d22, d23, d32, d33]``, the four distinct
        entries of M and the five non-zero entries of D in the paper's structure.
        """
        M, D = self.M, self.D
        return np.array([M[0, 0], M[1, 1], M[1, 2], M[2, 2],
                         D[0, 0], D[1, 1], D[1, 2], D[2, 1], D[2, 2]])


def _matrix3(name, value):
    arr = np.array(value, dtype=float)
    if arr.shape == (9,):
        arr = arr.reshape(3, 3)
    if arr.shape != (3, 3):
        raise ConfigError(name, f'must have 9 entries (3x3 row-major), got shape {arr.shape}')
    require_finite(name, arr)
    return arr


def vessel_dynamics(t, x, u, params, disturbance=None):
    """
    Right-hand side of paper eqs. (1)-(2): ``x_dot = f(t, x, u)``.

    Parameters
    ----------
    t : float
        Time in s.
    x : array_like, shape (6,)
        State ``[x_n, y_e, psi, u, v, r]``: NED pose (m, m, rad) and FRD body
        velocity (m/s, m/s, rad/s).  Not modified.
    u : array_like, shape (3,)
        Control wrench ``tau`` in the body frame (N, N, N m).  Not modified.
    params : VesselParameters
        M and D.
    disturbance : Disturbance or None
        The body-frame disturbance ``d(t)`` of eq. (2).

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``[eta_dot, nu_dot]``.

    """
    d = disturbance.values(t) if disturbance is not None else (0.0, 0.0, 0.0)
    return np.array(_plant_rhs([float(v) for v in x], [float(v) for v in u], d,
                               params.M_inv_rows, params.M_inv_D_rows))


def _plant_rhs(x, tau, d, minv, minvd):
    """
    Eqs. (1)-(2) on plain floats (6, 3, 3 of them, then M^-1 and M^-1 D by rows, 9 each).

    The one formula of the plant; returns the rates ``[eta_dot, nu_dot]`` as a tuple.  A
    batch of runs compiles it (:mod:`marine_dp.core.compiled`), so it keeps to what numba
    compiles: floats, tuples, ``math``.
    """
    c, s = math.cos(x[2]), math.sin(x[2])
    u, v, r = x[3], x[4], x[5]
    f0, f1, f2 = tau[0] - d[0], tau[1] - d[1], tau[2] - d[2]
    a, b = minv, minvd
    return (c * u - s * v, s * u + c * v, r,
            a[0] * f0 + a[1] * f1 + a[2] * f2 - (b[0] * u + b[1] * v + b[2] * r),
            a[3] * f0 + a[4] * f1 + a[5] * f2 - (b[3] * u + b[4] * v + b[5] * r),
            a[6] * f0 + a[7] * f1 + a[8] * f2 - (b[6] * u + b[7] * v + b[8] * r))


#: :attr:`HullTerms.constants` of no hull terms: the paper's plant alone.
NO_HULL = (0.0,) * 22
#: What a sea holds over a step (``(north, east)`` current, m/s; the environment's wrench,
#: body FRD, N, N, N m) where there is none.
NO_ENV = (0.0,) * 5


def _plant_stage(x, tau, d, minv, minvd, hull, env):
    """
    Return the plant's rates at ``x`` (floats): eqs. (1)-(2) with the sea's wrench, if any.

    ``hull`` is :attr:`HullTerms.constants` (:data:`NO_HULL`: none) and ``env`` what the
    sea holds over the step, ``(north, east, X, Y, N)``: the current's world velocity
    (m/s) and the environment's wrench tau_env (body FRD; N, N, N m).  With a hull the
    disturbance is ``d + d'`` (``M nu_dot + D nu + d + d' = tau``; :class:`HullTerms`).
    """
    if hull[0] != 0.0:
        e = _hull_wrench(x, env[0], env[1], hull)
        d = (d[0] + (e[0] - env[2]), d[1] + (e[1] - env[3]), d[2] + (e[2] - env[4]))
    return _plant_rhs(x, tau, d, minv, minvd)


def _plant_step(x, tau, d0, dm, d1, h, minv, minvd, hull, env):
    """
    One RK4 step of the plant on floats: ``x`` (6) at t to t + h, tau held (3).

    ``d0``, ``dm``, ``d1`` the disturbance at t, t + h/2 and t + h (3 each); ``hull`` and
    ``env`` as :func:`_plant_stage` (held over the step).  Returns the state as a tuple.
    """
    half = 0.5 * h
    k1 = _plant_stage(x, tau, d0, minv, minvd, hull, env)
    k2 = _plant_stage((x[0] + half * k1[0], x[1] + half * k1[1], x[2] + half * k1[2],
                       x[3] + half * k1[3], x[4] + half * k1[4], x[5] + half * k1[5]),
                      tau, dm, minv, minvd, hull, env)
    k3 = _plant_stage((x[0] + half * k2[0], x[1] + half * k2[1], x[2] + half * k2[2],
                       x[3] + half * k2[3], x[4] + half * k2[4], x[5] + half * k2[5]),
                      tau, dm, minv, minvd, hull, env)
    k4 = _plant_stage((x[0] + h * k3[0], x[1] + h * k3[1], x[2] + h * k3[2],
                       x[3] + h * k3[3], x[4] + h * k3[4], x[5] + h * k3[5]),
                      tau, d1, minv, minvd, hull, env)
    w = h / 6.0
    return (x[0] + w * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
            x[1] + w * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
            x[2] + w * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
            x[3] + w * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
            x[4] + w * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
            x[5] + w * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]))


def _plant_step_runs(x, tau, d, h, minv, minvd, hull, env):
    """
    Return :func:`_plant_step` of every run, (6, N).

    ``x`` (6, N), ``tau`` (3, N), ``d`` (3 stage times, 3, N) and ``env`` (5, N) a column
    per run, the rest shared.  A loop over the runs, for numba to compile
    (:mod:`marine_dp.core.compiled`); the inputs are not modified.
    """
    out = np.empty_like(x)
    for j in range(x.shape[1]):
        y = _plant_step((x[0, j], x[1, j], x[2, j], x[3, j], x[4, j], x[5, j]),
                        (tau[0, j], tau[1, j], tau[2, j]),
                        (d[0, 0, j], d[0, 1, j], d[0, 2, j]),
                        (d[1, 0, j], d[1, 1, j], d[1, 2, j]),
                        (d[2, 0, j], d[2, 1, j], d[2, 2, j]),
                        h, minv, minvd, hull,
                        (env[0, j], env[1, j], env[2, j], env[3, j], env[4, j]))
        for i in range(6):
            out[i, j] = y[i]
    return out


def _plant_rk4(x, t, h, tau, params, disturbance, held=None):
    """
    One RK4 step of the plant (:func:`_plant_step`) of one run, d(t) at the stage times.

    ``held``, if given, is ``(hull, env)`` of what the paper's model leaves out (Coriolis,
    quadratic damping, current, the environment held over the step; ``Sea.begin_step``),
    added to d at every stage: ``M nu_dot + D nu + d + d' = tau``.
    """
    dist = disturbance.values if disturbance is not None else (lambda _t: (0.0, 0.0, 0.0))
    d0, dm, d1 = dist(t), dist(t + 0.5 * h), dist(t + h)
    hull, env = (NO_HULL, NO_ENV) if held is None else held
    return _plant_step(x, tau, d0, dm, d1, h, params.M_inv_rows, params.M_inv_D_rows, hull,
                       env)


def _hull_wrench(x, cn, ce, k):
    """
    Return ``d'`` of :class:`HullTerms` without tau_env (floats; body FRD, N, N, N m).

    ``x`` the state (6), ``(cn, ce)`` the current's world velocity (m/s, north and east),
    ``k`` :attr:`HullTerms.constants`.  Compiled for a batch as :func:`_plant_rhs` is.
    """
    (_, coriolis, D0, D1, D3, D4, D6, D7, qu, qv, qr, m, xg, a11, a22, a23,
     ma0, ma1, ma3, ma4, ma6, ma7) = k
    c, s = math.cos(x[2]), math.sin(x[2])
    u, v, r = x[3], x[4], x[5]
    uc = c * cn + s * ce
    vc = -s * cn + c * ce
    ur, vr = u - uc, v - vc
    out0 = -(D0 * uc + D1 * vc) + qu * abs(ur) * ur
    out1 = -(D3 * uc + D4 * vc) + qv * abs(vr) * vr
    out2 = -(D6 * uc + D7 * vc) + qr * abs(r) * r
    if coriolis != 0.0:
        # C_RB(nu) nu
        out0 += -m * (xg * r + v) * r
        out1 += m * u * r
        out2 += m * (xg * r + v) * u - m * u * v
        # C_A(nu_r) nu_r
        out0 += -(a22 * vr + a23 * r) * r
        out1 += a11 * ur * r
        out2 += (a22 * vr + a23 * r) * ur - a11 * ur * vr
        # -M_A nu_c_dot, nu_c_dot = r [v_c, -u_c, 0]
        dc0, dc1 = r * vc, -r * uc
        out0 -= ma0 * dc0 + ma1 * dc1
        out1 -= ma3 * dc0 + ma4 * dc1
        out2 -= ma6 * dc0 + ma7 * dc1
    return out0, out1, out2


class HullTerms:
    """
    Fossen's 3-DOF terms that the paper's ``M nu_dot + D nu`` leaves out, and the current.

    With ``nu_r = nu - nu_c`` (body FRD; the current is irrotational, held over a step),
    the plant is Fossen (2021) eq. (6.103) in 3 DOF::

        M_RB nu_dot + M_A nu_r_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D nu_r
            + D_q(nu_r) nu_r = tau + tau_env

    which is the paper's ``M nu_dot + D nu + d' = tau`` with ``M = M_RB + M_A`` and
    ``d' = C_RB(nu) nu + C_A(nu_r) nu_r + D_q(nu_r) nu_r - D nu_c - M_A nu_c_dot - tau_env``
    (:meth:`wrench`), ``nu_c_dot = r [v_c, -u_c, 0]`` for a current fixed in the world.

    Parameters
    ----------
    params : VesselParameters
        M (with added mass) and D.
    rigid_body : (float, float, float) or None
        ``(m, x_g, I_z)`` (kg, m, kg m^2): then ``M_RB`` (Fossen eq. 6.7 in 3 DOF) and
        ``M_A = M - M_RB`` give ``C_RB(nu)`` and ``C_A(nu_r)`` (eqs. 6.43, 6.50); None:
        no Coriolis terms (a DP model that gives only the total M).
    quadratic : (float, float, float)
        ``[X_|u|u, Y_|v|v, N_|r|r]`` as positive magnitudes: ``D_q(nu_r) nu_r =
        [X |u_r| u_r, Y |v_r| v_r, N |r| r]`` (N, N, N m).

    Attributes
    ----------
    constants : tuple of 22 floats
        What :func:`_hull_wrench` reads: 1 (a hull), 1 or 0 (Coriolis terms or none), the
        entries 0, 1, 3, 4, 6, 7 of D (row-major), the three quadratic magnitudes, m,
        x_g, the added masses ``X_u_dot, Y_v_dot, Y_r_dot`` as ``M_A[0, 0], M_A[1, 1],
        M_A[1, 2]``, and the entries 0, 1, 3, 4, 6, 7 of M_A.

    Raises
    ------
    ConfigError
        ``rigid_body`` with a non-positive mass or inertia, or an ``M_A = M - M_RB`` that
        is not positive semidefinite (a rigid body heavier than M).

    """

    def __init__(self, params, rigid_body=None, quadratic=(0.0, 0.0, 0.0)):
        self.coriolis = rigid_body is not None
        self.m = self.xg = self.iz = 0.0
        self.a11 = self.a22 = self.a23 = 0.0
        if self.coriolis:
            m, xg, iz = (float(v) for v in rigid_body)
            if not (m > 0.0 and iz > 0.0 and math.isfinite(xg)):
                raise ConfigError('rigid_body', f'must be [m > 0, x_g, I_z > 0], got '
                                                f'{list(rigid_body)}')
            M_RB = np.array([[m, 0.0, 0.0], [0.0, m, m * xg], [0.0, m * xg, iz]])
            M_A = params.M - M_RB
            smallest = float(np.linalg.eigvalsh(M_A).min())
            if smallest < -1e-9 * max(1.0, abs(params.M).max()):
                raise ConfigError('rigid_body', 'leaves mass_matrix - M_RB (the added mass) '
                                                'with a negative eigenvalue '
                                                f'({smallest:.6g}): M and the rigid body '
                                                'disagree')
            self.m, self.xg, self.iz = m, xg, iz
            self.a11, self.a22, self.a23 = M_A[0, 0], M_A[1, 1], M_A[1, 2]
            self.M_A = M_A
        else:
            self.M_A = np.zeros((3, 3))
        q = np.asarray(quadratic, float)
        if q.shape != (3,) or not np.all(q >= 0.0):
            raise ConfigError('quadratic_damping', f'must be 3 magnitudes >= 0, got {list(q)}')
        self.qu, self.qv, self.qr = (float(v) for v in q)
        D, ma = params.D.ravel(), self.M_A.ravel()
        self.constants = tuple(float(v) for v in (
            1.0, 1.0 if self.coriolis else 0.0, D[0], D[1], D[3], D[4], D[6], D[7],
            self.qu, self.qv, self.qr, self.m, self.xg, self.a11, self.a22, self.a23,
            ma[0], ma[1], ma[3], ma[4], ma[6], ma[7]))

    def wrench(self, x, current_ne):
        """
        Return ``d'`` of the class docstring without tau_env, body FRD (N, N, N m).

        ``x`` the state (6 floats), ``current_ne`` the current's world velocity
        ``(north, east)`` (m/s); :func:`_hull_wrench` on :attr:`constants`.
        """
        return _hull_wrench(x, float(current_ne[0]), float(current_ne[1]), self.constants)


def rk4_step(f, t, x, dt, *args, k1=None):
    """
    Advance ``x_dot = f(t, x, *args)`` by one classical Runge-Kutta step.

    Inputs in ``args`` are held constant over the step (zero-order hold).

    Parameters
    ----------
    f : callable
        ``f(t, x, *args) -> x_dot``.
    t : float
        Time at the start of the step, s.
    x : numpy.ndarray
        State at ``t``.  Not modified.
    dt : float
        Step, s.
    k1 : numpy.ndarray, optional
        ``f(t, x, *args)`` if the caller has it already (a run that records the rates of
        each sample): the step is then the same, one evaluation fewer.

    Returns
    -------
    numpy.ndarray
        State at ``t + dt``.

    """
    half = 0.5 * dt
    if k1 is None:
        k1 = f(t, x, *args)
    k2 = f(t + half, x + half * k1, *args)
    k3 = f(t + half, x + half * k2, *args)
    k4 = f(t + dt, x + dt * k3, *args)
    return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


class VesselSimulator:
    """
    Integrate the vessel with RK4 and a zero-order-hold wrench.

    Used as is by the offline closed loop and by the ``vessel_sim`` node, so both
    produce the same trajectory bit for bit.

    Parameters
    ----------
    params : VesselParameters
    eta0, nu0 : array_like, shape (3,)
        Initial NED pose (m, m, rad) and FRD velocity (m/s, m/s, rad/s).
    disturbance : Disturbance
        Body-frame disturbance ``d(t)``.
    dt : float
        Integration step, s (> 0).
    t0 : float
        Initial time, s.

    """

    def __init__(self, params, eta0, nu0, disturbance, dt, t0=0.0, sea=None):
        if not dt > 0.0 or not math.isfinite(dt):
            raise ConfigError('integration_step',
                              f'must be a positive number of seconds, got {dt}')
        self.params = params
        self.disturbance = disturbance
        self.sea = sea
        self.applied = [0.0, 0.0, 0.0]  # the wrench of the last integration step
        self.dt = float(dt)
        self.t = float(t0)
        self.x = np.concatenate([np.asarray(eta0, float), np.asarray(nu0, float)])
        require_finite('initial_eta', self.x[:3])
        require_finite('initial_nu', self.x[3:])
        if sea is not None:
            sea.begin_step(self.t, self.x.tolist(), self.dt)  # the sea at the start

    @property
    def eta(self):
        """NED pose [m, m, rad], shape (3,)."""
        return self.x[:3]

    @property
    def nu(self):
        """FRD body velocity [m/s, m/s, rad/s], shape (3,)."""
        return self.x[3:]

    def advance(self, tau, duration, actuators=None):
        """
        Integrate over ``duration`` seconds holding ``tau``; return the new state.

        ``duration`` is split into ``round(duration / dt)`` equal RK4 steps (at least one).
        ``actuators``, if given (``ThrusterDynamics``), replaces ``tau``: its
        ``step(t, h)`` gives the wrench of each integration step, held over it.
        """
        n = max(1, int(round(duration / self.dt)))
        h = duration / n
        tau = [float(v) for v in tau]
        x, t0 = self.x.tolist(), self.t
        sea = self.sea
        for i in range(n):
            if actuators is not None:
                tau = list(actuators.step(t0 + i * h, h))
            held = None if sea is None else sea.begin_step(t0 + i * h, x, h)
            x = _plant_rk4(x, t0 + i * h, h, tau, self.params, self.disturbance, held)
        self.applied = tau
        self.x = np.array(x)
        self.t = t0 + duration
        return self.x

    def lumped_disturbance(self, t=None):
        """
        Return the disturbance as the paper's model sees it, body FRD (N, N, N m).

        ``d(t)`` plus, with a sea, everything ``M nu_dot + D nu`` leaves out at the current
        state (Coriolis, quadratic damping, current, wind, wave drift): what an adaptive
        law that assumes the paper's model has to estimate.
        """
        t = self.t if t is None else t
        d = self.disturbance.values(t) if self.disturbance is not None else [0.0, 0.0, 0.0]
        if self.sea is None:
            return np.array(d)
        e = self.sea.extra_now(self.x.tolist())
        return np.array([d[0] + e[0], d[1] + e[1], d[2] + e[2]])


class Disturbance:
    """
    Body-frame disturbance wrench ``d(t)`` of eq. (2): bias plus sums of sinusoids.

    ``d_i(t) = bias_i + sum_k amplitude[k, i] * sin(frequency[k, i] * t + phase[k, i])``
    for each DOF ``i`` in (surge, sway, yaw); N, N, N m.

    Parameters
    ----------
    bias : array_like, shape (3,)
        Constant part (N, N, N m).
    amplitude, frequency, phase : array_like, shape (n, 3)
        One row per sinusoidal component: amplitude (N, N, N m), angular frequency
        (rad/s) and phase (rad) per DOF.

    """

    def __init__(self, bias=(0.0, 0.0, 0.0), amplitude=(), frequency=(), phase=()):
        self.bias = _vector3('disturbance.bias', bias)
        self.amplitude = _components('disturbance.amplitude', amplitude)
        n = self.amplitude.shape[0]
        self.frequency = _components('disturbance.frequency', frequency, n)
        self.phase = _components('disturbance.phase', phase, n)

        self._bias = [float(b) for b in self.bias]
        # Non-zero terms as (dof, amplitude, frequency, phase), for the plain-float path.
        self._terms = [(i, float(self.amplitude[k, i]), float(self.frequency[k, i]),
                        float(self.phase[k, i]))
                       for k in range(n) for i in range(3) if self.amplitude[k, i] != 0.0]

    def values(self, t):
        """Return ``d(t)`` as a list of three floats (N, N, N m), body frame (FRD)."""
        return _disturbance_values(self._bias, self._terms, t, math.sin)

    def __call__(self, t):
        """Return ``d(t)``, shape (3,), in the body frame (FRD)."""
        return np.array(self.values(t))


def _disturbance_values(bias, terms, t, sin):
    """``d_i = bias_i + sum a sin(w t + p)`` over ``terms`` (dof, a, w, p): floats or arrays."""
    out = list(bias)
    for i, a, w, p in terms:
        out[i] = out[i] + a * sin(w * t + p)
    return out


class BatchDisturbance:
    """
    The disturbances of a batch of runs, ``values(t)`` three arrays (one entry per run).

    The terms of every run, in the single run's order: a run without a term has amplitude
    0 there (adding an exact zero leaves its sum unchanged).  Where every run has the same
    ``d(t)``, as in all of the suite's batches, ``values(t)`` is the single run's three
    floats, which the batch gives every run.
    """

    def __init__(self, disturbances):
        n = len(disturbances)
        first = disturbances[0]
        self.shared = all(d._bias == first._bias and d._terms == first._terms
                          for d in disturbances[1:])
        if self.shared:
            self.bias, self.terms, self._sin = first._bias, first._terms, math.sin
            return
        self._sin = np.sin
        self.bias = [np.array([d._bias[i] for d in disturbances]) for i in range(3)]
        keys = []
        for d in disturbances:
            for k in range(d.amplitude.shape[0]):
                for i in range(3):
                    if d.amplitude[k, i] != 0.0 and (k, i) not in keys:
                        keys.append((k, i))
        keys.sort()
        self.terms = []
        for k, i in keys:
            a, w, p = np.zeros(n), np.zeros(n), np.zeros(n)
            for j, d in enumerate(disturbances):
                if k < d.amplitude.shape[0]:
                    a[j], w[j], p[j] = d.amplitude[k, i], d.frequency[k, i], d.phase[k, i]
            self.terms.append((i, a, w, p))

    def values(self, t):
        """Return ``d(t)`` of every run as three arrays (N, N, N m; or floats), body frame."""
        return _disturbance_values(self.bias, self.terms, t, self._sin)


def make_disturbance(kind, bias=(0.0, 0.0, 0.0), amplitude=(), frequency=(), phase=()):
    """
    Build a Disturbance by type name.

    Parameters
    ----------
    kind : str
        ``'none'``; ``'constant'`` (``bias`` only); ``'sinusoids'`` (bias plus the
        components, flat lists of length 3n, component-major: ``[a_surge_1,
        a_sway_1, a_yaw_1, a_surge_2, ...]``); ``'paper'`` (``[sin t, sin t, sin t]``
        of Section 5).
    bias : array_like, shape (3,)
        Constant part (N, N, N m).
    amplitude, frequency, phase : array_like, shape (3 n,)
        Components: amplitude (N, N, N m), angular frequency (rad/s), phase (rad).

    """
    if kind == 'none':
        return Disturbance()
    if kind == 'constant':
        return Disturbance(bias=bias)
    if kind == 'sinusoids':
        return Disturbance(bias, amplitude, frequency, phase)
    if kind == 'paper':
        return Disturbance(amplitude=[1.0] * 3, frequency=[1.0] * 3, phase=[0.0] * 3)
    raise ConfigError('disturbance.type', f'{kind!r} is not one of {DISTURBANCE_TYPES}')


def _vector3(name, value):
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ConfigError(name, f'must have 3 entries, got {arr.size}')
    require_finite(name, arr)
    return arr


def _components(name, value, n=None):
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.size % 3:
        raise ConfigError(name, f'must have a multiple of 3 entries (one per DOF), got {arr.size}')
    arr = arr.reshape(-1, 3)
    if n is not None and arr.shape[0] != n:
        raise ConfigError(
            name, f'must have {3 * n} entries to match disturbance.amplitude, got {arr.size}')
    require_finite(name, arr)
    return arr
