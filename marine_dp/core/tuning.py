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
One tuning method for every DP controller of the package: pole placement per DOF.

ROS-free.  From a vessel's M and D (kg, kg m, kg m^2; N s/m, N s, N m s) and, per DOF, a
closed-loop natural period T_n (s) and damping ratio zeta, Fossen's (2021) DP pole
placement (PythonVehicleSimulator's ``DPpolePlacement``) gives the PID::

    omega = 2 pi / T_n,  K_p = M_ii omega^2,  K_d = 2 zeta omega M_ii - D_ii,
    K_i = r omega K_p   (r = integral_ratio, Fossen's 1/10).

The paper's law is tuned to the same linear closed loop.  In station keeping, at small
errors and heading changes (J ~ I, Y_d = 0, Cos(z2) ~ 1), eqs. (7), (8) and (24) give
``z2 = nu + K1 z1`` and ``tau = -K2 z2 - z1 + d_hat``; with h = 1 the weights D_1 of
eq. (27) integrate z2, ``d_hat_i ~ -g_i int z2_i dt`` with ``g_i = Lambda_i sum_j
psi_l_j`` (the output gain Lambda of :mod:`~marine_dp.core.controller`).  Since
``int nu dt ~ z1``::

    tau ~ -K2 nu - (K2 K1 + 1 + g) z1 - g K1 int z1 dt,

a PID with ``K_d = K2``, ``K_p = K2 K1 + 1 + g`` and ``K_i = g K1``.  So ``K2 = K_d`` and
g is a root of ``g^2 - (K_p - 1) g + K_d K_i = 0`` (real when ``(K_p - 1)^2 >= 4 K_d K_i``;
Fossen's r = 1/10 gives that for zeta up to about 1.25): the smaller, so that the fixed
part of the law carries most of the stiffness and the adaptive weights the integral.
The unadapted law (``backstepping``) takes the same K_p and K_d (``K1 = (K_p - 1) / K_d``)
and has no integral.  docs/tuning.md says the method and its limits.
"""

import math

import numpy as np

from marine_dp.core.errors import ConfigError

#: The DOF names in messages.
_DOF = ('surge', 'sway', 'yaw')


def _per_dof(name, value, positive=True):
    a = np.array(value, dtype=float).reshape(-1)
    if a.size == 1:
        a = np.repeat(a, 3)
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise ConfigError(name, f'must be one or three finite numbers, got {list(value)}')
    if positive and not np.all(a > 0.0):
        raise ConfigError(name, f'must be > 0, got {a.tolist()}')
    return a


class PIDTuning:
    """
    The PID of a pole placement, per DOF (arrays of shape (3,)).

    Attributes
    ----------
    omega : numpy.ndarray
        Natural frequency (rad/s).
    kp, ki, kd : numpy.ndarray
        N/m, N/(m s), N s/m (surge, sway); N m/rad, N m/(rad s), N m s/rad (yaw).

    """

    def __init__(self, omega, kp, ki, kd):
        self.omega, self.kp, self.ki, self.kd = omega, kp, ki, kd


def pole_placement(M, D, natural_period, damping=1.0, integral_ratio=0.1):
    """
    Return the :class:`PIDTuning` of Fossen's DP pole placement.

    Parameters
    ----------
    M, D : array_like, shape (3, 3) or (9,)
        Mass (rigid body and added) and linear damping matrices of the vessel.
    natural_period : float or array_like, shape (3,)
        T_n per DOF (s).
    damping : float or array_like, shape (3,)
        zeta per DOF.
    integral_ratio : float
        r in ``K_i = r omega K_p`` (> 0).

    Raises
    ------
    ConfigError
        A choice out of range, or a period so long that ``K_d = 2 zeta omega M_ii - D_ii``
        is not positive (the hull's own damping is already more than the closed loop's).

    """
    M = np.asarray(M, float).reshape(3, 3)
    D = np.asarray(D, float).reshape(3, 3)
    T = _per_dof('natural_period', natural_period)
    zeta = _per_dof('damping', damping)
    if not (math.isfinite(integral_ratio) and integral_ratio > 0.0):
        raise ConfigError('integral_ratio', f'must be > 0, got {integral_ratio}')
    omega = 2.0 * math.pi / T
    m, d = np.diag(M), np.diag(D)
    kp = m * omega ** 2
    kd = 2.0 * zeta * omega * m - d
    for i in range(3):
        if not kd[i] > 0.0:
            raise ConfigError('natural_period', f'{T[i]} s in {_DOF[i]} leaves K_d = 2 zeta '
                                                f'omega M_ii - D_ii = {kd[i]:.4g} <= 0: the '
                                                'hull damps more than that; take a shorter '
                                                'period or more damping')
    return PIDTuning(omega, kp, integral_ratio * omega * kp, kd)


class LawTuning:
    """
    The paper's law at the PID's linear closed loop (see the module docstring).

    Attributes
    ----------
    k1, k2, output_gain, psi, psi_l : numpy.ndarray, shape (3,)
    g : numpy.ndarray, shape (3,)
        The integral's gain on z2 (N per m of ``int z2``), ``Lambda_i sum_j psi_l_j``.
    harmonics : int

    """

    def __init__(self, k1, k2, g, psi, psi_l):
        self.k1, self.k2, self.g = k1, k2, g
        self.psi, self.psi_l = psi, psi_l
        self.harmonics = 1
        self.output_gain = g / psi_l.sum()


def law_from_pid(pid, psi=1.0, psi_l=1.0):
    """
    Return the :class:`LawTuning` whose linearisation is ``pid``.

    Raises
    ------
    ConfigError
        Where ``(K_p - 1)^2 < 4 K_d K_i``: no K1, g match the PID (less integral or less
        damping does).

    """
    psi = _per_dof('psi', psi)
    psi_l = _per_dof('psi_l', psi_l)
    b = pid.kp - 1.0
    disc = b * b - 4.0 * pid.kd * pid.ki
    for i in range(3):
        if not (b[i] > 0.0 and disc[i] >= 0.0):
            raise ConfigError('integral_ratio', f'the law cannot match the PID in {_DOF[i]}: '
                                                '(K_p - 1)^2 < 4 K_d K_i; take a smaller '
                                                'integral_ratio or less damping')
    g = 0.5 * (b - np.sqrt(disc))
    return LawTuning(pid.ki / g, pid.kd.copy(), g, psi, psi_l)


def backstepping_from_pid(pid):
    """Return ``(K1, K2)`` of the unadapted law with the PID's K_p and K_d (no integral)."""
    return (pid.kp - 1.0) / pid.kd, pid.kd.copy()


def thruster_reach(thrusters, sides=16):
    """
    Return the largest |tau_i| the thrusters give in each DOF alone (N, N, N m), shape (3,).

    A linear programme per DOF and sign (scipy's HiGHS): maximise tau_i with the other two
    DOFs zero, each fixed thruster within ``[f_min, f_max]``, an azimuth's force within the
    ``sides``-gon inscribed in its circle (as the allocator bounds it).  The smaller of the
    two signs: what the supervisor's symmetric ``max_wrench`` may be.
    """
    from scipy.optimize import linprog
    from marine_dp.core.allocation import configuration_matrix
    if not thrusters:
        raise ConfigError('thrusters.names', 'the vessel file has no thrusters to tune for')
    B = configuration_matrix(thrusters)
    n = B.shape[1]
    bounds, rows, rhs = [], [], []
    col = 0
    for t in thrusters:
        if t.kind == 'azimuth':
            bounds += [(None, None), (None, None)]
            for k in range(sides):
                a = 2.0 * math.pi * k / sides
                row = np.zeros(n)
                row[col], row[col + 1] = math.cos(a), math.sin(a)
                rows.append(row)
                rhs.append(t.f_max * math.cos(math.pi / sides))
        else:
            bounds.append((t.f_min, t.f_max))
        col += t.width
    out = np.empty(3)
    for i in range(3):
        reach = []
        for sign in (1.0, -1.0):
            others = [j for j in range(3) if j != i]
            res = linprog(-sign * B[i], A_ub=np.array(rows) if rows else None,
                          b_ub=np.array(rhs) if rhs else None, A_eq=B[others],
                          b_eq=np.zeros(2), bounds=bounds, method='highs')
            if not res.success:
                raise ConfigError('thrusters', f'no thrust in {_DOF[i]} alone ({res.message})')
            reach.append(sign * float(B[i] @ res.x))
        out[i] = min(reach)
    return out


def _rounded(params):
    """Return ``params`` with every float to 6 significant digits (a file a person reads)."""
    def r(v):
        return float(f'{v:.6g}') if isinstance(v, float) else v
    return {k: [r(x) for x in v] if isinstance(v, list) else r(v) for k, v in params.items()}


def tune(vessel, natural_period, damping=1.0, integral_ratio=0.1, theta_rate=0.01,
         control_period=0.02):
    """
    Return the ``dp_controller`` parameters of the three controllers, by one method.

    Parameters
    ----------
    vessel : dict
        Validated ``vessel_sim`` parameters of a vessel file (its M, D, thrusters and
        ``length_overall``).
    natural_period, damping, integral_ratio
        See :func:`pole_placement`.
    theta_rate : float
        How fast the law's parameter estimate may move: the share of each nominal entry
        per second at a regressor entry of 0.1 (m/s or m/s^2) and z2 = 0.01 m/s.
    control_period : float
        The controller's period (s), written as it is (at most 0.02).

    Returns
    -------
    dict
        ``{'paper': params, 'backstepping': params, 'pid': params, 'notes': {...}}``;
        each ``params`` is a whole ``{dotted_name: value}`` of ``dp_controller`` (the
        baselines carry the law's required gains too, unused by them).

    """
    from marine_dp.core.assembly import layout_from_params
    from marine_dp.core.baselines import theta_of_model
    if not (math.isfinite(theta_rate) and theta_rate > 0.0):
        raise ConfigError('theta_rate', f'must be > 0, got {theta_rate}')
    if not (math.isfinite(control_period) and 0.0 < control_period <= 0.02):
        raise ConfigError('control_period', f'must be in (0, 0.02] s, got {control_period}')
    M = np.asarray(vessel['mass_matrix'], float).reshape(3, 3)
    D = np.asarray(vessel['damping_matrix'], float).reshape(3, 3)
    pid = pole_placement(M, D, natural_period, damping, integral_ratio)
    law = law_from_pid(pid)
    reach = thruster_reach(layout_from_params(vessel))
    theta0 = [float(v) for v in theta_of_model(M, D)]
    scale = np.maximum(np.abs(theta0), 1e-3 * max(abs(v) for v in theta0))
    # e-modification: d_hat_i's bound 3 h Lambda_i / nu (controller.evaluate_law) at least
    # the thrusters' reach in every DOF.
    e_mod = float(np.min(law.g / reach))
    # theta_hat_dot = -Gamma Y_d^T z2: at Y_d = 0.1 and z2 = 0.01 the rate is Gamma 1e-3.
    # The e-modification's leak on theta_hat, nu |z2| Gamma, shares nu with the weights':
    # Gamma is capped so that one Euler step of it at |z2| = 1 m/s takes at most a quarter.
    gamma = np.minimum(theta_rate * scale / 1e-3, 0.25 / (e_mod * control_period))
    length = float(vessel['length_overall'])
    safety = {'safety.max_wrench': reach.tolist(),
              'safety.max_tracking_error': [0.5 * length, 0.5 * length, 1.0],
              'safety.max_parameter_estimate': 10.0 * float(np.max(np.abs(theta0))),
              'safety.max_fourier_weight': 10.0 * float(np.max(reach))}
    paper = {'controller.type': 'paper', 'control_period': float(control_period),
             'k1': law.k1.tolist(), 'k2': law.k2.tolist(), 'gamma': gamma.tolist(),
             'psi': law.psi.tolist(), 'psi_l': law.psi_l.tolist(), 'harmonics': law.harmonics,
             'adaptation.output_gain': law.output_gain.tolist(),
             'adaptation.e_modification': e_mod, 'theta0': theta0, **safety}
    k1b, k2b = backstepping_from_pid(pid)
    backstepping = {**paper, 'controller.type': 'backstepping', 'k1': k1b.tolist(),
                    'k2': k2b.tolist(), 'harmonics': 0}
    pid_params = {**paper, 'controller.type': 'pid', 'harmonics': 0, 'pid.kp': pid.kp.tolist(),
                  'pid.ki': pid.ki.tolist(), 'pid.kd': pid.kd.tolist(),
                  # the integral may carry the thrusters' whole reach, no more
                  'pid.integral_limit': (reach / pid.ki).tolist()}
    paper, backstepping, pid_params = (_rounded(p) for p in (paper, backstepping, pid_params))
    notes = {'omega': pid.omega.tolist(), 'integral_gain_on_z2': law.g.tolist(),
             'reach': reach.tolist()}
    return {'paper': paper, 'backstepping': backstepping, 'pid': pid_params, 'notes': notes}
