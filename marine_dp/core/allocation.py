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
Thrust allocation: the commanded wrench tau onto a vessel's thrusters, within their limits.

The extended-thrust formulation (Fossen 2021, Sec. 11.2.2): a fixed thruster (tunnel, main
propeller) has one variable, its thrust ``f`` along its direction ``alpha``; an azimuth
thruster two, its thrust components ``(f_x, f_y)`` in the body frame (FRD).  With the
thruster at ``(l_x, l_y)``, a force ``(f_x, f_y)`` gives ``tau = [f_x, f_y,
l_x f_y - l_y f_x]``, so ``tau = B u`` is linear.  Each allocation solves the quadratic
programme

    minimise   sum_j (u_j / f_max_j)^2 + sum_i q_i (s_i / tau_scale_i)^2
    subject to B u + s = tau,
               f_min_j <= f_j <= f_max_j and |f_j - f_j,prev| <= rate_j dt   (fixed),
               the inscribed regular 16-gon of radius f_max_j                (azimuth),
               |f_xy - f_xy,prev| <= rate_j dt per component                 (azimuth),
               the direction within the cone alpha_prev +- azimuth_rate_j dt (azimuth),
               u_j = 0                                                       (failed),

with slacks ``s`` weighted ``q = [1, 1, 1000] * slack_weight``: a reachable tau is met
(``s = 0`` to the solver's tolerance), an unreachable one gives the least-squares best with
heading first (yaw's residual weighted 1000 times surge's and sway's; common DP practice).
The 16-gon keeps every command inside the true circular limit (its apothem is
``f_max cos(pi / 16)``: 98.1 % of the limit in the worst direction).  The azimuth's angle
rate is exact (a cone is linear); its reverse thrust is reached by turning round, not by
changing sign.

Solved by DAQP (MIT; a dual active-set solver for small dense QPs), chosen by
measurement: about 140 us an allocation against 2 ms for scipy's SLSQP on the same
programme, and OSQP (Apache-2.0, ADMM) needed hundreds of iterations on the slack
programme and did not converge on 17 % of random wrenches within 4000 (``marine_dp_benchmark``
prints DAQP against SLSQP).
"""

import math

import numpy as np

from marine_dp.core.errors import ConfigError

KINDS = ('tunnel', 'main', 'azimuth')
POLYGON_SIDES = 16
HEADING_PRIORITY = 1000.0
SOLVERS = ('daqp', 'slsqp')


class Thruster:
    """
    One thruster of a vessel.

    ``name``, ``kind`` (tunnel, main, azimuth), position ``(l_x, l_y)`` (m, body FRD from
    the origin of the model), fixed direction ``alpha`` (rad, from the bow towards
    starboard; tunnel and main), thrust limits ``f_min`` <= 0 <= ``f_max`` (N; an
    azimuth's f_min is ignored), thrust rate (N/s) and azimuth rate (rad/s).
    """

    def __init__(self, name, kind, position, alpha, f_max, f_min, rate, azimuth_rate):
        if kind not in KINDS:
            raise ConfigError(f'thrusters.{name}.kind', f'{kind!r} is not one of {KINDS}')
        if not (f_max > 0.0 and math.isfinite(f_max)):
            raise ConfigError(f'thrusters.{name}.f_max', f'must be > 0, got {f_max}')
        if not (f_min <= 0.0 and math.isfinite(f_min)):
            raise ConfigError(f'thrusters.{name}.f_min', f'must be <= 0, got {f_min}')
        if not rate > 0.0:
            raise ConfigError(f'thrusters.{name}.rate', f'must be > 0 N/s, got {rate}')
        if kind == 'azimuth' and not azimuth_rate > 0.0:
            raise ConfigError(f'thrusters.{name}.azimuth_rate',
                              f'must be > 0 rad/s, got {azimuth_rate}')
        self.name, self.kind = name, kind
        self.lx, self.ly = (float(v) for v in position)
        self.alpha = float(alpha)
        self.f_max, self.f_min = float(f_max), float(f_min)
        self.rate, self.azimuth_rate = float(rate), float(azimuth_rate)

    @property
    def thrust_range(self):
        """Return ``(lowest, highest)`` thrust (N): an azimuth's is its magnitude, from 0."""
        return (0.0 if self.kind == 'azimuth' else self.f_min), self.f_max

    @property
    def width(self):
        """Return the number of allocation variables: 2 for an azimuth, 1 otherwise."""
        return 2 if self.kind == 'azimuth' else 1


def azimuth_vertices(f_max):
    """
    Return the corners (16 x 2, N, body FRD) of an azimuth's force limit: the 16-gon.

    The allocator's polygon: edge normals at ``2 pi j / 16``, apothem ``f_max cos(pi / 16)``,
    so its corners lie on the circle of radius ``f_max`` at ``(2 j + 1) pi / 16``.
    """
    th = (2.0 * np.arange(POLYGON_SIDES) + 1.0) * math.pi / POLYGON_SIDES
    return float(f_max) * np.column_stack([np.cos(th), np.sin(th)])


def fixed_window(previous, f_min, step):
    """
    Return ``(low, high)``: the bounds of a fixed thruster's next scaled thrust.

    In units of its ``f_max``: within ``[f_min, 1]`` and ``step`` (``rate dt / f_max``) of
    the ``previous`` command; where the previous command lies beyond the range (a limit
    changed), ``high`` is ``low``.  Floats or arrays (one entry per thruster or run).
    """
    if isinstance(previous, np.ndarray):
        low = np.maximum(f_min, previous - step)
        return low, np.maximum(low, np.minimum(1.0, previous + step))
    low = max(f_min, previous - step)  # one run's float: builtins are 10 times faster
    return low, max(low, min(1.0, previous + step))


def configuration_matrix(thrusters):
    """Return B (3 x n_u) of the extended formulation: ``tau = B u``."""
    cols = []
    for t in thrusters:
        if t.kind == 'azimuth':
            cols += [(1.0, 0.0, -t.ly), (0.0, 1.0, t.lx)]
        else:
            c, s = math.cos(t.alpha), math.sin(t.alpha)
            cols.append((c, s, t.lx * s - t.ly * c))
    return np.array(cols, float).T


class Allocation:
    """The result: ``u`` (extended), per thruster ``thrust`` (N) and ``angle`` (rad)."""

    def __init__(self, thrusters, u, angles, tau, achieved, ok):
        self.u, self.tau, self.achieved, self.ok = u, tau, achieved, ok
        self.thrust, self.angle = [], []
        i = 0
        for t, a in zip(thrusters, angles):
            if t.kind == 'azimuth':
                self.thrust.append(math.hypot(u[i], u[i + 1]))
            else:
                self.thrust.append(float(u[i]))
            self.angle.append(a)
            i += t.width

    @property
    def residual(self):
        """Return ``tau - achieved`` (N, N, N m)."""
        return self.tau - self.achieved


class Allocator:
    """
    Allocate tau to ``thrusters`` every ``dt`` seconds; see the module docstring.

    ``allocate(tau)`` returns an :class:`Allocation` and remembers it for the rate limits;
    ``fail(name)`` takes a thruster out (commanded zero from then on).  A solver failure
    returns the previous command with ``ok = False`` (the caller reports an ERROR).
    """

    def __init__(self, thrusters, dt, slack_weight=1e4, solver='daqp'):
        if not thrusters:
            raise ConfigError('thrusters.names', 'must name at least one thruster')
        if not dt > 0.0:
            raise ConfigError('allocation.period', f'must be > 0, got {dt}')
        if solver not in SOLVERS:
            raise ConfigError('allocation.solver', f'{solver!r} is not one of {SOLVERS}')
        self.thrusters, self.dt, self.solver = list(thrusters), float(dt), solver
        self.B = configuration_matrix(self.thrusters)
        self.n = self.B.shape[1]
        self.u = np.zeros(self.n)
        self.angles = [t.alpha for t in self.thrusters]
        self.failed = set()
        # Per allocation variable: its thruster's f_max (the scale of v = u / f_max).
        self.f_max = np.array([t.f_max for t in self.thrusters for _ in range(t.width)])
        scale = np.abs(self.B) @ self.f_max
        self.tau_scale = np.where(scale > 0.0, scale, 1.0)
        self.weights = slack_weight * np.array([1.0, 1.0, HEADING_PRIORITY])
        self.E = self.B * self.f_max / self.tau_scale[:, None]  # tau_s = E v
        self._steer = self._least_norm()

    def fail(self, name):
        """Take the thruster ``name`` out: it is commanded zero from now on."""
        if name not in {t.name for t in self.thrusters}:
            raise ConfigError('thrusters.failure', f'no thruster named {name!r}')
        self.failed.add(name)
        self._steer = self._least_norm()

    def _least_norm(self):
        """
        Return the least-norm map ``v = P tau_s`` of the working thrusters (no limits).

        It gives an idle azimuth the direction to turn to (see :meth:`_angles`).
        """
        E = self.E.copy()
        i = 0
        for t in self.thrusters:
            if t.name in self.failed:
                E[:, i:i + t.width] = 0.0
            i += t.width
        return np.linalg.pinv(E)

    # --- the programme ---------------------------------------------------------------

    def _rows(self):
        """
        Return the inequality rows on the scaled thrust v.

        As COO ``(rows, cols, data)`` with their bounds ``(lo, hi)``; the pattern is the
        same at every step (the cone's coefficients move with the azimuth's angle; a failed
        thruster is bounds at zero).
        """
        r, c, d, lo, hi = [], [], [], [], []
        dt, i, k = self.dt, 0, 0
        apothem = math.cos(math.pi / POLYGON_SIDES)

        def add(entries, low, high):
            nonlocal k
            for col, val in entries:
                r.append(k)
                c.append(col)
                d.append(val)
            lo.append(low)
            hi.append(high)
            k += 1
        for t, prev_angle in zip(self.thrusters, self.angles):
            fm, step = t.f_max, t.rate * dt / t.f_max
            dead = t.name in self.failed
            if t.kind == 'azimuth':
                for j in range(2):  # component rate windows (v in units of f_max)
                    p = self.u[i + j] / fm
                    add([(i + j, 1.0)], 0.0 if dead else p - step, 0.0 if dead else p + step)
                for j in range(POLYGON_SIDES):
                    th = 2.0 * math.pi * j / POLYGON_SIDES
                    add([(i, math.cos(th)), (i + 1, math.sin(th))], -np.inf, apothem)
                turn = t.azimuth_rate * dt
                on = turn < 0.5 * math.pi  # else the thruster can point anywhere in a step
                a1, a2 = prev_angle - turn, prev_angle + turn
                add([(i, -math.sin(a1)), (i + 1, math.cos(a1))], 0.0 if on else -np.inf,
                    np.inf)
                add([(i, -math.sin(a2)), (i + 1, math.cos(a2))], -np.inf,
                    0.0 if on else np.inf)
            else:
                low, high = fixed_window(self.u[i] / fm, t.f_min / fm, step)
                add([(i, 1.0)], 0.0 if dead else low, 0.0 if dead else high)
            i += t.width
        return (np.array(r), np.array(c), np.array(d, float), np.array(lo, float),
                np.array(hi, float))

    def allocate(self, tau):
        """Allocate ``tau`` (body FRD, N, N, N m); return the Allocation."""
        tau = np.asarray(tau, float)
        if tau.shape != (3,) or not np.all(np.isfinite(tau)):
            raise ValueError(f'tau must be 3 finite numbers, got {tau}')
        try:
            v = (self._solve_daqp if self.solver == 'daqp' else self._solve_slsqp)(
                tau / self.tau_scale)
            ok = v is not None and bool(np.all(np.isfinite(v)))
        except (ValueError, ArithmeticError):
            ok = False
        if not ok:
            return Allocation(self.thrusters, self.u.copy(), list(self.angles), tau,
                              self.B @ self.u, False)
        u = self._project(v)  # the solver's tolerance back inside the limits
        self.u = u
        self.angles = self._angles(u, tau / self.tau_scale)
        return Allocation(self.thrusters, u.copy(), list(self.angles), tau, self.B @ u, True)

    def _project(self, v):
        """
        Return the command ``u`` (N) of the scaled solution ``v``, exactly within limits.

        The solver meets the constraints to its tolerance; here each fixed thruster is
        clipped to its bound and rate window, each azimuth to its component rate window and
        then scaled into the 16-gon, each failed thruster set to zero.
        """
        v = np.array(v, float)
        apothem = math.cos(math.pi / POLYGON_SIDES)
        i = 0
        for k, t in enumerate(self.thrusters):
            fm, w = t.f_max, t.width
            prev = self.u[i:i + w] / fm
            step = t.rate * self.dt / fm
            if t.name in self.failed:
                v[i:i + w] = 0.0
            elif t.kind == 'azimuth':
                v[i:i + 2] = self._into_cone(t, k, v[i:i + 2])
                v[i:i + 2] = np.clip(v[i:i + 2], prev - step, prev + step)
                worst = max(math.cos(2 * math.pi * j / POLYGON_SIDES) * v[i]
                            + math.sin(2 * math.pi * j / POLYGON_SIDES) * v[i + 1]
                            for j in range(POLYGON_SIDES))
                if worst > apothem:
                    v[i:i + 2] *= apothem / worst
            else:
                low, high = fixed_window(prev[0], t.f_min / fm, step)
                v[i] = min(max(v[i], low), high)
            i += w
        return v * self.f_max

    def _into_cone(self, t, k, f):
        """Project an azimuth's thrust onto its cone ``alpha_prev +- azimuth_rate dt``."""
        turn = t.azimuth_rate * self.dt
        if turn >= 0.5 * math.pi or math.hypot(f[0], f[1]) == 0.0:
            return f
        a0 = self.angles[k]
        off = (math.atan2(f[1], f[0]) - a0 + math.pi) % (2.0 * math.pi) - math.pi
        if abs(off) <= turn:
            return f
        edge = a0 + math.copysign(turn, off)  # the nearer edge: the projection on its ray
        along = f[0] * math.cos(edge) + f[1] * math.sin(edge)
        along = max(along, 0.0)
        return np.array([along * math.cos(edge), along * math.sin(edge)])

    def _angles(self, u, tau_s):
        """
        Return each thruster's angle after the command ``u``.

        An azimuth that thrusts points along its thrust (inside its rate cone).  An idle one
        (zero thrust: its cone held nothing useful, e.g. tau is astern and it points ahead)
        turns at its azimuth rate towards the direction the least-norm allocation of tau
        gives it, as a real azimuth slews without thrust; without that it would never turn.
        """
        out, i = [], 0
        want = None
        for t, prev in zip(self.thrusters, self.angles):
            angle = prev
            if t.kind == 'azimuth' and t.name not in self.failed:
                if math.hypot(u[i], u[i + 1]) > 1e-9 * t.f_max:
                    angle = math.atan2(u[i + 1], u[i])
                else:
                    want = self._steer @ tau_s if want is None else want
                    if math.hypot(want[i], want[i + 1]) > 1e-9:
                        turn = t.azimuth_rate * self.dt
                        off = (math.atan2(want[i + 1], want[i]) - prev + math.pi) % (
                            2.0 * math.pi) - math.pi
                        angle = prev + max(-turn, min(turn, off))
            out.append(angle)
            i += t.width
        return out

    def _solve_daqp(self, tau_s):
        """
        Solve with DAQP, a dual active-set solver for small dense QPs.

        First tau exactly (``B v = tau``); if that is infeasible, the slack programme (the
        weighted residual, heading first), which always has a solution.
        """
        import daqp
        rows, cols, data, lo, hi = self._rows()
        n, E = self.n, self.E
        A_in = np.zeros((len(lo), n))
        A_in[rows, cols] = data
        big = 1e30  # DAQP's bounds are finite numbers
        lo, hi = np.maximum(lo, -big), np.minimum(hi, big)
        # Equality rows: tau, and the bounds that pin a value (a failed thruster at zero).
        sense = np.concatenate([np.full(3, 5), np.where(lo == hi, 5, 0)]).astype(np.intc)
        A = np.ascontiguousarray(np.vstack([E, A_in]))
        upper, lower = np.concatenate([tau_s, hi]), np.concatenate([tau_s, lo])
        x, _, flag, _ = daqp.solve(np.diag(np.full(n, 2.0)), np.zeros(n), A, upper, lower,
                                   sense, primal_tol=1e-8)
        if flag >= 1:
            return np.asarray(x)
        H = np.diag(np.concatenate([np.full(n, 2.0), 2.0 * self.weights]))
        A = np.ascontiguousarray(np.vstack([np.hstack([E, np.eye(3)]),
                                            np.hstack([A_in, np.zeros((len(lo), 3))])]))
        x, _, flag, _ = daqp.solve(H, np.zeros(n + 3), A, upper, lower, sense,
                                   primal_tol=1e-8)
        return np.asarray(x)[:n] if flag >= 1 else None

    def _solve_slsqp(self, tau_s):
        """Solve the slack programme with scipy's SLSQP (for comparison; slower)."""
        from scipy.optimize import minimize
        rows, cols, data, lo, hi = self._rows()
        A_in = np.zeros((len(lo), self.n))
        A_in[rows, cols] = data
        w, E = self.weights, self.E

        def cost(v):
            s = tau_s - E @ v
            return float(v @ v + s @ (w * s))

        def grad(v):
            return 2.0 * v - 2.0 * E.T @ (w * (tau_s - E @ v))
        cons = []
        fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
        cons.append({'type': 'ineq', 'fun': lambda v: A_in[fin_lo] @ v - lo[fin_lo],
                     'jac': lambda v: A_in[fin_lo]})
        cons.append({'type': 'ineq', 'fun': lambda v: hi[fin_hi] - A_in[fin_hi] @ v,
                     'jac': lambda v: -A_in[fin_hi]})
        res = minimize(cost, self.u / self.f_max, jac=grad, constraints=cons,
                       method='SLSQP', options={'maxiter': 500, 'ftol': 1e-12})
        return res.x if res.success else None


def _clip(x, low, high):
    """Return ``x`` within ``[low, high]``: a float, or an array element by element."""
    if isinstance(x, np.ndarray):
        return np.minimum(np.maximum(x, low), high)
    return min(max(x, low), high)


class ThrusterDynamics:
    """
    The thrusters as the simulator integrates them: lag, saturation, rate limits, failure.

    Each thruster follows its commanded thrust with a first-order lag (``time_constant``,
    discretised exactly over each integration step), never faster than its thrust rate,
    within ``[f_min, f_max]`` (``[0, f_max]`` for an azimuth); an azimuth turns towards its
    commanded angle at most at its azimuth rate.  From ``failure_time`` on, the thruster
    named ``failure`` is stuck at zero thrust whatever it is commanded.

    ``step(t, h)`` advances by ``h`` seconds at time ``t`` and returns the wrench the
    thrusters produce (body FRD, N, N, N m).  The thrusts and angles are floats, or arrays
    of shape (N,) for N runs of one layout (a batch: :meth:`set_command` given (N, n)
    commands); the formula is the same.
    """

    def __init__(self, thrusters, time_constants, failure='', failure_time=0.0):
        names = [t.name for t in thrusters]
        if failure and failure not in names:
            raise ConfigError('thrusters.failure', f'{failure!r} is not one of {names}')
        self.thrusters = list(thrusters)
        self.T = [float(c) for c in time_constants]
        self.failure, self.failure_time = failure, float(failure_time)
        self._failed = None  # per thruster, the runs it fails in (fail_per_run)
        self.thrust = [0.0] * len(thrusters)
        self.angle = [t.alpha for t in thrusters]
        self.command = [(0.0, t.alpha) for t in thrusters]
        self._rows = None  # a batch of fixed thrusters: the commands (n, N)
        self._thrust_rows = None  # and the thrusts (n, N)
        self._columns = None  # and their constants as columns, for one step h

    def fail_per_run(self, failures, failure_times):
        """
        Give each of N runs its own failure: ``failures`` (N,) thruster names ('' none).

        From ``failure_times`` (N,; s) on, each run's thruster is stuck at zero thrust, as a
        single run's ``failure`` at its ``failure_time``.
        """
        names = [t.name for t in self.thrusters]
        for name in failures:
            if name and name not in names:
                raise ConfigError('thrusters.failure', f'{name!r} is not one of {names}')
        failures = np.array(failures, dtype=object)
        self.failure_time = np.asarray(failure_times, float)
        self._failed = np.array([failures == name for name in names])  # (n, N)

    def set_command(self, thrusts, angles):
        """
        Hold new commanded thrusts (N) and azimuth angles (rad, FRD) until the next.

        One value per thruster, or (N, n) arrays of N runs.
        """
        if np.ndim(thrusts) == 2:
            thrusts, angles = np.asarray(thrusts, float), np.asarray(angles, float)
            if all(t.kind != 'azimuth' for t in self.thrusters):
                self._rows = thrusts.T  # (n, N): the fixed thrusters' step as rows
            else:
                self._rows = None
                self.command = [(thrusts[:, i], angles[:, i]) for i in range(thrusts.shape[1])]
        else:
            self._rows = self._thrust_rows = None
            self.command = [(float(f), float(a)) for f, a in zip(thrusts, angles)]

    def step(self, t, h):
        """Advance the thrusters by ``h`` s from ``t``; return the wrench they produce."""
        if self._rows is not None:
            return self._step_rows(t, h)
        X = Y = N = 0.0
        for i, th in enumerate(self.thrusters):
            f_c, a_c = self.command[i]
            if self._failed is not None:  # each run's own failure
                failed = self._failed[i] & (t + 1e-12 >= self.failure_time)
                if failed.any():
                    f_c = np.where(failed, 0.0, f_c)
                    self.thrust[i] = np.where(failed, 0.0, self.thrust[i])
            elif self.failure == th.name and t + 1e-12 >= self.failure_time:
                f_c = 0.0
                self.thrust[i] = 0.0
            low = 0.0 if th.kind == 'azimuth' else th.f_min
            f_c = _clip(f_c, low, th.f_max)
            lag = math.exp(-h / self.T[i])
            target = f_c + (self.thrust[i] - f_c) * lag
            step = th.rate * h
            f = self.thrust[i] + _clip(target - self.thrust[i], -step, step)
            self.thrust[i] = _clip(f, low, th.f_max)
            if th.kind == 'azimuth':
                turn = (a_c - self.angle[i] + math.pi) % (2.0 * math.pi) - math.pi
                limit = th.azimuth_rate * h
                self.angle[i] = self.angle[i] + _clip(turn, -limit, limit)
            a, f = self.angle[i], self.thrust[i]
            trig = (np.cos, np.sin) if isinstance(a, np.ndarray) else (math.cos, math.sin)
            fx, fy = f * trig[0](a), f * trig[1](a)
            X += fx
            Y += fy
            N += th.lx * fy - th.ly * fx
        return X, Y, N

    def _step_rows(self, t, h):
        """
        :meth:`step` of a batch of fixed thrusters, every thruster a row (n, N) at once.

        The same operations on the same values as the loop over the thrusters, the wrench
        summed thruster by thruster in its order: equal to it to the bit.
        """
        ths = self.thrusters
        if self._columns is None or self._columns[0] != h:
            col = np.array  # per-thruster constants as columns (n, 1) of the loop's floats
            self._columns = (h, col([[th.f_min] for th in ths]), col([[th.f_max] for th in ths]),
                             col([[math.exp(-h / T)] for T in self.T]),
                             col([[th.rate * h] for th in ths]),
                             col([[math.cos(a)] for a in self.angle]),
                             col([[math.sin(a)] for a in self.angle]),
                             col([[th.lx] for th in ths]), col([[th.ly] for th in ths]),
                             col([[self.failure == th.name] for th in ths]))
        _, low, high, lag, step, cos, sin, lx, ly, named = self._columns
        f_c = self._rows
        thrust = (self._thrust_rows if self._thrust_rows is not None
                  else np.array(self.thrust, float)[:, None])
        if self._failed is not None:
            failed = self._failed & (t + 1e-12 >= self.failure_time)
        else:
            failed = named & (t + 1e-12 >= self.failure_time)
        if failed.any():
            f_c = np.where(failed, 0.0, f_c)
            thrust = np.where(failed, 0.0, thrust)
        f_c = _clip(f_c, low, high)
        target = f_c + (thrust - f_c) * lag
        f = _clip(thrust + _clip(target - thrust, -step, step), low, high)
        self._thrust_rows = f
        self.thrust = list(f)
        fx, fy = f * cos, f * sin
        moment = lx * fy - ly * fx
        X = Y = N = 0.0
        for i in range(len(ths)):
            X, Y, N = X + fx[i], Y + fy[i], N + moment[i]
        return X, Y, N
