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
    Eqs. (1)-(2) on plain floats (lists of 6, 3, 3): the one formula of the plant.

    A batch of runs (core/batch.py) passes arrays, one entry per run, for the floats.
    """
    psi = x[2]
    if isinstance(psi, float):
        c, s = math.cos(psi), math.sin(psi)
    else:
        c, s = np.cos(psi), np.sin(psi)
    u, v, r = x[3], x[4], x[5]
    f0, f1, f2 = tau[0] - d[0], tau[1] - d[1], tau[2] - d[2]
    a, b = minv, minvd
    return [c * u - s * v, s * u + c * v, r,
            a[0] * f0 + a[1] * f1 + a[2] * f2 - (b[0] * u + b[1] * v + b[2] * r),
            a[3] * f0 + a[4] * f1 + a[5] * f2 - (b[3] * u + b[4] * v + b[5] * r),
            a[6] * f0 + a[7] * f1 + a[8] * f2 - (b[6] * u + b[7] * v + b[8] * r)]


def _plant_rk4(x, t, h, tau, params, disturbance, extra=None):
    """
    One RK4 step of the plant on plain floats, tau held, d(t) at the stage times.

    ``extra(x)``, if given, is the wrench of what the paper's model leaves out (Coriolis,
    quadratic damping, current, the environment held over the step; see ``Sea``), added
    to d at every stage: ``M nu_dot + D nu + d + extra = tau``.
    """
    minv, minvd = params.M_inv_rows, params.M_inv_D_rows
    dist = disturbance.values if disturbance is not None else (lambda _t: (0.0, 0.0, 0.0))
    half = 0.5 * h
    d0, dm, d1 = dist(t), dist(t + half), dist(t + h)
    if extra is None:
        k1 = _plant_rhs(x, tau, d0, minv, minvd)
        k2 = _plant_rhs([xi + half * ki for xi, ki in zip(x, k1)], tau, dm, minv, minvd)
        k3 = _plant_rhs([xi + half * ki for xi, ki in zip(x, k2)], tau, dm, minv, minvd)
        k4 = _plant_rhs([xi + h * ki for xi, ki in zip(x, k3)], tau, d1, minv, minvd)
    else:
        def rhs(xs, d):
            e = extra(xs)
            return _plant_rhs(xs, tau, (d[0] + e[0], d[1] + e[1], d[2] + e[2]), minv, minvd)
        k1 = rhs(x, d0)
        k2 = rhs([xi + half * ki for xi, ki in zip(x, k1)], dm)
        k3 = rhs([xi + half * ki for xi, ki in zip(x, k2)], dm)
        k4 = rhs([xi + h * ki for xi, ki in zip(x, k3)], d1)
    w = h / 6.0
    return [xi + w * (a + 2.0 * (b + c) + e) for xi, a, b, c, e in zip(x, k1, k2, k3, k4)]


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
        self.D = tuple(float(v) for v in params.D.ravel())
        self._ma = tuple(float(v) for v in self.M_A.ravel())

    def wrench(self, x, current_ne, cos=math.cos, sin=math.sin, fabs=abs):
        """
        Return ``d'`` of the class docstring without tau_env, body FRD (N, N, N m).

        ``x`` the state (6 floats), ``current_ne`` the current's world velocity
        ``(north, east)`` (m/s).  A batch of runs passes arrays, one entry per run, with
        ``cos``, ``sin`` and ``fabs`` of numpy.
        """
        c, s = cos(x[2]), sin(x[2])
        u, v, r = x[3], x[4], x[5]
        uc = c * current_ne[0] + s * current_ne[1]
        vc = -s * current_ne[0] + c * current_ne[1]
        ur, vr = u - uc, v - vc
        D = self.D
        out0 = -(D[0] * uc + D[1] * vc) + self.qu * fabs(ur) * ur
        out1 = -(D[3] * uc + D[4] * vc) + self.qv * fabs(vr) * vr
        out2 = -(D[6] * uc + D[7] * vc) + self.qr * fabs(r) * r
        if self.coriolis:
            m, xg = self.m, self.xg
            # C_RB(nu) nu
            out0 += -m * (xg * r + v) * r
            out1 += m * u * r
            out2 += m * (xg * r + v) * u - m * u * v
            # C_A(nu_r) nu_r
            a11, a22, a23 = self.a11, self.a22, self.a23
            out0 += -(a22 * vr + a23 * r) * r
            out1 += a11 * ur * r
            out2 += (a22 * vr + a23 * r) * ur - a11 * ur * vr
            # -M_A nu_c_dot, nu_c_dot = r [v_c, -u_c, 0]
            ma = self._ma
            dc0, dc1 = r * vc, -r * uc
            out0 -= ma[0] * dc0 + ma[1] * dc1
            out1 -= ma[3] * dc0 + ma[4] * dc1
            out2 -= ma[6] * dc0 + ma[7] * dc1
        return out0, out1, out2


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
            extra = None if sea is None else sea.begin_step(t0 + i * h, x, h)
            x = _plant_rk4(x, t0 + i * h, h, tau, self.params, self.disturbance, extra)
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
    floats, which the plant adds to every run's arrays.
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
