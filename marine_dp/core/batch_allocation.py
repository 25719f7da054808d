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
Thrust allocation for N runs at once: the per-run programme of a fixed-direction layout.

:class:`BatchAllocator` solves, for every run of a batch in one compiled loop over the
runs (numba's ``njit``, cached beside this file), the programme
:class:`~marine_dp.core.allocation.Allocator` gives DAQP (see
:mod:`marine_dp.core.allocation`): in the scaled thrust ``v = u / f_max`` and the scaled
wrench ``t = tau / tau_scale``,

    minimise   1/2 v^T v + 1/2 s^T W s   subject to   E v + s = t,   lo <= v <= hi,

first with ``s = 0`` (tau met exactly), and where that is infeasible with the slack
weights ``W = q``.  The bounds ``lo, hi`` are each fixed thruster's range and rate window
around its previous command (:func:`~marine_dp.core.allocation.fixed_window`), zero for a
failed one.  Both programmes are strictly convex in ``v``, so their solution is unique
whichever method finds it.

The method: the dual.  Minimising the Lagrangian over the box gives ``v = clip(E^T lam,
lo, hi)`` and ``s = W^-1 lam``, and ``lam`` (3 per run) is the minimiser of the convex,
once-differentiable, piecewise quadratic

    g(lam) = sum_j phi_j((E^T lam)_j) + 1/2 lam^T Q lam - t^T lam,
    phi_j(a) = a c - c^2 / 2 with c = clip(a, lo_j, hi_j),

with ``Q = W^-1`` (``Q = 0`` without slack), whose gradient is ``E v + Q lam - t``.  A
Newton step on the thrusters that are inside their bounds (``E_f E_f^T + Q``; while the
gradient has a part no free thruster moves, down that part first, which frees one), of
the length that minimises g along it exactly (among the breaks of its slope), ends in a
few steps once the bounds at their limit are found: the solution is then exact to
rounding.  The whole step is tried first: where it ends the programme (a trial's usual
step, warm from the last one's multipliers) no search along it is needed.  Which runs
can meet tau exactly is decided first, by whether tau lies in the box's image (a
zonotope; :func:`reachable`); the others, and any whose exact programme does not end in
:data:`MAX_STEPS`, get the slack programme, as DAQP's do.  An azimuth's polygon and cone
are not boxes: an azimuth layout is refused here (its runs take the per-run solver).

Each run's programme is solved on its own, in a loop over the runs (:func:`_solve_runs`,
on a few floats a run: 3 multipliers, n thrusters), rather than as arrays of all runs,
whose every operation would cost numpy's call overhead for a few floats each.
"""

import math

import numba
import numpy as np

from marine_dp.core.allocation import fixed_window
from marine_dp.core.errors import ConfigError, NotInBatch

#: The gradient's norm (in units of the scaled wrench) below which lam is the solution.
TOLERANCE = 1e-12
#: Newton steps at most (an exact programme that does not end in them gets the slack).
MAX_STEPS = 60


def _gradient(l0, l1, l2, E, Q, t, lo, hi, v):
    """Return the gradient of g at ``lam = (l0, l1, l2)``: ``E v + Q lam - t``; set ``v``."""
    g0 = g1 = g2 = 0.0
    for k in range(E.shape[1]):
        vk = min(max(l0 * E[0, k] + l1 * E[1, k] + l2 * E[2, k], lo[k]), hi[k])
        v[k] = vk
        g0 += E[0, k] * vk
        g1 += E[1, k] * vk
        g2 += E[2, k] * vk
    return (g0 + (Q[0, 0] * l0 + Q[0, 1] * l1 + Q[0, 2] * l2) - t[0],
            g1 + (Q[1, 0] * l0 + Q[1, 1] * l1 + Q[1, 2] * l2) - t[1],
            g2 + (Q[2, 0] * l0 + Q[2, 1] * l1 + Q[2, 2] * l2) - t[2])


def _largest(g):
    """Return ``max |g_i|`` of three floats."""
    return max(abs(g[0]), abs(g[1]), abs(g[2]))


#: A Newton system whose determinant is below this share of its trace cubed is solved by
#: the pseudo-inverse (a free set that does not span the wrench space), else in closed form.
SINGULAR = 1e-9


def _newton(H, g):
    """
    Return ``H^+ g``: ``H`` (3, 3) symmetric positive semi-definite, ``g`` three floats.

    The adjugate's closed form where ``H`` is well conditioned (the usual case), the
    pseudo-inverse otherwise.
    """
    a = H
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    c11 = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    c12 = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    c22 = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    trace = a[0, 0] + a[1, 1] + a[2, 2]
    if det > SINGULAR * trace ** 3:
        return ((c00 * g[0] + c01 * g[1] + c02 * g[2]) / det,
                (c01 * g[0] + c11 * g[1] + c12 * g[2]) / det,
                (c02 * g[0] + c12 * g[1] + c22 * g[2]) / det)
    out = np.linalg.pinv(H) @ np.array([g[0], g[1], g[2]])
    return out[0], out[1], out[2]


def _exact_step(lam, d, E, Q, t, lo, hi, v):
    """
    Return the step length > 0 that minimises g along ``d`` from ``lam`` (three floats each).

    g is a convex piecewise quadratic along a line: its slope is piecewise linear, with
    breaks where a thruster's ``(E^T lam)_j`` meets a bound.  The slope at every break
    gives the piece where it turns positive, and its root there; beyond the last break no
    thruster is free and the slope grows at ``d^T Q d`` (unbounded below with no slack: a
    unit step past it is taken, and the caller's step count ends it).
    """
    n = E.shape[1]
    alphas = np.empty(2 * n + 1)
    alphas[0] = 0.0
    for k in range(n):
        a = lam[0] * E[0, k] + lam[1] * E[1, k] + lam[2] * E[2, k]
        c = d[0] * E[0, k] + d[1] * E[1, k] + d[2] * E[2, k]
        b_lo, b_hi = (lo[k] - a) / c, (hi[k] - a) / c  # inf or NaN where c = 0
        alphas[1 + k] = b_lo if b_lo > 0.0 else np.inf
        alphas[1 + n + k] = b_hi if b_hi > 0.0 else np.inf
    alphas.sort()
    last = 0.0
    for alpha in alphas:
        if np.isfinite(alpha):
            last = max(last, alpha)
    a0 = s0 = slope = 0.0
    for i in range(alphas.size):
        alpha = alphas[i] if np.isfinite(alphas[i]) else last
        g = _gradient(lam[0] + alpha * d[0], lam[1] + alpha * d[1], lam[2] + alpha * d[2],
                      E, Q, t, lo, hi, v)
        slope = g[0] * d[0] + g[1] * d[1] + g[2] * d[2]
        if slope >= 0.0:  # the piece where the slope turns: its root there
            if i > 0 and slope > s0:
                return min(max(a0 - s0 * (alpha - a0) / (slope - s0), a0), alpha)
            return alpha
        a0, s0 = alpha, slope
    curvature = 0.0
    for i in range(3):
        for j in range(3):
            curvature += d[i] * Q[i, j] * d[j]
    if curvature > 0.0:
        return last - slope / curvature
    return last + 1.0


def _solve(E, t, lo, hi, Q, lam, v, scratch):
    """
    Solve the programme of the module for one run; return ``(lam, solved)``, set ``v``.

    ``E`` (3, n) the scaled configuration matrix, ``t`` (3,) the scaled wrench, ``lo``,
    ``hi`` (n,) the bounds on the scaled thrust, ``Q`` (3, 3) ``W^-1`` for the slack
    programme or zeros for tau met exactly, ``lam`` (3 floats) the start (the last step's
    multipliers; the solution does not depend on it); ``v`` (n,) takes the scaled thrust,
    ``scratch`` (n,) is work space.  ``solved``: the gradient vanished (to
    :data:`TOLERANCE`) within :data:`MAX_STEPS`; without slack, False means the wrench is
    beyond reach.
    """
    n = E.shape[1]
    H = np.empty((3, 3))
    grad = _gradient(lam[0], lam[1], lam[2], E, Q, t, lo, hi, v)
    for _ in range(MAX_STEPS):
        if _largest(grad) <= TOLERANCE:
            return lam, True
        H[:] = Q
        for k in range(n):
            a = lam[0] * E[0, k] + lam[1] * E[1, k] + lam[2] * E[2, k]
            if lo[k] < a < hi[k]:  # a free thruster
                for i in range(3):
                    for j in range(3):
                        H[i, j] += E[i, k] * E[j, k]
        # Newton on the range of H; while the gradient has a part in its null space (no
        # free thruster moves the gradient there), down that part first: it frees one.
        x = _newton(H, grad)
        null = (grad[0] - (H[0, 0] * x[0] + H[0, 1] * x[1] + H[0, 2] * x[2]),
                grad[1] - (H[1, 0] * x[0] + H[1, 1] * x[1] + H[1, 2] * x[2]),
                grad[2] - (H[2, 0] * x[0] + H[2, 1] * x[1] + H[2, 2] * x[2]))
        size = math.sqrt(grad[0] ** 2 + grad[1] ** 2 + grad[2] ** 2)
        stuck = (math.sqrt(null[0] ** 2 + null[1] ** 2 + null[2] ** 2)
                 > 1e-9 * max(size, TOLERANCE))
        d = (-null[0], -null[1], -null[2]) if stuck else (-x[0], -x[1], -x[2])
        # The whole Newton step first: it ends the programme once the bounds at their
        # limit are found (most steps of a trial, warm from the last one's multipliers).
        full = (lam[0] + d[0], lam[1] + d[1], lam[2] + d[2])
        g_full = _gradient(full[0], full[1], full[2], E, Q, t, lo, hi, scratch)
        if stuck or _largest(g_full) > TOLERANCE:
            alpha = _exact_step(lam, d, E, Q, t, lo, hi, scratch)
            full = (lam[0] + alpha * d[0], lam[1] + alpha * d[1], lam[2] + alpha * d[2])
            g_full = _gradient(full[0], full[1], full[2], E, Q, t, lo, hi, scratch)
        lam, grad = full, g_full
        v[:] = scratch
    return lam, _largest(grad) <= TOLERANCE


def _solve_runs(E, Q, t, lo, hi, exact, lam, lam_slack):
    """
    Solve every run's programme; return ``(v, lam, slack, lam_slack, failed)``.

    A run whose wrench is reachable (``exact``) gets the exact programme from ``lam``; the
    others, and any whose exact programme does not end, the slack programme (``Q``) from
    ``lam_slack``, their last slack multipliers.  ``failed`` counts the slack programmes
    that did not converge.
    """
    runs, n = lo.shape
    zero = np.zeros((3, 3))
    v, lam_out, lam_slack_out = np.zeros((runs, n)), lam.copy(), lam_slack.copy()
    scratch = np.empty(n)
    slack = np.zeros(runs, np.bool_)
    failed = 0
    for r in range(runs):
        done = False
        if exact[r]:
            out, done = _solve(E, t[r], lo[r], hi[r], zero, (lam[r, 0], lam[r, 1], lam[r, 2]),
                               v[r], scratch)
            lam_out[r, 0], lam_out[r, 1], lam_out[r, 2] = out
        if not done:
            slack[r] = True
            v[r] = 0.0
            out, ok = _solve(E, t[r], lo[r], hi[r], Q,
                             (lam_slack[r, 0], lam_slack[r, 1], lam_slack[r, 2]), v[r], scratch)
            lam_out[r, 0], lam_out[r, 1], lam_out[r, 2] = out
            lam_slack_out[r] = lam_out[r]
            failed += 0 if ok else 1
    return v, lam_out, slack, lam_slack_out, failed


_jit = numba.njit(cache=True, error_model='numpy')  # x / 0 is inf or NaN, as numpy's
_gradient, _largest, _newton, _exact_step, _solve, _solve_runs = (
    _jit(f) for f in (_gradient, _largest, _newton, _exact_step, _solve, _solve_runs))


def facet_normals(E):
    """
    Return the candidate facet normals (k, 3) of the zonotope ``{E v : lo <= v <= hi}``.

    A zonotope's facets in 3-D are spanned by two of its generators (the columns of E):
    every facet normal is one of their cross products (zero ones dropped, unit length).
    """
    n = E.shape[1]
    normals = [np.cross(E[:, i], E[:, j]) for i in range(n) for j in range(i + 1, n)]
    normals = [c / np.linalg.norm(c) for c in normals if np.linalg.norm(c) > 1e-12]
    return np.array(normals)


def reachable(E, normals, t, lo, hi, tolerance=1e-9):
    """
    Return per run whether ``E v = t`` has a solution in the box (N,): no slack needed.

    ``t`` lies in the zonotope when along every facet normal ``n`` its offset from the
    centre ``E c`` is within the half-width ``sum_j r_j |n^T e_j|`` (``c``, ``r`` the box's
    centre and half-widths), to ``tolerance`` (in units of the scaled wrench).
    """
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    proj = normals @ E  # (k, n)
    offset = np.abs((t - centre @ E.T) @ normals.T)
    return (offset <= half @ np.abs(proj).T + tolerance).all(axis=1)


class BatchAllocator:
    """
    The allocation of ``allocator``'s programme for ``runs`` runs at once; see the module.

    Parameters
    ----------
    allocator : Allocator
        The per-run allocator whose thrusters, period, scaling, slack weights and
        unavailable thrusters every run shares (its command is every run's start).
    runs : int
        N, >= 1.

    Attributes
    ----------
    u : numpy.ndarray, shape (N, n)
        Every run's last command (N per thruster).

    Raises
    ------
    NotInBatch
        ``thrusters.kinds`` with an azimuth (its limits are not a box).

    """

    def __init__(self, allocator, runs):
        if any(t.kind == 'azimuth' for t in allocator.thrusters):
            raise NotInBatch('thrusters.kinds', 'an azimuth layout is allocated run by run '
                                                '(its polygon and cone are not a box)')
        if not runs >= 1:
            raise ConfigError('runs', f'a batch needs at least one run, got {runs}')
        a = allocator
        self.thrusters = a.thrusters
        self.B, self.E, self.f_max, self.tau_scale = a.B, a.E, a.f_max, a.tau_scale
        self.Q = np.diag(1.0 / a.weights)
        self.normals = facet_normals(self.E)
        self.f_min = np.array([t.f_min for t in a.thrusters]) / self.f_max
        self.step = np.array([t.rate for t in a.thrusters]) * a.dt / self.f_max
        self.dead = np.tile([t.name in a.failed for t in a.thrusters], (runs, 1))
        self.u = np.tile(a.u, (runs, 1))
        self._lam = np.zeros((runs, 3))
        self._lam_slack = np.zeros((runs, 3))  # the slack programme's, its last solution
        self.slack = np.zeros(runs, bool)  # the last allocation needed the slack programme

    def fail(self, name, runs=None):
        """Take the thruster ``name`` out in ``runs`` (a mask or indices; None: all)."""
        names = [t.name for t in self.thrusters]
        if name not in names:
            raise ConfigError('thrusters.failure', f'no thruster named {name!r}')
        which = slice(None) if runs is None else runs
        self.dead[which, names.index(name)] = True

    def bounds(self):
        """Return ``(lo, hi)`` (N, n) on the scaled thrust of the next allocation."""
        lo, hi = fixed_window(self.u / self.f_max, self.f_min, self.step)
        return np.where(self.dead, 0.0, lo), np.where(self.dead, 0.0, hi)

    def allocate(self, tau):
        """
        Allocate ``tau`` (N, 3; body FRD, N, N, N m); return ``(u, achieved)``.

        ``u`` (N, n) the commands (N), ``achieved`` (N, 3) ``B u``; as each run's
        :meth:`Allocator.allocate` would, to rounding.
        """
        tau = np.asarray(tau, float)
        if tau.shape != (len(self.u), 3) or not np.isfinite(tau).all():
            raise ValueError(f'tau must be ({len(self.u)}, 3) finite numbers')
        t = tau / self.tau_scale
        lo, hi = self.bounds()
        exact = reachable(self.E, self.normals, t, lo, hi)
        v, lam, self.slack, self._lam_slack, failed = _solve_runs(
            self.E, self.Q, t, lo, hi, exact, self._lam, self._lam_slack)
        if failed:
            raise ArithmeticError(f'the slack programme of {failed} runs did not converge in '
                                  f'{MAX_STEPS} steps')
        self._lam = np.where(self.slack[:, None], 0.0, lam)
        u = np.minimum(np.maximum(v, lo), hi) * self.f_max
        self.u = u
        return u.copy(), u @ self.B.T


class RunByRunAllocator:
    """
    The allocation of N runs, each run's own allocator in turn.

    What a batch does with an azimuth layout, whose polygon and cone are not a box (no
    programme of :class:`BatchAllocator`'s kind): each run's
    :class:`~marine_dp.core.allocation.Allocator`, so each run's allocation is its single
    run's, solver, warm start and all.

    Parameters
    ----------
    allocators : sequence of Allocator
        One per run (each with its own unavailable thrusters).

    Attributes
    ----------
    u : numpy.ndarray, shape (N, n)
        Every run's last command per thruster (N; an azimuth's, the magnitude).
    angles : numpy.ndarray, shape (N, n)
        Every run's last angle per thruster (rad, FRD; a fixed thruster's own direction).

    """

    def __init__(self, allocators):
        self.allocators = list(allocators)
        self.thrusters = self.allocators[0].thrusters
        self.u = np.zeros((len(self.allocators), len(self.thrusters)))
        self.angles = np.array([list(a.angles) for a in self.allocators], float)

    def allocate(self, tau):
        """Allocate ``tau`` (N, 3; body FRD); return ``(u, achieved)`` as BatchAllocator."""
        tau = np.asarray(tau, float)
        achieved = np.empty((len(self.allocators), 3))
        for j, a in enumerate(self.allocators):
            result = a.allocate(tau[j])
            self.u[j], self.angles[j], achieved[j] = result.thrust, result.angle, result.achieved
        return self.u.copy(), achieved
