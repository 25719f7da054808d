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
Desired trajectories eta_d(t) with analytic first and second derivatives.

Every reference returns ``(eta_d, eta_d_dot, eta_d_ddot)``, each shape (3,), in the
model's world frame (NED; m, m, rad and their rates).
"""

import math

import numpy as np

from marine_dp.core.errors import ConfigError


class RampedSinusoid:
    """
    The family of paper eq. (48): ``a_i sin(w t + phi_i) (1 - exp(-c t^3))``.

    With ``amplitude=[10, 10, 5 deg]``, ``frequency=0.2``, ``phase=[0, pi/2, 0]`` and
    ``ramp_rate=0.3`` it is eq. (48) exactly (``sin(x + pi/2) = cos x``).

    Parameters
    ----------
    amplitude : array_like, shape (3,)
        ``[m, m, rad]``.
    frequency : float
        Angular frequency ``w`` (rad/s).
    phase : array_like, shape (3,)
        Phases (rad).
    ramp_rate : float
        ``c`` of the ramp (1/s^3), > 0.

    """

    def __init__(self, amplitude, frequency, phase, ramp_rate):
        self.a = np.array(amplitude, dtype=float)
        self.w = float(frequency)
        self.phi = np.array(phase, dtype=float)
        self.c = float(ramp_rate)
        if not self.c > 0.0:
            raise ConfigError('reference.ramp_rate', f'must be positive, got {ramp_rate}')

        self._rows = [(float(a), float(p)) for a, p in zip(self.a, self.phi)]

    def __call__(self, t):
        """Return ``(eta_d, eta_d_dot, eta_d_ddot)`` at time ``t`` (s)."""
        c, w = self.c, self.w
        e = math.exp(-c * t ** 3)
        g = 1.0 - e
        g1 = 3.0 * c * t * t * e
        g2 = (6.0 * c * t - 9.0 * c * c * t ** 4) * e
        p0, p1, p2 = [], [], []
        for a, phi in self._rows:
            sn, cs = math.sin(w * t + phi), math.cos(w * t + phi)
            s, s1, s2 = a * sn, a * w * cs, -a * w * w * sn
            p0.append(s * g)
            p1.append(s1 * g + s * g1)
            p2.append(s2 * g + 2.0 * s1 * g1 + s * g2)
        return np.array(p0), np.array(p1), np.array(p2)


class Setpoint:
    """
    A constant pose (station keeping): zero first and second derivatives.

    Parameters
    ----------
    eta : array_like, shape (3,)
        ``[north m, east m, yaw rad]``.

    """

    def __init__(self, eta):
        self.eta = np.array(eta, dtype=float)
        self._zero = np.zeros(3)

    def __call__(self, t):
        """Return ``(eta_d, 0, 0)``."""
        return self.eta.copy(), self._zero.copy(), self._zero.copy()


class Waypoints:
    """
    A sequence of poses, each reached from the one before by a smooth move.

    Holds ``start`` until the first waypoint's time; waypoint ``i`` ``(t_i, pose_i)`` is
    reached from the pose before it by the minimum-jerk blend ``s(u) = 10 u^3 - 15 u^4 +
    6 u^5``, ``u = (t - t_i) / T`` over the move time ``T`` (zero velocity and
    acceleration at both ends): the DP trials' steps (the 4-corner box, a heading change).

    Parameters
    ----------
    start : array_like, shape (3,)
        The pose held before the first waypoint (NED; m, m, rad).
    waypoints : sequence of (t, x, y, psi)
        Start times (s, increasing, each move over before the next starts) and poses.
    move_time : float
        ``T`` (s), > 0.

    """

    def __init__(self, start, waypoints, move_time):
        if not move_time > 0.0:
            raise ConfigError('reference.move_time', f'must be > 0 s, got {move_time}')
        self.T = float(move_time)
        self.legs = []
        pose, last = np.array(start, float), -math.inf
        for t, x, y, psi in waypoints:
            if t < last + self.T:
                raise ConfigError('reference.waypoints', f'waypoint at {t} s starts before the '
                                                         f'move before it is over')
            nxt = np.array([x, y, psi], float)
            self.legs.append((float(t), pose, nxt - pose))
            pose, last = nxt, float(t)
        self.start = np.array(start, float)

    def __call__(self, t):
        """Return ``(eta_d, eta_d_dot, eta_d_ddot)`` at time ``t`` (s)."""
        zero = np.zeros(3)
        eta = self.start.copy()
        for t0, base, delta in self.legs:
            if t < t0:
                break
            u = min((t - t0) / self.T, 1.0)
            eta = base + delta * (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u))
            if u < 1.0:
                s1 = 30.0 * u * u * (1.0 - u) ** 2 / self.T
                s2 = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / self.T ** 2
                return eta, delta * s1, delta * s2
        return eta, zero, zero.copy()


def extrapolate(reference, dt):
    """Second-order Taylor step of ``(eta_d, eta_d_dot, eta_d_ddot)`` by ``dt`` s."""
    eta_d, d1, d2 = reference
    return eta_d + d1 * dt + 0.5 * d2 * dt * dt, d1 + d2 * dt, d2


class ReferenceBuffer:
    """
    Received references by stamp, and the one to use at a given stamp.

    The reference of exactly that stamp when it came (the trajectory on sim time publishes
    each one a period ahead); else the latest one before it, extrapolated forward with its
    own derivatives (:func:`extrapolate`); else the earliest after it, extrapolated back.
    References older than the one used are forgotten; at most ``size`` are kept.

    Parameters
    ----------
    size : int
        Most references kept.

    """

    def __init__(self, size=64):
        self.size = size
        self._refs = {}

    def __len__(self):
        """Return how many references are held."""
        return len(self._refs)

    def __contains__(self, stamp_ns):
        """Return True if a reference stamped ``stamp_ns`` is held."""
        return stamp_ns in self._refs

    def add(self, stamp_ns, reference):
        """Keep ``reference`` (``(eta_d, eta_d_dot, eta_d_ddot)``) stamped ``stamp_ns``."""
        self._refs[stamp_ns] = reference
        if len(self._refs) > self.size:
            del self._refs[min(self._refs)]

    def at(self, stamp_ns):
        """Return ``(reference at stamp_ns, stamp it came from)``, or ``(None, None)``."""
        if not self._refs:
            return None, None
        if stamp_ns in self._refs:
            used = stamp_ns
        else:
            before = [s for s in self._refs if s < stamp_ns]
            used = max(before) if before else min(self._refs)
        for s in [s for s in self._refs if s < used]:
            del self._refs[s]
        ref = self._refs[used]
        if used != stamp_ns:
            ref = extrapolate(ref, (stamp_ns - used) * 1e-9)
        return ref, used
