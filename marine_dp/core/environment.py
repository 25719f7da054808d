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
The sea around the vessel: ocean current, wind and waves, seeded and ROS-free.

Every process here is driven by its own ``numpy.random.Generator`` seeded from
``environment.seed``, and advanced only at the simulator's integration steps (held over
an RK4 step), so a run is reproducible bit for bit and the offline loop and the
``vessel_sim`` node produce the same sea.

Conventions (NED world, FRD body, as the model):

* current: speed ``V_c`` (m/s) and the direction it flows **towards** ``beta_c`` (rad,
  from north, clockwise: the oceanographers' convention), both optionally a first-order
  Gauss-Markov process about their mean (Fossen 2021, Sec. 8.3); in the body frame
  ``nu_c = [V_c cos(beta_c - psi), V_c sin(beta_c - psi), 0]``.
* wind: mean speed ``V_w`` (m/s at 10 m) and the direction it comes **from** ``beta_w``
  (rad, the meteorologists' convention), gusts a first-order Gauss-Markov process on the
  speed.  Forces from Fossen's wind-coefficient form for ships (Fossen 2021, Sec. 10.1,
  eqs. 10.5-10.10; coefficient ranges from Isherwood's data as Fossen tabulates them):
  ``X = q C_X A_FW``, ``Y = q C_Y A_LW``, ``N = q C_N A_LW L_oa`` with
  ``q = rho_a V_rw^2 / 2``, ``C_X = -c_x cos(gamma)``, ``C_Y = c_y sin(gamma)``,
  ``C_N = c_n sin(2 gamma)``, ``gamma = -atan2(v_rw, u_rw)`` the angle of attack of the
  relative wind.
* waves: a JONSWAP spectrum (DNV-RP-C205 form, Sec. 3.5.5) of significant height ``Hs``
  (m), peak period ``Tp`` (s) and peak enhancement ``gamma``, from mean direction
  ``beta_wave`` (rad, comes from), optionally spread (cos^2s); realised as ``N`` harmonic
  components with seeded random phases and a random frequency in each band (no
  repetition period).  See :class:`Waves` for the motion and the drift.

The environmental wrench ``tau_env`` (body FRD) is returned per part; the plant takes
``d = -tau_env`` (the paper writes ``M nu_dot + D nu + d = tau``).
"""

import math

import numpy as np

from marine_dp.core.errors import ConfigError

G = 9.81          # m/s^2
RHO_AIR = 1.225   # kg/m^3
RHO_WATER = 1025.0  # kg/m^3
#: The largest JONSWAP gamma: the normalisation 1 - 0.287 ln(gamma) of :func:`jonswap`
#: holds for 1 to 7 (DNV); at 10 the realised Hs is 3.5 % low, above 32.6 it is negative.
GAMMA_MAX = 7.0


class GaussMarkov:
    """
    A first-order Gauss-Markov (Ornstein-Uhlenbeck) process, discretised exactly.

    ``x_dot = -(x - mean) / T + w``, stationary standard deviation ``sigma``; advanced by
    ``step(h)`` as ``x <- mean + (x - mean) e^{-h/T} + sigma sqrt(1 - e^{-2h/T}) n`` with
    ``n`` standard normal.  ``sigma = 0`` gives the constant ``mean``.
    """

    def __init__(self, mean, sigma, time_constant, rng, name):
        if not math.isfinite(mean):
            raise ConfigError(name, f'must be finite, got {mean}')
        if not sigma >= 0.0:
            raise ConfigError(f'{name}_sigma', f'must be >= 0, got {sigma}')
        if sigma > 0.0 and not time_constant > 0.0:
            raise ConfigError(f'{name}_time_constant', f'must be > 0, got {time_constant}')
        self.mean, self.sigma, self.T = float(mean), float(sigma), float(time_constant)
        self.value = self.mean
        self.rng = rng  # its own, or shared with the processes of one Current

    def step(self, h):
        """Advance by ``h`` seconds; return the new value."""
        if self.sigma > 0.0:
            a, g = gauss_markov_factors(self.sigma, self.T, h)
            self.value = gauss_markov_step(self.value, self.mean, a, g,
                                           self.rng.standard_normal())
        return self.value


def gauss_markov_factors(sigma, time_constant, h):
    """
    Return ``(a, g)`` of a Gauss-Markov step of ``h`` s (:class:`GaussMarkov`).

    ``a = e^{-h/T}``, ``g = sigma sqrt(1 - a^2)`` (the unit of ``sigma``); ``sigma > 0``,
    ``T > 0`` (s).
    """
    a = math.exp(-h / time_constant)
    return a, sigma * math.sqrt(1.0 - a * a)


def gauss_markov_step(value, mean, a, g, n):
    """
    Return ``mean + (value - mean) a + g n``: one exact step of :class:`GaussMarkov`.

    ``a``, ``g`` from :func:`gauss_markov_factors`, ``n`` standard normal; floats, or
    arrays of one shape for a batch of processes.
    """
    return mean + (value - mean) * a + g * n


class Current:
    """Ocean current: speed and direction (towards) about their means; see the module."""

    def __init__(self, speed, direction, speed_sigma, direction_sigma, time_constant, rng,
                 step=None):
        if not speed >= 0.0:
            raise ConfigError('current.speed', f'must be >= 0 and finite, got {speed}')
        self.speed = GaussMarkov(speed, speed_sigma, time_constant, rng, 'current.speed')
        self.direction = GaussMarkov(direction, direction_sigma, time_constant, rng,
                                     'current.direction')
        self.step_at = step  # (t, speed, direction): a step change of the mean and value

    def change(self, t):
        """Apply the step change of the current if its time has come (once)."""
        if self.step_at is not None and t >= self.step_at[0] - 1e-12:
            _, speed, direction = self.step_at
            self.speed.mean = self.speed.value = float(speed)
            self.direction.mean = self.direction.value = float(direction)
            self.step_at = None

    def step(self, h):
        """Advance the slowly varying current by ``h`` s."""
        self.speed.step(h)
        self.direction.step(h)

    def world(self):
        """Return the current velocity ``[north, east]`` (m/s)."""
        return current_velocity(max(self.speed.value, 0.0), self.direction.value)


def current_velocity(speed, towards, cos=math.cos, sin=math.sin):
    """
    Return the current's world velocity ``[north, east]`` (m/s).

    ``speed`` (m/s, >= 0) and the direction it flows ``towards`` (rad, NED): floats, or
    arrays (N,) for a batch of runs with numpy's ``cos``, ``sin``.
    """
    return speed * cos(towards), speed * sin(towards)


class Wind:
    """Wind with Gauss-Markov gusts and Fossen's coefficient form; see the module."""

    def __init__(self, speed, direction_from, gust_sigma, gust_time_constant, coefficients,
                 frontal_area, lateral_area, length, rng):
        if not speed >= 0.0:
            raise ConfigError('wind.speed', f'must be >= 0 and finite, got {speed}')
        for key, value in (('wind.frontal_area', frontal_area),
                           ('wind.lateral_area', lateral_area), ('wind.length', length)):
            if not value >= 0.0:
                raise ConfigError(key, f'must be >= 0, got {value}')
        self.speed = GaussMarkov(speed, gust_sigma, gust_time_constant, rng, 'wind.gust')
        self.direction_from = float(direction_from)
        self.cx, self.cy, self.cn = (float(c) for c in coefficients)
        self.A_F, self.A_L, self.L = float(frontal_area), float(lateral_area), float(length)

    def step(self, h):
        """Advance the gusts by ``h`` s."""
        self.speed.step(h)

    def apparent(self, psi, u, v):
        """Return the apparent wind at heading ``psi`` and body velocity ``u, v``; see below."""
        return apparent_wind(max(self.speed.value, 0.0), self.direction_from, psi, u, v)

    def force(self, psi, u, v):
        """Return the wind wrench ``[X, Y, N]`` (N, N, N m), body FRD, at heading ``psi``."""
        a = self.apparent(psi, u, v)
        return wind_force(a, (self.cx, self.cy, self.cn), self.A_F, self.A_L, self.L)


def apparent_wind(speed, direction_from, psi, u, v, cos=math.cos, sin=math.sin):
    """
    Return the apparent wind: the air's velocity relative to the hull, body FRD.

    Parameters
    ----------
    speed : float
        True wind speed ``V_w`` (m/s).
    direction_from : float
        Where the wind comes from, ``beta_w`` (rad, NED, clockwise from north).
    psi : float
        Heading (rad, NED).
    u, v : float
        Body velocity over ground (m/s, FRD).
    cos, sin : callable
        ``math``'s; a batch of runs passes arrays of shape (N,), with numpy's.

    Returns
    -------
    tuple of float
        ``(-u_rw, -v_rw)`` (m/s, FRD): what an anemometer on the mast measures.

    """
    towards = direction_from + math.pi
    return (speed * cos(towards - psi) - u, speed * sin(towards - psi) - v)


def wind_force(apparent, coefficients, frontal_area, lateral_area, length, cos=math.cos,
               sin=math.sin, atan2=math.atan2):
    """
    Return Fossen's wind wrench of an apparent wind; see the module.

    Parameters
    ----------
    apparent : sequence of float, shape (2,)
        The air's velocity relative to the hull ``(-u_rw, -v_rw)`` (m/s, body FRD).
    coefficients : sequence of float, shape (3,)
        ``c_x, c_y, c_n``.
    frontal_area, lateral_area : float
        ``A_FW``, ``A_LW`` (m^2).
    length : float
        ``L_oa`` (m).
    cos, sin, atan2 : callable
        ``math``'s; a batch of runs passes arrays of shape (N,), with numpy's.

    Returns
    -------
    tuple of float
        ``[X, Y, N]`` (N, N, N m), body FRD: the force of the wind on the hull.

    """
    u_rw, v_rw = -apparent[0], -apparent[1]
    cx, cy, cn = coefficients
    q = 0.5 * RHO_AIR * (u_rw * u_rw + v_rw * v_rw)
    gamma = -atan2(v_rw, u_rw)
    return (-q * cx * cos(gamma) * frontal_area,
            q * cy * sin(gamma) * lateral_area,
            q * cn * sin(2.0 * gamma) * lateral_area * length)


def jonswap(omega, hs, tp, gamma):
    """
    Return the JONSWAP wave spectrum S(omega) (m^2 s/rad), DNV-RP-C205 eq. (3.5.5).

    ``S = A_gamma S_PM(omega) gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2))``
    with ``S_PM = 5/16 Hs^2 omega_p^4 omega^-5 exp(-5/4 (omega/omega_p)^-4)``,
    ``omega_p = 2 pi / Tp``, ``A_gamma = 1 - 0.287 ln(gamma)`` and ``sigma`` 0.07 below
    the peak, 0.09 above it.
    """
    omega = np.asarray(omega, float)
    wp = 2.0 * math.pi / tp
    with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
        pm = 5.0 / 16.0 * hs ** 2 * wp ** 4 * omega ** -5.0 * np.exp(-1.25 * (omega / wp) ** -4)
        sigma = np.where(omega <= wp, 0.07, 0.09)
        peak = gamma ** np.exp(-0.5 * ((omega - wp) / (sigma * wp)) ** 2)
        s = (1.0 - 0.287 * math.log(gamma)) * pm * peak
    return np.where(omega > 0.0, s, 0.0)


class Waves:
    """
    Long-crested or spread JONSWAP waves: elevation, first-order motion, drift force.

    Components ``i = 1..N`` have amplitude ``a_i = sqrt(2 S(omega_i) d_omega)``, a random
    frequency in the i-th of N equal bands over ``[0.5, 3] omega_p`` (or ``[0.4, 4]``),
    a direction drawn from the cos^2s spreading about the mean (or the mean itself), and a
    random phase.  At the vessel (the origin of the wave field; the vessel does not move
    far in DP):

    * elevation ``zeta(t) = sum_i a_i cos(omega_i t + phi_i)``;
    * first-order wave-frequency motion ``eta_WF`` (NED), superposed on the low-frequency
      pose (Fossen 2021, Sec. 10.2.3, the superposition principle): horizontal particle
      motion of deep-water waves, ``a_i`` along the wave direction, scaled by the
      long-wave RAO ``exp(-k_i L / 4)`` (k = omega^2 / g: the hull averages shorter waves
      out), and yaw ``a_i k_i sin(2 beta_rel) exp(-k_i L / 4) / 2``.  A simplification,
      not a hydrodynamic RAO: a DP controller must not chase this motion, which is all
      the tests use it for;
    * second-order drift force (Newman's approximation, Faltinsen 1990, Sec. 5.4):
      ``F_j(t) = rho g L [sum_i a_i sqrt(C_j(beta_i)) cos(omega_i t + phi_i)]^2`` with the
      drift coefficients ``C_x = c_dx cos(beta_rel)|cos(beta_rel)|``, ``C_y = c_dy sin``,
      ``C_n = c_dn sin(2 beta_rel)`` (signs applied outside the square): its mean is the
      mean drift ``rho g L sum_i a_i^2 C_j / 2`` and it varies slowly.
    """

    def __init__(self, hs, tp, gamma, direction_from, spreading, components, length,
                 drift_coefficients, rng):
        if not hs >= 0.0:
            raise ConfigError('waves.hs', f'must be >= 0, got {hs}')
        if not tp > 0.0:
            raise ConfigError('waves.tp', f'must be > 0, got {tp}')
        if not 1.0 <= gamma <= GAMMA_MAX:
            raise ConfigError('waves.gamma', f'must be within 1 (Pierson-Moskowitz) and '
                                             f'{GAMMA_MAX} (where the normalisation of '
                                             f'jonswap holds), got {gamma}')
        if not spreading >= 0.0:
            raise ConfigError('waves.spreading', f'must be >= 0 (0: long-crested), '
                                                 f'got {spreading}')
        if not components >= 1:
            raise ConfigError('waves.components', f'must be >= 1, got {components}')
        self.hs, self.tp, self.gamma = float(hs), float(tp), float(gamma)
        self.L = float(length)
        n = int(components)
        wp = 2.0 * math.pi / tp
        edges = np.linspace(0.4 * wp, 4.0 * wp, n + 1)
        self.d_omega = edges[1] - edges[0]
        self.omega = edges[:-1] + self.d_omega * rng.random(n)
        self.amplitude = np.sqrt(2.0 * jonswap(self.omega, hs, tp, gamma) * self.d_omega)
        self.phase = 2.0 * math.pi * rng.random(n)
        self.direction_from = float(direction_from)
        if spreading > 0.0:
            self.direction = direction_from + _spread(rng, spreading, n)
        else:
            self.direction = np.full(n, float(direction_from))
        self.k = self.omega ** 2 / G
        self.rao = np.exp(-self.k * self.L / 4.0)
        self.cdx, self.cdy, self.cdn = (float(c) for c in drift_coefficients)
        # Going-to unit vectors of each component (NED).
        towards = self.direction + math.pi
        self._cos, self._sin = np.cos(towards), np.sin(towards)
        self._yaw_sin = 0.5 * self.k * np.sin(2.0 * self.direction)
        self._yaw_cos = 0.5 * self.k * np.cos(2.0 * self.direction)

    def elevation(self, t):
        """Return the wave elevation zeta(t) (m) at the origin."""
        return float(wave_elevation(self.amplitude, self.omega, self.phase, t))

    def motion(self, t, psi):
        """Return the first-order wave-frequency motion ``[x, y, psi]`` (m, m, rad), NED."""
        return tuple(float(m) for m in wave_motion(
            self.amplitude * self.rao, self.omega, self.phase, self._cos, self._sin,
            self._yaw_sin, self._yaw_cos, t, psi))

    def drift(self, t, psi):
        """Return the second-order drift wrench ``[X, Y, N]`` (N, N, N m), body FRD."""
        return drift_wrench(self.amplitude, self.omega, self.phase, self.direction,
                            self.drift_coefficients(), self.L, t, psi)

    def mean_drift(self, psi):
        """Return the mean drift wrench (N, N, N m), body FRD: the average of ``drift``."""
        return mean_drift_force(0.5 * self.amplitude ** 2, self.direction + math.pi - psi,
                                (self.cdx, self.cdy, self.cdn), self.L)

    def drift_coefficients(self):
        """Return ``(c_dx, c_dy, c_dn L)``: what multiplies the shapes of the drift."""
        return self.cdx, self.cdy, self.cdn * self.L

    def significant_height(self):
        """Return 4 sqrt(m0) of the realised components (m)."""
        return 4.0 * math.sqrt(float(np.sum(0.5 * self.amplitude ** 2)))


def _rows_dot(a, b):
    """
    Return the dot product of 1-D ``a, b``, or of each row of 2-D ones, shape (N,).

    ``a`` of more axes (K, N, n) takes ``b`` (N, n) for each of its K: shape (K, N).
    """
    if a.ndim == 1:
        return np.dot(a, b)
    return np.einsum('ij,ij->i' if a.ndim == 2 else '...i,...i->...', a, b)


def wave_elevation(amplitude, omega, phase, t):
    """
    Return ``zeta(t) = sum_i a_i cos(omega_i t + phi_i)`` (m, up) at the origin.

    ``amplitude``, ``omega``, ``phase``: the components' (n,), or (N, n) for N runs (then
    the result has shape (N,)); ``t`` (s).
    """
    return _rows_dot(amplitude, np.cos(omega * t + phase))


def wave_motion(amplitude_rao, omega, phase, towards_cos, towards_sin, yaw_sin, yaw_cos, t,
                psi):
    """
    Return the first-order wave-frequency motion ``[x, y, psi]`` (m, m, rad), NED.

    See :class:`Waves`.  ``amplitude_rao`` is ``a_i exp(-k_i L / 4)`` (m);
    ``towards_cos``, ``towards_sin`` the going-to unit vector of each component (NED);
    ``yaw_sin``, ``yaw_cos`` are ``k_i sin(2 beta_i) / 2`` and ``k_i cos(2 beta_i) / 2``
    (rad/m) of each component's coming-from direction ``beta_i`` (rad, NED); all of shape
    (n,), or (N, n) for N runs; ``t`` (s); ``psi`` the heading (rad): a float, or shape
    (N,).  Returns three floats, or three arrays of shape (N,).  ``t`` of shape (K, 1, 1)
    with ``psi`` (K, N) gives the motion at K times, arrays (K, N).  ``psi`` None: the
    horizontal motion ``[x, y]`` alone, two values (the yaw's sines not taken).

    The yaw's ``sin(2 beta_rel)``, ``beta_rel = beta_i + pi - psi``, is
    ``sin(2 beta_i) cos(2 psi) - cos(2 beta_i) sin(2 psi)``: the heading leaves the sum
    over the components, which is then taken once per direction term.
    """
    arg = omega * t + phase
    c = amplitude_rao * np.cos(arg)
    x, y = _rows_dot(c, towards_cos), _rows_dot(c, towards_sin)
    if psi is None:
        return x, y
    s = amplitude_rao * np.sin(arg)
    yaw = np.cos(2.0 * psi) * _rows_dot(s, yaw_sin) - np.sin(2.0 * psi) * _rows_dot(s, yaw_cos)
    return x, y, yaw


def drift_wrench(amplitude, omega, phase, direction, coefficients, length, t, psi):
    """
    Return Newman's drift wrench ``[X, Y, N]`` (N, N, N m), body FRD (see :class:`Waves`).

    Parameters
    ----------
    amplitude, omega, phase, direction : numpy.ndarray, shape (n,) or (N, n)
        The components' ``a_i`` (m), ``omega_i`` (rad/s), ``phi_i`` and coming-from
        directions (rad, NED); one row per run for a batch of N runs.  ``direction`` may
        be (N, 1) where each run's components share one (a long-crested sea): the same
        values, its shapes taken once a run.
    coefficients : (float, float, float)
        ``c_dx``, ``c_dy``, ``c_dn L``.
    length : float
        ``L`` (m).
    t : float
        s.
    psi : float or numpy.ndarray, shape (N, 1)
        Heading (rad).

    Returns
    -------
    tuple of 3 floats, or of 3 arrays of shape (N,)

    """
    beta_rel = direction + math.pi - psi  # the waves' going-to angle off the bow
    carrier = amplitude * np.cos(omega * t + phase)
    scale = RHO_WATER * G * length
    return tuple(scale * coeff * _signed_square(carrier * np.sqrt(np.abs(shape)), shape)
                 for coeff, shape in zip(coefficients, drift_shapes(beta_rel)))


def environment_sum(wind, waves):
    """Return the environment's wrench, wind plus wave drift (three values each)."""
    return (wind[0] + waves[0], wind[1] + waves[1], wind[2] + waves[2])


def drift_shapes(beta_rel):
    """
    Return the angular shapes of the drift coefficients at ``beta_rel`` (rad; scalar or array).

    ``beta_rel`` is the waves' going-to angle off the bow (0: following seas, pi: head
    seas).  The shapes ``(cos|cos|, sin|sin|, sin 2 beta)`` multiply ``c_dx``, ``c_dy`` and
    ``c_dn L`` (Newman's approximation, Faltinsen 1990, Sec. 5.4; see :class:`Waves`).
    """
    cb, sb = np.cos(beta_rel), np.sin(beta_rel)
    return cb * np.abs(cb), sb * np.abs(sb), np.sin(2.0 * beta_rel)


def current_force(hull, x, current_ne):
    """
    Return the current's force on the vessel (N, N, N m; body FRD) at state ``x``.

    ``-(d'(x, nu_c) - d'(x, 0))`` of the hull terms (:meth:`model.HullTerms.wrench`) for the
    current's world velocity ``current_ne`` (north, east; m/s): what the hull feels because
    the water moves, with the sign of a force on the vessel.
    """
    a = hull.wrench(x, current_ne)
    b = hull.wrench(x, (0.0, 0.0))
    return (b[0] - a[0], b[1] - a[1], b[2] - a[2])


def mean_drift_force(variance, beta_rel, coefficients, length):
    """
    Return the mean wave drift wrench ``[X, Y, N]`` (N, N, N m), body FRD.

    Newman's approximation (see :class:`Waves`): ``rho g L sum_i m_i C_j(beta_i)``.

    Parameters
    ----------
    variance : float or array
        The elevation's variance ``m_i`` (m^2) from each ``beta_rel``: a component's
        ``a_i^2 / 2``, or a sea's ``m_0 = (H_s / 4)^2``.
    beta_rel : float or array
        The waves' going-to angle off the bow (rad; :func:`drift_shapes`).
    coefficients : sequence of float, shape (3,)
        ``c_dx, c_dy, c_dn``.
    length : float
        ``L`` (m).

    """
    cdx, cdy, cdn = (float(c) for c in coefficients)
    scale = RHO_WATER * G * float(length)
    m = np.ravel(np.asarray(variance, float))
    return tuple(scale * coeff * float(np.dot(m, np.ravel(shape))) for coeff, shape in
                 zip((cdx, cdy, cdn * float(length)), drift_shapes(beta_rel)))


def drift_from_elevation(zeta, beta_rel, coefficients, length):
    """
    Return the drift wrench ``[X, Y, N]`` (N, N, N m; body FRD) of an elevation ``zeta`` (m).

    Newman's approximation for a long-crested sea from ``beta_rel`` (rad, as
    :func:`drift_shapes`): ``rho g L c_j shape_j(beta_rel) zeta^2``, with ``coefficients``
    ``(c_dx, c_dy, c_dn)`` and the hull ``length`` L (m).  With the elevation at the hull
    it is :meth:`Waves.drift` of a long-crested sea exactly; in a spread sea an
    approximation (each component's own direction is lost).
    """
    cdx, cdy, cdn = coefficients
    scale = RHO_WATER * G * length * zeta * zeta
    sx, sy, sn = drift_shapes(beta_rel)
    return scale * cdx * sx, scale * cdy * sy, scale * cdn * length * sn


def _signed_square(root, shape):
    """Newman's square, each sign of the drift coefficient on its own (spread seas)."""
    pos, neg = shape > 0, shape < 0
    if root.ndim == 1:
        return float(np.sum(root[pos]) ** 2 - np.sum(root[neg]) ** 2)
    return (np.sum(np.where(pos, root, 0.0), axis=-1) ** 2
            - np.sum(np.where(neg, root, 0.0), axis=-1) ** 2)


def _spread(rng, s, n):
    """Draw n direction offsets (rad) from the cos^2s spreading on [-pi/2, pi/2]."""
    out = np.empty(n)
    i = 0
    while i < n:  # rejection sampling: the density is at most 1 at 0
        x = rng.uniform(-0.5 * math.pi, 0.5 * math.pi, 2 * (n - i))
        keep = x[rng.random(x.size) < np.cos(x) ** (2.0 * s)]
        take = keep[:n - i]
        out[i:i + take.size] = take
        i += take.size
    return out


class Sea:
    """
    The vessel's world beyond the paper's: hull terms, current, wind and waves together.

    The slowly varying parts (current and wind gusts, the wind force, the wave drift)
    are advanced and evaluated every ``update_period`` simulated seconds (on the integration
    step that reaches it) and held in between: they vary over tens of seconds, and the
    1 kHz plant then costs little more than without them.  The hull terms and the current's
    effect through the relative velocity are evaluated at every RK4 stage.

    Parameters
    ----------
    hull : marine_dp.core.model.HullTerms
    current : Current or None
    wind : Wind or None
    waves : Waves or None
    update_period : float
        s, > 0.

    """

    def __init__(self, hull, current=None, wind=None, waves=None, update_period=0.05):
        if not update_period > 0.0:
            raise ConfigError('environment.update_period', f'must be > 0, got {update_period}')
        self.hull, self.current, self.wind, self.waves = hull, current, wind, waves
        self.update_period = float(update_period)
        self._next = 0.0
        self._current_ne = (0.0, 0.0)
        self.tau_wind = (0.0, 0.0, 0.0)
        self.tau_waves = (0.0, 0.0, 0.0)
        self._tau_env = (0.0, 0.0, 0.0)
        self._held = (hull.constants, (0.0,) * 5)

    def _update(self, t, x):
        self.update_current_and_wind(t, x)
        if self.waves is not None:
            self.tau_waves = self.waves.drift(t, x[2])
        self._tau_env = environment_sum(self.tau_wind, self.tau_waves)
        c, te = self._current_ne, self._tau_env
        self._held = (self.hull.constants, (float(c[0]), float(c[1]), float(te[0]),
                                            float(te[1]), float(te[2])))

    def update_current_and_wind(self, t, x):
        """
        Advance the current and the gusts to ``t`` and take the wind force at state ``x``.

        Part of the update :meth:`begin_step` makes when it is due; a batch of runs
        (:class:`~marine_dp.core.batch_sea.BatchSea`) calls it for each run and takes the
        wave drift of all runs at once.
        """
        h = self.update_period
        if self.current is not None:
            if t > 0.0:
                self.current.step(h)
            self.current.change(t)
            self._current_ne = self.current.world()
        if self.wind is not None:
            if t > 0.0:
                self.wind.step(h)
            self.tau_wind = self.wind.force(x[2], x[3], x[4])

    def due(self, t):
        """Return True if the slowly varying parts are to be updated at ``t`` (s)."""
        return t >= self._next - 1e-12

    def schedule_after(self, t):
        """Set the next update to the first multiple of ``update_period`` after ``t``."""
        self._next = (math.floor(t / self.update_period + 1e-9) + 1) * self.update_period

    def begin_step(self, t, x, h):
        """
        Update what is due at ``t`` (state ``x``); return what the plant holds over the step.

        ``(hull, env)`` as ``model._plant_step`` takes them: the hull terms' constants and
        ``(north, east, X, Y, N)``, the current's world velocity (m/s) and tau_env (body FRD;
        N, N, N m).
        """
        if self.due(t):
            self._update(t, x)
            self.schedule_after(t)
        return self._held

    def extra_now(self, x):
        """Return the hull, current and environment wrench ``d'`` at state ``x`` (held env)."""
        e = self.hull.wrench(x, self._current_ne)
        te = self._tau_env
        return (e[0] - te[0], e[1] - te[1], e[2] - te[2])

    def current_force(self, x):
        """
        Return the current's part of the environmental force on the vessel (body FRD).

        What the hull feels because the water moves: ``-(d'(x, nu_c) - d'(x, 0))`` of the
        hull terms, so that wind, drift and current parts add up to the environment's share
        of the lumped disturbance (with the sign of a force on the vessel, as tau_env).
        """
        return current_force(self.hull, x, self._current_ne)

    def current_world(self):
        """Return the current velocity ``[north, east]`` (m/s) in force now."""
        return self._current_ne

    def wave_motion(self, t, psi):
        """Return the first-order wave motion ``[x, y, psi]`` (NED) at ``t``, or zeros."""
        return (0.0, 0.0, 0.0) if self.waves is None else self.waves.motion(t, psi)

    def elevation(self, t):
        """Return zeta (m, up) at the vessel at time ``t`` (s): 0 without waves."""
        return 0.0 if self.waves is None else self.waves.elevation(t)

    def apparent_wind(self, psi, u, v):
        """Return the apparent wind (m/s, body FRD; :func:`apparent_wind`) now: -u, -v calm."""
        if self.wind is None:
            return (-u, -v)
        return self.wind.apparent(psi, u, v)
