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
DP capability, DNV-ST-0111 Level 1: the static balance of the environment and the thrust.

For an environment coming from ``beta`` (rad, off the bow, towards starboard positive: NED
with the vessel heading north), wind, waves and current co-linear, the environment of the
Level-1 table at wind speed ``V`` (:data:`LEVEL1_TABLE`, interpolated between its rows) puts
the mean load ``tau_env(V, beta)`` (N, N, N m; body FRD) on the vessel at rest, by the
package's own models: Fossen's wind coefficients (:func:`environment.wind_force`), the hull's
current terms (:class:`model.HullTerms`) and the mean wave drift
(:func:`environment.mean_drift_force`).  The vessel holds it when the thrusters can give
``-tau_env`` within the allocation's constraints: each fixed thruster's thrust within
``[f_min, f_max]``, each azimuth's force within the allocator's 16-gon, a failed one zero.

Those constraints make the attainable wrench set a convex polytope, the Minkowski sum of each
thruster's segment or polygon mapped by its column of B (:class:`Attainable`, its facets by
qhull).  Within a row interval of the table every load is a quadratic in ``V`` (the wind's
``V^2``, the drift's ``Hs(V)^2``, the current's linear and quadratic terms in ``U_c(V)``,
both linear in ``V`` there), so each facet's inequality is a quadratic in ``V`` and the limit
is the first root at which one is crossed (:func:`limit_wind_speed`): exact to rounding, no
search.  The thrusters' utilisation at the limit is a linear programme (:func:`utilisation`,
HiGHS): the least largest share of its limit any thruster needs, 1 at the limit.

What the standard leaves to the analyst is chosen here and said in every result
(:data:`CHOICES`).
"""

import math

import numpy as np

from marine_dp.core.allocation import azimuth_vertices, configuration_matrix, POLYGON_SIDES
from marine_dp.core.environment import (apparent_wind, current_force, mean_drift_force,
                                        wind_force)
from marine_dp.core.errors import ConfigError

#: The Level-1 environment, one row per DP capability number (the Beaufort number):
#: ``(number, wind speed m/s, Hs m, Tz s, current m/s)``, wind, waves and current co-linear,
#: at full scale.  Transcribed for this package from DNV-ST-0111 (December 2021), its
#: Level-1 environment table; check it against your copy of the standard before a class
#: submission.  Tz does not enter the package's drift model (Newman's approximation with
#: constant coefficients); it is carried for the record.
LEVEL1_TABLE = (
    (0, 0.0, 0.0, 0.0, 0.0),
    (1, 1.5, 0.1, 3.5, 0.25),
    (2, 3.4, 0.4, 4.5, 0.5),
    (3, 5.4, 0.8, 5.5, 0.75),
    (4, 7.9, 1.3, 6.5, 0.75),
    (5, 10.7, 2.1, 7.5, 0.75),
    (6, 13.8, 3.1, 8.5, 0.75),
    (7, 17.1, 4.2, 9.0, 0.75),
    (8, 20.7, 5.7, 10.0, 0.75),
    (9, 24.4, 7.4, 10.5, 0.75),
    (10, 28.4, 9.5, 11.5, 0.75),
    (11, 32.6, 12.1, 12.0, 0.75),
)

#: What the package chooses where the standard leaves it to the analyst (in every result).
CHOICES = {
    'load_models': "the package's own: Fossen's wind coefficients and areas, the hull's "
                   'current terms (linear and quadratic damping, Munk moment), mean wave '
                   "drift by Newman's approximation with the vessel file's drift "
                   'coefficients (the supply vessel\'s are estimates: its file says so)',
    'thrust_efficiency': 1.0,
    'thrust_efficiency_note': 'no thrust losses: no thruster-hull, thruster-thruster or '
                              'current interaction',
    'azimuth_limit': 'the allocator\'s inscribed 16-gon (98.1 % of f_max in the worst '
                     'direction)',
    'dynamic_allowance_note': 'the mean loads are multiplied by the dynamic allowance '
                              'factor before they are balanced (1: none)',
    'environment_table': 'DNV-ST-0111 (2021) Level-1 table as transcribed in '
                         'marine_dp/core/capability.py (LEVEL1_TABLE)',
    'beyond_the_table': 'a vessel that holds the last row is reported as holding it: the '
                        'limit is capped at its wind speed',
}


def table_rows(froude_scale=1.0):
    """
    Return the Level-1 table as arrays ``(number, V, Hs, Tz, U_c)`` at the vessel's scale.

    ``froude_scale`` lambda: lengths by 1/lambda, speeds and periods by 1/sqrt(lambda).
    """
    t = np.array(LEVEL1_TABLE, float).T
    s = math.sqrt(froude_scale)
    return t[0].astype(int), t[1] / s, t[2] / froude_scale, t[3] / s, t[4] / s


class Loads:
    """
    The mean environmental load on a vessel at rest, heading north: ``tau_env(V, beta)``.

    Parameters
    ----------
    hull : marine_dp.core.model.HullTerms
        The current's terms.
    wind : tuple
        ``(coefficients, frontal_area, lateral_area, length)`` of
        :func:`environment.wind_force`.
    drift : tuple
        ``(coefficients, length)`` of :func:`environment.mean_drift_force`.
    froude_scale : float
        The table's scale to the vessel's.
    dynamic_allowance : float
        Factor (>= 1) on the mean loads.

    """

    def __init__(self, hull, wind, drift, froude_scale=1.0, dynamic_allowance=1.0):
        if not dynamic_allowance >= 1.0:
            raise ConfigError('--dynamic-allowance', f'must be >= 1, got {dynamic_allowance}')
        self.hull, self.wind, self.drift = hull, wind, drift
        self.number, self.V, self.Hs, self.Tz, self.Uc = table_rows(froude_scale)
        self.factor = float(dynamic_allowance)

    def environment(self, V):
        """Return ``(Hs m, Tz s, U_c m/s)`` of the table at wind speed ``V`` (interpolated)."""
        return (float(np.interp(V, self.V, self.Hs)), float(np.interp(V, self.V, self.Tz)),
                float(np.interp(V, self.V, self.Uc)))

    def __call__(self, V, beta):
        """Return ``tau_env`` (N, N, N m; body FRD) at wind speed ``V`` from ``beta``."""
        hs, _, uc = self.environment(V)
        wind = wind_force(apparent_wind(V, beta, 0.0, 0.0, 0.0), *self.wind)
        towards = beta + math.pi
        current = current_force(self.hull, (0.0,) * 6,
                                (uc * math.cos(towards), uc * math.sin(towards)))
        drift = mean_drift_force(hs * hs / 16.0, towards, *self.drift)
        return self.factor * np.array([wind[i] + current[i] + drift[i] for i in range(3)])


def _span(points):
    """
    Return ``(rank, U)``: the dimension of the span of ``points`` (n, 3) and its basis (3, rank).

    Singular values below 1e-9 of the largest do not count: a set thinner than that is flat.
    """
    _, sv, vt = np.linalg.svd(points, full_matrices=True)
    rank = int(np.sum(sv > 1e-9 * max(sv.max(initial=0.0), 1e-300)))
    return rank, vt[:rank].T


def _extreme_points(points, hull_of, hull_error):
    """
    Return the indices of the points (n, 3, with the origin in their hull) that span it.

    Within the span (:func:`_span`): the hull's vertices in 3-D, in a plane or on a line.
    A set only rounding away from a plane is a plane: qhull, given such a sliver, may drop
    corners of the plane's polygon, and the sums with the next thruster would lose them.
    """
    rank, U = _span(np.vstack([points, np.zeros(3)]))
    y = points @ U
    if rank == 0:
        return np.array([0])
    if rank == 1:
        return np.unique([np.argmin(y[:, 0]), np.argmax(y[:, 0])])
    try:
        return hull_of(y).vertices
    except hull_error:  # qhull refuses a set its own tolerance finds flat: keep them all
        return np.arange(len(points))


class Attainable:
    """
    The wrenches a thruster layout can give (body FRD), a convex polytope, failures zero.

    In scaled coordinates ``s = tau / scale`` (per DOF, so that qhull sees comparable
    numbers): ``A s <= b`` and ``R s = 0``.  ``R`` projects onto what the thrusters cannot
    give at all: zero when the set has an interior, else (``flat``: the thrusters left span
    a plane, a line or nothing) the complement of their span, and ``A``, ``b`` are the
    facets within it.
    """

    def __init__(self, thrusters, failed=()):
        from scipy.spatial import ConvexHull, QhullError
        names = [t.name for t in thrusters]
        for name in failed:
            if name not in names:
                raise ConfigError('failed', f'{name!r} is not a thruster of the layout '
                                            f'(one of {names})')
        B = configuration_matrix(thrusters)
        every, col = [], 0
        for t in thrusters:
            if t.kind == 'azimuth':
                every.append(azimuth_vertices(t.f_max) @ B[:, col:col + 2].T)
                col += 2
            else:
                every.append(np.outer([t.f_min, t.f_max], B[:, col]))
                col += 1
        pieces = [c for t, c in zip(thrusters, every) if t.name not in failed]
        # The intact layout's reach per DOF, at least 1e-6 of the largest (a DOF the
        # thrusters barely reach is not blown up into the others' rounding).
        reach = sum(np.abs(c).max(axis=0) for c in every) if every else np.ones(3)
        self.scale = np.maximum(reach, 1e-6 * max(reach.max(), 1e-300))
        points = np.zeros((1, 3))
        for corners in pieces:
            points = (points[:, None, :] + (corners / self.scale)[None, :, :]).reshape(-1, 3)
            points = points[_extreme_points(points, ConvexHull, QhullError)]
        # The span of the set: it holds the origin (every thruster can give zero).
        points = np.vstack([points, np.zeros(3)])
        rank, U = _span(points)
        self.flat = rank < 3
        self.R = np.eye(3) - U @ U.T if self.flat else np.zeros((3, 3))
        y = points @ U
        if rank == 3:
            hull = ConvexHull(points)
            self.A, self.b = hull.equations[:, :3], -hull.equations[:, 3]
        elif rank == 2:
            hull = ConvexHull(y)
            self.A, self.b = hull.equations[:, :2] @ U.T, -hull.equations[:, 2]
        elif rank == 1:
            self.A = np.vstack([U.T, -U.T])
            self.b = np.array([y.max(), -y.min()])
        else:
            self.A, self.b = np.zeros((0, 3)), np.zeros(0)

    def margin(self, tau):
        """Return ``max_k (A_k s - b_k)`` of ``tau``, inf if it is out of the span: <= 0 in."""
        s = np.asarray(tau, float) / self.scale
        if np.max(np.abs(self.R @ s), initial=0.0) > 1e-9 * max(np.max(np.abs(s)), 1e-300):
            return math.inf
        return float(np.max(self.A @ s - self.b, initial=-math.inf))


def _quadratic(loads, beta, lo, hi):
    """
    Return ``(c0, c1, c2)`` (3-vectors) with ``tau_env(V) = c0 + c1 V + c2 V^2`` on [lo, hi].

    From three values; two more check that the load is that quadratic there.

    Raises
    ------
    ValueError
        If it is not (a load model that is not quadratic within a row interval).

    """
    xs = np.array([lo, 0.5 * (lo + hi), hi])
    ys = np.array([loads(x, beta) for x in xs])
    c = np.linalg.solve(np.vander(xs, 3, increasing=True), ys)
    for x in (lo + 0.25 * (hi - lo), lo + 0.8 * (hi - lo)):
        want = loads(x, beta)
        got = c[0] + c[1] * x + c[2] * x * x
        if np.max(np.abs(got - want)) > 1e-9 * max(np.max(np.abs(ys)), 1e-300):
            raise ValueError(f'the load at {x} m/s is not quadratic in the wind speed')
    return c


def limit_wind_speed(attainable, loads, beta):
    """
    Return the wind speed (m/s) at which ``-tau_env`` first leaves the attainable set.

    The first crossing over the table, row interval by row interval, of any facet's
    quadratic ``A_k (-tau_env(V)) / scale - b_k = 0``; the last row's wind speed when the
    vessel holds it.  Where the thrusters left span less than every wrench (a flat set), a
    load with a part outside their span is lost where that part appears.
    """
    V = loads.V
    A, b, R, scale = attainable.A, attainable.b, attainable.R, attainable.scale
    for lo, hi in zip(V[:-1], V[1:]):
        c = _quadratic(loads, beta, lo, hi)
        s = c / scale
        if np.max(np.abs(s @ R.T)) > 1e-9 * max(np.max(np.abs(s)), 1e-300):
            return float(lo)  # a load the thrusters left cannot give at all, from lo on
        k0 = A @ (-c[0] / scale) - b
        k1 = A @ (-c[1] / scale)
        k2 = A @ (-c[2] / scale)

        def leaves(x):
            # At x, a facet that is reached (to rounding) and that the load crosses outward:
            # its value rising, or level and curving up.
            gx, dx = k0 + k1 * x + k2 * x * x, k1 + 2.0 * k2 * x
            flat = 1e-12 * (np.abs(k1) + np.abs(k2) * hi) + 1e-300
            active = gx > -1e-9
            return bool(np.any(gx > 1e-9) or np.any(active & (dx > flat))
                        or np.any(active & (np.abs(dx) <= flat) & (k2 > 0.0)))
        roots = []
        for a2, a1, a0 in zip(k2, k1, k0):
            if abs(a2) > 1e-14 * (abs(a1) + abs(a0)):
                disc = a1 * a1 - 4.0 * a2 * a0
                if disc >= 0.0:
                    q = -0.5 * (a1 + math.copysign(math.sqrt(disc), a1))
                    roots += [q / a2] + ([a0 / q] if q != 0.0 else [])
            elif a1 != 0.0:
                roots.append(-a0 / a1)
        for r in [lo] + sorted(x for x in roots if lo < x <= hi):
            if leaves(r):
                return float(r)
    return float(V[-1])


def utilisation(thrusters, tau, failed=()):
    """
    Return ``(largest share, {thruster: share})`` of the thrust limits that gives ``tau``.

    The linear programme: minimise ``t`` with ``B u = tau``, each fixed thrust within
    ``[f_min t, f_max t]``, each azimuth force within its 16-gon scaled by ``t``, a failed
    thruster zero (scipy's HiGHS).  ``t`` <= 1 when the thrusters can give ``tau``; each
    thruster's share is ``|f| / f_max`` (``f / f_min`` in reverse) of that allocation.
    None for ``t`` when ``tau`` is out of any scaled set's reach.
    """
    from scipy.optimize import linprog
    B = configuration_matrix(thrusters)
    n = B.shape[1]
    A_ub, b_ub, bounds, col = [], [], [], 0
    th = 2.0 * math.pi * np.arange(POLYGON_SIDES) / POLYGON_SIDES
    normals = np.column_stack([np.cos(th), np.sin(th)])  # the allocator's 16-gon's edges
    apothem = math.cos(math.pi / POLYGON_SIDES)
    for t in thrusters:
        dead = t.name in failed
        if t.kind == 'azimuth':
            for nx, ny in normals:
                row = np.zeros(n + 1)
                row[col], row[col + 1], row[n] = nx, ny, -apothem * t.f_max
                A_ub.append(row)
                b_ub.append(0.0)
            bounds += [(0.0, 0.0)] * 2 if dead else [(None, None)] * 2
            col += 2
        else:
            for sign, limit in ((1.0, t.f_max), (-1.0, -t.f_min)):
                row = np.zeros(n + 1)
                row[col], row[n] = sign, -limit
                A_ub.append(row)
                b_ub.append(0.0)
            bounds.append((0.0, 0.0) if dead else (None, None))
            col += 1
    bounds.append((0.0, None))
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    res = linprog(cost, A_ub=np.array(A_ub), b_ub=b_ub,
                  A_eq=np.hstack([B, np.zeros((3, 1))]), b_eq=np.asarray(tau, float),
                  bounds=bounds, method='highs')
    if res.status != 0:
        return None, {}
    u, shares, col = res.x[:n], {}, 0
    for t in thrusters:
        if t.kind == 'azimuth':
            shares[t.name] = math.hypot(u[col], u[col + 1]) / t.f_max
            col += 2
        else:
            f = u[col]
            shares[t.name] = f / t.f_max if f >= 0.0 else f / t.f_min
            col += 1
    return float(res.x[n]), shares


def dp_number(loads, limit):
    """Return the DP capability number of a limit wind speed: the last table row held."""
    held = [int(n) for n, v in zip(loads.number, loads.V) if v <= limit + 1e-9]
    return held[-1]


def level1(thrusters, loads, directions, cases):
    """
    Return the Level-1 analysis of ``cases`` (``{name: failed thruster names}``).

    Per case and direction (deg): the limit wind speed (m/s at the vessel's scale), its DP
    capability number, and the thrusters' shares of their limits at the limit.
    """
    if not thrusters:
        raise ConfigError('thrusters.names', 'the vessel has no thrusters: a capability '
                                             'analysis needs its thruster layout')
    out = {}
    for case, failed in cases.items():
        attainable = Attainable(thrusters, failed)
        rows = []
        for deg in directions:
            beta = math.radians(deg)
            limit = limit_wind_speed(attainable, loads, beta)
            t, shares = utilisation(thrusters, -loads(limit, beta), failed)
            rows.append({'direction_deg': float(deg), 'limit_wind_speed': limit,
                         'dp_number': dp_number(loads, limit),
                         'utilisation': t, 'thrusters': shares})
        out[case] = {'failed': list(failed), 'flat': attainable.flat, 'directions': rows}
    return out
